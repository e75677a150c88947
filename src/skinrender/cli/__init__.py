"""Command line: one module per command, each parsing its arguments and calling the library.

Exit codes: 0 success; 1 render or output failure (or `diff` found differences); 2 bad input or
usage; 130 interrupted (SIGINT/SIGTERM); 70 an internal error (a bug: please report it).
"""

from __future__ import annotations

import argparse
import difflib
import signal
import sys
import traceback
from collections.abc import Sequence
from typing import Any

from skinrender import __version__
from skinrender.cli import batch, completion, diff, info, pose, render, sheet
from skinrender.cli.streams import guarded_streams, open_closed_descriptors, printable_lines
from skinrender.errors import OptionError, SkinrenderError

__all__ = ["build_parser", "main", "parse_arguments"]

COMMANDS = {
    "render": render,
    "info": info,
    "pose": pose,
    "diff": diff,
    "batch": batch,
    "sheet": sheet,
    "completion": completion,
}
EXIT_INTERNAL = 70
EXIT_INTERRUPTED = 130
EPILOG = """\
exit codes: 0 ok, 1 render/output failure (diff: images differ), 2 bad input or usage,
130 interrupted (SIGINT, SIGTERM, SIGHUP), 70 internal error.
Without MODEL the embedded dancer is used (animations "hip-hop", "rumba", "flair")."""
EXAMPLES = """\
examples:
  skinrender --anim rumba --out frames/                   the embedded dancer, one loop, PNG frames
  skinrender Fox.glb --anim Walk --loops 2 --out walk.mp4
  skinrender Fox.glb --timeline "Survey@0, Walk@3+0.5" --duration 8 --fps 24000/1001 --out fox.mp4
  skinrender Fox.glb --anim Walk --turntable --frame-range 0-99 --out frames/####.exr
  skinrender Fox.glb --anim Walk --frames 600 --dry-run   what would be written, without rendering
  skinrender info Fox.glb --json
  skinrender diff golden/ frames/ --json - | jq .passed
  skinrender batch turntables.toml --list"""
USAGE = f"""\
usage: skinrender [render] [MODEL] [--anim NAME | --timeline SPEC] [--out PATH] [options]
       skinrender {{{",".join(name for name in COMMANDS if name != "render")}}} ...
try 'skinrender --help' for the commands and render options, 'skinrender COMMAND --help' for one command"""


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; its exit code. Closed standard descriptors are opened on /dev/null before
    anything else opens a file, and text written to a stdout whose reader has left, or to a broken
    stderr, fails nothing (see :mod:`skinrender.cli.streams`)."""
    open_closed_descriptors()
    with guarded_streams():
        return _run(argv)


def _run(argv: Sequence[str] | None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv:
        print(USAGE, file=sys.stderr)
        return 2
    if argv[0] not in COMMANDS and argv[0] not in ("-h", "--help", "--version"):
        argv.insert(0, "render")  # `skinrender [MODEL] --anim A` is the render command
    args = parse_arguments(argv)
    stops = [sig for sig in (signal.SIGTERM, getattr(signal, "SIGHUP", None)) if sig is not None]
    previous = {sig: signal.signal(sig, _raise_interrupt) for sig in stops}  # a closed terminal stops cleanly too
    try:
        code = int(args.handler(args))
        sys.stdout.flush()  # here, so that a disk full under `> file` is an output failure like any other
        return code
    except SkinrenderError as exc:
        if args.debug:
            _print_traceback()
        message = exc.spelled("flag") if isinstance(exc, OptionError) else str(exc)
        # a message may quote any name from a file: escaped here once, for every error
        print(f"error: {printable_lines(message)}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except MemoryError:
        print(
            "error: out of memory; lower --size, render fewer frames at once (--limit max_pose_bytes=N) or free memory",
            file=sys.stderr,
        )
        return 1
    except Exception:  # a bug, not bad input: show everything
        _print_traceback()
        print("error: internal error in skinrender (a bug; please report it with the traceback above)", file=sys.stderr)
        return EXIT_INTERNAL
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _print_traceback() -> None:
    """The exception being handled, as ``traceback.print_exc`` shows it, with its text escaped."""
    print(printable_lines(traceback.format_exc().rstrip("\n")), file=sys.stderr)


class Parser(argparse.ArgumentParser):
    """argparse without abbreviations (``--turnt`` is not ``--turntable``): a flag means one thing,
    also after a new flag is added."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(allow_abbrev=False, **kwargs)


def parse_arguments(argv: list[str]) -> argparse.Namespace:
    """Parse ``argv`` (a command first); an unknown flag gets the command's usage and the closest
    flags it has ("did you mean"), exit 2."""
    parser, commands = _parsers()
    if argv and argv[0] in commands:
        argv = _attach_dash_values(argv, commands[argv[0]])
    args, unknown = parser.parse_known_args(argv)
    if unknown:
        command = commands[args.command]
        flags = [flag for action in command._actions for flag in action.option_strings]
        hints = []
        for word in unknown:
            close = difflib.get_close_matches(word.split("=")[0], flags, n=1) if word.startswith("-") else []
            hints.append(f"{word} (did you mean {close[0]}?)" if close else word)
        command.error("unrecognized arguments: " + " ".join(hints))
    return args


def _attach_dash_values(argv: list[str], command: argparse.ArgumentParser) -> list[str]:
    """``--camera -2,1,3`` and ``--front -z`` as ``--camera=-2,1,3``: argparse takes a value that
    starts with one dash for a flag and stops, so such a value is attached to its option here
    (never a known flag, never one starting with ``--``)."""
    flags = {flag for action in command._actions for flag in action.option_strings}
    takes_value = {flag for action in command._actions if action.nargs is None for flag in action.option_strings}
    out: list[str] = []
    for word in argv:
        if (
            out
            and out[-1] in takes_value
            and word.startswith("-")
            and not word.startswith("--")
            and len(word) > 1
            and word not in flags
        ):
            out[-1] = f"{out[-1]}={word}"
        else:
            out.append(word)
    return out


def build_parser() -> argparse.ArgumentParser:
    return _parsers()[0]


def _parsers() -> tuple[argparse.ArgumentParser, dict[str, argparse.ArgumentParser]]:
    parser = Parser(
        prog="skinrender",
        description="Headless renderer for glTF 2.0 skinned characters. Without a COMMAND, the arguments are "
        "those of render (its options are listed below).",
        epilog=EXAMPLES + "\n\n" + EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        add_help=False,
    )
    parser.add_argument(
        "-h", "--help", action=_TopLevelHelp, help="show this help (the commands and the render options) and exit"
    )
    parser.add_argument(
        "--version", action="version", version=f"skinrender {__version__}", help="show the version and exit"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    common = Parser(add_help=False)
    common.add_argument("--debug", action="store_true", help="show tracebacks for errors")
    commands: dict[str, argparse.ArgumentParser] = {}
    for name, command in COMMANDS.items():
        p = sub.add_parser(
            name,
            parents=[common],
            help=command.HELP,
            description=command.HELP,
            epilog=(EXAMPLES + "\n\n" if name == "render" else "") + EPILOG,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        command.add_arguments(p)
        _show_switch_defaults(p)
        p.set_defaults(handler=command.run)
        commands[name] = p
    parser.set_defaults(commands=commands)
    return parser, commands


def _show_switch_defaults(parser: argparse.ArgumentParser) -> None:
    """Every on/off switch says it is off unless given (options say their defaults themselves)."""
    for action in parser._actions:
        if isinstance(action, argparse._StoreTrueAction) and action.help and "default" not in action.help:
            action.help += " (default: off)"


class _TopLevelHelp(argparse.Action):
    """``skinrender --help``: the commands, then every option of render (the default command)."""

    def __init__(self, option_strings: list[str], dest: str, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: Any,
        option_string: str | None = None,
    ) -> None:
        render = parser.get_default("commands")["render"]
        top = parser.format_help().replace(parser.epilog or "", "").rstrip()
        print(top + "\n\nrender (the default command):\n" + render.format_help())
        parser.exit()
