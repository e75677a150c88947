"""`skinrender completion {bash,zsh}`: a shell completion script, generated from the parsers.

Where the words come from. The commands, and each command's flags, are read from the built
parsers: the option table knows neither which of its rows a command takes (``pose`` the input
rows, ``diff`` only ``--limit``) nor a command's own arguments (``pose --time``, ``batch
--workers``), and the parsers hold both, generated from the table and each command's
``add_arguments``. argparse has no public list of a parser's arguments, so ``_actions`` is read,
in :func:`_arguments` only. A table row's choices and repetition come from its row (argparse is
not given choices: :meth:`RenderJob.from_options` checks values, as for manifests). So a new row,
or a new argument of a command, is completed without editing this module.

What a value completes to: its choices (``--shade``, ``--backend``, ``--progress``); folder names
when its metavar is DIR; file names when its metavar names a file (MODEL, PATH, FILE, MANIFEST,
SPEC|FILE, or a file name such as RUN.JSON), and for every positional argument (the commands take
models, images, folders and manifests there); nothing otherwise (numbers, sizes, names).

The scripts hold these words as generated and run no program on TAB, so completing is instant.
Clip names for ``--anim`` are not completed: that needs loading the model on every TAB.
"""

from __future__ import annotations

import argparse
import re
import textwrap
from dataclasses import dataclass
from typing import Any

from skinrender.cli.options import table_row

__all__ = ["SHELLS", "Argument", "arguments", "bash_script", "script", "zsh_script"]

HELP = "print a bash or zsh completion script"
USAGE = "{bash,zsh}"
EPILOG = """\
examples:
  skinrender completion bash > ~/.local/share/bash-completion/completions/skinrender
  skinrender completion zsh > ~/.zfunc/_skinrender"""
SHELLS = ("bash", "zsh")
_FILE_METAVARS = {"FILE", "PATH", "MODEL", "MANIFEST"}
_FILE_NAME = re.compile(r"^\w+\.\w+$")  # RUN.JSON, DIFF.png


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("shell", choices=SHELLS, help="the shell to complete for")


def run(args: argparse.Namespace) -> int:
    from skinrender.cli import build_parser

    print(script(args.shell, build_parser()), end="")
    return 0


@dataclass(frozen=True)
class Argument:
    """One argument of a command, as completion sees it.

    Attributes
    ----------
    flags : its option strings; empty for a positional argument
    help : its help line, without the shown default
    metavar : what its value is called (``PATH``, ``DIR``, ``NAME``)
    nargs : argparse's: 0 a switch, None one value, ``"?"`` an optional value, ``"+"`` several
    choices : the values it takes, when it names them
    repeat : it may be given more than once
    """

    flags: tuple[str, ...]
    help: str
    metavar: str
    nargs: Any
    choices: tuple[str, ...] = ()
    repeat: bool = False

    @property
    def value(self) -> str:
        """What its value completes to: ``choices``, ``dirs``, ``files`` or ``""`` (nothing)."""
        if self.choices:
            return "choices"
        if self.metavar == "DIR":
            return "dirs"
        if not self.flags or any(p in _FILE_METAVARS or _FILE_NAME.match(p) for p in self.metavar.split("|")):
            return "files"
        return ""


def arguments(parser: argparse.ArgumentParser) -> dict[str, tuple[Argument, ...]]:
    """The arguments of each command of ``parser`` (as :func:`skinrender.cli.build_parser`
    makes it), and under ``""`` the flags of the top level (``--help``, ``--version``)."""
    commands: dict[str, argparse.ArgumentParser] = parser.get_default("commands")
    found = {"": tuple(a for a in _arguments(parser) if a.flags)}  # not the COMMAND word
    found.update((name, _arguments(command)) for name, command in commands.items())
    return found


def _arguments(parser: argparse.ArgumentParser) -> tuple[Argument, ...]:
    found = []
    for action in parser._actions:
        row = table_row(action.dest)
        text = re.sub(r"\s*\(default: [^)]*\)$", "", (action.help or "").replace("%%", "%"))
        if row is None:
            metavar, choices, repeat = str(action.metavar or action.dest.upper()), action.choices or (), False
        else:  # argparse holds a row's choices as its metavar only
            metavar, choices, repeat = row.metavar or row.name.upper(), row.choices, row.repeat
        found.append(
            Argument(
                flags=tuple(action.option_strings),
                help=text,
                metavar=metavar,
                nargs=action.nargs,
                choices=tuple(str(c) for c in choices),
                repeat=repeat,
            )
        )
    return tuple(found)


def script(shell: str, parser: argparse.ArgumentParser) -> str:
    """The completion script for ``shell`` (one of :data:`SHELLS`)."""
    if shell == "bash":
        return bash_script(arguments(parser))
    commands: dict[str, argparse.ArgumentParser] = parser.get_default("commands")
    return zsh_script(arguments(parser), {name: command.description or "" for name, command in commands.items()})


# -- bash -----------------------------------------------------------------------------------------

_BASH = """\
# bash completion for skinrender, generated by `skinrender completion bash` from its options.
# Install: skinrender completion bash > ~/.local/share/bash-completion/completions/skinrender

_skinrender_add() {  # COMPREPLY gets the lines of stdin: a file name with spaces stays one word
    local line
    while IFS= read -r line; do COMPREPLY+=("$line"); done
}

_skinrender_files() {  # file names (-d: folder names) starting with $2
    compopt -o filenames 2>/dev/null  # a slash after folders, special characters quoted
    _skinrender_add < <(compgen "$1" -- "$2")
}

_skinrender() {
    local cur=${COMP_WORDS[COMP_CWORD]} flag="" command=render
    COMPREPLY=()
    (( COMP_CWORD > 1 )) && flag=${COMP_WORDS[COMP_CWORD-1]}
    # bash splits `--shade=lit` at the `=`: complete the value of the flag before it
    if [[ $cur == "=" ]]; then
        cur=""
    elif [[ $flag == "=" ]] && (( COMP_CWORD > 2 )); then
        flag=${COMP_WORDS[COMP_CWORD-2]}
    fi
    if (( COMP_CWORD == 1 )); then
        if [[ $cur == -* ]]; then
            _skinrender_add < <(compgen -W %(first_flags)s -- "$cur")
        else  # a command, or MODEL: without a command the arguments are render's
            _skinrender_add < <(compgen -W %(commands)s -- "$cur")
            _skinrender_files -f "$cur"
        fi
        return 0
    fi
    case ${COMP_WORDS[1]} in
        %(command_pattern)s) command=${COMP_WORDS[1]} ;;
    esac
    case "$command $flag" in
%(values)s
        *)
            if [[ $cur == -* ]]; then
                case $command in
%(flags)s
                esac
            else
                case $command in
%(positionals)s
                esac
            fi
            ;;
    esac
    return 0
}

complete -F _skinrender skinrender
"""


def bash_script(commands: dict[str, tuple[Argument, ...]]) -> str:
    """The bash script for ``commands`` (as :func:`arguments` gives them): a ``_skinrender``
    function for ``complete -F``, reading ``COMP_WORDS`` and ``COMP_CWORD``."""
    names = [name for name in commands if name]
    values: dict[str, list[str]] = {}  # what to run -> the "command --flag" words it completes
    flags: list[str] = []
    positionals: dict[str, list[str]] = {}  # what to run -> the commands whose positionals it completes
    for name in names:
        for argument in commands[name]:
            if argument.flags and argument.nargs not in (0, "?"):
                values.setdefault(_bash_reply(argument), []).extend(f'"{name} {flag}"' for flag in argument.flags)
        flags.append(f'{name}) _skinrender_add < <(compgen -W {_words(_flags(commands[name]))} -- "$cur") ;;')
        first = next((a for a in commands[name] if not a.flags), None)
        if first is not None:
            positionals.setdefault(_bash_reply(first), []).append(name)
    # free text last: the branches that offer something come first to read
    cases = [
        f"{' | '.join(patterns)})\n    {reply or ':  # free text: nothing to offer'}\n    ;;"
        for reply, patterns in sorted(values.items(), key=lambda item: not item[0])
    ]
    return _BASH % {
        "first_flags": _words(_first_flags(commands)),
        "commands": _words(names),
        "command_pattern": "|".join(names),
        "values": _indent(cases, 8),
        "flags": _indent(flags, 20),
        "positionals": _indent([f"{'|'.join(c)}) {reply} ;;" for reply, c in positionals.items()], 20),
    }


def _bash_reply(argument: Argument) -> str:
    """The bash line that completes ``argument``'s value from ``$cur`` (empty: nothing to offer)."""
    kind = argument.value
    if kind == "choices":
        return f'_skinrender_add < <(compgen -W {_words(argument.choices)} -- "$cur")'
    if kind:
        return f'_skinrender_files {"-d" if kind == "dirs" else "-f"} "$cur"'
    return ""


def _first_flags(commands: dict[str, tuple[Argument, ...]]) -> list[str]:
    """The flags of the first word: render's (the default command) and the top level's others."""
    render = _flags(commands["render"])
    return render + [flag for flag in _flags(commands[""]) if flag not in render]


def _flags(arguments: tuple[Argument, ...]) -> list[str]:
    return [flag for argument in arguments for flag in argument.flags]


def _words(words: list[str] | tuple[str, ...]) -> str:
    """``words`` as one shell word (for ``compgen -W``)."""
    return _quote(" ".join(words))


def _indent(lines: list[str], spaces: int) -> str:
    return textwrap.indent("\n".join(lines), " " * spaces)


# -- zsh ------------------------------------------------------------------------------------------

_ZSH = """\
#compdef skinrender
# zsh completion for skinrender, generated by `skinrender completion zsh` from its options.
# Install: skinrender completion zsh > "${fpath[1]}/_skinrender" (a folder on $fpath), then compinit

%(functions)s

_skinrender() {
    local -a commands=(
%(commands)s
    )
    if (( CURRENT == 2 )) && [[ $PREFIX != -* ]]; then
        # a command, or MODEL: without a command the arguments are render's
        _describe -t commands 'skinrender command' commands
        _files
        return
    fi
    case $words[2] in
        %(command_pattern)s)
            local command=$words[2]
            shift words
            (( CURRENT-- ))
            curcontext="${curcontext%%:*:*}:skinrender-$command:"
            _skinrender_$command
            ;;
        *)
            if (( CURRENT == 2 )); then
                _skinrender_render %(top_flags)s
            else
                _skinrender_render
            fi
            ;;
    esac
}

if [[ $funcstack[1] == _skinrender ]]; then
    _skinrender "$@"  # autoloaded from $fpath: complete now
else
    compdef _skinrender skinrender  # sourced
fi
"""


def zsh_script(commands: dict[str, tuple[Argument, ...]], helps: dict[str, str]) -> str:
    """The zsh script for ``commands`` (as :func:`arguments` gives them; ``helps``: each one's
    description): a ``#compdef skinrender`` file for a folder on ``$fpath`` (or to source after
    ``compinit``), one ``_arguments`` function per command."""
    names = [name for name in commands if name]
    render = set(_flags(commands["render"]))
    functions = []
    for name in names:
        specs = " \\\n        ".join(_zsh_specs(commands[name]))
        functions.append(f'_skinrender_{name}() {{\n    _arguments -S "$@" \\\n        {specs}\n}}')
    return _ZSH % {
        "functions": "\n\n".join(functions),
        "commands": "\n".join(" " * 8 + _quote(f"{name}:{helps.get(name, '')}") for name in names),
        "command_pattern": "|".join(names),
        # at the first word, `skinrender --version` too
        "top_flags": " ".join(_zsh_specs(tuple(a for a in commands[""] if not set(a.flags) & render))),
    }


def _zsh_specs(arguments: tuple[Argument, ...]) -> list[str]:
    """The ``_arguments`` specs of ``arguments``, each one quoted word."""
    specs = []
    for argument in arguments:
        action = _zsh_action(argument)
        message = argument.metavar.replace(":", "\\:")
        if not argument.flags:
            prefix = "*" if argument.nargs in ("+", "*") else ":" if argument.nargs == "?" else ""
            specs.append(_quote(f"{prefix}:{message}:{action}"))
            continue
        text = re.sub(r"([\[\]\\])", r"\\\1", argument.help)
        for flag in argument.flags:
            if argument.nargs == 0:
                spec = f"{flag}[{text}]"
            elif argument.nargs == "?":
                spec = f"{flag}=-[{text}]::{message}:{action}"
            else:
                spec = f"{flag}=[{text}]:{message}:{action}"
            specs.append(_quote(("*" if argument.repeat else "") + spec))
    return specs


def _zsh_action(argument: Argument) -> str:
    kind = argument.value
    if kind == "choices":
        return "(" + " ".join(re.sub(r"([\s()\\'\"])", r"\\\1", c) for c in argument.choices) + ")"
    return {"files": "_files", "dirs": "_files -/"}.get(kind, " ")


def _quote(text: str) -> str:
    """``text`` as one single-quoted shell word."""
    return "'" + text.replace("'", "'\\''") + "'"
