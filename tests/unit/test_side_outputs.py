"""Side outputs (reports, metrics, pictures) replace only regular files, even with --overwrite.

Every CLI case runs in a subprocess with a timeout: a regression that opened the FIFO for writing
would block forever otherwise.
"""

from __future__ import annotations

import os
import re
import stat
import subprocess
import sys

import numpy as np
import pytest

from skinrender.atomic import TemporaryOutput, write_file, write_json
from skinrender.errors import OutputError, OutputExistsError
from skinrender.golden import write_png

REFUSED = "skinrender only replaces regular files, even with --overwrite"


def _skinrender(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "skinrender", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=cwd,
    )


def _fifo(path):
    os.mkfifo(path)
    return path


def _device(path):
    """A character device node like /dev/null (major 1, minor 3), or a skip where none can be made."""
    if os.geteuid() != 0:
        pytest.skip("making a device node needs root")
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    except PermissionError:
        pytest.skip("this container may not make device nodes")
    return path


def _assert_refused(result, path, what):
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    assert f"{path} is {what}; {REFUSED}" in lines[0]
    assert "give another path, or - for stdout" in lines[0]


def _pngs(folder):
    for name in ("a.png", "b.png"):
        write_png(folder / name, np.full((4, 4, 3), 9, np.uint8))
    return folder / "a.png", folder / "b.png"


@pytest.mark.parametrize("make", [_fifo, _device], ids=["fifo", "device"])
def test_render_report_onto_a_fifo_or_device_is_refused_even_with_overwrite(tmp_path, make):
    node = make(tmp_path / "report.json")
    before = os.lstat(node)
    result = _skinrender("--out", tmp_path / "frames/", "--report", node, "--overwrite", "--dry-run", cwd=tmp_path)
    what = "a FIFO (named pipe)" if make is _fifo else "a character device"
    _assert_refused(result, node, what)
    after = os.lstat(node)
    assert (after.st_ino, after.st_mode, after.st_rdev) == (before.st_ino, before.st_mode, before.st_rdev)
    assert sorted(os.listdir(tmp_path)) == ["report.json"]  # no temporary, no frames


@pytest.mark.parametrize("make", [_fifo, _device], ids=["fifo", "device"])
def test_diff_json_onto_a_fifo_or_device_is_refused_even_with_overwrite(tmp_path, make):
    a, b = _pngs(tmp_path)
    node = make(tmp_path / "metrics.json")
    result = _skinrender("diff", a, b, "--json", node, "--overwrite", cwd=tmp_path)
    _assert_refused(result, node, "a FIFO (named pipe)" if make is _fifo else "a character device")
    assert stat.S_ISFIFO(os.lstat(node).st_mode) or stat.S_ISCHR(os.lstat(node).st_mode)
    assert sorted(os.listdir(tmp_path)) == ["a.png", "b.png", "metrics.json"]


def test_diff_picture_onto_a_fifo_is_refused_without_the_stdout_hint(tmp_path):
    a, b = _pngs(tmp_path)
    node = _fifo(tmp_path / "diff.png")
    result = _skinrender("diff", a, b, "--out", node, "--overwrite", cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    assert f"{node} is a FIFO (named pipe); {REFUSED}; give another path" in result.stderr
    assert "stdout" not in result.stderr
    assert stat.S_ISFIFO(os.lstat(node).st_mode)


@pytest.mark.parametrize("make", [_fifo, _device], ids=["fifo", "device"])
def test_batch_report_onto_a_fifo_or_device_is_refused_even_with_overwrite(tmp_path, make):
    manifest = tmp_path / "batch.toml"
    manifest.write_text('[[job]]\nanim = "rumba"\nout = "out/"\nframes = 2\nwidth = 16\nheight = 16\n')
    node = make(tmp_path / "batch.json")
    result = _skinrender("batch", manifest, "--report", node, "--overwrite", "--list", cwd=tmp_path)
    _assert_refused(result, node, "a FIFO (named pipe)" if make is _fifo else "a character device")
    assert sorted(os.listdir(tmp_path)) == ["batch.json", "batch.toml"]


def test_a_symlink_to_a_fifo_or_a_folder_is_refused_and_left(tmp_path):
    fifo = _fifo(tmp_path / "pipe")
    (tmp_path / "folder").mkdir()
    for name, pointed, what in (("r1.json", fifo, "a FIFO (named pipe)"), ("r2.json", tmp_path / "folder", "a folder")):
        os.symlink(pointed, tmp_path / name)
        with pytest.raises(OutputExistsError, match=re.escape(f"{name} is a symlink to {what}; {REFUSED}")):
            write_json(tmp_path / name, {"a": 1}, existing="overwrite")
        assert os.readlink(tmp_path / name) == str(pointed)
    with pytest.raises(OutputExistsError, match=re.escape(f"folder is a folder; {REFUSED}")):
        write_json(tmp_path / "folder", {}, existing="overwrite")
    assert sorted(os.listdir(tmp_path)) == ["folder", "pipe", "r1.json", "r2.json"]


def test_overwrite_still_replaces_a_link_to_a_regular_file_or_a_dangling_link_by_the_link_itself(tmp_path):
    victim = tmp_path / "victim.json"
    victim.write_bytes(b"precious")
    os.symlink(victim, tmp_path / "report.json")
    os.symlink(tmp_path / "nowhere", tmp_path / "dangling.json")
    for name in ("report.json", "dangling.json"):
        assert write_file(tmp_path / name, b"new", existing="overwrite")
        assert not os.path.islink(tmp_path / name) and (tmp_path / name).read_bytes() == b"new"
    assert victim.read_bytes() == b"precious" and not (tmp_path / "nowhere").exists()


def test_a_fifo_put_in_place_while_writing_is_not_replaced_at_publication(tmp_path):
    out = TemporaryOutput(tmp_path / "report.json", existing="overwrite")
    out.file.write(b"{}")
    _fifo(tmp_path / "report.json")  # appears after the check before the work
    with pytest.raises(OutputError, match=r"report\.json: a FIFO \(named pipe\) is in the way .*nothing was replaced"):
        out.commit()
    assert stat.S_ISFIFO(os.lstat(tmp_path / "report.json").st_mode)
    assert os.listdir(tmp_path) == ["report.json"]  # the temporary is gone


def test_stdout_is_still_a_report(tmp_path):
    a, b = _pngs(tmp_path)
    result = _skinrender("diff", a, b, "--json", "-", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.lstrip().startswith("{")
