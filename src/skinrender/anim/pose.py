"""LocalPose: local transforms of every node at many frames, as arrays (structure of arrays)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LocalPose:
    """Local node transforms at F frames.

    translation : (F, N, 3) float64
    rotation : (F, N, 4) float64, unit quaternions (x, y, z, w)
    scale : (F, N, 3) float64
    weights : (F, W) float64, the flat morph-weight vector (see Nodes.weight_offset)
    animated : (N,) bool, some clip in this pose drives the node's TRS; nodes with a rest
        `matrix` that are not animated keep that matrix in local_to_model
    """

    translation: np.ndarray
    rotation: np.ndarray
    scale: np.ndarray
    weights: np.ndarray
    animated: np.ndarray

    @property
    def frame_count(self) -> int:
        return int(self.translation.shape[0])
