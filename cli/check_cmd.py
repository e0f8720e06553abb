"""``camcal check FILE [--json] [--fix -o OUT]``: the convention check of a whole dataset.

Exit status: 0 clean, 1 with findings (after ``--fix``: findings left in the corrected
cameras), 2 invalid input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from camcal.errors import CamcalError

from . import options, output


def register(subparsers: Any) -> None:
    """Add the ``check`` subcommand to an argparse subparsers object."""
    from camcal.formats import FORMATS, WRITABLE_FORMATS

    parser = subparsers.add_parser(
        "check",
        help="check a dataset's cameras for convention errors (poses looking away, half-pixel principal points, …)",
        description="Check every camera of FILE: cameras that look away from the scene (COLMAP's points3D beside "
        "an images.txt, else the cameras' common look-at point) and the pose reading that fixes them "
        "(inverted, OpenGL axes, both, a y flip), non-rigid rotations, duplicate poses, outlier "
        "intrinsics, principal points half a pixel off in the file's pixel convention, image sizes "
        "that disagree with the intrinsics. Exit 0 clean, 1 findings, 2 invalid input.",
    )
    parser.add_argument("file", metavar="FILE", help="file with the cameras (images.txt, transforms.json, …)")
    parser.add_argument("--json", action="store_true", help="print one strict JSON document")
    options.add_scene_points(parser, "ignore points3D; test against the look-at point")
    parser.add_argument(
        "--fix", action="store_true", help="write the cameras with each finding's fixing reading applied to -o OUT"
    )
    parser.add_argument(
        "-o",
        "--output",
        type=options.file_name,
        metavar="OUT",
        help="file --fix writes (format from its name, or --to)",
    )
    parser.add_argument("--force", action="store_true", help="with --fix: replace OUT if it exists")
    options.add_format_out(parser, WRITABLE_FORMATS, "format --fix writes (default: OUT's name, else FILE's)")
    options.add_file_source(parser, FORMATS)
    parser.set_defaults(run=run)


def load_dataset(args: argparse.Namespace) -> tuple[str, list[Any], Any]:
    """(format, cameras, points or None) of ``args.file``, as ``check`` and ``show`` read them."""
    from camcal import formats
    from camcal.formats import colmap_points

    size = tuple(args.image_size) if args.image_size else None
    format_name = args.format_in or formats.detect_format(args.file)
    cameras = formats.load_all(args.file, format_name, image_size=size)
    if args.points is not None and args.no_points:
        raise CamcalError("--points and --no-points exclude each other")
    points_path = None if args.no_points else (args.points or colmap_points.points_beside(args.file))
    points = colmap_points.load_colmap_points(points_path) if points_path is not None else None
    if points is not None and len(points.xyz) == 0:  # an empty points3D (a model of known poses)
        points = None
    return format_name, cameras, points


def _refused_poses(args: argparse.Namespace, error: CamcalError) -> tuple[str, list[Any]] | None:
    """(format, findings) for a NeRF / Blender file refused for pose matrices that are not
    rotations (mirrored, scaled), or None when that is not why it was refused."""
    import json

    from camcal import formats
    from camcal.dataset_check import check_pose_matrices
    from camcal.formats._io import read_text

    if "not a rotation" not in str(error):
        return None
    format_name = args.format_in or formats.detect_format(args.file)
    try:
        document = json.loads(read_text(args.file))
        if format_name == "nerf":
            frames = document["frames"]
            matrices = [frame["transform_matrix"] for frame in frames]
            names = [str(frame.get("file_path", f"frames[{k}]")) for k, frame in enumerate(frames)]
        elif format_name == "blender":
            matrices, names = [document["matrix_world"]], [str(document.get("name", "camera"))]
        else:
            return None
        findings = check_pose_matrices(matrices, names)
    except (ValueError, TypeError, KeyError, IndexError, CamcalError):
        return None
    return (format_name, findings) if findings else None


def _output_format(args: argparse.Namespace, format_in: str) -> str | None:
    from camcal.formats import WRITABLE_FORMATS

    if args.to is not None:
        return str(args.to)
    name = str(args.output)
    if name.endswith(("cameras.txt", "images.txt", ".xml")) or (name.endswith(".json") and "transforms" in name):
        return None  # camcal.save tells from the name
    if format_in in WRITABLE_FORMATS:
        return format_in
    raise CamcalError(f"--fix: cannot tell which format to write {name!r} in ({format_in} is read-only); pass --to")


def run(args: argparse.Namespace) -> int:
    """Check; returns 0 (clean), 1 (findings). Bad input raises :class:`camcal.CamcalError`."""
    from camcal import formats
    from camcal.dataset_check import check_dataset

    if args.fix != (args.output is not None):
        raise CamcalError("--fix and -o OUT go together (--fix writes the corrected cameras to OUT)")
    if args.to is not None and not args.fix:
        raise CamcalError("--to names the format --fix writes; it needs --fix -o OUT")
    if args.output is not None and Path(args.output).is_file() and not args.force:
        raise CamcalError(f"{args.output}: exists; pass --force to replace it")
    try:
        format_name, cameras, points = load_dataset(args)
    except CamcalError as error:
        refused = _refused_poses(args, error)
        if refused is None:
            raise
        format_name, findings = refused
        note = "the other checks need every pose read as a rotation: fix these first"
        if args.json:
            print(
                output.dumps(
                    {
                        "file": str(args.file),
                        "format": format_name,
                        "clean": False,
                        "findings": [f.to_dict() for f in findings],
                        "notes": [note],
                    }
                )
            )
        else:
            print(f"{args.file}: {format_name}, pose matrices that are not rotations")
            for finding in findings:
                print(f"{finding.kind}: {finding.summary}")
                print(f"  cameras: {', '.join(finding.cameras[:8])}" + (" …" if len(finding.cameras) > 8 else ""))
            print(f"note: {note}")
        if args.fix:
            print("--fix wrote nothing: the poses are not rotations", file=sys.stderr)
        return 1
    report = check_dataset(cameras, points)
    document: dict[str, Any] = {"file": str(args.file), "format": format_name, **report.to_dict()}
    lines = [f"{args.file}: {format_name}, {report.text()}"]
    status = 0 if report.clean else 1
    if args.fix:
        if report.fixable:
            fixed = report.fixed_cameras()
            with output.distortion_warnings():
                formats.save(fixed, args.output, _output_format(args, format_name))
            after = check_dataset(fixed, points)
            applied = [{"reading": f.fix, "cameras": len(f.fix_indices)} for f in report.findings if f.fix]
            document["fix"] = {"written": str(args.output), "applied": applied, "after": after.to_dict()}
            lines.append(
                f"--fix wrote {args.output}: "
                + "; ".join(
                    f"reading {a['reading']} applied to {a['cameras']} camera{'s' if a['cameras'] != 1 else ''}"
                    for a in applied
                )
            )
            lines.append(
                "after the fix: "
                + (
                    "clean"
                    if after.clean
                    else f"{len(after.findings)} finding(s) left: " + ", ".join(f.kind for f in after.findings)
                )
            )
            status = 0 if after.clean else 1
        else:
            document["fix"] = {"written": None, "applied": [], "after": None}
            lines.append(
                "--fix wrote nothing: "
                + ("the dataset is clean" if report.clean else "no reading explains all the cameras of any finding")
            )
    if args.json:
        print(output.dumps(document))
    else:
        print("\n".join(lines))
    return status
