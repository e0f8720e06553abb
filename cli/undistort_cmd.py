"""``camcal undistort FILE [--alpha A] [--size W H] -o NEW_CALIBRATION [--maps maps.npz]``:
the pinhole calibration of the undistorted images (and the cv2.remap tables that make them)."""

from __future__ import annotations

import argparse
from typing import Any

from . import options, output


def register(subparsers: Any) -> None:
    """Add the ``undistort`` subcommand to an argparse subparsers object."""
    from camcal.formats import FORMATS, WRITABLE_FORMATS

    parser = subparsers.add_parser(
        "undistort",
        help="write the pinhole calibration of the undistorted images",
        description="Choose the pinhole camera of the undistorted images as cv2.getOptimalNewCameraMatrix does "
        "(cv2.fisheye.estimateNewCameraMatrixForUndistortRectify for the equidistant model) and write it as a "
        "calibration without distortion; its matrices then come from to-gl as usual. --maps also writes the "
        "float32 cv2.remap tables (map_x, map_y) that undistort the images (docs/distortion.md).",
    )
    parser.add_argument("input", metavar="FILE", help="calibration file of the distorted camera")
    parser.add_argument(
        "--alpha",
        type=options.real,
        default=0.0,
        help="0: keep only pixels that see the scene (default); 1: keep every source pixel",
    )
    parser.add_argument(
        "--size",
        nargs=2,
        type=options.whole,
        metavar=("W", "H"),
        help="size of the undistorted images (default: the camera's)",
    )
    parser.add_argument(
        "-o",
        "--output",
        type=options.file_name,
        required=True,
        metavar="NEW_CALIBRATION",
        help="calibration file to write (format from --to, else from the name)",
    )
    options.add_format_out(
        parser, WRITABLE_FORMATS, "format to write (default: from the name, else the input's format)"
    )
    parser.add_argument(
        "--maps", type=options.file_name, metavar="maps.npz", help="also write map_x, map_y (float32) for cv2.remap"
    )
    options.add_file_source(parser, FORMATS)
    parser.add_argument("--name", help="the camera of that name, in a file of several")
    parser.add_argument("--json", action="store_true", help="print the new camera as JSON")
    parser.set_defaults(run=run)


def _save(new: Any, args: argparse.Namespace, record: Any) -> None:
    """Write ``new`` in --to's format, else the one the output's name says, else the input's."""
    from camcal import formats
    from camcal.errors import CamcalError

    fmt = args.to
    if fmt is None:
        try:
            formats.save(new, args.output)
            return
        except CamcalError as error:
            if "cannot tell which format" not in str(error):
                raise
            if record.source_format not in formats.WRITABLE_FORMATS:
                raise CamcalError(
                    f"cannot tell which format to write {args.output!r} in from its name; pass --to "
                    f"one of {', '.join(formats.WRITABLE_FORMATS)}"
                ) from None
            fmt = record.source_format
    formats.save(new, args.output, fmt)


def run(args: argparse.Namespace) -> int:
    """Undistort; returns 0. Bad input raises :class:`camcal.CamcalError`."""
    import numpy as np

    import camcal
    from camcal._staging import staged
    from camcal.errors import CamcalError

    record = options.lens_record(args, "the new calibration has the same intrinsics")
    try:
        new = camcal.undistort_camera(record, alpha=args.alpha, size=tuple(args.size) if args.size else None)
    except CamcalError as error:
        if error.problem.startswith("alpha"):
            raise CamcalError(f"--alpha must be in [0, 1]; got {args.alpha!r}") from None
        if error.problem.startswith("size"):
            raise CamcalError(f"--size: {error.problem}") from None
        raise
    maps = camcal.undistort_maps(record, new) if args.maps else None
    with staged(*([args.maps] if args.maps else [])) as temporaries:
        if maps is not None:
            with open(temporaries[0], "wb") as stream:
                np.savez(stream, map_x=maps[0], map_y=maps[1])
        _save(new, args, record)
    K = new.intrinsics
    doc = {
        "output": args.output,
        "maps": args.maps,
        "alpha": args.alpha,
        "intrinsics": output.intrinsics_fields(K),
        "pixel_convention": "opencv",
    }
    if args.json:
        print(output.dumps(doc))
    else:
        print(
            f"undistorted camera (OpenCV pixel convention): fx={float(K.fx):.10g} fy={float(K.fy):.10g} "
            f"cx={float(K.cx):.10g} cy={float(K.cy):.10g} {int(K.width)}x{int(K.height)}, no distortion"
        )
        print(f"wrote {args.output}" + (f" and {args.maps} (map_x, map_y float32 for cv2.remap)" if args.maps else ""))
    return 0
