"""``camcal verify --plot``: per-pixel error heat maps, camcal's matrix beside a wrong one.

matplotlib is imported here, lazily (only when a plot is asked for), with the headless Agg
backend: no display is needed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from camcal.errors import CamcalError

FLOOR_PX = 1e-16
"""Errors are drawn on a log scale; the scale never starts below this."""


def pyplot() -> Any:
    """matplotlib's pyplot on the headless Agg backend, or a :class:`CamcalError` naming the package."""
    try:
        import matplotlib
    except ImportError:
        raise CamcalError("--plot needs matplotlib: pip install matplotlib") from None
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def log_norm(fields: Sequence[np.ndarray], *, floor: float, empty_low: float, high_at_least: float = 0.0) -> Any:
    """One log colour scale (decades) for every field: from the 1st percentile of the positive
    finite values (``empty_low`` when there are none; never below ``floor``) to the largest,
    at least a decade above the start and at least ``high_at_least``. The 1st percentile: a few
    pixels that happen to be exact would otherwise stretch the scale over decades nothing uses."""
    from matplotlib.colors import LogNorm

    finite = np.concatenate([f[np.isfinite(f)].ravel() for f in fields])
    positive = finite[finite > 0]
    low = max(float(np.percentile(positive, 1)) if positive.size else empty_low, floor)
    high = max(float(finite.max()) if finite.size else 1.0, 10 * low, high_at_least)
    return LogNorm(vmin=10 ** math.floor(math.log10(low)), vmax=10 ** math.ceil(math.log10(high)))


def _stats(field: np.ndarray) -> str:
    drawn = field[np.isfinite(field)]
    if not drawn.size:
        return "nothing drawn"
    return f"max {drawn.max():.2g} px, mean {drawn.mean():.2g} px"


def plot_field_pairs(
    path: str,
    rows: Sequence[tuple[str, Any, Any]],
    *,
    captions: tuple[str, str],
    title: str,
    quantity: str,
    mark: tuple[float, str],
    floor: float,
    empty_low: float,
    high_at_least: float = 0.0,
) -> None:
    """Write ``path``: one row per (label, left field, right field), two heat maps each under
    ``captions``, on one log colour scale (:func:`log_norm` with ``floor``, ``empty_low``,
    ``high_at_least``) labelled ``quantity``; ``mark`` = (value, label) is drawn on the colour
    bar in red. NaN (nothing drawn) is left blank."""
    plt = pyplot()
    from matplotlib.cm import ScalarMappable

    fields = [np.asarray(f, dtype=np.float64) for _, left, right in rows for f in (left, right)]
    norm = log_norm(fields, floor=floor, empty_low=empty_low, high_at_least=high_at_least)
    colours = plt.get_cmap("viridis", 64)  # 64 levels: a smaller PNG, indistinguishable on a log scale
    height, width = fields[0].shape
    panel_w = 4.2
    panel_h = max(1.6, min(6.0, panel_w * height / width)) + 0.55
    figure, axes = plt.subplots(
        len(rows), 2, figsize=(2 * panel_w + 1.4, panel_h * len(rows) + 0.6), squeeze=False, layout="constrained"
    )
    for (label, *pair_fields), pair in zip(rows, axes, strict=True):
        for field, ax, caption in zip(pair_fields, pair, captions, strict=True):
            field = np.asarray(field, dtype=np.float64)
            ax.imshow(np.clip(field, norm.vmin, None), norm=norm, cmap=colours, interpolation="nearest")
            ax.set_title(f"{label}\n{caption}: {_stats(field)}", fontsize=8)
            ax.set_xlabel("column u (px)", fontsize=7)
            ax.set_ylabel("row v (px)", fontsize=7)
            ax.tick_params(labelsize=6)
    bar = figure.colorbar(ScalarMappable(norm=norm, cmap=colours), ax=axes, shrink=0.9, aspect=30)
    bar.set_label(quantity, fontsize=7)
    bar.ax.tick_params(labelsize=6)
    value, text = mark
    bar.ax.axhline(value, color="red", linewidth=1.5)
    bar.ax.text(
        -0.2,
        value,
        f"{text} ",
        color="red",
        fontsize=6,
        ha="right",
        va="center",
        transform=bar.ax.get_yaxis_transform(),
    )
    save(plt, figure, path, title)


def plot_error_fields(
    path: str,
    rows: Sequence[tuple[str, Any, Any]],
    *,
    title: str,
    shift_px: float,
    tolerance_px: float,
    quantity: str = "pixel error (px)",
) -> None:
    """Write ``path``: one row per (label, right field, shifted field), camcal's matrix beside
    the one shifted by ``shift_px``, the tolerance marked (:func:`plot_field_pairs`)."""
    plot_field_pairs(
        path,
        rows,
        captions=("camcal's matrix (correct)", f"WRONG: K shifted by +{shift_px:g} px in cx, cy"),
        title=title,
        quantity=quantity,
        mark=(tolerance_px, f"tolerance {tolerance_px:g}"),
        floor=FLOOR_PX,
        empty_low=1e-9,
        high_at_least=10 * tolerance_px,
    )


def save(plt: Any, figure: Any, path: str, title: str) -> None:
    """Title ``figure``, write it to ``path`` (PNG, 110 dpi) and close it; an unwritable path
    is a :class:`CamcalError` naming it."""
    figure.suptitle(title, fontsize=8)
    try:
        figure.savefig(path, dpi=110)
    except OSError as error:
        raise CamcalError(f"cannot write the plot {path!r}: {error.strerror or error}") from None
    finally:
        plt.close(figure)
