"""The one way skinrender reads an input file: opened once, checked to be a regular file, read
within a limit.

A path in a model, manifest or timeline can name anything: a FIFO (``open`` blocks until a writer
comes, for ever on an untrusted folder), ``/dev/zero`` (endless, with ``st_size`` 0), a folder, a
socket. So every read opens the path without blocking (``O_NONBLOCK``), ``fstat``s the descriptor
it got (not the name, which may be swapped between a check and the open) and refuses anything but
a regular file; then it reads at most the limit plus one byte, because ``st_size`` may lie (a
``/proc`` file says 0, a file may grow while it is read).

::

    data = read_regular(path, limits, shown=path)          # bytes, or an InputFileError / limit error
    with open_regular(path) as file:                        # for a decoder that reads a stream
        ...
    decoder_reads(descriptor_path(file))                    # for one that only takes a name (OpenEXR)
"""

from __future__ import annotations

import io
import os
import stat
import sys
from typing import BinaryIO

from skinrender.errors import InputFileError
from skinrender.limits import Limits, check_limit

__all__ = ["descriptor_path", "open_regular", "read_regular", "refusal"]

_FLAGS = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)
_CHUNK = 16 * 1024**2


def open_regular(path: str | os.PathLike[str]) -> BinaryIO:
    """Open ``path`` for reading when it is a regular file (a link to one is followed).

    Raises
    ------
    InputFileError
        Missing, unreadable, or not a regular file; the message says which and what to give instead.
    """
    name = os.fspath(path)
    try:
        fd = os.open(name, _FLAGS)
    except FileNotFoundError as exc:
        raise InputFileError(name, "not found") from exc
    except OSError as exc:
        raise InputFileError(name, f"cannot be read ({exc.strerror or exc})") from exc
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            kind = next((what for test, what in _KINDS if test(mode)), "not a regular file")
            raise InputFileError(name, f"is {kind}, not a regular file; give the path of a file")
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_regular(
    path: str | os.PathLike[str],
    limits: Limits,
    *,
    limit: str = "max_file_bytes",
    shown: str | None = None,
    where: str = "file size",
) -> bytes:
    """The bytes of the regular file ``path``, at most ``getattr(limits, limit)`` of them.

    ``shown`` and ``where`` name the file and the role in a limit's message (a model's
    ``buffers[0].uri`` is reported against the model).

    Raises
    ------
    InputFileError
        See :func:`open_regular`.
    ResourceLimitError
        The file holds more than the limit, whatever its ``st_size`` says.
    """
    name = os.fspath(path)
    shown = name if shown is None else shown
    most = getattr(limits, limit)
    with open_regular(name) as file:
        size = os.fstat(file.fileno()).st_size
        check_limit(limits, limit, size, shown, where, "bytes")
        try:
            data = file.read(size + 1)
            if len(data) > size:  # more than st_size said: read on, in bounded steps
                parts, total = [data], len(data)
                while total <= most and (part := file.read(min(_CHUNK, most + 1 - total))):
                    parts.append(part)
                    total += len(part)
                data = b"".join(parts)
        except OSError as exc:
            raise InputFileError(name, f"cannot be read ({exc.strerror or exc})") from exc
    check_limit(limits, limit, len(data), shown, where, "bytes")
    return data


def descriptor_path(file: io.IOBase | BinaryIO) -> str:
    """A name that reaches the open file's inode, not whatever its path names now
    (``/proc/self/fd/N``), for decoders that only take a file name; the file's own name where the
    system has no ``/proc``."""
    proc = f"/proc/self/fd/{file.fileno()}"
    return proc if os.path.exists(proc) else str(getattr(file, "name", proc))


def refusal(exc: ValueError) -> str:
    """Why a JSON or TOML parser refused a text, for a message: its own words, except for a whole
    number longer than Python converts (its guard against slow conversions), whose own message
    advises a call to ``sys``: that is said plainly."""
    text = str(exc)
    if "set_int_max_str_digits" in text:
        return f"a number has more than {sys.get_int_max_str_digits()} digits"
    return text
