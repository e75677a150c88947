"""A model whose mesh is broken passes a batch's planning load (nodes, skins, clips) and fails its
own job when the worker loads it to render: the loader's message, the batch's exit code 1, the
other jobs rendered (issue 24)."""

from __future__ import annotations

import pytest

from fixtures.builders import save, save_broken_mesh, two_bone_strip
from skinrender.batch import run_batch
from skinrender.errors import GltfValidationError
from skinrender.gltf import load_asset

pytestmark = pytest.mark.gl


def test_a_broken_mesh_fails_its_job_when_it_renders(gl_ctx, tmp_path):
    save(two_bone_strip(), tmp_path, "strip")
    path = save_broken_mesh(tmp_path)
    with pytest.raises(GltfValidationError) as refused:
        load_asset(path)
    (tmp_path / "jobs.toml").write_text(
        '[defaults]\nsize = "64x64"\nmsaa = 0\nframes = 2\n\n[[job]]\nmodel = "*.glb"\nout = "out/{model}-{anim}/"\n'
    )
    report = run_batch(str(tmp_path / "jobs.toml"), workers=1)
    assert report.exit_code == 1
    assert [j.model for j in report.jobs] == [str(path), str(tmp_path / "strip.glb")]
    assert report.failed == [0]
    assert report.outcomes[0].error == str(refused.value)
    assert (report.outcomes[0].frames, report.outcomes[1].frames, report.outcomes[1].error) == (0, 2, None)
    assert sorted(p.name for p in (tmp_path / "out" / "strip-bend").iterdir()) == ["frame_0000.png", "frame_0001.png"]
