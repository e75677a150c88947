"""Image sequences: frames encoded by a small thread pool and published atomically.

Each frame is written to a temporary created exclusively in its own folder and published under
its final name by the run's existing-output policy (:mod:`skinrender.atomic`), so a frame file
only ever appears whole and never through a planted link. The folder is opened once, when the
writer opens (through a link if the user named one), and every frame is created and renamed
relative to that descriptor: a folder renamed or swapped for a link mid-run does not redirect
the frames still to come. Two workers encode while the caller renders
(zlib and the numpy filtering release the GIL), and at most ``max_pending`` frames wait, so memory
stays bounded whatever the frame count. A worker's failure surfaces as :class:`OutputError` on the
next ``write`` or on ``close``. ``published`` counts the frames this writer put under their names
and ``kept`` those whose finished file it found there and kept (``"skip"``).
"""

from __future__ import annotations

import os
import time
from collections import deque
from collections.abc import Callable, Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, Literal

import numpy as np

from skinrender.atomic import TemporaryOutput, describe_os_error, sync_folder_fd
from skinrender.errors import OutputError
from skinrender.output.completeness import frame_is_finished, publish_policy
from skinrender.output.lifecycle import WriterLifecycle
from skinrender.output.targets import Target

__all__ = ["ImageSequenceWriter"]

SaveFunction = Callable[..., None]  # (temporary: TemporaryOutput, rgba, depth[, header=...]) -> None
FrameHeader = Callable[[int], Mapping[str, Any]]  # frame index -> file header attributes (EXR)
_FOLDER_FLAGS = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_CLOEXEC", 0)


class ImageSequenceWriter(WriterLifecycle):
    """FrameWriter for PNG and EXR sequences (see :func:`skinrender.output.open_writer`)."""

    def __init__(
        self,
        target: Target,
        *,
        width: int,
        height: int,
        wants: Literal["srgb8", "linear"],
        save: SaveFunction,
        needs_depth: bool = False,
        existing: str = "refuse",
        frames: tuple[int, int] | None = None,
        lock: bool = True,
        frame_header: FrameHeader | None = None,
        workers: int = 2,
        max_pending: int = 4,
    ) -> None:
        self._open_output(target, frames, lock)
        try:
            self._folder_fd: int | None = os.open(target.folder, _FOLDER_FLAGS)
        except OSError as exc:
            self._release(failed=True)
            raise OutputError(f"cannot open output folder {target.folder}: {exc.strerror or exc}") from exc
        self.target = target
        self._existing = existing
        self.wants = wants
        self.encode_seconds = 0.0
        self.published = 0
        self.kept = 0
        self._shape = (height, width, 4)
        self._dtype = np.dtype(np.uint8 if wants == "srgb8" else np.float32)
        self._save = save
        self._needs_depth = needs_depth
        self._frame_header = frame_header
        self._max_pending = max_pending
        self._pending: deque[tuple[str, Future]] = deque()
        self._pool: ThreadPoolExecutor | None = ThreadPoolExecutor(workers, thread_name_prefix="skinrender-encode")

    def write(self, index: int, rgba: np.ndarray, depth: np.ndarray | None = None) -> None:
        """Queue frame ``index``; blocks while ``max_pending`` frames are still being encoded.

        Parameters
        ----------
        index : int
            Frame number in the whole render (names the file).
        rgba : (H, W, 4) uint8 for ``wants == "srgb8"``, float32 for ``"linear"``
        depth : (H, W) float32, optional
        """
        if self._pool is None:
            raise ValueError(f"{self.target.path}: write after close")
        if rgba.shape != self._shape or rgba.dtype != self._dtype:
            raise ValueError(f"frame {index}: expected {self._shape} {self._dtype}, got {rgba.shape} {rgba.dtype}")
        if depth is None and self._needs_depth:
            raise ValueError(f"frame {index}: {self.target.path} stores depth but no depth array was given")
        if depth is not None and depth.shape != self._shape[:2]:
            raise ValueError(f"frame {index}: depth shape {depth.shape}, expected {self._shape[:2]}")
        self._collect_finished()
        while len(self._pending) >= self._max_pending:
            self._collect_oldest()
        path = self.target.frame_path(index)
        # Copies, because the caller may reuse its buffers while the worker encodes (~1 ms at 720p).
        depth_copy = None if depth is None else depth.copy()
        extra = {} if self._frame_header is None else {"header": self._frame_header(index)}
        self._pending.append((path, self._pool.submit(self._publish, path, rgba.copy(), depth_copy, extra)))

    def close(self) -> None:
        """Finish every queued frame; raise OutputError if any of them failed."""
        if self._pool is None:
            return
        try:
            while self._pending:
                self._collect_oldest()
        except BaseException:
            self._abort()
            self._release(failed=True)
            raise
        self._pool.shutdown()
        self._pool = None
        self._close_folder(sync=True)  # the renames of every frame, synced once
        self._release(failed=False)

    def _abort(self) -> None:
        """Drop frames not yet started, let running ones finish (they publish whole or not at all)."""
        if self._pool is None:
            return
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._pool = None
        for _, future in self._pending:
            if not future.cancelled() and future.exception() is None:
                self._account(*future.result())
        self._pending.clear()
        self._close_folder(sync=False)

    def _close_folder(self, sync: bool) -> None:
        if self._folder_fd is None:
            return
        fd, self._folder_fd = self._folder_fd, None
        try:
            if sync:
                sync_folder_fd(fd)
        finally:
            os.close(fd)

    def _publish(
        self, path: str, rgba: np.ndarray, depth: np.ndarray | None, extra: Mapping[str, Any]
    ) -> tuple[float, bool]:
        started = time.perf_counter()
        existing = publish_policy(self._existing, path, lambda name: frame_is_finished(name, self.target.format))
        # The folder is synced once for all frames, in close().
        out = TemporaryOutput(path, existing=existing, sync_dir=False, dir_fd=self._folder_fd)
        try:
            self._save(out, rgba, depth, **extra)
        except BaseException:
            out.discard()
            raise
        published = out.commit()
        return time.perf_counter() - started, published

    def _account(self, seconds: float, published: bool) -> None:
        self.encode_seconds += seconds
        self.published += published
        self.kept += not published

    def _collect_finished(self) -> None:
        """Account for finished frames and raise the first failure among those already done."""
        while self._pending and self._pending[0][1].done():
            self._collect_oldest()
        for path, future in self._pending:
            failure = future.exception() if future.done() else None
            if isinstance(failure, OSError):
                raise OutputError(describe_os_error(failure, path)) from failure
            if failure is not None:
                raise failure

    def _collect_oldest(self) -> None:
        path, future = self._pending[0]
        try:
            result = future.result()
        except OSError as exc:
            self._pending.popleft()
            raise OutputError(describe_os_error(exc, path)) from exc
        except BaseException:
            self._pending.popleft()
            raise
        self._pending.popleft()
        self._account(*result)
