"""Output writers behind one interface: PNG / EXR sequences and mp4 / webm / gif / mov video.

::

    target = parse_target(job.output.path, frame_count=len(all_frames))
    todo = plan_outputs(target, all_frames, job.output.existing)
    with open_writer(target, fps=30, width=640, height=480, alpha=False, spec=job.output,
                     frames=(min(todo), max(todo)), count=len(todo)) as writer:
        for i in todo:
            writer.write(i, frame_as(writer.wants))

Encoders are imported only by the writer that needs them (OpenEXR for .exr, ffmpeg for video),
and nothing here imports moderngl. Every file is written through :mod:`skinrender.atomic`, and
a writer holds its output's lock (:mod:`skinrender.output.lock`) from open to close.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from fractions import Fraction
from functools import partial
from typing import Any, Literal, Protocol

import numpy as np

from skinrender.colour import linear_to_srgb, parse_colour, srgb_to_linear, to_srgb8
from skinrender.job import OutputSpec
from skinrender.output.front import exr_attributes, png_text
from skinrender.output.targets import Target, parse_target, plan_outputs

__all__ = [
    "ALPHA_FORMATS",
    "FrameWriter",
    "Target",
    "alpha_warning",
    "linear_to_srgb",
    "open_writer",
    "parse_colour",
    "parse_target",
    "plan_outputs",
    "srgb_to_linear",
    "to_srgb8",
]


class FrameWriter(Protocol):
    """What :func:`open_writer` returns.

    Attributes
    ----------
    wants : "srgb8" or "linear"
        "srgb8": frames are (H, W, 4) uint8, sRGB, straight alpha (PNG, video).
        "linear": frames are (H, W, 4) float32, linear, premultiplied alpha, plus depth (EXR).
    encode_seconds : float
        Time spent encoding so far (for the run report).
    published : int
        Frames of this run now under their final names (what the run reports it wrote); after an
        interruption, those kept whole.
    kept : int
        Frames not published because ``"skip"`` found a finished output there and kept it.
    """

    wants: Literal["srgb8", "linear"]
    encode_seconds: float
    published: int
    kept: int

    def write(self, index: int, rgba: np.ndarray, depth: np.ndarray | None = None) -> None:
        """Write frame ``index`` (its number in the whole render); depth is (H, W) float32 (1e10 where empty)."""

    def close(self) -> None:
        """Finish cleanly; raises OutputError if any frame could not be written."""

    def __enter__(self) -> FrameWriter: ...

    def __exit__(self, exc_type, exc, tb) -> bool:
        """On an exception (KeyboardInterrupt too): keep only whole frames / a playable video."""


ALPHA_FORMATS = ("png", "exr", "webm", "gif", "mov")  # keep a transparent background (gif: 1 bit)


def alpha_warning(target: Target, alpha: bool) -> str | None:
    """Why ``target`` will not keep the transparent background that ``alpha`` asks for, or None."""
    if not alpha or target.format in ALPHA_FORMATS:
        return None
    kept = ", ".join(f".{f}" for f in ALPHA_FORMATS)
    return (
        f"the background is transparent, but .{target.format} has no alpha channel: {target.path} is written "
        f"opaque, over black; write {kept} to keep the alpha"
    )


def open_writer(
    target: Target,
    *,
    fps: float | Fraction,
    width: int,
    height: int,
    alpha: bool,
    spec: OutputSpec,
    frames: tuple[int, int] | None = None,
    exr_header: Callable[[int], Mapping[str, Any]] | None = None,
    count: int | None = None,
    front: int | None = None,
) -> FrameWriter:
    """Open the writer for ``target``.

    Parameters
    ----------
    target : Target
        From :func:`parse_target`; its folder and missing parents are created (and removed
        again if the writer fails before anything is in them).
    fps : float or Fraction
        Frames per second; video stores it exactly (23.976 is stored as 24000/1001).
    width, height : int
        Frame size in pixels.
    alpha : bool
        Keep the alpha channel (PNG RGBA, mov/webm with alpha); False writes opaque RGB.
    spec : OutputSpec
        crf, preset, codec (video), exr_float, exr_depth (EXR), pad (odd sizes for mp4), and
        ``existing``, the policy each file is published under (under ``"skip"`` an unfinished
        existing output is replaced: :func:`~skinrender.output.completeness.publish_policy`).
    frames : (first, last), optional
        The frame numbers this writer will write. An image sequence locks only that range (the
        chunks of one batch job write disjoint ranges of a sequence at once); without it, an
        image sequence takes no lock. A video always locks the whole file.
    count : int, optional
        How many frames will be written; a video records it, so that one left incomplete by an
        interruption is recognised (:mod:`skinrender.output.completeness`).
    exr_header : frame index -> more EXR header attributes (exr.camera_header); other formats
        ignore it.
    front : int, optional
        The frame that faces the model's front (a turntable's), by its index in the render as
        ``write`` numbers frames; recorded in the output (:mod:`skinrender.output.front`): in a
        video (one with ``count``) as its place in the file, counted from ``frames[0]``.

    Raises
    ------
    OptionError
        A size the format cannot store (odd width or height for mp4 without ``spec.pad``).
    OutputBusyError
        Another live process is writing the same output (or overlapping frames of it).
    OutputError
        The encoder cannot be started, or the folder cannot be created.
    """
    if width <= 0 or height <= 0:
        raise ValueError(f"frame size must be positive, got {width}x{height}")
    if target.kind == "video":
        from skinrender.output.video import VideoWriter

        place = None if front is None else front - (0 if frames is None else frames[0])
        return VideoWriter(
            target, fps=fps, width=width, height=height, alpha=alpha, spec=spec, frames=count, front=place
        )
    from skinrender.output.sequence import ImageSequenceWriter

    wants: Literal["srgb8", "linear"]
    extra: dict[str, Any]
    if target.format == "png":
        from skinrender.output.png import save_png

        text = None if front is None else png_text(target.number(front))
        wants, save, extra = "srgb8", partial(save_png, alpha=alpha, text=text), {}
    else:
        from skinrender.output.exr import save_exr

        wants = "linear"
        save = partial(save_exr, full_float=spec.exr_float, with_depth=spec.exr_depth)
        header = (
            exr_header if front is None else partial(_marked_header, exr_header, exr_attributes(target.number(front)))
        )
        extra = {"needs_depth": spec.exr_depth, "frame_header": header}
    return ImageSequenceWriter(
        target,
        width=width,
        height=height,
        wants=wants,
        save=save,
        existing=spec.existing,
        frames=frames,
        lock=frames is not None,
        **extra,
    )


def _marked_header(
    exr_header: Callable[[int], Mapping[str, Any]] | None, marked: Mapping[str, Any], index: int
) -> dict[str, Any]:
    """Frame ``index``'s EXR header attributes with the sequence's front (``marked``) added."""
    return {**({} if exr_header is None else exr_header(index)), **marked}
