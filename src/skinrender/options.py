"""Every render setting, once: one declarative row per option (the bottom floor; no argparse, no I/O).

The command line, batch manifests and the Python API all read this table. A row names the
setting (``frame_range``: the manifest key and keyword; ``--frame-range`` on the command line),
the :class:`~skinrender.job.RenderJob` field it sets, how a value is parsed and checked, its
default, choices, help and help group, and the rows it excludes. Values may be given as text (the
command line, and strings in manifests) or as native values (TOML numbers and booleans, Python
keywords): each parser takes both, so ``msaa=4``, ``msaa = "4"`` and ``--msaa 4`` are the same.

A bad value raises :class:`~skinrender.errors.OptionError` carrying the option's name, which each
front end spells in its own words.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, fields
from fractions import Fraction
from typing import Any, Literal, get_args

from skinrender.colour import parse_colour
from skinrender.errors import OptionError
from skinrender.limits import MAX_LIMIT, Limits

__all__ = ["GROUPS", "OPTIONS", "Option", "canonical", "merge_options", "option", "parse_options", "rows", "spans_text"]

# Each choice list is written once, as a type; the tuple of its values is derived from it.
Shade = Literal["lit", "unlit", "normals", "weights", "joints", "mask"]
SHADE_MODES: tuple[Shade, ...] = get_args(Shade)
Backend = Literal["auto", "egl", "osmesa"]
BACKENDS: tuple[Backend, ...] = get_args(Backend)
RootMotion = Literal["keep", "in-place"]
ROOT_MOTIONS: tuple[RootMotion, ...] = get_args(RootMotion)
RETARGET_MODES = ("auto", "names")  # or the path of a .toml role map
SOURCE_UPS = ("+x", "-x", "+y", "-y", "+z", "-z")
MSAA_LEVELS = (0, 2, 4, 8)
MAX_SIDE = 16_384  # pixels per side; a driver may allow less (checked when the context exists)
MAX_FPS = 1_000
MAX_SECONDS = 1e9  # about 32 years: any finite time beyond this is a typo, not a render
MAX_ANGLE = 1e6  # degrees (and turns): beyond, cos/sin are noise
MAX_COORDINATE = 1e15  # camera and model coordinates: float32 rendering keeps ~7 digits of them
TONEMAPS = ("neutral", "aces", "agx", "none")
MAX_EXPOSURE = 20.0  # EV either way: 2**20 is far past any useful scene range
MAX_ENVIRONMENT_INTENSITY = 1e4  # an environment brighter than this many times its file is a typo
GROUPS = ("input", "output", "time", "image", "lighting", "camera", "video and exr", "engine", "review")
GROUND_MODES = ("floor", "shadow")
LIGHT_SOURCES = ("environment", "key", "file")  # --lights, in the order a parsed value lists them
MAX_ANISOTROPY = 16
VIEWS = {  # --view presets: (azimuth, elevation) in degrees from the model's front
    "front": (0.0, 0.0),
    "back": (180.0, 0.0),
    "left": (90.0, 0.0),  # the model's left side: its left hand towards the camera
    "right": (-90.0, 0.0),
    "top": (0.0, 90.0),
    "three-quarter": (45.0, 20.0),
}
DEFAULT_ORBIT = (30.0, 10.0)  # azimuth and elevation without --view
FRONTS = ("auto", "+z", "-z", "+x", "-x")


@dataclass(frozen=True)
class Option:
    """One render setting.

    Attributes
    ----------
    name : the manifest key and Python keyword; the command line spells it ``--name-with-dashes``
    field : the RenderJob field it sets, dotted (``"image.msaa"``); a tuple when the parsed value
        is a tuple spread over several fields (``size`` -> width, height)
    parse : value (text or native) -> the field's value; raises ValueError with the reason
    default : the value when not given, in the form ``parse`` takes (None: unset)
    flag : a switch; when true it sets ``field`` to ``sets``
    exclusive : rows with the same key exclude each other (``--frames`` / ``--duration``)
    positional : the command line takes it without a flag (MODEL)
    bare : the value of the flag given without one (``--ground`` is ``--ground floor``)
    """

    name: str
    field: str | tuple[str, ...]
    group: str
    help: str
    parse: Callable[[Any], Any] = str
    default: Any = None
    metavar: str | None = None
    choices: tuple[Any, ...] = ()
    flag: bool = False
    sets: Any = True
    exclusive: str | None = None
    positional: bool = False
    repeat: bool = False
    bare: Any = None

    @property
    def flag_name(self) -> str:
        return "--" + self.name.replace("_", "-")

    def convert(self, value: Any) -> Any:
        """The field value for ``value``; OptionError naming this option when it is not valid."""
        if self.flag:
            if not isinstance(value, bool):
                raise OptionError(f"expected true or false, got {value!r}", option=self.name)
            return self.sets if value else None
        # A repeated option is checked item by item first, so an error shows the item at fault.
        items = list(value) if self.repeat and isinstance(value, (list, tuple)) else []
        for given in [*([item] for item in items), value]:
            try:
                parsed = self.parse(given)
            except (ValueError, TypeError) as exc:
                raise OptionError(str(exc), option=self.name, value=given[0] if given is not value else value) from None
        if self.choices and parsed not in self.choices:
            shown = ", ".join(str(c) for c in self.choices)
            raise OptionError(f"expected one of {shown}", option=self.name, value=value)
        return parsed

    @property
    def default_value(self) -> Any:
        """The parsed default (what a RenderJob holds when the option is not given)."""
        return None if self.default is None else self.convert(self.default)


# -- parsers: each takes text or a native value ---------------------------------------------------


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def number(
    lo: float = -math.inf, hi: float = math.inf, *, lo_open: bool = False, hi_open: bool = False
) -> Callable[[Any], float]:
    """A finite float in [lo, hi]; ``lo_open`` / ``hi_open`` leave out that end."""

    def parse(value: Any) -> float:
        if isinstance(value, str):
            try:
                value = float(value)
            except ValueError:
                raise ValueError("expected a number") from None
        if not _is_number(value):
            raise ValueError("expected a number")
        x = float(value)
        if not math.isfinite(x):
            raise ValueError("must be a finite number")
        if x < lo or x > hi or (lo_open and x == lo) or (hi_open and x == hi):
            raise ValueError(f"must be {_range_text(lo, hi, lo_open, hi_open)}")
        return x

    return parse


# ASCII digits only ("²" is a digit to str.isdigit, not to int), and never so many that int()
# refuses them or takes long: no count, index or setting that long is ever meant.
_DIGITS = re.compile(r"[0-9]{1,30}")
_SIGNED = re.compile(r"[+-]?[0-9]{1,30}")


def whole_number(text: str, signed: bool = False) -> int | None:
    """``text`` as a whole number when it spells one in at most 30 ASCII digits (with an optional
    sign when ``signed``), else None."""
    return int(text) if (_SIGNED if signed else _DIGITS).fullmatch(text) else None


def integer(lo: int, hi: int) -> Callable[[Any], int]:
    """A whole number in [lo, hi]."""

    def parse(value: Any) -> int:
        if isinstance(value, str):
            value = whole_number(value.strip(), signed=True)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError("expected a whole number")
        if not lo <= value <= hi:
            # A float's range text would call a bound of 2**62 "no upper bound": name it.
            above = f"2**{hi.bit_length() - 1}" if hi & (hi - 1) == 0 else f"{hi:,}"
            raise ValueError(
                f"must be at least {lo} and at most {above}"
                if hi >= 2**53
                else f"must be {_range_text(lo, hi, False, False)}"
            )
        return value

    return parse


def _range_text(lo: float, hi: float, lo_open: bool, hi_open: bool) -> str:
    if hi >= 2**53:  # no upper bound worth naming
        return f"more than {lo:g}" if lo_open else f"at least {lo:g}"
    if lo == -math.inf:
        return f"at most {hi:g}"
    excluded = [f"{end:g}" for end, open_ in ((lo, lo_open), (hi, hi_open)) if open_]
    return f"between {lo:g} and {hi:g}" + (f" (not {' or '.join(excluded)})" if excluded else "")


def rate(value: Any) -> float | Fraction:
    """Frames per second: a number, or a ratio ``24000/1001`` kept exact (a Fraction), so that a
    video stores exactly that rate and frame i is at exactly ``i * 1001 / 24000`` s."""
    text = value.strip() if isinstance(value, str) else None
    if text is not None and "/" in text:
        num, _, den = text.partition("/")
        try:
            ratio = Fraction(int(num), int(den))
        except (ValueError, ZeroDivisionError):
            raise ValueError("expected a number or a ratio such as 24000/1001") from None
        number(0, MAX_FPS, lo_open=True)(float(ratio))
        return ratio
    return number(0, MAX_FPS, lo_open=True)(value)


def size(value: Any) -> tuple[int, int]:
    """``"WxH"`` or a pair (w, h)."""
    if isinstance(value, str):
        parts = value.lower().split("x")
    elif isinstance(value, (tuple, list)):
        parts = list(value)
    else:
        raise ValueError("expected WIDTHxHEIGHT, e.g. 1280x720")
    side = integer(1, MAX_SIDE)
    try:
        if len(parts) != 2:
            raise ValueError
        width, height = (side(p) for p in parts)
    except ValueError:
        raise ValueError(f"expected WIDTHxHEIGHT with sides of 1 to {MAX_SIDE} pixels, e.g. 1280x720") from None
    return width, height


def vec3(value: Any) -> tuple[float, float, float]:
    """``"X,Y,Z"`` or three numbers, each finite and within +-MAX_COORDINATE."""
    parts = value.split(",") if isinstance(value, str) else value
    if not isinstance(parts, (list, tuple)) or len(parts) != 3:
        raise ValueError("expected three numbers X,Y,Z")
    coordinate = number(-MAX_COORDINATE, MAX_COORDINATE)
    x, y, z = (coordinate(p) for p in parts)
    return x, y, z


def direction(value: Any) -> tuple[float, float, float]:
    """A vec3 that is not zero."""
    v = vec3(value)
    if not any(v):
        raise ValueError("the direction must not be zero, e.g. 0,1,0")
    return v


def camera_position(value: Any) -> tuple[float, float, float] | None:
    """``"auto"`` (None: the auto camera) or a position."""
    return None if value == "auto" else vec3(value)


Span = tuple[int, int | None]  # inclusive frame numbers; None: to the last frame of the sequence


def frame_range(value: Any) -> tuple[Span, ...]:
    """Frames to render: ``A-B``, ``A``, ``A-`` (to the end) or a list of those, ``1,3,5-9``; or a
    pair [a, b] (manifests). Which frames exist is checked against the sequence later."""
    frame = integer(0, 2**62)
    usage = "expected A-B, A, A- or a list such as 1,3,5-9 (frame numbers from 0), e.g. 0-99"
    parts: list[tuple[Any, ...]]
    if isinstance(value, (list, tuple)):
        parts = [tuple(value)]
    elif isinstance(value, str) and value.strip():
        parts = [
            tuple(word.strip().partition("-")[::2]) if "-" in word else (word.strip(), word.strip())
            for word in value.split(",")
        ]
    else:
        raise ValueError(usage)
    spans = []
    for part in parts:
        try:
            if len(part) != 2:
                raise ValueError
            first = frame(part[0])
            last = None if part[1] == "" else frame(part[1])
        except ValueError:
            raise ValueError(usage) from None
        if last is not None and first > last:
            raise ValueError("the first frame comes after the last")
        spans.append((first, last))
    return tuple(spans)


def spans_text(spans: tuple[Span, ...]) -> str:
    """``--frame-range`` as a user writes it: ``1,3,5-9,20-``."""
    return ",".join(str(a) if a == b else f"{a}-{'' if b is None else b}" for a, b in spans)


def colour(value: Any) -> str:
    """A background colour, kept as given once it parses."""
    if not isinstance(value, str):
        raise ValueError("expected a colour: '#rrggbb', 'r,g,b[,a]' or 'transparent'")
    try:
        parse_colour(value)
    except OptionError as exc:
        raise ValueError(exc.reason) from None
    return value


def ground(value: Any) -> str | None:
    """``floor`` or ``shadow``; a manifest's ``true`` is ``floor`` and ``false`` no ground."""
    if isinstance(value, bool):
        return "floor" if value else None
    if value not in GROUND_MODES:
        raise ValueError(f"expected {' or '.join(GROUND_MODES)}")
    return value


def light_sources(value: Any) -> tuple[str, ...]:
    """``environment,key,file`` (any of them, comma-separated, or a list) or ``none``: the lights
    that shine, as a tuple in LIGHT_SOURCES order (``none``, or an empty list: empty)."""
    if isinstance(value, (list, tuple)) and not value:
        return ()
    words = value.split(",") if isinstance(value, str) else value
    if not isinstance(words, (list, tuple)) or not all(isinstance(w, str) for w in words):
        raise ValueError(f"expected a comma-separated list of {', '.join(LIGHT_SOURCES)}, or none")
    chosen = {w.strip() for w in words} - {""}
    if chosen == {"none"}:
        return ()
    if "none" in chosen:
        raise ValueError("none stands alone: it turns every light off")
    unknown = sorted(chosen - set(LIGHT_SOURCES))
    if unknown or not chosen:
        shown = f"unknown light {unknown[0]!r}; " if unknown else ""
        raise ValueError(f"{shown}expected a comma-separated list of {', '.join(LIGHT_SOURCES)}, or none")
    return tuple(name for name in LIGHT_SOURCES if name in chosen)


def retarget(value: Any) -> str:
    """``auto``, ``names`` or the path of a ``.toml`` role map (DESIGN 4c)."""
    if not isinstance(value, str) or not (value in RETARGET_MODES or value.lower().endswith(".toml")):
        raise ValueError("expected auto, names or a .toml role map file")
    return value


def text(value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise ValueError("expected a non-empty string")
    return value


def limits(value: Any) -> Limits:
    """``NAME=N`` items (a list, or one string) or a table {NAME: N}, over the default Limits."""
    if isinstance(value, Mapping):
        items = list(value.items())
    else:
        words = [value] if isinstance(value, str) else value
        if not isinstance(words, (list, tuple)):
            raise ValueError("expected NAME=N items")
        items = [str(word).partition("=")[::2] for word in words]
    names = [f.name for f in fields(Limits)]
    chosen = {}
    for name, raw in items:
        if name not in names:
            close = difflib.get_close_matches(str(name), names, n=1)
            hint = f" (did you mean {close[0]}?)" if close else ""
            raise ValueError(f"unknown limit {name!r}{hint}; limits are {', '.join(names)}")
        chosen[name] = integer(1, MAX_LIMIT)(raw)
    return Limits(**chosen)


# -- the table ------------------------------------------------------------------------------------

OPTIONS: tuple[Option, ...] = (
    Option(
        "model",
        "model",
        "input",
        "a .glb or .gltf file (default: the embedded dancer)",
        text,
        metavar="MODEL",
        positional=True,
    ),
    Option(
        "anim",
        "timeline",
        "input",
        "a clip by name, or by index as '#2' (default: the first clip)",
        text,
        metavar="NAME",
        exclusive="clip",
    ),
    Option(
        "timeline",
        "timeline",
        "input",
        "'a@0, b@3+0.5' (NAME@START[+BLEND]) or a .toml/.json timeline file (default: the first clip alone)",
        text,
        metavar="SPEC|FILE",
        exclusive="clip",
    ),
    Option(
        "root_motion",
        "root_motion",
        "input",
        "keep the root's travel, or hold a walk on the spot (the root "
        "joint's x and z pinned, vertical motion kept; default: the timeline file's root_motion, else keep)",
        text,
        choices=ROOT_MOTIONS,
    ),
    Option(
        "root_joint",
        "root_joint",
        "input",
        "the skin joint --root-motion in-place holds on the spot (default: the timeline file's "
        "root_joint, else the hips: the deepest joint above nearly all of the skin; `skinrender info` names it)",
        text,
        metavar="NAME",
    ),
    Option(
        "retarget",
        "retarget",
        "input",
        "clips from other rigs: auto retargets a BVH clip and a glTF clip whose rig rests otherwise "
        "(matched by humanoid roles), names matches joints by name, MAP.toml gives the roles by hand "
        '([roles] leftUpperArm = "...")',
        retarget,
        metavar="auto|names|MAP.toml",
    ),
    Option(
        "source_up",
        "source_up",
        "input",
        "retargeting: the axis that is up in the clip's rig, its rest pose and its motion (default: +y "
        "for glTF; for BVH, the axis nearest the direction from the hips to the head)",
        text,
        choices=SOURCE_UPS,
    ),
    Option(
        "out",
        "output.path",
        "output",
        "a folder, a pattern (frames/%04d.png, ####.exr) or a .mp4/.webm/.gif/.mov file",
        text,
        default="frames/",
        metavar="PATH",
    ),
    Option(
        "first_number",
        "output.first_number",
        "output",
        "image sequences: the number in frame 0's file name; frame i is written as N + i "
        "(--frame-range still counts from 0; 1001 is the film convention)",
        integer(0, 2**62),
        default=0,
        metavar="N",
    ),
    Option(
        "overwrite",
        "output.existing",
        "output",
        "replace existing outputs",
        flag=True,
        sets="overwrite",
        exclusive="existing",
    ),
    Option(
        "skip_existing",
        "output.existing",
        "output",
        "keep existing frames (and a complete video) and render only the missing ones; an "
        "interrupted video is rendered again",
        flag=True,
        sets="skip",
        exclusive="existing",
    ),
    Option("fps", "time.fps", "time", "frames per second (a number or a ratio such as 24000/1001)", rate, default=30),
    Option(
        "start",
        "time.start",
        "time",
        "time of frame 0, seconds",
        number(-MAX_SECONDS, MAX_SECONDS),
        default=0,
        metavar="S",
    ),
    Option(
        "frames",
        "time.frames",
        "time",
        "number of frames (default: one loop of the clip)",
        integer(1, 2**62),
        metavar="N",
        exclusive="count",
    ),
    # No upper bound on duration and loops: the frame count they give is checked against --limit max_frames.
    Option(
        "duration",
        "time.duration",
        "time",
        "seconds to render (default: one loop of the clip)",
        number(0, lo_open=True),
        metavar="S",
        exclusive="count",
    ),
    Option(
        "loops",
        "time.loops",
        "time",
        "K seamless loops of the clip (default: 1)",
        number(0, lo_open=True),
        metavar="K",
        exclusive="count",
    ),
    Option(
        "frame_range",
        "time.frame_range",
        "time",
        "render only these frames of the sequence: A-B (a farm chunk), A, A- (to the end) or a list "
        "1,3,5-9 (default: every frame)",
        frame_range,
        metavar="FRAMES",
    ),
    Option(
        "size",
        ("image.width", "image.height"),
        "image",
        "image size in pixels",
        size,
        default="1280x720",
        metavar="WxH",
    ),
    Option("msaa", "image.msaa", "image", "samples per pixel (0: off)", integer(0, 64), default=4, choices=MSAA_LEVELS),
    Option(
        "background",
        "image.background",
        "image",
        "#rrggbb[aa] (sRGB), r,g,b[,a] (linear) or transparent",
        colour,
        default="#303030",
        metavar="COLOR",
    ),
    Option(
        "anisotropy",
        "image.anisotropy",
        "image",
        "anisotropic filtering of mipmapped textures, samples at most (1: off; default: the driver's most, "
        "up to 16, on a GPU; off on a software rasteriser such as llvmpipe, where it costs up to 2.4x)",
        integer(1, MAX_ANISOTROPY),
        metavar="N",
    ),
    Option("shade", "image.shade", "image", "what the pixels show", text, default="lit", choices=SHADE_MODES),
    Option(
        "ground",
        "image.ground",
        "image",
        "floor (a bare --ground): a floor under the model with a soft shadow; "
        "shadow: only the shadow, as alpha (a shadow catcher for compositing); lit and unlit views",
        ground,
        metavar="floor|shadow",
        bare="floor",
    ),
    Option(
        "joint", "image.joint", "image", "weights view: the weight of this joint as a heat map", text, metavar="NAME"
    ),
    Option(
        "bones", "image.bones", "image", "draw the skeleton over the image (dimmed where the mesh hides it)", flag=True
    ),
    Option(
        "lights",
        "lighting.lights",
        "lighting",
        "lit view: the lights that shine, comma-separated: environment (image-based), key (the "
        "camera's key light, which casts the --ground shadow: without it there is none), file (the "
        "model's KHR_lights_punctual lights, moving with their nodes); or none",
        light_sources,
        default="environment,key",
        metavar="LIST",
    ),
    Option(
        "environment",
        "lighting.environment",
        "lighting",
        "lit view: an equirectangular .hdr or .exr (2:1, +Y up) that lights the model (default: the built-in studio)",
        text,
        metavar="FILE",
    ),
    Option(
        "environment_rotation",
        "lighting.rotation",
        "lighting",
        "lit view: turn the environment about +Y, degrees (positive turns +Z towards +X)",
        number(-MAX_ANGLE, MAX_ANGLE),
        default=0,
        metavar="DEG",
    ),
    Option(
        "environment_intensity",
        "lighting.intensity",
        "lighting",
        "lit view: scale of the environment's light (not the key light's)",
        number(0, MAX_ENVIRONMENT_INTENSITY),
        default=1,
        metavar="X",
    ),
    Option(
        "exposure",
        "lighting.exposure",
        "lighting",
        "lit view: exposure in stops; +1 doubles the light (every output)",
        number(-MAX_EXPOSURE, MAX_EXPOSURE),
        default=0,
        metavar="EV",
    ),
    Option(
        "tonemap",
        "lighting.tonemap",
        "lighting",
        "lit view: the tone curve (default: neutral for PNG and video, none for EXR; given, it applies to EXR too)",
        text,
        choices=TONEMAPS,
    ),
    Option(
        "camera",
        "camera.position",
        "camera",
        "the camera position, or auto to frame the model",
        camera_position,
        default="auto",
        metavar="auto|X,Y,Z",
    ),
    Option(
        "target",
        "camera.target",
        "camera",
        "the point the camera looks at (default: the model's centre)",
        vec3,
        metavar="X,Y,Z",
    ),
    Option("up", "camera.up", "camera", "the camera's up direction (default: +Y)", direction, metavar="X,Y,Z"),
    Option(
        "fov",
        "camera.fov",
        "camera",
        "vertical field of view, degrees",
        number(0, 180, lo_open=True, hi_open=True),
        default=40,
        metavar="DEG",
    ),
    Option(
        "view",
        "camera.view",
        "camera",
        "auto camera: a named view from the model's front (--azimuth and --elevation adjust it)",
        text,
        choices=tuple(VIEWS),
    ),
    Option(
        "front",
        "camera.front",
        "camera",
        "the model's front, where azimuth 0 looks from (auto: estimated from the rest pose, +z when unsure)",
        text,
        default="auto",
        choices=FRONTS,
    ),
    Option(
        "azimuth",
        "camera.azimuth",
        "camera",
        "auto camera: degrees around the up axis from the model's front, "
        f"towards its left (default: {DEFAULT_ORBIT[0]:g}, or the --view's)",
        number(-MAX_ANGLE, MAX_ANGLE),
        metavar="DEG",
    ),
    Option(
        "elevation",
        "camera.elevation",
        "camera",
        f"auto camera: degrees above the horizon (default: {DEFAULT_ORBIT[1]:g}, or the --view's)",
        number(-90, 90),
        metavar="DEG",
    ),
    Option(
        "margin",
        "camera.margin",
        "camera",
        "auto camera: free space around the model, as a fraction of its size in the image",
        number(0, 100),
        default=0.08,
        metavar="F",
    ),
    Option("turntable", "camera.turntable", "camera", "orbit the camera around the model over the sequence", flag=True),
    Option(
        "turn_seconds",
        "camera.turn_seconds",
        "camera",
        "turntable at a fixed speed: one turn every S seconds (the clip loops underneath; implies --turntable)",
        number(0, MAX_SECONDS, lo_open=True),
        metavar="S",
    ),
    Option(
        "turns",
        "camera.turns",
        "camera",
        "turntable: turns over the sequence; with --turn-seconds and no "
        "frame count, the render lasts this many turns (default: 1)",
        number(-MAX_ANGLE, MAX_ANGLE),
        metavar="N",
    ),
    Option("crf", "output.crf", "video and exr", "video quality (lower is better)", integer(0, 63), default=18),
    Option(
        "preset",
        "output.preset",
        "video and exr",
        "the encoder's speed preset, checked against what it takes (x264/x265: ultrafast ... placebo) "
        "(default: the encoder's own, medium for x264/x265)",
        text,
    ),
    Option("codec", "output.codec", "video and exr", "video codec (default: the container's)", text),
    Option("pad", "output.pad", "video and exr", "pad odd sizes by one pixel for yuv420p video", flag=True),
    Option(
        "exr_half",
        "output.exr_float",
        "video and exr",
        "16-bit float EXR (the default)",
        flag=True,
        sets=False,
        exclusive="exr",
    ),
    Option("exr_float", "output.exr_float", "video and exr", "32-bit float EXR", flag=True, exclusive="exr"),
    Option("exr_depth", "output.exr_depth", "video and exr", "add a Z channel to EXR frames", flag=True),
    Option(
        "backend",
        "backend",
        "engine",
        "OpenGL context (default: $SKINRENDER_BACKEND or auto)",
        text,
        default="auto",
        choices=BACKENDS,
    ),
    Option(
        "device", "device", "engine", "EGL device index (default: $SKINRENDER_DEVICE)", integer(0, 1024), metavar="N"
    ),
    Option(
        "limit",
        "limits",
        "engine",
        "raise or lower a resource limit for untrusted files, e.g. "
        "max_vertices=50000000 (default: generous built-in limits)",
        limits,
        metavar="NAME=N",
        repeat=True,
    ),
    Option(
        "thumbnail_time",
        "output.thumbnail_time",
        "review",
        "the frame that stands for the output on a contact sheet and gallery (sheet, batch --gallery), "
        "seconds into the render; a render records it in its outputs for a later sheet "
        "(default: a turntable's frame facing the model's front, else the first frame)",
        number(0, MAX_SECONDS),
        metavar="S",
    ),
)

_BY_NAME = {row.name: row for row in OPTIONS}


def option(name: str) -> Option:
    """The row called ``name``."""
    return _BY_NAME[name]


def canonical(raw: str) -> str:
    """The row name for ``raw`` (``frame-range`` or ``frame_range``); OptionError listing close names."""
    name = raw.replace("-", "_")
    if name not in _BY_NAME:
        close = difflib.get_close_matches(name, list(_BY_NAME), n=1)
        hint = f"; did you mean {{{close[0]}}}?" if close else ""
        raise OptionError(f"unknown option {raw!r}{hint}", names=tuple(close))
    return name


def parse_options(given: Mapping[str, Any]) -> dict[str, Any]:
    """Check and parse ``given`` (row names -> values): the field values of the rows given.

    None stands for "not given". Raises OptionError for an unknown name, two exclusive rows given
    together, or a bad value.
    """
    values = {canonical(name): value for name, value in given.items() if value is not None}
    chosen: dict[str, str] = {}
    for name in values:
        key = _BY_NAME[name].exclusive
        if key is None:
            continue
        if key in chosen:
            raise OptionError(
                f"{{{chosen[key]}}} and {{{name}}} exclude each other; give one", names=(chosen[key], name)
            )
        chosen[key] = name
    return {name: _BY_NAME[name].convert(value) for name, value in values.items()}


def merge_options(defaults: Mapping[str, Any], given: Mapping[str, Any]) -> dict[str, Any]:
    """``given`` over ``defaults`` (both with row names); a given row drops the defaults it excludes."""
    merged = dict(defaults)
    for name, value in given.items():
        key = _BY_NAME[name].exclusive
        if key is not None:
            for rival in [n for n in merged if _BY_NAME[n].exclusive == key]:
                del merged[rival]
        merged[name] = value
    return merged


def rows(names: Iterable[str] | None = None) -> tuple[Option, ...]:
    """The rows called ``names`` (all of them for None), in table order."""
    if names is None:
        return OPTIONS
    wanted = set(names)
    return tuple(row for row in OPTIONS if row.name in wanted)
