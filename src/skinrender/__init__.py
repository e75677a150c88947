"""skinrender: headless offscreen rendering of glTF 2.0 skinned characters.

    import skinrender
    image = skinrender.render_frame("Fox.glb", anim="Walk", time=0.5, size=(640, 480))
    report = skinrender.run(model="Fox.glb", anim="Walk", out="walk.mp4", fps="24000/1001")

API (keywords are the command line's options, ``--frame-range`` is ``frame_range``):

- ``render_frame(model=None, anim=None, time=0.0, **options)``: one frame, (H, W, 4) uint8 sRGB,
  framed on that one pose.
- ``render_frames(model=None, anim=None, **options)``: the frames of a sequence (``start``,
  ``fps``, ``frames``, ...) in memory, under the one camera ``render`` places for all of them.
- ``run(job=None, *, progress=None, **options)``: render a job to files; returns a ``RunReport``
  (frames, skipped, seconds, stages, gl, warnings; ``to_json()``).
- ``RenderJob``: every setting of one render, frozen; ``RenderJob.from_options({...})`` checks
  and builds one. Its parts: ``TimeSpec``, ``ImageSpec``, ``CameraSpec``, ``OutputSpec``.
- ``load_asset(path, *, limits=None)``: a model as immutable numpy arrays; ``Limits`` bounds what an
  untrusted file may allocate.
- ``SkinrenderError``: the root of every error skinrender raises (``skinrender.errors``).
- ``__version__``.

Also: ``skinrender.batch`` (manifests, ``run_batch``), ``skinrender.golden`` (image comparison
and the pytest plugin), ``skinrender.options`` (the option table). Names are imported on first
use, so ``import skinrender.errors`` (or the pytest plugin) does not pull in numpy, pygltflib and GL.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_EXPORTS = {
    "render_frame": "skinrender.api",
    "render_frames": "skinrender.api",
    "run": "skinrender.api",
    "RunReport": "skinrender.pipeline",
    "RenderJob": "skinrender.job",
    "CameraSpec": "skinrender.job",
    "ImageSpec": "skinrender.job",
    "OutputSpec": "skinrender.job",
    "TimeSpec": "skinrender.job",
    "load_asset": "skinrender.gltf",
    "Limits": "skinrender.gltf",
    "SkinrenderError": "skinrender.errors",
}
__all__ = [*_EXPORTS, "__version__"]


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'skinrender' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
