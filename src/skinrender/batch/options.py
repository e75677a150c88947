"""Manifest keys -> RenderJob, through the render command's own argparse options.

A manifest accepts every render option by its long name without dashes (``frame_range`` or
``frame-range`` for ``--frame-range``; ``true`` for a flag). Each value is turned back into the
command-line words the option takes and parsed by the same parser ``skinrender render`` uses, so
types, choices and mutually exclusive options behave exactly as on the command line, and
:func:`skinrender.cli.job_from_args` does the rest of the checking.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from dataclasses import replace

from skinrender.errors import OptionError
from skinrender.job import RenderJob

# Run-level settings belong to `skinrender batch` itself, not to one job.
BATCH_LEVEL = {"quiet": "--quiet", "report": "--report"}


class _RaisingParser(argparse.ArgumentParser):
    """argparse reports bad values by exiting; a manifest check must raise instead."""

    def error(self, message: str):
        raise OptionError(message)


def _render_parser() -> _RaisingParser:
    from skinrender.cli import add_render_options

    parser = _RaisingParser(add_help=False, allow_abbrev=False)
    add_render_options(parser)
    return parser


class RenderOptions:
    """The render options of ``skinrender render``, keyed by their manifest names."""

    def __init__(self) -> None:
        self._parser = _render_parser()
        self._actions = {
            a.option_strings[0][2:].replace("-", "_"): a
            for a in self._parser._actions
            if a.option_strings and a.option_strings[0].startswith("--")
        }
        # Which keys exclude each other (--frames/--duration/--loops, ...): a job's choice
        # replaces the default's rather than clashing with it.
        self._rivals: dict[str, set[str]] = {}
        for group in self._parser._mutually_exclusive_groups:
            names = {n for n, a in self._actions.items() if a in group._group_actions}
            for name in names:
                self._rivals[name] = names - {name}

    def key(self, raw: str) -> str:
        """The canonical name of a manifest key; OptionError when no render option has it."""
        name = raw.replace("-", "_")
        if name in BATCH_LEVEL:
            raise OptionError(f"key {raw!r} is a batch setting; pass {BATCH_LEVEL[name]} to `skinrender batch`")
        if name not in self._actions:
            raise OptionError(f"unknown key {raw!r} (not a render option; see `skinrender render --help`)")
        return name

    def merge(self, defaults: Mapping[str, object], job: Mapping[str, object]) -> dict[str, object]:
        """``job`` over ``defaults`` (both with canonical keys); a job key drops its rivals' defaults."""
        merged = dict(defaults)
        for name, value in job.items():
            for rival in self._rivals.get(name, ()):
                merged.pop(rival, None)
            merged[name] = value
        return merged

    def words(self, name: str, value: object) -> list[str]:
        """The command-line words for one key; OptionError naming the key for a wrong type."""
        action = self._actions[name]
        flag = action.option_strings[0]
        if action.nargs == 0:  # store_true flags
            if not isinstance(value, bool):
                raise OptionError(f"key {name!r}: expected true or false, got {value!r}")
            return [flag] if value else []
        if isinstance(action, argparse._AppendAction):  # --limit NAME=N, given as a table or a list
            items = [f"{k}={v}" for k, v in value.items()] if isinstance(value, Mapping) else value
            if not isinstance(items, list):
                raise OptionError(f"key {name!r}: expected a table or a list of NAME=N, got {value!r}")
            return [word for item in items for word in (flag, str(item))]
        if isinstance(value, (bool, list, dict)):
            raise OptionError(f"key {name!r}: expected a single value, got {value!r}")
        return [flag, str(value)]

    def parse(self, options: Mapping[str, object]) -> argparse.Namespace:
        """Parse canonical key/values as the render command would; errors name the key."""
        argv: list[str] = []
        for name, value in options.items():
            words = self.words(name, value)
            try:
                self._parser.parse_args(words)
            except OptionError as exc:
                raise OptionError(f"key {name!r}: {exc}") from None
            argv += words
        return self._parser.parse_args(argv)


def build_job(options: RenderOptions, values: Mapping[str, object], model: str | None,
              timeline: str | None) -> RenderJob:
    """A RenderJob from merged manifest values (canonical keys) for one model and timeline."""
    from skinrender.cli import job_from_args

    namespace = options.parse(values)
    namespace.model = model
    namespace.anim = None
    namespace.timeline = timeline
    job = job_from_args(namespace)
    if "device" not in values:
        # Unset here, the device is chosen where the job runs ($SKINRENDER_DEVICE of that node).
        job = replace(job, device=None)
    return job
