"""Usage errors of the command line: three lines each, "did you mean" for a mistyped command, -V,
an epilog of each command's own, and flags read as they were declared."""

from __future__ import annotations

import pytest

from skinrender import __version__
from skinrender.cli import COMMANDS, _parsers, main, parse_arguments
from skinrender.options import rows


def _usage_error(argv, capsys) -> list[str]:
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    out, err = capsys.readouterr()
    assert out == ""
    return err.splitlines()


@pytest.mark.parametrize(
    ("argv", "usage", "error"),
    [
        (
            ["--anim", "rumba", "--turntabel"],
            "usage: skinrender render [MODEL] [--anim NAME | --timeline SPEC] [--out PATH] [options]",
            "error: unrecognized arguments: --turntabel (did you mean --turntable?)",
        ),
        (["info", "--js"], "usage: skinrender info [MODEL]", "error: unrecognized arguments: --js (did you mean --json?)"),
        (["pose", "--time", "1"], "usage: skinrender pose [MODEL]", "error: the following arguments are required: --out"),
        (["diff", "a/"], "usage: skinrender diff A B", "error: the following arguments are required: B"),
        (["batch", "--list"], "usage: skinrender batch MANIFEST", "error: the following arguments are required: MANIFEST"),
        (["sheet", "renders/"], "usage: skinrender sheet PATH...", "error: the following arguments are required: --out"),
        (["--msaa"], "usage: skinrender render", "error: argument --msaa: expected one argument"),
    ],
)  # fmt: skip
def test_a_usage_error_is_the_commands_usage_line_the_error_and_where_the_help_is(argv, usage, error, capsys):
    lines = _usage_error(argv, capsys)
    command = argv[0] if argv[0] in COMMANDS else "render"
    assert len(lines) == 3, lines
    assert lines[0].startswith(usage) and lines[1] == error
    assert lines[2] == f"see 'skinrender {command} --help'"


def test_a_usage_error_escapes_control_characters(capsys):
    lines = _usage_error(["info", "--js\x1b[2J"], capsys)
    assert lines[1].startswith("error: unrecognized arguments: --js\\x1b[2J") and "\x1b" not in "".join(lines)


@pytest.mark.parametrize(
    ("word", "meant"), [("inof", "info"), ("rendr", "render"), ("btach", "batch"), ("shet", "sheet")]
)
def test_a_mistyped_command_gets_did_you_mean(word, meant, capsys):
    lines = _usage_error([word, "Fox.glb", "--json"], capsys)
    assert lines[1] == f"error: unknown command '{word}' (did you mean '{meant}'?)"
    assert len(lines) == 3 and lines[0].startswith("usage: skinrender ") and lines[2] == "see 'skinrender --help'"


def test_a_first_word_that_is_a_path_or_like_no_command_is_still_the_model(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "rendr").write_bytes(b"not a model")  # an existing file named like a typo is a model
    (tmp_path / "info").write_bytes(b"")  # a command's name is the command, file or not
    for argv in (["rendr"], ["Fox.glb"], ["models/inof"], ["inof.glb"], ["walk"]):
        assert parse_arguments(argv).command == "render", argv
        assert parse_arguments(argv).opt_model == argv[0]
    assert parse_arguments(["info"]).command == "info"
    with pytest.raises(SystemExit):
        parse_arguments(["inof"])  # and a typo, with no such file, is not


def test_dash_capital_v_is_version(capsys):
    for flag in ("-V", "--version"):
        with pytest.raises(SystemExit) as exit_:
            main([flag])
        assert exit_.value.code == 0
        assert capsys.readouterr().out == f"skinrender {__version__}\n", flag


def _help(argv, capsys) -> str:
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 0
    return capsys.readouterr().out


DANCER = "Without MODEL the embedded dancer is used"


@pytest.mark.parametrize(
    ("command", "example", "dancer"),
    [
        ("render", "skinrender Fox.glb --anim Walk --loops 2 --out walk.mp4", True),
        ("info", "skinrender info Fox.glb --json", True),
        ("pose", "skinrender pose Fox.glb --anim Walk --time 0.3 --out pose.npz", True),
        ("diff", "skinrender diff golden/ frames/ --out diff.png", False),
        ("batch", "skinrender batch turntables.toml --list", False),
        ("sheet", "skinrender sheet renders/ --out review/", False),
    ],
)
def test_each_command_has_its_own_epilog(command, example, dancer, capsys):
    epilog = _help([command, "--help"], capsys).split("\n\n", 2)[-1]
    epilog = epilog[epilog.index("examples:") :]
    examples = [line.split()[1] for line in epilog.splitlines() if line.startswith("  skinrender ")]
    assert example in epilog and examples and all(word in (command, "--anim", "Fox.glb") for word in examples)
    assert (DANCER in epilog) is dancer
    assert epilog.rstrip().endswith("130 interrupted (SIGINT, SIGTERM, SIGHUP), 70 internal error.")


def test_top_level_help_still_shows_every_commands_examples(capsys):
    text = _help(["--help"], capsys)
    for command in COMMANDS:
        assert f"  skinrender {command if command != 'render' else 'Fox.glb'} " in text, command


@pytest.mark.parametrize("command", list(COMMANDS))
def test_the_flags_come_from_the_table_rows_and_the_commands_own_declarations(command):
    """Parser.flags (what "did you mean" and dash values read): each table row a command takes, with
    whether it takes a value as the row says, and the command's own flags as declared."""
    parser = _parsers()[1][command]
    own = {"render": {"--dry-run": False, "--report": True, "--progress": True, "--quiet": False},
           "info": {"--json": False, "--gl": False},
           "pose": {"--time": True, "--out": True, "--skinning": True, "--overwrite": False},
           "diff": {"--tolerance": True, "--json": True, "--overwrite": False},
           "batch": {"--workers": True, "--overwrite": False, "--skip-existing": False, "--list": False},
           "sheet": {"--out": True, "--columns": True, "--overwrite": False},
           "completion": {}}[command]  # fmt: skip
    assert {flag: parser.flags[flag] for flag in own} == own
    assert parser.flags["--debug"] is False and parser.flags["-h"] is False
    table = {row.flag_name: not row.flag and row.bare is None for row in rows() if not row.positional}
    taken = {flag: value for flag, value in parser.flags.items() if flag in table and flag not in own}
    assert taken == {flag: table[flag] for flag in taken}
    if command == "render":
        assert set(table) <= set(parser.flags)


def test_dash_values_and_did_you_mean_reach_a_commands_own_and_grouped_flags(capsys):
    assert parse_arguments(["pose", "--time", "-0.5", "--out", "p.npz"]).time == -0.5
    assert parse_arguments(["diff", "a", "b", "--tolerance", "-1"]).tolerance == -1.0
    lines = _usage_error(["batch", "m.toml", "--skip-exist"], capsys)
    assert lines[1] == "error: unrecognized arguments: --skip-exist (did you mean --skip-existing?)"
