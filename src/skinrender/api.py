"""The Python API: render without the command line, with the options' own names as keywords.

Keywords are the rows of :mod:`skinrender.options` (``size="640x480"`` or ``size=(640, 480)``,
``msaa=0``, ``fov=30``, ...), checked exactly as the command line and batch manifests check them.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from skinrender.errors import OptionError
from skinrender.job import RenderJob
from skinrender.options import canonical, option
from skinrender.pipeline import PreparedJob, RunReport, prepare, render_settings
from skinrender.pipeline import run as run_job

__all__ = ["render_frame", "render_frames", "run"]


def render_frame(model: str | None = None, anim: str | None = None, time: float = 0.0, **options: Any) -> np.ndarray:
    """One frame as an (H, W, 4) uint8 sRGB array (straight alpha), row 0 at the top.

    ``anim`` is a clip name, ``#index`` or a timeline spec; None plays the first clip. The auto
    camera frames this one pose, so frames rendered one by one in a loop are framed one by one:
    a walk's framing follows it. For frames of a sequence under one camera, as ``skinrender
    render`` places it, use :func:`render_frames`. Other keywords are render options (not the
    time and output ones, which a single in-memory frame does not have).
    """
    for name in ("out", "start", "frames", "duration", "loops", "frame_range", "timeline"):
        if name in options:
            raise OptionError("render_frame renders the one frame at `time`, in memory", option=name)
    from skinrender.renderer import RenderDevice

    job = RenderJob.from_options({"model": model, "anim": anim, "start": time, "frames": 1, **options})
    prepared = prepare(job)
    with RenderDevice(job.backend, job.device) as device:
        renderer = device.renderer(render_settings(job, prepared, "srgb8"))
        renderer.upload(prepared.draw_list.meshes)
        return renderer.draw(next(prepared.frame_inputs(prepared.plan.indices))).rgba


def render_frames(model: str | None = None, anim: str | None = None, **options: Any) -> Iterator[np.ndarray]:
    """The frames ``run`` renders for these options, in memory: (H, W, 4) uint8 sRGB arrays
    (straight alpha), one per frame, in order.

    ``anim`` is as for :func:`render_frame`; the time keywords (``start``, ``fps``, ``frames``,
    ``duration``, ``loops``, ``frame_range``) choose the frames as on the command line. The auto
    camera is the one ``skinrender render`` places for the whole sequence: it frames the model
    over every frame and holds still (or orbits, with ``turntable``), so nothing jitters or crops.
    Options are checked and the camera placed when this is called; the GL context lives while
    the returned iterator runs (closing it, or running it to the end, releases the context).
    Output keywords (``out``, ``crf``, ...) are refused: nothing is written.
    """
    for name in options:
        field = option(canonical(name)).field
        if isinstance(field, str) and field.startswith("output."):
            raise OptionError("render_frames returns the frames, in memory; it writes no files", option=name)
    job = RenderJob.from_options({"model": model, "anim": anim, **options})
    return _frames(job, prepare(job))


def _frames(job: RenderJob, prepared: PreparedJob) -> Iterator[np.ndarray]:
    from skinrender.renderer import RenderDevice

    with RenderDevice(job.backend, job.device) as device:
        renderer = device.renderer(render_settings(job, prepared, "srgb8"))
        renderer.upload(prepared.draw_list.meshes)
        for frame in renderer.render_many(prepared.frame_inputs(prepared.plan.indices)):
            yield frame.rgba


def run(
    job: RenderJob | None = None, *, progress: Callable[[int, int], None] | None = None, **options: Any
) -> RunReport:
    """Render a job: ``run(RenderJob.from_options(...))``, or the options as keywords,
    ``run(model="Fox.glb", anim="Walk", out="walk.mp4")``."""
    if job is not None and options:
        raise OptionError(f"give a RenderJob or options, not both (got {', '.join(sorted(options))})")
    return run_job(job if job is not None else RenderJob.from_options(options), progress=progress)
