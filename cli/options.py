"""Arguments shared by several subcommands, and turning them into library values."""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import camcal
from camcal.conventions import API_PRESETS, DEPTH_RANGES, HANDEDNESS, NDC_Y
from camcal.errors import CamcalError
from camcal.intrinsics import PIXEL_CONVENTIONS

from .output import warn

CAMERA_FIELDS = ("fx", "fy", "cx", "cy", "width", "height")

_DECIMAL = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_WHOLE = re.compile(r"[+-]?[0-9]{1,18}")
_INFINITY = ("inf", "+inf")


def _shown(text: str) -> str:
    return repr(text) if len(text) <= 40 else f"{text[:24]!r}… ({len(text)} characters)"


def real(text: str) -> float:
    """A finite number written in plain ASCII decimal or scientific notation (``-1.5e3``):
    the argparse type of every numeric flag. Unicode digits, underscores, hex, ``nan`` and
    ``inf`` are refused (an infinite far plane is :func:`far_plane`'s)."""
    if not _DECIMAL.fullmatch(text.strip(" \t")):
        raise argparse.ArgumentTypeError(
            f"{_shown(text)} is not a number (ASCII decimal or scientific notation, e.g. 0.1 or 1e-3)"
        )
    value = float(text.strip(" \t"))
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{_shown(text)} is beyond the float range (about ±1.8e308)")
    return value


def file_name(text: str) -> str:
    """A file or folder name to write: not empty, not only white space (which would name the
    current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a file name; got {_shown(text)}")
    return text


PLOT_SUFFIXES = (".png", ".pdf", ".svg")
"""The --plot files matplotlib writes with no further package."""


def plot_file(text: str) -> str:
    """A ``--plot`` file name ending in one of :data:`PLOT_SUFFIXES` (any letter case)."""
    path = Path(text)
    if not path.stem.strip() or path.suffix.lower() not in PLOT_SUFFIXES:
        raise argparse.ArgumentTypeError(f"expected a file name ending in .png, .pdf or .svg; got {_shown(text)}")
    return text


def far_plane(text: str) -> float:
    """:func:`real`, or ``inf`` for an infinite far plane."""
    return math.inf if text.strip().lower() in _INFINITY else real(text)


def whole(text: str) -> int:
    """A whole number in plain ASCII digits (``640``), at most 18 of them."""
    if not _WHOLE.fullmatch(text.strip(" \t")):
        raise argparse.ArgumentTypeError(f"{_shown(text)} is not a whole number (ASCII digits)")
    return int(text.strip(" \t"))


def add_camera(parser: argparse.ArgumentParser, *, planes: bool = True, from_file: bool = False) -> None:
    """--fx --fy --cx --cy --width --height [--skew] [--near --far] [--pixel-convention], or
    with ``from_file`` instead --input FILE [--name] [--format-in] [--image-size]."""
    group = parser.add_argument_group("camera (OpenCV intrinsics)")
    for name, help_text in (
        ("fx", "focal length in pixels along x"),
        ("fy", "focal length in pixels along y"),
        ("cx", "principal point x, pixels"),
        ("cy", "principal point y, pixels"),
        ("width", "image width in pixels"),
        ("height", "image height in pixels"),
    ):
        group.add_argument(f"--{name}", type=real, required=not from_file, help=help_text)
    group.add_argument("--skew", type=real, default=0.0, help="skew term K[0, 1] (default 0)")
    add_pixel_convention(group)
    if from_file:
        source = parser.add_argument_group("camera from a calibration file (instead of --fx … --height)")
        source.add_argument("--input", metavar="FILE", help="calibration file (OpenCV, ROS, COLMAP, NeRF, …)")
        source.add_argument("--name", help="the camera of that name, in a file of several")
        add_file_source(source, None)
    if planes:
        add_planes(group, required=not from_file)  # a file may give them (LLFF's bounds)


def add_file_source(parser: argparse._ActionsContainer, formats: Sequence[str] | None, *, what: str = "FILE") -> None:
    """``--format-in`` (one of ``formats``; with None, any name, checked when the file is read)
    and ``--image-size`` for a command that reads calibration file ``what``."""
    parser.add_argument(
        "--format-in",
        metavar="FORMAT",
        type=str.lower,
        choices=formats,
        help=f"format of {what} (default: detected)" + (f": {', '.join(formats)}" if formats else ""),
    )
    parser.add_argument(
        "--image-size",
        nargs=2,
        type=whole,
        metavar=("WIDTH", "HEIGHT"),
        help="image size for files that do not store it (KITTI odometry, NeRF synthetic)",
    )


def add_format_out(
    parser: argparse.ArgumentParser, formats: Sequence[str], what: str, *, required: bool = False
) -> None:
    """``--to FORMAT`` (one of ``formats``, the writable ones), help ``what`` and the list."""
    parser.add_argument(
        "--to",
        required=required,
        metavar="FORMAT",
        type=str.lower,
        choices=formats,
        help=f"{what}: {', '.join(formats)}",
    )


def add_scene_points(parser: argparse.ArgumentParser, no_points: str) -> None:
    """``--points POINTS`` (a COLMAP points3D file) and ``--no-points`` (help ``no_points``)."""
    parser.add_argument(
        "--points",
        metavar="POINTS",
        help="scene points: a COLMAP points3D.txt / .bin (default: the one beside an images.txt)",
    )
    parser.add_argument("--no-points", action="store_true", help=no_points)


def add_quiet(parser: argparse._ActionsContainer) -> None:
    """``--quiet``: no status or progress lines (:mod:`cli.progress`)."""
    parser.add_argument(
        "--quiet", action="store_true", help="no status or progress lines on stderr (they appear only on a terminal)"
    )


def add_planes(group: argparse._ActionsContainer, *, required: bool = True) -> None:
    """--near N --far F (positive distances; --far inf is an infinite far plane)."""
    group.add_argument("--near", type=real, required=required, help="near plane distance (> 0)")
    group.add_argument(
        "--far", type=far_plane, required=required, help="far plane distance (> near; 'inf' for an infinite far plane)"
    )


def add_pixel_convention(group: argparse._ActionsContainer) -> None:
    group.add_argument(
        "--pixel-convention",
        default="opencv",
        choices=PIXEL_CONVENTIONS,
        help="opencv: (0, 0) is the centre of the top-left pixel (default); "
        "corner: (0, 0) is its top-left corner (COLMAP, NeRF, pyrender)",
    )


def add_clip_space(parser: argparse.ArgumentParser) -> None:
    """--api PRESET and the overrides of its clip-space fields."""
    group = parser.add_argument_group("clip space (docs/conventions.md)")
    group.add_argument(
        "--api",
        default="opengl",
        choices=tuple(API_PRESETS),
        help="graphics API preset (default opengl: NDC z in [-1, 1], y up, right-handed)",
    )
    group.add_argument("--depth-range", choices=DEPTH_RANGES, help="override the preset's NDC depth range")
    group.add_argument("--reversed-z", action="store_true", default=None, help="near → 1, far → 0 (or -1)")
    group.add_argument("--ndc-y", choices=NDC_Y, help="override: NDC +y is the image top (up) or bottom (down)")
    group.add_argument(
        "--handedness", choices=HANDEDNESS, help="override: eye space looks down -z (right) or +z (left)"
    )


def camera(args: argparse.Namespace) -> camcal.Intrinsics:
    """The :class:`camcal.Intrinsics` named by :func:`add_camera`'s arguments."""
    return camera_and_record(args)[0]


def camera_and_record(args: argparse.Namespace) -> tuple[camcal.Intrinsics, camcal.Camera | None]:
    """The intrinsics, and the file's camera record when they came from ``--input``.

    A record's intrinsics are in the OpenCV convention, whatever the file's own."""
    given = [name for name in CAMERA_FIELDS if getattr(args, name) is not None]
    if getattr(args, "input", None) is not None:
        if given:
            raise CamcalError(f"--input and --{given[0]} exclude each other: take the camera from one place")
        if args.pixel_convention != "opencv":
            raise CamcalError(
                "--pixel-convention describes --cx/--cy; a file's camera is read in its own "
                "format's convention and converted to OpenCV's"
            )
        record = load_record(args)
        return record.intrinsics, record
    missing = [f"--{name}" for name in CAMERA_FIELDS if getattr(args, name) is None]
    if missing:
        raise CamcalError(f"the camera needs {', '.join(missing)} (or --input FILE)")
    K = camcal.Intrinsics(
        fx=args.fx,
        fy=args.fy,
        cx=args.cx,
        cy=args.cy,
        width=_size(args.width),
        height=_size(args.height),
        skew=args.skew,
    )
    return K, None


def load_record(args: argparse.Namespace) -> camcal.Camera:
    """The one camera of ``--input``, read with ``--format-in``, ``--name`` and ``--image-size``."""
    size = tuple(args.image_size) if args.image_size else None
    return camcal.load(args.input, args.format_in, name=args.name, image_size=size)


def lens_record(args: argparse.Namespace, without: str) -> camcal.Camera:
    """:func:`load_record`, with a warning on stderr when the camera has no lens distortion
    (none, or every coefficient zero); ``without`` says what the command makes of it."""
    record = load_record(args)
    if not record.is_distorted:
        warn(f"{args.input} has no lens distortion: {without}")
    return record


def numbers(text: str, count: int, option: str) -> list[float]:
    """``count`` numbers from one argument (separated by spaces and/or commas)."""
    tokens = [t for t in re.split(r"[\s,;\[\]()]+", text.strip()) if t]
    values = []
    for token in tokens:
        try:
            values.append(real(token))
        except argparse.ArgumentTypeError as error:
            raise CamcalError(f"{option}: {error}") from None
    if len(values) != count:
        raise CamcalError(f"{option} must hold {count} numbers; got {len(values)}")
    return values


def add_pose(parser: argparse.ArgumentParser) -> None:
    """--rvec/--tvec or --R/--t: OpenCV extrinsics (world → camera)."""
    group = parser.add_argument_group("camera pose (OpenCV extrinsics, world → camera; gives the view matrix)")
    group.add_argument("--rvec", help="Rodrigues rotation vector, 3 numbers (as cv2.solvePnP gives it)")
    group.add_argument("--tvec", help="translation, 3 numbers (with --rvec)")
    group.add_argument("--R", dest="rotation", metavar="R", help="rotation matrix, 9 numbers row by row")
    group.add_argument("--t", dest="translation", metavar="t", help="translation, 3 numbers (with --R)")


def pose(args: argparse.Namespace, record: camcal.Camera | None) -> tuple[np.ndarray, np.ndarray] | None:
    """``(R, t)`` from the pose options, else from the file's record, else ``None``."""
    if args.rvec is not None or args.tvec is not None:
        if args.rvec is None or args.tvec is None or args.rotation is not None or args.translation is not None:
            raise CamcalError("--rvec and --tvec go together (and exclude --R, --t)")
        R = np.asarray(camcal.rotation_from_rvec(np.array(numbers(args.rvec, 3, "--rvec"))))
        return R, np.array(numbers(args.tvec, 3, "--tvec"))
    if args.rotation is not None or args.translation is not None:
        if args.rotation is None or args.translation is None:
            raise CamcalError("--R and --t go together")
        R = np.array(numbers(args.rotation, 9, "--R")).reshape(3, 3)
        return R, np.array(numbers(args.translation, 3, "--t"))
    if record is not None and record.has_pose:
        return np.asarray(record.rotation), np.asarray(record.translation)
    return None


def _size(value: float) -> int | float:
    return int(value) if math.isfinite(value) and value.is_integer() else value


def clip_space(args: argparse.Namespace) -> camcal.ClipSpace:
    """The :class:`camcal.ClipSpace` named by :func:`add_clip_space`'s arguments."""
    return camcal.clip_space(
        args.api, depth_range=args.depth_range, reversed_z=args.reversed_z, ndc_y=args.ndc_y, handedness=args.handedness
    )
