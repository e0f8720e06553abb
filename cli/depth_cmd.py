"""``camcal depth``: depth-buffer values ⇄ metric depth, the depth resolution at distances, and
whole depth-buffer images (``--input depth.png|.npy|.exr|.pfm|.tiff -o metric.npy|.exr|.png``)."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

import camcal
from camcal.depth import DEPTH_FORMATS

from . import depth_image, options, output


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "depth",
        help="depth buffer ⇄ metric depth, depth resolution",
        description="Convert depth-buffer values (glDepthRange(0, 1)) to eye distances (--buffer) or eye "
        "distances to buffer values with the buffer's depth resolution there (--distance), for the clip "
        "space of --api (and its overrides).",
    )
    values = parser.add_mutually_exclusive_group(required=True)
    values.add_argument("--buffer", nargs="+", metavar="VALUE", type=options.real, help="depth-buffer values in [0, 1]")
    values.add_argument("--distance", nargs="+", metavar="D", type=options.real, help="eye distances (> 0)")
    values.add_argument(
        "--input",
        metavar="IMAGE",
        help="a depth-buffer image (.png, .npy, .exr, .pfm, .tif/.tiff) to linearise into eye distances; needs -o",
    )
    parser.add_argument(
        "-o",
        "--output",
        type=options.file_name,
        metavar="OUT",
        help="with --input: the distance image to write (.npy, .exr, "
        ".pfm, .tif/.tiff as float32; .png as uint16 millimetres, 0 = no depth)",
    )
    parser.add_argument(
        "--mask-invalid",
        action="store_true",
        help="with --input: write buffer values outside [0, 1] "
        "(and NaN) as no depth (NaN; 0 in a PNG) instead of refusing the image",
    )
    group = parser.add_argument_group("planes")
    options.add_planes(group)
    options.add_clip_space(parser)
    parser.add_argument(
        "--depth-format",
        choices=DEPTH_FORMATS,
        help="depth-buffer format: of --input (default: from its dtype, uint16 -> unorm16, uint32 -> "
        "unorm24, float -> float32), or for the resolution (default unorm24)",
    )
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    space = options.clip_space(args)
    if args.input is not None:
        return depth_image.run(args, space)
    if args.output is not None or args.mask_invalid:
        raise camcal.CamcalError("-o and --mask-invalid go with --input IMAGE")
    args.depth_format = args.depth_format or "unorm24"
    if args.buffer is not None:
        buffer = np.array(args.buffer)
        if not np.all((buffer >= 0) & (buffer <= 1)):
            bad = float(buffer[~((buffer >= 0) & (buffer <= 1))][0])
            raise camcal.CamcalError(f"--buffer values must lie in [0, 1] (glDepthRange(0, 1)); got {bad!r}")
        distance = np.asarray(camcal.distance_from_depth_buffer(buffer, args.near, args.far, api=space), dtype=float)
    else:
        distance = np.array(args.distance)
        if not np.all(np.isfinite(distance) & (distance > 0)):
            bad = float(distance[~(np.isfinite(distance) & (distance > 0))][0])
            raise camcal.CamcalError(f"--distance values must be positive and finite; got {bad!r}")
        if args.far > args.near > 0 and not np.all((distance >= args.near) & (distance <= args.far)):
            bad = float(distance[~((distance >= args.near) & (distance <= args.far))][0])
            raise camcal.CamcalError(
                f"--distance values must lie within [--near, --far] = [{args.near!r}, "
                f"{args.far!r}] (a point outside is clipped: no depth-buffer value); got {bad!r}"
            )
        buffer = np.asarray(camcal.depth_buffer_from_distance(distance, args.near, args.far, api=space), dtype=float)
    resolution = np.asarray(
        camcal.depth_resolution(
            np.where(np.isfinite(distance), distance, args.near), args.near, args.far, args.depth_format, api=space
        ),
        dtype=float,
    )
    rows = [
        {"buffer": float(b), "distance": output.number(d), "resolution": output.number(r) if np.isfinite(d) else None}
        for b, d, r in zip(buffer, distance, resolution, strict=True)
    ]
    if args.json:
        print(
            output.dumps(
                {
                    "near": output.number(args.near),
                    "far": output.number(args.far),
                    "clip_space": space.name,
                    "depth_format": args.depth_format,
                    "values": rows,
                }
            )
        )
    else:
        print(
            f"{space.name}, near {output.plane(args.near)}, far {output.plane(args.far)}, "
            f"resolution for a {args.depth_format} buffer"
        )
        print(f"{'buffer':>22}  {'distance':>22}  {'resolution':>12}")
        for row in rows:
            d = "inf" if row["distance"] is None else repr(row["distance"])
            r = "-" if row["resolution"] is None else f"{row['resolution']:.3g}"
            print(f"{row['buffer']!r:>22}  {d:>22}  {r:>12}")
    return 0
