"""What a still imports: the encoders, decoders and cluster client of other paths are deferred to
where they are used (issue 24), so the command line's start-up does not pay for them."""

from __future__ import annotations

import json
import subprocess
import sys

DEFERRED = ("PIL", "OpenEXR", "dask", "distributed", "imageio", "imageio_ffmpeg", "moderngl")

CHILD = f"""
import json, sys
from skinrender.cli import parse_arguments
parse_arguments(["render", "model.glb", "--out", "x.png"])  # builds every command's parser
print(json.dumps(sorted(name for name in {DEFERRED!r} if name in sys.modules)))
"""


def test_the_command_line_parses_without_importing_encoders_decoders_or_gl():
    result = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout) == []
