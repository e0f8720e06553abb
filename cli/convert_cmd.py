"""``camcal convert INPUT --to FORMAT [-o OUTPUT]``: rewrite a calibration in another format."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from . import options, output


def register(subparsers: Any) -> None:
    """Add the ``convert`` subcommand to an argparse subparsers object."""
    from camcal.formats import FORMATS, WRITABLE_FORMATS

    parser = subparsers.add_parser(
        "convert",
        help="convert a calibration file to another format",
        description="Read a calibration file and write it in another format (to stdout without "
        "-o; for COLMAP, stdout gets cameras.txt). Intrinsics keep their meaning: "
        "pixel conventions are converted. An existing OUTPUT is replaced only with --force. "
        "COLMAP output is a model folder (cameras, images, points3D; -o DIR, or -o "
        "DIR/cameras.txt, .bin for binary), written all or nothing; COLMAP input keeps its ids.",
    )
    parser.add_argument("input", metavar="INPUT", help="calibration file to read")
    options.add_format_out(parser, WRITABLE_FORMATS, "format to write", required=True)
    parser.add_argument(
        "-o",
        "--output",
        type=options.file_name,
        metavar="OUTPUT",
        help="file to write, or a COLMAP model folder (default: stdout)",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="replace OUTPUT (and, for COLMAP, the model files in its folder) if it exists",
    )
    parser.add_argument(
        "--binary", action="store_true", help="COLMAP: write the binary model (cameras.bin, images.bin, points3D.bin)"
    )
    options.add_file_source(parser, FORMATS, what="INPUT")
    parser.add_argument("--name", metavar="NAME", help="convert only the camera of this name")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Convert; returns 0. Bad input raises :class:`camcal.CamcalError`."""
    from pathlib import Path

    from camcal import formats
    from camcal.errors import CamcalError
    from camcal.formats import colmap

    size = tuple(args.image_size) if args.image_size else None
    if args.binary and args.to != "colmap":
        raise CamcalError("--binary is for --to colmap only")
    cameras: object
    if args.name is not None:
        cameras = [formats.load(args.input, args.format_in, name=args.name, image_size=size)]
    elif args.to == "colmap" and args.output is not None:
        cameras = formats.load_batch(args.input, args.format_in, image_size=size)  # keeps COLMAP ids
    else:
        cameras = formats.load_all(args.input, args.format_in, image_size=size)
    with output.distortion_warnings():
        if args.output is None:
            text = formats.dumps(cameras, args.to)  # type: ignore[arg-type]
        elif args.to == "colmap":
            colmap.save(cameras, args.output, binary=True if args.binary else None, overwrite=bool(args.force))
        else:
            if Path(args.output).exists() and not args.force:
                raise CamcalError(f"{args.output}: exists; pass --force to replace it")
            formats.save(cameras, args.output, args.to)  # type: ignore[arg-type]
    if args.output is None:
        sys.stdout.write(text)
    return 0
