"""The built-in studio's light ships prefiltered: the file is what the code computes now, and a lit
render reads it instead of prefiltering again in every process (issue 24)."""

from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest

from skinrender.renderer import prefilter, studio_light
from skinrender.renderer.environment import studio_environment


@pytest.fixture
def fresh_caches():
    """Clear the per-process caches before and after, so each test reads the file itself."""
    for cache in (studio_light.packaged, prefilter.prefiltered_environment):
        cache.cache_clear()
    yield
    for cache in (studio_light.packaged, prefilter.prefiltered_environment):
        cache.cache_clear()


def test_the_shipped_light_is_what_the_code_computes_now():
    with np.load(studio_light.packaged_path(), allow_pickle=False) as data:
        shipped = {name: data[name] for name in data.files}
    light = prefilter.prefilter(studio_environment())
    computed = {
        **{f"specular_{k}": level for k, level in enumerate(light.specular)},
        "irradiance": light.irradiance,
        "brdf_lut": prefilter.compute_brdf_lut(),
    }
    assert sorted(shipped) == sorted(computed)
    for name, array in computed.items():
        assert shipped[name].dtype == np.float32 and shipped[name].shape == array.shape, name
        # Within float32 rounding, not bytes: numpy's vectorised arctan2 / arccos may differ in the
        # last bit between CPUs. Regenerate with `python -m skinrender.renderer.studio_light`.
        np.testing.assert_allclose(shipped[name], array, rtol=1e-5, atol=1e-7, err_msg=name)


def test_the_file_is_the_same_bytes_for_the_same_arrays():
    arrays = {"b": np.arange(6, dtype=np.float32).reshape(2, 3), "a": np.ones(4, np.float64)}
    first = studio_light.encode(arrays)
    assert first == studio_light.encode(arrays)
    with np.load(io.BytesIO(first), allow_pickle=False) as data:
        assert data.files == ["b", "a"]
        np.testing.assert_array_equal(data["b"], arrays["b"])
        assert data["a"].dtype == np.float32  # stored as float32, whatever it was given as
    dates = {info.date_time for info in zipfile.ZipFile(io.BytesIO(first)).infolist()}
    assert dates == {(1980, 1, 1, 0, 0, 0)}


def test_the_studio_and_the_brdf_table_are_read_not_computed(fresh_caches, monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("computed again")

    monkeypatch.setattr(prefilter, "prefilter", refuse)
    monkeypatch.setattr(prefilter, "compute_brdf_lut", refuse)
    monkeypatch.setattr(studio_light, "prefilter", refuse)
    monkeypatch.setattr(studio_light, "compute_brdf_lut", refuse)
    light = prefilter.prefiltered_environment(("studio",))
    with np.load(studio_light.packaged_path(), allow_pickle=False) as data:
        assert len(light.specular) == prefilter.SPECULAR_LEVELS
        for k, level in enumerate(light.specular):
            np.testing.assert_array_equal(level, data[f"specular_{k}"])
        np.testing.assert_array_equal(light.irradiance, data["irradiance"])
        np.testing.assert_array_equal(prefilter.brdf_lut(), data["brdf_lut"])
    assert prefilter.brdf_lut() is prefilter.brdf_lut()  # read once per process
    assert not light.specular[0].flags.writeable  # shared: nobody may change it


def test_without_the_file_the_same_light_is_computed(fresh_caches, monkeypatch, tmp_path):
    shipped = studio_light.packaged()
    studio_light.packaged.cache_clear()
    monkeypatch.setattr(studio_light, "packaged_path", lambda: tmp_path / "missing.npz")
    computed = studio_light.packaged()
    assert sorted(computed) == sorted(shipped)
    for name in shipped:
        np.testing.assert_allclose(computed[name], shipped[name], rtol=1e-5, atol=1e-7, err_msg=name)


def test_the_builder_writes_the_file(tmp_path, capsys):
    out = tmp_path / "light.npz"
    assert studio_light.main([str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    with np.load(out, allow_pickle=False) as data:
        assert {"irradiance", "brdf_lut", "specular_0"} <= set(data.files)


def test_the_file_is_package_data():
    pyproject = (studio_light.packaged_path().parents[3] / "pyproject.toml").read_text()
    assert '"data/*.npz"' in pyproject  # installed with the package, not only in the source tree
