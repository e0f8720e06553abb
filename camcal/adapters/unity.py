"""Unity: the Physical Camera properties and the exact ``Camera.projectionMatrix``.

Unity's ``Camera.projectionMatrix`` and ``worldToCameraMatrix`` follow the OpenGL convention
(Unity Scripting Reference, Camera.projectionMatrix and Camera.worldToCameraMatrix: "camera
space matches OpenGL convention: camera's forward is the negative Z axis"); Unity converts
to the platform's clip space itself (GL.GetGPUProjectionMatrix). So the exact matrix is
camcal's ``"opengl"`` projection. Unity's world is left-handed (x right, y up, z forwards);
camcal maps a right-handed world to it by negating z (p_unity = diag(1, 1, -1) p), under
which the camera's ``transform`` has rotation diag(1, 1, -1) · [right, -down, forwards] (a
proper rotation) and position diag(1, 1, -1) · C, and Unity's own
``worldToCameraMatrix = Scale(1, 1, -1) · transform.worldToLocalMatrix`` equals camcal's
OpenGL view matrix · diag(1, 1, -1).

Physical Camera (Unity Manual, "Using Physical Cameras"; Scripting Reference
Camera.sensorSize, Camera.focalLength, Camera.lensShift, Camera.gateFit): with
``gateFit = None`` the sensor is stretched onto the view, so fx = focalLength · W /
sensorSize.x and fy = focalLength · H / sensorSize.y; ``lensShift`` is in sensor sizes
("a lens shift of 0.5 offsets the sensor by half its horizontal size") and shifts the
frustum: P[0, 2] = 2 lensShift.x, P[1, 2] = 2 lensShift.y of the OpenGL matrix, so with the
principal point's offset from the centre (dx, dy) = (cx + 1/2 - W/2, cy + 1/2 - H/2) in
OpenCV pixels, lensShift = (-dx / W, dy / H) (a positive shift pans the view right / up).
Checked by formula (tests/adapters), not against Unity.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._checks import check_planes, check_positive_scalar
from ..formats import Camera
from ..intrinsics import Intrinsics
from ..poses import view_from_extrinsics
from ..projection import projection_from_intrinsics
from ..rotations import quaternion_from_rotation
from ._camera import single_camera

__all__ = ["UnityCamera", "unity"]

_Z_FLIP = np.diag([1.0, 1.0, -1.0])


@dataclass(frozen=True, eq=False)
class UnityCamera:
    """What to set on a Unity ``Camera`` (numbers in float64; Unity keeps float32).

    Attributes:
        focal_length: ``Camera.focalLength`` in mm (None for a skewed camera).
        sensor_size: ``Camera.sensorSize`` (width, height) in mm.
        lens_shift: ``Camera.lensShift`` (x, y) in sensor sizes.
        gate_fit: ``Camera.gateFit``: always ``"None"`` (stretch the sensor onto the view).
        projection_matrix: (4, 4) ``Camera.projectionMatrix`` (OpenGL convention; exact, skew too).
        position: ``transform.position`` in Unity's world (your z negated), or None.
        rotation: ``transform.rotation`` as Unity's Quaternion (x, y, z, w), or None.
        world_to_camera_matrix: (4, 4) ``Camera.worldToCameraMatrix`` on Unity world points, or None.
    """

    focal_length: float | None
    sensor_size: tuple[float, float] | None
    lens_shift: tuple[float, float] | None
    gate_fit: str
    near: float
    far: float
    projection_matrix: np.ndarray
    position: np.ndarray | None
    rotation: np.ndarray | None
    world_to_camera_matrix: np.ndarray | None

    def snippet(self, variable: str = "cam") -> str:
        """C# that sets the Unity camera ``variable``."""

        def f(value: float) -> str:
            return f"{float(value)!r}f"

        lines = ["// camcal: OpenCV intrinsics -> Unity (OpenGL-convention matrices, world z negated)"]
        if self.focal_length is not None:
            assert self.sensor_size is not None
            assert self.lens_shift is not None
            lines += [
                f"{variable}.usePhysicalProperties = true;",
                f"{variable}.sensorSize = new Vector2({f(self.sensor_size[0])}, {f(self.sensor_size[1])});",
                f"{variable}.focalLength = {f(self.focal_length)};",
                f"{variable}.lensShift = new Vector2({f(self.lens_shift[0])}, {f(self.lens_shift[1])});",
                f"{variable}.gateFit = Camera.GateFitMode.None;",
            ]
        lines += [
            f"{variable}.nearClipPlane = {f(self.near)};",
            f"{variable}.farClipPlane = {f(self.far)};",
            "// the exact projection (overrides the physical properties until ResetProjectionMatrix()):",
        ]
        columns = ", ".join(
            "new Vector4(" + ", ".join(f(v) for v in self.projection_matrix[:, j]) + ")" for j in range(4)
        )
        lines.append(f"{variable}.projectionMatrix = new Matrix4x4({columns});")
        if self.position is not None and self.rotation is not None:
            p, q = self.position, self.rotation
            lines.append(
                f"{variable}.transform.SetPositionAndRotation(new Vector3({f(p[0])}, {f(p[1])}, {f(p[2])}), "
                f"new Quaternion({f(q[0])}, {f(q[1])}, {f(q[2])}, {f(q[3])}));"
            )
        return "\n".join(lines)


def unity(
    camera: Intrinsics | Camera,
    near: float,
    far: float,
    *,
    sensor_width: float = 36.0,
    rotation: Any = None,
    translation: Any = None,
) -> UnityCamera:
    """Unity Physical Camera properties and matrices of an OpenCV camera.

    ``sensor_width`` (mm) fixes the physical scale (only f / sensor matters):
    focalLength = fx · sensor_width / W, sensorSize = (sensor_width, focalLength · H / fy).

    >>> from camcal import Intrinsics
    >>> u = unity(Intrinsics(1000.0, 1000.0, 959.5, 539.5, 1920, 1080), 0.1, 100.0)
    >>> u.focal_length, u.sensor_size, u.lens_shift
    (18.75, (36.0, 20.25), (0.0, 0.0))
    """
    sensor_width = check_positive_scalar(sensor_width, "sensor_width", "be a positive finite number of millimetres")
    K, R, t = single_camera(camera, rotation, translation, "a Unity camera")
    near, far = check_planes(near, far)
    width, height = float(K.width), float(K.height)
    P = np.asarray(projection_from_intrinsics(K, near, far, pixel_convention="opencv", api="opengl"), dtype=np.float64)
    focal = sensor = shift = None
    if K.skew == 0:
        focal = float(K.fx) * sensor_width / width
        sensor = (float(sensor_width), focal * height / float(K.fy))
        dx, dy = float(K.cx) + 0.5 - width / 2, float(K.cy) + 0.5 - height / 2
        shift = (-dx / width + 0.0, dy / height + 0.0)
    position = quaternion = view = None
    if R is not None and t is not None:
        centre = -R.T @ t
        position = _Z_FLIP @ centre
        axes = np.stack([R[0], -R[1], R[2]], axis=1)  # columns right, up, forwards in your world
        quaternion = np.asarray(quaternion_from_rotation(_Z_FLIP @ axes, scalar_first=False), dtype=np.float64)
        flip4 = np.diag([1.0, 1.0, -1.0, 1.0])
        view = np.asarray(view_from_extrinsics(R, t, api="opengl"), dtype=np.float64) @ flip4
    return UnityCamera(focal, sensor, shift, "None", near, far, P, position, quaternion, view)
