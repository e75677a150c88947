"""Batch manifests: expansion, paths, placeholders and validation, without GL or real models.

Models are stand-ins with only what the manifest reads (``path`` and ``clips``), so these tests
check the manifest logic on its own; tests/gl/test_batch.py renders real files.
"""

from __future__ import annotations

import io
import json
import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from skinrender.asset import Clip
from skinrender.batch.chunks import chunk_spans, plan_work
from skinrender.batch.manifest import load_manifest, safe_name
from skinrender.batch.run import BatchProgress, JobOutcome, _execute
from skinrender.batch.work import JoinTask, RenderTask, TaskResult, group_by_model
from skinrender.cli import main
from skinrender.errors import GltfLoadError, OptionError
from skinrender.progress import ProgressLine
from skinrender.timing import select_frames

CLIPS = (Clip(0, "walk", (), 1.0), Clip(1, "run fast", (), 0.5))


def fake_model(path, limits):
    """Files containing 'corrupt' fail to load, like a broken glTF; others have CLIPS."""
    if path is not None and Path(path).read_text().startswith("corrupt"):
        raise GltfLoadError(path, "not a glTF file")
    return SimpleNamespace(path=path or "dancer.glb", clips=CLIPS)


def encode_video(path, count: int) -> None:
    """A real mp4 of ``count`` frames, written as a render would (frames recorded up front)."""
    from skinrender.job import OutputSpec
    from skinrender.output import open_writer, parse_target

    with open_writer(
        parse_target(str(path)),
        fps=10,
        width=16,
        height=16,
        alpha=False,
        spec=OutputSpec(path=str(path), preset="ultrafast", existing="overwrite"),
        count=count,
    ) as writer:
        for i in range(count):
            writer.write(i, np.full((16, 16, 4), 20 * i, np.uint8))


def write(folder, name: str, text: str) -> str:
    path = os.path.join(folder, name)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write(text)
    return path


@pytest.fixture
def folder(tmp_path):
    for name in ("models/b.glb", "models/a.glb", "models/notes.txt"):
        write(tmp_path, name, "ok")
    return tmp_path


def load(folder, text: str, name: str = "batch.toml"):
    return load_manifest(write(folder, name, text), open_model=fake_model)


def test_glob_expands_sorted_with_paths_relative_to_the_manifest(folder, monkeypatch):
    monkeypatch.chdir("/")  # relative paths must not depend on the working directory
    jobs = load(
        folder,
        """
        [defaults]
        size = "64x48"
        msaa = 0
        fps = 10
        [[job]]
        model = "models/*.glb"
        anim = "walk"
        out = "renders/{model}-{anim}.mp4"
    """,
    )
    assert [j.model for j in jobs] == [str(folder / "models/a.glb"), str(folder / "models/b.glb")]
    assert [j.output for j in jobs] == [str(folder / "renders/a-walk.mp4"), str(folder / "renders/b-walk.mp4")]
    assert [j.render.timeline for j in jobs] == ["#0", "#0"]
    # one loop of "walk" (1.0 s) at 10 fps is 10 frames
    assert [(j.first, j.last, j.total) for j in jobs] == [(0, 9, 10), (0, 9, 10)]
    image = jobs[0].render.image
    assert (image.width, image.height, image.msaa) == (64, 48, 0)


def test_anim_star_makes_one_output_per_clip_with_safe_names(folder):
    jobs = load(
        folder,
        """
        [[job]]
        model = "models/a.glb"
        anim = "*"
        out = "out/{anim}/"
        fps = 10
    """,
    )
    assert [j.anim for j in jobs] == ["walk", "run fast"]
    assert [j.output for j in jobs] == [str(folder / "out/walk") + "/", str(folder / "out/run_fast") + "/"]
    assert [j.render.timeline for j in jobs] == ["#0", "#1"]
    assert [j.frame_count for j in jobs] == [10, 5]  # 1.0 s and 0.5 s at 10 fps


def test_safe_name():
    assert safe_name("hip-hop") == "hip-hop"
    assert safe_name("Armature|Run Cycle/2") == "Armature_Run_Cycle_2"
    assert safe_name("???") == "_"


def test_job_keys_override_defaults_and_exclusive_defaults(folder):
    jobs = load(
        folder,
        """
        [defaults]
        msaa = 4
        duration = 2.0
        turntable = true
        [[job]]
        model = "models/a.glb"
        out = "a.mp4"
        msaa = 0
        frames = 3
        frame-range = "1-2"
    """,
    )
    render = jobs[0].render
    assert render.image.msaa == 0
    assert (render.time.frames, render.time.duration, render.time.frame_range) == (3, None, ((1, 2),))
    assert render.camera.turntable is True
    assert (jobs[0].first, jobs[0].last, jobs[0].total) == (1, 2, 3)


def test_model_omitted_is_the_dancer_and_timeline_file_is_relative(folder):
    write(folder, "timelines/show.toml", '[[clip]]\nanim = "walk"\nstart = 0\n')
    jobs = load(
        folder,
        """
        [[job]]
        timeline = "timelines/show.toml"
        out = "{model}.mp4"
    """,
    )
    assert jobs[0].model is None
    assert jobs[0].output == str(folder / "dancer.mp4")
    assert jobs[0].render.timeline == str(folder / "timelines/show.toml")
    assert jobs[0].error is None


def test_environment_is_relative_to_the_manifest_and_a_job_may_replace_it(folder, tmp_path_factory):
    elsewhere = tmp_path_factory.mktemp("elsewhere") / "sky.exr"
    jobs = load(
        folder,
        f"""
        [defaults]
        environment = "light/studio.hdr"
        environment_rotation = 90
        [[job]]
        out = "a.mp4"
        [[job]]
        environment = "{elsewhere}"
        tonemap = "aces"
        out = "b.mp4"
    """,
    )
    first, second = (job.render.lighting for job in jobs)
    assert (first.environment, first.rotation, first.tonemap) == (str(folder / "light/studio.hdr"), 90.0, None)
    assert (second.environment, second.rotation, second.tonemap) == (str(elsewhere), 90.0, "aces")  # absolute: kept


def test_json_manifest_is_accepted(folder):
    data = {"defaults": {"fps": 10}, "job": [{"model": "models/b.glb", "anim": "#1", "out": "b.mp4"}]}
    jobs = load(folder, json.dumps(data), name="batch.json")
    assert (jobs[0].anim, jobs[0].frame_count) == ("run fast", 5)


def test_device_is_left_to_the_node_unless_the_manifest_sets_it(folder, monkeypatch):
    monkeypatch.setenv("SKINRENDER_DEVICE", "3")
    jobs = load(
        folder,
        """
        [[job]]
        model = "models/a.glb"
        out = "a.mp4"
        [[job]]
        model = "models/b.glb"
        out = "b.mp4"
        device = 1
    """,
    )
    assert [j.render.device for j in jobs] == [None, 1]


@pytest.mark.parametrize(
    "table, words",
    [
        ('model = "models/a.glb"\nout = "a.mp4"\nsizes = "64x64"', ["job[1]", "models/a.glb", "'sizes'"]),
        ('model = "models/a.glb"\nout = "a.mp4"\nmsaa = 3', ["job[1]", "msaa = 3", "expected one of 0, 2, 4, 8"]),
        ('model = "models/a.glb"\nout = "a.mp4"\nfps = "fast"', ["job[1]", 'fps = "fast"', "expected a number"]),
        ('model = "models/a.glb"\nout = "a.mp4"\nsize = "64"', ["job[1]", 'size = "64"', "WIDTHxHEIGHT"]),
        ('model = "models/a.glb"\nout = "a.mp4"\nturntable = "yes"', ["job[1]", "turntable", "true or false"]),
        ('model = "models/a.glb"\nout = "a.mp4"\nreport = "r.json"', ["job[1]", "--report", "batch"]),
        ('model = "models/a.glb"', ["job[1]", "missing key 'out'"]),
        ('model = "models/*.gltf"\nout = "{model}.mp4"', ["job[1]", "'model'", "matches no files"]),
        ('model = "models/c.glb"\nout = "c.mp4"', ["job[1]", "'model'", "not found"]),
        ('model = "models/a.glb"\nout = "{name}.mp4"', ["job[1]", "'out'", "{name}"]),
        ('timeline = "walk@0"\nout = "{anim}.mp4"', ["job[1]", "'out'", "timeline"]),
        (
            'model = "models/a.glb"\nanim = "walk"\ntimeline = "walk@0"\nout = "a.mp4"',
            ["job[1]", "'anim'", "'timeline'"],
        ),
        ('model = "models/a.glb"\nout = "a.avi"', ["job[1]", "'.avi'"]),
    ],
)
def test_bad_manifest_names_job_and_key(folder, table, words):
    text = f'[[job]]\nmodel = "models/b.glb"\nout = "ok.mp4"\n\n[[job]]\n{table}\n'
    with pytest.raises(OptionError) as info:
        load(folder, text)
    message = str(info.value)
    assert str(folder / "batch.toml") in message
    for word in words:
        assert word in message


def test_the_batch_command_exits_2_on_a_bad_manifest_before_rendering(folder, capsys):
    path = write(folder, "bad.toml", '[[job]]\nmodel = "models/a.glb"\nout = "a/"\ncolour = "red"\n')
    assert main(["batch", path, "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "job[0]" in err and "'colour'" in err
    assert not (folder / "a").exists()


def test_two_jobs_writing_one_output_is_an_error(folder):
    with pytest.raises(OptionError, match=r"job\[1\].*renders/all\.mp4 is also written by .*job\[0\]"):
        load(
            folder,
            """
            [[job]]
            model = "models/a.glb"
            out = "renders/all.mp4"
            [[job]]
            model = "models/b.glb"
            out = "renders/../renders/all.mp4"
        """,
        )


def test_a_glob_without_model_placeholder_collides(folder):
    with pytest.raises(OptionError, match="also written by"):
        load(folder, '[[job]]\nmodel = "models/*.glb"\nout = "same/"\n')


def test_model_problems_fail_only_their_jobs(folder):
    write(folder, "models/c.glb", "corrupt")
    jobs = load(
        folder,
        """
        [[job]]
        model = "models/*.glb"
        anim = "*"
        out = "{model}-{anim}.mp4"
        [[job]]
        model = "models/a.glb"
        anim = "jump"
        out = "jump.mp4"
    """,
    )
    by_error = [(os.path.basename(j.model), j.error is not None) for j in jobs]
    assert by_error == [
        ("a.glb", False),
        ("a.glb", False),
        ("b.glb", False),
        ("b.glb", False),
        ("c.glb", True),
        ("a.glb", True),
    ]
    assert "not a glTF file" in jobs[4].error
    assert "'jump' not found" in jobs[5].error and "walk" in jobs[5].error


def test_invalid_syntax_is_an_option_error(folder):
    with pytest.raises(OptionError, match="not valid TOML"):
        load(folder, "[[job]\n")
    with pytest.raises(OptionError, match=r"found \['jobs'\]"):
        load(folder, '[[jobs]]\nout = "a.mp4"\n')


def test_chunks_cover_the_frames_once():
    assert chunk_spans(range(10), 4) == [((0, 3),), ((4, 7),), ((8, 9),)]
    assert chunk_spans(range(5, 7), 10) == [((5, 6),)]
    assert chunk_spans(range(2, 8), None) == [((2, 7),)]
    with pytest.raises(OptionError):
        chunk_spans(range(10), 0)


def test_chunks_of_a_frame_list_render_only_its_frames():
    frames = select_frames(((1, 1), (3, 3), (5, 9), (20, None)), 23)  # 1,3,5-9,20- of 23 frames
    assert list(frames) == [1, 3, 5, 6, 7, 8, 9, 20, 21, 22]
    chunks = chunk_spans(frames, 4)
    assert chunks == [((1, 1), (3, 3), (5, 6)), ((7, 9), (20, 20)), ((21, 22),)]
    assert [i for spans in chunks for i in select_frames(spans, 23)] == list(frames)


def test_a_frame_list_job_is_chunked_and_a_video_of_one_is_refused(folder):
    jobs = load(
        folder,
        '[defaults]\nfps = 10\nframe_range = "1,3,5-"\n[[job]]\nmodel = "models/a.glb"\n'
        'out = "frames/"\n[[job]]\nmodel = "models/a.glb"\nout = "a.mp4"\n',
    )
    assert list(jobs[0].frames) == [1, 3, 5, 6, 7, 8, 9]
    tasks, _, known = plan_work(jobs, chunk=3, existing="overwrite")
    assert [t.render.time.frame_range for t in tasks] == [((1, 1), (3, 3), (5, 5)), ((6, 8),), ((9, 9),)]
    assert sum(t.frames for t in tasks) == 7
    assert "a video needs one run of consecutive frames" in jobs[1].error and 1 in known


def test_plan_work_chunks_video_into_hidden_png_frames_and_a_join(folder):
    jobs = load(
        folder,
        """
        [defaults]
        fps = 10
        [[job]]
        model = "models/*.glb"
        out = "out/{model}.mp4"
        [[job]]
        model = "models/a.glb"
        out = "frames/"
    """,
    )
    tasks, joins, known = plan_work(jobs, chunk=4, existing="overwrite")
    ranges = [(t.job, t.render.time.frame_range) for t in tasks]
    assert ranges == [(j, (r,)) for j in range(3) for r in [(0, 3), (4, 7), (8, 9)]]
    assert sorted(joins) == [0, 1] and known == {}
    hidden = os.path.join(str(folder / "out"), ".a.mp4.chunks", "frame_%06d.png")
    assert {t.render.output.path for t in tasks if t.job == 0} == {hidden}
    assert (joins[0].frames_pattern, joins[0].first, joins[0].last) == (hidden, 0, 9)
    assert joins[0].render.output.path == str(folder / "out/a.mp4")
    assert {t.render.output.path for t in tasks if t.job == 2} == {str(folder / "frames") + "/"}
    keys = [t.key for t in tasks] + [j.key for j in joins.values()]
    assert sorted(keys) == list(range(len(keys)))


def test_plan_work_keeps_or_refuses_an_existing_chunked_video(folder):
    write(folder, "out/a.mp4", "old")
    jobs = load(folder, '[defaults]\nfps = 10\n[[job]]\nmodel = "models/a.glb"\nout = "out/a.mp4"\n')
    assert len(plan_work(jobs, 4, "skip")[0]) == 3  # not a whole video (not a video at all): rendered again
    encode_video(folder / "out/a.mp4", 10)
    assert plan_work(jobs, 4, "skip")[2][0].skipped == 10
    encode_video(folder / "out/a.mp4", 6)  # an interrupted render's video: 6 of the 10 frames
    assert len(plan_work(jobs, 4, "skip")[0]) == 3
    assert "exists" in plan_work(jobs, 4, None)[2][0].error
    assert len(plan_work(jobs, 4, "overwrite")[0]) == 3


def test_group_by_model_spreads_one_model_over_the_workers(folder):
    jobs = load(folder, '[defaults]\nfps = 10\n[[job]]\nmodel = "models/*.glb"\nout = "{model}/"\n')
    tasks, _, _ = plan_work(jobs, chunk=2, existing=None)  # 5 chunks per model
    groups = group_by_model(tasks, workers=4)
    assert len(groups) == 10  # halved towards 3 pieces per worker: here down to single chunks
    assert all(len({t.model for t in g}) == 1 for g in groups)
    assert sorted(t.key for g in groups for t in g) == [t.key for t in tasks]
    one_group_each = group_by_model(tasks, workers=1)
    assert [[t.model for t in g] for g in one_group_each] == [[jobs[0].model] * 5, [jobs[1].model] * 5]
    assert all(isinstance(t, RenderTask) for t in tasks)


def test_group_by_model_hands_out_small_pieces_with_each_models_together(folder):
    jobs = load(folder, '[defaults]\nfps = 10\n[[job]]\nmodel = "models/*.glb"\nout = "{model}/"\n')
    tasks, _, _ = plan_work(jobs, chunk=1, existing=None)  # 10 one-frame chunks per model
    groups = group_by_model(tasks, workers=2)
    # 6 pieces for 2 workers: a worker that is done takes another piece while the other still works
    assert len(groups) == 6 and all(2 <= len(g) <= 5 for g in groups)
    models = [g[0].model for g in groups]
    assert all(len({t.model for t in g}) == 1 for g in groups)
    assert models == sorted(models, key=models.index)  # each model's pieces one after another
    assert sorted(t.key for g in groups for t in g) == [t.key for t in tasks]


class ScriptedExecutor:
    """Runs items in submission order; ``failures[key]`` is how many first attempts fail."""

    workers = 2

    def __init__(self, failures: dict[int, int]) -> None:
        self.failures = failures
        self.queue: list = []
        self.submitted: list = []

    def submit(self, group) -> None:
        self.queue += group
        self.submitted += group

    def next_event(self):
        item = self.queue.pop(0)
        if item.attempt <= self.failures.get(item.key, 0):
            return TaskResult(item.key, seconds=0.5, error=f"boom {item.attempt}")
        # a join reports the frames it published into the video; a chunk its own (hidden) frames
        frames = item.last - item.first + 1 if isinstance(item, JoinTask) else item.frames
        return TaskResult(item.key, frames=frames, seconds=1.0)


@pytest.mark.parametrize("retries, ok", [(0, False), (1, True)])
def test_a_failed_chunk_is_retried_and_the_video_joined_only_when_all_chunks_succeed(folder, retries, ok):
    jobs = load(folder, '[defaults]\nfps = 10\n[[job]]\nmodel = "models/*.glb"\nout = "{model}.mp4"\n')
    tasks, joins, _ = plan_work(jobs, chunk=4, existing="overwrite")  # chunks 0-2 of a.mp4, 3-5 of b.mp4
    executor = ScriptedExecutor(failures={1: 1})  # the middle chunk of a.mp4 fails once
    outcomes = [JobOutcome(), JobOutcome()]
    _execute(executor, tasks, joins, retries, outcomes, BatchProgress())
    joined = [item.job for item in executor.submitted if isinstance(item, JoinTask)]
    if ok:
        assert (outcomes[0].error, outcomes[0].frames, outcomes[0].attempts) == (None, 10, 2)
        assert outcomes[0].seconds == 3 + 1  # three chunks and the join, 1 s each; the failure is not summed
        assert joined == [1, 0]
    else:
        # the two chunks that succeeded wrote hidden frames, not the video: a.mp4 holds nothing
        assert (outcomes[0].error, outcomes[0].frames) == ("boom 1", 0)
        assert joined == [1]
    assert (outcomes[1].error, outcomes[1].frames, outcomes[1].attempts) == (None, 10, 1)


def test_progress_line_counts_jobs_and_frames_and_names_the_current_job():
    stream = io.StringIO()
    display = BatchProgress(
        ProgressLine("plain", stream), frames_total=20, jobs_total=2, labels={0: "a.mp4", 1: "b.mp4"}
    )
    display.frames(0, 5)
    display.frames(1, 7)
    display.job_finished(failed=True)
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("jobs 0/2  5/20 frames") and lines[0].endswith("(25 %)  a.mp4")
    assert lines[-1].startswith("jobs 1/2 (1 failed)  12/20 frames") and lines[-1].endswith("b.mp4")
    assert "eta" in lines[-1]
    display.close()
    quiet = io.StringIO()
    silent = BatchProgress(ProgressLine("plain", quiet, quiet=True))
    silent.job_finished(failed=False)
    assert quiet.getvalue() == ""


def test_turntables_of_a_library_all_spin_at_the_same_speed(folder):
    # "walk" lasts 1.0 s and "run fast" 0.5 s: by clip, their turntables would spin at 1 and 2 turns/s
    jobs = load(
        folder,
        """
        [defaults]
        turn_seconds = 4
        fps = 10
        [[job]]
        model = "models/*.glb"
        anim = "*"
        out = "spins/{model}-{anim}.mp4"
    """,
    )
    assert len(jobs) == 4
    assert {j.render.camera.turn_seconds for j in jobs} == {4.0}
    assert all(j.render.camera.orbiting for j in jobs)
    assert {j.total for j in jobs} == {40}  # one turn, 4 s at 10 fps, whatever the clip


def test_ground_true_in_a_manifest_is_the_floor(folder):
    jobs = load(
        folder,
        """
        [defaults]
        ground = true
        [[job]]
        model = "models/a.glb"
        out = "a/"
        [[job]]
        model = "models/b.glb"
        out = "b/"
        ground = "shadow"
    """,
    )
    assert [j.render.image.ground for j in jobs] == ["floor", "shadow"]
