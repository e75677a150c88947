"""`skinrender diff A B`: compare images or frame folders (golden tests); exit 1 when they differ."""

from __future__ import annotations

import argparse

from skinrender.cli.options import add_options, given_options
from skinrender.cli.output import check_free, text_stream, write_report
from skinrender.cli.streams import printable_lines

HELP = "compare images or frame folders (golden tests)"
USAGE = "A B [--out DIFF.png] [--json FILE] [options]"
EPILOG = """\
examples:
  skinrender diff golden/ frames/ --out diff.png
  skinrender diff golden/ frames/ --json - | jq .passed"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from skinrender.golden.compare import Thresholds

    limits = Thresholds()
    parser.add_argument("a", metavar="A", help="the expected image or frame folder (a golden)")
    parser.add_argument("b", metavar="B", help="the actual image or frame folder")
    parser.add_argument(
        "--tolerance",
        type=float,
        default=None,
        help=f"per-channel difference (0-255) that counts (default: {limits.tolerance:g})",
    )
    parser.add_argument(
        "--max-rms", type=float, default=None, help=f"largest accepted RMS (0-255) (default: {limits.max_rms:g})"
    )
    parser.add_argument(
        "--max-bad-pixels",
        type=float,
        default=None,
        help=f"largest accepted fraction of bad pixels (default: {limits.max_bad_pixels:g})",
    )
    parser.add_argument("--out", default=None, metavar="DIFF.png", help="write a difference picture (default: none)")
    parser.add_argument(
        "--json",
        default=None,
        metavar="FILE",
        help="write the metrics as JSON ('-': stdout, and the verdict to stderr) (default: none)",
    )
    parser.add_argument(
        "--overwrite", action="store_true", help="replace an existing --out or --json file (default: off)"
    )
    add_options(parser, ("limit",))


def run(args: argparse.Namespace) -> int:
    from skinrender.golden import Thresholds, compare_paths, diff_picture, load_image, write_png
    from skinrender.job import RenderJob

    max_pixels = RenderJob.from_options(given_options(args)).limits.max_diff_pixels
    check_free(args.json, args.overwrite)
    check_free(args.out, args.overwrite, stdout=False)
    given = {"tolerance": args.tolerance, "max_rms": args.max_rms, "max_bad_pixels": args.max_bad_pixels}
    thresholds = Thresholds(**{k: v for k, v in given.items() if v is not None})
    report = compare_paths(args.a, args.b, thresholds, max_pixels=max_pixels)
    if args.json:  # first: nothing printed on stderr can lose it
        write_report(args.json, report.to_json(), args.overwrite)
    # file names come from the folders: escaped for the terminal; stdout stays pure JSON
    print(printable_lines(report.format()), file=text_stream(args.json))
    if args.out:
        names = list(report.failed) or list(report.metrics)
        if names:
            a, b = report.paths(names[0])
            picture = diff_picture(load_image(a, max_pixels=max_pixels), load_image(b, max_pixels=max_pixels))
            write_png(args.out, picture, existing="overwrite" if args.overwrite else "refuse")
    return 0 if report.passed else 1
