"""RenderJob: every setting of one render, frozen. Built by the CLI (or the batch runner)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:
    from skinrender.gltf import Limits

Shade = Literal["lit", "unlit", "normals", "weights", "joints", "mask"]
Backend = Literal["auto", "egl", "osmesa"]
Skinning = Literal["gpu", "cpu"]
ExistingPolicy = Literal["refuse", "overwrite", "skip"]


@dataclass(frozen=True)
class CameraSpec:
    """``position`` None means the auto camera (frames the model's bounds over the whole render)."""

    position: tuple[float, float, float] | None = None
    target: tuple[float, float, float] | None = None
    up: tuple[float, float, float] | None = None  # None: the model's up axis (+Y)
    fov: float = 40.0  # vertical, degrees
    azimuth: float = 30.0  # degrees around up, 0 looks at the model's front (+Z side)
    elevation: float = 10.0  # degrees above the horizon
    turntable: bool = False
    turns: float = 1.0


@dataclass(frozen=True)
class TimeSpec:
    """How many frames, at which times. At most one of frames/duration/loops is set.

    Neither set: one loop of the longest clip in the timeline (at least one frame).
    """

    fps: float = 30.0
    start: float = 0.0
    frames: int | None = None
    duration: float | None = None
    loops: float | None = None
    frame_range: tuple[int, int] | None = None  # inclusive, a chunk of the full sequence


@dataclass(frozen=True)
class ImageSpec:
    width: int = 1280
    height: int = 720
    msaa: int = 4
    background: str = "#303030"  # as given: sRGB hex, "r,g,b[,a]" or "transparent"
    shade: Shade = "lit"
    ground: bool = False


@dataclass(frozen=True)
class OutputSpec:
    """``path`` is a directory, an image pattern (%04d, ####) or a video file."""

    path: str
    crf: int = 18
    preset: str = "medium"
    codec: str | None = None  # None: the container's default
    exr_float: bool = False
    exr_depth: bool = False
    pad: bool = False  # pad odd sizes for video instead of refusing
    existing: ExistingPolicy = "refuse"


@dataclass(frozen=True)
class RenderJob:
    model: str | None  # None: the embedded dancer
    timeline: str | None  # a spec ("a@0, b@3+0.5"), a .toml/.json path, or None: the first clip
    output: OutputSpec
    time: TimeSpec = field(default_factory=TimeSpec)
    image: ImageSpec = field(default_factory=ImageSpec)
    camera: CameraSpec = field(default_factory=CameraSpec)
    backend: Backend = "auto"
    device: int | None = None
    skinning: Skinning = "gpu"
    quiet: bool = False
    report: str | None = None
    limits: Limits | None = None  # resource limits for the model file (None: the defaults)
