"""Shared fixtures. GL tests take ``gl_ctx`` and browser tests ``chromium``: skipped without GL or
Chromium, except in CI, where they fail."""

from __future__ import annotations

import os

import pytest

pytest_plugins = ["pytester"]


@pytest.fixture(scope="session")
def _gl_session():
    from skinrender.errors import ContextCreationError
    from skinrender.renderer.backends import create_context

    try:
        ctx = create_context("auto")
    except ContextCreationError as exc:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI must have software GL (Mesa llvmpipe): {exc}")
        pytest.skip(f"no OpenGL context: {exc}")
    yield ctx
    ctx.release()


@pytest.fixture
def strip(tmp_path):
    """A two-bone strip (tests/fixtures/builders.py) saved as ``tmp_path/strip.glb``: its path."""
    from tests.fixtures import builders

    return str(builders.save(builders.two_bone_strip(), tmp_path, "strip", "glb"))


@pytest.fixture
def gl_ctx(_gl_session):
    """The session's GL context, checked for errors before and after each test."""
    assert _gl_session.error == "GL_NO_ERROR"
    yield _gl_session
    assert _gl_session.error == "GL_NO_ERROR"


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "browser: loads pages in headless Chromium (skipped when absent)")


@pytest.fixture(scope="session")
def chromium() -> str:
    """The path of Debian's ``chromium``, for :func:`fixtures.browser.load_page`."""
    from fixtures.browser import find_chromium

    found = find_chromium()
    if found is None:
        if os.environ.get("CI") == "true":
            pytest.fail("CI must have chromium (.ci/run installs it)")
        pytest.skip("no chromium (apt-get install chromium)")
    return found
