"""Command line: one module per command, each parsing its arguments and calling the library.

Exit codes: 0 success; 1 render or output failure (or `diff` found differences); 2 bad input or
usage; 130 interrupted (SIGINT/SIGTERM); 70 an internal error (a bug: please report it).
"""

from __future__ import annotations

import argparse
import difflib
import os
import signal
import sys
import traceback
from collections.abc import Mapping, Sequence
from typing import Any, NoReturn

from skinrender import __version__
from skinrender.cli import batch, completion, diff, info, pose, render, sheet
from skinrender.cli.streams import guarded_streams, open_closed_descriptors, printable_lines
from skinrender.errors import OptionError, SkinrenderError
from skinrender.terminal import leave

__all__ = ["build_parser", "entry", "main", "parse_arguments"]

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
130 interrupted (SIGINT, SIGTERM, SIGHUP), 70 internal error."""
OTHER_EXAMPLES = """\
examples of the other commands:
  skinrender info Fox.glb --json
  skinrender pose Fox.glb --anim Walk --time 0.3 --out pose.npz
  skinrender diff golden/ frames/ --json - | jq .passed
  skinrender batch turntables.toml --list
  skinrender sheet renders/ --out review/
  skinrender completion bash > ~/.local/share/bash-completion/completions/skinrender"""
USAGE = f"""\
usage: skinrender [render] [MODEL] [--anim NAME | --timeline SPEC] [--out PATH] [options]
       skinrender {{{",".join(name for name in COMMANDS if name != "render")}}} ...
try 'skinrender --help' for the commands and render options, 'skinrender COMMAND --help' for one command"""
TOP_USAGE = f"skinrender [COMMAND] [MODEL] [options] (commands: {', '.join(COMMANDS)})"


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; its exit code. Closed standard descriptors are opened on /dev/null before
    anything else opens a file, and text written to a stdout whose reader has left, or to a broken
    stderr, fails nothing (see :mod:`skinrender.cli.streams`)."""
    open_closed_descriptors()
    with guarded_streams():
        return _run(argv)


def entry() -> NoReturn:
    """The ``skinrender`` program (the console script and ``python -m skinrender``): :func:`main`,
    then exit with its code. An interrupted run leaves at once, its streams flushed
    (:func:`~skinrender.terminal.leave`): CPython ends a process whose KeyboardInterrupt once
    crossed its C layer by SIGINT at exit, whatever code the run returned, and a pipeline must see
    the 130 it was promised."""
    code = main()
    if code == EXIT_INTERRUPTED:
        leave(code)
    sys.exit(code)


def _run(argv: Sequence[str] | None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv:
        print(USAGE, file=sys.stderr)
        return 2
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
    also after a new flag is added.

    It records the flags declared on it and its groups as they are declared (:attr:`flags`), for
    "did you mean" and values that start with a dash, and gives a usage error in three lines: the
    command's one-line ``usage``, the error, and where the help is.
    """

    def __init__(self, *, usage_line: str | None = None, **kwargs: Any) -> None:
        self.flags: dict[str, bool] = {}  # every flag -> whether it takes one value
        self.usage_line = usage_line
        self._built = False  # the groups argparse makes for itself stay as they are
        super().__init__(allow_abbrev=False, **kwargs)
        self._built = True

    def add_argument(self, *names: str, **kwargs: Any) -> argparse.Action:
        return super().add_argument(*names, **_declared(self.flags, names, kwargs))

    def add_argument_group(self, *args: Any, **kwargs: Any) -> Any:
        group = super().add_argument_group(*args, **kwargs)
        return _DeclaringGroup(group, self.flags) if self._built else group

    def add_mutually_exclusive_group(self, **kwargs: Any) -> Any:
        return _DeclaringGroup(super().add_mutually_exclusive_group(**kwargs), self.flags)

    def error(self, message: str) -> NoReturn:
        # the message may quote any word given: escaped for the terminal
        self.exit(
            2, f"usage: {self.usage_line or self.prog}\nerror: {printable_lines(message)}\nsee '{self.prog} --help'\n"
        )


class _DeclaringGroup:
    """An argument group of a :class:`Parser` that records the flags added to it on the parser."""

    def __init__(self, group: Any, flags: dict[str, bool]) -> None:
        self._group, self._flags = group, flags

    def add_argument(self, *names: str, **kwargs: Any) -> argparse.Action:
        return self._group.add_argument(*names, **_declared(self._flags, names, kwargs))

    def add_mutually_exclusive_group(self, **kwargs: Any) -> _DeclaringGroup:
        return _DeclaringGroup(self._group.add_mutually_exclusive_group(**kwargs), self._flags)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._group, name)


def _declared(flags: dict[str, bool], names: Sequence[str], kwargs: dict[str, Any]) -> dict[str, Any]:
    """Record the flags ``names`` and whether they take one value (as declared: a table row's
    arguments come from its row, see :func:`~skinrender.cli.options.add_options`); ``kwargs``
    with every on/off switch saying it is off unless given."""
    action = kwargs.get("action", "store")
    for name in names:
        if name.startswith("-"):
            flags[name] = kwargs.get("nargs") is None and action in ("store", "append")
    text = kwargs.get("help")
    if action == "store_true" and text and "default" not in text:
        kwargs = {**kwargs, "help": text + " (default: off)"}
    return kwargs


def parse_arguments(argv: list[str]) -> argparse.Namespace:
    """Parse ``argv``: a command and its arguments, or render's arguments without the command
    (``skinrender [MODEL] --anim A``). A first word that looks like a mistyped command rather
    than a model (:func:`_mistyped_command`), and an unknown flag, get "did you mean", exit 2."""
    parser, commands = _parsers()
    if argv and argv[0] not in commands and argv[0] not in parser.flags:
        close = _mistyped_command(argv[0])
        if close is not None:
            parser.error(f"unknown command '{argv[0]}' (did you mean '{close}'?)")
        argv = ["render", *argv]
    if argv and argv[0] in commands:
        argv = _attach_dash_values(argv, commands[argv[0]].flags)
    args, unknown = parser.parse_known_args(argv)
    if unknown:
        command = commands[args.command]
        hints = []
        for word in unknown:
            flag = word.split("=")[0] if word.startswith("-") else None
            near = difflib.get_close_matches(flag, list(command.flags), n=1) if flag else []
            hints.append(f"{word} (did you mean {near[0]}?)" if near else word)
        command.error("unrecognized arguments: " + " ".join(hints))
    return args


def _mistyped_command(word: str) -> str | None:
    """The command ``word`` is a typo of, or None when it is taken for render's MODEL: a word
    that is a path (it exists, or holds a separator or an extension) or is like no command."""
    if word.startswith("-") or "/" in word or os.sep in word or "." in word or os.path.lexists(word):
        return None
    close = difflib.get_close_matches(word, list(COMMANDS), n=1)
    return close[0] if close else None


def _attach_dash_values(argv: list[str], flags: Mapping[str, bool]) -> list[str]:
    """``--camera -2,1,3`` and ``--front -z`` as ``--camera=-2,1,3``: argparse takes a value that
    starts with one dash for a flag and stops, so such a value is attached to the option before it
    when that takes one value (``flags``: :attr:`Parser.flags`); never a known flag, never a word
    starting with ``--``."""
    out: list[str] = []
    for word in argv:
        if (
            out
            and flags.get(out[-1], False)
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


def _parsers() -> tuple[Parser, dict[str, Parser]]:
    parser = Parser(
        prog="skinrender",
        usage_line=TOP_USAGE,
        description="Headless renderer for glTF 2.0 skinned characters. Without a COMMAND, the arguments are "
        "those of render (its options are listed below).",
        epilog=OTHER_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        add_help=False,
    )
    parser.add_argument(
        "-h", "--help", action=_TopLevelHelp, help="show this help (the commands and the render options) and exit"
    )
    parser.add_argument(
        "-V", "--version", action="version", version=f"skinrender {__version__}", help="show the version and exit"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    commands: dict[str, Parser] = {}
    for name, command in COMMANDS.items():
        p = sub.add_parser(
            name,
            help=command.HELP,
            description=command.HELP,
            usage_line=f"skinrender {name} {command.USAGE}",
            epilog=command.EPILOG + "\n\n" + EPILOG,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        p.add_argument("--debug", action="store_true", help="show tracebacks for errors")
        command.add_arguments(p)
        p.set_defaults(handler=command.run)
        commands[name] = p
    parser.set_defaults(commands=commands)
    return parser, commands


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
        print(top + "\n\nrender (the default command):\n" + render.format_help() + "\n" + (parser.epilog or ""))
        parser.exit()
