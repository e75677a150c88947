"""Context creation: the session context, gl_info, OSMesa and the error path."""

from __future__ import annotations

import ctypes.util
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from skinrender.errors import OptionError
from skinrender.renderer.backends import create_context, gl_info

pytestmark = pytest.mark.gl


def test_session_context_reports_what_it_runs_on(gl_ctx):
    info = gl_info(gl_ctx)
    assert info["backend"] in ("egl", "osmesa") and gl_ctx.extra == {"backend": info["backend"]}
    assert info["GL_RENDERER"] and info["GL_VENDOR"]
    major, minor = (int(part) for part in info["GL_VERSION"].split()[0].split(".")[:2])
    assert (major, minor) >= (3, 3)
    assert info["GL_MAX_TEXTURE_SIZE"] >= 1024  # GL 3.3 minimum
    assert info["GL_MAX_SAMPLES"] >= 1


def test_unknown_backend_is_an_option_error():
    with pytest.raises(OptionError, match="'vulkan'"):
        create_context("vulkan")


def _run_isolated(code: str) -> str:
    """Run ``code`` in a fresh interpreter, so its contexts never touch the session's."""
    result = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=60, check=False
    )
    assert result.returncode == 0, result.stderr
    return result.stdout


@pytest.mark.skipif(ctypes.util.find_library("OSMesa") is None, reason="libOSMesa is not installed")
def test_osmesa_context_renders(gl_ctx):
    out = _run_isolated(
        """
        from skinrender.renderer.backends import create_context, gl_info
        ctx = create_context("osmesa")
        fbo = ctx.simple_framebuffer((4, 4))
        fbo.use()
        ctx.clear(1.0, 0.5, 0.0, 1.0)
        print(gl_info(ctx)["backend"], ctx.version_code >= 330, *fbo.read()[:4])
        ctx.release()
        """
    )
    backend, modern, *pixel = out.split()
    assert (backend, modern) == ("osmesa", "True")
    np.testing.assert_allclose([int(c) for c in pixel], [255, 127.5, 0, 255], atol=0.5)


def test_failure_lists_every_backend_tried(gl_ctx):
    out = _run_isolated(
        """
        from skinrender.errors import ContextCreationError
        from skinrender.renderer.backends import create_context
        for backend in ("auto", "egl"):
            try:
                create_context(backend, device=99)
            except ContextCreationError as exc:
                print(*[name for name, _ in exc.attempts], "|", exc.attempts[0][1])
        """
    )
    auto, egl = out.splitlines()
    assert auto.startswith("egl osmesa | ") and egl.startswith("egl | ")
    assert "99" in egl  # the reason names the device that was asked for
