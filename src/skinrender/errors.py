"""The one exception tree of skinrender, and the exit code of each branch.

::

    * SkinrenderError
      x InputError                    -> exit 2
        + InputFileError              a path that is missing, unreadable or not a regular file
        + GltfLoadError               not glTF/GLB, bad JSON, truncated chunk, missing or unsafe URI
        + GltfValidationError         carries issues: list of (json_path, message)
        + BvhLoadError                a BVH file that is malformed or truncated (carries the line)
        + UnsupportedFeatureError     an extensionsRequired entry skinrender does not implement
        + ResourceLimitError          the file asks for more than a configured limit allows
        + AnimationNotFoundError      carries name and the available clips
        + TimelineError               a timeline spec or file that cannot be used
        + OptionError                 an invalid option or combination of options
        + EnvironmentFileError        an environment map that cannot be read (missing, not HDR, not 2:1)
        + OutputExistsError           output files exist and neither --overwrite nor --skip-existing
        + OutputBusyError             another live process is writing the same output
      x RenderError                   -> exit 1
        + ContextCreationError        carries attempts: list of (backend, reason)
        + ShaderCompileError          carries file, defines and the driver log
      x OutputError                   -> exit 1   cannot write, missing encoder, disk full
      x Interrupted                   -> exit 130 SIGINT or SIGTERM during a render
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Literal

__all__ = [
    "AnimationNotFoundError",
    "BvhLoadError",
    "ContextCreationError",
    "EnvironmentFileError",
    "GltfLoadError",
    "GltfValidationError",
    "InputError",
    "InputFileError",
    "Interrupted",
    "OptionError",
    "OutputBusyError",
    "OutputError",
    "OutputExistsError",
    "RenderError",
    "ResourceLimitError",
    "ShaderCompileError",
    "SkinrenderError",
    "TimelineError",
    "UnsupportedFeatureError",
]

MAX_LISTED_ISSUES = 20
_UNSET = object()  # OptionError without a value (`None` can be the value given)


class SkinrenderError(Exception):
    """Base of every error skinrender raises on purpose.

    ``frames_published`` is what a render that failed had already published (whole frames of an
    image sequence stay on disk): set by :func:`skinrender.pipeline.run`, so a batch counts what
    is there, not 0.
    """

    exit_code = 1
    frames_published = 0


class InputError(SkinrenderError):
    """Bad input or usage: the user can fix it."""

    exit_code = 2


class InputFileError(InputError):
    """An input path that cannot be read as a file: missing, unreadable, or not a regular file
    (a FIFO, a device, a folder). Callers with their own error for a role (a model's
    :class:`GltfLoadError`) re-raise ``reason`` in it."""

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f"{path}: {reason}")
        self.path = path
        self.reason = reason


class GltfLoadError(InputError):
    """The file cannot be read as glTF at all."""

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f"{path}: {reason}")
        self.path = path
        self.reason = reason


class GltfValidationError(InputError):
    """The file parses but breaks the glTF rules skinrender relies on."""

    def __init__(self, path: str, issues: list[tuple[str, str]]) -> None:
        self.path = path
        self.issues = list(issues)
        shown = [f"  {where}: {what}" for where, what in self.issues[:MAX_LISTED_ISSUES]]
        hidden = len(self.issues) - len(shown)
        if hidden > 0:
            shown.append(f"  ... and {hidden} more")
        if len(self.issues) == 1:
            where, what = self.issues[0]
            message = f"{path}: {where}: {what}"
        else:
            message = f"{path}: {len(self.issues)} problems:\n" + "\n".join(shown)
        super().__init__(message)


class BvhLoadError(InputError):
    """The file cannot be read as BVH motion capture; ``line`` is where (1-based), None for the
    whole file."""

    def __init__(self, path: str, line: int | None, reason: str) -> None:
        super().__init__(f"{path}: {reason}" if line is None else f"{path}: line {line}: {reason}")
        self.path = path
        self.line = line
        self.reason = reason


class UnsupportedFeatureError(InputError):
    """The file needs something skinrender does not implement."""


class ResourceLimitError(InputError):
    """The file would make skinrender allocate more than a configured limit."""


class AnimationNotFoundError(InputError):
    """No clip of that name or index; the message lists the clips there are."""

    def __init__(self, name: str, path: str, available: list[tuple[int, str, float]]) -> None:
        import difflib

        self.name = name
        self.path = path
        self.available = list(available)
        lines = [f"animation {name!r} not found in {path}."]
        if available:
            lines.append(f"Available animations ({len(available)}):")
            # repr, like the hint below: a name is the file's text, control characters and all
            lines += [f"    {i:<3d}{n!r:<26s}{d:6.2f} s" for i, n, d in available]
            names = {n.lower(): n for _, n, _ in available}
            close = difflib.get_close_matches(name.lower(), list(names), n=1, cutoff=0.5)
            hint = f"Did you mean {names[close[0]]!r}? " if close else ""
            lines.append(f"  {hint}Animations can also be selected by index: --anim '#{available[-1][0]}'")
        else:
            lines.append("The file has no animations.")
        super().__init__("\n".join(lines))


class TimelineError(InputError):
    """A timeline spec or file that cannot be used."""


class OptionError(InputError):
    """An invalid option value or combination of options.

    ``option`` is the setting at fault by its row name (``"msaa"``) and ``value`` what was given;
    ``names`` are other settings the message mentions as ``{name}`` fields. Each front end spells
    them in its own words with :meth:`spelled`: ``--msaa 1`` on the command line, ``msaa = 1`` in
    a manifest, ``msaa=1`` from Python (``str()``).
    """

    def __init__(
        self, reason: str, option: str | None = None, value: object = _UNSET, names: tuple[str, ...] = ()
    ) -> None:
        self.reason = reason
        self.option = option
        self.value = value
        self.names = tuple(names)
        super().__init__(self.spelled("keyword"))

    def spelled(self, style: Spelling) -> str:
        """The message with option names as ``style`` writes them."""
        name = _SPELL_NAME[style]
        reason = self.reason.format(**{n: name(n) for n in self.names}) if self.names else self.reason
        if self.option is None:
            return reason
        head = name(self.option)
        if self.value is not _UNSET and self.value is not True:
            head += _SPELL_VALUE[style](self.value)
        return f"{head}: {reason}"


def _flag_name(name: str) -> str:
    return "MODEL" if name == "model" else "--" + name.replace("_", "-")


def _flag_value(value: object) -> str:
    if isinstance(value, float):
        return f" {value:g}"
    return " " + (value if isinstance(value, str) else json.dumps(value))


Spelling = Literal["flag", "key", "keyword"]
_SPELL_NAME: dict[str, Callable[[str], str]] = {"flag": _flag_name, "key": str, "keyword": str}
_SPELL_VALUE: dict[str, Callable[[object], str]] = {
    "flag": _flag_value,
    "key": lambda value: " = " + json.dumps(value, default=str),
    "keyword": lambda value: f"={value!r}",
}


class EnvironmentFileError(InputError):
    """An environment map file that cannot be used as image-based light."""

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f"{path}: {reason}")
        self.path = path
        self.reason = reason


class OutputExistsError(InputError):
    """Outputs exist and the user did not say whether to overwrite or skip them."""


class OutputBusyError(InputError):
    """Another live process holds the lock of the same output (see :mod:`skinrender.output.lock`)."""


class RenderError(SkinrenderError):
    """Rendering failed (context, shaders, driver)."""


class ContextCreationError(RenderError):
    """No OpenGL context could be created; lists each backend tried and why it failed."""

    INSTALL_HINT = (
        "Try: apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri   (software rendering via llvmpipe)\n"
        "  or: apt-get install libosmesa6   (then --backend osmesa)"
    )

    def __init__(self, attempts: list[tuple[str, str]]) -> None:
        self.attempts = list(attempts)
        width = max((len(b) for b, _ in attempts), default=0) + 1
        lines = ["no OpenGL context could be created:"]
        lines += [f"  {(b + ':'):<{width}} {reason}" for b, reason in attempts]
        lines.append("  " + self.INSTALL_HINT)
        super().__init__("\n".join(lines))


class ShaderCompileError(RenderError):
    """A shader permutation failed to compile or link."""

    def __init__(self, file: str, defines: dict[str, str], log: str) -> None:
        self.file = file
        self.defines = dict(defines)
        self.log = log
        shown = ", ".join(f"{k}={v}" for k, v in sorted(defines.items())) or "no defines"
        super().__init__(f"shader {file} ({shown}) failed to compile:\n{log.strip()}")


class OutputError(SkinrenderError):
    """Output could not be written."""


class Interrupted(SkinrenderError):
    """The render was stopped by SIGINT or SIGTERM."""

    exit_code = 130
