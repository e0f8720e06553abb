"""``camcal show FILE [-o cameras.html | cameras.png]``: draw the cameras of a file in world space."""

from __future__ import annotations

import argparse
from typing import Any

from . import options


def register(subparsers: Any) -> None:
    """Add the ``show`` subcommand to an argparse subparsers object."""
    from camcal.formats import FORMATS

    parser = subparsers.add_parser(
        "show",
        help="draw every posed camera of a file (frustums, axes, sparse points) as HTML or PNG",
        description="Draw every posed camera of FILE in world space: frustums scaled to the scene, camera axes "
        "(x red, y green, optical axis blue), image names on hover, and COLMAP's sparse points "
        "(points3D beside an images.txt, subsampled). Cameras that `camcal check` finds looking "
        "away from the scene are red. .html is interactive and self-contained (opens offline); "
        ".png is a still image. Needs pip install 'camcal[show]'.",
    )
    parser.add_argument("file", metavar="FILE", help="file with the cameras (images.txt, transforms.json, …)")
    parser.add_argument(
        "-o",
        "--output",
        type=options.file_name,
        metavar="OUT",
        default="cameras.html",
        help="file to write: .html (plotly, interactive) or .png (matplotlib); default cameras.html",
    )
    options.add_scene_points(parser, "draw no points")
    parser.add_argument(
        "--max-points",
        type=options.whole,
        default=20000,
        metavar="N",
        help="draw at most N points (a fixed random subsample; default 20000)",
    )
    parser.add_argument(
        "--depth",
        type=options.real,
        metavar="D",
        help="frustum depth in world units (default: half the typical spacing of the cameras)",
    )
    parser.add_argument("--title", help="title of the figure (default: counts of cameras and points)")
    options.add_file_source(parser, FORMATS)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Draw; returns 0. Bad input (or a missing plotting package) raises :class:`camcal.CamcalError`."""
    from camcal.dataset_check import check_dataset
    from camcal.errors import CamcalError
    from camcal.show import plot_cameras

    from .check_cmd import load_dataset

    if args.max_points < 0:
        raise CamcalError(f"--max-points must be >= 0; got {args.max_points}")
    if args.depth is not None and not (0 < args.depth < float("inf")):
        raise CamcalError(f"--depth must be a positive finite number; got {args.depth}")
    _, cameras, points = load_dataset(args)
    report = check_dataset(cameras, points)
    flagged = [i for f in report.findings if f.kind == "looks_away" for i in f.indices]
    path = plot_cameras(
        cameras,
        args.output,
        points=points,
        title=args.title,
        max_points=args.max_points,
        flagged=flagged,
        depth=args.depth,
    )
    posed = sum(c.has_pose for c in cameras)
    drawn = f", {min(len(points), args.max_points)} of {len(points)} points" if points is not None else ""
    away = f"; {len(flagged)} looking away from the scene (red)" if flagged else ""
    print(f"wrote {path}: {posed} camera{'s' if posed != 1 else ''}{drawn}{away}")
    return 0
