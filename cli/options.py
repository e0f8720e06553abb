"""Arguments shared by several subcommands, and turning them into library values."""

from __future__ import annotations

import argparse
import math

import camcal
from camcal.conventions import API_PRESETS, DEPTH_RANGES, HANDEDNESS, NDC_Y
from camcal.intrinsics import PIXEL_CONVENTIONS


def add_camera(parser: argparse.ArgumentParser, *, planes: bool = True) -> None:
    """--fx --fy --cx --cy --width --height [--skew] [--near --far] [--pixel-convention]."""
    group = parser.add_argument_group("camera (OpenCV intrinsics)")
    for name, help_text in (("fx", "focal length in pixels along x"), ("fy", "focal length in pixels along y"),
                            ("cx", "principal point x, pixels"), ("cy", "principal point y, pixels")):
        group.add_argument(f"--{name}", type=float, required=True, help=help_text)
    group.add_argument("--width", type=float, required=True, help="image width in pixels")
    group.add_argument("--height", type=float, required=True, help="image height in pixels")
    group.add_argument("--skew", type=float, default=0.0, help="skew term K[0, 1] (default 0)")
    add_pixel_convention(group)
    if planes:
        add_planes(group)


def add_planes(group: argparse._ActionsContainer, *, required: bool = True) -> None:
    """--near N --far F (positive distances; --far inf is an infinite far plane)."""
    group.add_argument("--near", type=float, required=required, help="near plane distance (> 0)")
    group.add_argument("--far", type=float, required=required,
                       help="far plane distance (> near; 'inf' for an infinite far plane)")


def add_pixel_convention(group: argparse._ActionsContainer) -> None:
    group.add_argument("--pixel-convention", default="opencv", choices=PIXEL_CONVENTIONS,
                       help="opencv: (0, 0) is the centre of the top-left pixel (default); "
                       "corner: (0, 0) is its top-left corner (COLMAP, NeRF, pyrender)")


def add_clip_space(parser: argparse.ArgumentParser) -> None:
    """--api PRESET and the overrides of its clip-space fields."""
    group = parser.add_argument_group("clip space (docs/conventions.md)")
    group.add_argument("--api", default="opengl", choices=tuple(API_PRESETS),
                       help="graphics API preset (default opengl: NDC z in [-1, 1], y up, right-handed)")
    group.add_argument("--depth-range", choices=DEPTH_RANGES, help="override the preset's NDC depth range")
    group.add_argument("--reversed-z", action="store_true", default=None, help="near → 1, far → 0 (or -1)")
    group.add_argument("--ndc-y", choices=NDC_Y, help="override: NDC +y is the image top (up) or bottom (down)")
    group.add_argument("--handedness", choices=HANDEDNESS,
                       help="override: eye space looks down -z (right) or +z (left)")


def camera(args: argparse.Namespace) -> camcal.Intrinsics:
    """The :class:`camcal.Intrinsics` named by :func:`add_camera`'s arguments."""
    return camcal.Intrinsics(fx=args.fx, fy=args.fy, cx=args.cx, cy=args.cy, width=_size(args.width, "width"),
                             height=_size(args.height, "height"), skew=args.skew)


def _size(value: float, name: str) -> int | float:
    return int(value) if math.isfinite(value) and value.is_integer() else value


def clip_space(args: argparse.Namespace) -> camcal.ClipSpace:
    """The :class:`camcal.ClipSpace` named by :func:`add_clip_space`'s arguments."""
    return camcal.clip_space(args.api, depth_range=args.depth_range, reversed_z=args.reversed_z,
                             ndc_y=args.ndc_y, handedness=args.handedness)
