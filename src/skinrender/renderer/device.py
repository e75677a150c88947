"""RenderDevice: the one owner of a GL context, and of the renderers made on it."""

from __future__ import annotations

import moderngl

from skinrender.renderer.backends import create_context, gl_info
from skinrender.renderer.renderer import Renderer
from skinrender.renderer.scene import RenderSettings
from skinrender.renderer.shaders import ProgramCache


class RenderDevice:
    """A GL context on ``backend`` (and EGL ``device``), created on first use; a context manager.

    :meth:`renderer` keeps the last renderer it made: the next job with the same settings (a
    batch worker's next chunk or clip) reuses it, with, for the same model, its uploaded meshes.
    Compiled programs belong to the device: a renderer of other settings finds those it shares
    compiled already.
    """

    def __init__(self, backend: str = "auto", device: int | None = None) -> None:
        self.backend = backend
        self.device = device
        self._ctx: moderngl.Context | None = None
        self._renderer: Renderer | None = None
        self._programs: ProgramCache | None = None

    def __enter__(self) -> RenderDevice:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    @property
    def ctx(self) -> moderngl.Context:
        return self.open()

    def open(self) -> moderngl.Context:
        """The context, created now if it is not yet (otherwise it is made on first use)."""
        if self._ctx is None:
            self._ctx = create_context(self.backend, self.device)
        return self._ctx

    def gl_info(self) -> dict[str, object]:
        """What the context runs on (backend, GL strings, limits)."""
        return gl_info(self.ctx)

    def renderer(self, settings: RenderSettings) -> Renderer:
        """A renderer drawing as ``settings`` say, owned by this device (do not release it)."""
        if self._renderer is not None and self._renderer.settings == settings:
            return self._renderer
        self._release_renderer()
        if self._programs is None:
            self._programs = ProgramCache(self.ctx)
        self._renderer = Renderer(self.ctx, settings, self._programs)
        return self._renderer

    def _release_renderer(self) -> None:
        if self._renderer is not None:
            self._renderer.release()
            self._renderer = None

    def close(self) -> None:
        """Release the renderer and the context (safe to call twice)."""
        self._release_renderer()
        if self._programs is not None:
            self._programs.release()
            self._programs = None
        if self._ctx is not None:
            self._ctx.release()
            self._ctx = None
