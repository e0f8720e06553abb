"""``camcal verify``: reproject synthetic points through OpenCV, kornia and the matrix, and
optionally draw the reference scene on real rasterizers (``--renderer``) and plot the
per-pixel error next to a deliberately half-pixel-shifted matrix (``--plot``)."""

from __future__ import annotations

import argparse
import importlib
import importlib.util
from dataclasses import replace
from typing import Any

from camcal.depth import DEPTH_FORMATS
from camcal.errors import CamcalError
from camcal.projection import projection_from_intrinsics
from camcal.render import (
    BACKENDS,
    RendererCheck,
    backends_for,
    check_backend,
    check_renderer,
    matrix_error_field,
    reference_plane,
)
from camcal.render.capabilities import depth_format_refusal
from camcal.verification import MAX_POINTS, verify

from . import options, output, progress
from .backends import on_backends

RENDERERS = (*BACKENDS, "all")
DEFAULT_DEPTH_FORMAT = "float32"
SHIFT_PX = 0.5
PLOT_QUANTITY = {
    "renderer": "pixel error (px): |cv2.projectPoints of the point drawn there − the pixel centre|",
    "matrix": "pixel error (px): |matrix + viewport projection of the scene point − the pixel centre|",
}


def _finite(text: str, what: str) -> float:
    """The finite number ``text`` (decimal or scientific notation), else an argparse error
    saying it must be ``what``."""
    try:
        return options.real(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"must be {what}; got {text}") from None


def _whole_number(text: str, low: int, high: int | None) -> int:
    """An integer written in decimal or scientific notation (``1000``, ``1e6``), in [low, high]."""
    value = _finite(text, "a whole number")
    if not value.is_integer():
        raise argparse.ArgumentTypeError(f"must be a whole number; got {text}")
    if value < low or (high is not None and value > high):
        bound = f"from {low} to {high}" if high is not None else f">= {low}"
        raise argparse.ArgumentTypeError(f"must be {bound}; got {text}")
    digits = text.strip().lstrip("+-")
    return int(text) if digits.isascii() and digits.isdigit() else int(value)


def _points(text: str) -> int:
    return _whole_number(text, 0, MAX_POINTS)


def _seed(text: str) -> int:
    return _whole_number(text, 0, None)


def _tolerance(text: str) -> float:
    value = _finite(text, "a finite number >= 0")
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0; got {text}")
    return value


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "verify",
        help="check the matrix by reprojection (and on real rasterizers)",
        description="Project seeded synthetic points inside the frustum with cv2.projectPoints, kornia and the "
        "projection matrix; compare with the pixels they came from. With --renderer, also draw a slanted plane "
        "filling the view with the matrix on a real rasterizer and check every pixel and its depth "
        "(docs/rendering.md). Exit 0 when all agree within tolerance, 1 if not, 2 for invalid input or a "
        "renderer that cannot start.",
    )
    options.add_camera(parser, from_file=True)  # --input FILE: a distorted camera goes through cli/lens_verify.py
    options.add_clip_space(parser)
    parser.add_argument(
        "--points",
        type=_points,
        default=1000,
        help=f"random points besides the 8 corners, at most {MAX_POINTS} (default 1000)",
    )
    parser.add_argument("--seed", type=_seed, default=0, help="random seed, a whole number >= 0 (default 0)")
    parser.add_argument("--tolerance", type=_tolerance, default=1e-6, help="pixel tolerance (default 1e-6 px)")
    group = parser.add_argument_group("real rasterizers (docs/rendering.md)")
    group.add_argument(
        "--renderer",
        choices=RENDERERS,
        help="also check on this backend; 'all': every backend that can draw the clip space "
        "(direct3d and metal are verified by convention on webgpu and opengl)",
    )
    group.add_argument(
        "--depth-format",
        choices=DEPTH_FORMATS,
        help="the depth buffer's storage format for --renderer, as in 'camcal depth' "
        f"(default {DEFAULT_DEPTH_FORMAT}; webgpu has no readable unorm24)",
    )
    group.add_argument(
        "--plot",
        type=options.plot_file,
        metavar="FILE.png",
        help="write the per-pixel error heat map next to that of a matrix shifted by half a pixel; "
        "rendered with --renderer, else the float64 matrix path",
    )
    parser.add_argument(
        "--json", action="store_true", help="print JSON (keys: ok, max_pixel_error, …, renderers with --renderer)"
    )
    options.add_quiet(parser)
    parser.set_defaults(run=run)


def _backends(args: argparse.Namespace, space: Any) -> tuple[list[str], dict[str, str]]:
    """The backends to check and those of 'all' left out (with why); an explicit backend that
    cannot draw the clip space or attach the depth format is refused."""
    depth_format = args.depth_format or DEFAULT_DEPTH_FORMAT
    if args.renderer != "all":
        backend = check_backend(args.renderer, api=space)
        refusal = depth_format_refusal(backend, depth_format)
        if refusal is not None:
            raise CamcalError(f"--depth-format {depth_format}: {refusal}")
        return [backend], {}
    drawing = sorted(backends_for(space), key=lambda backend: backend != args.api)  # the API's own first
    able = [backend for backend in drawing if depth_format_refusal(backend, depth_format) is None]
    left_out = {backend: str(depth_format_refusal(backend, depth_format)) for backend in drawing if backend not in able}
    if not able:
        raise CamcalError(
            f"--depth-format {depth_format}: no backend that can draw clip space {space.name} "
            f"attaches it: {'; '.join(left_out.values())}"
        )
    return able, left_out


def _check(args: argparse.Namespace, K: Any, space: Any, backend: str, matrix: Any = None) -> RendererCheck:
    return check_renderer(
        K,
        args.near,
        args.far,
        api=space,
        api_name=args.api,
        backend=backend,
        pixel_convention=args.pixel_convention,
        depth_format=args.depth_format or DEFAULT_DEPTH_FORMAT,
        matrix=matrix,
    )


def _shifted_matrix(args: argparse.Namespace, K: Any, space: Any) -> Any:
    """camcal's matrix of K with the principal point moved by :data:`SHIFT_PX` in x and y."""
    shifted_K = replace(K, cx=K.cx + SHIFT_PX, cy=K.cy + SHIFT_PX)
    return projection_from_intrinsics(shifted_K, args.near, args.far, pixel_convention=args.pixel_convention, api=space)


def _run_renderers(
    args: argparse.Namespace, K: Any, space: Any, backends: list[str], skipped: dict[str, str]
) -> tuple[list[RendererCheck], list[tuple[str, Any, Any]]]:
    """The checks that ran, and with --plot one (label, right field, shifted field) row each."""
    rows: list[tuple[str, Any, Any]] = []
    shifted = _shifted_matrix(args, K, space) if args.plot is not None else None
    if len(backends) > 1:
        steps = progress.progress(backends, total=len(backends), what="rasterizers", quiet=args.quiet, unit="backend")
    else:
        steps = iter(backends)

    def one(backend: str) -> RendererCheck:
        with progress.status(f"starting the {backend} driver and drawing", quiet=args.quiet or len(backends) > 1):
            check = _check(args, K, space, backend)
            if shifted is not None:
                how = ", by convention" if check.by_convention else ""
                wrong = _check(args, K, space, backend, matrix=shifted)
                rows.append((f"{backend} ({check.renderer}{how})", check.pixel_error, wrong.pixel_error))
        return check

    nothing = f"no backend that can draw clip space {space.name}"
    return on_backends(steps, one, every=args.renderer == "all", skipped=skipped, nothing=nothing), rows


def _load_references(quiet: bool) -> None:
    """Import the reference projections' packages, saying so when that is slow (torch)."""
    names = ["cv2"]
    if importlib.util.find_spec("kornia") is not None and importlib.util.find_spec("torch") is not None:
        names += ["torch", "kornia"]
    with progress.status(f"loading {', '.join(names)} for the reference projections", quiet=quiet):
        for name in names:
            importlib.import_module(name)


def _renderer_dict(check: RendererCheck) -> dict[str, Any]:
    doc = check.as_dict()
    for key, value in doc.items():
        if isinstance(value, float):
            doc[key] = output.number(value)
    return doc


def run(args: argparse.Namespace) -> int:
    K, record = options.camera_and_record(args)
    space = options.clip_space(args)
    from . import lens_verify

    if lens_verify.applies(record, args):
        return lens_verify.run(args, record, space)
    if args.depth_format is not None and args.renderer is None:
        raise CamcalError("--depth-format picks the depth buffer of --renderer; add --renderer BACKEND")
    # refuse an impossible combination before any work
    backends, skipped = _backends(args, space) if args.renderer is not None else ([], {})
    _load_references(args.quiet)
    report = verify(
        K,
        args.near,
        args.far,
        pixel_convention=args.pixel_convention,
        api=space,
        points=args.points,
        seed=args.seed,
        tolerance_px=args.tolerance,
    )
    checks, rows = _run_renderers(args, K, space, backends, skipped) if backends else ([], [])
    if args.plot is not None:
        from .plot import plot_error_fields

        if not checks:
            plane = reference_plane(K, args.near, args.far, pixel_convention=args.pixel_convention)
            own = projection_from_intrinsics(K, args.near, args.far, pixel_convention=args.pixel_convention, api=space)
            fields = [matrix_error_field(plane, m, api=space) for m in (own, _shifted_matrix(args, K, space))]
            rows = [("matrix path (float64, no rasterizer)", fields[0], fields[1])]
        title = (
            f"camcal verify: fx={K.fx:g} fy={K.fy:g} cx={K.cx:g} cy={K.cy:g} {K.width}x{K.height}, "
            f"api {args.api} ({space.name}), near {args.near:g}, far {output.plane(args.far)}"
        )
        tolerance = checks[0].tolerance_px if checks else args.tolerance
        plot_error_fields(
            args.plot,
            rows,
            title=title,
            shift_px=SHIFT_PX,
            tolerance_px=tolerance,
            quantity=PLOT_QUANTITY["renderer" if checks else "matrix"],
        )
    ok = report.ok and all(check.ok for check in checks)
    if args.json:
        doc = report.as_dict()
        if args.renderer is not None:
            doc["ok"] = ok
            doc["renderers"] = [_renderer_dict(check) for check in checks]
            doc["renderers_skipped"] = skipped
        if args.plot is not None:
            doc["plot"] = args.plot
        print(output.dumps(doc))
    else:
        print(
            f"{'PASS' if report.ok else 'FAIL'}: {report.points} points, max pixel error "
            f"{report.max_pixel_error:.3g} px (tolerance {report.tolerance_px:g}), max NDC depth error "
            f"{report.max_ndc_depth_error:.3g}, inside clip volume: {'yes' if report.inside_clip_volume else 'NO'}"
        )
        for path, error in report.pixel_errors.items():
            print(f"  {path:>7}: {error:.3g} px")
        for path, reason in report.skipped.items():
            print(f"  {path:>7}: skipped ({reason})")
        for line in _renderer_lines(checks, skipped):
            print(line)
        if args.plot is not None:
            print(f"plot: {args.plot}")
    return 0 if ok else 1


def _renderer_lines(checks: list[RendererCheck], skipped: dict[str, str]) -> list[str]:
    if not checks:
        return []
    first = checks[0]
    lines = [
        f"real rasterizers: a slanted plane filling the {first.width}x{first.height} view, every pixel "
        f"checked ({first.depth_format} depth buffer):"
    ]
    for check in checks:
        how = "verified by convention" if check.by_convention else "native"
        lines.append(f"  {check.backend:>6}: {'PASS' if check.ok else 'FAIL'} on {check.renderer} ({how}, {check.api})")
        lines.append(
            f"          pixel error max {check.max_pixel_error:.3g} px, mean {check.mean_pixel_error:.3g} px "
            f"(tolerance {check.tolerance_px:g}); depth error max {check.max_depth_error:.3g} "
            f"({check.depth_error_ratio:.2g} x allowance), metric depth from it "
            f"{check.max_distance_relative_error:.3g} relative"
        )
        lines.extend(f"          {failure}" for failure in check.failures)
    lines.extend(f"  {backend:>6}: skipped ({reason})" for backend, reason in skipped.items())
    if any(check.by_convention for check in checks):
        lines.append(
            "  by convention: this API's clip conventions were checked on another API's driver (docs/rendering.md)"
        )
    return lines
