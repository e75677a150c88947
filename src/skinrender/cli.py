"""Command line: argument parsing and dispatch only. Errors become exit codes here.

Exit codes: 0 success; 1 render or output failure (or `diff` found differences); 2 bad input or
usage; 130 interrupted (SIGINT/SIGTERM); 70 an internal error (a bug: please report it).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import traceback
from typing import Sequence

from skinrender import __version__
from skinrender.errors import OptionError, SkinrenderError
from skinrender.job import CameraSpec, ImageSpec, OutputSpec, RenderJob, TimeSpec

COMMANDS = ("render", "info", "pose", "diff", "batch")
EXIT_INTERNAL = 70
EXIT_INTERRUPTED = 130
MAX_WARNINGS_SHOWN = 5

EPILOG = """\
exit codes: 0 ok, 1 render/output failure (diff: images differ), 2 bad input or usage,
130 interrupted, 70 internal error.
Without MODEL the embedded dancer is used (animations "hip-hop", "rumba", "flair")."""


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or (argv[0] not in COMMANDS and argv[0] not in ("-h", "--help", "--version")):
        argv.insert(0, "render")  # `skinrender [MODEL] --anim A` is the render command
    args = build_parser().parse_args(argv)
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        return args.handler(args)
    except SkinrenderError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception:  # a bug, not bad input: show everything
        traceback.print_exc()
        print("error: internal error in skinrender (a bug; please report it with the traceback above)", file=sys.stderr)
        return EXIT_INTERNAL
    finally:
        signal.signal(signal.SIGTERM, previous)


def _raise_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="skinrender",
        description="Headless renderer for glTF 2.0 skinned characters.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"skinrender {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", help="show tracebacks for errors")

    render = sub.add_parser("render", parents=[common], help="render frames or a video (the default command)",
                            epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_model_and_clip(render)
    add_render_options(render)
    render.set_defaults(handler=_cmd_render)

    info = sub.add_parser("info", parents=[common], help="list a model's animations, skins and meshes")
    info.add_argument("model", nargs="?", metavar="MODEL")
    info.add_argument("--json", action="store_true", help="print JSON")
    info.add_argument("--gl", action="store_true", help="also create a GL context and print its renderer")
    info.add_argument("--backend", choices=("auto", "egl", "osmesa"), default=None)
    info.add_argument("--device", type=int, default=None)
    _add_limits(info)
    info.set_defaults(handler=_cmd_info)

    pose = sub.add_parser("pose", parents=[common], help="write skinned positions and node matrices at one time")
    _add_model_and_clip(pose)
    pose.add_argument("--time", type=float, required=True, metavar="T", help="seconds")
    pose.add_argument("--out", required=True, metavar="FILE", help=".npz or .json")
    pose.add_argument("--skinning", choices=("cpu", "gpu"), default="cpu")
    pose.add_argument("--backend", choices=("auto", "egl", "osmesa"), default=None)
    pose.add_argument("--device", type=int, default=None)
    pose.add_argument("--overwrite", action="store_true")
    _add_limits(pose)
    pose.set_defaults(handler=_cmd_pose)

    diff = sub.add_parser("diff", parents=[common], help="compare images or frame folders (golden tests)")
    diff.add_argument("a", metavar="A")
    diff.add_argument("b", metavar="B")
    diff.add_argument("--tolerance", type=float, default=None, help="per-channel difference (0-255) that counts")
    diff.add_argument("--max-rms", type=float, default=None, help="largest accepted RMS (0-255)")
    diff.add_argument("--max-bad-pixels", type=float, default=None, help="largest accepted fraction of bad pixels")
    diff.add_argument("--out", default=None, metavar="DIFF.png", help="write a difference picture")
    diff.add_argument("--json", default=None, metavar="FILE", help="write the metrics as JSON ('-': stdout)")
    diff.set_defaults(handler=_cmd_diff)

    batch = sub.add_parser("batch", parents=[common], help="render the jobs of a manifest")
    batch.add_argument("manifest", metavar="MANIFEST")
    batch.add_argument("--workers", type=int, default=None, help="local worker processes (default: one per core)")
    batch.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="a running Dask scheduler")
    batch.add_argument("--chunk", type=int, default=None, metavar="FRAMES", help="split long jobs into chunks")
    batch.add_argument("--retries", type=int, default=1, help="retries of a failed chunk")
    existing = batch.add_mutually_exclusive_group()
    existing.add_argument("--overwrite", action="store_true")
    existing.add_argument("--skip-existing", action="store_true")
    batch.add_argument("--quiet", action="store_true")
    batch.add_argument("--report", default=None, metavar="FILE.json")
    batch.set_defaults(handler=_cmd_batch)
    return parser


def _add_model_and_clip(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", nargs="?", metavar="MODEL", help="a .glb or .gltf file (default: the embedded dancer)")
    clip = p.add_mutually_exclusive_group()
    clip.add_argument("--anim", default=None, metavar="NAME", help="a clip by name, or by index as '#2'")
    clip.add_argument("--timeline", default=None, metavar="SPEC|FILE",
                      help="'a@0, b@3+0.5' (NAME@START[+BLEND]) or a .toml/.json timeline file")


def add_render_options(p: argparse.ArgumentParser) -> None:
    """The render options; also used by `batch` to validate manifest keys."""
    p.add_argument("--out", default="frames/", metavar="PATH",
                   help="a folder, a pattern (frames/%%04d.png, ####.exr) or a .mp4/.webm/.gif/.mov (default frames/)")
    t = p.add_argument_group("time")
    t.add_argument("--fps", type=float, default=30.0)
    t.add_argument("--start", type=float, default=0.0, metavar="S")
    count = t.add_mutually_exclusive_group()
    count.add_argument("--frames", type=int, default=None, metavar="N")
    count.add_argument("--duration", type=float, default=None, metavar="S")
    count.add_argument("--loops", type=float, default=None, metavar="K", help="K seamless loops of the clip")
    t.add_argument("--frame-range", default=None, metavar="A-B", help="render frames A..B of the sequence")
    i = p.add_argument_group("image")
    i.add_argument("--size", default="1280x720", metavar="WxH")
    i.add_argument("--msaa", type=int, choices=(0, 1, 2, 4, 8), default=4)
    i.add_argument("--background", default="#303030", metavar="COLOR", help="#rrggbb[aa], r,g,b[,a] or transparent")
    i.add_argument("--ground", action="store_true", help="a floor under the model with a soft shadow (lit, unlit)")
    i.add_argument("--shade", choices=("lit", "unlit", "normals", "weights", "joints", "mask"), default="lit")
    c = p.add_argument_group("camera")
    c.add_argument("--camera", default="auto", metavar="auto|X,Y,Z")
    c.add_argument("--target", default=None, metavar="X,Y,Z")
    c.add_argument("--up", default=None, metavar="X,Y,Z")
    c.add_argument("--fov", type=float, default=40.0, help="vertical field of view, degrees")
    c.add_argument("--azimuth", type=float, default=30.0, metavar="DEG")
    c.add_argument("--elevation", type=float, default=10.0, metavar="DEG")
    c.add_argument("--turntable", action="store_true", help="orbit the camera over the sequence")
    c.add_argument("--turns", type=float, default=1.0)
    v = p.add_argument_group("video and exr")
    v.add_argument("--crf", type=int, default=18)
    v.add_argument("--preset", default="medium")
    v.add_argument("--codec", default=None)
    v.add_argument("--pad", action="store_true", help="pad odd sizes by one pixel for yuv420p video")
    exr = v.add_mutually_exclusive_group()
    exr.add_argument("--exr-half", action="store_true", help="16-bit float EXR (the default)")
    exr.add_argument("--exr-float", action="store_true", help="32-bit float EXR")
    v.add_argument("--exr-depth", action="store_true", help="add a Z channel to EXR frames")
    e = p.add_argument_group("engine and run")
    e.add_argument("--backend", choices=("auto", "egl", "osmesa"), default=None, help="default: $SKINRENDER_BACKEND or auto")
    e.add_argument("--device", type=int, default=None, help="EGL device index (default: $SKINRENDER_DEVICE)")
    existing = e.add_mutually_exclusive_group()
    existing.add_argument("--overwrite", action="store_true")
    existing.add_argument("--skip-existing", action="store_true")
    e.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    e.add_argument("--report", default=None, metavar="FILE.json", help="write timings and counts as JSON")
    _add_limits(p)


def _add_limits(p: argparse.ArgumentParser) -> None:
    p.add_argument("--limit", action="append", default=[], metavar="NAME=N",
                   help="raise or lower a resource limit for untrusted files (e.g. max_vertices=50000000)")


def job_from_args(args: argparse.Namespace) -> RenderJob:
    """Build the frozen RenderJob from parsed render options (explicit flag > environment > default)."""
    width, height = parse_size(args.size)
    camera_pos = None if args.camera == "auto" else parse_vec3(args.camera, "--camera")
    return RenderJob(
        model=args.model,
        timeline=args.timeline if args.timeline is not None else args.anim,
        output=OutputSpec(
            path=args.out, crf=args.crf, preset=args.preset, codec=args.codec, exr_float=args.exr_float,
            exr_depth=args.exr_depth, pad=args.pad,
            existing="overwrite" if args.overwrite else "skip" if args.skip_existing else "refuse",
        ),
        time=TimeSpec(fps=args.fps, start=args.start, frames=args.frames, duration=args.duration, loops=args.loops,
                      frame_range=parse_range(args.frame_range) if args.frame_range else None),
        image=ImageSpec(width=width, height=height, msaa=args.msaa, background=args.background, shade=args.shade,
                        ground=args.ground),
        camera=CameraSpec(
            position=camera_pos,
            target=parse_vec3(args.target, "--target") if args.target else None,
            up=parse_vec3(args.up, "--up") if args.up else None,
            fov=_check_fov(args.fov), azimuth=args.azimuth, elevation=args.elevation,
            turntable=args.turntable, turns=args.turns,
        ),
        backend=_backend(args),
        device=_device(args),
        quiet=args.quiet,
        report=args.report,
        limits=parse_limits(args.limit),
    )


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise OptionError(f"--size {text}: expected WIDTHxHEIGHT, e.g. 1280x720") from None
    if not (0 < w <= 16384 and 0 < h <= 16384):
        raise OptionError(f"--size {text}: width and height must be between 1 and 16384")
    return w, h


def parse_vec3(text: str, option: str) -> tuple[float, float, float]:
    import math

    try:
        x, y, z = (float(v) for v in text.split(","))
    except ValueError:
        raise OptionError(f"{option} {text}: expected three numbers X,Y,Z") from None
    if not all(math.isfinite(v) for v in (x, y, z)):
        raise OptionError(f"{option} {text}: values must be finite")
    return x, y, z


def parse_range(text: str) -> tuple[int, int]:
    try:
        a, b = (int(v) for v in text.split("-"))
    except ValueError:
        raise OptionError(f"--frame-range {text}: expected A-B, e.g. 0-99") from None
    if a > b:
        raise OptionError(f"--frame-range {text}: the first frame comes after the last")
    return a, b


def parse_limits(items: Sequence[str]):
    from dataclasses import fields, replace

    from skinrender.gltf import Limits

    limits = Limits()
    names = [f.name for f in fields(Limits)]
    for item in items:
        name, _, value = item.partition("=")
        if name not in names or not value.isdigit():
            raise OptionError(f"--limit {item}: expected NAME=N with NAME one of {', '.join(names)}")
        limits = replace(limits, **{name: int(value)})
    return limits


def _check_fov(fov: float) -> float:
    if not 0 < fov < 180:
        raise OptionError(f"--fov {fov:g}: the field of view must be between 0 and 180 degrees")
    return fov


def _backend(args) -> str:
    return args.backend or os.environ.get("SKINRENDER_BACKEND") or "auto"


def _device(args) -> int | None:
    if args.device is not None:
        return args.device
    env = os.environ.get("SKINRENDER_DEVICE")
    if env is None:
        return None
    if not env.isdigit():
        raise OptionError(f"SKINRENDER_DEVICE={env!r}: expected a device index")
    return int(env)


def _cmd_render(args) -> int:
    from skinrender.pipeline import run
    from skinrender.progress import ProgressBar

    job = job_from_args(args)
    with ProgressBar(enabled=not args.quiet and sys.stderr.isatty()) as bar:
        report = run(job, progress=bar.update)
    if args.report:
        _write_json(args.report, report.to_json())
    if not args.quiet:
        _print_warnings(report.warnings, job.model)
        skipped = f", {report.skipped} existing skipped" if report.skipped else ""
        print(f"rendered {report.frames} frames in {report.seconds:.2f} s ({report.fps:.1f} frames/s){skipped}"
              f" -> {job.output.path}", file=sys.stderr)
    return 0


def _print_warnings(warnings: Sequence[str], model: str | None) -> None:
    """What the loader repaired, on stderr, capped (all of them: `skinrender info MODEL`)."""
    name = os.path.basename(model) if model else "dancer"
    shown = MAX_WARNINGS_SHOWN if len(warnings) > MAX_WARNINGS_SHOWN + 1 else len(warnings)
    for line in warnings[:shown]:
        print(f"warning: {name}: {line}", file=sys.stderr)
    if len(warnings) > shown:
        print(f"warning: {name}: ... and {len(warnings) - shown} more (`skinrender info {model}` lists them all)",
              file=sys.stderr)


def _cmd_info(args) -> int:
    from skinrender.info import describe, format_text
    from skinrender.model import load_model, model_label

    asset = load_model(args.model, parse_limits(args.limit))
    info = describe(asset, model_label(asset, args.model))
    if args.gl:
        from skinrender.renderer import create_context, gl_info

        ctx = create_context(_backend(args), _device(args))
        try:
            info["gl"] = gl_info(ctx)
        finally:
            ctx.release()
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        print(format_text(info))
        for key, value in info.get("gl", {}).items():
            print(f"gl {key}: {value}")
    return 0


def _cmd_pose(args) -> int:
    from skinrender.model import load_model, model_label, resolve_timeline
    from skinrender.posefile import compute_pose, write_pose

    asset = load_model(args.model, parse_limits(args.limit))
    spec = args.timeline if args.timeline is not None else args.anim
    timeline = resolve_timeline(asset, spec)
    label = model_label(asset, args.model)
    arrays, meta = compute_pose(asset, timeline, args.time, label=label, spec=spec, skinning=args.skinning,
                                backend=_backend(args), device=_device(args))
    write_pose(args.out, arrays, meta, overwrite=args.overwrite)
    return 0


def _cmd_diff(args) -> int:
    from skinrender.golden import Thresholds, compare_paths, diff_picture, load_image, write_png

    given = {"tolerance": args.tolerance, "max_rms": args.max_rms, "max_bad_pixels": args.max_bad_pixels}
    report = compare_paths(args.a, args.b, Thresholds(**{k: v for k, v in given.items() if v is not None}))
    print(report.format())
    if args.json == "-":
        print(json.dumps(report.to_json(), indent=2))
    elif args.json:
        _write_json(args.json, report.to_json())
    if args.out:
        names = list(report.failed) or list(report.metrics)
        if names:
            a, b = report.paths(names[0])
            write_png(args.out, diff_picture(load_image(a), load_image(b)))
    return 0 if report.passed else 1


def _cmd_batch(args) -> int:
    from skinrender.batch import run_batch_command

    return run_batch_command(args)


def _write_json(path: str, data: dict) -> None:
    from skinrender.errors import OutputError

    try:
        with open(path, "w") as f:
            json.dump(data, f, indent=2)
    except OSError as exc:
        raise OutputError(f"cannot write report {path}: {exc.strerror or exc}") from exc
