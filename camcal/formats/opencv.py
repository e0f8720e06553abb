"""OpenCV ``cv::FileStorage`` calibration files (YAML, XML or JSON), read and written with cv2.

Read: what OpenCV's calibration samples write (``out_camera_data.yml`` of
camera_calibration.cpp, calibration.cpp's output): ``image_width``, ``image_height``,
``camera_matrix`` and ``distortion_coefficients`` as ``!!opencv-matrix`` nodes, plus the
spellings other programs use (``cameraMatrix``/``K``, ``dist_coeffs``/``distCoeffs``/``D``,
``image_size``/``imageSize`` as ``[w, h]``), ``fisheye_model: 1`` or ``distortion_model`` for
the cv::fisheye model, optional ``camera_name`` and optional extrinsics ``R`` (3x3) and ``T``
(3x1), as stereo_calib.cpp writes them (world → camera).

Pixel convention: OpenCV's own ((0, 0) is the centre of the top-left pixel); values are
stored unchanged. Doubles are written with 17 significant digits, so a round trip is exact.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..intrinsics import Intrinsics
from ..errors import CamcalError
from ._io import Source
from ._record import Camera, Distortion

NAME = "opencv"
SUFFIXES = (".yml", ".yaml", ".xml", ".json")

CAMERA_MATRIX_KEYS = ("camera_matrix", "cameraMatrix", "Camera_Matrix", "K")
DISTORTION_KEYS = ("distortion_coefficients", "dist_coeffs", "distCoeffs", "Distortion_Coefficients",
                   "distortion_coeffs", "D")
_LENGTH_TO_MODEL = {4: "plumb_bob", 5: "plumb_bob", 8: "rational_polynomial", 12: "thin_prism", 14: "tilted"}
_MAX_ELEMENTS = 64


def sniff(path: Path, text: str) -> bool:
    """True for text that cv2.FileStorage wrote or that uses its matrix nodes."""
    head = text.lstrip()[:200]
    if head.startswith("%YAML") or "!!opencv-matrix" in text:
        return True
    if head.startswith("<?xml") or head.startswith("<opencv_storage>"):
        return "<opencv_storage>" in text
    return '"opencv-matrix"' in text


def _open(text: str, source: Source) -> Any:
    import cv2

    try:
        storage = cv2.FileStorage(text, cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY)
    except (cv2.error, SystemError) as error:
        cause = error.__cause__ if isinstance(error, SystemError) and error.__cause__ else error
        message = str(cause).strip().splitlines()[-1] if str(cause).strip() else type(cause).__name__
        source.fail(None, f"not a valid OpenCV FileStorage file: {message}")
    if not storage.isOpened():
        source.fail(None, "not a valid OpenCV FileStorage file")
    return storage


def _find(storage: Any, keys: Sequence[str]) -> tuple[str, Any] | None:
    for key in keys:
        node = storage.getNode(key)
        if not node.empty() and not node.isNone():
            return key, node
    return None


def _sequence(node: Any, source: Source, where: str) -> list[float]:
    if not node.isSeq():
        if node.isReal() or node.isInt():
            return [node.real()]
        source.fail(where, "expected a sequence of numbers")
    if node.size() > _MAX_ELEMENTS:
        source.fail(where, f"expected at most {_MAX_ELEMENTS} numbers, got {node.size()}")
    values = []
    for i in range(node.size()):
        item = node.at(i)
        if not (item.isReal() or item.isInt()):
            source.fail(f"{where}[{i}]", "expected a number")
        values.append(source.number(item.real(), f"{where}[{i}]"))
    return values


def _matrix(node: Any, source: Source, key: str) -> np.ndarray:
    """An !!opencv-matrix node, a {rows, cols, data} map or a plain sequence, as a 2-D array."""
    where = f"key {key!r}"
    if node.isMap():
        for part in ("rows", "cols", "data"):
            if node.getNode(part).empty():
                source.fail(where, f"matrix node has no {part!r}")
        rows = source.pixels(_sequence(node.getNode("rows"), source, f"key '{key}.rows'")[0], f"key '{key}.rows'")
        cols = source.pixels(_sequence(node.getNode("cols"), source, f"key '{key}.cols'")[0], f"key '{key}.cols'")
        dt = node.getNode("dt")
        if not dt.empty() and dt.isString() and dt.string() not in ("d", "f", "i", "u", "s", "w", "c"):
            source.fail(f"key '{key}.dt'", f"expected a single-channel matrix, got dt {dt.string()!r}")
        data = _sequence(node.getNode("data"), source, f"key '{key}.data'")
        if rows * cols != len(data):
            source.fail(f"key '{key}.data'", f"expected rows x cols = {rows} x {cols} = {rows * cols} numbers, "
                        f"got {len(data)}")
        return np.array(data, dtype=np.float64).reshape(rows, cols)
    data = _sequence(node, source, where)
    return np.array(data, dtype=np.float64)[None, :]


def _integer(storage: Any, key: str, source: Source) -> int | None:
    node = storage.getNode(key)
    if node.empty() or node.isNone():
        return None
    if not (node.isInt() or node.isReal()):
        source.fail(f"key {key!r}", "expected a whole number of pixels")
    return source.pixels(node.real(), f"key {key!r}")


def _image_size(storage: Any, source: Source, image_size: tuple[int, int] | None) -> tuple[int, int]:
    width, height = _integer(storage, "image_width", source), _integer(storage, "image_height", source)
    if (width is None) != (height is None):
        source.fail(f"key {'image_height' if width is not None else 'image_width'!r}", "missing")
    if width is not None and height is not None:
        return width, height
    found = _find(storage, ("image_size", "imageSize"))
    if found is not None:
        key, node = found
        values = _sequence(node, source, f"key {key!r}")
        if len(values) != 2:
            source.fail(f"key {key!r}", f"expected [width, height], got {len(values)} numbers")
        return source.pixels(values[0], f"key {key!r}[0]"), source.pixels(values[1], f"key {key!r}[1]")
    if image_size is not None:
        return image_size
    source.fail("key 'image_width'", "missing (and no image_size / imageSize); pass image_size=(width, height)")


def _distortion(storage: Any, source: Source) -> Distortion | None:
    found = _find(storage, DISTORTION_KEYS)
    if found is None:
        return None
    key, node = found
    matrix = _matrix(node, source, key)
    if 1 not in matrix.shape:
        source.fail(f"key {key!r}", f"expected a 1 x N or N x 1 vector, got {matrix.shape[0]} x {matrix.shape[1]}")
    values = matrix.ravel().tolist()
    model_node = storage.getNode("distortion_model")
    fisheye_node = storage.getNode("fisheye_model")
    if not model_node.empty() and model_node.isString():
        model = model_node.string()
    elif not fisheye_node.empty() and (fisheye_node.isInt() or fisheye_node.isReal()) and fisheye_node.real() != 0:
        model = "equidistant"
    else:
        if len(values) not in _LENGTH_TO_MODEL:
            source.fail(f"key {key!r}", f"expected 4, 5, 8, 12 or 14 coefficients, got {len(values)}")
        model = _LENGTH_TO_MODEL[len(values)]
    if model == "equidistant" and len(values) != 4:
        source.fail(f"key {key!r}", f"the fisheye (equidistant) model has 4 coefficients, got {len(values)}")
    return source.guard(f"key {key!r}", lambda: Distortion(model, tuple(values)))


def _pose(storage: Any, source: Source) -> tuple[np.ndarray | None, np.ndarray | None]:
    r_node, t_node = storage.getNode("R"), storage.getNode("T")
    if r_node.empty() and t_node.empty():
        return None, None
    if r_node.empty() or t_node.empty():
        source.fail(f"key {'R' if r_node.empty() else 'T'!r}", "missing (R and T come together)")
    R = _matrix(r_node, source, "R")
    T = _matrix(t_node, source, "T")
    if R.shape != (3, 3):
        source.fail("key 'R'", f"expected a 3 x 3 matrix, got {R.shape[0]} x {R.shape[1]}")
    if T.size != 3:
        source.fail("key 'T'", f"expected 3 numbers, got {T.size}")
    return R, T.ravel()


def _name(storage: Any) -> str | None:
    """``camera_name`` as text (cv::FileStorage writes a name like "0" as a bare number)."""
    node = storage.getNode("camera_name")
    if node.empty() or node.isNone():
        return None
    if node.isString():
        return node.string()
    if node.isInt():
        return str(int(node.real()))
    if node.isReal():
        return repr(node.real())
    return None


def read(text: str, source: Source, image_size: tuple[int, int] | None = None) -> list[Camera]:
    """The one camera of an OpenCV FileStorage calibration file."""
    import cv2

    storage = _open(text, source)
    try:
        if not storage.root().isMap():
            source.fail(None, "expected a FileStorage mapping of keys at the top level")
        return _read(storage, source, image_size)
    except cv2.error as error:  # any node access cv2 itself rejects
        source.fail(None, f"not a valid OpenCV FileStorage file: {str(error).strip().splitlines()[-1]}")
    finally:
        storage.release()


def _read(storage: Any, source: Source, image_size: tuple[int, int] | None) -> list[Camera]:
    found = _find(storage, CAMERA_MATRIX_KEYS)
    if found is None:
        keys = ", ".join(repr(k) for k in CAMERA_MATRIX_KEYS)
        source.fail(None, f"no camera matrix: none of the keys {keys} is present")
    key, node = found
    K = _matrix(node, source, key)
    if K.shape != (3, 3):
        source.fail(f"key {key!r}", f"expected a 3 x 3 matrix, got {K.shape[0]} x {K.shape[1]}")
    width, height = _image_size(storage, source, image_size)
    intrinsics = source.guard(f"key {key!r}", lambda: Intrinsics.from_matrix(K, width, height))
    distortion = _distortion(storage, source)
    rotation, translation = _pose(storage, source)
    name = _name(storage)
    return [source.guard(None, lambda: Camera(intrinsics, distortion, rotation, translation, name, NAME))]


def dumps(cameras: Sequence[Camera], path: Path | None) -> str:
    """An OpenCV FileStorage document (XML or JSON for those suffixes of ``path``, else YAML)."""
    import cv2

    source = Source(path if path is not None else "<output>")
    if len(cameras) != 1:
        source.fail(None, f"an OpenCV calibration file holds one camera; got {len(cameras)}")
    camera = cameras[0]
    if camera.distortion is not None and camera.distortion.model in ("fov", "thin_prism_fisheye"):
        source.fail(None, f"OpenCV has no {camera.distortion.model!r} distortion model")
    suffix = path.suffix.lower() if path is not None else ".yml"
    kind = {".xml": cv2.FILE_STORAGE_FORMAT_XML, ".json": cv2.FILE_STORAGE_FORMAT_JSON}.get(
        suffix, cv2.FILE_STORAGE_FORMAT_YAML)
    storage = cv2.FileStorage("", cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_MEMORY | kind)
    K = camera.intrinsics
    storage.write("image_width", int(K.width))
    storage.write("image_height", int(K.height))
    if camera.name is not None:
        storage.write("camera_name", camera.name)
    storage.write("camera_matrix", np.asarray(K.matrix(), dtype=np.float64))
    if camera.distortion is not None:
        storage.write("distortion_coefficients", np.array([camera.distortion.coefficients], dtype=np.float64))
        if camera.distortion.model == "equidistant":
            storage.write("fisheye_model", 1)
    if camera.has_pose:
        storage.write("R", np.array(camera.rotation))
        storage.write("T", np.array(camera.translation)[:, None])
    text = storage.releaseAndGetString()
    if camera.name is not None:
        # cv::FileStorage does not escape every string (quotes, for one): check it reads back.
        try:
            stored = _name(_open(text, source))
        except CamcalError:
            stored = None  # the name broke the file's syntax
        if stored != camera.name:
            source.fail(None, f"OpenCV FileStorage cannot store the camera name {camera.name!r}; rename the camera")
    return text
