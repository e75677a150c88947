"""Compare two images, or two folders of frames, against thresholds.

Units are 8-bit sRGB levels (0-255) throughout, so a threshold means the same
for a PNG on disk and for an array in memory. An RGB image counts as opaque
(alpha 255); alpha is compared like any other channel.

A comparison fails when **either** test fails:

- the root-mean-square difference over all pixels and channels exceeds
  ``max_rms`` (catches a small shift everywhere: gamma, colour space, lighting);
- more than ``max_bad_pixels`` of the pixels have a channel that differs by
  more than ``tolerance`` (catches a small, totally wrong region that the RMS
  of a large image hides: a moved joint, a missing finger).

A pixel that is not a number (NaN or infinity in a float image or an EXR) is
always a bad pixel with the largest difference, 255: an all-NaN EXR never
passes against a black one. Images are compared in tiles of rows, so memory
stays a few bytes per pixel whatever the size, and files are refused before
decoding when they hold more than ``max_diff_pixels`` pixels. An animated PNG
is compared as all its frames, stacked top to bottom.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from skinrender.errors import InputError, OptionError
from skinrender.image_decode import open_image, read_pixels
from skinrender.inputs import descriptor_path, open_regular, read_regular
from skinrender.limits import Limits, check_limit

__all__ = ["DiffReport", "ImageMetrics", "Thresholds", "compare_images", "compare_paths", "load_image"]

IMAGE_SUFFIXES = (".png", ".exr")
TILE_PIXELS = 1 << 18  # pixels compared per step: ~10 MB of float64 temporaries


@dataclass(frozen=True)
class Thresholds:
    """Limits within which two images count as the same.

    Parameters
    ----------
    tolerance : float
        Per-channel absolute difference (0-255 levels) above which a pixel is
        *bad*. 16 (about 6 %) absorbs what differs between llvmpipe and a GPU
        inside a surface: lighting precision, rounding before quantisation,
        one-level sRGB steps. A moved joint changes pixels between character
        and background colour, far more than 16.
    max_rms : float
        Largest allowed RMS difference (0-255 levels) over all pixels and
        channels. It catches a shift spread over the whole image that stays
        below ``tolerance`` (gamma, colour space, light intensity): 4.0 fails
        a shift of 5 levels everywhere. It must let a few silhouette pixels
        flip between rasterisers: one flipped pixel of contrast 130 on a 64x64
        golden already gives 130 / 64 = 2.0, so 4.0 lets about three pass.
    max_bad_pixels : float
        Largest allowed fraction (0-1) of bad pixels. 0.002 allows 8 flipped
        pixels of a 64x64 golden (32 of 128x128) and fails a small region
        that is wrong by more than ``tolerance`` but too small to move the
        RMS (a limb moved by a pixel along its length, a wrong material on a hand).
    """

    tolerance: float = 16.0
    max_rms: float = 4.0
    max_bad_pixels: float = 0.002

    def __post_init__(self) -> None:
        for name in ("tolerance", "max_rms", "max_bad_pixels"):
            value = getattr(self, name)
            if not isinstance(value, numbers.Real) or not math.isfinite(value) or value < 0:
                raise OptionError(f"golden threshold {name}={value!r}: must be a finite number >= 0")
        if self.max_bad_pixels > 1:
            raise OptionError(
                f"golden threshold max_bad_pixels={self.max_bad_pixels!r}: it is a fraction of the pixels, "
                f"between 0 and 1 (0.002 = 0.2 %)"
            )


@dataclass(frozen=True)
class ImageMetrics:
    """How two images differ, in 0-255 levels.

    Attributes
    ----------
    max_abs : float
        Largest per-channel absolute difference.
    rms : float
        Root-mean-square difference over all pixels and channels.
    psnr : float
        ``20 log10(255 / rms)`` in dB; ``inf`` when the images are identical.
    bad_fraction : float
        ``bad_pixels / (width * height)``.
    bad_pixels : int
        Pixels with at least one channel differing by more than the tolerance.
    size : tuple of int
        ``(width, height)``.
    passed : bool
        Within both ``max_rms`` and ``max_bad_pixels``.
    """

    max_abs: float
    rms: float
    psnr: float
    bad_fraction: float
    bad_pixels: int
    size: tuple[int, int]
    passed: bool

    def to_json(self) -> dict:
        """The metrics as JSON-ready values; ``psnr`` is ``None`` for identical images (strict JSON has no inf)."""
        out = asdict(self)
        out["size"] = list(self.size)
        out["psnr"] = None if math.isinf(self.psnr) else self.psnr
        return out

    def describe(self, thresholds: Thresholds) -> str:
        """One line: each metric beside the threshold it is checked against."""
        psnr = "inf" if math.isinf(self.psnr) else f"{self.psnr:.1f}"
        return (
            f"rms {self.rms:.2f} (max {thresholds.max_rms:g}), "
            f"bad pixels {self.bad_pixels} = {100 * self.bad_fraction:.2f}% "
            f"(max {100 * thresholds.max_bad_pixels:g}%, tolerance {thresholds.tolerance:g}), "
            f"max abs {self.max_abs:g}, psnr {psnr} dB"
        )


def _with_alpha(levels: np.ndarray) -> np.ndarray:
    if levels.shape[2] == 4:
        return levels
    opaque = np.full(levels.shape[:2] + (1,), 255.0)
    return np.concatenate([levels, opaque], axis=2)


def _size_text(image: np.ndarray) -> str:
    return f"{image.shape[1]}x{image.shape[0]}"


def _check_image(image: np.ndarray, label: str) -> np.ndarray:
    """Validate an image without copying it: (H, W, 3|4), uint8 or float with values in 0..1 (or NaN)."""
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise InputError(f"{label}: expected an image of shape (H, W, 3) or (H, W, 4), got {image.shape}")
    if image.shape[0] == 0 or image.shape[1] == 0:
        raise InputError(f"{label}: empty image of shape {image.shape}")
    if image.dtype == np.uint8:
        return image
    if not np.issubdtype(image.dtype, np.floating):
        raise InputError(f"{label}: expected uint8 or float (0..1) pixels, got {image.dtype}")
    low, high = np.inf, -np.inf
    for tile in _row_tiles(image):
        finite = tile[np.isfinite(tile)]
        if finite.size:
            low, high = min(low, float(finite.min())), max(high, float(finite.max()))
    if low < 0 or high > 1:
        raise InputError(
            f"{label}: float images must hold values in 0..1 (got {low:g}..{high:g}); tone-map or encode it first"
        )
    return image


def _row_tiles(image: np.ndarray):
    rows = max(1, TILE_PIXELS // image.shape[1])
    for start in range(0, image.shape[0], rows):
        yield image[start : start + rows]


def image_levels(tile: np.ndarray, channels: int) -> tuple[np.ndarray, np.ndarray]:
    """(h, W, channels) float64 0-255 levels of a checked image (or a tile of one) and its (h, W) mask
    of pixels that are not numbers (they count as the largest difference)."""
    if tile.dtype == np.uint8:
        levels, invalid = tile.astype(np.float64), np.zeros(tile.shape[:2], bool)
    else:
        invalid = ~np.isfinite(tile).all(axis=2)
        levels = np.where(np.isfinite(tile), tile, 0.0).astype(np.float64) * 255.0
    if levels.shape[2] < channels:
        levels = _with_alpha(levels)
    return levels, invalid


def compare_images(
    a: np.ndarray,
    b: np.ndarray,
    thresholds: Thresholds = Thresholds(),
    *,
    labels: tuple[str, str] = ("a", "b"),
    invalid: tuple[np.ndarray | None, np.ndarray | None] = (None, None),
) -> ImageMetrics:
    """Measure how image ``b`` differs from image ``a``.

    Parameters
    ----------
    a, b : (H, W, 3) or (H, W, 4) uint8, or float in 0..1
        The images, top row first. RGB is compared with RGBA as opaque.
        When both are RGB the RMS is over three channels, otherwise four.
        NaN or infinity in a float image marks that pixel as not a number.
    thresholds : Thresholds
        The limits that decide ``passed``.
    labels : tuple of str
        Names of ``a`` and ``b`` (file names) for error messages.
    invalid : pair of (H, W) bool arrays or None
        Pixels of ``a`` and ``b`` that were not numbers before encoding (an EXR's NaN).
        Every pixel that is not a number, on either side, is a bad pixel that differs by 255.

    Returns
    -------
    ImageMetrics

    Raises
    ------
    InputError
        Not an image, or the sizes differ.
    """
    a, b = _check_image(a, labels[0]), _check_image(b, labels[1])
    if a.shape[:2] != b.shape[:2]:
        raise InputError(f"size mismatch: {labels[0]} is {_size_text(a)}, {labels[1]} is {_size_text(b)}")
    channels = a.shape[2] if a.shape[2] == b.shape[2] else 4
    height, width = a.shape[:2]
    rows = max(1, TILE_PIXELS // width)
    square_sum, max_abs, bad_pixels = 0.0, 0.0, 0
    for start in range(0, height, rows):
        part = slice(start, start + rows)
        a_levels, a_invalid = image_levels(a[part], channels)
        b_levels, b_invalid = image_levels(b[part], channels)
        nan = a_invalid | b_invalid
        for given in invalid:
            if given is not None:
                nan |= given[part]
        diff = np.abs(a_levels - b_levels)
        diff[nan] = 255.0
        square_sum += float(np.square(diff).sum())
        max_abs = max(max_abs, float(diff.max()))
        bad_pixels += int(np.count_nonzero((diff > thresholds.tolerance).any(axis=2) | nan))
    rms = math.sqrt(square_sum / (height * width * channels))
    bad_fraction = bad_pixels / (height * width)
    return ImageMetrics(
        max_abs=max_abs,
        rms=rms,
        psnr=math.inf if rms == 0 else 20 * math.log10(255.0 / rms),
        bad_fraction=bad_fraction,
        bad_pixels=bad_pixels,
        size=(width, height),
        passed=rms <= thresholds.max_rms and bad_fraction <= thresholds.max_bad_pixels,
    )


def _exr_pixels(path: Path, max_pixels: int) -> tuple[np.ndarray, np.ndarray]:
    """An EXR as the PNG writer would encode the same render (see :func:`load_image`), and its
    (H, W) mask of pixels holding NaN or infinity (encoded as 0, compared as not a number)."""
    import OpenEXR

    from skinrender.colour import to_srgb8

    try:
        # OpenEXR only takes a name: it is given the file already opened and checked, by descriptor.
        with open_regular(path) as file, OpenEXR.File(descriptor_path(file), header_only=True) as probe:
            low, high = probe.header()["dataWindow"]
            check_limit(
                Limits(max_diff_pixels=max_pixels),
                "max_diff_pixels",
                int(high[0] - low[0] + 1) * int(high[1] - low[1] + 1),
                str(path),
                "image",
                "pixels",
            )
            with OpenEXR.File(descriptor_path(file)) as exr:
                channels = {name: ch.pixels for name, ch in exr.channels().items()}
    except MemoryError:
        raise
    except InputError:
        raise
    except Exception as exc:  # OpenEXR raises bare RuntimeError for any bad file
        raise InputError(f"{path}: cannot read as OpenEXR ({exc})") from exc
    if "RGBA" in channels:
        rgba = np.asarray(channels["RGBA"], np.float64)
    elif "RGB" in channels or "Y" in channels:
        if "RGB" in channels:
            rgb = np.asarray(channels["RGB"], np.float64)
        else:
            rgb = np.repeat(np.asarray(channels["Y"], np.float64)[..., None], 3, axis=2)
        rgba = np.concatenate([rgb, np.ones(rgb.shape[:2] + (1,))], axis=2)
    else:
        raise InputError(f"{path}: EXR has no RGB or Y channels (it has {', '.join(sorted(channels))})")
    finite = np.isfinite(rgba)
    invalid = np.asarray(~finite.all(axis=2))
    pixels = to_srgb8(np.where(finite, rgba, 0.0))
    return (pixels if "RGBA" in channels else pixels[..., :3]), invalid


def _png_pixels(path: Path, max_pixels: int) -> tuple[np.ndarray, int]:
    """A PNG's pixels, (H, W, C) uint8 (an animated PNG's frames stacked top to bottom), and its frame count."""

    def fail(reason: str) -> InputError:
        return InputError(f"{path}: not a readable image ({reason})")

    data = read_regular(path, Limits(), shown=str(path))
    with open_image(data, ("PNG",), fail) as image:
        (width, height), frames = image.size, getattr(image, "n_frames", 1)
        check_limit(
            Limits(max_diff_pixels=max_pixels),
            "max_diff_pixels",
            width * height * frames,
            str(path),
            "image" if frames == 1 else f"{frames} frames",
            "pixels",
        )
        pixels = read_pixels(image, fail, every_frame=True)
    if pixels.ndim == 3:  # grey frames
        pixels = pixels[..., None]
    if pixels.dtype == np.uint16:
        pixels = np.round(pixels / 257.0).astype(np.uint8)
    if pixels.dtype != np.uint8:
        raise InputError(f"{path}: unsupported pixel type {pixels.dtype}; expected 8- or 16-bit PNG")
    if pixels.shape[3] in (1, 2):
        grey, alpha = pixels[..., :1], pixels[..., 1:]
        pixels = np.concatenate([grey, grey, grey, alpha], axis=3)
    return pixels.reshape(-1, *pixels.shape[2:]), frames


def _read(path: str | Path, max_pixels: int) -> tuple[np.ndarray, np.ndarray | None, int]:
    """(pixels, mask of pixels that are not numbers or None, frame count)."""
    path = Path(path)
    if path.suffix.lower() == ".exr":
        return (*_exr_pixels(path, max_pixels), 1)
    pixels, frames = _png_pixels(path, max_pixels)
    return pixels, None, frames


def load_image(path: str | Path, *, max_pixels: int = Limits().max_diff_pixels) -> np.ndarray:
    """Read a PNG (or EXR) file as 8-bit sRGB.

    Grey PNGs become RGB, grey+alpha RGBA, 16-bit PNGs are rounded to 8 bits;
    the frames of an animated PNG are stacked top to bottom.
    EXR files hold linear, premultiplied colour: they are encoded exactly as
    the PNG writer encodes the same render (straight alpha, RGB clipped to
    0..1, piecewise sRGB, rounded), so the same thresholds apply. Detail above
    1.0 is therefore not compared; NaN and infinity are encoded as 0 (the
    comparison in :func:`compare_paths` counts them as differences).

    Parameters
    ----------
    path : str or Path
    max_pixels : int
        Refuse, before decoding, a file of more pixels (``Limits.max_diff_pixels``).

    Returns
    -------
    (H, W, 3) or (H, W, 4) uint8

    Raises
    ------
    InputError
        The file is missing or not a readable image.
    ResourceLimitError
        The file holds more than ``max_pixels`` pixels.
    """
    return _read(path, max_pixels)[0]


@dataclass(frozen=True)
class DiffReport:
    """The comparison of two images or two folders of frames.

    Attributes
    ----------
    a, b : Path
        The expected (``a``) and actual (``b``) file or folder.
    thresholds : Thresholds
    metrics : dict of str to ImageMetrics
        One entry per frame present on both sides, by file name, sorted.
    missing : tuple of str
        Frames in ``a`` with no counterpart in ``b``.
    extra : tuple of str
        Frames in ``b`` with no counterpart in ``a``.
    """

    a: Path
    b: Path
    thresholds: Thresholds
    metrics: dict[str, ImageMetrics]
    missing: tuple[str, ...] = ()
    extra: tuple[str, ...] = ()

    @property
    def failed(self) -> tuple[str, ...]:
        """Names of the frames present on both sides that differ beyond the thresholds."""
        return tuple(name for name, m in self.metrics.items() if not m.passed)

    @property
    def passed(self) -> bool:
        """Every frame within thresholds and none missing or extra."""
        return not (self.failed or self.missing or self.extra)

    def paths(self, name: str) -> tuple[Path, Path]:
        """The two files compared under ``name`` (for drawing its diff picture)."""
        if self.a.is_dir():
            return self.a / name, self.b / name
        return self.a, self.b

    def to_json(self) -> dict:
        """The report as a JSON-ready dict."""
        return {
            "a": str(self.a),
            "b": str(self.b),
            "passed": self.passed,
            "thresholds": asdict(self.thresholds),
            "frames": {name: m.to_json() for name, m in self.metrics.items()},
            "failed": list(self.failed),
            "missing": list(self.missing),
            "extra": list(self.extra),
        }

    def format(self) -> str:
        """Human-readable text: one line per differing, missing or extra frame, then a summary line."""
        lines = [f"{name}: {self.metrics[name].describe(self.thresholds)}" for name in self.failed]
        lines += [f"{name}: missing from {self.b}" for name in self.missing]
        lines += [f"{name}: extra in {self.b} (not in {self.a})" for name in self.extra]
        total = len(self.metrics) + len(self.missing) + len(self.extra)
        verdict = "PASS" if self.passed else "FAIL"
        lines.append(
            f"{verdict}: {len(self.failed)} of {total} frames differ, {len(self.missing)} missing, "
            f"{len(self.extra)} extra (tolerance {self.thresholds.tolerance:g}, max rms "
            f"{self.thresholds.max_rms:g}, max bad pixels {100 * self.thresholds.max_bad_pixels:g}%)"
        )
        return "\n".join(lines)


def _image_names(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES}


def _compare_files(a: Path, b: Path, thresholds: Thresholds, max_pixels: int) -> ImageMetrics:
    a_pixels, a_invalid, a_frames = _read(a, max_pixels)
    b_pixels, b_invalid, b_frames = _read(b, max_pixels)
    if a_frames != b_frames:
        raise InputError(
            f"frame count mismatch: {a} has {a_frames} frame{'s' * (a_frames != 1)}, {b} has {b_frames} (animated PNG)"
        )
    return compare_images(a_pixels, b_pixels, thresholds, labels=(str(a), str(b)), invalid=(a_invalid, b_invalid))


def compare_paths(
    a: str | Path, b: str | Path, thresholds: Thresholds = Thresholds(), *, max_pixels: int = Limits().max_diff_pixels
) -> DiffReport:
    """Compare two image files, or two folders of frames matched by file name.

    Parameters
    ----------
    a, b : str or Path
        Expected and actual: two files, or two folders of ``.png``/``.exr``
        frames (not searched recursively). A frame on one side only is a
        difference (``missing`` or ``extra``).
    thresholds : Thresholds
    max_pixels : int
        ``Limits.max_diff_pixels``: each file is refused, before it is decoded, when it holds
        more pixels (all frames of an animated PNG together).

    Returns
    -------
    DiffReport

    Raises
    ------
    InputError
        A path is missing, a file is compared with a folder, both folders hold
        no images, an image is unreadable, or two frames differ in size.
    """
    a, b = Path(a), Path(b)
    for path in (a, b):
        if not path.exists():
            raise InputError(f"{path}: no such file or folder")
    if a.is_dir() != b.is_dir():
        folder, file = (a, b) if a.is_dir() else (b, a)
        raise InputError(f"cannot compare a folder with a file: {folder} is a folder, {file} is a file")
    if not a.is_dir():
        metrics = {a.name: _compare_files(a, b, thresholds, max_pixels)}
        return DiffReport(a, b, thresholds, metrics)
    names_a, names_b = _image_names(a), _image_names(b)
    if not names_a and not names_b:
        raise InputError(f"no PNG or EXR images in {a} or in {b}")
    metrics = {name: _compare_files(a / name, b / name, thresholds, max_pixels) for name in sorted(names_a & names_b)}
    return DiffReport(a, b, thresholds, metrics, tuple(sorted(names_a - names_b)), tuple(sorted(names_b - names_a)))
