"""``camcal info FILE [--json]``: what a calibration file says about its cameras."""

from __future__ import annotations

import argparse
from typing import Any

from camcal.errors import CamcalError

from . import options, output


def register(subparsers: Any) -> None:
    """Add the ``info`` subcommand to an argparse subparsers object."""
    from camcal.formats import FORMATS

    parser = subparsers.add_parser(
        "info",
        help="describe the cameras of a calibration file",
        description="Print image size, intrinsics (OpenCV pixel convention), fields of view, "
        "principal point offset and distortion of every camera in FILE.",
    )
    parser.add_argument("file", metavar="FILE", help="calibration file to read")
    parser.add_argument("--json", action="store_true", help="print one strict JSON document")
    options.add_file_source(parser, FORMATS)
    parser.set_defaults(run=run)


def _number(value: float) -> str:
    return f"{value:.10g}"


def _text(summary: dict[str, Any]) -> str:
    lines = [f"camera {summary['name']!r}" if summary["name"] is not None else "camera"]

    def row(label: str, value: str) -> None:
        lines.append(f"  {label:<17} {value}")

    row("image size", f"{summary['width']} x {summary['height']} pixels")
    row("fx, fy", f"{_number(summary['fx'])}, {_number(summary['fy'])}")
    row(
        "cx, cy",
        f"{_number(summary['cx'])}, {_number(summary['cy'])} "
        "(OpenCV convention: (0, 0) is the centre of the top-left pixel)",
    )
    dx, dy = summary["principal_point_offset"]
    row("principal point", f"{_number(dx)}, {_number(dy)} pixels from the image centre")
    if summary["skew"]:
        row("skew", _number(summary["skew"]))
    row(
        "field of view",
        f"{summary['fov_horizontal_deg']:.4g}° horizontal, {summary['fov_vertical_deg']:.4g}° "
        f"vertical, {summary['fov_diagonal_deg']:.4g}° diagonal (pinhole, edge to edge)",
    )
    row("distortion", _distortion_text(summary))
    if summary["has_pose"]:
        row("camera centre", ", ".join(_number(v) for v in summary["camera_centre"]) + " (world)")
    return "\n".join(lines)


def _distortion_fields(distortion: Any) -> dict[str, Any]:
    """``distortion_in_file`` (does the file store a distortion model at all) and
    ``distortion_all_zero`` (it does, and every coefficient is zero), from a camera's
    distortion: ``None`` means the file has none; a reader that knows where the
    coefficients came from may set ``distortion.source`` (shown as given)."""
    return {
        "distortion_in_file": distortion is not None,
        "distortion_all_zero": distortion is not None and not any(distortion.coefficients),
        "distortion_source": None if distortion is None else getattr(distortion, "source", None),
    }


def _distortion_text(summary: dict[str, Any]) -> str:
    if not summary["distortion_in_file"]:
        return "none in the file (no distortion model stored)"
    source = f" (from {summary['distortion_source']})" if summary.get("distortion_source") else ""
    if summary["distortion_all_zero"]:
        return f"{summary['distortion_model']}, every coefficient zero (stored as an undistorted lens){source}"
    coefficients = " ".join(f"{k}={_number(v)}" for k, v in summary["distortion_coefficients"].items())
    return f"{summary['distortion_model']}: {coefficients}{source}"


def run(args: argparse.Namespace) -> int:
    """Describe; returns 0. Bad input raises :class:`camcal.CamcalError`."""
    from camcal import formats

    size = tuple(args.image_size) if args.image_size else None
    format_name = args.format_in or formats.detect_format(args.file)
    cameras = formats.load_batch(args.file, format_name, image_size=size)  # arrays; describe once per camera
    summaries = cameras.describe()
    assert cameras.groups is not None
    fields = [_distortion_fields(distortion) for distortion in cameras.distortions]
    for summary, group in zip(summaries, cameras.groups.tolist(), strict=True):
        summary |= fields[group]
    for i, error in output.non_finite(summaries):
        K = cameras[i].intrinsics
        raise CamcalError(
            f"{args.file}: camera {i}: its {error.where} is {error.value!r} for fx = {K.fx!r}, "
            f"fy = {K.fy!r}: the intrinsics are out of the range camcal computes in"
        )
    if args.json:
        output.emit_json({"file": str(args.file), "format": format_name, "cameras": summaries})
        return 0
    count = f"{len(cameras)} camera" + ("s" if len(cameras) != 1 else "")
    output.emit(f"{args.file}: {format_name}, {count}\n" + "\n".join(_text(s) for s in summaries))
    return 0
