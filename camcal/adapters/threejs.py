"""three.js (WebGLRenderer): the camera matrices to set, and the JavaScript that sets them.

three.js's WebGLRenderer is OpenGL (WebGL 2): clip space NDC z in [-1, 1], y up, eye space
x right, y up, looking down -z, framebuffer origin bottom-left — camcal's ``"opengl"``
preset. ``Matrix4.elements`` is column-major (three.js docs, Matrix4: "internally stored in
column-major order"), so the arrays here are ``camcal.flatten_matrix(M, layout="column_major")``.
``camera.matrixWorld`` is camera-to-world with OpenGL camera axes:
``camcal.pose_from_extrinsics(R, t, convention="opengl")``. The renderer reads
``camera.projectionMatrix`` and ``camera.matrixWorldInverse`` (set by
``camera.updateMatrixWorld()`` from ``matrixWorld``); ``PerspectiveCamera.updateProjectionMatrix()``
would rebuild the projection from ``fov``/``aspect`` and lose the principal point, so the
snippet never calls it. Tested in headless Chromium with three from npm
(tests/adapters/test_threejs_browser.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._checks import check_planes
from ..formats import Camera
from ..intrinsics import Intrinsics
from ..layout import flatten_matrix
from ..poses import pose_from_extrinsics
from ..projection import projection_from_intrinsics
from ._camera import single_camera

__all__ = ["ThreeJSCamera", "threejs"]


def _array(values: list[float]) -> str:
    """A JavaScript array literal of ``values``, each as its shortest round-trip repr."""
    return "[" + ", ".join(repr(v) for v in values) + "]"


def _elements(matrix: np.ndarray) -> list[float]:
    """``matrix`` in the order of three.js's ``Matrix4.elements`` (column-major)."""
    return [float(v) for v in flatten_matrix(matrix, layout="column_major")]


@dataclass(frozen=True, eq=False)
class ThreeJSCamera:
    """The matrices of one camera for three.js (row-major numpy arrays; ``*_elements`` in
    three.js's column-major ``Matrix4.elements`` order).

    Attributes:
        projection_matrix: (4, 4) OpenGL projection (camcal's ``"opengl"`` preset).
        matrix_world: (4, 4) camera-to-world with OpenGL camera axes, or None without a pose.
    """

    projection_matrix: np.ndarray
    matrix_world: np.ndarray | None

    def snippet(self, variable: str = "camera") -> str:
        """JavaScript that sets ``variable`` (a ``THREE.Camera`` or ``THREE.PerspectiveCamera``)."""
        lines = [
            "// camcal: OpenCV intrinsics -> three.js WebGLRenderer (OpenGL clip space; matrices column-major).",
            "// Render at the calibration's aspect ratio; do not call updateProjectionMatrix() afterwards.",
            f"{variable}.projectionMatrix.fromArray({_array(self.projection_elements)});",
            f"{variable}.projectionMatrixInverse.fromArray({_array(self.projection_inverse_elements)});",
        ]
        if self.matrix_world is not None:
            lines += [
                "// camera-to-world, OpenGL camera axes (x right, y up, looking down -z)",
                f"{variable}.matrixAutoUpdate = false;",
                f"{variable}.matrix.fromArray({_array(_elements(self.matrix_world))});",
                f"{variable}.matrix.decompose({variable}.position, {variable}.quaternion, {variable}.scale);",
                f"{variable}.updateMatrixWorld(true);  // sets matrixWorld and matrixWorldInverse",
            ]
        return "\n".join(lines)

    @property
    def projection_elements(self) -> list[float]:
        """``camera.projectionMatrix.elements`` (column-major)."""
        return _elements(self.projection_matrix)

    @property
    def projection_inverse_elements(self) -> list[float]:
        """``camera.projectionMatrixInverse.elements`` (column-major)."""
        return _elements(np.linalg.inv(self.projection_matrix))

    @property
    def matrix_world_elements(self) -> list[float] | None:
        """``camera.matrixWorld.elements`` (column-major), or None without a pose."""
        return None if self.matrix_world is None else _elements(self.matrix_world)


def threejs(
    camera: Intrinsics | Camera, near: float, far: float, *, rotation: Any = None, translation: Any = None
) -> ThreeJSCamera:
    """three.js camera matrices of an OpenCV camera (pixel convention ``"opencv"``).

    ``projection_matrix`` is :func:`camcal.projection_from_intrinsics` with the ``"opengl"``
    preset; ``matrix_world`` is ``pose_from_extrinsics(R, t, convention="opengl")`` when a
    pose is given (``rotation``/``translation``, OpenCV world → camera) or the record has one.

    >>> from camcal import Intrinsics
    >>> cam = threejs(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), 0.1, 100.0)
    >>> cam.projection_elements[:2], cam.projection_elements[11]
    ([1.5625, 0.0], -1.0)
    """
    K, R, t = single_camera(camera, rotation, translation, "a three.js camera")
    near, far = check_planes(near, far)
    P = np.asarray(projection_from_intrinsics(K, near, far, pixel_convention="opencv", api="opengl"), dtype=np.float64)
    world = (
        None
        if R is None or t is None
        else np.asarray(pose_from_extrinsics(R, t, convention="opengl"), dtype=np.float64)
    )
    return ThreeJSCamera(P, world)
