"""The render and batch commands in-process with a fake GL device: stdout for '-' reports, the
progress modes, --quiet, warnings, and the summary's wording."""

from __future__ import annotations

import json
from fractions import Fraction

import pytest

import skinrender.renderer
from skinrender.batch.run import BatchReport, JobOutcome
from skinrender.batch.work import TaskResult
from skinrender.cli import main
from tests.fixtures import builders
from tests.unit.test_output_video import _packet_rate
from tests.unit.test_pipeline import FakeRenderer


class FakeRenderDevice:
    """Stands in for renderer.RenderDevice: no GL context, flat frames."""

    def __init__(self, backend="auto", device=None) -> None:
        self.backend, self.device = backend, device

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        pass

    def close(self) -> None:
        pass

    def renderer(self, settings):
        return FakeRenderer(settings.width, settings.height, settings.output)


@pytest.fixture(autouse=True)
def fake_gl(monkeypatch):
    monkeypatch.setattr(skinrender.renderer, "RenderDevice", FakeRenderDevice)


@pytest.fixture
def repaired(tmp_path):
    """A model whose weights the loader renormalises (with a warning)."""
    return str(builders.save(builders.unnormalised_weights(), tmp_path, "w", "glb"))


SMALL = ["--size", "8x6", "--msaa", "0", "--fps", "4"]


def test_report_dash_is_pure_json_on_stdout_and_the_text_goes_to_stderr(strip, tmp_path, capsys):
    assert main([strip, *SMALL, "--frames", "3", "--out", str(tmp_path / "f/"), "--report", "-"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["frames"] == 3
    assert "rendered 3 frames" in err
    assert not (tmp_path / "-").exists()


def test_one_frame_is_one_frame(strip, tmp_path, capsys):
    assert main([strip, *SMALL, "--frames", "1", "--out", str(tmp_path / "f/")]) == 0
    assert "rendered 1 frame in" in capsys.readouterr().err


def test_progress_json_writes_one_object_per_frame_on_stderr(strip, tmp_path, capsys):
    assert main([strip, *SMALL, "--frames", "4", "--out", str(tmp_path / "f/"), "--progress", "json"]) == 0
    out, err = capsys.readouterr()
    assert out == ""
    records = [json.loads(line) for line in err.splitlines() if line.startswith("{")]
    assert records[-1]["frame"] == records[-1]["total"] == 4
    assert {"frame", "total", "fps", "eta"} <= set(records[0])


def test_progress_plain_logs_whole_lines_when_stderr_is_not_a_terminal(strip, tmp_path, capsys):
    assert main([strip, *SMALL, "--frames", "4", "--out", str(tmp_path / "f/")]) == 0  # auto: not a tty here
    err = capsys.readouterr().err
    assert "4/4 frames" in err and "(100 %)" in err and "\r" not in err


def test_quiet_hides_progress_and_summary_but_not_warnings(repaired, tmp_path, capsys):
    assert main([repaired, *SMALL, "--frames", "2", "--out", str(tmp_path / "f/"), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "warning: w.glb:" in err and "renormalised" in err
    assert "frames" not in err and "rendered" not in err


def test_batch_prints_and_reports_each_jobs_warnings(repaired, tmp_path, capsys, monkeypatch):
    manifest = tmp_path / "jobs.toml"
    manifest.write_text(f'[[job]]\nmodel = "{repaired}"\nframes = 2\nout = "out/"\n')
    report = BatchReport(str(manifest), [], [])

    def fake_run_batch(path, **kwargs):
        from skinrender.batch.manifest import load_manifest

        jobs = load_manifest(path)
        outcome = JobOutcome()
        outcome.add(TaskResult(0, frames=1, warnings=("weights renormalised",)), attempt=1)
        outcome.add(TaskResult(1, frames=1, warnings=("weights renormalised",)), attempt=1)  # a second chunk
        report.jobs, report.outcomes = jobs, [outcome]
        return report

    monkeypatch.setattr("skinrender.batch.run_batch", fake_run_batch)
    assert main(["batch", str(manifest), "--report", "-", "--quiet"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["jobs"][0]["warnings"] == ["weights renormalised"]  # once, not per chunk
    assert err.count("warning: out: weights renormalised") == 1


def test_a_frame_list_writes_exactly_those_frames(strip, tmp_path):
    assert main([strip, *SMALL, "--frames", "12", "--frame-range", "1,3,5-7,10-", "--out", str(tmp_path / "f/")]) == 0
    names = sorted(p.name for p in (tmp_path / "f").iterdir())
    assert names == [f"frame_{i:04d}.png" for i in (1, 3, 5, 6, 7, 10, 11)]


def test_a_video_of_a_frame_list_is_refused(strip, tmp_path, capsys):
    assert main([strip, *SMALL, "--frames", "12", "--frame-range", "1,3", "--out", str(tmp_path / "a.mp4")]) == 2
    assert "--frame-range 1,3: a video needs one run of consecutive frames" in capsys.readouterr().err
    assert not (tmp_path / "a.mp4").exists()


def test_a_rational_rate_reaches_the_video_exactly(strip, tmp_path):
    # 120000/1003 is not what a float snapped to a denominator of at most 1001 would give
    assert Fraction(120000 / 1003).limit_denominator(1001) != Fraction(120000, 1003)
    out = tmp_path / "a.mp4"
    assert (
        main([strip, "--size", "8x6", "--msaa", "0", "--fps", "120000/1003", "--frames", "3", "--out", str(out)]) == 0
    )
    assert _packet_rate(out) == Fraction(120000, 1003)


def test_dry_run_prints_the_job_and_writes_nothing(strip, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(skinrender.renderer, "RenderDevice", None)  # a render would fail here
    out = tmp_path / "f"
    argv = [strip, "--fps", "4", "--frames", "400", "--frame-range", "10-19,390-", "--out", f"{out}/", "--dry-run"]
    assert main([*argv, "--report", "-"]) == 0
    stdout, err = capsys.readouterr()
    plan = json.loads(stdout)["jobs"][0]
    assert (plan["frames"], plan["frame_ranges"], plan["total"], plan["kind"]) == (
        20,
        [[10, 19], [390, 399]],
        400,
        "images",
    )
    assert plan["files"] == [f"{out}/frame_0010.png", f"{out}/frame_0399.png"]
    assert "strip.glb: first clip, 20 frames (10-19,390-399 of 400) at 4 fps" in err
    assert not out.exists()


def test_batch_list_prints_the_expanded_jobs_without_rendering(strip, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(skinrender.renderer, "RenderDevice", None)
    manifest = tmp_path / "jobs.toml"
    manifest.write_text(
        f'[defaults]\nfps = 4\n[[job]]\nmodel = "{strip}"\nanim = "*"\nout = "out/{{anim}}.mp4"\n'
        f'[[job]]\nmodel = "{strip}"\nframes = 10\nout = "frames/"\n'
    )
    assert main(["batch", str(manifest), "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].endswith(f": bend, 4 frames (0-3 of 4) at 4 fps, 1280x720 -> {tmp_path}/out/bend.mp4")
    assert "10 frames (0-9 of 10)" in lines[1] and "frame_0000.png .. frame_0009.png" in lines[1]
    assert lines[-1] == "2 jobs, 14 frames"
    assert not (tmp_path / "out").exists() and not (tmp_path / "frames").exists()


class InterruptedRenderer(FakeRenderer):
    """Ctrl-C arrives while the third frame renders."""

    def render_many(self, frames):
        for count, frame in enumerate(super().render_many(frames), 1):
            if count == 3:
                raise KeyboardInterrupt
            yield frame


def test_a_failed_render_replaces_an_old_report_with_its_error(tmp_path, capsys):
    report = tmp_path / "run.json"
    report.write_text(json.dumps({"frames": 48}))  # what an earlier, complete run said
    broken = tmp_path / "broken.glb"
    broken.write_bytes(b"glTF but not really")
    argv = [str(broken), *SMALL, "--out", str(tmp_path / "f/"), "--report", str(report), "--overwrite"]
    assert main(argv) == 2
    written = json.loads(report.read_text())
    assert written["frames"] == 0 and written["exit_code"] == 2
    assert written["model"] == str(broken) and "broken.glb" in written["error"]
    assert written["error"] in capsys.readouterr().err  # the report and the terminal say the same


def test_an_interrupted_render_reports_the_frames_it_left(strip, tmp_path, monkeypatch):
    class Device(FakeRenderDevice):
        def renderer(self, settings):
            return InterruptedRenderer(settings.width, settings.height, settings.output)

    monkeypatch.setattr(skinrender.renderer, "RenderDevice", Device)
    out, report = tmp_path / "f", tmp_path / "run.json"
    assert main([strip, *SMALL, "--frames", "6", "--out", f"{out}/", "--report", str(report), "--quiet"]) == 130
    written = json.loads(report.read_text())
    assert written["exit_code"] == 130 and written["error"].startswith("interrupted after 2 of 6 frames")
    assert written["frames"] == len(list(out.iterdir())) == 2


def test_a_batch_that_cannot_start_still_writes_its_report(tmp_path):
    manifest, report = tmp_path / "jobs.toml", tmp_path / "batch.json"
    manifest.write_text("[[job]\n")
    assert main(["batch", str(manifest), "--report", str(report)]) == 2
    written = json.loads(report.read_text())
    assert written["manifest"] == str(manifest) and written["exit_code"] == 2 and "jobs.toml" in written["error"]
    assert "frames" not in written  # an interrupted batch's frames are in its outputs, not counted here
