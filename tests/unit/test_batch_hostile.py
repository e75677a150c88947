"""Batch outputs are untrusted paths; faults of one job stay with that job (issue 16)."""

from __future__ import annotations

import os
import signal
from types import SimpleNamespace

import pytest

from fixtures.executors import Scripted
from skinrender.asset import Clip
from skinrender.batch.chunks import plan_work
from skinrender.batch.local import exit_description
from skinrender.batch.manifest import MAX_NAME, load_manifest, safe_name
from skinrender.batch.run import BatchProgress, JobOutcome, _execute
from skinrender.batch.work import TaskResult
from skinrender.errors import OptionError

EVIL = (
    Clip(0, "../../../../tmp/owned", (), 1.0),
    Clip(1, "a/b", (), 1.0),
    Clip(2, "a_b", (), 1.0),
    Clip(3, "\x1b[31m..\n", (), 1.0),
)


def evil_model(path, limits):
    return SimpleNamespace(path=path, clips=EVIL)


@pytest.fixture
def folder(tmp_path):
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "hero.glb").write_text("ok")
    return tmp_path


def load(folder, text, **kwargs):
    path = folder / "batch.toml"
    path.write_text(text)
    return load_manifest(str(path), open_model=evil_model, **kwargs)


@pytest.mark.parametrize(
    "name, safe",
    [
        ("..", "_"),
        (".", "_"),
        ("../../etc/passwd", "etc_passwd"),
        ("a/b\\c", "a_b_c"),
        ("\x00\x1b\n..x", "x"),
        (".hidden", "hidden"),
        ("Armature|Run Cycle/2", "Armature_Run_Cycle_2"),
    ],
)
def test_safe_name_is_one_plain_path_component(name, safe):
    assert safe_name(name) == safe


def test_long_names_are_bounded_and_stay_distinct():
    a, b = safe_name("x" * 300 + "1"), safe_name("x" * 300 + "2")
    assert len(a) == len(b) == MAX_NAME and a != b


def test_clip_names_from_the_model_cannot_choose_where_a_batch_writes(folder):
    jobs = load(folder, '[[job]]\nmodel = "models/hero.glb"\nanim = "*"\nout = "renders/{anim}.mp4"\n')
    outputs = [job.output for job in jobs if job.error is None]
    assert outputs and all(os.path.dirname(p) == str(folder / "renders") for p in outputs)
    assert os.path.basename(outputs[0]) == "tmp_owned.mp4"


def test_two_clip_names_giving_one_file_name_fail_only_the_later_job(folder):
    jobs = load(folder, '[[job]]\nmodel = "models/hero.glb"\nanim = "*"\nout = "renders/{anim}.mp4"\n')
    errors = [job.error for job in jobs]
    assert errors[0] is None and errors[1] is None and errors[3] is None
    assert "a_b.mp4 is also written by" in errors[2] and "clips 'a/b' and 'a_b' give one file name" in errors[2]


@pytest.mark.parametrize("out", ["r/{anim:>1000000000}.mp4", "r/{anim!r}.mp4", "r/{anim:{model}}.mp4"])
def test_placeholders_take_no_format_spec(folder, out):
    with pytest.raises(OptionError, match="placeholders take no conversion or format spec; write {anim}"):
        load(folder, f'[[job]]\nmodel = "models/hero.glb"\nanim = "a_b"\nout = "{out}"\n')


def test_outputs_outside_the_manifests_folder_are_refused_unless_allowed(folder, tmp_path_factory):
    elsewhere = tmp_path_factory.mktemp("elsewhere")
    text = f'[[job]]\nmodel = "models/hero.glb"\nanim = "a_b"\nout = "{elsewhere}/x.mp4"\n'
    with pytest.raises(OptionError, match="outside the manifest's folder .* --allow-outside-outputs"):
        load(folder, text)
    assert load(folder, text, allow_outside_outputs=True)[0].output == f"{elsewhere}/x.mp4"
    with pytest.raises(OptionError, match="outside the manifest's folder"):
        load(folder, '[[job]]\nmodel = "models/hero.glb"\nanim = "a_b"\nout = "../up.mp4"\n')


def test_a_symlinked_folder_is_resolved_before_the_checks(folder, tmp_path_factory):
    elsewhere = tmp_path_factory.mktemp("elsewhere")
    os.symlink(elsewhere, folder / "escape")
    with pytest.raises(OptionError, match="outside the manifest's folder"):
        load(folder, '[[job]]\nmodel = "models/hero.glb"\nanim = "a_b"\nout = "escape/x.mp4"\n')
    (folder / "real").mkdir()
    os.symlink(folder / "real", folder / "alias")
    with pytest.raises(OptionError, match="is also written by"):
        load(
            folder,
            '[[job]]\nmodel = "models/hero.glb"\nanim = "a_b"\nout = "real/x.mp4"\n'
            '[[job]]\nmodel = "models/hero.glb"\nanim = "a_b"\nout = "alias/x.mp4"\n',
        )


def test_two_spellings_of_one_frame_pattern_are_one_output(folder):
    with pytest.raises(OptionError, match=r"a/####\.png is also written by .*job\[0\]"):
        load(
            folder,
            '[defaults]\nmodel = "models/hero.glb"\nanim = "a_b"\n'
            '[[job]]\nout = "a/%04d.png"\n[[job]]\nout = "a/####.png"\n',
        )


def test_one_jobs_absurd_duration_fails_that_job_only(folder):
    jobs = load(
        folder,
        '[defaults]\nmodel = "models/hero.glb"\nanim = "a_b"\n'
        '[[job]]\nout = "ok.mp4"\n[[job]]\nout = "long.mp4"\nduration = 1e12\n',
    )
    assert jobs[0].error is None and jobs[0].frame_count == 30
    assert "more than the limit max_frames" in jobs[1].error


def test_deeply_nested_manifests_are_a_clear_error(folder):
    with pytest.raises(OptionError, match="nested too deeply"):
        load(folder, '[[job]]\nout = "x/"\nextra = ' + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(OptionError, match="nested too deeply"):
        load(folder, '[[job]]\nout = "x/"\nextra = ' + "[" * 20 + "]" * 20 + "\n")


def test_existing_outputs_are_refused_at_planning_so_a_retry_owns_its_frames(folder):
    jobs = load(
        folder,
        '[defaults]\nmodel = "models/hero.glb"\nanim = "a_b"\nfps = 10\n'
        '[[job]]\nout = "taken/"\n[[job]]\nout = "free/"\n',
    )
    (folder / "taken").mkdir()
    (folder / "taken" / "frame_0003.png").write_bytes(b"someone else's")
    tasks, _, known = plan_work(jobs, chunk=None, existing=None)
    assert "frame_0003.png" in known[0].error and [t.job for t in tasks] == [1]
    retry = tasks[0].retried()
    assert (tasks[0].render.output.existing, retry.render.output.existing, retry.attempt) == ("refuse", "overwrite", 2)


def test_a_crash_is_retried_and_reported_but_bad_input_is_not_retried(folder):
    jobs = load(
        folder,
        '[defaults]\nmodel = "models/hero.glb"\nanim = "a_b"\nfps = 10\n[[job]]\nout = "one/"\n[[job]]\nout = "two/"\n',
    )
    tasks, joins, _ = plan_work(jobs, chunk=None, existing=None)
    crash = f"the worker process (pid 7) {exit_description(-signal.SIGSEGV)} while rendering this"
    executor = Scripted(
        {
            (0, 1): TaskResult(0, error=crash, failure="crash"),
            (0, 2): TaskResult(0, frames=10, seconds=1.0),
            (1, 1): TaskResult(1, error="two/: bad input", failure="input"),
        }
    )
    outcomes = [JobOutcome(), JobOutcome()]
    _execute(executor, tasks, joins, 3, outcomes, BatchProgress())
    assert [(i.key, i.attempt) for i in executor.submitted] == [(0, 1), (1, 1), (0, 2)]
    assert (outcomes[0].error, outcomes[0].frames, outcomes[0].retried_after) == (None, 10, [f"attempt 1: {crash}"])
    assert outcomes[1].error == "two/: bad input" and outcomes[1].attempts == 1


def test_exit_descriptions_name_the_signal():
    assert exit_description(-9) == "was killed by signal SIGKILL (9)"
    assert exit_description(-11) == "was killed by signal SIGSEGV (11)"
    assert exit_description(3) == "exited with code 3"


def test_a_size_the_video_format_cannot_store_is_found_before_rendering(folder):
    jobs = load(
        folder,
        '[defaults]\nmodel = "models/hero.glb"\nanim = "a_b"\nsize = "63x64"\n'
        '[[job]]\nout = "odd.mp4"\n[[job]]\nout = "odd/"\n',
    )
    assert "mp4 output needs even width and height" in jobs[0].error
    assert jobs[1].error is None  # PNG frames of that size are fine
