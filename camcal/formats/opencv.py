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

import re
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import CamcalError
from ..intrinsics import Intrinsics
from ._io import Source, excerpt, only_camera, read_text
from ._record import Camera, Distortion, UnreadDataWarning

NAME = "opencv"
SUFFIXES = (".yml", ".yaml", ".xml", ".json")

CAMERA_MATRIX_KEYS = (
    "camera_matrix",
    "cameraMatrix",
    "Camera_Matrix",
    "K",
    "intrinsic_matrix",
    "intrinsics",
    "intrinsic",
    "mtx",
)
"""Keys read as the camera matrix (compared ignoring case and ``_``: ``CameraMatrix`` too)."""
DISTORTION_KEYS = (
    "distortion_coefficients",
    "Distortion_Coefficients",
    "dist_coeffs",
    "distCoeffs",
    "dist_coeff",
    "dist_coefs",
    "dist_coef",
    "distortion_coeffs",
    "distortion",
    "dist",
    "D",
)
"""Examples of the keys read as the distortion vector: ``d``, ``dist`` or ``distortion``,
optionally followed by ``coef…``, ``param(eter)s`` or ``vec(tor)``, ignoring case and ``_``
(:data:`_DISTORTION_KEY`). Two such keys in one file are an error unless they agree."""
_DISTORTION_KEY = re.compile(r"(?:d|dist|distortion)(?:co[a-z]*|params?|parameters|vec|vector)?")
_CAMERA_MATRIX_NAMES = frozenset(k.lower().replace("_", "") for k in CAMERA_MATRIX_KEYS)
_WIDTH_NAMES, _HEIGHT_NAMES, _SIZE_NAMES = (
    frozenset({"imagewidth"}),
    frozenset({"imageheight"}),
    frozenset({"imagesize", "imgsize"}),
)
_OTHER_NAMES = frozenset({"cameraname", "distortionmodel", "fisheyemodel", "r", "t"})
_KNOWN_UNUSED = frozenset(
    k.replace("_", "")
    for k in (
        # camera_calibration.cpp (tutorial), calibration.cpp, stereo_calib.cpp and the aruco/charuco samples
        "calibration_time",
        "nr_of_frames",
        "nframes",
        "board_width",
        "board_height",
        "square_size",
        "marker_size",
        "fix_aspect_ratio",
        "aspect_ratio",
        "flags",
        "flag_value",
        "avg_reprojection_error",
        "per_view_reprojection_errors",
        "extrinsic_parameters",
        "image_points",
        "grid_points",
        "info",
        "r1",
        "r2",
        "p1",
        "p2",
        "q",
        "e",
        "f",
        "valid_pix_roi1",
        "valid_pix_roi2",
        "roi1",
        "roi2",
    )
)
_LENGTH_TO_MODEL = {4: "plumb_bob", 5: "plumb_bob", 8: "rational_polynomial", 12: "thin_prism", 14: "tilted"}
_MAX_ELEMENTS = 64
_EXACT_INTEGER = 2**53  # cv::FileStorage clamps a longer integer to int64's range without a word
_STEREO_EXTRINSICS = ("R", "T", "R1", "R2", "P1", "P2", "Q")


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

    detail = ""  # OpenCV's own message, when it raised one
    try:
        storage = cv2.FileStorage(text, cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY)
        if storage.isOpened():
            return storage
    except (cv2.error, SystemError) as error:
        cause = error.__cause__ if isinstance(error, SystemError) and error.__cause__ else error
        message = str(cause).strip().splitlines()[-1] if str(cause).strip() else type(cause).__name__
        detail = f": {excerpt(message, 200)}"
    source.fail(None, f"not a valid OpenCV FileStorage file{detail}")


class _Keys:
    """The top-level keys of a FileStorage, looked up ignoring case and ``_``."""

    def __init__(self, storage: Any, source: Source) -> None:
        self.storage, self.source = storage, source
        self.by_name: dict[str, str] = {}
        for key in storage.root().keys():  # noqa: SIM118 (a cv2.FileNode, not a dict)
            name = key.lower().replace("_", "")
            if name in self.by_name:
                source.fail(
                    f"key {excerpt(key)}",
                    f"the keys {excerpt(self.by_name[name])} and {excerpt(key)} "
                    "name the same value (camcal compares keys ignoring case and '_')",
                )
            self.by_name[name] = key
        self.used: set[str] = set()

    def get(self, names: frozenset[str] | str) -> tuple[str, Any] | None:
        """(the key as the file spells it, its node) of the one present name of ``names``."""
        wanted = frozenset({names}) if isinstance(names, str) else names
        found = [self.by_name[n] for n in self.by_name if n in wanted]
        self.used.update(self.by_name[n] for n in self.by_name if n in wanted)
        present = [(k, self.storage.getNode(k)) for k in found]
        present = [(k, node) for k, node in present if not node.empty() and not node.isNone()]
        if len(present) > 1:
            listed = ", ".join(excerpt(k) for k, _ in present)
            self.source.fail(None, f"the keys {listed} all name the same value; keep one")
        return present[0] if present else None

    def matching(self, pattern: re.Pattern[str]) -> list[str]:
        return [key for name, key in self.by_name.items() if pattern.fullmatch(name)]


def _number(node: Any, source: Source, where: str) -> float:
    if not (node.isReal() or node.isInt()):
        source.fail(where, "expected a number")
    value = node.real()
    if node.isInt() and abs(value) >= _EXACT_INTEGER:
        source.fail(
            where,
            f"expected a number, got an integer beyond ±2^53 ({value:.17g} as cv::FileStorage reads "
            "it, which clamps longer integers)",
        )
    return source.number(value, where)


def _sequence(node: Any, source: Source, where: str) -> list[float]:
    if not node.isSeq():
        if node.isReal() or node.isInt():
            return [_number(node, source, where)]
        source.fail(where, "expected a sequence of numbers")
    if node.size() > _MAX_ELEMENTS:
        source.fail(where, f"expected at most {_MAX_ELEMENTS} numbers, got {node.size()}")
    return [_number(node.at(i), source, f"{where}[{i}]") for i in range(node.size())]


def _count(node: Any, source: Source, where: str) -> int:
    """``rows`` / ``cols`` of a matrix node: one positive whole number."""
    if node.empty() or node.isNone() or not (node.isInt() or node.isReal()):
        source.fail(where, "expected a positive whole number")
    return source.pixels(_number(node, source, where), where)


def _matrix(node: Any, source: Source, key: str) -> np.ndarray:
    """An !!opencv-matrix node, a {rows, cols, data} map or a plain sequence, as a 2-D array."""
    where = f"key {excerpt(key)}"
    if node.isMap():
        for part in ("rows", "cols", "data"):
            if node.getNode(part).empty():
                source.fail(where, f"matrix node has no {part!r}")
        rows = _count(node.getNode("rows"), source, f"key '{key}.rows'")
        cols = _count(node.getNode("cols"), source, f"key '{key}.cols'")
        dt = node.getNode("dt")
        if not dt.empty() and dt.isString() and dt.string() not in ("d", "f", "i", "u", "s", "w", "c"):
            source.fail(f"key '{key}.dt'", f"expected a single-channel matrix, got dt {excerpt(dt.string())}")
        data = _sequence(node.getNode("data"), source, f"key '{key}.data'")
        if rows * cols != len(data):
            source.fail(
                f"key '{key}.data'", f"expected rows x cols = {rows} x {cols} = {rows * cols} numbers, got {len(data)}"
            )
        return np.array(data, dtype=np.float64).reshape(rows, cols)
    if node.isSeq() and 0 < node.size() <= _MAX_ELEMENTS and node.at(0).isSeq():  # [[a, b, c], [d, e, f], ...]
        rows_ = [_sequence(node.at(i), source, f"{where}[{i}]") for i in range(node.size())]
        if any(len(row) != len(rows_[0]) or not row for row in rows_):
            source.fail(where, "expected a list of rows of equal length")
        return np.array(rows_, dtype=np.float64)
    data = _sequence(node, source, where)
    if not data:
        source.fail(where, "expected numbers, got an empty sequence")
    return np.array(data, dtype=np.float64)[None, :]


def _is_numeric(node: Any) -> bool:
    """True for a matrix node or a non-empty sequence of numbers (data a camera may need)."""
    if node.isMap():
        return not node.getNode("data").empty()
    if node.isSeq() and node.size() > 0:
        first = node.at(0)
        return bool(first.isReal() or first.isInt() or first.isSeq())
    return False


def _integer(keys: _Keys, names: frozenset[str], source: Source) -> tuple[str, int] | None:
    found = keys.get(names)
    if found is None:
        return None
    key, node = found
    if not (node.isInt() or node.isReal()):
        source.fail(f"key {excerpt(key)}", "expected a whole number of pixels")
    return key, source.pixels(_number(node, source, f"key {excerpt(key)}"), f"key {excerpt(key)}")


def _image_size(keys: _Keys, source: Source, image_size: tuple[int, int] | None) -> tuple[int, int]:
    width, height = _integer(keys, _WIDTH_NAMES, source), _integer(keys, _HEIGHT_NAMES, source)
    if (width is None) != (height is None):
        source.fail(f"key {'image_height' if width is not None else 'image_width'!r}", "missing")
    if width is not None and height is not None:
        return width[1], height[1]
    found = keys.get(_SIZE_NAMES)
    if found is not None:
        key, node = found
        values = _matrix(node, source, key).ravel().tolist()  # [w, h], or cv2's 2 x 1 matrix of a (w, h) tuple
        if len(values) != 2:
            source.fail(f"key {excerpt(key)}", f"expected [width, height], got {len(values)} numbers")
        return (source.pixels(values[0], f"key {excerpt(key)}[0]"), source.pixels(values[1], f"key {excerpt(key)}[1]"))
    if image_size is not None:
        return image_size
    source.fail(
        "key 'image_width'", "missing (and no image_size / imageSize)", remedy=("image_size", "(width, height)")
    )


def _coefficients(node: Any, source: Source, key: str) -> list[float]:
    matrix = _matrix(node, source, key)
    if 1 not in matrix.shape:
        source.fail(
            f"key {excerpt(key)}", f"expected a 1 x N or N x 1 vector, got {matrix.shape[0]} x {matrix.shape[1]}"
        )
    return matrix.ravel().tolist()


def _model(keys: _Keys, source: Source, key: str, values: list[float]) -> Distortion:
    model_node = keys.get("distortionmodel")
    fisheye_node = keys.get("fisheyemodel")
    if model_node is not None and model_node[1].isString():
        model = model_node[1].string()
    elif (
        fisheye_node is not None
        and (fisheye_node[1].isInt() or fisheye_node[1].isReal())
        and fisheye_node[1].real() != 0
    ):
        model = "equidistant"
    else:
        if len(values) not in _LENGTH_TO_MODEL:
            source.fail(f"key {excerpt(key)}", f"expected 4, 5, 8, 12 or 14 coefficients, got {len(values)}")
        model = _LENGTH_TO_MODEL[len(values)]
    if model == "equidistant" and len(values) != 4:
        source.fail(f"key {excerpt(key)}", f"the fisheye (equidistant) model has 4 coefficients, got {len(values)}")
    return source.guard(f"key {excerpt(key)}", lambda: Distortion(model, tuple(values)))


def _distortion(keys: _Keys, source: Source) -> Distortion | None:
    found = keys.matching(_DISTORTION_KEY)
    keys.used.update(found)
    present = [(k, keys.storage.getNode(k)) for k in found]
    present = [(k, node) for k, node in present if not node.empty() and not node.isNone()]
    if not present:
        return None
    vectors = [(k, _coefficients(node, source, k)) for k, node in present]
    if any(v != vectors[0][1] for _, v in vectors[1:]):
        listed = ", ".join(excerpt(k) for k, _ in vectors)
        source.fail(None, f"the keys {listed} hold different distortion coefficients; keep one")
    key, values = vectors[0]
    return _model(keys, source, key, values)


def _camera_matrix(node: Any, source: Source, key: str) -> np.ndarray:
    K = _matrix(node, source, key)
    if K.shape == (1, 9):  # a plain list of 9 numbers, row-major
        K = K.reshape(3, 3)
    if K.shape != (3, 3):
        source.fail(f"key {excerpt(key)}", f"expected a 3 x 3 matrix, got {K.shape[0]} x {K.shape[1]}")
    return np.array(source.camera_matrix(K.tolist(), f"key {excerpt(key)}"))


def _pose(keys: _Keys, source: Source) -> tuple[np.ndarray | None, np.ndarray | None]:
    r_found, t_found = keys.get("r"), keys.get("t")
    if r_found is None and t_found is None:
        return None, None
    if r_found is None or t_found is None:
        source.fail(f"key {'R' if r_found is None else 'T'!r}", "missing (R and T come together)")
    R = _matrix(r_found[1], source, r_found[0])
    T = _matrix(t_found[1], source, t_found[0])
    if R.shape != (3, 3):
        source.fail("key 'R'", f"expected a 3 x 3 matrix, got {R.shape[0]} x {R.shape[1]}")
    if T.size != 3:
        source.fail("key 'T'", f"expected 3 numbers, got {T.size}")
    return R, T.ravel()


def _name(keys: _Keys) -> str | None:
    """``camera_name`` as text (cv::FileStorage writes a name like "0" as a bare number)."""
    found = keys.get("cameraname")
    if found is None:
        return None
    node = found[1]
    if node.isString():
        return str(node.string())
    if node.isInt():
        return str(int(node.real()))
    if node.isReal():
        return repr(node.real())
    return None


def _warn_unread(keys: _Keys, source: Source) -> None:
    """Warn :class:`UnreadDataWarning` for numeric data under keys camcal does not read."""
    unread = [
        key
        for name, key in keys.by_name.items()
        if key not in keys.used and name not in _KNOWN_UNUSED and _is_numeric(keys.storage.getNode(key))
    ]
    if unread:
        listed = ", ".join(excerpt(k, 40) for k in unread[:8]) + (", ..." if len(unread) > 8 else "")
        warnings.warn(
            f"{source.name}: numeric data under keys camcal does not read: {listed}; if one holds part "
            "of the camera (its distortion, say), rename it to the key camcal reads (docs/formats.md)",
            UnreadDataWarning,
            stacklevel=5,
        )


def read(text: str, source: Source, image_size: tuple[int, int] | None = None) -> list[Camera]:
    """The camera of an OpenCV FileStorage calibration file (two for stereo_calib's intrinsics.yml)."""
    import cv2

    storage = _open(text, source)
    try:
        if not storage.root().isMap():
            source.fail(None, "expected a FileStorage mapping of keys at the top level")
        keys = _Keys(storage, source)
        if keys.get("m1") is not None or keys.get("m2") is not None:
            cameras = _read_stereo(keys, source, image_size)
        else:
            cameras = _read(keys, source, image_size)
        _warn_unread(keys, source)
        return cameras
    except cv2.error as error:  # any node access cv2 itself rejects
        source.fail(None, f"not a valid OpenCV FileStorage file: {excerpt(str(error).strip().splitlines()[-1], 200)}")
    finally:
        storage.release()


def _read(keys: _Keys, source: Source, image_size: tuple[int, int] | None) -> list[Camera]:
    found = keys.get(_CAMERA_MATRIX_NAMES)
    if found is None:
        if all(keys.get(k.lower()) is not None for k in _STEREO_EXTRINSICS):
            source.fail(
                None,
                "holds stereo extrinsics (R, T, R1, R2, P1, P2, Q) and no camera matrix: it is the "
                "extrinsics.yml of OpenCV's stereo_calib; load the intrinsics.yml beside it",
            )
        listed = ", ".join(repr(k) for k in CAMERA_MATRIX_KEYS)
        source.fail(None, f"no camera matrix: none of the keys {listed} (or M1, M2 of a stereo pair) is present")
    key, node = found
    K = _camera_matrix(node, source, key)
    width, height = _image_size(keys, source, image_size)
    intrinsics = source.guard(f"key {excerpt(key)}", lambda: Intrinsics.from_matrix(K, width, height))
    distortion = _distortion(keys, source)
    rotation, translation = _pose(keys, source)
    name = _name(keys)
    return [source.guard(None, lambda: Camera(intrinsics, distortion, rotation, translation, name, NAME))]


def extrinsics_path(path: Path) -> Path | None:
    """The ``extrinsics`` file that OpenCV's stereo_calib writes beside ``path`` (its
    intrinsics.yml): the same name with ``intrinsics`` replaced by ``extrinsics``
    (``left_intrinsics.yml`` → ``left_extrinsics.yml``), else ``extrinsics`` with any of
    the FileStorage suffixes, or None when there is none.

    >>> extrinsics_path(Path("/nonexistent/intrinsics.yml")) is None
    True
    """
    candidates = []
    if "intrinsics" in path.name:
        candidates.append(path.with_name(path.name.replace("intrinsics", "extrinsics")))
    candidates += [path.with_name("extrinsics" + suffix) for suffix in (path.suffix, *SUFFIXES) if suffix]
    return next((c for c in candidates if c.is_file()), None)


def _read_stereo(keys: _Keys, source: Source, image_size: tuple[int, int] | None) -> list[Camera]:
    """``left`` (M1, D1) and ``right`` (M2, D2) of stereo_calib's intrinsics.yml, posed by the
    R, T of its extrinsics.yml (x_right = R x_left + T; left is the world frame)."""
    width, height = _image_size(keys, source, image_size)
    parts = []
    for index in ("1", "2"):
        found = keys.get(f"m{index}")
        if found is None:
            source.fail(f"key 'M{index}'", f"missing (a stereo pair has M1 and M2; got only M{3 - int(index)})")
        key, node = found
        K = _camera_matrix(node, source, key)
        intrinsics = source.guard(f"key {excerpt(key)}", lambda K=K: Intrinsics.from_matrix(K, width, height))
        d_found = keys.get(f"d{index}")
        distortion = None
        if d_found is not None:
            distortion = _model(keys, source, d_found[0], _coefficients(d_found[1], source, d_found[0]))
        parts.append((intrinsics, distortion))
    rotation, translation = _pose(keys, source)
    pose_source = source
    if rotation is None and source.name != "<string>":
        other = extrinsics_path(Path(source.name))
        if other is not None:
            pose_source = Source(other)
            storage = _open(read_text(other), pose_source)
            try:
                rotation, translation = _pose(_Keys(storage, pose_source), pose_source)
            finally:
                storage.release()
            if rotation is None:
                pose_source.fail(None, "has no R and T (the pose of the right camera)")
    (left, d_left), (right, d_right) = parts
    if rotation is None:
        return [
            source.guard("key 'M1'", lambda: Camera(left, d_left, name="left", source_format=NAME)),
            source.guard("key 'M2'", lambda: Camera(right, d_right, name="right", source_format=NAME)),
        ]
    return [
        source.guard("key 'M1'", lambda: Camera(left, d_left, np.eye(3), np.zeros(3), "left", NAME)),
        pose_source.guard("key 'R'", lambda: Camera(right, d_right, rotation, translation, "right", NAME)),
    ]


def dumps(cameras: Sequence[Camera], path: Path | None) -> str:
    """An OpenCV FileStorage document (XML or JSON for those suffixes of ``path``, else YAML)."""
    import cv2

    source, camera = only_camera(cameras, path, "an OpenCV calibration file")
    if camera.distortion is not None and camera.distortion.model in ("fov", "thin_prism_fisheye"):
        source.fail(None, f"OpenCV has no {camera.distortion.model!r} distortion model")
    suffix = path.suffix.lower() if path is not None else ".yml"
    kind = {".xml": cv2.FILE_STORAGE_FORMAT_XML, ".json": cv2.FILE_STORAGE_FORMAT_JSON}.get(
        suffix, cv2.FILE_STORAGE_FORMAT_YAML
    )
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
            stored = _name(_Keys(_open(text, source), source))
        except CamcalError:
            stored = None  # the name broke the file's syntax
        if stored != camera.name:
            source.fail(
                None, f"OpenCV FileStorage cannot store the camera name {excerpt(camera.name)}; rename the camera"
            )
    return text
