"""Draw the cameras of a dataset in world space: :func:`plot_cameras` (HTML or PNG).

Each posed camera is a frustum (its centre joined to the four image corners at a depth scaled
to the scene, the image rectangle, and a triangle on the image's top edge, so a y flip shows),
its axes (x red, y green, z = optical axis blue, OpenCV camera axes) and its centre; the scene's
sparse points, subsampled, as coloured dots. The view is oriented so that the cameras' mean up
direction (their -y axis, OpenCV) points up.

The HTML is plotly's (``write_html(include_plotlyjs=True)``): plotly.js is inside the file,
which opens offline and loads nothing from the network; the name of each camera shows on
hover. The PNG is matplotlib's (Agg canvas, no display needed). Both are optional
dependencies (``pip install 'camcal[show]'``), imported only here and only when drawing.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._checks import check_positive_scalar, real_array
from .errors import CamcalError
from .formats._io import write_atomic
from .formats._record import Camera

__all__ = ["MAX_FRUSTUM_TRACES", "camera_frustums", "plot_cameras"]

MAX_FRUSTUM_TRACES = 400
"""Up to this many posed cameras the HTML has one trace per frustum (named by the camera, its
own hover); beyond it, one trace holds all frustums (hover names each vertex's camera)."""

_FRUSTUM_COLOUR = "#1f5fa8"
_FLAGGED_COLOUR = "#d62728"
_AXIS_COLOURS = ("#e41a1c", "#2ca02c", "#1f77b4")


def _needs(package: str, output: str) -> Any:
    import importlib

    try:
        return importlib.import_module(package)
    except ModuleNotFoundError:
        raise CamcalError(
            f"drawing {output} needs the Python package {package.split('.')[0]!r}, which is not "
            "installed: pip install 'camcal[show]'"
        ) from None


def camera_frustums(cameras: Sequence[Camera], depth: float | None = None) -> dict[str, np.ndarray]:
    """World-space geometry of the posed cameras' frustums.

    For camera i with OpenCV extrinsics (R, t) the centre is C = -Rᵀ t and an image corner
    (u, v) at depth s is ``C + Rᵀ s K⁻¹ [u, v, 1]``; the corners are the outer pixel edges
    (-0.5, -0.5) … (W - 0.5, H - 0.5) of the OpenCV convention, in the order top-left,
    top-right, bottom-right, bottom-left (image y down).

    Args:
        cameras: records; the unposed ones are left out.
        depth: the frustum depth s in world units; None scales it to the scene: half the
            median distance from a camera centre to its nearest neighbour, at most a tenth
            of the rig's extent (1 for a single camera).

    Returns:
        ``centres`` (N, 3), ``axes`` (N, 3, 3) with the camera x, y, z axes as rows,
        ``corners`` (N, 4, 3), ``up`` (N, 3, 3) the triangle above the top edge,
        ``depth`` (a 0-d array) and ``index`` (N,) the positions of the posed records.

    >>> from camcal import Intrinsics
    >>> K = Intrinsics(fx=100.0, fy=100.0, cx=49.5, cy=49.5, width=100, height=100)
    >>> geometry = camera_frustums([Camera(K, None, np.eye(3), np.zeros(3))], depth=1.0)
    >>> geometry["corners"][0].round(3).tolist()
    [[-0.5, -0.5, 1.0], [0.5, -0.5, 1.0], [0.5, 0.5, 1.0], [-0.5, 0.5, 1.0]]
    """
    index = np.array([i for i, c in enumerate(cameras) if c.has_pose], dtype=np.int64)
    posed = [cameras[i] for i in index]
    if not posed:
        raise CamcalError("no camera has a pose (rotation, translation) to draw")
    R = np.array([c.rotation for c in posed], dtype=np.float64).reshape(-1, 3, 3)
    t = np.array([c.translation for c in posed], dtype=np.float64).reshape(-1, 3)
    centres = -np.einsum("nji,nj->ni", R, t)
    depth = _frustum_depth(centres) if depth is None else check_positive_scalar(depth, "depth")
    rays = []
    for camera in posed:
        K = camera.intrinsics
        W, H = float(K.width), float(K.height)
        pixels = np.array(
            [
                [-0.5, -0.5],
                [W - 0.5, -0.5],
                [W - 0.5, H - 0.5],
                [-0.5, H - 0.5],
                [0.3 * W - 0.5, -0.5],
                [0.7 * W - 0.5, -0.5],
                [0.5 * W - 0.5, -0.5 - 0.2 * H],
            ]
        )
        y = (pixels[:, 1] - float(K.cy)) / float(K.fy)
        x = (pixels[:, 0] - float(K.cx) - float(K.skew) * y) / float(K.fx)
        rays.append(np.column_stack([x, y, np.ones(len(x))]))
    camera_points = depth * np.array(rays)  # (N, 7, 3)
    world = np.einsum("nji,nkj->nki", R, camera_points) + centres[:, None, :]
    return {
        "centres": centres,
        "axes": R,
        "corners": world[:, :4],
        "up": world[:, 4:],
        "depth": np.array(float(depth)),
        "index": index,
    }


def _frustum_depth(centres: np.ndarray) -> float:
    if len(centres) < 2:
        return 1.0
    extent = float(np.linalg.norm(np.percentile(centres, 95, axis=0) - np.percentile(centres, 5, axis=0)))
    # nearest neighbours within at most 2000 of the centres (a 2000 x 2000 table at most)
    sample = centres if len(centres) <= 2000 else centres[np.random.default_rng(0).choice(len(centres), 2000, False)]
    squared = np.sum(sample**2, axis=1)
    distances = np.sqrt(np.maximum(squared[:, None] + squared[None, :] - 2 * sample @ sample.T, 0.0))
    np.fill_diagonal(distances, np.inf)
    distances[distances <= 1e-6 * extent] = np.inf  # coincident centres (rounding of the expansion)
    nearest = distances.min(axis=1)
    nearest = nearest[np.isfinite(nearest)]
    depth = 0.5 * float(np.median(nearest)) if len(nearest) else 0.0
    if extent > 0:
        depth = min(depth, 0.1 * extent) if depth > 0 else 0.1 * extent
    return depth if depth > 0 and math.isfinite(depth) else 1.0


def _polyline(g: dict[str, np.ndarray], k: int) -> np.ndarray:
    """The frustum of camera k as one polyline with NaN breaks, shape (20, 3)."""
    C, (c0, c1, c2, c3), (t0, t1, t2) = g["centres"][k], g["corners"][k], g["up"][k]
    gap = np.full(3, np.nan)
    return np.array([c0, c1, c2, c3, c0, C, c1, gap, C, c2, gap, C, c3, gap, t0, t1, t2, t0, gap, gap])


def _up(g: dict[str, np.ndarray]) -> np.ndarray:
    up = -g["axes"][:, 1, :].sum(axis=0)  # OpenCV camera y is down: -y is the camera's up
    norm = np.linalg.norm(up)
    return up / norm if norm > 1e-9 else np.array([0.0, 0.0, 1.0])


def _labels(cameras: Sequence[Camera], index: np.ndarray) -> list[str]:
    return [cameras[i].name or f"#{i}" for i in index]


def _html(cameras: Sequence[Camera], g: dict[str, np.ndarray], points: Any, title: str, flagged: set[int]) -> str:
    go = _needs("plotly.graph_objects", "HTML")
    labels = _labels(cameras, g["index"])
    n = len(labels)
    traces = []

    def scatter(xyz: np.ndarray, mode: str, **style: Any) -> Any:
        return go.Scatter3d(x=xyz[:, 0], y=xyz[:, 1], z=xyz[:, 2], mode=mode, **style)

    def lines(xyz: np.ndarray, **style: Any) -> Any:
        values = xyz.astype(object)
        values[np.isnan(xyz)] = None  # plotly breaks a line at None
        return scatter(values, "lines", **style)

    if n <= MAX_FRUSTUM_TRACES:
        for k in range(n):
            colour = _FLAGGED_COLOUR if int(g["index"][k]) in flagged else _FRUSTUM_COLOUR
            C = g["centres"][k]
            text = f"{labels[k]}<br>centre {C[0]:.4g}, {C[1]:.4g}, {C[2]:.4g}" + (
                "<br>looks away from the scene" if int(g["index"][k]) in flagged else ""
            )
            traces.append(
                lines(
                    _polyline(g, k),
                    name=labels[k],
                    line={"color": colour, "width": 3},
                    hovertext=text,
                    hoverinfo="text",
                    showlegend=False,
                    legendgroup="cameras",
                    meta="camcal-frustum",
                )
            )
    else:
        xyz = np.concatenate([_polyline(g, k) for k in range(n)])
        vertex_labels = [labels[k] for k in range(n) for _ in range(20)]
        traces.append(
            lines(
                xyz,
                name=f"{n} cameras",
                line={"color": _FRUSTUM_COLOUR, "width": 2},
                hovertext=vertex_labels,
                hoverinfo="text",
                meta="camcal-frustums",
            )
        )
    length = 0.5 * float(g["depth"])
    for axis, (colour, name) in enumerate(zip(_AXIS_COLOURS, ("x", "y", "z (optical axis)"), strict=True)):
        ends = g["centres"] + length * g["axes"][:, axis, :]
        xyz = np.stack([g["centres"], ends, np.full_like(ends, np.nan)], axis=1).reshape(-1, 3)
        traces.append(
            lines(xyz, name=f"camera {name}", line={"color": colour, "width": 4}, hoverinfo="skip", meta="camcal-axis")
        )
    traces.append(
        scatter(
            g["centres"],
            "markers",
            name="camera centres",
            marker={"size": 3, "color": "#222222"},
            text=labels,
            hoverinfo="text",
            meta="camcal-centres",
        )
    )
    if points is not None and len(points):
        xyz, rgb = points
        colours: list[str] | str = [f"rgb({r},{gr},{b})" for r, gr, b in rgb.tolist()] if rgb is not None else "#7f7f7f"
        traces.append(
            scatter(
                xyz,
                "markers",
                name=f"{len(xyz)} sparse points",
                marker={"size": 1.5, "color": colours},
                hoverinfo="skip",
                meta="camcal-points",
            )
        )
    up = _up(g)
    figure = go.Figure(traces)
    figure.update_layout(
        title={"text": title},
        template="plotly_white",
        margin={"l": 0, "r": 0, "t": 40, "b": 0},
        legend={"itemsizing": "constant"},
        scene={
            "aspectmode": "data",
            "camera": {"up": {"x": up[0], "y": up[1], "z": up[2]}},
            "xaxis": {"title": {"text": "x"}},
            "yaxis": {"title": {"text": "y"}},
            "zaxis": {"title": {"text": "z"}},
        },
    )
    html: str = figure.to_html(
        include_plotlyjs=True, full_html=True, include_mathjax=False, config={"displaylogo": False}
    )
    return html


def _png(
    cameras: Sequence[Camera], g: dict[str, np.ndarray], points: Any, title: str, flagged: set[int], path: Path
) -> None:
    figure_module = _needs("matplotlib.figure", "PNG")
    _needs("mpl_toolkits.mplot3d", "PNG")
    backend = _needs("matplotlib.backends.backend_agg", "PNG")
    art3d = _needs("mpl_toolkits.mplot3d.art3d", "PNG")
    # display frame: rows are world vectors; the cameras' mean up becomes the vertical axis
    up = _up(g)
    side = np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 1.0, 0.0])
    side /= np.linalg.norm(side)
    frame = np.array([side, np.cross(up, side), up])

    def shown(xyz: np.ndarray) -> np.ndarray:
        return xyz @ frame.T

    figure = figure_module.Figure(figsize=(9, 7), dpi=120)
    backend.FigureCanvasAgg(figure)
    ax = figure.add_subplot(projection="3d")
    n = len(g["index"])
    segments, colours = [], []
    for k in range(n):
        p = shown(_polyline(g, k))
        for a, b in itertools.pairwise(p):
            if not (np.isnan(a).any() or np.isnan(b).any()):
                segments.append((a, b))
                colours.append(_FLAGGED_COLOUR if int(g["index"][k]) in flagged else _FRUSTUM_COLOUR)
    ax.add_collection3d(art3d.Line3DCollection(segments, colors=colours, linewidths=0.9))
    length = 0.5 * float(g["depth"])
    for axis, colour in enumerate(_AXIS_COLOURS):
        ends = g["centres"] + length * g["axes"][:, axis, :]
        ax.add_collection3d(
            art3d.Line3DCollection(
                [(a, b) for a, b in zip(shown(g["centres"]), shown(ends), strict=True)], colors=colour, linewidths=1.2
            )
        )
    everything = [shown(g["centres"]), shown(g["corners"].reshape(-1, 3))]
    if points is not None and len(points):
        xyz, rgb = points
        p = shown(xyz)
        ax.scatter(
            p[:, 0],
            p[:, 1],
            p[:, 2],
            s=0.6,
            c=(rgb / 255.0) if rgb is not None else "#7f7f7f",
            depthshade=False,
            linewidths=0,
        )
        everything.append(p)
    stacked = np.concatenate(everything)
    low, high = stacked.min(axis=0), stacked.max(axis=0)
    centre, half = (low + high) / 2, max(float((high - low).max()) / 2, 1e-9)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=22, azim=-60)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_ticklabels([])
    ax.set_xlabel("")
    ax.set_ylabel("")
    ax.set_zlabel("cameras' mean up")
    ax.set_title(title, fontsize=10)
    figure.subplots_adjust(left=0, right=1, bottom=0, top=0.94)
    temporary = path.with_name(f".{path.name}.tmp.png")
    try:
        figure.savefig(temporary, format="png")
        os.replace(temporary, path)
    except OSError as error:
        temporary.unlink(missing_ok=True)
        raise CamcalError(f"{path}: cannot be written: {error.strerror or error}") from None


def plot_cameras(
    cameras: Sequence[Camera],
    path: str | os.PathLike[str],
    *,
    points: Any = None,
    title: str | None = None,
    max_points: int = 20000,
    flagged: Sequence[int] = (),
    depth: float | None = None,
) -> Path:
    """Draw every posed camera of ``cameras`` in world space to ``path`` (.html or .png).

    Args:
        cameras: the records (e.g. ``camcal.load_all(path)``); unposed records are skipped.
        path: ``*.html`` / ``*.htm`` (plotly, self-contained, interactive) or ``*.png``
            (matplotlib).
        points: sparse points, an (M, 3) array or
            :class:`~camcal.formats.colmap_points.SparsePoints` (drawn in their colours).
        title: the figure's title (default: the number of cameras and points).
        max_points: at most this many points are drawn (a fixed random subsample).
        flagged: positions in ``cameras`` to draw in red (e.g. the cameras of a
            ``looks_away`` finding of :func:`camcal.check_dataset`).
        depth: frustum depth in world units (default: scaled to the scene,
            :func:`camera_frustums`).

    Returns:
        the path written (atomically). :class:`CamcalError` for no posed camera, another
        suffix, or a missing plotting package (naming the ``camcal[show]`` extra).

    >>> import os, tempfile
    >>> from camcal import Intrinsics
    >>> K = Intrinsics(fx=500.0, fy=500.0, cx=319.5, cy=239.5, width=640, height=480)
    >>> rig = [Camera(K, None, np.eye(3), np.array([x, 0.0, 4.0]), f"c{x}") for x in range(3)]
    >>> path = plot_cameras(rig, os.path.join(tempfile.mkdtemp(), "cameras.png"))
    >>> path.stat().st_size > 10_000
    True
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".html", ".htm", ".png"):
        raise CamcalError(f"{p}: the view is written as .html (interactive) or .png; got {suffix or 'no suffix'!r}")
    g = camera_frustums(cameras, depth)
    drawn = None
    total = 0
    if points is not None:
        subsample = getattr(points, "subsample", None)
        chosen = subsample(max_points) if subsample is not None else points
        xyz = real_array(getattr(chosen, "xyz", chosen), "points", (None, 3), batched=False, finite=True)
        total = len(points) if subsample is not None else len(xyz)
        if subsample is None and len(xyz) > max_points:
            xyz = xyz[np.sort(np.random.default_rng(0).choice(len(xyz), size=max_points, replace=False))]
        rgb = getattr(chosen, "rgb", None)
        drawn = (xyz, None if rgb is None else np.asarray(rgb, dtype=np.uint8))
    n = len(g["index"])
    if title is None:
        title = f"{n} camera{'s' if n != 1 else ''}" + (
            f", {len(drawn[0])} of {total} sparse points" if drawn is not None else ""
        )
    flagged_set = {int(i) for i in flagged}
    if suffix == ".png":
        _png(cameras, g, drawn, title, flagged_set, p)
    else:
        write_atomic(p, _html(cameras, g, drawn, title, flagged_set))
    return p
