"""`skinrender walk.bvh --out x/`: a BVH file renders as a lit figure standing upright (DESIGN 4c)."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

from fixtures.bvh_files import ZUP_FIGURE, write_bvh
from skinrender.cli import main

pytestmark = pytest.mark.gl


def test_a_bvh_file_renders_as_an_upright_lit_figure(gl_ctx, tmp_path):
    path = write_bvh(tmp_path, "walk.bvh", ZUP_FIGURE)  # Z-up in the file
    out = tmp_path / "frames"
    assert main([str(path), "--out", f"{out}/", "--size", "96x96", "--msaa", "0", "--frames", "1", "--quiet"]) == 0
    image = iio.imread(out / "frame_0000.png", plugin="pillow")[..., :3].astype(np.int64)
    figure = np.abs(image - image[0, 0]).sum(axis=2) > 30  # what differs from the background's corner
    rows, cols = np.flatnonzero(figure.any(axis=1)), np.flatnonzero(figure.any(axis=0))
    assert figure.sum() > 200
    height, width = rows[-1] - rows[0] + 1, cols[-1] - cols[0] + 1
    assert height > 2 * width, (height, width)  # standing, not lying along the camera's axis
    shades = image[figure].sum(axis=1)
    assert np.ptp(shades) > 60  # lit: the capsules are shaded, not one flat colour


def test_a_bvh_file_renders_on_the_ground(gl_ctx, tmp_path):
    path = write_bvh(tmp_path, "walk.bvh", ZUP_FIGURE)
    out = tmp_path / "walk.png"
    argv = [str(path), "--out", str(out), "--size", "64x64", "--msaa", "0", "--frames", "1", "--ground", "--quiet"]
    assert main(argv) == 0
    assert iio.imread(out, plugin="pillow").shape[:2] == (64, 64)
