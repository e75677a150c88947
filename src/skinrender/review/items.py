"""What a review page shows: one :class:`ReviewItem` per output, found on disk or from a batch.

A folder given to :func:`collect_items` is searched recursively: each video is one item, and each
image sequence (files that differ only in a trailing frame number, ``frame_0000.png``,
``frame_0001.png``, ...) is one item. Hidden files, such as the temporary files of writes in
progress, are ignored.

An item's thumbnail is its frame at ``time`` seconds after its first, when a batch or
``--thumbnail-time`` says which (see :func:`representative_frame`); otherwise the frame that the
output records as facing the model's front (a skinrender turntable's: :mod:`skinrender.output.front`),
else its first frame, never the middle one, which is the back view of a one-turn turntable.
"""

from __future__ import annotations

import os
import re
import struct
import subprocess
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from skinrender.errors import InputError
from skinrender.image_decode import open_image, read_pixels
from skinrender.inputs import descriptor_path, open_regular
from skinrender.options import option
from skinrender.output.completeness import parse_comment
from skinrender.output.front import HEAD_BYTES, recorded_front

__all__ = ["IMAGE_SUFFIXES", "VIDEO_SUFFIXES", "ReviewItem", "collect_items", "is_blank", "representative_frame"]

IMAGE_SUFFIXES = (".png", ".exr")
VIDEO_SUFFIXES = (".mp4", ".webm", ".gif", ".mov")
_FRAME_NUMBER = re.compile(r"^(.*?)(\d+)$")
_DURATION = re.compile(r"Duration: (\d+):(\d+):(\d+(?:\.\d+)?)")
_RATE = re.compile(r"Video: .*?, (\d+(?:\.\d+)?) fps")
PNG_FRAMES = ["-f", "image2pipe", "-c:v", "png", "-pix_fmt", "rgb24", "-"]
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
BLANK_LEVELS = 2  # a frame whose pixels all lie this close to one colour (of 255) is blank
BLANK_SEARCH = 64  # frames looked at for a covered one, the blank one included
DEFAULT_FPS = float(option("fps").default_value)
FFMPEG_TIMEOUT = 60.0  # seconds for one probe or frame grab; a local file takes well under one


@dataclass(frozen=True)
class ReviewItem:
    """One output on a review page.

    Attributes
    ----------
    label : str
        Its name on the sheet and the page.
    files : tuple of str
        One video or image file, or the frames of a sequence in order; empty when it failed.
    settings : dict of str to str
        Shown beside it (size, fps, the render settings of a batch job, ...).
    warnings : tuple of str
    error : str or None
        Why the output is missing or incomplete.
    time : float or None
        Seconds after its first frame of the frame its thumbnail shows (0: the first frame); None:
        the frame the output records as facing the front (``front``, or a video's comment), else
        the first.
    fps : float, optional
        Frames per second of an image sequence, to find the frame at ``time`` (default: the
        render's default, 30); a video's own rate is read from the file.
    note : str or None
        What the page says about the thumbnail: that the frame at ``time`` was blank and which
        one is shown instead (set by :func:`skinrender.review.sheet.thumbnails`).
    front : int or None
        The place in ``files`` of the frame that a sequence's files record as facing the model's
        front (read by :func:`collect_items`); a video records its own, read with its thumbnail.
    """

    label: str
    files: tuple[str, ...] = ()
    settings: dict[str, str] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    error: str | None = None
    time: float | None = None
    fps: float | None = None
    note: str | None = None
    front: int | None = None

    @property
    def kind(self) -> str:
        """``"video"``, ``"images"``, or ``"none"`` when there is no file to show."""
        if not self.files:
            return "none"
        return "video" if Path(self.files[0]).suffix.lower() in VIDEO_SUFFIXES else "images"

    @property
    def frame_rate(self) -> float:
        """``fps``, or the render's default frame rate."""
        return DEFAULT_FPS if self.fps is None else self.fps

    @property
    def shown_index(self) -> int:
        """The frame of a sequence at ``time`` (the last one when it ends sooner), or without a
        time the one facing the front (``front``, else the first); 0 for a video."""
        if self.kind == "video":
            return 0
        if self.time is None:
            return self.front or 0
        return min(round(self.time * self.frame_rate), len(self.files) - 1)

    @property
    def shown_file(self) -> str:
        """The file the thumbnail comes from: the video, or the frame of a sequence at ``time``."""
        if not self.files:
            raise ValueError(f"{self.label}: no files")
        return self.files[self.shown_index]


def is_blank(image: np.ndarray) -> bool:
    """Whether nothing is covered in ``image`` (H, W, 4) uint8: it is transparent everywhere, or one
    colour everywhere (the background alone), every pixel within BLANK_LEVELS of the median colour
    (a lossy video's background wavers by a level or two)."""
    if int(image[..., 3].max()) <= BLANK_LEVELS:
        return True
    pixels = image.reshape(-1, image.shape[-1]).astype(np.int16)
    return int(np.abs(pixels - np.median(pixels, axis=0)).max()) <= BLANK_LEVELS


def _seconds(frame: int, fps: float | None) -> str:
    return f"frame {frame}" if fps is None else f"{round(frame / fps, 3):g} s"


def _blank_note(wanted: int, shown: int | None, fps: float | None, searched: int) -> str:
    """The page's flag: ``blank at 2 s; showing 2.5 s``, or that none of the frames searched is covered."""
    if shown is not None:
        return f"blank at {_seconds(wanted, fps)}; showing {_seconds(shown, fps)}"
    if searched <= 1:
        return "blank: nothing is covered"
    return f"blank at {_seconds(wanted, fps)}, and so are the {searched - 1} frames after it"


def _with_alpha(rgb: np.ndarray) -> np.ndarray:
    if rgb.shape[2] == 4:
        return rgb
    return np.concatenate([rgb, np.full(rgb.shape[:2] + (1,), 255, np.uint8)], axis=2)


def _ffmpeg(path: str, arguments: list[str], keep: int) -> subprocess.CompletedProcess:
    import imageio_ffmpeg

    command = [imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-nostdin", *arguments]
    try:
        return subprocess.run(
            command,
            stdin=subprocess.DEVNULL,
            capture_output=True,
            timeout=FFMPEG_TIMEOUT,
            check=False,
            pass_fds=(keep,),
        )
    except subprocess.TimeoutExpired:
        raise InputError(f"{path}: ffmpeg took more than {FFMPEG_TIMEOUT:g} s to read a frame") from None


class _Video:
    """A video opened and checked once; ffmpeg reads it through its descriptor, so a FIFO or a
    device named ``.mp4`` is refused, not waited on."""

    def __init__(self, path: str, file) -> None:
        self.path, self.fd = path, file.fileno()
        self.source = f"file:{descriptor_path(file)}"  # "file:": a ':' in a name is never taken for a protocol
        probe = _ffmpeg(path, ["-i", self.source], self.fd)  # no output named: ffmpeg describes the input
        described = probe.stderr.decode(errors="replace")
        duration, rate = _DURATION.search(described), _RATE.search(described)
        self.seconds = (
            0.0 if duration is None else sum(float(x) * 60**i for i, x in enumerate(reversed(duration.groups())))
        )
        self.fps = float(rate.group(1)) if rate is not None and float(rate.group(1)) > 0 else None
        self.front = parse_comment(described)[1]  # the frame facing the front, where skinrender recorded it

    def fail(self, reason: str) -> InputError:
        return InputError(f"{self.path}: not a readable video ({reason})")

    def frames(self, frame: int, count: int) -> list[np.ndarray]:
        """Up to ``count`` frames from frame ``frame`` on (as (H, W, 4) uint8, opaque), in one run of ffmpeg."""
        # ffmpeg keeps the frames at or after the seek: half a frame early lands on ``frame`` itself
        seek = 0.0 if self.fps is None or frame <= 0 else (frame - 0.5) / self.fps
        grab = _ffmpeg(
            self.path,
            ["-v", "error", "-ss", f"{seek:.6f}", "-i", self.source, "-frames:v", str(count), *PNG_FRAMES],
            self.fd,
        )
        if grab.returncode != 0:
            reason = grab.stderr.decode(errors="replace").strip().splitlines()[-1:] or ["no frames"]
            raise self.fail(reason[0])
        pictures = []
        for data in _png_files(grab.stdout):
            with open_image(data, ("PNG",), self.fail) as image:
                pictures.append(_with_alpha(read_pixels(image, self.fail, mode="RGB")))
        return pictures


def _png_files(stream: bytes) -> Iterator[bytes]:
    """The whole PNG files of a stream of them, one after another (ffmpeg's image2pipe), found by
    their chunks' lengths up to each IEND chunk; a cut-off last file is left out."""
    start = 0
    while stream.startswith(_PNG_SIGNATURE, start):
        at, kind = start + len(_PNG_SIGNATURE), b""
        while at + 8 <= len(stream):
            (length,) = struct.unpack_from(">I", stream, at)
            kind, at = stream[at + 4 : at + 8], at + 12 + length  # length, type, data, CRC
            if kind == b"IEND":
                break
        if at > len(stream) or kind != b"IEND":
            return
        yield stream[start:at]
        start = at


def _video_frame(item: ReviewItem) -> tuple[np.ndarray, str | None]:
    """The frame of a video at ``item.time`` (without one, the frame it records as facing the front,
    else the first), or the next covered one (see :func:`representative_frame`)."""
    with open_regular(item.files[0]) as file:
        video = _Video(item.files[0], file)
        if item.time is None:
            wanted = video.front or 0
        else:
            wanted = 0 if video.fps is None else round(item.time * video.fps)
        if video.seconds > 0 and video.fps is not None:
            wanted = min(wanted, max(round(video.seconds * video.fps) - 1, 0))
        first = video.frames(wanted, 1)
        if not first:  # a seek past the end (a duration ffmpeg misjudged) finds nothing
            wanted, first = 0, video.frames(0, 1)
        if not first:
            raise video.fail("no frames")
        if not is_blank(first[0]):
            return first[0], None
        later = list(enumerate(video.frames(wanted, BLANK_SEARCH), wanted))[1:]
        if wanted > 0 and len(later) < BLANK_SEARCH - 1:  # the end came first: on from the start, as a turntable turns
            later += list(enumerate(video.frames(0, min(BLANK_SEARCH - 1 - len(later), wanted))))
    for frame, picture in later:
        if not is_blank(picture):
            return picture, _blank_note(wanted, frame, video.fps, len(later) + 1)
    return first[0], _blank_note(wanted, None, video.fps, len(later) + 1)


def _image(path: str) -> np.ndarray:
    from skinrender.golden import load_image

    return _with_alpha(load_image(path))


def _sequence_frame(item: ReviewItem) -> tuple[np.ndarray, str | None]:
    """The frame of a sequence at ``item.time``, or the next covered one (see :func:`representative_frame`)."""
    wanted, count = item.shown_index, len(item.files)
    first = _image(item.files[wanted])
    if not is_blank(first):
        return first, None
    searched = min(BLANK_SEARCH, count)
    for offset in range(1, searched):
        index = (wanted + offset) % count
        picture = _image(item.files[index])
        if not is_blank(picture):
            return picture, _blank_note(wanted, index, item.frame_rate, searched)
    return first, _blank_note(wanted, None, item.frame_rate, searched)


def representative_frame(item: ReviewItem) -> tuple[np.ndarray, str | None]:
    """The picture that stands for ``item``, (H, W, 4) uint8 sRGB, straight alpha, and its note.

    It is the frame at ``item.time``; without a time, the frame the output records as facing the
    model's front, else the first. When that frame is blank (:func:`is_blank`: nothing is
    covered, a model out of view or not drawn), the next covered one of the following
    BLANK_SEARCH - 1 frames is shown instead, going on from the first frame after the last one,
    and the note says so; it is None when the frame wanted is shown.

    Raises
    ------
    InputError
        The file is missing or cannot be decoded.
    """
    return _video_frame(item) if item.kind == "video" else _sequence_frame(item)


def _groups(folder: Path, names: Iterable[str]) -> list[tuple[str, list[str]]]:
    """Split a folder's file names into (name, files) items: each video alone, each sequence together.

    A sequence's name is ``""`` when it is the folder's only item (the folder names it), else its
    pattern, ``frame_####.png``.
    """
    groups: dict[tuple[str, str], list[tuple[int, str]]] = {}
    for name in names:
        stem, suffix = os.path.splitext(name)
        suffix = suffix.lower()
        if name.startswith(".") or suffix not in IMAGE_SUFFIXES + VIDEO_SUFFIXES:
            continue
        match = _FRAME_NUMBER.match(stem)
        if suffix in VIDEO_SUFFIXES or not match:
            groups[(name, "")] = [(0, str(folder / name))]
        else:  # frame numbers sort numerically (9 before 10) whatever their padding
            groups.setdefault((match.group(1), suffix), []).append((int(match.group(2)), str(folder / name)))
    items = []
    for (prefix, suffix), numbered in sorted(groups.items()):
        name = prefix if not suffix else "" if len(groups) == 1 else f"{prefix}####{suffix}"
        items.append((name, [file for _, file in sorted(numbered)]))
    return items


def _label(root: Path, folder: Path, name: str) -> str:
    """``root/sub/folder/name``, starting from the name of the folder given."""
    return "/".join([root.resolve().name, *folder.relative_to(root).parts, *([name] if name else [])])


def _recorded_front(files: Sequence[str]) -> int | None:
    """The place in ``files`` (a sequence's frames, in order) of the frame that its first frame
    records as facing the front (:func:`~skinrender.output.front.recorded_front`, from the file's
    first bytes); None when it records none or that frame is not among ``files``."""
    if len(files) < 2:
        return None
    try:
        with open_regular(files[0]) as file:
            number = recorded_front(file.read(HEAD_BYTES))
    except (InputError, OSError):
        return None  # not read here: the thumbnail's own read says what is wrong with the file
    if number is None:
        return None
    for place, name in enumerate(files):
        match = _FRAME_NUMBER.match(os.path.splitext(os.path.basename(name))[0])
        if match is not None and int(match.group(2)) == number:
            return place
    return None


def _file_settings(files: Sequence[str]) -> dict[str, str]:
    return {"frames": str(len(files))} if len(files) > 1 else {}


def collect_items(paths: Sequence[str | Path], *, exclude: Sequence[str | Path] = ()) -> list[ReviewItem]:
    """Find the outputs in ``paths`` (video or image files, or folders searched recursively).

    Labels start with the name of the folder given. Folders in ``exclude`` are not searched (a
    gallery written inside the folder it reviews does not review itself the next time). Each
    sequence's ``front`` is read from its first frame.

    Raises
    ------
    InputError
        A path does not exist, or nothing to review was found.
    """
    items: list[ReviewItem] = []
    skipped = {Path(folder).resolve() for folder in exclude}
    for given in paths:
        path = Path(given)
        if not path.exists():
            raise InputError(f"{path}: no such file or folder")
        if not path.is_dir():
            open_regular(path).close()  # a FIFO or a device given by name is refused by name
            if path.suffix.lower() not in IMAGE_SUFFIXES + VIDEO_SUFFIXES:
                raise InputError(f"{path}: not a video or image ({', '.join(IMAGE_SUFFIXES + VIDEO_SUFFIXES)})")
            items.append(ReviewItem(path.name, (str(path),)))
            continue
        for folder, subfolders, names in os.walk(path):
            subfolders[:] = sorted(
                d for d in subfolders if not d.startswith(".") and (Path(folder) / d).resolve() not in skipped
            )
            for name, files in _groups(Path(folder), names):
                label = _label(path, Path(folder), name)
                items.append(ReviewItem(label, tuple(files), _file_settings(files), front=_recorded_front(files)))
    if not items:
        shown = ", ".join(str(p) for p in paths)
        raise InputError(f"{shown}: no videos or PNG/EXR images to review")
    return items
