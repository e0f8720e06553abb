"""``camcal verify --input FILE --renderer …`` for a camera with lens distortion: render the
reference scene into the real lens on real rasterizers (camcal.check_distorted_render), and
with ``--plot`` draw the residual field beside the un-warped pinhole render's error."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from . import output
from .backends import on_backends

FLOOR_PX = 1e-6


def applies(record: Any, args: argparse.Namespace) -> bool:
    """True for a distorted camera checked on a renderer: the lens path, not the matrix path."""
    return record is not None and record.is_distorted and getattr(args, "renderer", None) is not None


def plot_lens_fields(path: str, rows: Sequence[tuple[str, Any, Any]], *, title: str, bound_px: float) -> None:
    """Write ``path``: per row (label, residual through the lens path, residual of the plain
    pinhole render), two heat maps on one log colour scale in pixels, the bound marked
    (:func:`cli.plot.plot_field_pairs`)."""
    from .plot import plot_field_pairs

    plot_field_pairs(
        path,
        rows,
        captions=("distorted render (render + warp)", "plain pinhole render, no warp"),
        title=title,
        quantity="|cv2.projectPoints (with the distortion) of the point drawn there − the pixel| (px)",
        mark=(bound_px, f"bound {bound_px:g}"),
        floor=FLOOR_PX,
        empty_low=1e-6,
    )


def run(args: argparse.Namespace, record: Any, space: Any) -> int:
    """Check the distorted camera on the chosen backend(s); 0 when every check passes, else 1."""
    from camcal.lens_check import check_distorted_render
    from camcal.render import BACKENDS, backends_for, check_backend

    chosen = list(backends_for(space)) if args.renderer == "all" else [check_backend(args.renderer, api=space)]
    skipped: dict[str, str] = {}
    checks = on_backends(
        [b for b in chosen if b in BACKENDS],
        lambda backend: check_distorted_render(record, args.near, args.far, backend=backend, api=space, control=True),
        every=args.renderer == "all",
        skipped=skipped,
        nothing="no backend",
    )
    if args.plot is not None:
        K = record.intrinsics
        title = (
            f"camcal verify: {record.distortion.model} camera {K.width}x{K.height} rendered through "
            f"{checks[0].path}, api {args.api}, near {args.near:g}, far {output.plane(args.far)}"
        )
        plot_lens_fields(
            args.plot,
            [(f"{c.backend} ({c.renderer})", c.residual, c.control_residual) for c in checks],
            title=title,
            bound_px=checks[0].bound_px,
        )
    ok = all(c.ok for c in checks)
    if args.json:
        docs = []
        for check in checks:
            doc = check.as_dict()
            docs.append({k: output.number(v) if isinstance(v, float) else v for k, v in doc.items()})
        print(
            output.dumps(
                {"ok": ok, "lens": docs, "renderers_skipped": skipped, **({"plot": args.plot} if args.plot else {})}
            )
        )
        return 0 if ok else 1
    for check in checks:
        print(
            f"{'PASS' if check.ok else 'FAIL'}: {check.model} {check.width}x{check.height} on {check.backend} "
            f"({check.renderer}) through {check.path}, render {check.render_width}x{check.render_height}"
            + (f" x {check.faces} faces" if check.faces > 1 else "")
        )
        print(
            f"  residual max {check.max_residual:.3g} px, mean {check.mean_residual:.3g} px (bound "
            f"{check.bound_px:g}); metric depth max {check.max_depth_error:.3g} relative; valid "
            f"{100 * check.valid_fraction:.4g} % of pixels"
        )
        print(f"  plain pinhole render without the warp: max {check.control_max_residual:.3g} px (the distortion)")
        for failure in check.failures:
            print(f"  {failure}")
    for backend, reason in skipped.items():
        print(f"  {backend}: skipped ({reason})")
    if args.plot is not None:
        print(f"plot: {args.plot}")
    return 0 if ok else 1
