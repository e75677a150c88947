"""A batch plans its jobs from motion-only loads: nodes, skins and clips as the whole load has them,
no meshes, materials, images, Draco or tangents (issue 24: the parent no longer loads each model
whole before its worker loads it again). A model whose mesh is broken passes planning; ``--list``
still loads whole models and shows it cannot run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fixtures.builders import morph_target, save, save_broken_mesh, two_bone_strip
from skinrender.batch import load_manifest
from skinrender.cli import main
from skinrender.errors import GltfValidationError
from skinrender.gltf import load_asset
from skinrender.loading import load_model

MANIFEST = '[defaults]\nsize = "64x64"\nfps = 10\n\n[[job]]\nmodel = "*.glb"\nanim = "*"\nout = "out/{model}-{anim}/"\n'


@pytest.fixture
def folder(tmp_path) -> Path:
    save(two_bone_strip(), tmp_path, "strip")
    save(morph_target(), tmp_path, "quad")
    (tmp_path / "jobs.toml").write_text(MANIFEST)
    return tmp_path


@pytest.mark.parametrize("build", [two_bone_strip, morph_target])
def test_motion_only_load_has_the_whole_loads_nodes_skins_and_clips(tmp_path, build):
    path = save(build(), tmp_path, "model")
    whole, motion = load_asset(path), load_asset(path, motion_only=True)
    assert motion.nodes.names == whole.nodes.names
    for name in ("parent", "gltf_index", "translation", "rotation", "scale", "matrix", "rest_weights"):
        np.testing.assert_array_equal(getattr(motion.nodes, name), getattr(whole.nodes, name))
    assert [s.name for s in motion.skins] == [s.name for s in whole.skins]
    for a, b in zip(motion.skins, whole.skins, strict=True):
        np.testing.assert_array_equal(a.joints, b.joints)
        np.testing.assert_array_equal(a.inverse_bind, b.inverse_bind)
    assert [c.name for c in motion.clips] == [c.name for c in whole.clips]
    assert [c.duration for c in motion.clips] == [c.duration for c in whole.clips]
    assert whole.meshes and (motion.meshes, motion.instances, motion.materials, motion.images) == ((), (), (), ())


def test_planning_decodes_no_geometry_images_or_tangents(folder, monkeypatch):
    whole = load_manifest(str(folder / "jobs.toml"), open_model=load_model)

    def refuse(*args, **kwargs):
        raise AssertionError("planning decoded geometry, materials or images")

    for name in ("build_meshes", "build_materials", "build_images", "decode_draco", "with_generated_tangents"):
        monkeypatch.setattr(f"skinrender.gltf.load.{name}", refuse)
    planned = load_manifest(str(folder / "jobs.toml"))
    assert [(j.model, j.anim, j.frames, j.total, j.output, j.error) for j in planned] == [
        (j.model, j.anim, j.frames, j.total, j.output, j.error) for j in whole
    ]
    assert all(j.error is None for j in planned) and len(planned) == 2


def test_a_broken_mesh_passes_planning_and_list_shows_it_cannot_run(folder, capsys):
    path = save_broken_mesh(folder)
    with pytest.raises(GltfValidationError) as refused:
        load_asset(path)
    assert "POSITION" in str(refused.value)
    jobs = {Path(j.model).name: j for j in load_manifest(str(folder / "jobs.toml"))}
    assert jobs["broken.glb"].error is None and jobs["broken.glb"].frames  # its job fails when it renders

    assert main(["batch", str(folder / "jobs.toml"), "--list"]) == 2
    out = capsys.readouterr().out
    assert f"({path}): cannot run: {refused.value}" in out
