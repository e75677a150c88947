"""One writer per output: an exclusive lock file in the output folder while a run writes.

Two renders into one folder used to both exit 0 while one run's frames were lost. A writer now
holds ``.skinrender-<key>.<frames>.lock`` beside its output, created with ``O_EXCL`` (so two
processes cannot both create it) and holding the writer's pid and host. The key is a hash of the
output's canonical name, so ``a/%04d.png`` and ``a/####.png`` take the same lock; ``<frames>`` is
``first-last`` (or ``all``), so the chunks of one batch job, which write disjoint frame ranges of
one sequence, do not exclude each other while overlapping ranges do. The range is in the numbers
the files have on disk (``--first-number`` shifts them), so two runs that number their frames
differently still exclude each other exactly where they would write the same files.

The lock's content is written to a temporary beside it first and hard-linked to the lock's
name (which, like ``O_EXCL``, fails when the name exists), so a lock never exists without its
content: a full disk or a file-size limit while writing it is an :class:`OutputError` that
leaves nothing behind. (Where ``link(2)`` fails, on a filesystem without hard links, the lock is
created in place with ``O_EXCL`` and removed again if writing it fails.)

A lock whose pid is gone on this host is stale (a crashed or killed run) and is taken over, and
so is a lock file that holds no lock at all (empty or not skinrender's JSON: left by a run
that died while creating it in place); an empty one younger than a second may be being written
still, so it is read once more after that second. One held by a live process makes the second
run fail with :class:`~skinrender.errors.OutputBusyError` naming that process; something that is
not a regular file under a lock's name is never removed, and the message says what it is.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import socket
import stat
import time
from types import TracebackType

from skinrender.atomic import describe_os_error, temporary_name
from skinrender.errors import OutputBusyError, OutputError
from skinrender.options import whole_number
from skinrender.output.targets import Target

__all__ = ["OutputLock", "output_key", "remove_stale_locks"]

LOCK_PREFIX = ".skinrender-"
LOCK_SUFFIX = ".lock"
_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
_MAX_LOCK_BYTES = 4096
_FRESH_SECONDS = 1.0  # an empty lock younger than this may be being written in place


def output_key(target: Target) -> str:
    """The canonical file name of ``target``: a sequence as ``prefix%0Nd suffix`` (a literal ``%``
    as ``%%``), whatever its spelling."""
    if target.kind == "video" or target._single:
        return os.path.basename(target.path)
    prefix, suffix = (os.path.basename(part).replace("%", "%%") for part in (target._prefix, target._suffix))
    return f"{prefix}%0{max(target._digits, 1)}d{suffix}"


def _overlap(a: tuple[int, int] | None, b: tuple[int, int] | None) -> bool:
    return a is None or b is None or (a[0] <= b[1] and b[0] <= a[1])


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return pid > 0
    return True


def remove_stale_locks(folder: str) -> list[str]:
    """Remove the locks in ``folder`` whose process is gone (a killed batch worker); returns their names."""
    try:
        names = [n for n in os.listdir(folder) if n.startswith(LOCK_PREFIX) and n.endswith(LOCK_SUFFIX)]
    except OSError:
        return []
    removed = []
    for name in names:
        path = os.path.join(folder, name)
        if OutputLock._holder(path) is None:
            OutputLock._remove_stale(path)
            removed.append(name)
    return removed


class _NotALock(Exception):
    """What is at a lock's name cannot be a lock; the message says why ("is a folder")."""


def _read_lock(path: str) -> tuple[bytes, float]:
    """The content of the lock file at ``path`` and its age in seconds (never follows a link).

    Raises
    ------
    FileNotFoundError
        No lock there.
    _NotALock
        A link, something other than a regular file, or a file that cannot be read.
    """
    try:
        _check_regular(os.lstat(path).st_mode)  # before opening: opening a device can have effects
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0))
    except (FileNotFoundError, _NotALock):
        raise
    except OSError as exc:
        raise _NotALock(f"cannot be read ({exc.strerror or exc})") from None
    try:
        st = os.fstat(fd)
        _check_regular(st.st_mode)  # swapped since the lstat
        try:
            return os.read(fd, _MAX_LOCK_BYTES), time.time() - st.st_mtime
        except OSError as exc:
            raise _NotALock(f"cannot be read ({exc.strerror or exc})") from None
    finally:
        os.close(fd)


def _check_regular(mode: int) -> None:
    if stat.S_ISLNK(mode):
        raise _NotALock("is a symlink")
    if stat.S_ISDIR(mode):
        raise _NotALock("is a folder")
    if not stat.S_ISREG(mode):
        raise _NotALock("is not a regular file")


def _write_new(path: str, data: bytes) -> tuple[int, int]:
    """Create ``path`` exclusively holding ``data``; on any failure it is removed again.

    Returns its (device, inode); raises FileExistsError when the name is taken, OSError else.
    """
    fd = os.open(path, _FLAGS, 0o644)
    try:
        view = memoryview(data)
        while view:  # a file-size limit shortens a write before it fails it
            view = view[os.write(fd, view) :]
        st = os.fstat(fd)
    except BaseException:
        os.close(fd)
        with contextlib.suppress(OSError):
            os.unlink(path)  # created exclusively above: ours
        raise
    os.close(fd)
    return st.st_dev, st.st_ino


def _place(path: str, data: bytes) -> tuple[int, int]:
    """Create the lock ``path`` holding ``data`` whole or not at all (see the module docstring).

    Returns its (device, inode). Raises FileExistsError when a lock is there, OSError when it
    cannot be written (nothing is left behind).
    """
    folder, name = os.path.split(path)
    temporary = os.path.join(folder, temporary_name(name))
    inode = _write_new(temporary, data)
    try:
        os.link(temporary, path, follow_symlinks=False)
    except FileExistsError:
        raise
    except OSError:
        # No hard links on this filesystem (or link(2) failing for another reason): in place,
        # which reports its own failure if it has one.
        return _write_new(path, data)
    finally:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
    return inode


class OutputLock:
    """The lock of one output (see the module docstring); acquire on construction, release once.

    Parameters
    ----------
    target : the output
    frames : (first, last) frames of the render this run writes, or None for the whole output;
        locked as the numbers their files have (:meth:`Target.number`), which ``self.frames`` holds
    """

    def __init__(self, target: Target, frames: tuple[int, int] | None = None) -> None:
        self.target = target
        self.frames = None if frames is None else (target.number(frames[0]), target.number(frames[1]))
        self.folder = target.folder
        digest = hashlib.sha256(output_key(target).encode("utf-8", "surrogateescape")).hexdigest()[:16]
        self._stem = f"{LOCK_PREFIX}{digest}."
        span = "all" if self.frames is None else f"{self.frames[0]}-{self.frames[1]}"
        self.path = os.path.join(self.folder, f"{self._stem}{span}{LOCK_SUFFIX}")
        self._identity = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "output": target.path,
            "frames": None if self.frames is None else list(self.frames),
        }
        self._inode: tuple[int, int] | None = None
        self._create()
        try:
            self._check_others()
        except BaseException:
            self.release()
            raise

    def release(self) -> None:
        """Remove the lock file if it is still this run's."""
        if self._inode is None:
            return
        inode, self._inode = self._inode, None
        try:
            st = os.lstat(self.path)
            if (st.st_dev, st.st_ino) == inode:
                os.unlink(self.path)
        except OSError:
            pass  # the folder is gone, or someone removed the lock by hand

    def _create(self) -> None:
        data = json.dumps(self._identity).encode()
        for _ in range(2):
            try:
                self._inode = _place(self.path, data)
            except FileExistsError:
                holder = self._holder(self.path)
                if holder is not None:
                    raise self._busy(holder) from None
                self._remove_stale(self.path)
                continue
            except OSError as exc:
                raise OutputError(f"cannot lock {self.target.path}: {describe_os_error(exc, self.path)}") from exc
            return
        raise OutputBusyError(f"{self.target.path}: cannot take the lock {self.path}; it keeps reappearing")

    def _check_others(self) -> None:
        try:
            names = os.listdir(self.folder)
        except OSError:
            return
        own = os.path.basename(self.path)
        for name in names:
            if name == own or not (name.startswith(self._stem) and name.endswith(LOCK_SUFFIX)):
                continue
            span = name[len(self._stem) : -len(LOCK_SUFFIX)]
            first, dash, last = span.partition("-")
            low, high = (whole_number(first), whole_number(last)) if dash else (None, None)
            other = (low, high) if low is not None and high is not None else None
            if not _overlap(self.frames, other):
                continue
            path = os.path.join(self.folder, name)
            holder = self._holder(path)
            if holder is not None:
                raise self._busy(holder)
            self._remove_stale(path)

    @staticmethod
    def _holder(path: str) -> dict | None:
        """The live process that holds the lock at ``path``, or None when the lock is stale.

        Something that cannot be a lock (a link, a folder, an unreadable file) is reported as
        held, with ``problem`` saying what it is: it is never removed.
        """
        for look in range(2):
            try:
                data, age = _read_lock(path)
            except FileNotFoundError:
                return None
            except _NotALock as exc:
                return {"path": path, "problem": str(exc)}
            if data or age >= _FRESH_SECONDS or look:
                break
            time.sleep(min(_FRESH_SECONDS, _FRESH_SECONDS - age))  # just created in place (a clock ahead: 1 s)
        try:
            holder = json.loads(data)
            pid, host = int(holder["pid"]), str(holder["host"])
        except (ValueError, KeyError, TypeError):
            return None  # garbage, not a lock: no writer of this version ever leaves one
        if host == socket.gethostname() and not _alive(pid):
            return None
        return {**holder, "path": path}

    @staticmethod
    def _remove_stale(path: str) -> None:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(path)

    def _busy(self, holder: dict) -> OutputBusyError:
        if "problem" in holder:
            return OutputBusyError(
                f"{self.target.path}: {holder['path']} is in the way of this output's lock: it {holder['problem']}; "
                "remove it, or write the output elsewhere"
            )
        frames = holder.get("frames")
        what = "" if not frames else f" frames {frames[0]}-{frames[1]} of"
        return OutputBusyError(
            f"{self.target.path}: another skinrender process (pid {holder.get('pid')} on {holder.get('host')}) is "
            f"writing{what} this output; wait for it to finish, or remove {holder['path']} if that process is gone"
        )

    def __enter__(self) -> OutputLock:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.release()
