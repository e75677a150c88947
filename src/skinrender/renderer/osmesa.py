"""A glcontext-protocol object over libOSMesa (Mesa's off-screen software GL), via ctypes.

moderngl asks its context object for ``load_opengl_function(name)`` (function addresses) and
calls ``__enter__``/``__exit__``/``release``. OSMesa renders into a client-memory buffer; the
renderer draws into its own framebuffer objects, so that buffer is a token 1x1 pixel.
"""

from __future__ import annotations

import ctypes

LIBRARY_NAMES = ("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so")

# From GL/osmesa.h.
_OSMESA_FORMAT = 0x22
_OSMESA_DEPTH_BITS = 0x30
_OSMESA_STENCIL_BITS = 0x31
_OSMESA_PROFILE = 0x33
_OSMESA_CORE_PROFILE = 0x34
_OSMESA_CONTEXT_MAJOR_VERSION = 0x36
_OSMESA_CONTEXT_MINOR_VERSION = 0x37
_GL_RGBA = 0x1908
_GL_UNSIGNED_BYTE = 0x1401


class OSMesaError(RuntimeError):
    """libOSMesa is missing or refused to create a context; the message says which."""


def _load_library() -> ctypes.CDLL:
    reasons = []
    for name in LIBRARY_NAMES:
        try:
            return ctypes.CDLL(name)
        except OSError as exc:
            reasons.append(str(exc))
    raise OSMesaError("libOSMesa not found (" + "; ".join(reasons) + ")")


class OSMesaContext:
    """An OpenGL ``major.minor`` core-profile OSMesa context, made current on creation."""

    def __init__(self, major: int = 3, minor: int = 3) -> None:
        lib = _load_library()
        if not hasattr(lib, "OSMesaCreateContextAttribs"):
            raise OSMesaError("libOSMesa has no OSMesaCreateContextAttribs (needs Mesa >= 10.6)")
        lib.OSMesaCreateContextAttribs.restype = ctypes.c_void_p
        lib.OSMesaCreateContextAttribs.argtypes = [ctypes.POINTER(ctypes.c_int), ctypes.c_void_p]
        lib.OSMesaMakeCurrent.restype = ctypes.c_ubyte
        lib.OSMesaMakeCurrent.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_uint, ctypes.c_int, ctypes.c_int]
        lib.OSMesaGetProcAddress.restype = ctypes.c_void_p
        lib.OSMesaGetProcAddress.argtypes = [ctypes.c_char_p]
        lib.OSMesaDestroyContext.argtypes = [ctypes.c_void_p]
        attributes = [
            _OSMESA_FORMAT, _GL_RGBA,
            _OSMESA_DEPTH_BITS, 24,
            _OSMESA_STENCIL_BITS, 8,
            _OSMESA_PROFILE, _OSMESA_CORE_PROFILE,
            _OSMESA_CONTEXT_MAJOR_VERSION, major,
            _OSMESA_CONTEXT_MINOR_VERSION, minor,
            0,
        ]  # fmt: skip
        handle = lib.OSMesaCreateContextAttribs((ctypes.c_int * len(attributes))(*attributes), None)
        if not handle:
            raise OSMesaError(f"OSMesaCreateContextAttribs refused an OpenGL {major}.{minor} core context")
        self._lib = lib
        self._handle: int | None = handle
        self._pixel = (ctypes.c_ubyte * 4)()  # the token colour buffer; kept alive with the context
        self._make_current()

    def _make_current(self) -> None:
        if not self._lib.OSMesaMakeCurrent(self._handle, self._pixel, _GL_UNSIGNED_BYTE, 1, 1):
            raise OSMesaError("OSMesaMakeCurrent failed")

    def load_opengl_function(self, name: str) -> int:
        """Address of GL function ``name`` (0 if OSMesa does not export it)."""
        return self._lib.OSMesaGetProcAddress(name.encode("ascii")) or 0

    load = load_opengl_function

    def __enter__(self) -> None:
        self._make_current()

    def __exit__(self, *exc_info) -> None:
        pass  # OSMesa has no "no current context" call that keeps other contexts usable

    def release(self) -> None:
        if self._handle is not None:
            self._lib.OSMesaDestroyContext(self._handle)
            self._handle = None
