"""Opening a model: a glTF file, a BVH file (as a generated figure), or the embedded dancer when none
is named; and opening another file for its clips."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from importlib import resources

from skinrender.asset import Asset
from skinrender.bvh import figure_asset, is_bvh, load_bvh
from skinrender.gltf import load_asset
from skinrender.limits import Limits

__all__ = ["dancer_path", "load_clip_source", "load_model", "model_label", "plan_model"]


def load_model(
    model: str | None, limits: Limits | None = None, *, ktx2: bool = False, motion_only: bool = False
) -> Asset:
    """Load ``model``, or the embedded dancer when it is None. A ``.bvh`` file is the generated
    figure of its joints (:func:`skinrender.bvh.figure_asset`), playing its motion.

    ``ktx2`` and ``motion_only`` (a glTF model's planning load: nodes, skins and clips; a BVH
    figure is whole either way): see :func:`skinrender.gltf.load_asset`.
    """
    if model is not None:
        if is_bvh(model):
            limits = Limits() if limits is None else limits
            return figure_asset(load_bvh(model, limits), limits)
        return load_asset(model, limits=limits, ktx2=ktx2, motion_only=motion_only)
    with dancer_path() as path:
        return load_asset(path, limits=limits, motion_only=motion_only)


def plan_model(model: str | None, limits: Limits | None = None) -> Asset:
    """What a manifest plans a job's frames from: :func:`load_model` with ``motion_only``."""
    return load_model(model, limits, motion_only=True)


def load_clip_source(path: str, limits: Limits | None = None) -> Asset:
    """The file a timeline takes clips from: a glTF file, or a ``.bvh`` file's joints and motion as
    they are in the file (no figure, not stood up)."""
    if is_bvh(path):
        return load_bvh(path, Limits() if limits is None else limits)
    return load_asset(path, limits=limits)


@contextmanager
def dancer_path() -> Iterator[str]:
    with resources.as_file(resources.files("skinrender") / "data" / "dancer.glb") as path:
        yield str(path)


def model_label(asset: Asset, model: str | None) -> str:
    return "dancer (embedded)" if model is None else asset.path
