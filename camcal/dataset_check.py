"""Convention check of a whole dataset: :func:`check_dataset` and its :class:`DatasetReport`.

A dataset whose poses are read in the wrong convention looks plausible number by number; its
cameras simply point away from the scene. This module finds that, and the other silent
mistakes of camera datasets, from the :class:`~camcal.formats.Camera` records of any format
(:func:`camcal.load_all`), with the figures that show it and the reading that fixes it.

Geometry (OpenCV extrinsics, docs/conventions.md "Camera frames"): camera i maps a world point
X to ``x = R_i X + t_i``; its centre is ``C_i = -R_iᵀ t_i`` and its optical axis (camera +z)
in the world is ``d_i = R_iᵀ e_z``. A camera *looks at* a point when the point is in front of
it (z > 0) and projects within one image size of the principal point (|u - cx| <= W and
|v - cy| <= H: about twice the field of view). The *scene* is

- the sparse points when given (COLMAP points3D): a camera looks at the scene when at least
  half the median camera's share of the points projects into its image (z > 0, the pixel
  inside the image);
- else the cameras' common look-at point: the least-squares nearest point to the optical
  axes, ``X = (Σ (I - d_i d_iᵀ))⁻¹ Σ (I - d_i d_iᵀ) C_i``, over the cameras that look at it,
  found robustly: candidates are the closest points of pairs of axes; the one with the least
  truncated cost Σ min(r_i / 0.1, 1)² wins, r_i = max(|u_i - cx|/W, |v_i - cy|/H) (∞ behind
  the camera), then it is refined on the cameras that look at it.

The scene is looked for in every reading applied to all cameras. Another reading than the
file as read defines it (a whole file in another convention) when 90 % of the cameras look at
its point and its cost is lower by more than 1 (one whole camera); else the file as read does
when more than half of its cameras look closely at its point (r_i <= 0.25). With points,
the file as read defines it when more than half its cameras see them, else the reading under
which most do.
Cameras that do not look at the scene are reported, with the readings that make each of them
look at it. When one reading explains all of them it is the finding's fix: applied to every
camera when the file as read does not define the scene and that reading makes every camera
look at it (the whole file uses that convention), else to the reported cameras only. Two readings that both explain
them with mean angles to the scene within 0.5° of each other are a tie (e.g. ``inverted``
and ``extrinsics_as_opengl_pose`` for a scene at the world origin: their rigs differ by a
rotation of the whole world about x): reported, not fixed.

Readings (what the numbers of a pose may have meant; each maps a record's (R, t) to the
corrected world-to-camera extrinsics with :mod:`camcal.poses`):

- ``inverted``: the record's [R | t] is camera-to-world (OpenCV axes), read as world-to-camera;
- ``opengl_axes``: the camera axes are OpenGL's [right, up, backward], read as OpenCV's
  [right, down, forward] (the camera looks backwards);
- ``inverted_opengl``: [R | t] is camera-to-world with OpenGL axes (a NeRF / Blender
  transform_matrix) read as OpenCV world-to-camera (COLMAP's);
- ``extrinsics_as_opengl_pose``: the reverse: the file's transform_matrix held OpenCV
  world-to-camera extrinsics (a COLMAP pose pasted into transforms.json), which were read as a
  camera-to-world OpenGL pose;
- ``y_flip``: the world's and the image's y axes point the other way (y up read as y down):
  ``R' = F R F, t' = F t`` with F = diag(1, -1, 1).

Principal points: for a file in the OpenCV pixel convention ((0, 0) is the centre of the
top-left pixel: opencv, ros, kitti, middlebury) a principal point of exactly (W/2, H/2) is the
image centre in the *corner* convention; for a corner-convention file (colmap, nerf, blender:
docs/formats.md) a stored (W-1)/2, (H-1)/2 is the centre in OpenCV's. Either is reported
with the reading that converts it (:func:`camcal.convert_pixel_convention`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._checks import check_finite, excerpt, real_array
from .errors import CamcalError
from .formats._record import Camera, camera_records
from .intrinsics import Intrinsics, convert_pixel_convention
from .poses import extrinsics_from_pose, pose_from_extrinsics

__all__ = ["FINDING_KINDS", "READINGS", "DatasetReport", "Finding", "Reading", "check_dataset", "check_pose_matrices"]

READINGS: dict[str, str] = {
    "inverted": "camera-to-world read as world-to-camera",
    "opengl_axes": "OpenGL camera axes (x right, y up, looking down -z) read as OpenCV's",
    "inverted_opengl": "camera-to-world with OpenGL camera axes (a NeRF/Blender transform_matrix) read as "
    "world-to-camera",
    "extrinsics_as_opengl_pose": "world-to-camera OpenCV extrinsics (a COLMAP pose) read as a camera-to-world "
    "OpenGL transform_matrix (NeRF/Blender)",
    "y_flip": "world and image y axes flipped (y up read as y down)",
    "corner_principal_point": "principal point measured from the image corner (COLMAP/NeRF convention) in an "
    "OpenCV-convention file",
    "opencv_principal_point": "principal point in OpenCV's convention (centre of the top-left pixel) in a "
    "corner-convention file",
}
"""Every reading a finding may propose: name → what the file's numbers then meant."""

FINDING_KINDS: tuple[str, ...] = (
    "looks_away",
    "non_rigid_rotation",
    "duplicate_poses",
    "outlier_intrinsics",
    "pixel_convention",
    "image_size",
)
"""The kinds of :class:`Finding`, in report order."""

PIXEL_CONVENTIONS: dict[str, str] = {
    "opencv": "opencv",
    "ros": "opencv",
    "kitti": "opencv",
    "middlebury": "opencv",
    "colmap": "corner",
    "nerf": "corner",
    "blender": "corner",
}
"""The pixel convention each format stores its principal point in (docs/formats.md); a
format module may also state it as ``PIXEL_CONVENTION``. The camcal format stores its own
(``pixel_convention``), so it is not checked."""

_POSE_READINGS = ("inverted", "opengl_axes", "inverted_opengl", "extrinsics_as_opengl_pose", "y_flip")
_LOOK_AT_OFFSET = 1.0  # a camera looks at a point within this many image sizes of its principal point
_RIGID_TOLERANCE = 1e-6  # max |R Rᵀ - I| above which a (still accepted) rotation is reported
_DUPLICATE_TOLERANCE = 1e-9  # centres within this fraction of the scene size, rotations within this
_OUTLIER_MADS = 5.0  # robust z-score of an outlier intrinsic ...
_OUTLIER_FRACTION = 0.05  # ... that is also this far from the group median (of f, or of W / H)
_MIN_GROUP = 5  # cameras of one image size needed for the outlier test
_MAX_SCENE_POINTS = 4000  # the look-away test uses at most this many of the sparse points
_COST_OFFSET = 0.1  # the look-at cost counts a camera fully off at this many image sizes
_CLOSE_OFFSET = 0.25  # as read, a majority must look this close (image sizes) at the scene
_WHOLE_FILE = 0.9  # a reading defines the scene (as read does not) if this share of cameras looks at it
_AMBIGUOUS_DEG = 0.5  # two readings whose mean angles to the scene differ less than this tie
_TABLE = 2_000_000  # cameras x candidate points evaluated at once, at most (memory)
_PAIRS = 256  # candidate look-at points from this many pairs of optical axes
_FLIP_Y = np.diag([1.0, -1.0, 1.0])


def _json_fields(record: Any, *names: str) -> dict[str, Any]:
    """The named attributes of a report record, JSON-ready: tuples as lists, records (and
    tuples of them) by their own ``to_dict``."""

    def ready(value: Any) -> Any:
        if isinstance(value, tuple):
            return [ready(item) for item in value]
        return value.to_dict() if hasattr(value, "to_dict") else value

    return {name: ready(getattr(record, name)) for name in names}


@dataclass(frozen=True)
class Reading:
    """One reading a finding proposes: its ``name`` (a key of :data:`READINGS`), what it
    means, and the cameras (labels) among the finding's that it fixes."""

    name: str
    description: str
    fixes: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: name, description, fixes (the count) and cameras."""
        return {**_json_fields(self, "name", "description"), "fixes": len(self.fixes), "cameras": list(self.fixes)}


@dataclass(frozen=True)
class Finding:
    """One problem of a dataset.

    Attributes:
        kind: one of :data:`FINDING_KINDS`.
        summary: one line with the figures.
        cameras: the labels of the cameras concerned (their names, or ``#<index>``).
        indices: their positions in the list given to :func:`check_dataset`.
        evidence: the figures, JSON-ready (finite numbers, strings, lists, dicts).
        readings: the readings that would explain the cameras, each with the ones it fixes,
            best first.
        fix: the reading :meth:`DatasetReport.fixed_cameras` applies (it explains every
            camera of the finding), or None.
        fix_indices: the cameras it is applied to (all of the dataset when the whole file
            uses that convention).
    """

    kind: str
    summary: str
    cameras: tuple[str, ...]
    indices: tuple[int, ...]
    evidence: dict[str, Any]
    readings: tuple[Reading, ...] = ()
    fix: str | None = None
    fix_indices: tuple[int, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form of the finding."""
        fields = _json_fields(self, "kind", "summary", "cameras", "indices", "evidence", "readings", "fix")
        return {**fields, "fix_cameras": len(self.fix_indices)}


@dataclass(frozen=True)
class DatasetReport:
    """What :func:`check_dataset` found: ``findings`` (empty for a clean dataset), ``notes``
    (what could not be checked, and why), the camera counts and the ``scene`` the cameras
    were tested against."""

    findings: tuple[Finding, ...]
    notes: tuple[str, ...]
    camera_count: int
    posed_count: int
    scene: dict[str, Any]
    _cameras: tuple[Camera, ...] = field(repr=False, default=())

    @property
    def clean(self) -> bool:
        """True when there is no finding."""
        return not self.findings

    @property
    def fixable(self) -> bool:
        """True when some finding has a reading that explains all of its cameras."""
        return any(f.fix is not None for f in self.findings)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form of the report (every number finite)."""
        fields = _json_fields(self, "scene", "findings", "notes")
        return {"clean": self.clean, "cameras": self.camera_count, "posed": self.posed_count, **fields}

    def text(self) -> str:
        """The report as lines of text, one block per finding."""
        lines = [
            f"{self.camera_count} camera{'s' if self.camera_count != 1 else ''} "
            f"({self.posed_count} posed); scene: {self.scene['description']}"
        ]
        for finding in self.findings:
            lines.append(f"{finding.kind}: {finding.summary}")
            lines.append(f"  cameras: {_listed(finding.cameras)}")
            for reading in finding.readings:
                mark = "  <- --fix applies it" if reading.name == finding.fix else ""
                lines.append(
                    f"  reading {reading.name} ({reading.description}): fixes {len(reading.fixes)} of "
                    f"{len(finding.cameras)}{mark}"
                )
        for note in self.notes:
            lines.append(f"note: {note}")
        lines.append(
            "clean: no findings"
            if self.clean
            else f"{len(self.findings)} finding{'s' if len(self.findings) != 1 else ''}"
        )
        return "\n".join(lines)

    def fixed_cameras(self) -> list[Camera]:
        """The cameras with every finding's :attr:`Finding.fix` applied.

        Raises :class:`CamcalError` when no finding has a reading that explains all its
        cameras (nothing to apply).
        """
        if not self.fixable:
            raise CamcalError("no reading explains all the cameras of any finding; nothing to fix")
        cameras = list(self._cameras)
        for finding in self.findings:
            if finding.fix is None:
                continue
            for index in finding.fix_indices:
                cameras[index] = _apply_reading(finding.fix, cameras[index])
        return cameras


def _listed(labels: Sequence[str], limit: int = 8) -> str:
    shown = ", ".join(labels[:limit])
    return shown + (f", … ({len(labels) - limit} more)" if len(labels) > limit else "")


def _label(camera: Camera, index: int) -> str:
    return camera.name if camera.name else f"#{index}"


def _labels(cameras: Sequence[Camera], indices: Iterable[int]) -> tuple[str, ...]:
    """The labels of ``cameras[i]`` for i in ``indices``."""
    return tuple(_label(cameras[i], i) for i in indices)


def _size_and_principal_point(camera: Camera) -> tuple[float, float, float, float]:
    """W, H, cx, cy of one camera, as floats."""
    K = camera.intrinsics
    return float(K.width), float(K.height), float(K.cx), float(K.cy)


def _rigid(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """[[R, t], [0, 0, 0, 1]] of shape (*, 4, 4)."""
    T = np.zeros((*R.shape[:-2], 4, 4))
    T[..., :3, :3], T[..., :3, 3], T[..., 3, 3] = R, t, 1.0
    return T


def _read_as(name: str, R: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-to-camera OpenCV extrinsics when the record's (R, t) meant reading ``name``."""
    if name == "y_flip":
        return _FLIP_Y @ R @ _FLIP_Y, t @ _FLIP_Y
    if name == "extrinsics_as_opengl_pose":
        T = np.asarray(pose_from_extrinsics(R, t, convention="opengl"))
        return T[..., :3, :3], T[..., :3, 3]
    # the other readings: the record holds a camera-to-world pose with these camera axes
    if name == "inverted":
        pose, axes = _rigid(R, t), "opencv"
    elif name == "opengl_axes":
        pose, axes = np.asarray(pose_from_extrinsics(R, t, convention="opencv")), "opengl"
    elif name == "inverted_opengl":
        pose, axes = _rigid(R, t), "opengl"
    else:
        raise CamcalError(f"reading must be one of {', '.join(map(repr, _POSE_READINGS))}; got {name!r}")
    R_o, t_o = extrinsics_from_pose(pose, convention=axes)
    return np.asarray(R_o), np.asarray(t_o)


_PRINCIPAL_POINT_READINGS = {
    "corner_principal_point": ("corner", "opencv"),
    "opencv_principal_point": ("opencv", "corner"),
}
"""The principal-point readings: the pixel convention the file's numbers were in, and the file's own."""


def _apply_reading(name: str, camera: Camera) -> Camera:
    K, R, t = camera.intrinsics, camera.rotation, camera.translation
    if name in _PRINCIPAL_POINT_READINGS:
        source, target = _PRINCIPAL_POINT_READINGS[name]
        K = convert_pixel_convention(K, source=source, target=target)
    else:
        R, t = _read_as(name, np.asarray(R), np.asarray(t))
    return Camera(K, camera.distortion, R, t, camera.name, camera.source_format)


@dataclass(frozen=True)
class _Rig:
    """The posed cameras as arrays: R (N, 3, 3), t (N, 3), K values (N,) each, centres, axes."""

    R: np.ndarray
    t: np.ndarray
    fx: np.ndarray
    fy: np.ndarray
    cx: np.ndarray
    cy: np.ndarray
    skew: np.ndarray
    width: np.ndarray
    height: np.ndarray

    @property
    def centres(self) -> np.ndarray:
        return -np.einsum("nji,nj->ni", self.R, self.t)

    @property
    def axes(self) -> np.ndarray:
        return self.R[:, 2, :]

    def read_as(self, name: str) -> _Rig:
        if name == "as_read":
            return self
        R, t = _read_as(name, self.R, self.t)
        return _Rig(R, t, self.fx, self.fy, self.cx, self.cy, self.skew, self.width, self.height)

    def pixels(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u, v, z) of world points X (P, 3) in every camera: shapes (N, P)."""
        x = X @ np.swapaxes(self.R, 1, 2) + self.t[:, None, :]  # (N, P, 3): R_n X_p + t_n
        z = x[..., 2]
        safe = np.where(z > 0, z, 1.0)
        a, b = x[..., 0] / safe, x[..., 1] / safe
        u = self.fx[:, None] * a + self.skew[:, None] * b + self.cx[:, None]
        v = self.fy[:, None] * b + self.cy[:, None]
        return u, v, z

    def in_image(self, X: np.ndarray) -> np.ndarray:
        """(N, P): point p in front of camera n and projecting inside its image."""
        u, v, z = self.pixels(X)
        W, H = self.width[:, None], self.height[:, None]
        return (z > 0) & (u >= -0.5) & (u <= W - 0.5) & (v >= -0.5) & (v <= H - 0.5)

    def offsets(self, X: np.ndarray, min_depth: float) -> np.ndarray:
        """(N, P): how far point p projects from camera n's principal point, in image sizes:
        max(|u - cx| / W, |v - cy| / H); infinite when p is not in front (z <= min_depth)."""
        u, v, z = self.pixels(X)
        r = np.maximum(
            np.abs(u - self.cx[:, None]) / self.width[:, None], np.abs(v - self.cy[:, None]) / self.height[:, None]
        )
        return np.where(z > min_depth, r, np.inf)

    def angles_deg(self, X: np.ndarray) -> np.ndarray:
        """(N,): angle between each optical axis and the direction from its centre to X."""
        to = X[None, :] - self.centres
        norm = np.linalg.norm(to, axis=1)
        cos = np.einsum("ni,ni->n", self.axes, to) / np.where(norm > 0, norm, 1.0)
        return np.where(norm > 0, np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))), 180.0)


def _rig(cameras: Sequence[Camera]) -> _Rig:
    def values(get: Callable[[Intrinsics], Any]) -> np.ndarray:
        return np.array([float(get(c.intrinsics)) for c in cameras])

    return _Rig(
        np.array([c.rotation for c in cameras], dtype=np.float64).reshape(-1, 3, 3),
        np.array([c.translation for c in cameras], dtype=np.float64).reshape(-1, 3),
        values(lambda K: K.fx),
        values(lambda K: K.fy),
        values(lambda K: K.cx),
        values(lambda K: K.cy),
        values(lambda K: K.skew),
        values(lambda K: K.width),
        values(lambda K: K.height),
    )


def _scale(points: np.ndarray) -> float:
    """A robust size of a point set: the median distance to its coordinate-wise median."""
    if len(points) < 2:
        return 1.0
    size = float(np.median(np.linalg.norm(points - np.median(points, axis=0), axis=1)))
    return size if size > 0 and math.isfinite(size) else 1.0


def _nearest_point(C: np.ndarray, d: np.ndarray) -> np.ndarray | None:
    """The least-squares nearest point to the lines C_i + s d_i (unit d_i), or None when the
    lines are (nearly) parallel and the point is not determined."""
    P = np.eye(3)[None] - d[:, :, None] * d[:, None, :]
    A = P.sum(axis=0)
    if np.linalg.eigvalsh(A)[0] < 1e-6 * len(C):
        return None
    return np.linalg.solve(A, np.einsum("nij,nj->i", P, C))


def _look_at(rig: _Rig, rng: np.random.Generator, scale: float) -> tuple[np.ndarray, np.ndarray, float]:
    """The robust common look-at point of the rig's cameras, its offset in each camera, and
    its truncated cost (``scale``: the size of the scene, for the depth a point needs to
    count as in front)."""
    C, d, n = rig.centres, rig.axes, len(rig.R)
    # every pair of a small rig, else _PAIRS random ones (each good with probability > 1/4
    # while fewer than half the cameras are wrong)
    budget = min(_PAIRS, max(32, _TABLE // n))  # the (cameras x candidates) table stays bounded
    pairs = (
        np.array([(i, j) for i in range(n) for j in range(i + 1, n)])
        if n * (n - 1) <= 2 * budget
        else rng.integers(0, n, size=(2 * budget, 2))
    )
    pairs = pairs[pairs[:, 0] != pairs[:, 1]][:budget]
    i, j = pairs[:, 0], pairs[:, 1]
    b = np.einsum("pi,pi->p", d[i], d[j])
    w = C[i] - C[j]
    e1, e2 = np.einsum("pi,pi->p", d[i], w), np.einsum("pi,pi->p", d[j], w)
    denom = 1.0 - b * b
    ok = denom > 1e-9
    s1 = np.where(ok, (b * e2 - e1) / np.where(ok, denom, 1.0), 0.0)
    s2 = np.where(ok, (e2 - b * e1) / np.where(ok, denom, 1.0), 0.0)
    closest = 0.5 * (C[i] + s1[:, None] * d[i] + C[j] + s2[:, None] * d[j])
    # (nearly) parallel axes: a point far along their mean direction (a forward-facing capture)
    mean_direction = d[i] + d[j]
    far = (
        0.5 * (C[i] + C[j])
        + 1e4 * scale * mean_direction / np.maximum(np.linalg.norm(mean_direction, axis=1), 1e-300)[:, None]
    )
    candidates = np.where(ok[:, None], closest, far)
    min_depth = 1e-6 * scale
    cost = np.minimum(rig.offsets(candidates, min_depth) / _COST_OFFSET, 1.0) ** 2  # (n, P), truncated (MSAC)
    best = int(np.argmin(cost.sum(axis=0)))
    X, total = candidates[best], float(cost[:, best].sum())
    for _ in range(3):  # refine on the cameras that look at it
        mask = rig.offsets(X[None], min_depth)[:, 0] <= _LOOK_AT_OFFSET
        if mask.sum() < 2:
            break
        refined = _nearest_point(C[mask], d[mask])
        if refined is None:
            break
        refined_offsets = rig.offsets(refined[None], min_depth)[:, 0]
        refined_total = float((np.minimum(refined_offsets / _COST_OFFSET, 1.0) ** 2).sum())
        if refined_total >= total:
            break
        X, total = refined, refined_total
    return X, rig.offsets(X[None], min_depth)[:, 0], total


def _fmt(value: float) -> str:
    return f"{value:.6g}"


def _looks_away(
    cameras: Sequence[Camera], posed: list[int], points: np.ndarray | None, notes: list[str]
) -> tuple[list[Finding], dict[str, Any]]:
    rig = _rig([cameras[i] for i in posed])
    n = len(posed)
    names = ["as_read", *_POSE_READINGS]
    rigs = {name: rig.read_as(name) for name in names}
    rng = np.random.default_rng(0)
    rivals: list[str] = []
    if points is not None:
        most = min(_MAX_SCENE_POINTS, max(256, _TABLE // n))
        scene_points = (
            points if len(points) <= most else points[np.sort(rng.choice(len(points), size=most, replace=False))]
        )
        share = {name: r.in_image(scene_points).mean(axis=1) for name, r in rigs.items()}
        best = np.max(np.stack(list(share.values())), axis=0)
        threshold = max(0.5 * float(np.median(best)), 1.0 / len(scene_points))
        target = np.median(scene_points, axis=0)
        scene = {
            "description": f"{len(points)} sparse points",
            "kind": "points",
            "points": len(points),
            "median_point": [float(v) for v in target],
            "share_threshold": threshold,
        }
        if float(np.median(best)) == 0.0:
            notes.append(
                "no camera sees the sparse points in any reading: the points are in another frame or unit; "
                "the look-away test was skipped"
            )
            return [], scene
        seen = {name: share[name] >= threshold for name in names}
        best = max(_POSE_READINGS, key=lambda name: int(seen[name].sum()))
        scene_reading = (
            "as_read" if seen["as_read"].sum() > n / 2 or seen[best].sum() <= seen["as_read"].sum() else best
        )
    else:
        if n < 3:
            notes.append(
                f"{n} posed camera{'s' if n != 1 else ''}: at least 3 are needed to find where they "
                "look; the look-away test was skipped"
            )
            return [], {"description": "none (fewer than 3 posed cameras)", "kind": "none"}
        # the scene's size: the larger of the rig's as read and in each reading (a corruption
        # may collapse the centres onto one point)
        scales = {name: max(_scale(rig.centres), _scale(r.centres)) for name, r in rigs.items()}
        looks = {name: _look_at(r, rng, scales[name]) for name, r in rigs.items()}
        # another reading defines the scene only when it makes at least half a camera's
        # difference (a y flip of a whole rig without points is a mirror image: a tie)
        best = min(_POSE_READINGS, key=lambda name: looks[name][2])
        # as read, a majority must look closely at its point (within a quarter image of the
        # principal point): a loose consensus of few cameras is found by chance
        as_read_count = int((looks["as_read"][1] <= _CLOSE_OFFSET).sum())

        def count(name: str) -> int:
            return int((looks[name][1] <= _LOOK_AT_OFFSET).sum())

        if count(best) >= _WHOLE_FILE * n and looks[best][2] < looks["as_read"][2] - 1.0:
            scene_reading = best
            # a reading whose rig is as consistent: the two differ by a motion of the whole world
            rivals = [
                name
                for name in _POSE_READINGS
                if name != best and count(name) >= _WHOLE_FILE * n and looks[name][2] < looks[best][2] + 1.0
            ]
        elif as_read_count >= 2 and as_read_count > n / 2:
            scene_reading = "as_read"
        else:
            notes.append(
                f"no common look-at region: {as_read_count} of {n} cameras look at one point as read, and "
                f"no reading makes {_WHOLE_FILE:.0%} of them look at one (an inside-out or walk-through "
                "capture?); give the scene's points (COLMAP points3D) for the look-away test"
            )
            return [], {"description": "none (no common look-at region)", "kind": "none"}
        target = looks[scene_reading][0]
        min_depth = 1e-6 * scales[scene_reading]
        seen = {name: r.offsets(target[None], min_depth)[:, 0] <= _LOOK_AT_OFFSET for name, r in rigs.items()}
        shown = np.where(np.abs(target) > 1e-9 * scales[scene_reading], target, 0.0)
        scene = {
            "description": f"the cameras' common look-at point ({', '.join(_fmt(v) for v in shown)})"
            + ("" if scene_reading == "as_read" else f", found in reading {scene_reading}"),
            "kind": "look_at",
            "look_at": [float(v) for v in target],
            "reading": scene_reading,
        }
    flagged = ~seen["as_read"]
    if not flagged.any():
        return [], scene
    angles = {name: r.angles_deg(target) for name, r in rigs.items()}
    labels = _labels(cameras, posed)
    flagged_at = np.flatnonzero(flagged)
    readings = []
    for name in _POSE_READINGS:
        fixed = flagged & seen[name]
        if fixed.any():
            readings.append((name, fixed, float(np.mean(angles[name][flagged]))))
    readings.sort(key=lambda item: (-int(item[1].sum()), item[2]))
    fix: str | None = None
    fix_indices: tuple[int, ...] = ()
    complete = sorted((item for item in readings if item[1].sum() == flagged.sum()), key=lambda item: item[2])
    tied = [item[0] for item in complete[1:] if item[2] - complete[0][2] < _AMBIGUOUS_DEG] + rivals
    ambiguous = bool(complete) and bool(tied)
    if complete and not ambiguous:
        fix = complete[0][0]
        whole_file = scene_reading != "as_read" and seen[fix].all()
        fix_indices = tuple(posed) if whole_file else tuple(posed[k] for k in flagged_at)
    evidence: dict[str, Any] = {
        "angle_to_scene_deg": {labels[k]: float(angles["as_read"][k]) for k in flagged_at},
        "median_angle_of_the_others_deg": float(np.median(angles["as_read"][~flagged])) if (~flagged).any() else None,
    }
    if points is not None:
        evidence["share_of_points_in_view"] = {labels[k]: float(share["as_read"][k]) for k in flagged_at}
        evidence["median_share_of_points_in_view"] = float(np.median(share["as_read"]))
    if evidence["median_angle_of_the_others_deg"] is None:
        del evidence["median_angle_of_the_others_deg"]
    worst = float(np.median(angles["as_read"][flagged]))
    summary = (
        f"{len(flagged_at)} of {n} posed cameras look away from the scene (its centre is a median "
        f"{worst:.3g}° off their optical axes)"
    )
    if ambiguous:
        summary += (
            f"; readings {complete[0][0]} and {' and '.join(tied)} both explain them equally well (they "
            "differ by a motion of the whole world, which only the scene's points can tell apart): no fix"
        )
    finding = Finding(
        "looks_away",
        summary,
        tuple(labels[k] for k in flagged_at),
        tuple(posed[k] for k in flagged_at),
        evidence,
        tuple(
            Reading(name, READINGS[name], tuple(labels[k] for k in np.flatnonzero(fixed)))
            for name, fixed, _ in readings
        ),
        fix,
        fix_indices,
    )
    return [finding], scene


def _non_rigid(cameras: Sequence[Camera], posed: list[int]) -> list[Finding]:
    R = np.array([cameras[i].rotation for i in posed]).reshape(-1, 3, 3)
    error = np.abs(R @ np.swapaxes(R, 1, 2) - np.eye(3)).max(axis=(1, 2))
    bad = np.flatnonzero(error > _RIGID_TOLERANCE)
    if not len(bad):
        return []
    labels = _labels(cameras, (posed[k] for k in bad))
    return [
        Finding(
            "non_rigid_rotation",
            f"{len(bad)} rotation{'s are' if len(bad) != 1 else ' is'} not orthonormal to "
            f"{_RIGID_TOLERANCE:g} (max |R Rᵀ - I| = {float(error[bad].max()):.3g}): stored in float32 or "
            "rounded, or a scaled matrix; re-orthonormalize (nearest rotation by SVD) before rendering",
            labels,
            tuple(posed[k] for k in bad),
            {"max_abs_RRt_minus_I": {labels[j]: float(error[k]) for j, k in enumerate(bad)}},
        )
    ]


def _duplicates(cameras: Sequence[Camera], posed: list[int]) -> list[Finding]:
    rig = _rig([cameras[i] for i in posed])
    C = rig.centres
    tolerance = _DUPLICATE_TOLERANCE * _scale(C)
    order = np.argsort(C[:, 0], kind="stable")
    parent = list(range(len(posed)))

    def root(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    sorted_x = C[order, 0]
    for position, k in enumerate(order):
        end = int(np.searchsorted(sorted_x, sorted_x[position] + tolerance, side="right"))
        others = order[position + 1 : end]
        if not len(others):
            continue
        close = (np.abs(C[others] - C[k]).max(axis=1) <= tolerance) & (
            np.abs(rig.R[others] - rig.R[k]).max(axis=(1, 2)) <= _DUPLICATE_TOLERANCE
        )
        for other in others[close]:
            parent[root(int(other))] = root(int(k))
    groups: dict[int, list[int]] = {}
    for k in range(len(posed)):
        groups.setdefault(root(k), []).append(k)
    sets = [sorted(g) for g in groups.values() if len(g) > 1]
    if not sets:
        return []
    members = sorted(k for g in sets for k in g)
    labels = {k: _label(cameras[posed[k]], posed[k]) for k in members}
    return [
        Finding(
            "duplicate_poses",
            f"{len(members)} cameras share {len(sets)} pose{'s' if len(sets) != 1 else ''} (centres within "
            f"{tolerance:.3g}, rotations within {_DUPLICATE_TOLERANCE:g}): a frame listed twice, or poses "
            "that were never estimated",
            tuple(labels[k] for k in members),
            tuple(posed[k] for k in members),
            {"groups": [[labels[k] for k in g] for g in sets]},
        )
    ]


def _outlier_intrinsics(cameras: Sequence[Camera]) -> list[Finding]:
    groups: dict[tuple[int, int], list[int]] = {}
    for index, camera in enumerate(cameras):
        groups.setdefault((int(camera.intrinsics.width), int(camera.intrinsics.height)), []).append(index)
    findings = []
    for (width, height), members in groups.items():
        if len(members) < _MIN_GROUP:
            continue
        table = {
            name: np.array([float(getattr(cameras[i].intrinsics, name)) for i in members])
            for name in ("fx", "fy", "cx", "cy")
        }
        focal = float(np.median(np.concatenate([table["fx"], table["fy"]])))
        reference = {"fx": focal, "fy": focal, "cx": float(width), "cy": float(height)}
        outliers: dict[int, dict[str, Any]] = {}
        evidence: dict[str, Any] = {"image_size": [width, height], "group_size": len(members), "parameters": {}}
        for name, values in table.items():
            median = float(np.median(values))
            mad = float(np.median(np.abs(values - median)))
            limit = max(_OUTLIER_MADS * 1.4826 * mad, _OUTLIER_FRACTION * reference[name])
            far = np.flatnonzero(np.abs(values - median) > limit)
            if len(far):
                evidence["parameters"][name] = {
                    "median": median,
                    "mad": mad,
                    "limit": limit,
                    "values": {_label(cameras[members[k]], members[k]): float(values[k]) for k in far},
                }
                for k in far:
                    outliers.setdefault(members[k], {})[name] = float(values[k])
        if not outliers:
            continue
        indices = tuple(sorted(outliers))
        which = ", ".join(
            f"{name} (median {_fmt(p['median'])}, MAD {_fmt(p['mad'])})" for name, p in evidence["parameters"].items()
        )
        findings.append(
            Finding(
                "outlier_intrinsics",
                f"{len(indices)} of the {len(members)} cameras of size {width}x{height} have intrinsics far from the "
                f"group's: {which}",
                _labels(cameras, indices),
                indices,
                evidence,
            )
        )
    return findings


def _file_convention(camera: Camera) -> str | None:
    if camera.source_format is None:
        return None
    from .formats import _api

    module = _api._MODULES.get(camera.source_format)
    stated = getattr(module, "PIXEL_CONVENTION", None)
    return stated if isinstance(stated, str) else PIXEL_CONVENTIONS.get(camera.source_format)


def _pixel_convention(cameras: Sequence[Camera]) -> list[Finding]:
    flagged: dict[str, list[int]] = {"corner_principal_point": [], "opencv_principal_point": []}
    for index, camera in enumerate(cameras):
        convention = _file_convention(camera)
        W, H, cx, cy = _size_and_principal_point(camera)
        if convention == "opencv" and cx == W / 2 and cy == H / 2:
            flagged["corner_principal_point"].append(index)
        elif convention == "corner" and cx + 0.5 == (W - 1) / 2 and cy + 0.5 == (H - 1) / 2:
            flagged["opencv_principal_point"].append(index)
    return [_half_pixel_finding(cameras, reading, indices) for reading, indices in flagged.items() if indices]


def _half_pixel_finding(cameras: Sequence[Camera], reading: str, indices: list[int]) -> Finding:
    """The pixel_convention finding of the cameras ``indices`` that ``reading`` fixes."""
    labels = _labels(cameras, indices)
    formats = sorted({str(cameras[i].source_format) for i in indices})
    if reading == "corner_principal_point":
        stated = "exactly (W/2, H/2), the image centre in the corner convention"
        fixed = "(W-1)/2, (H-1)/2"
    else:
        stated = "exactly ((W-1)/2, (H-1)/2), the image centre in OpenCV's convention"
        fixed = "W/2, H/2"
    return Finding(
        "pixel_convention",
        f"{len(indices)} camera{'s' if len(indices) != 1 else ''} of a {', '.join(formats)} file "
        f"({PIXEL_CONVENTIONS.get(formats[0], 'its')} pixel convention) "
        f"{'have' if len(indices) != 1 else 'has'} the principal point {stated}: half a pixel off; the "
        f"centre in the file's convention is {fixed}",
        labels,
        tuple(indices),
        {
            "principal_point_in_file": {
                labels[k]: [
                    float(cameras[i].intrinsics.cx) + (0.5 if _file_convention(cameras[i]) == "corner" else 0.0),
                    float(cameras[i].intrinsics.cy) + (0.5 if _file_convention(cameras[i]) == "corner" else 0.0),
                ]
                for k, i in enumerate(indices)
            },
            "image_size": {
                labels[k]: [int(cameras[i].intrinsics.width), int(cameras[i].intrinsics.height)]
                for k, i in enumerate(indices)
            },
        },
        (Reading(reading, READINGS[reading], labels),),
        reading,
        tuple(indices),
    )


def _image_size(cameras: Sequence[Camera]) -> list[Finding]:
    reasons: dict[str, list[tuple[int, dict[str, Any]]]] = {"outside": [], "swapped": [], "scaled": []}
    for index, camera in enumerate(cameras):
        W, H, cx, cy = _size_and_principal_point(camera)
        implied = (2 * (cx + 0.5), 2 * (cy + 0.5))  # the image whose centre (OpenCV) is (cx, cy)
        figures = {
            "image_size": [int(W), int(H)],
            "principal_point": [cx, cy],
            "size_centred_on_principal_point": [implied[0], implied[1]],
        }
        sx, sy = implied[0] / W, implied[1] / H
        if not (-0.5 <= cx <= W - 0.5 and -0.5 <= cy <= H - 0.5):
            reasons["outside"].append((index, figures))
        elif abs(W - H) > 0.2 * max(W, H) and abs(implied[0] / H - 1) < 0.1 and abs(implied[1] / W - 1) < 0.1:
            reasons["swapped"].append((index, figures))
        elif (
            abs(sx - 1) > 0.25
            and abs(sy - 1) > 0.25
            and abs(sx / sy - 1) < 0.1
            and abs(implied[0] - W) > 2
            and abs(implied[1] - H) > 2
        ):
            reasons["scaled"].append((index, {**figures, "scale": math.sqrt(sx * sy)}))
    return [_image_size_finding(cameras, reason, entries) for reason, entries in reasons.items() if entries]


_IMAGE_SIZE_REASONS = {
    "outside": "the principal point lies outside the image: the intrinsics belong to another image size or crop",
    "swapped": "the principal point is the centre of the image with width and height swapped (a rotated or "
    "portrait image?)",
    "scaled": "the principal point is the centre of an image scaled by the same factor in x and y: the "
    "intrinsics are for another resolution (rescale with camcal.scale_intrinsics)",
}


def _image_size_finding(cameras: Sequence[Camera], reason: str, entries: list[tuple[int, dict[str, Any]]]) -> Finding:
    """The image_size finding of the cameras (index, figures) in ``entries``, for ``reason``."""
    labels = _labels(cameras, (i for i, _ in entries))
    first = entries[0][1]
    detail = (
        f" (e.g. {labels[0]}: {first['image_size'][0]}x{first['image_size'][1]}, principal point "
        f"{_fmt(first['principal_point'][0])}, {_fmt(first['principal_point'][1])})"
    )
    return Finding(
        "image_size",
        f"{len(entries)} camera{'s' if len(entries) != 1 else ''}: {_IMAGE_SIZE_REASONS[reason]}{detail}",
        labels,
        tuple(i for i, _ in entries),
        {"reason": reason, "cameras": {labels[k]: figures for k, (_, figures) in enumerate(entries)}},
    )


def _points_array(points: Any) -> np.ndarray | None:
    if points is None:
        return None
    xyz = getattr(points, "xyz", points)
    array = real_array(xyz, "points", (None, 3), batched=False)
    if not len(array):
        raise CamcalError("points must hold at least one point; got shape (0, 3)")
    check_finite(np, array, "points")
    return array


def check_dataset(cameras: Sequence[Camera], points: Any = None) -> DatasetReport:
    """Check the cameras of a dataset for the silent convention errors.

    Findings, in :data:`FINDING_KINDS` order: cameras that look away from the scene, with
    the readings of the pose (:data:`READINGS`: inverted, OpenGL axes, both, a y flip) that
    would make them look at it and how many each fixes; rotations not orthonormal to 1e-6;
    duplicate poses; intrinsics far from their image-size group's median (robust: median and
    MAD); principal points half a pixel off in the file's own pixel convention; principal
    points that disagree with the image size (outside it; centred on the swapped or a scaled
    image). The geometry and the tests are stated in the module docstring.

    Args:
        cameras: the records, e.g. ``camcal.load_all(path)``; unposed records take part in
            the intrinsics checks only.
        points: the scene's points, shape (M, 3) in world coordinates (or
            :class:`~camcal.formats.colmap_points.SparsePoints`), or None to test the cameras
            against their common look-at point.

    Returns:
        a :class:`DatasetReport`; ``report.clean`` when nothing was found, and
        ``report.fixed_cameras()`` applies each finding's fixing reading.

    >>> import numpy as np
    >>> from camcal import Intrinsics, pose_from_extrinsics, extrinsics_from_pose
    >>> K = Intrinsics(fx=500.0, fy=500.0, cx=319.5, cy=239.5, width=640, height=480)
    >>> target = np.array([0.0, 1.0, 0.5])
    >>> def looking_at(centre):             # OpenCV camera at centre, looking at target
    ...     z = (target - centre) / np.linalg.norm(target - centre)
    ...     x = np.cross([0.0, 0.0, 1.0], z); x /= np.linalg.norm(x)
    ...     return extrinsics_from_pose(np.block([[np.column_stack([x, np.cross(z, x), z]), centre[:, None]],
    ...                                           [np.zeros((1, 3)), np.ones((1, 1))]]), convention="opencv")
    >>> rig = [Camera(K, None, *looking_at(target + [4 * np.cos(a), 4 * np.sin(a), 1.0 + a / 5]), f"c{k}")
    ...        for k, a in enumerate(np.linspace(0, 2 * np.pi, 8, endpoint=False))]
    >>> check_dataset(rig).clean
    True
    >>> T = pose_from_extrinsics(rig[3].rotation, rig[3].translation, convention="opencv")
    >>> rig[3] = Camera(K, None, T[:3, :3], T[:3, 3], "c3")      # camera-to-world read as world-to-camera
    >>> finding = check_dataset(rig).findings[0]
    >>> finding.kind, finding.cameras, finding.fix
    ('looks_away', ('c3',), 'inverted')
    """
    records = camera_records(cameras, "cameras must hold at least one camcal.Camera; got none")
    xyz = _points_array(points)
    posed = [i for i, c in enumerate(records) if c.has_pose]
    notes: list[str] = []
    findings: list[Finding] = []
    scene: dict[str, Any] = {"description": "none (no posed cameras)", "kind": "none"}
    if posed:
        away, scene = _looks_away(records, posed, xyz, notes)
        findings += away
        findings += _non_rigid(records, posed)
        findings += _duplicates(records, posed)
    else:
        notes.append("no camera has a pose: only the intrinsics were checked")
    findings += _outlier_intrinsics(records)
    findings += _pixel_convention(records)
    findings += _image_size(records)
    if any(_file_convention(c) is None for c in records):
        notes.append(
            "the pixel-convention test skips cameras whose file does not fix one convention "
            "(the camcal format, records built in code)"
        )
    return DatasetReport(tuple(findings), tuple(notes), len(records), len(posed), scene, tuple(records))


def check_pose_matrices(matrices: Any, names: Sequence[str] | None = None) -> list[Finding]:
    """Findings for pose matrices that are not rigid motions (what a file reader refuses).

    A :class:`~camcal.formats.Camera` holds only rotations, so a file whose pose matrices are
    mirrored or scaled cannot be read into records; this tests the matrices themselves: the
    rotation part A (the top-left 3 x 3) of each, in whatever convention the file uses.
    ``non_rigid_rotation`` findings: mirrored (det A < 0: a y flip applied to one side only,
    e.g. the world's but not the camera's; ``A · diag(1, -1, 1)`` or ``diag(1, -1, 1) · A``
    is a rotation again) and scaled or sheared (max |A Aᵀ - I| > 1e-6, with the singular values
    of A as evidence).

    Args:
        matrices: shape (N, 4, 4) or (N, 3, 3) (or (N, 3, 4)), finite.
        names: a label per matrix (default ``#<index>``).

    Returns:
        the findings (empty when every rotation part is a rotation to 1e-6).

    >>> flipped = np.diag([1.0, -1.0, 1.0, 1.0])[None]           # a y flip: det = -1
    >>> [f.summary.split(":")[0] for f in check_pose_matrices(np.concatenate([np.eye(4)[None], flipped]))]
    ['1 pose matrix is mirrored (det = -1)']
    """
    A = real_array(matrices, "matrices", [(None, 4, 4), (None, 3, 4), (None, 3, 3)], batched=False, finite=True)
    A = A[:, :3, :3]
    if names is not None and (isinstance(names, str) or not isinstance(names, Sequence | np.ndarray)):
        raise CamcalError(f"names must be a sequence of labels, one per matrix; got {excerpt(names)}")
    labels = [str(name) for name in names] if names is not None else [f"#{k}" for k in range(len(A))]
    if len(labels) != len(A):
        raise CamcalError(f"names must give one label per matrix ({len(A)}); got {len(labels)}")
    det = np.linalg.det(A)
    singular = np.linalg.svd(A, compute_uv=False)
    error = np.abs(A @ np.swapaxes(A, 1, 2) - np.eye(3)).max(axis=(1, 2))
    findings = []
    mirrored = np.flatnonzero(det < 0)
    if len(mirrored):
        findings.append(
            _pose_matrix_finding(
                labels,
                mirrored,
                f"mirrored (det = {_fmt(float(np.median(det[mirrored])))}): a y flip (or another single-axis flip) "
                "applied to the world or to the camera axes but not to both; flip the same axis on the other side "
                "(A · diag(1, -1, 1) for the camera, diag(1, -1, 1) · A for the world) to get a rotation",
                {"det": {labels[k]: float(det[k]) for k in mirrored}},
                y_flip="a y flip applied to one side only (world or camera axes)",
            )
        )
    scaled = np.flatnonzero((det >= 0) & (error > _RIGID_TOLERANCE))
    if len(scaled):
        findings.append(
            _pose_matrix_finding(
                labels,
                scaled,
                f"not a rotation (max |A Aᵀ - I| = {float(error[scaled].max()):.3g}; singular values "
                f"{', '.join(_fmt(v) for v in singular[scaled[0]])} for the first): scaled or sheared; divide out "
                "the scale or take the nearest rotation (SVD)",
                {
                    "singular_values": {labels[k]: [float(v) for v in singular[k]] for k in scaled},
                    "max_abs_AAt_minus_I": {labels[k]: float(error[k]) for k in scaled},
                },
            )
        )
    return findings


def _pose_matrix_finding(
    labels: list[str], indices: np.ndarray, what: str, evidence: dict[str, Any], *, y_flip: str | None = None
) -> Finding:
    """The non_rigid_rotation finding "<n> pose matrices are <what>" of the matrices ``indices``;
    ``y_flip``: what the y_flip reading that explains them means, or None (no reading does)."""
    shown = tuple(labels[k] for k in indices)
    summary = f"{len(indices)} pose matri{'ces are' if len(indices) != 1 else 'x is'} {what}"
    readings = () if y_flip is None else (Reading("y_flip", y_flip, shown),)
    return Finding("non_rigid_rotation", summary, shown, tuple(int(k) for k in indices), evidence, readings)
