"""BVH motion capture: read a file into an ordinary :class:`~skinrender.asset.Asset` (its joints as
nodes, its motion as one clip), and the generated figure that renders a BVH file as a model.

Never imports moderngl or the glTF loader. Entry points: :func:`load_bvh` (the Asset),
:func:`figure_asset` (that Asset with a capsule body, stood on +Y), :func:`read_bvh` (the file's
arrays as read) and :func:`up_rotation` (which way a rig is up, DESIGN 4c).
"""

from __future__ import annotations

from skinrender.bvh.build import load_bvh
from skinrender.bvh.figure import figure_asset
from skinrender.bvh.parse import Motion, read_bvh
from skinrender.bvh.up import up_rotation

__all__ = ["SUFFIX", "Motion", "figure_asset", "is_bvh", "load_bvh", "read_bvh", "up_rotation"]

SUFFIX = ".bvh"


def is_bvh(path: str) -> bool:
    """Whether ``path`` names a BVH file (by its extension, in any case)."""
    return path.lower().endswith(SUFFIX)
