"""Resource limits: the most a file may ask the loader to read or allocate.

A hostile or broken file can declare ``count: 2**31`` or a 100 000 x 100 000 texture. The loader
checks every such number against a :class:`Limits` before it allocates anything, and refuses with a
:class:`~skinrender.errors.ResourceLimitError` that says which limit and how to raise it.

Per-item limits alone let a file of a few kB ask for gigabytes by repetition (a thousand
zero-filled accessors, morph targets x vertices, one image listed many times), so the ``*_total``
and ``*_bytes`` budgets bound the sums over a whole file, and :func:`chunk_frames` bounds the
nodes x frames that are posed at once.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from skinrender.errors import OptionError, ResourceLimitError

__all__ = ["MAX_LIMIT", "POSE_BYTES_PER_NODE_FRAME", "Limits", "check_budget", "check_limit", "chunk_frames"]

# The largest value of any limit: far above any machine's memory, and small enough that a limit
# times a small factor stays a numpy int64.
MAX_LIMIT = 2**62

# float64 bytes the pose of one node at one frame occupies at the peak of posing: the local and
# world (4, 4) matrices (128 bytes each), TRS and blend temporaries (~10 x 8 x 4), the (4, 4) float32
# joint matrices and the einsum/matmul temporaries: measured ~450, rounded up.
POSE_BYTES_PER_NODE_FRAME = 512


@dataclass(frozen=True)
class Limits:
    """Upper bounds for one load. The defaults are generous: far above any real character.

    Attributes
    ----------
    max_file_bytes : size of any one file read (the .glb/.gltf, a .bin, an image)
    max_accessor_bytes : decoded size of any one accessor
    max_vertices : vertices in one primitive
    max_joints : joints in one skin
    max_nodes : nodes in the file
    max_keyframes : keys in one animation sampler
    max_texture_pixels : width x height of one image
    max_vertex_bytes : decoded bytes of every mesh attribute and index accessor of the file,
        each accessor counted once however many primitives share it
    max_morph_bytes : bytes of the morph target deltas of the file, as the loader expands them
        to (targets, vertices, 3) float32 per primitive (POSITION and NORMAL)
    max_texture_pixels_total : decoded pixels of every image of the file (an image source that
        several ``images`` share is decoded once and counted once)
    max_animation_keys : keys of every sampler of the file (an input accessor shared by several
        samplers counted once)
    max_frames : frames of one render (the frame count is checked before it is allocated)
    max_pose_bytes : memory for the poses of one chunk of frames; the chunk shrinks so that
        nodes x frames x POSE_BYTES_PER_NODE_FRAME stays below it (:func:`chunk_frames`)
    max_diff_pixels : pixels of each image ``skinrender diff`` compares (all frames of an
        animated PNG together)
    max_frame_samples : width x height x MSAA samples of the render target (8192 x 8192 at 4
        samples: about 3 GB of colour, depth and readback buffers)
    max_decoded_bytes : bytes the compressed data of the file decodes to, checked from the JSON
        before anything is decoded: every EXT_meshopt_compression view (its declared byteLength,
        zero padding included) and every accessor a KHR_draco_mesh_compression primitive fills
        (count x components x 4). A few kB of JSON can declare gigabytes of them.
    """

    max_file_bytes: int = 2 * 1024**3
    max_accessor_bytes: int = 1024**3
    max_vertices: int = 16 * 1024**2
    max_joints: int = 65_536
    max_nodes: int = 1_000_000
    max_keyframes: int = 10_000_000
    max_texture_pixels: int = 16_384 * 16_384
    max_vertex_bytes: int = 4 * 1024**3
    max_morph_bytes: int = 2 * 1024**3
    max_texture_pixels_total: int = 2 * 16_384 * 16_384
    max_animation_keys: int = 50_000_000
    max_frames: int = 1_000_000
    max_pose_bytes: int = 256 * 1024**2
    max_diff_pixels: int = 16_384 * 16_384
    max_frame_samples: int = 8192 * 8192 * 4
    max_decoded_bytes: int = 4 * 1024**3

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_LIMIT:
                raise OptionError(
                    f"--limit {name}={value!r}: must be a positive whole number, at most 2**{MAX_LIMIT.bit_length() - 1}"
                )


def check_limit(limits: Limits, name: str, value: int, path: str, where: str, what: str) -> None:
    """Raise ResourceLimitError when ``value`` exceeds ``getattr(limits, name)``.

    Parameters
    ----------
    limits : the limits of this load
    name : the Limits field, e.g. ``"max_vertices"``
    value : what the file asks for
    path : the file, for the message
    where : JSON path (or file name) of the thing that asks
    what : noun for the value, e.g. ``"vertices"``
    """
    limit = getattr(limits, name)
    if value > limit:
        raise ResourceLimitError(
            f"{path}: {where}: {value:,} {what} is more than the limit {name}={limit:,}; "
            f"if the file is trusted, raise it with --limit {name}=N (Python: Limits({name}=N))"
        )


def check_budget(limits: Limits, name: str, items: Iterable[tuple[str, int]], path: str, what: str) -> None:
    """Raise ResourceLimitError at the first of ``items`` that takes their running sum past
    ``getattr(limits, name)``, naming that item: the sum of a file's parts, bounded as a whole.

    Parameters
    ----------
    limits : the limits of this load
    name : the Limits field, e.g. ``"max_decoded_bytes"``
    items : (JSON path, amount) of each part, in file order
    path : the file, for the message
    what : noun for the amounts, e.g. ``"decoded bytes"``
    """
    limit, total = getattr(limits, name), 0
    for where, value in items:
        total += value
        if total > limit:
            raise ResourceLimitError(
                f"{path}: {where}: brings the file's {what} to {total:,}, more than the limit {name}={limit:,}; "
                f"if the file is trusted, raise it with --limit {name}=N (Python: Limits({name}=N))"
            )


def chunk_frames(node_count: int, budget: int, *, most: int = 64) -> int:
    """Frames to pose in one vectorised pass so the pass stays within ``budget`` bytes.

    Parameters
    ----------
    node_count : nodes of the model (every node is posed)
    budget : bytes, ``Limits.max_pose_bytes``
    most : the chunk size when memory does not bind (the pipeline's CHUNK_FRAMES)

    Returns
    -------
    int
        At least 1: a model too large for even one frame within the budget is posed one frame
        at a time (its single frame is bounded by ``max_nodes``).
    """
    per_frame = max(node_count, 1) * POSE_BYTES_PER_NODE_FRAME
    return max(1, min(most, budget // per_frame))
