"""What the bundled ffmpeg can encode, asked once per process, and the check of a video job against it.

A video's codec, preset and pixel format are checked when the job is planned (a render, its
``--dry-run``, a batch manifest), so a typo fails in one line before any frame is rendered, not
in ffmpeg's log after the first one. ffmpeg is asked which video encoders it has
(``-encoders``) and, for the chosen encoder, its pixel formats and ``-preset`` values
(``-h encoder=NAME``); both answers are cached per ffmpeg path. Which codecs each container takes
is a table (:data:`CONTAINER_CODECS`): ffmpeg prints a muxer's default codec, not the codecs it
accepts.

Presets: a ``preset`` is passed to any encoder and checked against the values the encoder
names (``h264_nvenc``: p1 ... p7, slow, ...), its numeric range (``libsvtav1``: -2 to 13), or,
for x264 and x265, whose values ffmpeg does not print, their documented names. An encoder
without a ``-preset`` option (VP9, ProRes, GIF, mpeg4) refuses one: it would be ignored silently.

When ffmpeg cannot be asked (not found, or it does not answer within :data:`QUERY_SECONDS`),
nothing is refused here; the writer then reports what ffmpeg says.
"""

from __future__ import annotations

import difflib
import functools
import os
import re
import signal
import subprocess
from collections.abc import Mapping
from dataclasses import dataclass

from skinrender.errors import OptionError
from skinrender.options import whole_number

__all__ = ["CONTAINER_CODECS", "DEFAULT_CODECS", "Encoder", "check_encoding", "encoder", "video_encoders"]

# The codecs (ffmpeg codec ids: any encoder of them) or encoders (that one only) each container
# takes as the writer writes it. .mov is written as ProRes 4444 with prores_ks's own profile
# name, which the other ProRes encoders refuse.
CONTAINER_CODECS: Mapping[str, tuple[str, ...]] = {
    "mp4": ("h264", "hevc", "av1", "vp9", "mpeg4", "mpeg2video", "mpeg1video", "mjpeg"),
    "webm": ("vp8", "vp9", "av1"),
    "gif": ("gif",),
    "mov": ("prores_ks",),
}
DEFAULT_CODECS: Mapping[str, str] = {"mp4": "libx264", "webm": "libvpx-vp9", "gif": "gif", "mov": "prores_ks"}
# x264 and x265 take these names (or their index), which ffmpeg's help does not list.
_X264_PRESETS = (
    *("ultrafast", "superfast", "veryfast", "faster", "fast"),
    *("medium", "slow", "slower", "veryslow", "placebo"),
)
_DOCUMENTED_PRESETS = {"libx264": _X264_PRESETS, "libx264rgb": _X264_PRESETS, "libx265": _X264_PRESETS}
QUERY_SECONDS = 10.0  # one ffmpeg query; a healthy one answers in milliseconds
_SHOWN = 8  # encoders listed in a message

_ENCODER_LINE = re.compile(r"^\s*V\S{5}\s+(?P<name>\S+)\s+(?P<text>.*)$")
_CODEC_OF = re.compile(r"\(codec (\S+)\)\s*$")
_PRESET_LINE = re.compile(r"^\s+-preset\s+<\w+>")
_RANGE = re.compile(r"\(from (-?\d+) to (-?\d+)\)")
_CONSTANT_LINE = re.compile(r"^\s{4,}(?P<name>[^\s-]\S*)\s+(?:-?\d+\s+)?E")


@dataclass(frozen=True)
class Encoder:
    """One video encoder as ffmpeg describes it.

    Attributes
    ----------
    name : the ``-c:v`` name (``libx264``)
    codec : the codec id it writes (``h264``)
    pixel_formats : the pixel formats it takes; None when ffmpeg does not say
    has_preset : it has a ``-preset`` option
    presets : the preset values it names (empty: free text, or only numbers)
    preset_range : the numeric preset range, inclusive; None when presets are not numbers
    """

    name: str
    codec: str
    pixel_formats: tuple[str, ...] | None = None
    has_preset: bool = False
    presets: tuple[str, ...] = ()
    preset_range: tuple[int, int] | None = None

    def takes_preset(self, value: str) -> bool:
        """Whether ``value`` is a preset this encoder knows (any text when ffmpeg cannot tell)."""
        if not self.has_preset:
            return False
        if value in self.presets:
            return True
        if self.preset_range is not None:
            lo, hi = self.preset_range
            number = whole_number(value, signed=True)
            return number is not None and lo <= number <= hi
        return not self.presets


def _ask(ffmpeg: str, *arguments: str) -> str | None:
    """ffmpeg's answer to ``arguments`` (stdout), or None when it cannot be had in time.

    ffmpeg runs in its own session, and on a timeout or an interruption its whole process group
    is killed: nothing it started can keep the pipe open and the caller waiting.
    """
    try:
        process = subprocess.Popen(
            [ffmpeg, "-hide_banner", *arguments],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
    except OSError:
        return None
    try:
        out, _ = process.communicate(timeout=QUERY_SECONDS)
    except subprocess.TimeoutExpired:
        _kill_group(process)
        return None
    except BaseException:
        _kill_group(process)
        raise
    return out.decode("utf-8", "replace") if process.returncode == 0 else None


def _kill_group(process: subprocess.Popen) -> None:
    """Kill ``process``'s group (it leads its own session) and reap it."""
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except OSError:
        process.kill()
    process.communicate()


@functools.cache
def video_encoders(ffmpeg: str) -> Mapping[str, str] | None:
    """Every video encoder of ``ffmpeg``: name -> codec id; None when ffmpeg cannot be asked."""
    text = _ask(ffmpeg, "-encoders")
    if text is None:
        return None
    found = {}
    for line in text.splitlines():
        match = _ENCODER_LINE.match(line)
        if match and match["name"] != "=":  # the legend's "V..... = Video"
            codec = _CODEC_OF.search(match["text"])
            found[match["name"]] = codec.group(1) if codec else match["name"]
    return found or None  # no list at all: not an ffmpeg that can be asked


@functools.cache
def encoder(ffmpeg: str, name: str, codec: str) -> Encoder | None:
    """The pixel formats and presets of encoder ``name`` (of ``codec``), from ``ffmpeg -h
    encoder=NAME``; None when ffmpeg cannot be asked."""
    text = _ask(ffmpeg, "-h", f"encoder={name}")
    if text is None:
        return None
    formats = None
    has_preset, presets, preset_range = False, list(_DOCUMENTED_PRESETS.get(name, ())), None
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if "Supported pixel formats:" in line:
            formats = tuple(line.split(":", 1)[1].split())
        if _PRESET_LINE.match(line) and not has_preset:
            has_preset = True
            bounds = _RANGE.search(line)
            if bounds:
                preset_range = (int(bounds.group(1)), int(bounds.group(2)))
            for constant in lines[i + 1 :]:
                named = _CONSTANT_LINE.match(constant)
                if named is None:
                    break
                presets.append(named["name"])
    if name in _DOCUMENTED_PRESETS:
        preset_range = (0, len(_X264_PRESETS) - 1)
    return Encoder(name, codec, formats, has_preset, tuple(presets), preset_range)


def check_encoding(
    ffmpeg: str, fmt: str, codec: str | None, preset: str | None, pixel_format: str, alpha: bool = False
) -> None:
    """Raise OptionError unless ``ffmpeg`` can write a ``fmt`` video with ``codec`` (None: the
    container's default), ``preset`` (None: the encoder's own) and ``pixel_format`` (the one the
    writer asks for; ``alpha``: because the background is transparent).

    Nothing is refused when ffmpeg cannot be asked (see the module docstring).
    """
    encoders = video_encoders(ffmpeg)
    if encoders is None:
        return
    name = codec or DEFAULT_CODECS[fmt]
    allowed = CONTAINER_CODECS[fmt]
    # the default first, then library (software) encoders, then hardware ones
    fitting = sorted(
        (e for e, c in encoders.items() if e in allowed or c in allowed),
        key=lambda e: (e != DEFAULT_CODECS[fmt], not e.startswith("lib")),
    )
    if name not in encoders:
        close = difflib.get_close_matches(name, list(encoders), n=1)
        hint = f" (did you mean {close[0]}?)" if close else ""
        raise OptionError(
            f"this ffmpeg has no video encoder of that name{hint}; for .{fmt} it has {_listed(fitting)}",
            option="codec",
            value=name,
        )
    made = encoders[name]
    if name not in allowed and made not in allowed:
        holders = [f".{other}" for other, codecs in CONTAINER_CODECS.items() if name in codecs or made in codecs]
        elsewhere = f", or write {' or '.join(holders)}" if holders else ""
        raise OptionError(
            f".{fmt} cannot hold {made} video; use {_listed(fitting)}{elsewhere}", option="codec", value=name
        )
    found = encoder(ffmpeg, name, made)
    if found is None:
        return
    if found.pixel_formats is not None and pixel_format not in found.pixel_formats:
        raise OptionError(
            f"{name} cannot encode {pixel_format}, the pixel format of .{fmt} video"
            f"{' with a transparent background' if alpha else ''}; use {DEFAULT_CODECS[fmt]}"
            f"{', or an opaque {background}' if alpha else ''}",
            option="codec",
            value=name,
            names=("background",) if alpha else (),
        )
    if preset is not None and not found.takes_preset(preset):
        if not found.has_preset:
            raise OptionError(f"{name} has no speed presets; leave it out", option="preset", value=preset)
        numbers = "" if found.preset_range is None else "a number from {} to {}".format(*found.preset_range)
        shown = numbers
        if found.presets:
            shown = f"one of {', '.join(found.presets)}" + (f" (or {numbers})" if numbers else "")
        raise OptionError(f"{name} takes {shown}", option="preset", value=preset)


def _listed(names: list[str]) -> str:
    """Up to ``_SHOWN`` encoder names, for a message."""
    if not names:
        return "no encoder"
    more = ", ..." if len(names) > _SHOWN else ""
    return ", ".join(names[:_SHOWN]) + more
