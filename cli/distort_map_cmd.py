"""``camcal distort-map FILE --near N --far F [--api …] [--oversample S] -o map.npz|stmap.exr``:
the pinhole render (or cubemap) that holds a real lens's rays, and the map into its image."""

from __future__ import annotations

import argparse
from typing import Any

from . import options, output


def register(subparsers: Any) -> None:
    """Add the ``distort-map`` subcommand to an argparse subparsers object."""
    from camcal.formats import FORMATS

    parser = subparsers.add_parser(
        "distort-map",
        help="render camera and warp map that give a distorted camera's image",
        description="Choose the pinhole render camera (or, for wide fisheye lenses, the cubemap) whose frustum holds "
        "every ray of the distorted image at a resolution the warp never undersamples, print it and its projection "
        "matrix, and write the map from each distorted pixel to the render pixel it samples: map.npz (map_x, map_y "
        "float32 for cv2.remap, valid, face, the render camera) or stmap.exr (an ST map for compositors: "
        "R = s, G = t from the render's bottom-left corner, A = valid). docs/distortion.md.",
    )
    parser.add_argument("input", metavar="FILE", help="calibration file of the distorted camera")
    options.add_planes(parser)
    options.add_clip_space(parser)
    parser.add_argument(
        "--oversample",
        type=options.real,
        default=1.0,
        help="render pixels per distorted pixel step, at least, everywhere (default 1)",
    )
    parser.add_argument(
        "--cubemap",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="force a cubemap (--cubemap) or one pinhole render (--no-cubemap); default: the cheaper",
    )
    parser.add_argument(
        "-o", "--output", type=options.file_name, required=True, metavar="map.npz|stmap.exr", help="map file to write"
    )
    options.add_file_source(parser, FORMATS)
    parser.add_argument("--name", help="the camera of that name, in a file of several")
    parser.add_argument("--json", action="store_true", help="print one strict JSON document")
    parser.set_defaults(run=run)


def _write(result: Any, path: str) -> str:
    import numpy as np

    from camcal._staging import staged
    from camcal.errors import CamcalError

    lower = path.lower()
    if lower.endswith(".exr"):
        if result.is_cubemap:
            raise CamcalError(
                "-o: an ST map (.exr) addresses one render image and this lens's render is a cubemap; "
                "write map.npz instead"
            )
        from camcal.lens_shader import write_st_map

        write_st_map(result, path)
        return "ST map: R = s, G = t (0..1 from the render's bottom-left corner), A = valid; float32 EXR"
    if not lower.endswith(".npz"):
        raise CamcalError(f"-o must name a .npz or .exr file; got {path!r}")
    K = result.render_intrinsics
    with staged(path) as (temporary,), open(temporary, "wb") as stream:
        np.savez(
            stream,
            map_x=result.map_x,
            map_y=result.map_y,
            valid=result.valid,
            face=result.face,
            render_K=np.asarray(K.matrix(), np.float64),
            render_size=np.array(result.render_size),
            projection=result.projection,
            face_names=np.array([f.name for f in result.faces]),
            face_views=np.stack([f.view for f in result.faces]),
        )
    return (
        "map_x, map_y (float32, for cv2.remap on the render"
        + (" atlas" if result.is_cubemap else "")
        + "), valid, face, render_K, render_size, projection, face_names, face_views"
    )


def run(args: argparse.Namespace) -> int:
    """Compute and write the map; returns 0. Bad input raises :class:`camcal.CamcalError`."""
    import camcal
    from camcal.errors import CamcalError

    record = options.lens_record(args, "the map is the identity of a plain pinhole render")
    space = options.clip_space(args)
    if not args.output.lower().endswith((".npz", ".exr")):
        raise CamcalError(f"-o must name a .npz or .exr file; got {args.output!r}")
    try:
        result = camcal.distorted_render(
            record, args.near, args.far, api=space, oversample=args.oversample, cubemap=args.cubemap
        )
    except CamcalError as error:
        if error.problem.startswith("oversample"):
            raise CamcalError(f"--oversample must be in (0, 16]; got {args.oversample!r}") from None
        raise CamcalError(
            error.problem.replace("cubemap=True", "--cubemap").replace("oversample", "--oversample")
        ) from None
    K = result.render_intrinsics
    camera = record.intrinsics
    kind = "cubemap" if result.is_cubemap else "pinhole"
    intrinsics = output.intrinsics_fields(K, skew=False)
    # everything printed is formatted (and checked finite) before the file is written
    if args.json:
        text = output.dumps(
            {
                "camera": {
                    "name": record.name,
                    "model": record.distortion.model if record.distortion else None,
                    "width": int(camera.width),
                    "height": int(camera.height),
                },
                "render": {
                    "kind": kind,
                    "intrinsics": intrinsics,
                    "pixel_convention": "opencv",
                    "faces": [{"name": f.name, "view": output.rows(f.view), "atlas_row": f.rows} for f in result.faces],
                },
                "projection": output.rows(result.projection),
                "api": args.api,
                "clip_space": space.name,
                "near": output.number(args.near),
                "far": output.number(args.far),
                "oversample": args.oversample,
                "valid_fraction": float(result.valid.mean()),
                "output": args.output,
            }
        )
        _write(result, args.output)
        print(text)
        return 0
    model = record.distortion.model if record.distortion else "no"
    lines = [
        f"distorted camera: {model} distortion, {int(camera.width)}x{int(camera.height)}",
        f"render camera ({kind}{', ' + str(len(result.faces)) + ' faces' if result.is_cubemap else ''}, "
        f"OpenCV pixel convention): fx={intrinsics['fx']:.10g} fy={intrinsics['fy']:.10g} "
        f"cx={intrinsics['cx']:.10g} cy={intrinsics['cy']:.10g} {intrinsics['width']}x{intrinsics['height']} "
        f"(oversample {args.oversample:g})",
        f"projection (api {args.api}, {space.name}, near {output.plane(args.near)}, far {output.plane(args.far)}):",
        output.matrix_text(result.projection),
    ]
    if result.is_cubemap:
        for face in result.faces:
            lines.append(
                f"face {face.name} (atlas rows {face.rows}..{face.rows + intrinsics['height'] - 1}): "
                "draw with projection @ view @ V_camera, view ="
            )
            lines.append(output.matrix_text(face.view))
    lines.append(f"valid pixels: {100 * float(result.valid.mean()):.4g} %")
    written = _write(result, args.output)
    print("\n".join([*lines, f"wrote {args.output}: {written}"]))
    return 0
