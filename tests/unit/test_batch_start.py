"""How batch workers start: forked where the parent has loaded no GL driver and runs no other
thread (a fork starts with the parent's modules, in milliseconds), spawned otherwise; both render
the same pictures."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from fixtures.builders import save, two_bone_strip

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="workers are forked on Linux only")


def python(code: str, *args: str) -> list[str]:
    """What a fresh interpreter running ``code`` prints, as words."""
    done = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return done.stdout.split()


def test_a_fresh_process_forks_its_workers():
    code = (
        "from skinrender.batch.local import start_method, gl_driver_loaded; print(start_method(), gl_driver_loaded())"
    )
    assert python(code) == ["fork", "False"]


def test_a_process_running_another_thread_spawns_its_workers():
    code = (
        "import threading\n"
        "from skinrender.batch.local import start_method\n"
        "hold = threading.Event()\n"
        "threading.Thread(target=hold.wait).start()\n"
        "print(start_method())\n"
        "hold.set()\n"
    )
    assert python(code) == ["spawn"]


@pytest.mark.gl
def test_a_process_that_made_a_gl_context_spawns_its_workers(gl_ctx):
    code = (
        "from skinrender.renderer.backends import create_context\n"
        "from skinrender.batch.local import start_method, gl_driver_loaded\n"
        "ctx = create_context()\n"
        "print(start_method(), gl_driver_loaded())\n"
    )
    assert python(code) == ["spawn", "True"]


@pytest.mark.gl
def test_forked_and_spawned_workers_render_the_same_pictures(gl_ctx, tmp_path):
    save(two_bone_strip(), tmp_path, "strip", "glb")
    for name in ("forked", "spawned"):
        (tmp_path / f"{name}.toml").write_text(
            f'[defaults]\nsize = "48x48"\n[[job]]\nmodel = "strip.glb"\nframes = 3\nout = "{name}/f_####.png"\n'
        )
    code = (
        "import sys, threading\n"
        "from skinrender.batch import run_batch\n"
        "from skinrender.batch.local import start_method\n"
        "first = start_method()\n"
        "forked = run_batch(sys.argv[1] + '/forked.toml', workers=2)\n"
        "hold = threading.Event()\n"
        "threading.Thread(target=hold.wait, daemon=True).start()\n"
        "second = start_method()\n"
        "spawned = run_batch(sys.argv[1] + '/spawned.toml', workers=2)\n"
        "hold.set()\n"
        "print(first, second, forked.exit_code, spawned.exit_code)\n"
    )
    assert python(code, str(tmp_path)) == ["fork", "spawn", "0", "0"]
    for frame in ("f_0000.png", "f_0001.png", "f_0002.png"):
        forked = np.asarray(Image.open(tmp_path / "forked" / frame))
        spawned = np.asarray(Image.open(tmp_path / "spawned" / frame))
        assert forked.std() > 0 and np.array_equal(forked, spawned), frame
