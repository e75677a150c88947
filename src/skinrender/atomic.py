"""The one way skinrender writes a file: a temporary created exclusively, then published whole.

Anyone who can write into the output folder may plant links there, so nothing here opens a name
that already exists: the temporary is created with ``O_CREAT | O_EXCL | O_NOFOLLOW`` under an
unpredictable name (host, pid and 64 random bits) in the target's own folder, written through its file
descriptor (or through ``/proc/self/fd/N``, which reopens the same inode whatever happens to the
name), flushed with ``fsync`` and then published under the final name by the existing-output
policy:

- ``"refuse"``: ``link(2)`` the temporary to the final name, which fails if anything at all is
  there (a file, a dangling link); the output is refused, nothing is replaced;
- ``"overwrite"``: ``rename(2)`` over the final name, which replaces a symlink itself, never the
  file it points to. Only a regular file (or a link to one, or a dangling link) is replaced: a
  device, FIFO, socket or folder there, or a link to one, is refused (:func:`check_replaceable`),
  so ``--report /dev/null --overwrite`` never replaces ``/dev/null`` (as root it could);
- ``"skip"``: as refuse, but an existing output is kept silently and the temporary dropped.

A writer of many files into one folder (an image sequence) opens the folder once and passes its
descriptor as ``dir_fd``: every create, link, rename and unlink is then relative to that folder,
so swapping the folder's name for a link mid-run cannot send files elsewhere. Files that make one
output together (a gallery) are written with :func:`write_files`: all of them whole before the
first is published.

::

    with TemporaryOutput("out/report.json", existing="refuse") as tmp:
        tmp.file.write(data)           # or hand tmp.reopen_path to an encoder (OpenEXR, ffmpeg)
    # published on a clean exit; removed on any exception, Ctrl-C included
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import os
import re
import secrets
import socket
import stat
from collections.abc import Sequence
from types import TracebackType
from typing import BinaryIO

from skinrender.errors import OutputError, OutputExistsError

__all__ = [
    "EXISTING_POLICIES",
    "TemporaryOutput",
    "check_replaceable",
    "describe_os_error",
    "host_tag",
    "is_temporary_name",
    "remove_stale_temporaries",
    "sync_folder",
    "sync_folder_fd",
    "temporary_name",
    "write_file",
    "write_files",
    "write_json",
]

EXISTING_POLICIES = ("refuse", "overwrite", "skip")
TEMPORARY_SUFFIX = ".part"
_NO_HARD_LINKS = (errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP, errno.EMLINK)  # link(2) failing for want of support
_NAME_ROOM = 120  # characters of the target's name kept in the temporary's (NAME_MAX is 255)
_TEMPORARY = re.compile(r"^\..*\.([0-9a-f]{8})-(\d+)\.[0-9a-f]{16}\.part$")
_CREATE_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)


def describe_os_error(exc: OSError, path: str) -> str:
    """A one-line message for a failure to write ``path``."""
    folder = os.path.dirname(path) or "."
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return f"no space left writing {path}"
    if exc.errno == errno.ENOENT and not os.path.isdir(folder):
        return f"cannot write {path}: the folder {folder} does not exist (removed during the render?)"
    if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        return f"cannot write {path}: permission denied"
    if exc.errno == errno.EISDIR or os.path.isdir(path):
        return f"cannot write {path}: a folder of that name is in the way"
    return f"cannot write {path}: {exc.strerror or exc}"


_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISSOCK, "a socket"),
)


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def _unreplaceable(name: str, dir_fd: int | None = None) -> str | None:
    """What is at ``name`` when an output may not replace it ("a FIFO (named pipe)", "a symlink to
    a folder"), or None when nothing, a regular file, a link to one or a dangling link is there."""
    try:
        st = os.stat(name, dir_fd=dir_fd, follow_symlinks=False)
    except OSError:
        return None  # nothing there, or the folder itself is unusable: writing will say so
    if stat.S_ISREG(st.st_mode):
        return None
    if not stat.S_ISLNK(st.st_mode):
        return _kind(st.st_mode)
    try:
        pointed = os.stat(name, dir_fd=dir_fd)
    except OSError:
        return None  # dangling (or a loop): renaming over the link touches nothing else
    return None if stat.S_ISREG(pointed.st_mode) else f"a symlink to {_kind(pointed.st_mode)}"


def check_replaceable(path: str | os.PathLike, hint: str = "give another path") -> None:
    """Refuse ``path`` as an output when something other than a regular file is there.

    A device, FIFO, socket or folder, or a symlink to one, is never replaced, not even with
    ``--overwrite``: ``--report /dev/null`` means "no report" to its user, not "replace the
    device" (which renaming does, as root). ``hint`` says what to do instead.

    Raises
    ------
    OutputExistsError
        Naming what is there (exit 2).
    """
    shown = os.fspath(path)
    what = _unreplaceable(shown)
    if what is not None:
        raise _not_replaceable(shown, what, hint)


def _not_replaceable(shown: str, what: str, hint: str) -> OutputExistsError:
    return OutputExistsError(
        f"{shown} is {what}; skinrender only replaces regular files, even with --overwrite; {hint}"
    )


def is_temporary_name(name: str) -> bool:
    """Whether ``name`` (a file name, no folder) is one of this module's temporaries."""
    return _TEMPORARY.match(name) is not None


def temporary_name(name: str) -> str:
    """A fresh, unpredictable temporary name for a file to be published as ``name`` (no folder):
    host, pid and 64 random bits, so :func:`remove_stale_temporaries` knows whose it is."""
    return f".{name[:_NAME_ROOM]}.{host_tag()}-{os.getpid()}.{secrets.token_hex(8)}{TEMPORARY_SUFFIX}"


def host_tag() -> str:
    """8 hex digits naming this machine: a pid means nothing on another host sharing the folder."""
    return hashlib.sha256(socket.gethostname().encode()).hexdigest()[:8]


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # someone else's live process
    return True


def remove_stale_temporaries(folder: str) -> list[str]:
    """Remove temporaries left in ``folder`` by processes that died (a crashed batch worker).

    Only files whose name is a temporary's, made on this host by a pid that is gone, are removed
    (a temporary of a live writer on another machine sharing the folder is left alone); links are
    never followed. Returns the names removed.
    """
    try:
        names = os.listdir(folder)
    except OSError:
        return []
    removed = []
    host = host_tag()
    for name in names:
        match = _TEMPORARY.match(name)
        if match is None or match.group(1) != host or _process_alive(int(match.group(2))):
            continue
        try:
            os.unlink(os.path.join(folder, name))  # unlink never follows a link
            removed.append(name)
        except OSError:
            pass  # gone already, or not ours to remove
    return removed


def sync_folder(folder: str) -> None:
    """fsync a folder so that renames into it survive a power cut (a no-op where unsupported)."""
    try:
        fd = os.open(folder or ".", os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        sync_folder_fd(fd)
    finally:
        os.close(fd)


def sync_folder_fd(folder_fd: int) -> None:
    """fsync an open folder (see :func:`sync_folder`)."""
    try:
        os.fsync(folder_fd)
    except OSError:
        pass  # some filesystems cannot sync a directory; the data itself was synced


def _above_standard_streams(fd: int) -> int:
    """``fd``, moved to 3 or above. In a process started with a standard descriptor closed, a new
    file gets 0, 1 or 2, and an encoder handed it with ``pass_fds`` would take it for its stdin or
    stderr and write its log into the output."""
    if fd > 2:
        return fd
    try:
        return fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 3)
    finally:
        os.close(fd)


def _exists(name: str, dir_fd: int | None) -> bool:
    """``os.path.lexists`` relative to ``dir_fd``."""
    try:
        os.stat(name, dir_fd=dir_fd, follow_symlinks=False)
    except OSError:
        return False
    return True


class TemporaryOutput:
    """A file being written for ``path``; see the module docstring.

    Parameters
    ----------
    path : the final name
    existing : "refuse", "overwrite" or "skip" (see the module docstring)
    sync : fsync the data before publishing
    sync_dir : fsync the folder after publishing (default: as ``sync``; a sequence syncs its
        folder once at the end instead)
    dir_fd : an open descriptor of the folder ``path`` is in: every name is then taken relative to
        it (only the last part of ``path`` is used; the rest is for messages), so the folder is the
        one opened, whatever its name points to now

    Attributes
    ----------
    fd : int
        The descriptor of the temporary, open for writing.
    temporary : str
        Its name (for messages; never reopen it by this name).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        existing: str = "refuse",
        sync: bool = True,
        sync_dir: bool | None = None,
        dir_fd: int | None = None,
    ) -> None:
        if existing not in EXISTING_POLICIES:
            raise ValueError(f"existing must be one of {EXISTING_POLICIES}, got {existing!r}")
        self.path = os.fspath(path)
        self.existing = existing
        self.sync = sync
        self.sync_dir = sync if sync_dir is None else sync_dir
        self._dir_fd = dir_fd
        self._file: BinaryIO | None = None
        folder, name = os.path.split(self.path)
        # The names every system call uses: relative to dir_fd when given, else as the path says.
        self._final = name if dir_fd is not None else self.path
        for _ in range(16):
            temporary = temporary_name(name)
            self._temporary = temporary if dir_fd is not None else os.path.join(folder, temporary)
            try:
                fd = os.open(self._temporary, _CREATE_FLAGS, 0o666, dir_fd=dir_fd)
            except FileExistsError:
                continue  # 64 random bits collided, or someone planted the name: draw again
            except OSError as exc:
                raise OutputError(describe_os_error(exc, self.path)) from exc
            self.fd: int | None = _above_standard_streams(fd)
            self.temporary = os.path.join(folder, temporary)
            self._named = True  # the temporary still has its name (not yet published or removed)
            return
        raise OutputError(f"cannot write {self.path}: could not create a temporary file beside it")

    @property
    def reopen_path(self) -> str:
        """A name an encoder may open that reaches this temporary's inode, not whatever the name
        points to now (``/proc/self/fd/N`` where the system has it; for a child process, pass
        the descriptor with ``pass_fds``)."""
        proc = f"/proc/self/fd/{self.fd}"
        return proc if os.path.exists(proc) else self.temporary  # a system without /proc: by name

    @property
    def file(self) -> BinaryIO:
        """A buffered binary file on the descriptor (closed by :meth:`commit`)."""
        if self.fd is None:
            raise ValueError(f"{self.path}: the temporary is already closed")
        if self._file is None:
            self._file = os.fdopen(self.fd, "wb", closefd=False)
        return self._file

    def unlinked(self) -> bool:
        """True when the temporary no longer has a name (its folder was removed under us)."""
        return self.fd is not None and os.fstat(self.fd).st_nlink == 0

    def commit(self) -> bool:
        """Flush, sync and publish; returns False when ``skip`` kept an existing output.

        Raises
        ------
        OutputExistsError
            ``refuse`` and something is at ``path`` (it is left as it was).
        OutputError
            The data could not be written or published.
        """
        try:
            self.finish()
            return self._publish()
        except OSError as exc:
            self.discard()
            raise OutputError(describe_os_error(exc, self.path)) from exc
        except BaseException:
            self.discard()
            raise

    def finish(self) -> None:
        """Flush, sync (when asked) and close the temporary without publishing it: once every file
        of a group is finished, publishing them needs renames only (:func:`write_files`)."""
        self._close(sync=self.sync)

    def discard(self) -> None:
        """Close and remove the temporary; never raises for a temporary already gone."""
        try:
            self._close(sync=False)
        except OSError:
            pass  # the data is dropped anyway
        if not self._named:
            return  # published: the name may be someone else's by now
        try:
            self._unlink_temporary()
        except OSError:
            pass  # already removed, or its folder is gone

    def _unlink_temporary(self) -> None:
        self._named = False
        os.unlink(self._temporary, dir_fd=self._dir_fd)

    def _close(self, sync: bool) -> None:
        if self._file is not None:
            file, self._file = self._file, None
            file.close()  # flushes
        if self.fd is not None:
            fd, self.fd = self.fd, None
            try:
                if sync:
                    os.fsync(fd)
            finally:
                os.close(fd)

    def check_replaceable(self) -> None:
        """Under "overwrite", refuse (:class:`OutputError`) when the final name is something other
        than a regular file (see :func:`check_replaceable`; found only now, after the work, it is an
        output failure rather than a usage error)."""
        what = None if self.existing != "overwrite" else _unreplaceable(self._final, self._dir_fd)
        if what == "a folder":
            raise OutputError(f"cannot write {self.path}: a folder of that name is in the way")
        if what is not None:
            raise OutputError(
                f"cannot write {self.path}: {what} is in the way (skinrender only replaces regular files, "
                "even with --overwrite); nothing was replaced"
            )

    def _publish(self) -> bool:
        names = {} if self._dir_fd is None else {"src_dir_fd": self._dir_fd, "dst_dir_fd": self._dir_fd}
        if self.existing == "overwrite":
            # Checked right before the rename; something put there in between is replaced (an
            # accepted race: whoever can do that can also replace the file we publish).
            self.check_replaceable()
            os.replace(self._temporary, self._final, **names)
            self._named = False
        else:
            try:
                os.link(self._temporary, self._final, **names, follow_symlinks=False)
            except FileExistsError:
                self._unlink_temporary()
                if self.existing == "skip":
                    return False
                raise OutputExistsError(
                    f"{self.path} exists (it appeared while this run was writing it: is another process writing "
                    "the same output?); nothing was replaced; use --overwrite to replace it"
                ) from None
            except OSError as exc:
                if exc.errno not in _NO_HARD_LINKS:
                    raise
                # A filesystem without hard links (FAT, some network mounts): check, then rename.
                if _exists(self._final, self._dir_fd):
                    self._unlink_temporary()
                    if self.existing == "skip":
                        return False
                    raise OutputExistsError(f"{self.path} exists; use --overwrite to replace it") from None
                os.replace(self._temporary, self._final, **names)
                self._named = False
            else:
                self._unlink_temporary()  # the data has its final name now
        if self.sync_dir:
            if self._dir_fd is None:
                sync_folder(os.path.dirname(self.path))
            else:
                sync_folder_fd(self._dir_fd)
        return True

    def __enter__(self) -> TemporaryOutput:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()


def write_file(path: str | os.PathLike, data: bytes, *, existing: str = "refuse", sync: bool = True) -> bool:
    """Write ``data`` to ``path`` atomically under the existing-output policy.

    This is what every side output uses: ``--report``, ``diff --json`` and ``--out``, pose files,
    batch reports. Returns False when ``existing="skip"`` kept a file that was there.

    Raises
    ------
    OutputExistsError
        ``existing="refuse"`` and ``path`` exists (a file, a folder or a link, even a dangling one),
        or something other than a regular file is there (even with ``existing="overwrite"``).
    OutputError
        The folder is missing or not writable, the disk is full, ...
    """
    shown = os.fspath(path)
    if existing == "skip" and os.path.lexists(shown):
        return False
    check_replaceable(shown)
    if existing == "refuse" and os.path.lexists(shown):
        raise OutputExistsError(f"{shown} exists; use --overwrite to replace it")
    return write_files([(shown, data)], existing=existing, sync=sync)[0]


def write_files(
    files: Sequence[tuple[str | os.PathLike, bytes]], *, existing: str = "refuse", sync: bool = True
) -> list[bool]:
    """Write several files that make one output (a gallery's thumbnails, sheet and page), in order.

    Every file is written whole and synced to a temporary before the first is published, so a
    failure while writing (no space, a file-size limit, an encoder error) replaces none of them;
    what remains after that are renames within folders, which need no space. Each is published
    under ``existing`` as :func:`write_file` would; a name that may not be replaced is refused
    before the first is published. Returns, per file, whether it was written (False: skipped).

    Raises
    ------
    OutputExistsError, OutputError
        As :func:`write_file`; nothing is published when the failure comes before the first
        rename (a name that is no regular file is an OutputError here: see :func:`write_file`
        and :func:`check_replaceable` for the check before any work).
    """
    temporaries: list[TemporaryOutput] = []
    shown = ""
    try:
        for path, data in files:
            shown = os.fspath(path)
            temporary = TemporaryOutput(shown, existing=existing, sync=sync, sync_dir=False)
            temporaries.append(temporary)
            temporary.file.write(data)
            temporary.finish()
        for temporary in temporaries:
            temporary.check_replaceable()
        written = []
        for temporary in temporaries:
            shown = temporary.path
            written.append(temporary.commit())
    except OSError as exc:
        raise OutputError(describe_os_error(exc, shown)) from exc
    finally:
        for temporary in temporaries:
            temporary.discard()  # a no-op for those published
    if sync:
        for folder in dict.fromkeys(os.path.dirname(t.path) for t in temporaries):
            sync_folder(folder)
    return written


def write_json(path: str | os.PathLike, data: object, *, existing: str = "refuse") -> bool:
    """Write ``data`` as indented JSON with :func:`write_file` (reports, ``diff --json``)."""
    return write_file(path, (json.dumps(data, indent=2) + "\n").encode(), existing=existing)
