"""Video files through the ffmpeg that imageio-ffmpeg bundles.

The rgba bytes of each frame go straight from the array to ffmpeg's stdin (no copy, no
conversion in Python); ffmpeg converts to the codec's pixel format. The file is written into a
temporary created exclusively beside the video (:mod:`skinrender.atomic`), which ffmpeg reaches
through its inherited descriptor (``/proc/self/fd/N``), never through a name that could be
swapped for a link. ffmpeg runs in its own session, so Ctrl-C reaches only Python: the writer then
closes ffmpeg's input, ffmpeg finishes the file normally, and what was written so far stays
playable under the final name (an incomplete video, as :mod:`~skinrender.output.completeness`
tells).

ffmpeg is not taken at its word. Each frame must be accepted, and the file finished once the
input is closed, within a time proportional to the work (``HANG_BASE_SECONDS`` and
``HANG_SECONDS_PER_MIB``); past it, or on an interruption, ffmpeg's whole process group is
killed. A file is published only once it is checked: not empty and holding every frame sent
(counted by ffmpeg). Under ``"skip"`` it replaces an existing video that is not complete and
leaves a complete one (:func:`~skinrender.output.completeness.publish_policy`). ``published``
then says how many frames of this run are under the final name.

We start ffmpeg ourselves rather than through ``imageio_ffmpeg.write_frames`` because that helper
neither reports ffmpeg's exit status nor keeps its error output, so a failed encode (unknown
``--codec``, disk full while writing the index) would pass silently.
"""

from __future__ import annotations

import math
import os
import select
import signal
import subprocess
import tempfile
import time
from fractions import Fraction
from typing import Literal

import numpy as np

from skinrender.atomic import TemporaryOutput
from skinrender.errors import OptionError, OutputError
from skinrender.job import OutputSpec
from skinrender.output.completeness import (
    COMMENT_FORMATS,
    frames_comment,
    publish_policy,
    video_frames,
    video_is_complete,
)
from skinrender.output.encoders import DEFAULT_CODECS, check_encoding
from skinrender.output.lifecycle import WriterLifecycle
from skinrender.output.targets import Target

__all__ = ["VideoWriter", "check_video", "check_video_size", "ffmpeg_arguments", "fps_fraction", "pixel_format"]

_NTSC_BASES = (24, 30, 48, 60, 120)
_MUXERS = {"mp4": "mp4", "webm": "webm", "gif": "gif", "mov": "mov"}
# The pixel format each container is encoded in: (opaque, with alpha). GIF's is what paletteuse
# hands the encoder.
_PIXEL_FORMATS = {
    "mp4": ("yuv420p", "yuv420p"),
    "webm": ("yuv420p", "yuva420p"),
    "gif": ("pal8", "pal8"),
    "mov": ("yuv444p10le", "yuva444p10le"),
}
# The frames are sRGB-encoded; tag BT.709 primaries and matrix so players show the colours that
# were rendered, and convert with that matrix explicitly: ffmpeg before 7.1 (older imageio-ffmpeg
# builds) ignores the tags and converts with BT.601.
_YUV_TAGS = ["-colorspace", "bt709", "-color_primaries", "bt709", "-color_trc", "iec61966-2-1", "-color_range", "tv"]
_BT709 = "scale=out_color_matrix=bt709:out_range=tv"
_STDERR_TAIL = 2000
# ffmpeg is taken for hung when it does not accept a frame, or finish the file once its input is
# closed, within a base time (start-up, the trailer, a small +faststart rewrite) plus an allowance
# per MiB of frames it has to take or still holds (and of the file it may rewrite). The allowance
# is tens of times what libx264 -preset veryslow needs on one core, so only a stuck encoder meets
# it, while a stuck encoder of small frames is given up on within seconds.
HANG_BASE_SECONDS = 5.0
HANG_SECONDS_PER_MIB = 4.0
# Frames an encoder may hold unencoded when its input closes (x264's largest lookahead and frame
# threads); GIF holds the whole clip (one palette for all frames).
_ENCODER_BACKLOG_FRAMES = 300
# After Ctrl-C (SIGTERM, SIGHUP) ffmpeg gets this long to finish the frames it has into a playable
# file; then it is killed and nothing is kept, so an interrupted run always ends within seconds.
INTERRUPT_GRACE_SECONDS = 2.0
_MIB = 1024**2


def fps_fraction(fps: float | Fraction) -> Fraction:
    """The exact frame rate: 23.976, 29.97, 59.94 ... mean 24000/1001, 30000/1001, 60000/1001.

    Raises
    ------
    OptionError
        ``fps`` not positive and finite.
    """
    if isinstance(fps, Fraction):
        rate = fps
    else:
        if not (math.isfinite(fps) and fps > 0):
            raise OptionError(f"--fps {fps}: must be a positive number")
        rate = Fraction(fps).limit_denominator(1001)
        for base in _NTSC_BASES:
            if abs(fps - base * 1000 / 1001) < 1e-3:
                rate = Fraction(base * 1000, 1001)
    if rate <= 0:
        raise OptionError(f"--fps {fps}: must be a positive number")
    return rate


def check_video_size(fmt: str, width: int, height: int, pad: bool) -> None:
    """Raise OptionError when ``fmt`` cannot store frames of this size (odd sizes in mp4 without pad)."""
    if fmt == "mp4" and (width % 2 or height % 2) and not pad:
        raise OptionError(
            f"--size {width}x{height}: mp4 output needs even width and height (H.264 yuv420p); "
            f"use --size {width - width % 2}x{height - height % 2}, --pad, or write PNG frames"
        )


def pixel_format(fmt: str, alpha: bool) -> str:
    """The pixel format a ``fmt`` video is encoded in (``alpha``: the background is transparent)."""
    return _PIXEL_FORMATS[fmt][alpha]


def check_video(fmt: str, spec: OutputSpec, *, width: int, height: int, alpha: bool) -> None:
    """What a ``fmt`` video of this size cannot be, refused before anything is rendered: an odd
    size for mp4 (:func:`check_video_size`), and a codec, preset or pixel format this ffmpeg
    cannot write (:func:`~skinrender.output.encoders.check_encoding`).

    Raises
    ------
    OptionError
        Naming the option at fault.
    """
    check_video_size(fmt, width, height, spec.pad)
    import imageio_ffmpeg

    try:
        ffmpeg = imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:
        return  # the writer reports the missing ffmpeg
    check_encoding(ffmpeg, fmt, spec.codec, spec.preset, pixel_format(fmt, alpha), alpha)


def ffmpeg_arguments(fmt: str, *, alpha: bool, spec: OutputSpec, width: int, height: int) -> list[str]:
    """The output-side ffmpeg arguments (codec, pixel format, filters, quality) for ``fmt``."""
    codec = ["-c:v", spec.codec or DEFAULT_CODECS[fmt]]
    pix_fmt = ["-pix_fmt", pixel_format(fmt, alpha)]
    preset = [] if spec.preset is None else ["-preset", spec.preset]  # None: the encoder's own
    filters = []
    if fmt == "mp4":
        if spec.pad and (width % 2 or height % 2):
            filters.append("pad=ceil(iw/2)*2:ceil(ih/2)*2")
        filters.append(_BT709)
        args = [*codec, *pix_fmt, "-crf", str(spec.crf), *preset]
        return ["-vf", ",".join(filters), *args, *_YUV_TAGS, "-movflags", "+faststart"]
    if fmt == "webm":
        args = [*codec, *pix_fmt, "-crf", str(spec.crf), *preset, "-b:v", "0", "-row-mt", "1"]
        return ["-vf", _BT709, *args, *_YUV_TAGS]
    if fmt == "gif":
        # One palette for the whole clip: palettegen sees every frame before paletteuse starts,
        # so ffmpeg holds the clip in memory (fine for GIF-sized clips).
        opaque = "" if alpha else "format=rgb24,"
        graph = f"{opaque}split[frames][stats];[stats]palettegen=stats_mode=full[palette];[frames][palette]paletteuse"
        return ["-vf", graph, *codec, *preset, "-loop", "0"]
    if fmt == "mov":
        return ["-vf", _BT709, *codec, "-profile:v", "4444", *pix_fmt, *preset, "-vendor", "apl0", *_YUV_TAGS]
    raise ValueError(f"not a video format: {fmt!r}")


def _output_rate(fmt: str, rate: Fraction) -> list[str]:
    """The rate again on the output side: the encoder's time base then is exactly 1/rate (from the
    input side alone ffmpeg rounds an uncommon ratio such as 120000/1003 to 120). Not for GIF, whose
    centisecond delays cannot hold most rates; ffmpeg keeps its nearest delays."""
    return [] if fmt == "gif" else ["-r", str(rate)]


def _completeness_tag(fmt: str, frames: int | None, front: int | None) -> list[str]:
    """Record the frames meant to be written, so an interrupted video is told from a whole one,
    and the frame facing the model's front (:mod:`skinrender.output.front`)."""
    if frames is None or fmt not in COMMENT_FORMATS:
        return []
    return ["-metadata", f"comment={frames_comment(frames, front)}"]


class _Stalled(Exception):
    """ffmpeg did not take a frame within its time."""


class VideoWriter(WriterLifecycle):
    """FrameWriter for mp4, webm, gif and mov (see :func:`skinrender.output.open_writer`).

    Attributes
    ----------
    published : int
        Frames of this run under the final name (after ``close``, or after an interruption that
        kept a playable file).
    kept : int
        Frames not published because ``"skip"`` found a complete video there and kept it.
    """

    wants: Literal["srgb8", "linear"] = "srgb8"

    def __init__(
        self,
        target: Target,
        *,
        fps: float | Fraction,
        width: int,
        height: int,
        alpha: bool,
        spec: OutputSpec,
        frames: int | None = None,
        front: int | None = None,
    ) -> None:
        check_video_size(target.format, width, height, spec.pad)
        import imageio_ffmpeg

        try:
            ffmpeg = imageio_ffmpeg.get_ffmpeg_exe()
        except RuntimeError as exc:
            raise OutputError(f"cannot write {target.path}: no ffmpeg found ({exc})") from exc
        rate = fps_fraction(fps)
        self.target = target
        self.encode_seconds = 0.0
        self.frames_written = 0
        self.published = 0
        self.kept = 0
        self._meant = frames
        self._existing = spec.existing
        self._shape = (height, width, 4)
        self._frame_bytes = height * width * 4
        self._next_index: int | None = None
        # Until __init__ returns no ``with`` owns this writer, so each step undoes the ones before it
        # on any exception, Ctrl-C included: a writer that never opened leaves no lock, temporary or ffmpeg.
        self._stderr = tempfile.TemporaryFile()  # already unlinked: closing it is all its clean-up
        try:
            self._open_output(target, None, lock=True)
        except BaseException:
            self._stderr.close()
            raise
        try:
            self._temporary = TemporaryOutput(target.path, existing=spec.existing)
        except BaseException:
            self._stderr.close()
            self._release(failed=True)
            raise
        self._process: subprocess.Popen | None = None
        try:
            command = [
                ffmpeg, "-hide_banner", "-loglevel", "error", "-y",
                "-f", "rawvideo", "-pix_fmt", "rgba", "-s", f"{width}x{height}", "-framerate", str(rate), "-i", "-",
                "-an", *_output_rate(target.format, rate), *ffmpeg_arguments(target.format, alpha=alpha, spec=spec, width=width, height=height),
                *_completeness_tag(target.format, frames, front),
                "-f", _MUXERS[target.format], self._temporary.reopen_path,
            ]  # fmt: skip
            fd = self._temporary.fd
            assert fd is not None  # just created; only closing it clears it
            # Unbuffered: a frame goes to the pipe in our own timed writes, and closing the pipe
            # never blocks flushing a buffer into an ffmpeg that stopped reading.
            self._process = subprocess.Popen(
                command,
                bufsize=0,
                stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL,
                stderr=self._stderr,
                start_new_session=True,
                pass_fds=(fd,),
            )
            assert self._process.stdin is not None  # started with stdin=PIPE
            os.set_blocking(self._process.stdin.fileno(), False)
        except BaseException as exc:
            self._kill()
            self._discard()  # closes the log and removes the temporary
            self._release(failed=True)
            if isinstance(exc, OSError):
                raise OutputError(f"cannot start ffmpeg ({ffmpeg}) for {target.path}: {exc.strerror or exc}") from exc
            raise

    def write(self, index: int, rgba: np.ndarray, depth: np.ndarray | None = None) -> None:
        """Send frame ``index`` (consecutive indices) to ffmpeg; ``depth`` is ignored.

        Parameters
        ----------
        index : int
        rgba : (H, W, 4) uint8, sRGB, straight alpha, row 0 at the top
        depth : unused

        Raises
        ------
        OutputError
            ffmpeg failed, or did not take the frame in time (it is then stopped).
        """
        if self._process is None:
            raise ValueError(f"{self.target.path}: write after close")
        if rgba.shape != self._shape or rgba.dtype != np.uint8:
            raise ValueError(f"frame {index}: expected {self._shape} uint8, got {rgba.shape} {rgba.dtype}")
        if self._next_index is not None and index != self._next_index:
            raise ValueError(f"video frames must come in order: got frame {index}, expected {self._next_index}")
        if self._temporary.unlinked():
            self._finish(INTERRUPT_GRACE_SECONDS)
            self._discard()
            raise OutputError(
                f"cannot write {self.target.path}: the output folder {self.target.folder} was removed "
                f"during the render (after {self.frames_written} frames)"
            )
        started = time.perf_counter()
        seconds = _hang_seconds(self._frame_bytes)
        try:
            self._send(np.ascontiguousarray(rgba).data.cast("B"), seconds)
        except _Stalled:
            self._kill()
            self._discard()
            raise OutputError(
                f"ffmpeg stopped taking frames for {self.target.path}: frame {index} was not accepted within "
                f"{seconds:.0f} s, so ffmpeg was stopped; nothing was written"
            ) from None
        except OSError as exc:  # BrokenPipeError: ffmpeg stopped; its log says why
            message = self._failure(self._finish(HANG_BASE_SECONDS), early=True)
            self._discard()
            raise OutputError(message) from exc
        self.encode_seconds += time.perf_counter() - started
        self.frames_written += 1
        self._next_index = index + 1

    def close(self) -> None:
        """Finish the file, check it and publish it; raise OutputError if ffmpeg failed or hung, or
        the file does not hold the frames sent."""
        if self._process is None:
            return
        if self.frames_written == 0:
            self._abort()
            self._release(failed=True)
            raise OutputError(f"{self.target.path}: no frames were written, so no video was made")
        started = time.perf_counter()
        seconds = self._finish_seconds()
        try:
            returncode = self._finish(seconds)
            self.encode_seconds += time.perf_counter() - started
            if returncode is None:
                raise OutputError(
                    f"ffmpeg did not finish {self.target.path} within {seconds:.0f} s of its last frame, so it "
                    "was stopped; nothing was written"
                )
            if returncode != 0:
                raise OutputError(self._failure(returncode))
            held = self._held()
            if held != self.frames_written:
                shown = "is empty" if held == 0 else f"holds {held} of the {self.frames_written} frames sent"
                raise OutputError(
                    f"ffmpeg reported success, but the video it made for {self.target.path} {shown}; "
                    "nothing was written"
                )
            self._publish(held)
        except BaseException:
            self._kill()
            self._discard()
            self._release(failed=True)
            raise
        self._release(failed=False)

    def _abort(self) -> None:
        """Stop after an exception: keep what was encoded if ffmpeg finishes it within
        ``INTERRUPT_GRACE_SECONDS``, else kill it; never raise but for a second interruption."""
        if self._process is None:
            return
        try:
            # ffmpeg's count decides: an interruption may come between a frame reaching ffmpeg
            # and frames_written counting it.
            held = self._held() if self._finish(INTERRUPT_GRACE_SECONDS) == 0 else 0
            if held > 0:
                self._publish(held)
                return
        except OutputError:
            pass  # the exception in flight is the one to report
        except BaseException:
            self._kill()
            self._discard()
            raise
        self._discard()

    def _send(self, data: memoryview, seconds: float) -> None:
        """Write ``data`` to ffmpeg's stdin, all of it within ``seconds`` or raise _Stalled."""
        assert self._process is not None and self._process.stdin is not None  # only while ffmpeg runs
        fd = self._process.stdin.fileno()
        deadline = time.monotonic() + seconds
        poller = select.poll()
        poller.register(fd, select.POLLOUT)
        while data:
            left = deadline - time.monotonic()
            if left <= 0:
                raise _Stalled
            if not poller.poll(left * 1000):
                continue
            try:
                data = data[os.write(fd, data) :]
            except BlockingIOError:
                continue  # the pipe filled between poll and write

    def _finish_seconds(self) -> float:
        """How long ffmpeg may take to finish once its input closes: the frames it may still hold,
        and the file it may rewrite (+faststart)."""
        held = self.frames_written if self.target.format == "gif" else min(self.frames_written, _ENCODER_BACKLOG_FRAMES)
        fd = self._temporary.fd
        size = os.fstat(fd).st_size if fd is not None else 0
        return _hang_seconds(held * self._frame_bytes + size)

    def _finish(self, seconds: float) -> int | None:
        """Close ffmpeg's input and wait up to ``seconds`` for it to write the trailer; returns
        its exit status, or None when it did not finish in time (it is then killed)."""
        assert self._process is not None and self._process.stdin is not None  # only while ffmpeg runs
        try:
            self._process.stdin.close()
        except OSError:
            pass  # ffmpeg already gone; its exit status tells
        try:
            return self._process.wait(seconds)
        except subprocess.TimeoutExpired:
            self._kill()
            return None
        except BaseException:
            self._kill()
            raise

    def _kill(self) -> None:
        """Kill ffmpeg's process group (what it started too) and reap it; nothing if it is gone."""
        if self._process is None or self._process.returncode is not None:
            return
        try:
            os.killpg(self._process.pid, signal.SIGKILL)  # its own session: the group is ffmpeg's
        except OSError:
            self._process.kill()
        self._process.wait()

    def _held(self) -> int:
        """The frames the finished temporary holds, counted by ffmpeg (0 for an empty file)."""
        return video_frames(self._temporary.reopen_path)[0]

    def _publish(self, held: int) -> None:
        """Publish the checked temporary, which holds ``held`` frames, by :func:`publish_policy`."""
        self._process = None
        self._stderr.close()
        if self._temporary.unlinked():
            raise OutputError(
                f"cannot write {self.target.path}: the output folder {self.target.folder} was removed during the render"
            )
        meant = self._meant if self._meant is not None else held
        self._temporary.existing = publish_policy(
            self._existing, self.target.path, lambda path: video_is_complete(path, meant)
        )
        if self._temporary.commit():  # removes the temporary itself if it fails
            self.published = held
        else:
            self.kept = held

    def _discard(self) -> None:
        self._process = None
        if not self._stderr.closed:
            self._stderr.close()
        self._temporary.discard()

    def _failure(self, returncode: int | None, early: bool = False) -> str:
        """Why ffmpeg failed (``early``: it stopped taking frames): its log, or how it ended when it
        said nothing."""
        self._stderr.seek(0)
        log = self._stderr.read().decode("utf-8", "replace").strip()[-_STDERR_TAIL:]
        if "No space left" in log:
            return f"no space left writing {self.target.path}"
        if returncode is not None and returncode < 0:
            reason = _signal_reason(-returncode)
            return f"ffmpeg could not write {self.target.path}: {reason}" + (f"\n{log}" if log else "")
        if log:
            return f"ffmpeg could not write {self.target.path}:\n{log}"
        status = "did not finish" if returncode is None else f"exited with status {returncode}"
        when = " before it had taken every frame" if early else ""
        return f"ffmpeg could not write {self.target.path}: ffmpeg {status}{when}, without a message"


def _hang_seconds(size: int) -> float:
    """How long ffmpeg may take over ``size`` bytes of frames before it is taken for hung."""
    return HANG_BASE_SECONDS + HANG_SECONDS_PER_MIB * size / _MIB


def _signal_reason(number: int) -> str:
    """How ffmpeg ended when a signal killed it."""
    if number == getattr(signal, "SIGXFSZ", None):
        return "killed by SIGXFSZ: the file reached the file-size limit (ulimit -f); raise the limit or write a shorter video"
    try:
        name = signal.Signals(number).name
    except ValueError:
        name = f"signal {number}"
    return f"killed by {name}"
