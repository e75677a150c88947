"""A batch supervises its work: stuck jobs time out, worker counts are bounded, a bad Dask
address fails within its connect timeout (issue 20). The end-to-end batches with GL workers are in
tests/gl/test_batch_supervised.py."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

from fixtures.builders import morph_target, save, two_bone_strip
from fixtures.executors import Scripted
from skinrender.batch.run import WORKER_START_SECONDS, BatchProgress, JobOutcome, _execute, cores, local_workers
from skinrender.batch.work import (
    TIMEOUT_BASE_SECONDS,
    TIMEOUT_SECONDS_PER_FRAME,
    JoinTask,
    TaskResult,
    time_allowed,
)
from skinrender.cli import _parsers

TINY = '[defaults]\nsize = "64x64"\nmsaa = 0\nfps = 10\nframes = 2\n'


def cli(args: list[str], cwd: Path, timeout: float, **env: str) -> tuple[int, str, float]:
    """Run ``skinrender ARGS`` in its own process group; (exit code, stderr, seconds). A run past
    ``timeout`` is killed with its whole group and fails the test instead of hanging it."""
    started = time.monotonic()
    process = subprocess.Popen(
        [sys.executable, "-m", "skinrender", *args],
        cwd=cwd,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, **env},
        start_new_session=True,
    )
    try:
        _, err = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.communicate()
        pytest.fail(f"skinrender {' '.join(args)} still running after {timeout} s")
    return process.returncode, err, time.monotonic() - started


def running(pid: int) -> bool:
    """Whether ``pid`` is a live process (a zombie waiting for its parent counts as ended)."""
    try:
        with open(f"/proc/{pid}/stat") as file:
            return file.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


# --- job timeouts -------------------------------------------------------------------------------


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="finds a worker's helpers in /proc")
def test_a_worker_that_ignores_sigterm_is_killed_with_the_helpers_it_started(tmp_path):
    import multiprocessing

    from skinrender.batch.local import STUCK_GRACE_SECONDS, stop_workers

    pid_file = tmp_path / "helper.pid"
    # The worker becomes a shell that ignores SIGTERM (as a worker stuck in a driver call does) and
    # starts a helper in a session of its own (as the video writer starts ffmpeg).
    script = f"trap '' TERM; setsid sleep 300 & echo $! > {pid_file}; while :; do sleep 1; done"
    worker = multiprocessing.get_context("spawn").Process(target=os.execv, args=("/bin/sh", ["sh", "-c", script]))
    worker.start()
    deadline = time.monotonic() + 30
    while not (pid_file.exists() and pid_file.read_text().strip()) and time.monotonic() < deadline:
        time.sleep(0.05)
    helper = int(pid_file.read_text())
    try:
        started = time.monotonic()
        stop_workers([worker])
        stopped = time.monotonic() - started
        assert worker.exitcode == -signal.SIGKILL and not running(helper)
        assert stopped < 2 * STUCK_GRACE_SECONDS + 1
    finally:
        for pid in (worker.pid, helper):
            if pid is not None and running(pid):
                os.kill(pid, signal.SIGKILL)


def test_a_timed_out_job_is_not_retried(tmp_path):
    from skinrender.batch.chunks import plan_work
    from skinrender.batch.manifest import load_manifest

    save(two_bone_strip(), tmp_path, "strip")
    (tmp_path / "batch.toml").write_text(TINY + '[[job]]\nmodel = "strip.glb"\nout = "a/"\n')
    tasks, joins, _ = plan_work(load_manifest(str(tmp_path / "batch.toml")), chunk=None, existing=None)
    executor = Scripted({(0, 1): TaskResult(0, seconds=3.0, error="timed out after 3 s", failure="timeout")})
    outcomes = [JobOutcome()]
    _execute(executor, tasks, joins, 5, outcomes, BatchProgress())
    assert [(i.key, i.attempt) for i in executor.submitted] == [(0, 1)]
    assert (outcomes[0].error, outcomes[0].retried_after) == ("timed out after 3 s", [])


def test_the_default_time_allowed_grows_with_the_frames():
    join = JoinTask(key=0, job=0, render=None, frames_pattern="f/%06d.png", first=10, last=109)  # type: ignore[arg-type]
    assert time_allowed(join, None) == 600 + 30 * 100
    assert time_allowed(join, 7.5) == 7.5
    (help_text,) = [a.help for a in _parsers()[1]["batch"]._actions if "--job-timeout" in a.option_strings]
    assert f"(default: {TIMEOUT_BASE_SECONDS:g} s plus {TIMEOUT_SECONDS_PER_FRAME:g} s per frame)" in help_text


def test_the_dask_runner_fails_a_job_past_its_time_and_the_rest_of_its_task(monkeypatch):
    pytest.importorskip("distributed")
    from distributed import LocalCluster

    from skinrender.batch.dask_runner import DaskExecutor
    from skinrender.batch.session import WorkerSession

    ran = []

    def execute(self, item, progress=None):
        ran.append(item.key)
        if item.key == 0:
            time.sleep(4)  # stuck, as far as a 1 s timeout is concerned
        return TaskResult(item.key, frames=2)

    monkeypatch.setattr(WorkerSession, "execute", execute)
    items = [JoinTask(key=k, job=k, render=None, frames_pattern="", first=0, last=1) for k in range(3)]  # type: ignore[arg-type]
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=":0") as cluster:
        with DaskExecutor(cluster.scheduler_address, job_timeout=1.0) as executor:
            executor.submit(items[:2])
            executor.submit(items[2:])
            started = time.monotonic()
            results = {r.key: r for r in (executor.next_event() for _ in range(3))}
            waited = time.monotonic() - started
            time.sleep(max(0.0, started + 5 - time.monotonic()))  # the stuck item returns: would its task go on?
    assert waited < 3.5  # reported at its timeout, not when the stuck item returned
    assert results[0].failure == "timeout" and "timed out after 1 s on the Dask cluster" in results[0].error
    assert results[1].failure == "timeout" and results[1].error.startswith("not run")
    assert (results[2].error, results[2].frames) == (None, 2)
    assert sorted(ran) == [0, 2]  # the stuck task ran nothing after its stuck item


# --- worker counts ------------------------------------------------------------------------------


def test_workers_are_capped_at_the_cores_and_the_groups_of_work(tmp_path):
    from skinrender.batch.chunks import plan_work
    from skinrender.batch.manifest import load_manifest

    save(two_bone_strip(), tmp_path, "strip")
    save(morph_target(), tmp_path, "quad")
    # 2 x 100 frames of 512x512: seconds of work, worth a worker per core
    (tmp_path / "batch.toml").write_text(
        '[defaults]\nsize = "512x512"\nframes = 100\n[[job]]\nmodel = "strip.glb"\nout = "a/"\n'
        '[[job]]\nmodel = "quad.glb"\nout = "b/"\n'
    )
    tasks, _, _ = plan_work(load_manifest(str(tmp_path / "batch.toml")), chunk=None, existing=None)
    machine = len(os.sched_getaffinity(0))
    assert cores() == machine
    expected = min(machine, 2)  # two models: two groups
    start = WORKER_START_SECONDS["spawn"]
    assert local_workers(1000, tasks, start) == (
        expected,
        f"--workers 1000 lowered to {expected} ({machine} core{'s' * (machine != 1)}, 2 job groups)",
    )
    assert local_workers(None, tasks, start) == (expected, None)  # the default says nothing
    assert local_workers(1, tasks, start) == (1, None)


def test_a_batch_smaller_than_a_workers_start_up_gets_one_worker(tmp_path, monkeypatch):
    from skinrender.batch import run
    from skinrender.batch.chunks import plan_work
    from skinrender.batch.manifest import load_manifest

    monkeypatch.setattr(run, "cores", lambda: 4)
    for name in "abc":
        save(two_bone_strip(), tmp_path, name)
    (tmp_path / "batch.toml").write_text(TINY + '[[job]]\nmodel = "*.glb"\nout = "{model}/"\n')
    tasks, _, _ = plan_work(load_manifest(str(tmp_path / "batch.toml")), chunk=None, existing=None)
    # 3 jobs of 2 frames of 64x64: about 0.3 s of work, less than one spawned worker's start-up
    work = len(tasks) * run.JOB_SECONDS + 3 * 2 * 64 * 64 * run.PIXEL_SECONDS
    spawned, forked = run.WORKER_START_SECONDS["spawn"], run.WORKER_START_SECONDS["fork"]
    assert run.work_seconds(tasks) == pytest.approx(work)
    assert forked * 2 <= work < spawned
    assert local_workers(None, tasks, spawned) == (1, None)
    count, warning = local_workers(3, tasks, spawned)
    assert count == 1
    assert warning == (
        f"--workers 3 lowered to 1 (4 cores, 3 job groups, about {work:.1f} s of work for "
        f"{spawned:g} s of start-up per worker)"
    )
    # Twice a start-up's work is worth a second worker, no more: so is this work forked workers.
    assert local_workers(None, tasks, forked) == (2, None)
    monkeypatch.setattr(run, "PIXEL_SECONDS", (2.5 * spawned - 0.3) / (3 * 2 * 64 * 64))
    assert local_workers(None, tasks, spawned) == (2, None)


# --- the Dask connection ------------------------------------------------------------------------


@contextmanager
def server(answer: bytes | None):
    """A TCP server on 127.0.0.1 that accepts and then says nothing (``answer`` None) or sends
    ``answer`` and then garbage for as long as the peer reads; yields its port."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(8)
    listener.settimeout(0.2)
    stop = threading.Event()
    held: list[socket.socket] = []

    def talk(conn: socket.socket) -> None:
        try:
            conn.sendall(answer or b"")
            while answer is not None and not stop.is_set():
                conn.sendall(b"<html><body>" * 1000)
        except OSError:
            pass  # the client gave up

    def serve() -> None:
        while not stop.is_set():
            try:
                conn, _ = listener.accept()
            except TimeoutError:
                continue
            held.append(conn)
            conn.settimeout(5)
            threading.Thread(target=talk, args=(conn,), daemon=True).start()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield listener.getsockname()[1]
    finally:
        stop.set()
        thread.join(5)
        for conn in held:
            conn.close()
        listener.close()


@pytest.mark.parametrize(
    "answer, reason",
    [(None, "sent nothing"), (b"HTTP/1.1 200 OK\r\nContent-Type: text/html\r\n\r\n", "not as a Dask scheduler does")],
    ids=["silent", "http"],
)
def test_a_scheduler_address_that_is_not_a_scheduler_fails_within_the_connect_timeout(tmp_path, answer, reason):
    pytest.importorskip("distributed")
    save(two_bone_strip(), tmp_path, "strip")
    (tmp_path / "batch.toml").write_text(TINY + '[[job]]\nmodel = "strip.glb"\nout = "a/"\n')
    with server(answer) as port:
        address = f"tcp://127.0.0.1:{port}"
        code, err, seconds = cli(
            ["batch", "batch.toml", "--scheduler", address],
            tmp_path,
            timeout=30,
            DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT="2s",
        )
    assert code == 2
    (line,) = err.splitlines()  # one line, no traceback
    assert line.startswith(f"error: cannot connect to the Dask scheduler at {address} within 2 s: ")
    assert reason in line
    assert seconds < 2 + 8  # the timeout, the slack, and starting Python with dask
    assert not (tmp_path / "a").exists()


def test_a_refused_connection_is_retried_until_the_connect_timeout_then_named(tmp_path):
    pytest.importorskip("distributed")
    save(two_bone_strip(), tmp_path, "strip")
    (tmp_path / "batch.toml").write_text(TINY + '[[job]]\nmodel = "strip.glb"\nout = "a/"\n')
    closed = socket.socket()
    closed.bind(("127.0.0.1", 0))
    port = closed.getsockname()[1]
    closed.close()  # nothing listens there now
    address = f"tcp://127.0.0.1:{port}"
    code, err, seconds = cli(
        ["batch", "batch.toml", "--scheduler", address],
        tmp_path,
        timeout=30,
        DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT="2s",
    )
    assert code == 2
    assert err.splitlines() == [
        f"error: cannot connect to the Dask scheduler at {address} within 2 s: connection refused (is the scheduler running?)"
    ]
    assert 1.5 < seconds < 2 + 8  # a scheduler that is starting gets the whole timeout


@pytest.mark.parametrize("seconds", [0, -1, float("nan")])
def test_a_job_timeout_must_be_a_positive_number_of_seconds(tmp_path, seconds):
    from skinrender.batch import run_batch
    from skinrender.errors import OptionError

    (tmp_path / "batch.toml").write_text(TINY + '[[job]]\nout = "a/"\n')
    with pytest.raises(OptionError, match="--job-timeout .*: must be more than 0 seconds"):
        run_batch(str(tmp_path / "batch.toml"), job_timeout=seconds)
    assert not (tmp_path / "a").exists()
