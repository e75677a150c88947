"""`skinrender pose MODEL (--anim A | --timeline SPEC) --time T --out FILE`: one pose, as arrays (DESIGN §5)."""

from __future__ import annotations

import argparse

from skinrender.cli.options import DANCER_NOTE, add_options, given_options
from skinrender.options import GROUPS, rows

HELP = "write skinned positions and node matrices at one time"
USAGE = "[MODEL] [--anim NAME | --timeline SPEC] --time T --out FILE [options]"
EPILOG = f"""\
examples:
  skinrender pose Fox.glb --anim Walk --time 0.3 --out pose.npz
  skinrender pose --anim rumba --time 1 --out pose.json --skinning gpu

{DANCER_NOTE}"""

# What decides a pose, as render takes it: the model and every timeline row (--anim, --timeline,
# --root-motion, --root-joint, ...: the table's first group), so a pose file checks a render's poses.
POSE_ROWS = tuple(row.name for row in rows() if row.group == GROUPS[0])


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_options(parser, (*POSE_ROWS, "backend", "device", "limit"))
    parser.add_argument("--time", type=float, required=True, metavar="T", help="seconds (required)")
    parser.add_argument("--out", required=True, metavar="FILE", help=".npz or .json (required)")
    parser.add_argument(
        "--skinning",
        choices=("cpu", "gpu"),
        default="cpu",
        help="numpy reference, or read back from the GPU vertex stage (default: cpu)",
    )
    parser.add_argument("--overwrite", action="store_true", help="replace an existing file")


def run(args: argparse.Namespace) -> int:
    from skinrender.job import RenderJob
    from skinrender.loading import load_model, model_label
    from skinrender.posefile import compute_pose, write_pose
    from skinrender.posing import job_timeline

    job = RenderJob.from_options(given_options(args))
    asset = load_model(job.model, job.limits)
    timeline = job_timeline(asset, job)
    arrays, meta = compute_pose(
        asset,
        timeline,
        args.time,
        label=model_label(asset, job.model),
        spec=job.timeline,
        skinning=args.skinning,
        backend=job.backend,
        device=job.device,
    )
    write_pose(args.out, arrays, meta, overwrite=args.overwrite)
    return 0
