"""RenderJob: every setting of one render, frozen. Built from options by :meth:`RenderJob.from_options`.

Defaults come from the option table (:mod:`skinrender.options`), the one place they are written.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any, Literal

from skinrender.errors import OptionError
from skinrender.limits import Limits
from skinrender.options import OPTIONS, Backend, RootMotion, Shade, option, parse_options

GroundMode = Literal["floor", "shadow"]
ExistingPolicy = Literal["refuse", "overwrite", "skip"]


def _default(name: str, part: int | None = None) -> Any:
    value = option(name).default_value
    return value if part is None else value[part]


@dataclass(frozen=True)
class CameraSpec:
    """``position`` None means the auto camera (frames the model's bounds over the whole render).

    The auto camera's direction: ``view`` (a preset, see options.VIEWS; None: DEFAULT_ORBIT)
    gives azimuth and elevation, which ``azimuth`` and ``elevation`` replace when set. Azimuth 0
    looks at the model's ``front`` ("auto": camera.facing estimates it).
    """

    position: tuple[float, float, float] | None = None
    target: tuple[float, float, float] | None = None
    up: tuple[float, float, float] | None = None  # None: the model's up axis (+Y)
    fov: float = _default("fov")  # vertical, degrees
    view: str | None = None
    front: str = _default("front")  # "auto", "+z", "-z", "+x" or "-x"
    azimuth: float | None = None  # degrees around up from the front, towards the model's left
    elevation: float | None = None  # degrees above the horizon
    margin: float = _default("margin")  # free space around the framed model, a fraction of its image size
    turntable: bool = False
    turn_seconds: float | None = None  # seconds per turn (implies turntable); None: the turns span the sequence
    turns: float | None = None  # None: 1

    @property
    def orbiting(self) -> bool:
        """The camera turns around the model (--turntable or --turn-seconds)."""
        return self.turntable or self.turn_seconds is not None


@dataclass(frozen=True)
class TimeSpec:
    """How many frames, at which times. At most one of frames/duration/loops is set.

    Neither set: one loop of the longest clip in the timeline (at least one frame).
    """

    fps: float | Fraction = _default("fps")  # a Fraction when given as a ratio (24000/1001)
    start: float = _default("start")
    frames: int | None = None
    duration: float | None = None
    loops: float | None = None
    # the frames to render, a part of the full sequence: inclusive spans, None = to the last frame
    frame_range: tuple[tuple[int, int | None], ...] | None = None


@dataclass(frozen=True)
class ImageSpec:
    width: int = _default("size", 0)
    height: int = _default("size", 1)
    msaa: int = _default("msaa")
    background: str = _default("background")  # as given: sRGB hex, "r,g,b[,a]" or "transparent"
    shade: Shade = _default("shade")
    ground: GroundMode | None = None  # None: no ground
    joint: str | None = None  # weights view: this joint's weight as a heat map
    bones: bool = False  # the skeleton drawn over the image
    anisotropy: int | None = None  # None: the driver's most, up to 16, on a GPU; 1 on software GL


@dataclass(frozen=True)
class OutputSpec:
    """``path`` is a directory, an image pattern (%04d, ####) or a video file."""

    path: str = _default("out")
    crf: int = _default("crf")
    preset: str | None = None  # None: the encoder's own (medium for x264 and x265)
    codec: str | None = None  # None: the container's default
    exr_float: bool = False
    exr_depth: bool = False
    pad: bool = False  # pad odd sizes for video instead of refusing
    first_number: int = _default("first_number")  # the number of frame 0 on disk (image sequences)
    existing: ExistingPolicy = "refuse"  # neither --overwrite nor --skip-existing
    thumbnail_time: float | None = None  # the review's frame, seconds into the render (None: review.batch picks)


@dataclass(frozen=True)
class LightingSpec:
    """The lit view's light and film look (the renderer's Lighting and FilmLook); other views ignore it.

    ``environment`` None is the built-in studio; ``tonemap`` None is the output's default curve
    (neutral for PNG and video, none for EXR).
    """

    lights: tuple[str, ...] = _default("lights")  # of options.LIGHT_SOURCES; () for none
    environment: str | None = None  # an equirectangular .hdr or .exr
    rotation: float = _default("environment_rotation")  # degrees about +Y
    intensity: float = _default("environment_intensity")
    exposure: float = _default("exposure")  # stops
    tonemap: str | None = None


_SPECS = {"camera": CameraSpec, "time": TimeSpec, "image": ImageSpec, "output": OutputSpec, "lighting": LightingSpec}


@dataclass(frozen=True)
class RenderJob:
    model: str | None  # None: the embedded dancer
    timeline: str | None  # a spec ("a@0, b@3+0.5"), a .toml/.json path, or None: the first clip
    root_motion: RootMotion | None = None  # None: the timeline file's root_motion, else "keep"
    root_joint: str | None = None  # None: the timeline file's root_joint, else the body's joint
    retarget: str | None = None  # auto (None), names, or a .toml role map: how clips of other rigs play
    source_up: str | None = None  # the up axis of retargeted clips' rigs (None: +y for glTF, found for BVH)
    output: OutputSpec = field(default_factory=OutputSpec)
    time: TimeSpec = field(default_factory=TimeSpec)
    image: ImageSpec = field(default_factory=ImageSpec)
    camera: CameraSpec = field(default_factory=CameraSpec)
    lighting: LightingSpec = field(default_factory=LightingSpec)
    backend: Backend = _default("backend")
    device: int | None = None
    limits: Limits = field(default_factory=Limits)  # resource limits for the model file

    @classmethod
    def from_options(cls, options: Mapping[str, Any]) -> RenderJob:
        """The job for ``options`` (row names of :data:`skinrender.options.OPTIONS` -> values).

        Every value is checked here, once, whatever the front end; options not given keep their
        defaults. Raises OptionError naming the option.
        """
        values = parse_options(options)
        top: dict[str, Any] = {"model": None, "timeline": None}
        nested: dict[str, dict[str, Any]] = {spec: {} for spec in _SPECS}
        for row in OPTIONS:
            if row.name not in values or values[row.name] is None:
                continue
            value = values[row.name]
            targets = row.field if isinstance(row.field, tuple) else (row.field,)
            parts = value if isinstance(row.field, tuple) else (value,)
            for target, part in zip(targets, parts):
                spec, _, name = target.rpartition(".")
                (nested[spec] if spec else top)[name] = part
        job = cls(**top, **{spec: _SPECS[spec](**kw) for spec, kw in nested.items()})
        _check_camera(job.camera)
        _check_frame_size(job.image, job.limits)
        return job


def _check_frame_size(image: ImageSpec, limits: Limits) -> None:
    """A frame within the render-target budget, checked before any GL memory is asked for."""
    samples = image.width * image.height * max(image.msaa, 1)
    if samples > limits.max_frame_samples:
        raise OptionError(
            f"with msaa {image.msaa} that is {samples:,} samples, more than the limit "
            f"max_frame_samples={limits.max_frame_samples:,}; lower the size or msaa, or raise the limit with "
            "{limit} max_frame_samples=N",
            option="size",
            value=f"{image.width}x{image.height}",
            names=("limit",),
        )


def _check_camera(camera: CameraSpec) -> None:
    """What no single option can check: an explicit camera needs a direction to look in."""
    if camera.position is None or camera.target is None:
        return
    offset = [p - t for p, t in zip(camera.position, camera.target)]
    scale = max(1.0, *(abs(v) for v in (*camera.position, *camera.target)))
    if max(abs(d) for d in offset) <= 1e-9 * scale:
        raise OptionError(
            "is at the {target}: the camera needs a direction to look in; move it away from the target",
            option="camera",
            value=",".join(f"{v:g}" for v in camera.position),
            names=("target",),
        )
