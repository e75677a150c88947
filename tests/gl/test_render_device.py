"""A RenderDevice compiles each program once for all the renderers it makes (issue 24): a batch
worker's jobs of other sizes or views reuse what the context compiled, and draw the same pictures."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np

from skinrender.job import RenderJob
from skinrender.pipeline import run
from skinrender.renderer import RenderDevice, shaders
from tests.fixtures import builders


def job(model: str, size: str, out: str) -> RenderJob:
    return RenderJob.from_options({"model": model, "size": size, "frames": 1, "msaa": 0, "out": out})


def test_a_device_compiles_each_program_once_and_its_renderers_draw_as_fresh_ones(gl_ctx, tmp_path, monkeypatch):
    model = str(builders.save(builders.walker_with_control(), tmp_path, "walker"))
    compiled: list[tuple] = []
    real = shaders.ProgramCache._compile

    def counting(self, files, defines, varyings):
        compiled.append((files, shaders.defines_key(defines), tuple(varyings)))
        return real(self, files, defines, varyings)

    monkeypatch.setattr(shaders.ProgramCache, "_compile", counting)
    with RenderDevice() as device:
        run(job(model, "48x48", str(tmp_path / "a.png")), device=device)
        first = len(compiled)
        run(job(model, "40x32", str(tmp_path / "b.png")), device=device)  # other settings: a new renderer
    assert first > 0 and len(compiled) == first == len(set(compiled))  # nothing compiled twice
    run(job(model, "40x32", str(tmp_path / "fresh.png")))  # its own device
    np.testing.assert_array_equal(iio.imread(tmp_path / "b.png"), iio.imread(tmp_path / "fresh.png"))
    assert iio.imread(tmp_path / "b.png").shape[:2] == (32, 40)
