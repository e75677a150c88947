"""What a review page shows: one :class:`ReviewItem` per output, found on disk or from a batch.

A folder given to :func:`collect_items` is searched recursively: each video is one item, and each
image sequence (files that differ only in a trailing frame number, ``frame_0000.png``,
``frame_0001.png``, ...) is one item. Hidden files, such as the temporary files of writes in
progress, are ignored.
"""

from __future__ import annotations

import os
import re
import subprocess
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from skinrender.errors import InputError
from skinrender.image_decode import open_image, read_pixels
from skinrender.inputs import descriptor_path, open_regular

__all__ = ["IMAGE_SUFFIXES", "VIDEO_SUFFIXES", "ReviewItem", "collect_items", "representative_frame"]

IMAGE_SUFFIXES = (".png", ".exr")
VIDEO_SUFFIXES = (".mp4", ".webm", ".gif", ".mov")
_FRAME_NUMBER = re.compile(r"^(.*?)(\d+)$")
_DURATION = re.compile(r"Duration: (\d+):(\d+):(\d+(?:\.\d+)?)")
ONE_PNG_FRAME = ["-frames:v", "1", "-f", "image2pipe", "-c:v", "png", "-pix_fmt", "rgb24", "-"]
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
    """

    label: str
    files: tuple[str, ...] = ()
    settings: dict[str, str] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    error: str | None = None

    @property
    def kind(self) -> str:
        """``"video"``, ``"images"``, or ``"none"`` when there is no file to show."""
        if not self.files:
            return "none"
        return "video" if Path(self.files[0]).suffix.lower() in VIDEO_SUFFIXES else "images"

    @property
    def shown_file(self) -> str:
        """The file the thumbnail comes from: the video, or the middle frame of a sequence."""
        if not self.files:
            raise ValueError(f"{self.label}: no files")
        return self.files[0] if self.kind == "video" else self.files[len(self.files) // 2]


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


def _video_frame(path: str) -> np.ndarray:
    """The frame in the middle of a video's duration, as (H, W, 4) uint8 (opaque).

    The middle rather than the first frame: clips often start in a neutral or blend-in pose.
    ffmpeg prints the duration when it opens the file; a video without one (or whose middle
    cannot be reached) is shown by its first frame. ffmpeg reads the file opened and checked
    here, through its descriptor: a FIFO or a device named ``.mp4`` is refused, not waited on.
    """

    def fail(reason: str) -> InputError:
        return InputError(f"{path}: not a readable video ({reason})")

    with open_regular(path) as file:
        source = f"file:{descriptor_path(file)}"  # "file:": a ':' in a name is never taken for a protocol
        probe = _ffmpeg(path, ["-i", source], file.fileno())  # no output named: ffmpeg describes the input
        duration = _DURATION.search(probe.stderr.decode(errors="replace"))
        seconds = 0.0 if duration is None else sum(float(x) * 60**i for i, x in enumerate(reversed(duration.groups())))
        for seek in ([seconds / 2] if seconds > 0 else []) + [0.0]:
            grab = _ffmpeg(path, ["-v", "error", "-ss", f"{seek:.3f}", "-i", source, *ONE_PNG_FRAME], file.fileno())
            if grab.returncode == 0 and grab.stdout:
                with open_image(grab.stdout, ("PNG",), fail) as image:
                    rgb = read_pixels(image, fail, mode="RGB")
                return np.concatenate([rgb, np.full(rgb.shape[:2] + (1,), 255, np.uint8)], axis=2)
    reason = grab.stderr.decode(errors="replace").strip().splitlines()[-1:] or ["no frames"]
    raise fail(reason[0])


def representative_frame(item: ReviewItem) -> np.ndarray:
    """The picture that stands for ``item``: (H, W, 4) uint8 sRGB, straight alpha.

    Raises
    ------
    InputError
        The file is missing or cannot be decoded.
    """
    path = item.shown_file
    if item.kind == "video":
        return _video_frame(path)
    from skinrender.golden import load_image

    image = load_image(path)
    if image.shape[2] == 3:
        image = np.concatenate([image, np.full(image.shape[:2] + (1,), 255, np.uint8)], axis=2)
    return image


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


def _file_settings(files: Sequence[str]) -> dict[str, str]:
    return {"frames": str(len(files))} if len(files) > 1 else {}


def collect_items(paths: Sequence[str | Path], *, exclude: Sequence[str | Path] = ()) -> list[ReviewItem]:
    """Find the outputs in ``paths`` (video or image files, or folders searched recursively).

    Labels start with the name of the folder given. Folders in ``exclude`` are not searched (a
    gallery written inside the folder it reviews does not review itself the next time).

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
                items.append(ReviewItem(_label(path, Path(folder), name), tuple(files), _file_settings(files)))
    if not items:
        shown = ", ".join(str(p) for p in paths)
        raise InputError(f"{shown}: no videos or PNG/EXR images to review")
    return items
