"""The option table: every row reaches the same RenderJob field through the command line, a batch
manifest and Python keywords, and a bad value is the same error, before any GL, whatever the front end."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import pytest

import skinrender
from skinrender.batch.manifest import parse_manifest
from skinrender.cli import build_parser, main
from skinrender.cli.options import given_options
from skinrender.errors import OptionError
from skinrender.job import RenderJob
from skinrender.limits import Limits
from skinrender.options import OPTIONS, option

SOURCE = Path(skinrender.__file__).parent

# One value per row that differs from its default: (command-line text, native manifest/keyword value).
SAMPLES = {
    "model": ("m.glb", "m.glb"),
    "anim": ("walk", "walk"),
    "timeline": ("a@0, b@1+0.5", "a@0, b@1+0.5"),
    "root_motion": ("in-place", "in-place"),
    "root_joint": ("Body", "Body"),
    "retarget": ("names", "names"),
    "source_up": ("+z", "+z"),
    "out": ("video.mp4", "video.mp4"),
    "first_number": ("1001", 1001),
    "overwrite": (None, True),
    "skip_existing": (None, True),
    "fps": ("24000/1001", "24000/1001"),
    "start": ("1.5", 1.5),
    "frames": ("12", 12),
    "duration": ("2.5", 2.5),
    "loops": ("2", 2),
    "frame_range": ("2-3", [2, 3]),
    "size": ("64x48", "64x48"),
    "msaa": ("0", 0),
    "background": ("transparent", "transparent"),
    "anisotropy": ("4", 4),
    "shade": ("unlit", "unlit"),
    "ground": (None, True),
    "joint": ("hip", "hip"),
    "bones": (None, True),
    "view": ("left", "left"),
    "front": ("-z", "-z"),
    "margin": ("0.2", 0.2),
    "turn_seconds": ("6", 6),
    "lights": ("file,key", ["key", "file"]),
    "environment": ("studio.hdr", "studio.hdr"),
    "environment_rotation": ("-90", -90),
    "environment_intensity": ("0.5", 0.5),
    "exposure": ("-1.5", -1.5),
    "tonemap": ("agx", "agx"),
    "camera": ("1,2,3", [1, 2, 3]),
    "target": ("0,1,0", [0, 1, 0]),
    "up": ("0,0,1", [0, 0, 1]),
    "fov": ("55", 55),
    "azimuth": ("-45", -45),
    "elevation": ("30", 30),
    "turntable": (None, True),
    "turns": ("2", 2),
    "crf": ("23", 23),
    "preset": ("fast", "fast"),
    "codec": ("libx265", "libx265"),
    "pad": (None, True),
    "exr_half": (None, True),
    "exr_float": (None, True),
    "exr_depth": (None, True),
    "backend": ("egl", "egl"),
    "device": ("1", 1),
    "limit": ("max_nodes=10", ["max_nodes=10"]),
    "thumbnail_time": ("1.5", 1.5),
}
MANIFEST_EXPANDS = {"model", "anim", "timeline", "out", "environment"}  # the manifest resolves these (globs, paths)


def field_value(job: RenderJob, path: str):
    value = job
    for part in path.split("."):
        value = getattr(value, part)
    return value


def row_fields(row) -> tuple[str, ...]:
    return row.field if isinstance(row.field, tuple) else (row.field,)


def from_command_line(name: str, text: str | None) -> RenderJob:
    row = option(name)
    if row.positional:
        words = [text]
    elif text is None:
        words = [row.flag_name]
    else:
        words = [f"{row.flag_name}={text}"]  # the = form also takes values that start with "-" (--front=-z)
    return RenderJob.from_options(given_options(build_parser().parse_args(["render", *words])))


def from_manifest(name: str, value, tmp_path: Path) -> RenderJob:
    class NoClips:
        path, clips = "stand-in.glb", ()

    table = {"out": "frames/", name: value}
    jobs = parse_manifest({"job": [table]}, str(tmp_path / "m.toml"), open_model=lambda path, limits: NoClips())
    return jobs[0].render


def test_every_row_has_a_sample():
    assert set(SAMPLES) == {row.name for row in OPTIONS}


@pytest.mark.parametrize("row", OPTIONS, ids=[row.name for row in OPTIONS])
def test_each_row_sets_its_field_alike_from_every_front_end(row, tmp_path, monkeypatch):
    monkeypatch.delenv("SKINRENDER_BACKEND", raising=False)
    monkeypatch.delenv("SKINRENDER_DEVICE", raising=False)
    text, native = SAMPLES[row.name]
    default = RenderJob.from_options({})
    by_keyword = RenderJob.from_options({row.name: native})
    by_flag = from_command_line(row.name, text)
    for path in row_fields(row):
        assert field_value(by_flag, path) == field_value(by_keyword, path)
    assert (
        any(field_value(by_keyword, p) != field_value(default, p) for p in row_fields(row)) or row.name == "exr_half"
    )  # --exr-half names the default explicitly
    if row.name not in MANIFEST_EXPANDS:
        by_manifest = from_manifest(row.name, native, tmp_path)
        for path in row_fields(row):
            assert field_value(by_manifest, path) == field_value(by_keyword, path)


def test_a_row_changes_only_its_own_fields():
    default = RenderJob.from_options({})
    every = [f"{spec}.{f.name}" if spec else f.name for spec, f in _all_fields()]
    for row in OPTIONS:
        job = RenderJob.from_options({row.name: SAMPLES[row.name][1]})
        changed = {path for path in every if field_value(job, path) != field_value(default, path)}
        assert changed <= set(row_fields(row)), row.name


def _all_fields():
    for f in dataclasses.fields(RenderJob):
        if dataclasses.is_dataclass(f.type) or f.name in ("output", "time", "image", "camera", "lighting"):
            spec = getattr(RenderJob.from_options({}), f.name)
            yield from ((f.name, g) for g in dataclasses.fields(spec))
        else:
            yield "", f


def test_every_job_field_is_reached_by_a_row_and_read_somewhere():
    reached = {path for row in OPTIONS for path in row_fields(row)}
    read = _attributes_read(exclude=("options.py",))
    for spec, f in _all_fields():
        path = f"{spec}.{f.name}" if spec else f.name
        if f.name == "limits":
            continue  # a value of its own type: reached by the `limit` row below
        assert path in reached, f"RenderJob.{path} is set by no option row"
        assert f.name in read, f"RenderJob.{path} is never read"
    assert "limits" in reached and "limits" in read


def _attributes_read(exclude: tuple[str, ...]) -> set[str]:
    names: set[str] = set()
    for path in SOURCE.rglob("*.py"):
        if path.name in exclude:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Load):
                names.add(node.attr)
    return names


def test_defaults_are_the_rows_defaults():
    job = RenderJob.from_options({})
    for row in OPTIONS:
        if row.default is None or row.flag:
            continue
        value = row.default_value
        parts = value if isinstance(row.field, tuple) else (value,)
        assert tuple(field_value(job, p) for p in row_fields(row)) == tuple(parts), row.name
    assert job.limits == Limits()


BAD = [
    ("msaa", "1", 1, "expected one of 0, 2, 4, 8"),
    ("fov", "0", 0, "between 0 and 180"),
    ("fov", "nan", float("nan"), "finite"),
    ("size", "0x5", "0x5", "WIDTHxHEIGHT"),
    ("size", "99999x5", "99999x5", "WIDTHxHEIGHT"),
    ("fps", "fast", "fast", "expected a number"),
    ("fps", "1e9", 1e9, "between 0 and 1000"),
    ("fps", "1/0", "1/0", "ratio"),
    ("elevation", "91", 91, "between -90 and 90"),
    ("crf", "-1", -1, "between 0 and 63"),
    ("frames", "0", 0, "at least 1"),
    ("duration", "inf", float("inf"), "finite"),
    ("shade", "shiny", "shiny", "expected one of lit"),
    ("backend", "vulkan", "vulkan", "expected one of auto, egl, osmesa"),
    ("background", "nope", "nope", "colour"),
    ("frame_range", "5-2", [5, 2], "the first frame comes after the last"),
    ("camera", "1,2", [1, 2], "three numbers"),
    ("limit", "max_nodez=3", ["max_nodez=3"], "did you mean max_nodes"),
    ("limit", f"max_nodes={2**62 + 1}", [f"max_nodes={2**62 + 1}"], "must be at least 1 and at most 2**62"),
    ("limit", "max_nodes=0", ["max_nodes=0"], "must be at least 1 and at most 2**62"),
    ("limit", "max_nodes=-1", ["max_nodes=-1"], "must be at least 1 and at most 2**62"),
    ("environment_rotation", "inf", float("inf"), "finite"),
    ("environment_intensity", "-1", -1, "between 0 and 10000"),
    ("exposure", "nan", float("nan"), "finite"),
    ("exposure", "21", 21, "between -20 and 20"),
    ("tonemap", "filmic", "filmic", "expected one of neutral, aces, agx, none"),
]


@pytest.mark.parametrize("name, text, native, reason", BAD, ids=[f"{b[0]}={b[1]}" for b in BAD])
def test_a_bad_value_is_the_same_error_from_every_front_end(name, text, native, reason, tmp_path, capsys, monkeypatch):
    def no_gl(*args, **kwargs):
        pytest.fail("a GL context was created before the options were checked")

    # device first: importing it here binds backends.create_context, which must not be patched yet,
    # or undoing the patch would "restore" no_gl there for the tests that follow.
    monkeypatch.setattr("skinrender.renderer.device.create_context", no_gl)
    monkeypatch.setattr("skinrender.renderer.backends.create_context", no_gl)

    with pytest.raises(OptionError) as keyword:
        skinrender.run(**{name: native, "out": str(tmp_path / "k/")})
    assert reason in str(keyword.value) and str(keyword.value).startswith(f"{name}=")

    with pytest.raises(OptionError) as manifest:
        from_manifest(name, native, tmp_path)
    assert reason in str(manifest.value) and "job[0]" in str(manifest.value)

    flag = option(name).flag_name
    assert main(["render", flag, text, "--out", str(tmp_path / "f/")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {flag} {text}") and reason in err and "Traceback" not in err


def test_exclusive_rows_are_refused_together_in_every_front_end(tmp_path, capsys):
    with pytest.raises(OptionError, match="frames and duration exclude each other"):
        RenderJob.from_options({"frames": 3, "duration": 1})
    assert main(["render", "--frames", "3", "--duration", "1", "--out", str(tmp_path / "f/")]) == 2
    assert "--frames and --duration exclude each other" in capsys.readouterr().err


def test_manifest_job_value_replaces_the_defaults_rival(tmp_path):
    class NoClips:
        path, clips = "stand-in.glb", ()

    data = {"defaults": {"frames": 10}, "job": [{"out": "f/", "duration": 2}]}
    job = parse_manifest(data, str(tmp_path / "m.toml"), open_model=lambda p, lim: NoClips())[0].render
    assert (job.time.frames, job.time.duration) == (None, 2.0)


def test_render_frame_takes_the_same_keywords(tmp_path):
    with pytest.raises(OptionError, match="^msaa=1: expected one of 0, 2, 4, 8"):
        skinrender.render_frame(msaa=1)
    with pytest.raises(OptionError, match="^fov=0: must be between 0 and 180"):
        skinrender.render_frame(fov=0)
    with pytest.raises(OptionError, match="^frames: render_frame renders the one frame"):
        skinrender.render_frame(frames=3)


def test_unknown_option_names_the_closest_row():
    with pytest.raises(OptionError, match="unknown option 'msa'; did you mean msaa"):
        RenderJob.from_options({"msa": 4})


def test_environment_backs_the_flags_only_on_the_command_line(monkeypatch):
    monkeypatch.setenv("SKINRENDER_DEVICE", "3")
    assert from_command_line("fov", "50").device == 3
    assert from_command_line("device", "1").device == 1  # explicit flag > environment
    assert RenderJob.from_options({}).device is None  # the library never reads the environment


def test_a_frame_beyond_the_sample_budget_is_refused_before_any_gl(tmp_path, capsys):
    with pytest.raises(OptionError, match="size='16384x16384': with msaa 4 that is 1,073,741,824 samples"):
        RenderJob.from_options({"size": "16384x16384"})
    assert RenderJob.from_options({"size": "16384x16384", "msaa": 0, "limit": ["max_frame_samples=268435456"]})
    assert main(["render", "--size", "16384x16384", "--out", str(tmp_path / "f/")]) == 2
    assert "raise the limit with --limit max_frame_samples=N" in capsys.readouterr().err
