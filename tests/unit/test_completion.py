"""`skinrender completion bash|zsh`: the bash script run in a real bash (COMP_WORDS, COMP_CWORD and
the completion function, as bash calls it on TAB), the zsh script checked for its structure and,
where zsh is installed, parsed by it. Each shell runs in a subprocess with a timeout."""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
from pathlib import Path

import pytest

import skinrender.options as table
from skinrender.cli import build_parser, main
from skinrender.cli.completion import script

COMMANDS = {"render", "info", "pose", "diff", "batch", "sheet", "completion"}
TABLE_FLAGS = ["--" + row.name.replace("_", "-") for row in table.OPTIONS if not row.positional]


def write_script(folder: Path, shell: str) -> Path:
    path = folder / f"skinrender.{shell}"
    path.write_text(script(shell, build_parser()))
    return path


@pytest.fixture(scope="module")
def bash_script(tmp_path_factory) -> Path:
    if shutil.which("bash") is None:
        pytest.skip("bash is not installed")
    return write_script(tmp_path_factory.mktemp("completion"), "bash")


def complete(script_file: Path, *words: str, cwd: Path) -> list[str]:
    """What bash offers for the command line ``words`` (the last one is being completed), with
    ``cwd`` as the current folder."""
    line = ("skinrender", *words)
    program = "\n".join(
        [
            f"source {shlex.quote(str(script_file))}",
            f"COMP_WORDS=({' '.join(shlex.quote(w) for w in line)})",
            f"COMP_CWORD={len(line) - 1}",
            f"_skinrender skinrender {shlex.quote(line[-1])} {shlex.quote(line[-2])}",
            '(( ${#COMPREPLY[@]} )) && printf "%s\\n" "${COMPREPLY[@]}"',
            "exit 0",
        ]
    )
    result = subprocess.run(
        ["bash", "--norc", "--noprofile", "-c", program], cwd=cwd, capture_output=True, text=True, timeout=20
    )
    assert result.returncode == 0 and result.stderr == "", result.stderr
    return result.stdout.splitlines()


def test_the_script_registers_its_function_for_skinrender(bash_script, tmp_path):
    program = f"source {shlex.quote(str(bash_script))} && complete -p skinrender"
    result = subprocess.run(
        ["bash", "--norc", "--noprofile", "-c", program], capture_output=True, text=True, timeout=20
    )
    assert result.stdout.strip() == "complete -F _skinrender skinrender", result.stderr


def test_the_first_word_completes_to_the_commands(bash_script, tmp_path):
    assert set(complete(bash_script, "", cwd=tmp_path)) == COMMANDS
    assert complete(bash_script, "co", cwd=tmp_path) == ["completion"]


def test_the_first_word_completes_a_model_too(bash_script, tmp_path):
    (tmp_path / "Fox.glb").write_bytes(b"")
    assert complete(bash_script, "F", cwd=tmp_path) == ["Fox.glb"]  # `skinrender Fox.glb ...` is render


def test_a_choice_option_completes_to_its_choices(bash_script, tmp_path):
    shades = {"lit", "unlit", "normals", "weights", "joints", "mask"}
    assert set(complete(bash_script, "render", "--shade", "", cwd=tmp_path)) == shades
    assert complete(bash_script, "render", "--shade", "n", cwd=tmp_path) == ["normals"]
    # without a command, and as --shade=VALUE (bash splits the word at the `=`)
    assert set(complete(bash_script, "--shade", "=", "", cwd=tmp_path)) == shades
    assert complete(bash_script, "Fox.glb", "--shade", "=", "un", cwd=tmp_path) == ["unlit"]
    assert set(complete(bash_script, "info", "--backend", "", cwd=tmp_path)) == {"auto", "egl", "osmesa"}
    # a command's own choices: argparse's, not the table's
    assert set(complete(bash_script, "batch", "--progress", "", cwd=tmp_path)) == {
        "auto",
        "bar",
        "plain",
        "json",
        "none",
    }
    assert set(complete(bash_script, "pose", "--skinning", "", cwd=tmp_path)) == {"cpu", "gpu"}
    assert set(complete(bash_script, "completion", "", cwd=tmp_path)) == {"bash", "zsh"}


def test_a_flag_prefix_completes_to_the_commands_flags(bash_script, tmp_path):
    assert complete(bash_script, "render", "--sk", cwd=tmp_path) == ["--skip-existing"]
    assert complete(bash_script, "batch", "--sk", cwd=tmp_path) == ["--skip-existing"]
    assert complete(bash_script, "pose", "--sk", cwd=tmp_path) == ["--skinning"]
    assert complete(bash_script, "Fox.glb", "--turnt", cwd=tmp_path) == ["--turntable"]
    assert complete(bash_script, "--vers", cwd=tmp_path) == ["--version"]
    assert set(complete(bash_script, "info", "--", cwd=tmp_path)) == {
        "--help",
        "--debug",
        "--backend",
        "--device",
        "--limit",
        "--json",
        "--gl",
    }


def test_path_values_complete_to_file_names(bash_script, tmp_path):
    (tmp_path / "frames").mkdir()
    (tmp_path / "walk.mp4").write_bytes(b"")
    (tmp_path / "my walk.mp4").write_bytes(b"")
    files = {"frames", "walk.mp4", "my walk.mp4"}
    assert set(complete(bash_script, "render", "--out", "", cwd=tmp_path)) == files
    assert set(complete(bash_script, "--out", "=", "", cwd=tmp_path)) == files
    assert set(complete(bash_script, "render", "--environment", "", cwd=tmp_path)) == files
    assert set(complete(bash_script, "info", "", cwd=tmp_path)) == files  # MODEL
    assert complete(bash_script, "diff", "golden/", "w", cwd=tmp_path) == ["walk.mp4"]  # B
    assert complete(bash_script, "sheet", "--out", "", cwd=tmp_path) == ["frames"]  # DIR: folders only
    assert complete(bash_script, "batch", "--gallery", "", cwd=tmp_path) == ["frames"]


def test_free_text_values_complete_to_nothing(bash_script, tmp_path):
    (tmp_path / "walk.mp4").write_bytes(b"")
    for words in (["render", "--fps"], ["--anim"], ["pose", "--time"], ["batch", "--workers"], ["--size"]):
        assert complete(bash_script, *words, "", cwd=tmp_path) == [], words


def test_every_flag_of_the_option_table_is_completed(bash_script, tmp_path):
    text = bash_script.read_text()
    assert all(re.search(rf"[ '\"]{flag}[ '\"]", text) for flag in TABLE_FLAGS)
    offered = set(complete(bash_script, "render", "--", cwd=tmp_path))
    assert offered >= set(TABLE_FLAGS) and "--dry-run" in offered and "--progress" in offered
    assert len(TABLE_FLAGS) >= 40  # the table is read, not a copy of a few rows


def test_a_new_row_is_completed_without_editing_the_script(monkeypatch, tmp_path):
    row = table.Option("grain", "image.grain", "image", "film grain", table.text, choices=("fine", "coarse"))
    monkeypatch.setattr(table, "OPTIONS", (*table.OPTIONS, row))
    monkeypatch.setitem(table._BY_NAME, "grain", row)
    bash = write_script(tmp_path, "bash")
    assert set(complete(bash, "render", "--gr", cwd=tmp_path)) == {"--grain", "--ground"}
    assert set(complete(bash, "render", "--grain", "", cwd=tmp_path)) == {"fine", "coarse"}
    assert "'--grain=[film grain]:GRAIN:(fine coarse)'" in script("zsh", build_parser())


def test_the_completion_command_prints_the_script(capsys):
    assert main(["completion", "bash"]) == 0
    assert capsys.readouterr().out == script("bash", build_parser())
    with pytest.raises(SystemExit) as exit_:
        main(["completion", "fish"])
    assert exit_.value.code == 2
    with pytest.raises(SystemExit):
        main(["--help"])
    assert "completion" in capsys.readouterr().out


def zsh_functions(text: str) -> dict[str, str]:
    return dict(re.findall(r"^(_skinrender\w*)\(\) \{\n(.*?)^\}", text, re.M | re.S))


def test_the_zsh_script_completes_every_command_and_flag():
    text = script("zsh", build_parser())
    assert text.startswith("#compdef skinrender\n")
    functions = zsh_functions(text)
    assert {name.removeprefix("_skinrender_") for name in functions} == COMMANDS | {"_skinrender"}
    assert all(f"'{command}:" in functions["_skinrender"] for command in COMMANDS)
    assert all(re.search(rf"'\*?{flag}[=\[]", functions["_skinrender_render"]) for flag in TABLE_FLAGS)
    render = functions["_skinrender_render"]
    assert "'--shade=[what the pixels show]:SHADE:(lit unlit normals weights joints mask)'" in render
    assert "'--out=[" in render and "]:PATH:_files'" in render
    assert "'--turntable[orbit the camera around the model over the sequence]'" in render
    assert "'*--limit=[" in render  # may be repeated
    assert "'--skinning=[" in functions["_skinrender_pose"] and "'--time=[" in functions["_skinrender_pose"]
    assert "]:DIR:_files -/'" in functions["_skinrender_sheet"]
    assert "':SHELL:(bash zsh)'" in functions["_skinrender_completion"]
    assert "'--version[show the version and exit]'" in functions["_skinrender"]


def test_zsh_parses_the_zsh_script(tmp_path):
    if shutil.which("zsh") is None:
        pytest.skip("zsh is not installed")
    path = write_script(tmp_path, "zsh")
    result = subprocess.run(["zsh", "-n", str(path)], capture_output=True, text=True, timeout=20)
    assert result.returncode == 0 and result.stderr == "", result.stderr
