"""Kalibr ``camchain.yaml``: the multi-camera calibration ``kalibr_calibrate_cameras`` writes.

Layout (Kalibr wiki "YAML formats"; ``kalibr_common/ConfigReader.py``,
``CameraParameters`` and ``CameraChainParameters``)::

    cam0:
      camera_model: pinhole
      intrinsics: [fu, fv, pu, pv]
      distortion_model: radtan          # or equidistant, none
      distortion_coeffs: [k1, k2, r1, r2]
      resolution: [width, height]
      rostopic: /cam0/image_raw
    cam1:
      T_cn_cnm1:                        # 4 x 4: x_cam1 = T_cn_cnm1 · x_cam0
      - [r11, r12, r13, t1]
      ...

Each ``camN`` after the first may carry ``T_cn_cnm1``, the rigid transform from camera n-1's
frame to camera n's. camcal chains them into extrinsics relative to cam0 (cam0's frame is the
world): ``T_cn_c0 = T_cn_cnm1 · T_cn-1_c0``, and cam0 gets R = I, t = 0. Without a chain
(a one-camera file, or a camera without ``T_cn_cnm1``) the records have no pose.
``T_cam_imu`` (the IMU-camera calibration) is read, checked and not kept.

Models: ``camera_model: pinhole`` only (Kalibr's omni, ds, eucm are refused by name).
``radtan`` is OpenCV's plumb_bob with k3 = 0 ([k1, k2, r1, r2] = [k1, k2, p1, p2]);
``equidistant`` is OpenCV's cv::fisheye model ([k1, k2, k3, k4]); ``none`` is no distortion.
Pixel convention: OpenCV's (Kalibr detects target corners with OpenCV and projects with
u = fu x + pu, pixel centres at integers).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import check_rotation
from ..intrinsics import Intrinsics
from . import _strict as strict
from ._io import Source, check_document
from ._record import Camera, Distortion
from .ros import _yaml_float, load_yaml

NAME = "kalibr"
SUFFIXES = (".yaml", ".yml")
_CAMERA_KEY = re.compile(r"cam(0|[1-9][0-9]*)")
_DISTORTIONS = {"radtan": ("plumb_bob", 4), "equidistant": ("equidistant", 4), "none": (None, 0)}


def sniff(path: Path, text: str) -> bool:
    """True for YAML with a top-level ``cam0:`` holding Kalibr's ``camera_model`` / ``intrinsics``."""
    if not re.search(r"^cam0\s*:", text, re.MULTILINE):
        return False
    return "camera_model" in text and "intrinsics" in text


def _transform(value: Any, source: Source, where: str) -> np.ndarray:
    if not isinstance(value, list) or len(value) != 4:
        source.fail(where, "expected a 4 x 4 matrix (a list of 4 rows)")
    T = np.array([strict.numbers(source, row, f"{where}[{i}]", 4) for i, row in enumerate(value)])
    if not np.array_equal(T[3], [0.0, 0.0, 0.0, 1.0]):
        source.fail(where, f"the last row of a rigid transform must be [0, 0, 0, 1]; got {T[3].tolist()}")
    source.guard(where, lambda: check_rotation(np, np.asarray(T[:3, :3], dtype=np.float64), "its rotation"))
    return T


def _camera(key: str, node: Any, source: Source) -> tuple[Intrinsics, Distortion | None, str | None]:
    def where(name: str) -> str:
        return f"key '{key}.{name}'"

    if not isinstance(node, dict):
        source.fail(f"key {key!r}", "expected a mapping of camera parameters")
    for name in ("camera_model", "intrinsics", "resolution"):
        if name not in node:
            source.fail(where(name), "missing")
    model = node["camera_model"]
    if model != "pinhole":
        source.fail(where("camera_model"), f"camcal reads Kalibr's 'pinhole' camera model; got {model!r}")
    fu, fv, pu, pv = strict.numbers(source, node["intrinsics"], where("intrinsics"), 4)
    resolution = node["resolution"]
    if not isinstance(resolution, list) or len(resolution) != 2:
        source.fail(where("resolution"), f"expected [width, height], got {resolution!r}")
    width = strict.pixels(source, resolution[0], where("resolution") + "[0]")
    height = strict.pixels(source, resolution[1], where("resolution") + "[1]")
    intrinsics = source.guard(
        where("intrinsics"), lambda: Intrinsics(fx=fu, fy=fv, cx=pu, cy=pv, width=width, height=height)
    )
    kind = node.get("distortion_model", "none")
    if kind not in _DISTORTIONS:
        listed = ", ".join(repr(k) for k in _DISTORTIONS)
        source.fail(where("distortion_model"), f"must be one of {listed}; got {kind!r}")
    target, count = _DISTORTIONS[kind]
    coefficients = strict.numbers(source, node.get("distortion_coeffs", []), where("distortion_coeffs"), count)
    distortion = None
    if target is not None:
        distortion = source.guard(where("distortion_coeffs"), lambda: Distortion(target, tuple(coefficients)))
    topic = node.get("rostopic")
    return intrinsics, distortion, None if topic is None else str(topic)


def read(text: str, source: Source, image_size: tuple[int, int] | None = None) -> list[Camera]:
    """One record per ``camN`` (named ``camN``), in chain order, posed relative to cam0."""
    document = check_document(load_yaml(text, source), dict, "a YAML mapping of cameras (cam0, cam1, …)", source)
    keys = [k for k in document if isinstance(k, str) and _CAMERA_KEY.fullmatch(k)]
    numbers = sorted(int(k[3:]) for k in keys)
    if not numbers:
        source.fail(None, "no camera: a camchain.yaml has keys cam0, cam1, ...")
    if numbers != list(range(len(numbers))):
        missing = next(i for i in range(len(numbers) + 1) if i not in numbers)
        source.fail(f"key 'cam{missing}'", f"missing: the chain is cam0 .. cam{len(numbers) - 1} without gaps")
    chained = len(numbers) > 1 and all(
        isinstance(document[f"cam{n}"], dict) and "T_cn_cnm1" in document[f"cam{n}"] for n in numbers[1:]
    )
    cameras = []
    T_c0 = np.eye(4)
    for n in numbers:
        key = f"cam{n}"
        intrinsics, distortion, _ = _camera(key, document[key], source)
        node = document[key]
        if n > 0 and "T_cn_cnm1" in node:
            T = _transform(node["T_cn_cnm1"], source, f"key '{key}.T_cn_cnm1'")
            T_c0 = T @ T_c0
        if "T_cam_imu" in node:
            _transform(node["T_cam_imu"], source, f"key '{key}.T_cam_imu'")
        pose = (T_c0[:3, :3], T_c0[:3, 3]) if chained else (None, None)
        cameras.append(
            source.guard(f"key {key!r}", partial(Camera, intrinsics, distortion, pose[0], pose[1], key, NAME))
        )
    return cameras


def _flow(values: Sequence[float]) -> str:
    return "[" + ", ".join(_yaml_float(v) for v in values) + "]"


def dumps(cameras: Sequence[Camera], path: Path | None) -> str:
    """A camchain.yaml; records with poses get ``T_cn_cnm1`` from each camera's predecessor."""
    source = Source(path if path is not None else "the output")
    posed = [c.has_pose for c in cameras]
    if len(cameras) > 1 and not all(posed) and any(posed):
        source.fail(None, "a camchain.yaml chains every camera to the one before: give every camera a pose, or none")
    lines = []
    previous = None
    for index, camera in enumerate(cameras):
        K = camera.intrinsics
        if K.skew != 0:
            source.fail(None, f"Kalibr's pinhole model has no skew; camera {index} has skew = {float(K.skew)!r}")
        d = camera.distortion
        if d is None:
            kind, coefficients = "none", []
        elif d.model in ("plumb_bob", "rational_polynomial") and not any(d.coefficients[4:]):
            kind, coefficients = "radtan", list(d.coefficients[:4])
        elif d.model == "equidistant":
            kind, coefficients = "equidistant", list(d.coefficients)
        else:
            source.fail(
                None,
                f"Kalibr holds radtan (k1 k2 p1 p2, k3 = 0) and equidistant distortion; camera "
                f"{index} has {d.model} {d.named()}",
            )
        lines.append(f"cam{index}:\n")
        if camera.has_pose and index > 0:
            assert previous is not None
            assert camera.rotation is not None
            assert camera.translation is not None
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = camera.rotation, camera.translation
            relative = T @ np.linalg.inv(previous)
            relative[3] = [0.0, 0.0, 0.0, 1.0]
            lines.append("  T_cn_cnm1:\n" + "".join(f"  - {_flow(row)}\n" for row in relative))
        if camera.has_pose:
            previous = np.eye(4)
            previous[:3, :3], previous[:3, 3] = camera.rotation, camera.translation
        lines.append("  cam_overlaps: []\n  camera_model: pinhole\n")
        lines.append(f"  distortion_coeffs: {_flow(coefficients)}\n  distortion_model: {kind}\n")
        lines.append(f"  intrinsics: {_flow([float(K.fx), float(K.fy), float(K.cx), float(K.cy)])}\n")
        lines.append(f"  resolution: [{int(K.width)}, {int(K.height)}]\n")
        lines.append(f"  rostopic: /cam{index}/image_raw\n")
    return "".join(lines)
