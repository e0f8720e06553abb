"""Open3D ``OffscreenRenderer``: the camera setup that lands pixels where OpenCV puts them.

``OffscreenRenderer.setup_camera(intrinsic_matrix, extrinsic_matrix, width, height)`` builds
its projection in ``FilamentCamera::SetProjection`` (isl-org/Open3D
``cpp/open3d/visualization/rendering/filament/FilamentCamera.cpp``) as
P[0, 2] = 1 - 2 cx / W, P[1, 2] = -1 + 2 cy / H: that treats cx, cy in the **corner**
convention, half a pixel off for an OpenCV K (whose P[0, 2] is 1 - (2 cx + 1) / W). So pass
it ``intrinsic_matrix`` here (OpenCV's K with cx + 0.5, cy + 0.5); or set the frustum
directly with ``scene.camera.set_projection(Camera.Projection.Perspective, left, right,
bottom, top, near, far)`` (glFrustum's arguments, :func:`camcal.frustum_from_intrinsics`) and
``scene.camera.look_at(center, eye, up)``. The extrinsic is world → camera in OpenCV axes.
Open3D's intrinsic projection has an infinite far plane (``custom_proj[3][2] = -2 near``).
Tested with Open3D 0.20's headless OffscreenRenderer (tests/adapters/test_open3d_renderer.py):
this K lands pixels within 2e-5 px; OpenCV's K passed as it is lands 0.5 px off.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._checks import check_planes
from ..formats import Camera
from ..intrinsics import Intrinsics
from ..projection import frustum_from_intrinsics
from ._camera import single_camera, world_to_camera

__all__ = ["Open3DCamera", "open3d"]


@dataclass(frozen=True, eq=False)
class Open3DCamera:
    """The arguments of Open3D's camera setup.

    Attributes:
        intrinsic_matrix: (3, 3) for ``setup_camera`` (cx + 0.5, cy + 0.5: Open3D's convention).
        extrinsic_matrix: (4, 4) world → camera, OpenCV axes.
        frustum: (left, right, bottom, top, near, far) for ``set_projection``, or None (skew).
        eye, center, up: for ``scene.camera.look_at(center, eye, up)``.
    """

    intrinsic_matrix: np.ndarray
    extrinsic_matrix: np.ndarray
    width: int
    height: int
    frustum: tuple[float, float, float, float, float, float] | None
    eye: np.ndarray
    center: np.ndarray
    up: np.ndarray

    def snippet(self, renderer: str = "renderer") -> str:
        """Python for an ``open3d.visualization.rendering.OffscreenRenderer`` named ``renderer``."""
        K, E = self.intrinsic_matrix.tolist(), self.extrinsic_matrix.tolist()
        lines = [
            "# camcal: OpenCV camera -> Open3D OffscreenRenderer (K in Open3D's corner convention)",
            "import numpy as np",
            f"{renderer}.setup_camera(np.array({K}), np.array({E}), {self.width}, {self.height})",
        ]
        if self.frustum is None:  # a skewed camera has no frustum
            return "\n".join(lines)
        frustum = ", ".join(repr(float(v)) for v in self.frustum)
        return "\n".join(
            [
                *lines,
                "# or, the same camera from its frustum:",
                "from open3d.visualization.rendering import Camera",
                f"{renderer}.scene.camera.set_projection(Camera.Projection.Perspective, {frustum})",
                f"{renderer}.scene.camera.look_at({self.center.tolist()}, {self.eye.tolist()}, {self.up.tolist()})",
            ]
        )


def open3d(
    camera: Intrinsics | Camera, near: float, far: float, *, rotation: Any = None, translation: Any = None
) -> Open3DCamera:
    """Open3D OffscreenRenderer camera arguments of an OpenCV camera.

    >>> from camcal import Intrinsics
    >>> o = open3d(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), 0.1, 100.0)
    >>> o.intrinsic_matrix[:2, 2].tolist(), o.frustum[:2]
    ([320.0, 240.0], (-0.064, 0.064))
    """
    K, R, t = single_camera(camera, rotation, translation, "an Open3D camera")
    near, far = check_planes(near, far)
    extrinsic = world_to_camera(R, t)
    R, t = extrinsic[:3, :3], extrinsic[:3, 3]
    intrinsic = np.asarray(K.matrix(), dtype=np.float64).copy()
    intrinsic[0, 2] += 0.5
    intrinsic[1, 2] += 0.5
    frustum = None
    if K.skew == 0:
        f = frustum_from_intrinsics(K, near, far, pixel_convention="opencv")
        frustum = tuple(float(getattr(f, k)) for k in ("left", "right", "bottom", "top", "near", "far"))
    eye = -R.T @ t
    return Open3DCamera(
        intrinsic,
        extrinsic,
        int(K.width),
        int(K.height),
        frustum,  # type: ignore[arg-type]
        eye,
        eye + R[2],
        -R[1],
    )
