"""Cameras as matrices: auto framing of bounds, named views, turntables (lookAt and perspective: maths.transform).

Matrices are (4, 4) float64 in row-major mathematical layout (translation in ``[:3, 3]``). The
view looks down -Z of the camera; the vertical field of view is in degrees.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from skinrender.errors import InputError
from skinrender.job import CameraSpec
from skinrender.maths.transform import look_at, perspective
from skinrender.options import DEFAULT_ORBIT, MAX_COORDINATE, VIEWS

FIT_DIRECTIONS = 720  # a turntable's framing distance is fitted on at most this many of its views (and a full turn)


def orbit_angles(spec: CameraSpec) -> tuple[float, float]:
    """(azimuth, elevation) in degrees of the auto camera: the --view preset (or DEFAULT_ORBIT),
    with --azimuth and --elevation replacing its values where given."""
    azimuth, elevation = VIEWS[spec.view] if spec.view is not None else DEFAULT_ORBIT
    return (azimuth if spec.azimuth is None else spec.azimuth, elevation if spec.elevation is None else spec.elevation)


def turntable_turns(spec: CameraSpec, indices: np.ndarray, total: int, step: float) -> np.ndarray:
    """(F,) float64 turns the camera has made at frames ``indices`` (zeros without a turntable).

    With ``turn_seconds`` the speed is fixed: frame i is ``i * step / turn_seconds`` turns on,
    whatever the clip and the frame count; otherwise ``turns`` turns are spread over the
    ``total`` frames of the sequence.
    """
    indices = np.asarray(indices, dtype=np.float64)
    if not spec.orbiting:
        return np.zeros(len(indices))
    if spec.turn_seconds is not None:
        return indices * step / spec.turn_seconds
    return (1.0 if spec.turns is None else spec.turns) * indices / total


def turntable_front(spec: CameraSpec, indices: Sequence[int], total: int, step: float) -> int | None:
    """The frame of ``indices`` whose camera looks most nearly at the model's front (the first of
    equals), for a turntable of the auto camera; None for a camera that does not orbit, one at an
    explicit position (placed by the user, with no front), and no frames.

    Azimuth 0 is the front, whatever ``--front`` makes it (:func:`_orbit_directions`), so the
    auto camera's frames are ranked by their azimuth alone: ``orbit_angles`` plus the turns made
    (a turntable starts at its --view, by default 30 degrees round, not at the front).
    """
    frames = np.asarray(indices, dtype=np.int64)
    if spec.position is not None or not spec.orbiting or len(frames) == 0:
        return None
    azimuth, _ = orbit_angles(spec)
    degrees = azimuth + 360.0 * turntable_turns(spec, frames, total, step)
    away = np.round(np.abs((degrees + 180.0) % 360.0 - 180.0), 9)  # rounded: mirror-image frames tie exactly
    return int(frames[np.argmin(away)])


def marked_frame(
    spec: CameraSpec, indices: Sequence[int], total: int, step: float, time: float | None = None
) -> int | None:
    """The frame of ``indices`` that an output records as standing for it
    (:mod:`skinrender.output.front`): the one nearest ``time`` seconds into the render where given
    (``--thumbnail-time``; past the end, the last), else a turntable's :func:`turntable_front`
    (None for other cameras, and for no frames)."""
    if time is None:
        return turntable_front(spec, indices, total, step)
    frames = np.asarray(indices, dtype=np.int64)
    return int(frames[np.argmin(np.abs(frames - round(time / step)))]) if len(frames) else None


def facing_frame(spec: CameraSpec, indices: Sequence[int], total: int, step: float, time: float | None = None) -> int:
    """The frame of ``indices`` that stands for them on a thumbnail: :func:`marked_frame`, else the
    first frame (0 for no frames)."""
    marked = marked_frame(spec, indices, total, step, time)
    if marked is not None:
        return marked
    return int(indices[0]) if len(indices) else 0


@dataclass(frozen=True)
class Camera:
    """A placed camera: one projection, and a view for any frame (by the turns made at it).

    Placed once per render from the whole sequence's bounds, so views are computed per chunk of
    frames (nothing is held per frame) and every chunk of a farm render sees the same camera.
    """

    spec: CameraSpec
    target: np.ndarray  # (3,)
    up: np.ndarray  # (3,) unit
    front: np.ndarray | None  # (3,) where azimuth 0 looks from (None: +Z, or -Y for +Z up)
    distance: float  # auto camera: eye distance from the target; unused for an explicit position
    projection: np.ndarray  # (4, 4)

    def views(self, turns: np.ndarray) -> np.ndarray:
        """View matrices (F, 4, 4) of the frames at ``turns`` (F,) (turntable_turns)."""
        eyes, ups = self._eyes(np.asarray(turns, dtype=np.float64))
        return look_at(eyes, np.broadcast_to(self.target, eyes.shape), ups)

    def _eyes(self, turns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(F, 3) eyes and (F, 3) camera ups."""
        spec, turn = self.spec, 2.0 * math.pi * turns
        if spec.position is None:
            azimuth, elevation = orbit_angles(spec)
            directions, ups = _orbit_directions(azimuth, elevation, turn, self.up, self.front)
            return self.target + directions * self.distance, ups
        offset = np.asarray(spec.position, dtype=np.float64) - self.target
        eyes = self.target + _rotate_about(offset, self.up, turn)
        return eyes, np.broadcast_to(self.up, eyes.shape)


def place_camera(
    spec: CameraSpec,
    hull: np.ndarray,
    aspect: float,
    total: int,
    step: float = 1.0,
    depth_points: np.ndarray | None = None,
    front: np.ndarray | None = None,
) -> Camera:
    """The camera of a ``total``-frame sequence with frames ``step`` seconds apart.

    hull : (P, 3) world-space points whose convex hull holds the model over the whole render;
        the auto camera keeps all of them in view (the frustum is convex, so then the model is)
    depth_points : (Q, 3) more points to keep between the near and far planes without framing
        them (the floor's rim, with --ground)
    front : (3,) the model's front, where azimuth 0 looks from (default +Z; camera.facing)

    ``spec`` is as RenderJob.from_options checked it. The work is bounded whatever ``total``: a
    turntable's framing distance is fitted on every frame, or on FIT_DIRECTIONS of them and a full
    turn's directions once there are more, and its near and far planes bound every eye on the orbit.

    Raises
    ------
    InputError
        The posed model's bounds are not finite or too large to render (coordinates near 1e38
        overflow when posed), or the camera ends up at the model's centre.
    """
    hull = np.asarray(hull, dtype=np.float64)
    if not np.isfinite(hull).all() or np.abs(hull).max(initial=0.0) > MAX_COORDINATE:
        raise InputError(
            f"the posed model's bounds are not finite or beyond +-{MAX_COORDINATE:g} (vertex "
            "positions or transforms too large for float32 rendering); the file's geometry is unusable"
        )
    lo, hi = hull.min(axis=0), hull.max(axis=0)
    center, radius = (lo + hi) / 2.0, max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-6)
    up = np.asarray(spec.up if spec.up is not None else (0.0, 1.0, 0.0), dtype=np.float64)
    up = up / np.linalg.norm(up)
    target = np.asarray(spec.target, dtype=np.float64) if spec.target is not None else center
    distance = 0.0
    if spec.position is None:
        # one distance for every frame: a turntable orbits at constant range and never zooms
        fitted = np.zeros(1)
        if spec.orbiting:
            fitted = turntable_turns(spec, np.arange(0, total, -(-total // FIT_DIRECTIONS)), total, step)
            sparse = total > FIT_DIRECTIONS  # then the fitted frames may alias on a sequence of many turns
            if sparse and abs(float(turntable_turns(spec, np.array([total]), total, step)[0])) >= 1.0:
                fitted = np.concatenate([fitted, np.arange(FIT_DIRECTIONS) / FIT_DIRECTIONS])
        azimuth, elevation = orbit_angles(spec)
        directions, camera_ups = _orbit_directions(azimuth, elevation, 2.0 * math.pi * fitted, up, front)
        fits = _fit_distance(hull - target, directions, camera_ups, spec.fov, aspect, 1.0 + spec.margin)
        distance = float(fits.max())
    camera = Camera(spec, target, up, front, distance, np.eye(4))
    eye = camera._eyes(np.zeros(1))[0][0]
    points = center[None] if depth_points is None else np.concatenate([center[None], depth_points])
    nearest, furthest = _reach(eye, target, up, points, orbiting=spec.orbiting)
    near = max(float(nearest[0]) - radius, radius * 1e-3) * 0.9
    far = max(float(furthest[0]) + radius, float(furthest.max())) * 1.1
    projection = perspective(spec.fov, aspect, near, far)
    if not (np.isfinite(camera.views(np.zeros(1))).all() and np.isfinite(projection).all() and far > near > 0):
        raise InputError(
            f"the camera cannot frame the model (near {near:g}, far {far:g}); "
            "its bounds or the camera values are degenerate"
        )
    return replace(camera, projection=projection)


def _reach(
    eye: np.ndarray, target: np.ndarray, up: np.ndarray, points: np.ndarray, orbiting: bool
) -> tuple[np.ndarray, np.ndarray]:
    """The nearest and furthest distance (P,) from ``points`` to the eye, or, ``orbiting``, to
    any eye on its circle about the up axis through ``target`` (an exact bound whatever the
    number of frames: with d = target - p and o = eye - target, |d + R o|^2 ranges over
    |d|^2 + |o|^2 + 2 (d_up o_up -+ |d_side| |o_side|))."""
    d = target - points
    o = eye - target
    if not orbiting:
        reach = np.linalg.norm(d + o, axis=-1)
        return reach, reach
    d_up, o_up = d @ up, float(o @ up)
    d_side = np.linalg.norm(d - d_up[:, None] * up, axis=-1)
    o_side = float(np.linalg.norm(o - o_up * up))
    base = np.einsum("pi,pi->p", d, d) + float(o @ o) + 2.0 * d_up * o_up
    swing = 2.0 * d_side * o_side
    return np.sqrt(np.maximum(base - swing, 0.0)), np.sqrt(base + swing)


def _orbit_directions(
    azimuth: float, elevation: float, turn: np.ndarray, up: np.ndarray, front: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors from the target to the eye, and the camera's up for each: azimuth 0 is the
    model's front (+Z for +Y up unless ``front`` says otherwise), positive azimuth towards its
    left. The camera's up tilts back as the elevation rises, so a top view (90) has the model's
    front at the bottom of the image instead of an undefined roll."""
    if front is None or np.linalg.norm(np.cross(front, up)) < 1e-6:
        front = np.array([0.0, 0.0, 1.0]) if abs(up[2]) < 0.9 else np.array([0.0, -1.0, 0.0])
    front = _normalize(np.asarray(front, dtype=np.float64) - up * np.dot(front, up))
    side = np.cross(up, front)
    az = math.radians(azimuth) + turn
    el = math.radians(elevation)
    horizontal = np.cos(az)[:, None] * front + np.sin(az)[:, None] * side
    return math.cos(el) * horizontal + math.sin(el) * up, math.cos(el) * up - math.sin(el) * horizontal


def _fit_distance(points, directions, camera_ups, fov_deg, aspect, margin) -> np.ndarray:
    """The smallest eye distance (per direction) at which every point (relative to the target)
    is in view, the model filling at most 1/margin of the image in its tighter direction."""
    tan_v = math.tan(math.radians(fov_deg) / 2.0) / margin
    tan_h = tan_v * aspect
    back = directions  # camera +Z axis, pointing from the target to the eye
    right = _normalize(np.cross(camera_ups, back))
    cam_up = np.cross(back, right)
    x, y, z = (points @ axis.T for axis in (right, cam_up, back))  # (P, F)
    need = np.maximum(z + np.abs(x) / tan_h, z + np.abs(y) / tan_v)
    return need.max(axis=0)


def _rotate_about(v: np.ndarray, axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rodrigues rotation of one vector about a unit axis by each angle; returns (F, 3)."""
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    return v * c + np.cross(axis, v) * s + axis * np.dot(axis, v) * (1.0 - c)


def _normalize(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)
