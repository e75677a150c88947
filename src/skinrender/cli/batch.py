"""`skinrender batch MANIFEST`: render the jobs of a manifest on local workers or a Dask cluster."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any

from skinrender.cli.output import check_free, print_warnings, reporting_failure, text_stream, write_report
from skinrender.cli.render import add_run_arguments, plural
from skinrender.cli.streams import printable_lines
from skinrender.errors import OptionError
from skinrender.progress import ProgressLine

if TYPE_CHECKING:
    from skinrender.job import ExistingPolicy

HELP = "render the jobs of a manifest"
USAGE = "MANIFEST [--workers N | --scheduler tcp://HOST:PORT] [--list] [options]"
EPILOG = """\
examples:
  skinrender batch turntables.toml --list
  skinrender batch turntables.toml --workers 2 --report batch.json"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("manifest", metavar="MANIFEST", help="a .toml or .json batch manifest")
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local worker processes, at most one per core, per group of jobs of one model, and as many as "
        "the batch's estimated work repays the start-up of (default: one per core)",
    )
    parser.add_argument(
        "--scheduler", default=None, metavar="tcp://HOST:PORT", help="a running Dask scheduler (default: local workers)"
    )
    parser.add_argument(
        "--chunk",
        type=int,
        default=None,
        metavar="FRAMES",
        help="split long jobs into chunks of at most this many frames (default: whole jobs)",
    )
    parser.add_argument("--retries", type=int, default=1, help="retries of a failed chunk (default: 1)")
    parser.add_argument(
        "--job-timeout",
        type=float,
        default=None,
        metavar="SECONDS",
        help="fail a job (or chunk) still running after this long, stop its worker and go on; not retried "
        # batch.work.TIMEOUT_*, written out: importing skinrender.batch here would load it for every command
        "(default: 600 s plus 30 s per frame)",
    )
    existing = parser.add_mutually_exclusive_group()
    existing.add_argument("--overwrite", action="store_true", help="replace existing outputs of every job")
    existing.add_argument(
        "--skip-existing",
        action="store_true",
        help="keep the existing frames and complete videos of every job, render the rest (an interrupted video again)",
    )
    add_run_arguments(parser, "batch.json")
    parser.add_argument(
        "--list",
        action="store_true",
        help="print the expanded jobs (what each plays, its frames, its output) and render nothing; "
        "with --report, write them as JSON",
    )
    parser.add_argument(
        "--allow-outside-outputs",
        action="store_true",
        help="accept outputs outside the manifest's folder (symlinks resolved) (default: off)",
    )
    parser.add_argument(
        "--gallery",
        default=None,
        metavar="DIR",
        help="after the batch, write a contact sheet and an HTML gallery of every job into DIR; with "
        "--skip-existing, a gallery skinrender wrote there is refreshed (default: none)",
    )


def run(args: argparse.Namespace) -> int:
    """0 all jobs ok, 1 some failed (InputError -> 2)."""
    from skinrender.batch import BatchProgress, run_batch
    from skinrender.batch.run import job_label

    if args.scheduler is not None and args.workers is not None:
        raise OptionError("--workers sets local worker processes; with --scheduler the cluster's workers are used")
    existing: ExistingPolicy | None = "overwrite" if args.overwrite else "skip" if args.skip_existing else None
    check_free(args.report, args.overwrite)
    if args.list:
        return list_jobs(args.manifest, args.report, args.overwrite, args.allow_outside_outputs)
    display = BatchProgress(ProgressLine(args.progress, quiet=args.quiet))
    with reporting_failure(args.report, args.overwrite, counted=False, manifest=args.manifest):
        report = run_batch(
            args.manifest,
            workers=args.workers,
            scheduler=args.scheduler,
            chunk=args.chunk,
            retries=args.retries,
            existing=existing,
            progress=display,
            gallery=args.gallery,
            allow_outside_outputs=args.allow_outside_outputs,
            job_timeout=args.job_timeout,
            warn=lambda text: print(f"warning: {text}", file=sys.stderr),
        )
    if args.report:  # first: nothing printed on stderr can lose it
        write_report(args.report, report.to_json(), args.overwrite)
    for job, outcome in zip(report.jobs, report.outcomes):
        print_warnings(outcome.warnings, job.model, name=job_label(job))
        for note in outcome.retried_after:
            print(printable_lines(f"warning: {job_label(job)}: {note}; retried"), file=sys.stderr)
    if not args.quiet:
        frames = sum(outcome.frames for outcome in report.outcomes)
        print(
            f"batch: {len(report.jobs) - len(report.failed)} of {plural(len(report.jobs), 'job')} ok, "
            f"{plural(frames, 'frame')} in {report.seconds:.2f} s",
            file=sys.stderr,
        )
    for index in report.failed:
        print(printable_lines(f"failed: {report.jobs[index].source}: {report.outcomes[index].error}"), file=sys.stderr)
    return report.exit_code


def list_jobs(manifest: str, report: str | None, overwrite: bool = False, allow_outside_outputs: bool = False) -> int:
    """Print every job of ``manifest`` as it would run; 2 when some job cannot run (its reason shown)."""
    from skinrender.batch import load_manifest
    from skinrender.cli.plan import describe_plan, format_plan
    from skinrender.loading import load_model

    # Whole loads, not the batch's planning loads: a model whose meshes cannot render is shown here.
    jobs = load_manifest(manifest, open_model=load_model, allow_outside_outputs=allow_outside_outputs)
    plans: list[dict[str, Any]] = [
        {"job": job.source, "error": str(job.error)}
        if job.error is not None or job.render is None
        else describe_plan(job.source, job.anim, job.render, job.frames, job.total)
        for job in jobs
    ]
    if report:  # first: nothing printed on stderr can lose it
        write_report(report, {"manifest": manifest, "jobs": plans}, overwrite)
    stream = text_stream(report)
    for plan in plans:
        # names, clips and outputs come from the manifest: escaped for the terminal
        text = f"{plan['job']}: cannot run: {plan['error']}" if "error" in plan else format_plan(plan)
        print(printable_lines(text), file=stream)
    frames = sum(plan.get("frames", 0) for plan in plans)
    print(f"{plural(len(jobs), 'job')}, {plural(frames, 'frame')}", file=stream)
    return 2 if any("error" in plan for plan in plans) else 0
