"""Batch rendering end to end: local workers, a Dask cluster, chunked video, failures, resume.

Every batch is compared with an independent path: a plain single-process ``pipeline.run`` of the
same RenderJob, or the same batch run another way. Frames are decoded and compared exactly.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import imageio.v3 as iio
import imageio_ffmpeg
import numpy as np
import pytest

from fixtures.builders import morph_target, save, two_bone_strip
from skinrender.batch import load_manifest, run_batch
from skinrender.cli import main
from skinrender.pipeline import run
from skinrender.review import batch_items

pytestmark = pytest.mark.gl

DEFAULTS = """
[defaults]
size = "64x64"
msaa = 0
fps = 10
frames = 3
"""

MANIFEST = (
    DEFAULTS
    + """
[[job]]                      # strip.glb, quad.glb and the corrupt broken.glb
model = "models/*.glb"
anim = "*"
out = "{root}/{model}-{anim}/"

[[job]]
model = "models/strip.glb"
timeline = "restart.toml"   # beside the manifest
out = "{root}/blend/####.png"

[[job]]
model = "models/strip.glb"
anim = "nope"
out = "{root}/nope/"
"""
)


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("batch")
    (folder / "models").mkdir()
    save(two_bone_strip(), folder / "models", "strip")
    save(morph_target(), folder / "models", "quad")
    (folder / "models" / "broken.glb").write_bytes(b"corrupt: not a glTF file")
    # "bend" again from its start at 0.1 s, blended in over 0.1 s: frame 2 (0.2 s) differs from plain "bend"
    (folder / "restart.toml").write_text(
        '[[clip]]\nanim = "bend"\nstart = 0\n\n[[clip]]\nanim = "bend"\nstart = 0.1\nblend = 0.1\nclock = "restart"\n'
    )
    return folder


def manifest(folder: Path, root: str, text: str = MANIFEST) -> str:
    path = folder / f"{root}.toml"
    path.write_text(text.replace("{root}", root))
    return str(path)


def frames_of(folder: str) -> dict[str, np.ndarray]:
    return {name: iio.imread(os.path.join(folder, name)) for name in sorted(os.listdir(folder))}


def video_frames(path: str) -> list[bytes]:
    """Every decoded frame of a video, as raw 64x64 RGB bytes (ffmpeg, one frame per stored frame)."""
    raw = subprocess.run(
        [
            imageio_ffmpeg.get_ffmpeg_exe(),
            "-v",
            "error",
            "-i",
            path,
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
            "-fps_mode",
            "passthrough",
            "-",
        ],
        capture_output=True,
        check=True,
    ).stdout
    size = 64 * 64 * 3
    assert len(raw) % size == 0
    return [raw[i : i + size] for i in range(0, len(raw), size)]


def test_local_workers_and_dask_match_a_plain_render_and_report_failures(gl_ctx, folder):
    from dask.distributed import LocalCluster

    report_path = folder / "local.json"
    code = main(["batch", manifest(folder, "local"), "--workers", "2", "--quiet", "--report", str(report_path)])
    assert code == 1  # two jobs fail, the others finish
    report = json.loads(report_path.read_text())
    errors = {os.path.basename(j["model"]) + ":" + str(j["anim"]): j["error"] for j in report["jobs"]}
    assert "not a glTF file" in errors["broken.glb:*"]
    assert "'nope' not found" in errors["strip.glb:nope"]
    ok = [j for j in report["jobs"] if j["error"] is None]
    assert [(os.path.basename(j["model"]), j["anim"]) for j in ok] == [
        ("quad.glb", "lift"),
        ("strip.glb", "bend"),
        ("strip.glb", str(folder / "restart.toml")),
    ]
    assert [j["frames"] for j in ok] == [3, 3, 3]
    assert (report["jobs_ok"], report["jobs_failed"]) == (3, 2)

    with LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1", dashboard_address=":0"
    ) as cluster:
        dask_report = run_batch(manifest(folder, "dask"), scheduler=cluster.scheduler_address)
    assert dask_report.exit_code == 1
    assert [o.frames for o in dask_report.outcomes] == [j["frames"] for j in report["jobs"]]

    # The same RenderJobs rendered by one plain pipeline.run each, in this process.
    for job in load_manifest(manifest(folder, "plain")):
        if job.error is None:
            run(job.render)
    for name in ("quad-lift", "strip-bend", "blend"):
        plain = frames_of(str(folder / "plain" / name))
        assert len(plain) == 3
        for other in ("local", "dask"):
            batch = frames_of(str(folder / other / name))
            assert list(batch) == list(plain)
            for frame in plain:
                np.testing.assert_array_equal(batch[frame], plain[frame], err_msg=f"{other}/{name}/{frame}")
    # the timeline job really differs from the plain clip (it is not a copy of it)
    assert not np.array_equal(
        frames_of(str(folder / "plain/blend"))["0002.png"],
        frames_of(str(folder / "plain/strip-bend"))["frame_0002.png"],
    )


def test_chunked_mp4_equals_the_unchunked_one_frame_for_frame(gl_ctx, folder):
    text = (
        DEFAULTS.replace("frames = 3", "frames = 7")
        + """
[[job]]
model = "models/strip.glb"
out = "{root}/strip.mp4"
"""
    )
    whole = run_batch(manifest(folder, "whole", text), workers=1)
    chunked = run_batch(manifest(folder, "chunked", text), workers=2, chunk=3)
    assert [o.error for o in whole.outcomes + chunked.outcomes] == [None, None]
    assert chunked.outcomes[0].frames == 7
    expected = video_frames(str(folder / "whole/strip.mp4"))
    assert len(expected) == 7 and len(set(expected)) > 1  # an animation, not one still
    assert video_frames(str(folder / "chunked/strip.mp4")) == expected
    assert sorted(os.listdir(folder / "chunked")) == ["strip.mp4"]  # the chunk frames are gone


def test_skip_existing_renders_only_missing_frames(gl_ctx, folder):
    text = (
        DEFAULTS
        + """
[[job]]
model = "models/strip.glb"
out = "{root}/frames/"
"""
    )
    path = manifest(folder, "resume", text)
    first = run_batch(path, workers=1, chunk=2)
    assert first.outcomes[0].frames == 3
    missing = folder / "resume/frames/frame_0001.png"
    kept = (folder / "resume/frames/frame_0000.png").stat().st_mtime_ns
    expected = iio.imread(missing)
    missing.unlink()
    again = run_batch(path, workers=1, chunk=2, existing="skip")
    assert (again.outcomes[0].frames, again.outcomes[0].skipped) == (1, 2)
    np.testing.assert_array_equal(iio.imread(missing), expected)
    assert (folder / "resume/frames/frame_0000.png").stat().st_mtime_ns == kept
    refused = run_batch(path, workers=1)
    assert "exist" in refused.outcomes[0].error and refused.exit_code == 1


def test_each_jobs_loader_warnings_reach_the_output_and_the_report(gl_ctx, folder, capsys):
    from skinrender.gltf import load_asset
    from tests.fixtures.builders import unnormalised_weights

    (folder / "warned_models").mkdir(exist_ok=True)  # not in models/, which other tests glob
    save(unnormalised_weights(), folder / "warned_models", "heavy")
    text = DEFAULTS + '[[job]]\nmodel = "warned_models/heavy.glb"\nout = "{root}/heavy/"\n'
    report_path = folder / "warned.json"
    assert (
        main(
            [
                "batch",
                manifest(folder, "warned", text),
                "--workers",
                "1",
                "--chunk",
                "2",
                "--quiet",
                "--report",
                str(report_path),
            ]
        )
        == 0
    )
    expected = list(load_asset(str(folder / "warned_models" / "heavy.glb")).warnings)
    assert any("renormalised" in w for w in expected)
    (job,) = json.loads(report_path.read_text())["jobs"]
    assert job["warnings"] == expected  # once each, though the job ran in two chunks
    err = capsys.readouterr().err
    assert [line for line in err.splitlines() if line.startswith("warning:")] == [
        f"warning: heavy: {w}" for w in expected
    ]


def test_gallery_shows_every_job_with_its_first_frame_and_errors(gl_ctx, folder):
    text = (
        DEFAULTS
        + """
[[job]]
model = "models/strip.glb"
out = "{root}/frames/"

[[job]]
model = "models/strip.glb"
out = "{root}/strip.mp4"

[[job]]
model = "models/strip.glb"
anim = "nope"
out = "{root}/nope/"
"""
    )
    report = run_batch(manifest(folder, "gallery", text), workers=1, gallery=str(folder / "review"))
    assert [o.error is None for o in report.outcomes] == [True, True, False]
    items = batch_items(report)
    assert [i.label for i in items] == [
        "gallery/frames",
        "gallery/strip.mp4",
        "gallery.toml: job[2] (models/strip.glb)",
    ]
    assert items[0].settings["image.width"] == "64" and items[0].settings["time.frames"] == "3"
    assert items[0].settings["frames"] == "3" and "'nope' not found" in items[2].error
    page = (folder / "review" / "index.html").read_text()
    assert page.count("<article") == 3 and page.count('class="card failed"') == 1
    assert "&#x27;nope&#x27; not found" in page and '<video class="preview" src="../gallery/strip.mp4"' in page
    # 64x64 frames in 256x144 boxes: scale 2.25, so thumbnail pixel i shows frame pixel floor(i * 64 / 144)
    first = iio.imread(folder / "gallery" / "frames" / "frame_0000.png")[..., :3]  # no turntable: the first frame
    nearest = np.arange(144) * 64 // 144
    np.testing.assert_array_equal(iio.imread(folder / "review" / "thumbs" / "0000.png"), first[nearest][:, nearest])
    assert iio.imread(folder / "review" / "thumbs" / "0001.png").shape == (144, 144, 3)
    assert sorted(os.listdir(folder / "review" / "thumbs")) == ["0000.png", "0001.png"]
    assert iio.imread(folder / "review" / "sheet.png").shape == (8 + 144 + 16 + 8, 8 + 3 * (256 + 8), 3)  # one row


def test_the_retry_of_a_crashed_attempt_rewrites_its_own_partial_frames(gl_ctx, folder):
    from skinrender.atomic import host_tag, remove_stale_temporaries
    from skinrender.batch.chunks import plan_work
    from skinrender.batch.session import WorkerSession

    text = DEFAULTS + '[[job]]\nmodel = "models/strip.glb"\nout = "{root}/"\n'
    jobs = load_manifest(manifest(folder, "crashed", text))
    tasks, _, known = plan_work(jobs, chunk=None, existing=None)
    assert known == {}  # nothing there when planned
    out = folder / "crashed"
    out.mkdir()
    (out / "frame_0000.png").write_bytes(b"whole frame of the crashed attempt")  # what it published before dying
    half = f".frame_0001.png.{host_tag()}-{2**22 + 99}.0123456789abcdef.part"
    (out / half).write_bytes(b"half")  # what it was writing
    with WorkerSession() as session:
        first = session.execute(tasks[0])
        assert first.failure == "input" and "exist" in first.error  # a plain re-run would refuse
        retry = session.execute(tasks[0].retried())
    assert retry.error is None and retry.frames == 3
    remove_stale_temporaries(str(out))  # as run_batch does once its workers are gone
    assert sorted(os.listdir(out)) == ["frame_0000.png", "frame_0001.png", "frame_0002.png"]
    assert iio.imread(out / "frame_0000.png").shape == (64, 64, 3)  # rewritten: a real frame again


def test_a_worker_uploads_a_models_meshes_once_for_all_its_jobs(gl_ctx, folder, monkeypatch):
    from skinrender.batch.chunks import plan_work
    from skinrender.batch.session import WorkerSession
    from skinrender.renderer import renderer as renderer_module

    uploads = []
    original = renderer_module.GpuMesh
    monkeypatch.setattr(renderer_module, "GpuMesh", lambda *a, **kw: uploads.append(1) or original(*a, **kw))
    text = DEFAULTS + '[[job]]\nmodel = "models/strip.glb"\nout = "{root}/a/"\n\n'
    text += '[[job]]\nmodel = "models/strip.glb"\nout = "{root}/b/"\nstart = 0.5\n'
    tasks, _, _ = plan_work(load_manifest(manifest(folder, "reuse", text)), chunk=None, existing=None)
    with WorkerSession() as session:
        results = [session.execute(task) for task in tasks]
    assert [r.error for r in results] == [None, None] and [r.frames for r in results] == [3, 3]
    assert len(uploads) == 1  # the strip has one primitive: uploaded for the first job, kept for the second
