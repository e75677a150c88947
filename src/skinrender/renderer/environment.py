"""Environment maps as arrays: the built-in studio (made here, in numpy) and equirectangular files.

Every map is an equirectangular (H, 2H, 3) float32 array of linear radiance, row 0 at the top,
in world space with +y up. Pixel (row, column) looks along the direction of
:func:`equirect_directions`: the image's middle column looks along -z, a quarter in from the left
along -x, three quarters along +x and both edges along +z (the default camera's position side).
"""

from __future__ import annotations

import os
from typing import BinaryIO

import numpy as np

from skinrender.errors import EnvironmentFileError, InputFileError
from skinrender.inputs import descriptor_path, open_regular
from skinrender.renderer.rgbe import read_rgbe

STUDIO_SIZE = (256, 512)  # (H, W): prefiltering works at this size anyway (prefilter.BASE_WIDTH)
# The largest environment read, checked on the file's header before any pixel is decoded: the
# pixels of a 16k panorama (16384 x 8192, 1.5 GiB as float32 RGB). A module constant, not a Limits
# field: the environment is read once per process by file identity (prefilter.prefiltered_environment)
# for the pipeline and the renderer alike, and the renderer has no job limits to pass.
MAX_SIDE = 16384
MAX_PIXELS = MAX_SIDE * (MAX_SIDE // 2)
# Bytes an OpenEXR file may decode to, all its parts and channels at 4 bytes a sample: what the
# largest map takes as RGBA float32, so extra channels or parts cannot multiply MAX_PIXELS.
MAX_EXR_BYTES = MAX_PIXELS * 4 * 4
# Radiance above this is refused: far above real light (an unclipped sun is about 1e5), and low
# enough that the prefilter's sums and the shader's intensity and exposure scaling stay finite in
# float32 (a texel of 3e38 would overflow to infinity there and light the model black).
MAX_RADIANCE = 1e20


def equirect_directions(height: int, width: int) -> np.ndarray:
    """(H, W, 3) float64 unit direction through the centre of each pixel of an equirect map."""
    theta = (np.arange(height) + 0.5) / height * np.pi  # polar angle from +y
    phi = ((np.arange(width) + 0.5) / width - 0.5) * 2.0 * np.pi  # 0 looks along -z
    sin_theta = np.sin(theta)[:, None]
    x = sin_theta * np.sin(phi)[None, :]
    y = np.broadcast_to(np.cos(theta)[:, None], x.shape)
    z = -sin_theta * np.cos(phi)[None, :]
    return np.stack([x, y, z], axis=-1)


# The faces of an OpenGL cube map in layer order (+x, -x, +y, -y, +z, -z): the direction through
# face coordinates (sc, tc) in [-1, 1], as the GL spec's table of major axes defines them.
CUBE_FACES = (
    lambda sc, tc: (np.ones_like(sc), -tc, -sc),
    lambda sc, tc: (-np.ones_like(sc), -tc, sc),
    lambda sc, tc: (sc, np.ones_like(sc), tc),
    lambda sc, tc: (sc, -np.ones_like(sc), -tc),
    lambda sc, tc: (sc, -tc, np.ones_like(sc)),
    lambda sc, tc: (-sc, -tc, -np.ones_like(sc)),
)


def cube_directions(size: int) -> np.ndarray:
    """(6, size, size, 3) float64 unit direction through the centre of each texel of a cube map's
    faces, in GL's layer order; row j of a face is t = (j + 0.5) / size, column i is s."""
    centres = (np.arange(size) + 0.5) / size * 2.0 - 1.0
    tc, sc = np.meshgrid(centres, centres, indexing="ij")
    faces = np.stack([np.stack(face(sc, tc), axis=-1) for face in CUBE_FACES])
    return faces / np.linalg.norm(faces, axis=-1, keepdims=True)


def direction_to_uv(directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Equirect texture coordinates (u right, v down from the top, both in [0, 1]) of unit directions."""
    d = np.asarray(directions)
    d = d if d.dtype in (np.float32, np.float64) else d.astype(np.float64)
    u = 0.5 + np.arctan2(d[..., 0], -d[..., 2]) / (2.0 * np.pi)
    v = np.arccos(np.clip(d[..., 1], -1.0, 1.0)) / np.pi
    return u, v


def _soft_box(directions: np.ndarray, centre: np.ndarray, half_width: float, half_height: float) -> np.ndarray:
    """1 inside a rectangular light facing the origin, fading over 25 % of its size at the edges.

    The light is centred on unit direction ``centre``; its sides are angular half-extents (radians)
    along the horizontal and the vertical through the centre.
    """
    right = np.cross([0.0, 1.0, 0.0], centre)
    right = right / np.linalg.norm(right)
    up = np.cross(centre, right)
    facing = directions @ centre
    ahead = np.maximum(facing, 1e-6)
    x = np.arctan(np.abs(directions @ right) / ahead)
    y = np.arctan(np.abs(directions @ up) / ahead)
    inside_x = 1.0 - np.clip((x - half_width * 0.75) / (half_width * 0.5), 0.0, 1.0)
    inside_y = 1.0 - np.clip((y - half_height * 0.75) / (half_height * 0.5), 0.0, 1.0)
    return np.where(facing > 0.0, inside_x * inside_y, 0.0)


def _towards(azimuth_degrees: float, elevation_degrees: float) -> np.ndarray:
    """Unit direction at an azimuth from +z towards +x and an elevation above the horizon."""
    azimuth, elevation = np.radians(azimuth_degrees), np.radians(elevation_degrees)
    return np.array([np.cos(elevation) * np.sin(azimuth), np.sin(elevation), np.cos(elevation) * np.cos(azimuth)])


def studio_environment(height: int = STUDIO_SIZE[0]) -> np.ndarray:
    """The built-in neutral studio: a grey room with a large soft box overhead, a fill panel and
    two strip lights behind the model, over a darker floor. Neutral white light, no colour cast.

    Returns
    -------
    (height, 2 * height, 3) float32 linear radiance
    """
    d = equirect_directions(height, 2 * height)
    up = d[..., 1]
    # Walls: brighter towards the ceiling, a dark floor, a soft horizon between them.
    horizon = np.clip(up * 4.0 + 0.5, 0.0, 1.0)
    radiance = 0.03 + (0.1 + 0.08 * np.clip(up, 0.0, 1.0)) * horizon
    lights = (
        (_towards(20.0, 55.0), np.radians(28.0), np.radians(18.0), 2.0),  # soft box, front-top
        (_towards(-70.0, 15.0), np.radians(22.0), np.radians(22.0), 0.6),  # fill panel, left
        (_towards(120.0, 20.0), np.radians(5.0), np.radians(30.0), 2.0),  # rim strip, back right
        (_towards(-125.0, 20.0), np.radians(5.0), np.radians(30.0), 1.5),  # rim strip, back left
    )
    for centre, half_width, half_height, brightness in lights:
        radiance = radiance + brightness * _soft_box(d, centre, half_width, half_height)
    return np.repeat(radiance[..., None], 3, axis=-1).astype(np.float32)


def read_environment(path: str | os.PathLike[str]) -> np.ndarray:
    """An equirectangular environment file as (H, 2H, 3) float32 linear radiance.

    ``.hdr`` / ``.pic`` is read as Radiance RGBE, ``.exr`` with OpenEXR (channels R, G, B).
    Negative values are clipped to 0. The file is opened once (:func:`~skinrender.inputs.open_regular`:
    a FIFO, a device or a folder is refused without blocking) and its size is checked on its header
    before any pixel is decoded.

    Raises
    ------
    EnvironmentFileError
        Missing, unreadable or not a regular file, unknown extension, not a decodable image, not 2:1,
        more than MAX_PIXELS (from the header), not finite, or brighter than MAX_RADIANCE.
    """
    name = os.fspath(path)
    try:
        file = open_regular(name)
    except InputFileError as exc:
        missing = isinstance(exc.__cause__, FileNotFoundError)
        raise EnvironmentFileError(name, "environment file not found" if missing else exc.reason) from exc
    extension = os.path.splitext(name)[1].lower()
    with file:
        if extension in (".hdr", ".pic"):
            rgb = read_rgbe(file, name, lambda width, height: _check_size(name, width, height))
        elif extension == ".exr":
            rgb = _read_exr(file, name)
        else:
            raise EnvironmentFileError(
                name,
                f"unknown environment format {extension or '(no extension)'!r}; use an equirectangular .hdr or .exr",
            )
    height, width = rgb.shape[:2]
    if width != 2 * height:
        raise EnvironmentFileError(
            name, f"{width}x{height} is not an equirectangular panorama; it must be twice as wide as high (2:1)"
        )
    low, peak = float(rgb.min()), float(rgb.max())  # NaN reaches both: no (H, W, 3) mask is needed
    if not (np.isfinite(low) and np.isfinite(peak)):
        raise EnvironmentFileError(name, "holds NaN or infinite values; an environment must be finite radiance")
    if peak > MAX_RADIANCE:
        raise EnvironmentFileError(
            name,
            f"holds values up to {peak:.3g}, too large to filter (the most is {MAX_RADIANCE:g}); "
            "an environment must be radiance in linear units",
        )
    return np.maximum(rgb, 0.0, out=rgb)  # rgb is this function's own float32 array


def _check_size(name: str, width: int, height: int) -> None:
    """Refuse the size a header declares when it is empty or more than MAX_PIXELS."""
    if width < 1 or height < 1:
        raise EnvironmentFileError(name, f"{width}x{height}: each side must be at least 1 pixel")
    if width * height > MAX_PIXELS:
        raise EnvironmentFileError(
            name,
            f"{width}x{height} is more than the {MAX_SIDE}x{MAX_SIDE // 2} pixels of the largest environment read; "
            "use a smaller panorama (prefiltering works at 512x256 anyway)",
        )


def _read_exr(file: BinaryIO, name: str) -> np.ndarray:
    import OpenEXR

    source = descriptor_path(file)  # the inode opened and checked, whatever the name points at now
    try:
        with OpenEXR.File(source, header_only=True) as exr:
            sizes = [_part_size(part.header) for part in exr.parts]  # (width, height, channels)
    except Exception as exc:  # OpenEXR raises bare RuntimeError / ValueError with the reason
        raise EnvironmentFileError(name, f"not a readable OpenEXR image ({exc})") from exc
    if not sizes:
        raise EnvironmentFileError(name, "not a readable OpenEXR image (it has no parts)")
    _check_size(name, *sizes[0][:2])  # part 0 is the image read
    decoded = sum(width * height * channels * 4 for width, height, channels in sizes)
    if decoded > MAX_EXR_BYTES:
        raise EnvironmentFileError(
            name,
            f"its {len(sizes)} part(s) and {sum(c for *_, c in sizes)} channel(s) would decode to {decoded:,} bytes, "
            f"more than the {MAX_EXR_BYTES:,} of the largest environment read; keep only R, G and B",
        )
    try:
        with OpenEXR.File(source, separate_channels=True) as exr:
            channels = {key: value.pixels for key, value in exr.channels().items()}
    except Exception as exc:
        raise EnvironmentFileError(name, f"not a readable OpenEXR image ({exc})") from exc
    missing = [c for c in "RGB" if c not in channels]
    if missing:
        raise EnvironmentFileError(
            name, f"EXR has no {', '.join(missing)} channel (channels: {', '.join(sorted(channels)) or 'none'})"
        )
    return np.stack([np.asarray(channels[c], dtype=np.float32) for c in "RGB"], axis=-1)


def _part_size(header: dict) -> tuple[int, int, int]:
    """(width, height, channel count) of one EXR part, from its header's data window."""
    low, high = (np.asarray(corner, dtype=np.int64) for corner in header["dataWindow"])
    width, height = (max(int(n), 0) for n in high - low + 1)
    return width, height, len(header["channels"])
