"""``camcal verify``: reproject synthetic points through OpenCV, kornia and the matrix."""

from __future__ import annotations

import argparse
from typing import Any

from camcal.verification import verify

from . import options, output


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "verify", help="check the matrix by reprojection",
        description="Project seeded synthetic points inside the frustum with cv2.projectPoints, kornia and the "
        "projection matrix; compare with the pixels they came from. Exit 0 when all agree within tolerance, 1 if not.",
    )
    options.add_camera(parser)
    options.add_clip_space(parser)
    parser.add_argument("--points", type=int, default=1000, help="random points besides the 8 corners (default 1000)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--tolerance", type=float, default=1e-6, help="pixel tolerance (default 1e-6 px)")
    parser.add_argument("--json", action="store_true", help="print JSON (keys: ok, max_pixel_error, …)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    report = verify(options.camera(args), args.near, args.far, pixel_convention=args.pixel_convention,
                    api=options.clip_space(args), points=args.points, seed=args.seed, tolerance_px=args.tolerance)
    if args.json:
        print(output.dumps(report.as_dict()))
    else:
        print(f"{'PASS' if report.ok else 'FAIL'}: {report.points} points, max pixel error "
              f"{report.max_pixel_error:.3g} px (tolerance {report.tolerance_px:g}), max NDC depth error "
              f"{report.max_ndc_depth_error:.3g}, inside clip volume: {'yes' if report.inside_clip_volume else 'NO'}")
        for path, error in report.pixel_errors.items():
            print(f"  {path:>7}: {error:.3g} px")
        for path, reason in report.skipped.items():
            print(f"  {path:>7}: skipped ({reason})")
    return 0 if report.ok else 1
