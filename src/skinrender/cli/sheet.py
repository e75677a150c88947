"""`skinrender sheet PATH... --out DIR`: a contact sheet and an HTML gallery of rendered outputs."""

from __future__ import annotations

import argparse
import sys

from skinrender.cli.options import add_options, given_options
from skinrender.options import parse_options, size
from skinrender.terminal import printable

HELP = "write a contact sheet and an HTML gallery of rendered outputs"
USAGE = "PATH... --out DIR [options]"
EPILOG = """\
examples:
  skinrender sheet renders/ --out review/
  skinrender sheet walk.mp4 run.mp4 --out review/ --columns 2 --thumbnail-time 1.5"""
SHEET_ROWS = ("thumbnail_time", "fps")  # rows of the option table the sheet takes, as render and manifests spell them


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from skinrender.review import DEFAULT_COLUMNS, DEFAULT_THUMB_SIZE

    parser.add_argument(
        "paths", nargs="+", metavar="PATH", help="videos, images or folders of outputs (searched recursively)"
    )
    parser.add_argument("--out", required=True, metavar="DIR", help="folder for index.html, sheet.png and thumbs/")
    parser.add_argument(
        "--columns",
        type=int,
        default=DEFAULT_COLUMNS,
        help=f"thumbnails per row of the contact sheet (default: {DEFAULT_COLUMNS})",
    )
    width, height = DEFAULT_THUMB_SIZE
    parser.add_argument(
        "--thumb-size",
        default=f"{width}x{height}",
        metavar="WxH",
        help=f"the box each thumbnail is fitted into (default: {width}x{height})",
    )
    parser.add_argument("--title", default=None, help="title of the HTML page (default: the paths given)")
    parser.add_argument("--overwrite", action="store_true", help="replace a gallery already in --out")
    add_options(parser, SHEET_ROWS)  # --fps: of image sequences, to find the frame at --thumbnail-time


def run(args: argparse.Namespace) -> int:
    from skinrender.errors import OptionError
    from skinrender.review import sheet_command

    try:
        thumb_size = size(args.thumb_size)
    except ValueError as exc:
        raise OptionError(str(exc), option="thumb_size", value=args.thumb_size) from None
    given = given_options(args)
    values = parse_options({name: given[name] for name in SHEET_ROWS if name in given})
    page = sheet_command(
        args.paths,
        args.out,
        columns=args.columns,
        thumb_size=thumb_size,
        title=args.title,
        overwrite=args.overwrite,
        thumbnail_time=values.get("thumbnail_time"),
        fps=None if "fps" not in values else float(values["fps"]),
    )
    print(printable(f"wrote {page}"), file=sys.stderr)
    return 0
