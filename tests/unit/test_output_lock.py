"""Concurrent writers of one output are refused with a clear message; stale locks are taken over."""

from __future__ import annotations

import json
import os
import re
import shutil
import socket

import numpy as np
import pytest

from skinrender.errors import OutputBusyError, OutputError
from skinrender.job import OutputSpec
from skinrender.output import open_writer, parse_target
from skinrender.output.lock import OutputLock, remove_stale_locks

DEAD_PID = 2**22 + 4321  # above Linux's largest pid_max: never a live process


def _writer(path, frames=(0, 9), existing="refuse"):
    target = parse_target(path)
    spec = OutputSpec(path=target.path, existing=existing)
    return open_writer(target, fps=30, width=4, height=2, alpha=True, spec=spec, frames=frames)


def test_a_second_writer_of_the_same_frames_is_refused_naming_the_first(tmp_path):
    with _writer(str(tmp_path / "%04d.png")) as first:
        with pytest.raises(OutputBusyError, match=rf"pid {os.getpid()} on .* is writing frames 0-9 of this output"):
            _writer(str(tmp_path / "####.png"), frames=(5, 20))  # another spelling of the same files
        first.write(0, np.zeros((2, 4, 4), np.uint8))
    assert os.listdir(tmp_path) == ["0000.png"]  # the lock is gone after close


def test_disjoint_frame_ranges_of_one_sequence_may_be_written_at_once(tmp_path):
    with _writer(str(tmp_path / "%04d.png"), frames=(0, 4)), _writer(str(tmp_path / "%04d.png"), frames=(5, 9)):
        pass
    with _writer(str(tmp_path / "%04d.png"), frames=(0, 4)), pytest.raises(OutputBusyError):
        OutputLock(parse_target(str(tmp_path / "%04d.png")), None)  # the whole sequence overlaps every range


def test_two_videos_into_one_file_are_refused(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    with _writer(str(tmp_path / "clip.mp4")) as first:
        with pytest.raises(OutputBusyError):
            _writer(str(tmp_path / "clip.mp4"))
        first.write(0, np.zeros((2, 4, 4), np.uint8))
    assert os.listdir(tmp_path) == ["clip.mp4"]


def test_a_dead_processes_lock_is_stale_and_taken_over(tmp_path):
    target = parse_target(str(tmp_path / "%04d.png"))
    lock = OutputLock(target, (0, 9))
    identity = {"pid": DEAD_PID, "host": socket.gethostname(), "output": target.path, "frames": [0, 9]}
    lock.release()
    with open(lock.path, "w") as file:  # what a SIGKILLed run leaves behind
        json.dump(identity, file)
    with _writer(str(tmp_path / "%04d.png")) as writer:
        writer.write(3, np.zeros((2, 4, 4), np.uint8))
    assert os.listdir(tmp_path) == ["0003.png"]


def test_a_lock_from_another_host_is_not_guessed_stale(tmp_path):
    target = parse_target(str(tmp_path / "%04d.png"))
    lock = OutputLock(target, None)
    lock.release()
    with open(lock.path, "w") as file:
        json.dump({"pid": DEAD_PID, "host": "render-node-7", "frames": None}, file)
    with pytest.raises(OutputBusyError, match="render-node-7.*remove .*lock if that process is gone"):
        _writer(str(tmp_path / "%04d.png"))


def test_a_failed_writer_leaves_no_empty_folders_but_keeps_folders_that_were_there(tmp_path):
    (tmp_path / "kept").mkdir()
    with pytest.raises(RuntimeError), _writer(str(tmp_path / "kept" / "new" / "deeper" / "%04d.png")):
        raise RuntimeError("the renderer failed before the first frame")
    assert os.listdir(tmp_path) == ["kept"] and os.listdir(tmp_path / "kept") == []


def test_a_video_whose_folder_is_removed_fails_at_the_next_frame(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    folder = tmp_path / "videos"
    writer = _writer(str(folder / "clip.mp4"))
    with pytest.raises(OutputError, match="was removed during the render \\(after 1 frames\\)"), writer:
        writer.write(0, np.zeros((2, 4, 4), np.uint8))
        shutil.rmtree(folder)
        writer.write(1, np.zeros((2, 4, 4), np.uint8))
    assert not folder.exists()


def test_stale_locks_are_cleaned_up_and_live_ones_kept(tmp_path):
    live = OutputLock(parse_target(str(tmp_path / "live.mp4")))
    dead = OutputLock(parse_target(str(tmp_path / "dead.mp4")))
    dead.release()
    with open(dead.path, "w") as file:
        json.dump({"pid": DEAD_PID, "host": socket.gethostname()}, file)
    assert remove_stale_locks(str(tmp_path)) == [os.path.basename(dead.path)]
    assert os.listdir(tmp_path) == [os.path.basename(live.path)]
    live.release()
    assert os.listdir(tmp_path) == []


def test_a_second_process_is_refused_naming_the_first(tmp_path):
    import subprocess
    import sys

    script = (
        "import sys, time\n"
        "from skinrender.output import parse_target\n"
        "from skinrender.output.lock import OutputLock\n"
        f"lock = OutputLock(parse_target({str(tmp_path / 'clip.mp4')!r}))\n"
        "print('locked', flush=True)\n"
        "sys.stdin.read()\n"  # hold it until told to go
    )
    holder = subprocess.Popen([sys.executable, "-c", script], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(OutputBusyError, match=rf"another skinrender process \(pid {holder.pid} on "):
            OutputLock(parse_target(str(tmp_path / "clip.mp4")))
    finally:
        holder.stdin.close()
        holder.wait(timeout=30)
        holder.stdout.close()
    # It exited without releasing (as a killed run would): its lock is stale now and taken over.
    OutputLock(parse_target(str(tmp_path / "clip.mp4"))).release()
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("limit", [0, 20], ids=["nothing-fits", "a-short-write"])
def test_a_file_size_limit_while_locking_leaves_no_lock_and_one_line(tmp_path, limit):
    import resource
    import signal
    import subprocess
    import sys

    def limited():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # as CPython itself sets it: EFBIG instead of a kill
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    out = tmp_path / "frames"
    result = subprocess.run(
        [sys.executable, "-m", "skinrender", "--out", f"{out}/", "--frames", "1", "--size", "16x16", "--quiet"],
        capture_output=True,
        text=True,
        timeout=120,
        preexec_fn=limited,
        env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"},
    )
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    lock = re.escape(f"{out}/") + r"\.skinrender-[0-9a-f]{16}\.0-0\.lock"
    assert re.fullmatch(
        rf".*cannot lock {re.escape(str(out))}/frame_%04d\.png: cannot write {lock}: File too large", lines[0]
    )
    assert not out.exists()  # no lock, no temporary, and the folder this run made is removed again


def test_a_failed_lock_write_is_an_output_error_and_leaves_nothing(tmp_path, monkeypatch):
    import errno

    real_write = os.write

    def full(fd, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "write", full)
    with pytest.raises(OutputError, match=r"cannot lock .*clip\.mp4: no space left writing .*\.lock$"):
        OutputLock(parse_target(str(tmp_path / "clip.mp4")))
    monkeypatch.setattr(os, "write", real_write)
    assert os.listdir(tmp_path) == []
    OutputLock(parse_target(str(tmp_path / "clip.mp4"))).release()  # nothing blocks the next run


@pytest.mark.parametrize("content", [b"", b'{"pid": ', b"not json at all"], ids=["empty", "cut", "garbage"])
def test_a_lock_file_that_holds_no_lock_is_taken_over_not_reported_as_pid_unknown(tmp_path, content):
    target = parse_target(str(tmp_path / "clip.mp4"))
    path = OutputLock(target).path
    os.unlink(path)
    with open(path, "wb") as file:  # what a run that died while creating it in place leaves
        file.write(content)
    old = os.stat(path).st_mtime - 2.0  # an empty one is older than the moment a writer needs
    os.utime(path, (old, old))
    lock = OutputLock(target)
    with open(lock.path) as file:
        assert json.load(file)["pid"] == os.getpid()
    lock.release()
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("kind", ["folder", "fifo", "symlink"])
def test_something_else_at_the_locks_name_is_named_and_never_removed(tmp_path, kind):
    target = parse_target(str(tmp_path / "clip.mp4"))
    path = OutputLock(target).path
    os.unlink(path)
    {"folder": os.mkdir, "fifo": os.mkfifo, "symlink": lambda p: os.symlink(tmp_path / "elsewhere", p)}[kind](path)
    what = {"folder": "is a folder", "fifo": "is not a regular file", "symlink": "is a symlink"}[kind]
    with pytest.raises(OutputBusyError) as info:
        OutputLock(target)
    assert str(info.value) == (
        f"{target.path}: {path} is in the way of this output's lock: it {what}; remove it, or write the output elsewhere"
    )
    assert "pid ?" not in str(info.value) and os.path.lexists(path)


def test_an_empty_lock_just_created_is_given_a_moment_then_taken_over(tmp_path):
    import time

    target = parse_target(str(tmp_path / "clip.mp4"))
    path = OutputLock(target).path
    os.unlink(path)
    open(path, "wb").close()  # as a writer on a filesystem without hard links makes it, before its content
    started = time.monotonic()
    OutputLock(target).release()
    assert 0.5 < time.monotonic() - started < 5.0  # waited for the content that never came, once
    assert os.listdir(tmp_path) == []
