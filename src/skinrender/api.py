"""The Python API: render without the command line."""

from __future__ import annotations

import numpy as np

from skinrender.job import CameraSpec, ImageSpec, OutputSpec, RenderJob, TimeSpec
from skinrender.pipeline import default_renderer, prepare


def render_frame(
    model: str | None = None,
    anim: str | None = None,
    time: float = 0.0,
    *,
    size: tuple[int, int] = (512, 512),
    shade: str = "lit",
    msaa: int = 4,
    background: str = "#303030",
    camera: CameraSpec | None = None,
    backend: str = "auto",
) -> np.ndarray:
    """One frame as an (H, W, 4) uint8 sRGB array (straight alpha), row 0 at the top.

    ``anim`` is a clip name, ``#index`` or a timeline spec; None plays the first clip. The auto
    camera frames the model as posed at ``time``.
    """
    job = RenderJob(
        model=model,
        timeline=anim,
        output=OutputSpec(path="unused.png"),
        time=TimeSpec(start=time, frames=1),
        image=ImageSpec(width=size[0], height=size[1], msaa=msaa, background=background, shade=shade),
        camera=camera or CameraSpec(),
        backend=backend,
    )
    shot = prepare(job)
    with default_renderer(job, "srgb8", False, shot.background) as renderer:
        renderer.upload(shot.stage.meshes)
        return renderer.draw(next(shot.frame_inputs(shot.plan.indices))).rgba
