"""Read a .glb or .gltf file into its JSON object and binary chunk, and resolve URIs safely.

Nothing here trusts the file: GLB lengths are checked against what is really there, JSON errors are
wrapped into :class:`~skinrender.errors.GltfLoadError`, and a URI may only name a data: URI or a
file inside the model's own folder (no scheme, no absolute path, no ``..`` escape, never a fetch).
Files are read with :func:`~skinrender.inputs.read_regular`: a FIFO or a device is refused, not
waited on or read without end.
"""

from __future__ import annotations

import base64
import binascii
import json
import os
import re
import struct
import urllib.parse
from dataclasses import dataclass

from skinrender.errors import GltfLoadError, InputFileError
from skinrender.inputs import read_regular, refusal
from skinrender.limits import Limits, check_limit

__all__ = ["Document", "read_document", "read_uri"]

GLB_MAGIC = b"glTF"
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942
_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")
_WINDOWS_DRIVE = re.compile(r"^[A-Za-z]:[\\/]")


@dataclass(frozen=True)
class Document:
    """A parsed file: ``json`` is the glTF object, ``bin`` the GLB BIN chunk (or None)."""

    path: str
    folder: str
    json: dict
    bin: bytes | None


def read_document(path: str | os.PathLike, limits: Limits) -> Document:
    """Read ``path`` (GLB or JSON glTF, sniffed from the first 4 bytes, not the extension)."""
    shown = os.fspath(path)
    try:
        data = read_regular(path, limits, shown=shown)
    except InputFileError as exc:
        raise GltfLoadError(shown, f"cannot read the file: {exc.reason}") from exc
    folder = os.path.dirname(os.path.abspath(path))
    if data[:4] == GLB_MAGIC:
        text, bin_chunk = _split_glb(shown, data)
    else:
        text, bin_chunk = data, None
        head = data.lstrip(b"\xef\xbb\xbf \t\r\n")[:1]
        if head != b"{":
            raise GltfLoadError(
                shown, f"not a glTF file (first bytes are {data[:4]!r}; expected 'glTF' or a JSON object)"
            )
    return Document(shown, folder, _parse_json(shown, text), bin_chunk)


def _split_glb(path: str, data: bytes) -> tuple[bytes, bytes | None]:
    if len(data) < 12:
        raise GltfLoadError(path, f"GLB header needs 12 bytes but the file has {len(data)}; the file looks truncated")
    _, version, length = struct.unpack_from("<4sII", data, 0)
    if version != 2:
        raise GltfLoadError(path, f"GLB version {version} is not supported (only glTF 2.0)")
    if length > len(data):
        raise GltfLoadError(
            path, f"GLB header declares {length:,} bytes but the file has {len(data):,}; the file looks truncated"
        )
    if length < len(data):
        raise GltfLoadError(path, f"GLB header declares {length:,} bytes but the file has {len(data):,}")
    chunks: list[tuple[int, bytes]] = []
    offset = 12
    while offset < length:
        if length - offset < 8:
            raise GltfLoadError(path, f"GLB chunk {len(chunks)} header is cut off after {length - offset} bytes")
        chunk_length, chunk_type = struct.unpack_from("<II", data, offset)
        offset += 8
        remaining = length - offset
        if chunk_length > remaining:
            name = {CHUNK_JSON: " (JSON)", CHUNK_BIN: " (BIN)"}.get(chunk_type, "")
            raise GltfLoadError(
                path,
                f"GLB chunk {len(chunks)}{name} declares {chunk_length:,} bytes but only {remaining:,} remain; "
                "the file looks truncated",
            )
        chunks.append((chunk_type, data[offset : offset + chunk_length]))
        offset += chunk_length
    if not chunks or chunks[0][0] != CHUNK_JSON:
        found = f"type 0x{chunks[0][0]:08x}" if chunks else "no chunk"
        raise GltfLoadError(path, f"GLB chunk 0 must be JSON, found {found}")
    bin_chunk = None
    if len(chunks) > 1 and chunks[1][0] == CHUNK_BIN:
        bin_chunk = chunks[1][1]
    for i, (chunk_type, _) in enumerate(chunks[1:], start=1):
        if chunk_type == CHUNK_JSON or (chunk_type == CHUNK_BIN and i != 1):
            raise GltfLoadError(path, f"GLB chunk {i}: only one JSON chunk followed by one BIN chunk is allowed")
    return chunks[0][1], bin_chunk


def _parse_json(path: str, text: bytes) -> dict:
    try:
        obj = json.loads(text.decode("utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise GltfLoadError(path, f"the JSON is not UTF-8 (byte {exc.start})") from exc
    except json.JSONDecodeError as exc:
        raise GltfLoadError(path, f"invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}") from exc
    except ValueError as exc:  # the number that is too long to read has no position
        raise GltfLoadError(path, f"invalid JSON: {refusal(exc)}") from exc
    except RecursionError as exc:
        raise GltfLoadError(path, "invalid JSON: nested too deeply") from exc
    if not isinstance(obj, dict):
        raise GltfLoadError(path, f"the JSON is a {type(obj).__name__}, not a glTF object")
    return obj


def read_uri(doc: Document, uri: str, where: str, limits: Limits) -> bytes:
    """Return the bytes a buffer or image URI names.

    Parameters
    ----------
    doc : the document the URI is in (its folder anchors relative paths)
    uri : the URI string from the JSON
    where : its JSON path, e.g. ``"buffers[0].uri"``, for messages
    limits : max_file_bytes applies to the file or decoded data URI
    """
    if uri.startswith("data:"):
        header, sep, payload = uri.partition(",")
        if not sep or not header.endswith(";base64"):
            raise GltfLoadError(doc.path, f"{where}: only base64 data: URIs are supported")
        check_limit(limits, "max_file_bytes", len(payload) * 3 // 4, doc.path, where, "bytes")
        try:
            return base64.b64decode(payload, validate=True)
        except (binascii.Error, ValueError) as exc:
            raise GltfLoadError(doc.path, f"{where}: invalid base64 data: URI ({exc})") from exc
    shown = uri if len(uri) <= 80 else uri[:77] + "..."
    if _WINDOWS_DRIVE.match(uri) or uri.startswith(("/", "\\")):
        raise GltfLoadError(
            doc.path, f"{where} {shown!r} is an absolute path; only paths relative to the file are allowed"
        )
    if _SCHEME.match(uri):
        raise GltfLoadError(
            doc.path, f"{where} {shown!r} names a URL; skinrender never fetches, only relative files and data: URIs"
        )
    relative = urllib.parse.unquote(uri)
    if "\x00" in relative:
        raise GltfLoadError(doc.path, f"{where} {shown!r} contains a NUL character")
    folder = os.path.realpath(doc.folder)
    target = os.path.realpath(os.path.join(folder, relative))
    if os.path.commonpath([folder, target]) != folder:
        raise GltfLoadError(doc.path, f"{where} {shown!r} points outside the model's folder")
    try:
        return read_regular(target, limits, shown=doc.path, where=where)
    except InputFileError as exc:
        if isinstance(exc.__cause__, FileNotFoundError):
            raise GltfLoadError(doc.path, f"{where} {shown!r} not found next to the file") from exc
        raise GltfLoadError(doc.path, f"{where} {shown!r} {exc.reason}") from exc
