"""Draw the pictures of docs/distortion.md on the real OpenGL rasterizer (llvmpipe here):
``python docs/distortion_figures.py`` from the repository root writes docs/distortion-*.png."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from camcal import Intrinsics, check_distorted_render
from camcal.formats import Camera, Distortion
from cli.lens_verify import plot_lens_fields

DOCS = Path(__file__).resolve().parent
# ROS usb_cam's calibration (640 x 480, strong barrel distortion)
USB = Camera(Intrinsics(438.78, 435.4, 305.6, 243.7, 640, 480),
             Distortion("plumb_bob", (-0.361976, 0.11051, 0.001014, 0.000505, 0.0)))
# a real 3264 x 3264 COLMAP OPENCV_FISHEYE camera (past 180°) at 1/8 size
FISHEYE = Camera(Intrinsics(123.875, 123.875, 203.5, 203.5, 408, 408),
                 Distortion("equidistant", (0.024943, 0.004998, -0.017542, 0.004552)))


def checker(points: np.ndarray, size: float) -> np.ndarray:
    """A checkerboard painted on the scene: grey levels from the points' world coordinates."""
    cells = np.floor(points / size).astype(np.int64)
    board = (cells[..., 0] + cells[..., 1] + cells[..., 2]) % 2
    shade = np.clip(1.3 - np.linalg.norm(points, axis=-1) / np.nanmax(np.linalg.norm(points, axis=-1)), 0.2, 1.0)
    return np.where(np.isfinite(points).all(-1), (0.35 + 0.65 * board) * shade, np.nan)


def main() -> None:
    check = check_distorted_render(USB, 0.5, 50.0, backend="opengl", control=True)
    result = check.render
    from camcal.lens_check import _draw
    from camcal.render import reference_plane

    scene = reference_plane(result.render_intrinsics, 0.5, 50.0).scene(api=result.clip_space)
    width, height = result.render_size
    render, _ = _draw(result.projection, width, height, backend="opengl", space=result.clip_space,
                      positions=scene["positions"], triangles=scene["triangles"], attributes=scene["attributes"])
    size = float(np.nanmedian(render[..., 2])) / 12
    figure, axes = plt.subplots(1, 3, figsize=(14, 4.2), layout="constrained")
    axes[0].imshow(checker(render, size), cmap="gray", vmin=0, vmax=1)
    axes[0].add_patch(plt.Polygon(np.c_[result.map_x[0], result.map_y[0]].tolist()
                                  + np.c_[result.map_x[:, -1], result.map_y[:, -1]].tolist()
                                  + np.c_[result.map_x[-1, ::-1], result.map_y[-1, ::-1]].tolist()
                                  + np.c_[result.map_x[::-1, 0], result.map_y[::-1, 0]].tolist(),
                                  fill=False, edgecolor="red", linewidth=1))
    axes[0].set_title(f"1. pinhole render {width}x{height} (OpenGL, llvmpipe);\nred: the distorted image's border",
                      fontsize=9)
    axes[1].imshow(checker(result.warp(render), size), cmap="gray", vmin=0, vmax=1)
    axes[1].set_title("2. warped with the map: the image the real lens sees (640x480)", fontsize=9)
    rows, columns = np.mgrid[0:480, 0:640]
    shift = np.hypot(result._map[..., 0] - columns - (result.render_intrinsics.cx - USB.intrinsics.cx),
                     result._map[..., 1] - rows - (result.render_intrinsics.cy - USB.intrinsics.cy))
    shown = axes[2].imshow(shift, cmap="magma")
    step = 40
    axes[2].quiver(columns[::step, ::step], rows[::step, ::step],
                   (result._map[..., 0] - columns - (result.render_intrinsics.cx - USB.intrinsics.cx))[::step, ::step],
                   -(result._map[..., 1] - rows - (result.render_intrinsics.cy - USB.intrinsics.cy))[::step, ::step],
                   color="cyan", angles="xy")
    figure.colorbar(shown, ax=axes[2], shrink=0.8,
                    label="render pixel − distorted pixel (px, principal points aligned)")
    axes[2].set_title("3. the map: where each distorted pixel samples the render", fontsize=9)
    for ax in axes:
        ax.tick_params(labelsize=7)
    figure.suptitle("camcal.distorted_render: ROS usb_cam (plumb_bob k1 = -0.36), 640x480", fontsize=10)
    figure.savefig(DOCS / "distortion-method.png", dpi=90)
    plt.close(figure)

    plot_lens_fields(str(DOCS / "distortion-residual.png"),
                     [(f"opengl ({check.renderer})", check.residual, check.control_residual)],
                     title="4. residual: cv2.projectPoints of the point drawn on each pixel − the pixel "
                           "(ROS usb_cam, plumb_bob)", bound_px=check.bound_px)

    fisheye = check_distorted_render(FISHEYE, 0.5, 50.0, backend="opengl")
    cube = fisheye.render
    walls = []
    from camcal.lens_check import _box, _box_mesh

    corners, triangles = _box_mesh(_box(0.5, 50.0))
    E = np.array([1.0, -1.0, -1.0])
    n = cube.render_size[0]
    for face in cube.faces:
        image, _ = _draw(cube.projection, n, n, backend="opengl", space=cube.clip_space,
                         positions=(corners @ face.rotation.T) * E, triangles=triangles, attributes=corners)
        walls.append(image)
    figure, axes = plt.subplots(1, len(walls) + 2, figsize=(18, 3.4), layout="constrained",
                                gridspec_kw={"width_ratios": [1] * len(walls) + [1.3, 1.5]})
    for ax, face, image in zip(axes, cube.faces, walls, strict=False):
        ax.imshow(checker(image, 0.5), cmap="gray", vmin=0, vmax=1)
        ax.set_title(f"cube face {face.name} ({n}x{n})", fontsize=8)
        ax.axis("off")
    axes[-2].imshow(checker(cube.warp(walls), 0.5), cmap="gray", vmin=0, vmax=1)
    axes[-2].set_title("warped: the 266° fisheye image (408x408)", fontsize=8)
    axes[-2].axis("off")
    shown = axes[-1].imshow(fisheye.residual, cmap="viridis")
    figure.colorbar(shown, ax=axes[-1], shrink=0.8, label="residual (px)")
    axes[-1].set_title(f"residual vs the equidistant model: max {fisheye.max_residual:.2g} px", fontsize=8)
    figure.suptitle("cubemap path: COLMAP OPENCV_FISHEYE camera seeing past 180°, inside a box", fontsize=10)
    figure.savefig(DOCS / "distortion-cubemap.png", dpi=80)
    plt.close(figure)
    print(f"pinhole: max residual {check.max_residual:.3g} px, control {check.control_max_residual:.3g} px; "
          f"cubemap: max residual {fisheye.max_residual:.3g} px")


if __name__ == "__main__":
    main()
