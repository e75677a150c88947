"""`skinrender [render] [MODEL] --anim A --out PATH`: render frames or a video."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from skinrender.cli.options import DANCER_NOTE, add_options, given_options
from skinrender.cli.output import check_free, print_warnings, reporting_failure, text_stream, write_report
from skinrender.progress import PROGRESS_MODES, ProgressLine
from skinrender.terminal import printable

if TYPE_CHECKING:
    from skinrender.job import RenderJob

HELP = "render frames or a video (the default command)"
USAGE = "[MODEL] [--anim NAME | --timeline SPEC] [--out PATH] [options]"
EPILOG = f"""\
examples:
  skinrender --anim rumba --out frames/                   the embedded dancer, one loop, PNG frames
  skinrender Fox.glb --anim Walk --loops 2 --out walk.mp4
  skinrender Fox.glb --timeline "Survey@0, Walk@3+0.5" --duration 8 --fps 24000/1001 --out fox.mp4
  skinrender Fox.glb --anim Walk --turntable --frame-range 0-99 --out frames/####.exr
  skinrender Fox.glb --anim Walk --frames 600 --dry-run   what would be written, without rendering

{DANCER_NOTE}"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_options(parser)
    add_run_arguments(parser, "run.json")
    parser.add_argument(
        "--dry-run",
        action="store_true",
        help="print the job (what it plays, its frames, its outputs) and render nothing; with "
        "--report, write that as JSON",
    )


def add_run_arguments(parser: argparse.ArgumentParser, report: str) -> None:
    """--progress, --quiet and --report, as render and batch share them."""
    run_group = parser.add_argument_group("run")
    run_group.add_argument(
        "--progress",
        choices=PROGRESS_MODES,
        default="auto",
        help="auto: a bar on a terminal, else a plain line every few seconds or percent; json: "
        "one object per line (frame, total, fps, eta); all on stderr (default: auto)",
    )
    run_group.add_argument(
        "--quiet", action="store_true", help="no progress and no summary; warnings are still shown (default: off)"
    )
    run_group.add_argument(
        "--report",
        default=None,
        metavar=report.upper(),
        help=f"write timings and counts as JSON, e.g. {report} ('-': stdout) (default: none)",
    )


def run(args: argparse.Namespace) -> int:
    from skinrender.job import RenderJob
    from skinrender.pipeline import run as run_job

    job = RenderJob.from_options(given_options(args))
    overwrite = job.output.existing == "overwrite"
    check_free(args.report, overwrite)
    if args.dry_run:
        return dry_run(job, args.report)
    with (
        reporting_failure(args.report, overwrite, counted=True, model=job.model, output=job.output.path),
        ProgressLine(args.progress, quiet=args.quiet) as line,
    ):
        report = run_job(job, progress=line.update)
    if args.report:  # first: nothing printed on stderr can lose it
        write_report(args.report, report.to_json(), overwrite)
    print_warnings(report.warnings, job.model)
    if not args.quiet:
        skipped = f", {report.skipped} existing skipped" if report.skipped else ""
        print(
            f"rendered {plural(report.frames, 'frame')} in {report.seconds:.2f} s ({report.fps:.1f} frames/s)"
            f"{skipped} -> {report.output}",
            file=sys.stderr,
        )
    return 0


def dry_run(job: RenderJob, report: str | None) -> int:
    """Plan ``job`` as a render would (load the model, resolve the timeline, plan the frames and
    outputs) and print it; nothing is written or created."""
    from skinrender.cli.plan import describe_plan, format_plan
    from skinrender.loading import load_model, model_label
    from skinrender.pipeline import output_target
    from skinrender.posing import job_timeline, timeline_length
    from skinrender.timing import plan_frames, sequence_length

    asset = load_model(job.model, job.limits)
    timeline = job_timeline(asset, job)
    length = sequence_length(job.time, job.camera, timeline_length(asset, timeline))
    plan = plan_frames(job.time, length, max_frames=job.limits.max_frames)
    output_target(job, plan)  # refuses what the render would refuse
    described = describe_plan(model_label(asset, job.model), job.timeline, job, plan.indices, plan.total)
    if report:  # first: nothing printed on stderr can lose it
        write_report(report, {"jobs": [described]}, job.output.existing == "overwrite")
    print(printable(format_plan(described)), file=text_stream(report))
    return 0


def plural(count: int, noun: str) -> str:
    """``1 frame``, ``2 frames``."""
    return f"{count} {noun}" if count == 1 else f"{count} {noun}s"
