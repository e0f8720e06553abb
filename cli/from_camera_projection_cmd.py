"""``camcal from-camera-projection``: a 3x4 camera projection P = K [R | t] → K, R, t and render matrices."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

import camcal

from . import options, output, to_gl_cmd
from .to_gl_cmd import LAYOUTS


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "from-camera-projection",
        help="3x4 camera projection P = K [R | t] → K, R, t and render matrices",
        description="Decompose a 3x4 camera projection P = K [R | t] (KITTI's P_rect_02, a DLT result, "
        "cv2's projectionMatrix) by RQ decomposition with fx, fy > 0 and det R = +1, and print K, R, t "
        "with the render projection, view and view-projection matrices.",
    )
    parser.add_argument("--P", dest="camera_projection", required=True, help='12 numbers, row by row: "p00 p01 … p23"')
    parser.add_argument("--width", type=options.whole, required=True, help="image width in pixels")
    parser.add_argument("--height", type=options.whole, required=True, help="image height in pixels")
    group = parser.add_argument_group("planes and conventions")
    options.add_planes(group)
    options.add_pixel_convention(group)
    options.add_clip_space(parser)
    parser.add_argument("--layout", default="row_major", choices=LAYOUTS, help="as for to-gl")
    parser.add_argument("--format", default="text", choices=("text", "json"), help="output format (default text)")
    parser.add_argument("--json", action="store_true", help="the same as --format json")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    P = np.array(options.numbers(args.camera_projection, 12, "--P")).reshape(3, 4)
    K, R_, t_ = camcal.intrinsics_from_camera_projection(P, args.width, args.height)
    R, t = np.asarray(R_), np.asarray(t_)  # numpy in, numpy out
    space = options.clip_space(args)
    doc = to_gl_cmd.document(K, args.near, args.far, args.pixel_convention, space, args.api, args.layout, (R, t))
    doc["camera_projection"] = [[float(v) for v in row] for row in P]
    if args.json or args.format == "json":
        print(output.dumps(doc))
    else:
        print("K =\n" + output.matrix_text(K.matrix()))
        print("R (world → camera, OpenCV) =\n" + output.matrix_text(R))
        print("t = " + ", ".join(repr(float(v)) for v in t))
        print(to_gl_cmd.text(doc))
    return 0
