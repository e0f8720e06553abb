"""NeRF transforms.json straight into a :class:`~camcal.formats.CameraBatch`.

The array path of :mod:`camcal.formats.nerf`, with its semantics: the same intrinsics rules,
``transform_matrix`` camera-to-world in OpenGL camera axes, ``file_path`` as the name. The
common layout (intrinsics at the top level, every frame an object with a 4 x 4 list of
numbers) is converted in a few whole-array steps; any other layout (per-frame intrinsics,
a value of an unexpected type, a matrix that fails a check) is handed to
:func:`camcal.formats.nerf.read`, so results and error messages are exactly the record
reader's.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from ..errors import CamcalError
from ..poses import extrinsics_from_pose
from . import nerf
from ._batch import CameraBatch
from ._io import Source, load_json

__all__ = ["read_batch"]


def _fast(document: Any, text: str, source: Source, image_size: tuple[int, int] | None) -> CameraBatch | None:
    """The batch of the common layout, or None where the record reader must decide."""
    if not isinstance(document, dict):
        return None
    frames = document.get("frames")
    if not isinstance(frames, list) or not frames:
        return None
    keys = nerf._INTRINSIC_KEYS
    per_frame = frozenset(keys)
    if not all(type(f) is dict and "transform_matrix" in f and per_frame.isdisjoint(f) for f in frames):
        return None
    names = [f.get("file_path") for f in frames]
    if not all(n is None or type(n) is str for n in names):
        return None
    T = _poses(frames, text)
    if T is None:
        return None
    shared = {k: document[k] for k in keys if k in document}
    try:
        intrinsics, distortion = nerf._intrinsics(shared, source, "frames[0]: ", image_size)
        R, t = extrinsics_from_pose(T, convention="opengl")
    except CamcalError:
        return None
    n = len(frames)
    K = intrinsics
    fields = [np.full(n, float(getattr(K, f))) for f in ("fx", "fy", "cx", "cy", "width", "height", "skew")]
    from ..intrinsics import Intrinsics

    return CameraBatch(
        Intrinsics(*fields), np.asarray(R), np.asarray(t), tuple(names), (distortion,), source_format=nerf.NAME
    )


def _poses(frames: list[dict[str, Any]], text: str) -> np.ndarray | None:
    """The (N, 4, 4) float64 array of the frames' ``transform_matrix``, or None unless each is
    a 4 x 4 list of finite numbers (a JSON true or false among them, which numpy would read as
    1 or 0, gives None too)."""
    matrices = [f["transform_matrix"] for f in frames]
    try:
        T = np.array(matrices)
    except (ValueError, TypeError):
        return None
    if T.shape != (len(frames), 4, 4) or T.dtype.kind not in "fi":
        return None
    if ("true" in text or "false" in text) and any(
        type(v) is bool for m in matrices if type(m) is list for row in m if type(row) is list for v in row
    ):
        return None
    T = T.astype(np.float64)
    return T if np.isfinite(T).all() else None


def parse(text: str, source: Source) -> Any:
    """The strict JSON document of ``text`` (as :func:`nerf.load_json`), or None when it does
    not parse (the record reader then reports why)."""
    try:
        return load_json(text, source)
    except CamcalError:
        return None


def sniff_text(document: Any, text: str) -> str:
    """What format detection needs of a parsed document: its text, with a long ``frames`` list
    cut to its first frame (every sniffer decides from the keys, the frames' layout included),
    so detecting a 100,000-frame file does not parse it once per candidate format."""
    if isinstance(document, dict) and isinstance(document.get("frames"), list) and len(document["frames"]) > 1:
        return json.dumps({**document, "frames": document["frames"][:1]})
    return text


def read_batch(
    text: str, source: Source, image_size: tuple[int, int] | None = None, document: Any = None
) -> CameraBatch:
    """The batch of a transforms.json (``document``: its parsed JSON, when already parsed);
    equal to ``CameraBatch.from_cameras(nerf.read(...))``."""
    if document is None:
        document = load_json(text, source)
    batch = _fast(document, text, source, image_size)
    if batch is not None:
        return batch
    return CameraBatch.from_cameras(nerf.read(text, source, image_size))
