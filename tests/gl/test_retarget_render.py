"""Michelle's SambaDance on Xbot (skipped without ../shared/models): retargeted, Xbot's silhouette
follows Michelle's own from one fixed camera; matched by name (Michelle's joints rest with other
local axes), it does not."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from skinrender.cli import main

MODELS = Path(__file__).resolve().parents[2].parent / "shared" / "models"
CAMERA = ["--camera", "0,1,5", "--target", "0,1,0", "--size", "128x128", "--shade", "mask", "--quiet"]

pytestmark = [
    pytest.mark.gl,
    pytest.mark.models,
    pytest.mark.skipif(
        not (MODELS / "Xbot.glb").is_file() or not (MODELS / "Michelle.glb").is_file(),
        reason=f"Xbot.glb and Michelle.glb not present at {MODELS}",
    ),
]


def silhouette(folder: Path, model: str, anim: str, t: float, *extra: str) -> np.ndarray:
    out = folder / f"{model}_{t}_{len(extra)}"
    argv = [str(MODELS / model), "--anim", anim, "--start", str(t), "--frames", "1", *CAMERA, *extra]
    assert main([*argv, "--out", f"{out}/"]) == 0
    return iio.imread(out / "frame_0000.png")[..., :3].max(axis=-1) > 127


def overlap(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


@pytest.mark.parametrize("t", [2.0, 6.0])
def test_xbot_dances_like_michelle(gl_ctx, tmp_path, t):
    dance = f"{MODELS / 'Michelle.glb'}:SambaDance"
    michelle = silhouette(tmp_path, "Michelle.glb", "SambaDance", t)
    retargeted = silhouette(tmp_path, "Xbot.glb", dance, t)  # auto: the rigs rest otherwise
    by_name = silhouette(tmp_path, "Xbot.glb", dance, t, "--retarget", "names")
    # Two bodies of other shapes (measured: 0.56 and 0.62 retargeted, 0.09 and 0.17 by name).
    assert overlap(retargeted, michelle) > 0.45
    assert overlap(by_name, michelle) < 0.3
