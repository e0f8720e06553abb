"""``camcal verify --input FILE --renderer …`` for a camera with lens distortion: render the
reference scene into the real lens on real rasterizers (camcal.check_distorted_render), and
with ``--plot`` draw the residual field beside the un-warped pinhole render's error."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

import numpy as np

from . import output

FLOOR_PX = 1e-6


def applies(record: Any, args: argparse.Namespace) -> bool:
    """True for a distorted camera checked on a renderer: the lens path, not the matrix path."""
    return record is not None and record.is_distorted and getattr(args, "renderer", None) is not None


def plot_lens_fields(path: str, rows: Sequence[tuple[str, Any, Any]], *, title: str, bound_px: float) -> None:
    """Write ``path``: per row (label, residual through the lens path, residual of the plain
    pinhole render), two heat maps on one log colour scale in pixels, the bound marked."""
    from .plot import log_norm, pyplot, save

    plt = pyplot()
    fields = [np.asarray(f, dtype=np.float64) for _, a, b in rows for f in (a, b)]
    norm = log_norm(fields, floor=FLOOR_PX, empty_low=1e-6)
    height, width = fields[0].shape
    panel_w = 4.2
    panel_h = max(1.6, min(6.0, panel_w * height / width)) + 0.55
    figure, axes = plt.subplots(
        len(rows), 2, figsize=(2 * panel_w + 1.4, panel_h * len(rows) + 0.6), squeeze=False, layout="constrained"
    )
    image = None
    for (label, lens_field, plain_field), pair in zip(rows, axes, strict=True):
        for field, ax, caption in (
            (lens_field, pair[0], "distorted render (render + warp)"),
            (plain_field, pair[1], "plain pinhole render, no warp"),
        ):
            f = np.asarray(field, dtype=np.float64)
            drawn = f[np.isfinite(f)]
            stats = f"max {drawn.max():.2g} px, mean {drawn.mean():.2g} px" if drawn.size else "nothing drawn"
            image = ax.imshow(
                np.clip(f, norm.vmin, None), norm=norm, cmap=plt.get_cmap("viridis", 64), interpolation="nearest"
            )
            ax.set_title(f"{label}\n{caption}: {stats}", fontsize=8)
            ax.set_xlabel("column u (px)", fontsize=7)
            ax.set_ylabel("row v (px)", fontsize=7)
            ax.tick_params(labelsize=6)
    assert image is not None
    bar = figure.colorbar(image, ax=axes, shrink=0.9, aspect=30)
    bar.set_label("|cv2.projectPoints (with the distortion) of the point drawn there − the pixel| (px)", fontsize=7)
    bar.ax.tick_params(labelsize=6)
    bar.ax.axhline(bound_px, color="red", linewidth=1.5)
    save(plt, figure, path, title)


def run(args: argparse.Namespace, record: Any, space: Any) -> int:
    """Check the distorted camera on the chosen backend(s); 0 when every check passes, else 1."""
    from camcal.lens_check import check_distorted_render
    from camcal.render import BACKENDS, RendererUnavailable, backends_for, check_backend

    chosen = list(backends_for(space)) if args.renderer == "all" else [check_backend(args.renderer, space)]
    checks, skipped = [], {}
    for backend in [b for b in chosen if b in BACKENDS]:
        try:
            checks.append(check_distorted_render(record, args.near, args.far, backend=backend, api=space, control=True))
        except RendererUnavailable as error:
            if args.renderer != "all":
                raise
            skipped[backend] = str(error)
    if not checks:
        raise RendererUnavailable("no backend can start here: " + "; ".join(skipped.values()))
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
