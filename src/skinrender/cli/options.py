"""The option table on the command line: argparse arguments generated from the rows.

Arguments are collected as given (text), and only those given reach the namespace; turning them
into values and checking them is :meth:`RenderJob.from_options`'s job, so the command line checks
exactly what a manifest or a Python keyword is checked for.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Iterable
from typing import Any

from skinrender.errors import OptionError
from skinrender.options import GROUPS, Option, option, rows

# Explicit flag > environment > default; read here only (the command line is the one place).
ENVIRONMENT = {"backend": "SKINRENDER_BACKEND", "device": "SKINRENDER_DEVICE"}
_DEST = "opt_"  # namespace prefix of table options, apart from the commands' own arguments
# The epilog note of the commands whose MODEL may be left out.
DANCER_NOTE = 'Without MODEL the embedded dancer is used (animations "hip-hop", "rumba", "flair").'


def add_options(parser: argparse.ArgumentParser, names: Iterable[str] | None = None) -> None:
    """Add the rows called ``names`` (all rows for None) to ``parser``, grouped as the table groups them."""
    groups: dict[str, Any] = {}
    for row in rows(names):
        if row.group not in groups:
            groups[row.group] = parser if row.group == GROUPS[0] else parser.add_argument_group(row.group)
        _add(groups[row.group], row)


def _add(group: Any, row: Option) -> None:
    shown = _shown_default(row)
    help_text = row.help + (f" (default: {shown})" if shown and "default" not in row.help else "")
    help_text = help_text.replace("%", "%%")  # argparse formats help
    dest = _DEST + row.name
    if row.positional:
        group.add_argument(dest, nargs="?", metavar=row.metavar, help=help_text, default=argparse.SUPPRESS)
    elif row.bare is not None:
        group.add_argument(
            row.flag_name,
            dest=dest,
            metavar=row.metavar,
            help=help_text,
            default=argparse.SUPPRESS,
            nargs="?",
            const=row.bare,
        )
    elif row.flag:
        group.add_argument(row.flag_name, dest=dest, action="store_true", help=help_text, default=argparse.SUPPRESS)
    else:
        metavar = row.metavar or (
            "{" + ",".join(str(c) for c in row.choices) + "}" if row.choices else row.name.upper()
        )
        group.add_argument(
            row.flag_name,
            dest=dest,
            metavar=metavar,
            help=help_text,
            default=argparse.SUPPRESS,
            action="append" if row.repeat else "store",
        )


def _shown_default(row: Option) -> str:
    if row.flag:
        return "off"
    return "none" if row.default is None else str(row.default)


def given_options(args: argparse.Namespace) -> dict[str, Any]:
    """The table options given on the command line (row name -> text), with the environment's
    backend and device where the flags were not given."""
    given = {name[len(_DEST) :]: value for name, value in vars(args).items() if name.startswith(_DEST)}
    for name, variable in ENVIRONMENT.items():
        if name not in given and os.environ.get(variable):
            given[name] = os.environ[variable]
            _check_environment(name, variable, given[name])
    return given


def _check_environment(name: str, variable: str, value: str) -> None:
    try:
        option(name).convert(value)
    except OptionError as exc:
        raise OptionError(f"{variable}={value!r}: {exc.reason}") from None


def table_row(dest: str) -> Option | None:
    """The row an argument's ``dest`` was generated from; None for a command's own argument."""
    return option(dest[len(_DEST) :]) if dest.startswith(_DEST) else None
