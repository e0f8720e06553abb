"""NeRF ``transforms.json``: the original NeRF synthetic scenes, instant-ngp and nerfstudio.

Intrinsics sit at the top level and may be overridden per frame (nerfstudio): ``w``, ``h``,
``fl_x``, ``fl_y``, ``cx``, ``cy``, or ``camera_angle_x`` / ``camera_angle_y`` (full field
of view in radians, used when ``fl_x`` / ``fl_y`` are absent: fl = size / (2 tan(angle / 2));
a missing ``fl_y`` means square pixels), distortion ``k1 k2 k3 k4 p1 p2`` with
``camera_model`` ``"OPENCV"`` (radial-tangential, k4 must be 0) or ``"OPENCV_FISHEYE"`` /
``is_fisheye: true`` (equidistant k1..k4). Each frame has ``file_path`` and
``transform_matrix``: camera-to-world in the OpenGL camera convention (x right, y up,
looking down -z).

Pixel convention: corner. nerfstudio casts the ray of pixel (i, j) through (i + 0.5, j + 0.5)
and instant-ngp through (i + 0.5) / w; both copy cx, cy from COLMAP unchanged, and a missing
cx, cy means w / 2, h / 2 (the image centre in the corner convention). camcal subtracts 0.5
on reading and adds it on writing. The original NeRF files have only ``camera_angle_x`` and no
size: pass ``image_size``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..intrinsics import Intrinsics
from ..poses import pose_from_extrinsics
from ._io import Source, excerpt, json_object, load_json_object
from ._record import Camera, Distortion

NAME = "nerf"
SUFFIXES = (".json",)
_INTRINSIC_KEYS = (
    "w",
    "h",
    "fl_x",
    "fl_y",
    "cx",
    "cy",
    "camera_angle_x",
    "camera_angle_y",
    "k1",
    "k2",
    "k3",
    "k4",
    "p1",
    "p2",
    "camera_model",
    "is_fisheye",
)
_OFFSET = 0.5


def sniff(path: Path, text: str) -> bool:
    """True for a JSON object with NeRF keys (frames, fl_x or camera_angle_x), or any
    ``transforms*.json`` that starts like an object (so its parse error is reported as NeRF's)."""
    document = json_object(text)
    if document is None:
        return path.name.startswith("transforms") and text.lstrip().startswith("{")
    return any(k in document for k in ("frames", "fl_x", "camera_angle_x"))


def _angle_focal(size: float, angle: float, source: Source, where: str) -> float:
    if not 0 < angle < math.pi:
        source.fail(where, f"expected a field of view in radians in (0, pi), got {angle!r}")
    return size / (2 * math.tan(angle / 2))


def _intrinsics(
    values: dict[str, Any], source: Source, where: str, image_size: tuple[int, int] | None
) -> tuple[Intrinsics, Distortion | None]:
    def key(name: str) -> str:
        return f"{where}key {name!r}"

    if "w" in values and "h" in values:
        width, height = source.pixels(values["w"], key("w")), source.pixels(values["h"], key("h"))
    elif image_size is not None:
        width, height = image_size
    else:
        source.fail(key("w" if "w" not in values else "h"), "missing", remedy=("image_size", "(width, height)"))

    def focal(axis: str, size: float) -> float | None:
        """fl_<axis>, else from camera_angle_<axis>, else None."""
        if f"fl_{axis}" in values:
            return source.number(values[f"fl_{axis}"], key(f"fl_{axis}"))
        angle = f"camera_angle_{axis}"
        if angle in values:
            return _angle_focal(size, source.number(values[angle], key(angle)), source, key(angle))
        return None

    fx = focal("x", width)
    if fx is None:
        source.fail(key("fl_x"), "missing (and no camera_angle_x)")
    fy = focal("y", height)
    if fy is None:
        fy = fx
    cx = source.number(values["cx"], key("cx")) if "cx" in values else width / 2
    cy = source.number(values["cy"], key("cy")) if "cy" in values else height / 2
    intrinsics = source.guard(
        where.rstrip(": ") or None,
        lambda: Intrinsics(fx=fx, fy=fy, cx=cx - _OFFSET, cy=cy - _OFFSET, width=width, height=height),
    )
    coefficients = {k: source.number(values[k], key(k)) for k in ("k1", "k2", "k3", "k4", "p1", "p2") if k in values}
    model = values.get("camera_model")
    fisheye = model == "OPENCV_FISHEYE" or values.get("is_fisheye") is True
    if model is not None and model not in ("OPENCV", "OPENCV_FISHEYE", "PINHOLE", "SIMPLE_PINHOLE"):
        source.fail(
            key("camera_model"),
            f"unsupported camera model {excerpt(model)}; camcal reads OPENCV, "
            "OPENCV_FISHEYE, PINHOLE and SIMPLE_PINHOLE",
        )
    if not coefficients and not fisheye:
        return intrinsics, None
    c = {k: coefficients.get(k, 0.0) for k in ("k1", "k2", "k3", "k4", "p1", "p2")}
    if fisheye:
        if c["p1"] or c["p2"]:
            source.fail(key("p1"), "a fisheye camera has no tangential distortion")
        fisheye_values = (c["k1"], c["k2"], c["k3"], c["k4"])
        return intrinsics, source.guard(where.rstrip(": ") or None, Distortion, "equidistant", fisheye_values)
    if c["k4"]:
        source.fail(key("k4"), "a radial term in r^8 has no OpenCV equivalent; camcal reads k4 = 0 only")
    radial_tangential = (c["k1"], c["k2"], c["p1"], c["p2"], c["k3"])
    return intrinsics, source.guard(where.rstrip(": ") or None, Distortion, "plumb_bob", radial_tangential)


def read(text: str, source: Source, image_size: tuple[int, int] | None = None) -> list[Camera]:
    """One record per frame (named by ``file_path``, posed), or one unposed record without frames."""
    document = load_json_object(text, source)
    shared = {k: document[k] for k in _INTRINSIC_KEYS if k in document}
    frames = document.get("frames", [])
    if not isinstance(frames, list):
        source.fail("key 'frames'", "expected a list of frames")
    if not frames:
        intrinsics, distortion = _intrinsics(shared, source, "", image_size)
        return [Camera(intrinsics, distortion, source_format=NAME)]
    cameras = []
    for index, frame in enumerate(frames):
        where = f"frames[{index}]"
        if not isinstance(frame, dict):
            source.fail(where, "expected a JSON object")
        merged = {**shared, **{k: frame[k] for k in _INTRINSIC_KEYS if k in frame}}
        intrinsics, distortion = _intrinsics(merged, source, f"{where}: ", image_size)
        if "transform_matrix" not in frame:
            source.fail(f"{where}: key 'transform_matrix'", "missing")
        matrix = frame["transform_matrix"]
        if not isinstance(matrix, list) or len(matrix) != 4:
            source.fail(f"{where}: key 'transform_matrix'", "expected a 4 x 4 matrix (a list of 4 rows)")
        rows = [source.numbers(row, f"{where}: key 'transform_matrix'[{i}]", 4) for i, row in enumerate(matrix)]
        R, t = source.pose(rows, f"{where}: key 'transform_matrix'")
        name = frame.get("file_path")
        if name is not None and not isinstance(name, str):
            source.fail(f"{where}: key 'file_path'", f"expected text, got {excerpt(name)}")
        cameras.append(source.guard(where, Camera, intrinsics, distortion, R, t, name, NAME))
    return cameras


def _intrinsic_values(camera: Camera, source: Source) -> dict[str, Any]:
    K = camera.intrinsics
    if K.skew != 0:
        source.fail(None, f"transforms.json has no skew; got skew = {K.skew!r}")
    width, height = int(K.width), int(K.height)
    fx, fy = float(K.fx), float(K.fy)
    values: dict[str, Any] = {
        "w": width,
        "h": height,
        "fl_x": fx,
        "fl_y": fy,
        "cx": float(K.cx) + _OFFSET,
        "cy": float(K.cy) + _OFFSET,
        "camera_angle_x": 2 * math.atan(width / (2 * fx)),
        "camera_angle_y": 2 * math.atan(height / (2 * fy)),
    }
    d = camera.distortion
    if d is None:
        values["camera_model"] = "OPENCV"
    elif d.model == "plumb_bob":
        k1, k2, p1, p2, k3 = d.coefficients
        values.update(camera_model="OPENCV", k1=k1, k2=k2, k3=k3, p1=p1, p2=p2)
    elif d.model == "equidistant":
        k1, k2, k3, k4 = d.coefficients
        values.update(camera_model="OPENCV_FISHEYE", k1=k1, k2=k2, k3=k3, k4=k4)
    elif d.model == "rational_polynomial" and not any(d.coefficients[5:]):
        k1, k2, p1, p2, k3 = d.coefficients[:5]
        values.update(camera_model="OPENCV", k1=k1, k2=k2, k3=k3, p1=p1, p2=p2)
    else:
        source.fail(
            None,
            f"transforms.json cannot hold {d.model!r} distortion (only OPENCV k1 k2 k3 p1 p2 "
            "and OPENCV_FISHEYE k1..k4)",
        )
    return values


def dumps(cameras: Sequence[Camera], path: Path | None) -> str:
    """A nerfstudio-style transforms.json; shared intrinsics at the top when all records agree."""
    source = Source(path if path is not None else "the output")
    if not cameras:
        source.fail(None, "no cameras to write")
    per_camera = [_intrinsic_values(c, source) for c in cameras]
    posed = [c.has_pose for c in cameras]
    if len(cameras) == 1 and not posed[0]:
        return json.dumps({**per_camera[0], "frames": []}, indent=2, allow_nan=False) + "\n"
    if not all(posed):
        index = posed.index(False)
        source.fail(
            None,
            f"every frame of a transforms.json needs a pose; camera {index} ({excerpt(cameras[index].name)}) has none",
        )
    shared = all(v == per_camera[0] for v in per_camera)
    document: dict[str, Any] = dict(per_camera[0]) if shared else {}
    frames = []
    for index, (camera, values) in enumerate(zip(cameras, per_camera, strict=True)):
        assert camera.rotation is not None  # every camera is posed (above)
        assert camera.translation is not None  # given with the rotation (Camera.__post_init__)
        T = pose_from_extrinsics(camera.rotation, camera.translation, convention="opengl")
        name = camera.name if camera.name is not None else f"images/frame_{index + 1:05d}.png"
        frame: dict[str, Any] = {"file_path": name}
        if not shared:
            frame.update(values)
        frame["transform_matrix"] = np.asarray(T).tolist()
        frames.append(frame)
    document["frames"] = frames
    return json.dumps(document, indent=2, allow_nan=False) + "\n"
