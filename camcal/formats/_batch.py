"""Datasets as batches: :class:`CameraBatch` and :func:`load_batch`.

A file of many cameras (a COLMAP model of 100,000 images, a NeRF transforms.json) is one
batch: intrinsics as arrays of shape (N,), rotations (N, 3, 3), translations (N, 3), names,
and the lens distortion of each camera *group* (a COLMAP camera shared by many images).
Render matrices for all of them are one call to the batch kernels, no per-camera loop.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import MISSING, dataclass, fields
from typing import Any, overload

import numpy as np

from .._checks import (
    check_choice,
    check_instance,
    check_integer,
    check_path,
    check_rotation,
    check_rule,
    check_scene_bounds,
    check_shape,
    excerpt,
    host,
    real_array,
)
from ..conventions import ClipSpace
from ..errors import CamcalError
from ..intrinsics import Intrinsics
from ..projection import projection_from_intrinsics
from ..view_projection import view_projection_from_camera
from ._record import Camera, Distortion, DistortionIgnoredWarning, camera_records, read_only

__all__ = ["CameraBatch", "load_batch"]

_FIELDS = ("fx", "fy", "cx", "cy", "width", "height", "skew")


def _column(value: Any, n: int | None, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=np.float64)
    if n is not None:
        array = np.broadcast_to(array, (n,))
    return read_only(np.array(array, dtype=np.float64))


def _batch_intrinsics(K: Any, name: str, n: int | None = None) -> Intrinsics:
    check_instance(K, Intrinsics, name)
    shape = K.batch_shape
    if len(shape) != 1 and not (shape == () and n is not None):
        raise CamcalError(f"{name} must have batch shape (N,); got {shape}")
    count = n if n is not None else next(iter(shape))
    if shape not in ((), (count,)):
        raise CamcalError(f"{name} must have batch shape ({count},); got {shape}")
    return Intrinsics(*(_column(getattr(K, f), count, f) for f in _FIELDS))


def _ids(value: Any, n: int, name: str) -> np.ndarray | None:
    """``value`` as (n,) int64, each a whole number in [0, 2^63) (an id or an index)."""
    if value is None:
        return None
    array = host(value)
    if array.shape != (n,) or not np.issubdtype(array.dtype, np.integer):
        raise CamcalError(f"{name} must be integers of shape ({n},); got {array.dtype} of shape {array.shape}")
    if array.size and (array.min() < 0 or array.max() > np.iinfo(np.int64).max):  # uint64 would wrap
        bad = (array < 0) | (array > np.iinfo(np.int64).max)
        check_rule(np, ~bad, array, name, "be integers in [0, 2^63)")
    return read_only(np.array(array, dtype=np.int64))


def _entries(value: Any, name: str) -> tuple[Any, ...]:
    """A sequence argument (names, distortions, models) as a tuple; text is one value, not a
    sequence of characters, so it is refused."""
    if isinstance(value, str) or not isinstance(value, Sequence | np.ndarray):
        raise CamcalError(f"{name} must be a sequence (one entry each); got {excerpt(value)}")
    return tuple(value)


@dataclass(frozen=True, eq=False)
class CameraBatch:
    """N cameras of one file, as arrays (OpenCV pixel convention, OpenCV extrinsics).

    Attributes:
        intrinsics: :class:`~camcal.Intrinsics` whose fields are float64 arrays of shape (N,).
        rotations: world → camera rotations, shape (N, 3, 3), or None (no poses).
        translations: world → camera translations, shape (N, 3), or None; with
            ``rotations``: ``x_camera = rotations[i] @ x_world + translations[i]``.
        names: N names (COLMAP image NAME, NeRF file_path) or None each.
        distortions: the lens distortion of each camera group (G of them), or None.
        groups: (N,) index into ``distortions``: the group (COLMAP camera) of each entry.
        ids: (N,) the file's own ids (COLMAP IMAGE_ID, or CAMERA_ID for a cameras file), or None.
        group_ids: (G,) the file's id of each group (COLMAP CAMERA_ID), or None.
        group_intrinsics: intrinsics of each group, batch shape (G,), or None; with
            ``group_ids`` it lets a COLMAP model be written back with its whole camera table.
        source_format: the format read (one of :data:`camcal.formats.FORMATS`) or None.
        quaternions: (N, 4) the file's own QW QX QY QZ as read (COLMAP), or None; ``rotations``
            are their normalised matrices. Writing COLMAP writes these digits back unchanged.
        group_models: the file's camera model of each group (COLMAP MODEL), or None; writing
            COLMAP keeps a group's model wherever it holds the camera exactly.
        near, far: (N,) the scene depth bounds the file gives per image (LLFF's
            poses_bounds.npy; :attr:`Camera.near`), 0 < near < far < inf, or None.

    ``batch[i]`` and iteration give :class:`~camcal.formats.Camera` records (the records
    :func:`camcal.load_all` returns); ``batch[a:b]`` or ``batch[index_array]`` a smaller batch.

    >>> import numpy as np
    >>> from camcal import Intrinsics
    >>> K = Intrinsics(np.array([100.0, 200.0]), np.array([100.0, 200.0]), np.array([49.5, 99.5]),
    ...                np.array([49.5, 99.5]), np.array([100, 200]), np.array([100, 200]))
    >>> batch = CameraBatch(K, np.stack([np.eye(3)] * 2), np.zeros((2, 3)), ("a.png", "b.png"))
    >>> len(batch), batch.projection(1.0, 3.0).shape, batch[1].name
    (2, (2, 4, 4), 'b.png')
    """

    intrinsics: Intrinsics
    rotations: np.ndarray | None = None
    translations: np.ndarray | None = None
    names: tuple[str | None, ...] | None = None
    distortions: tuple[Distortion | None, ...] = (None,)
    groups: np.ndarray | None = None
    ids: np.ndarray | None = None
    group_ids: np.ndarray | None = None
    group_intrinsics: Intrinsics | None = None
    source_format: str | None = None
    quaternions: np.ndarray | None = None
    group_models: tuple[str, ...] | None = None
    near: np.ndarray | None = None
    far: np.ndarray | None = None

    def __post_init__(self) -> None:
        K = _batch_intrinsics(self.intrinsics, "intrinsics")
        n = int(np.asarray(K.fx).shape[0])
        object.__setattr__(self, "intrinsics", K)
        if (self.rotations is None) != (self.translations is None):
            raise CamcalError("rotations and translations must be given together (or neither)")
        if self.rotations is not None:
            R = real_array(self.rotations, "rotations", (n, 3, 3), batched=False)
            t = real_array(self.translations, "translations", (n, 3), batched=False, finite=True)
            check_rotation(np, R, "rotations")
            object.__setattr__(self, "rotations", read_only(R))
            object.__setattr__(self, "translations", read_only(t))
        names = (None,) * n if self.names is None else _entries(self.names, "names")
        if len(names) != n:
            raise CamcalError(f"names must have {n} entries; got {len(names)}")
        bad = next((i for i, v in enumerate(names) if v is not None and not isinstance(v, str)), None)
        if bad is not None:
            raise CamcalError(f"names must be strings or None; got names[{bad}] = {names[bad]!r}")
        object.__setattr__(self, "names", names)
        distortions = _entries(self.distortions, "distortions")
        if not distortions:
            raise CamcalError("distortions must have one entry per camera group; got none")
        for g, d in enumerate(distortions):
            check_instance(d, Distortion, f"distortions[{g}]", optional=True)
        object.__setattr__(self, "distortions", distortions)
        if self.groups is None:
            if len(distortions) != 1:
                raise CamcalError(f"groups (the group of each camera) is needed with {len(distortions)} distortions")
            groups = np.zeros(n, dtype=np.int64)
        else:
            checked = _ids(self.groups, n, "groups")
            assert checked is not None
            groups = checked
            inside = (groups >= 0) & (groups < len(distortions))
            check_rule(np, inside, groups, "groups", f"index distortions (0..{len(distortions) - 1})")
        object.__setattr__(self, "groups", read_only(groups))
        object.__setattr__(self, "ids", _ids(self.ids, n, "ids"))
        if self.quaternions is not None:
            q = real_array(self.quaternions, "quaternions")
            check_shape(q, (n, 4), "quaternions", batched=False)
            norm2 = np.sum(q * q, axis=-1)
            check_rule(
                np, np.isfinite(norm2) & (norm2 > 0), norm2, "quaternions", "be finite and non-zero (squared norm)"
            )
            if self.rotations is None:
                raise CamcalError("quaternions must come with rotations")
            object.__setattr__(self, "quaternions", read_only(q))
        if self.group_models is not None:
            models = _entries(self.group_models, "group_models")
            if len(models) != len(distortions) or not all(isinstance(m, str) for m in models):
                raise CamcalError(f"group_models must be {len(distortions)} model names; got {models!r}")
            object.__setattr__(self, "group_models", models)
        object.__setattr__(self, "group_ids", _ids(self.group_ids, len(distortions), "group_ids"))
        if self.group_intrinsics is not None:
            object.__setattr__(
                self, "group_intrinsics", _batch_intrinsics(self.group_intrinsics, "group_intrinsics", None)
            )
            if np.asarray(self.group_intrinsics.fx).shape != (len(distortions),):
                raise CamcalError(f"group_intrinsics must have batch shape ({len(distortions)},)")
        if self.source_format is not None:
            from ._api import FORMATS

            object.__setattr__(self, "source_format", check_choice(self.source_format, "source_format", FORMATS))
        self._check_bounds(n)

    def _check_bounds(self, n: int) -> None:
        if (self.near is None) != (self.far is None):
            raise CamcalError("near and far must be given together (or neither)")
        if self.near is None:
            return
        near = real_array(self.near, "near", (n,), batched=False)
        far = real_array(self.far, "far", (n,), batched=False)
        near, far = check_scene_bounds(near, far)  # copies: the batch's own
        near.setflags(write=False)
        far.setflags(write=False)
        object.__setattr__(self, "near", near)
        object.__setattr__(self, "far", far)

    def __repr__(self) -> str:
        poses = "posed" if self.rotations is not None else "unposed"
        return (
            f"CameraBatch({len(self)} cameras, {len(self.distortions)} groups, {poses}, "
            f"source_format={self.source_format!r})"
        )

    # -- construction ------------------------------------------------------------------------

    @classmethod
    def from_cameras(cls, cameras: Sequence[Camera]) -> CameraBatch:
        """The batch of ``Camera`` records (all posed or none); equal distortions share a group.

        >>> from camcal import Intrinsics
        >>> one = Camera(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), name="a")
        >>> CameraBatch.from_cameras([one, one]).intrinsics.fx
        array([500., 500.])
        """
        records = camera_records(cameras, "a CameraBatch needs at least one camera")
        posed = [c.has_pose for c in records]
        if any(posed) and not all(posed):
            i = posed.index(not posed[0])
            raise CamcalError(
                f"a CameraBatch holds posed cameras or unposed ones; cameras[0] is "
                f"{'posed' if posed[0] else 'unposed'} and cameras[{i}] is not (camcal.load_all "
                "reads such a file as records)"
            )
        K = Intrinsics(*(np.array([float(getattr(c.intrinsics, f)) for c in records]) for f in _FIELDS))
        keys: dict[Any, int] = {}
        distortions: list[Distortion | None] = []
        groups = []
        for c in records:
            d = c.distortion
            key = None if d is None else (d.model, d.coefficients)
            if key not in keys:
                keys[key] = len(distortions)
                distortions.append(d)
            groups.append(keys[key])
        R = np.stack([c.rotation for c in records]) if posed[0] else None  # type: ignore[misc]
        t = np.stack([c.translation for c in records]) if posed[0] else None  # type: ignore[misc]
        formats = {c.source_format for c in records}
        bounded = [c.near is not None for c in records]
        if any(bounded) and not all(bounded):
            i = bounded.index(not bounded[0])
            first, other = ("has them", "has none") if bounded[0] else ("has none", "has them")
            raise CamcalError(
                "a CameraBatch holds scene bounds (near, far) for every camera or for none; "
                f"cameras[0] {first} and cameras[{i}] {other}"
            )
        return cls(
            K,
            R,
            t,
            tuple(c.name for c in records),
            tuple(distortions),
            np.array(groups),
            source_format=formats.pop() if len(formats) == 1 else None,
            near=np.array([c.near for c in records]) if bounded[0] else None,
            far=np.array([c.far for c in records]) if bounded[0] else None,
        )

    # -- records -----------------------------------------------------------------------------

    def __len__(self) -> int:
        return int(np.asarray(self.intrinsics.fx).shape[0])

    @property
    def has_poses(self) -> bool:
        """True when the batch carries extrinsics."""
        return self.rotations is not None

    def group(self, g: int) -> Camera:
        """The unposed record of camera group ``g`` (named ``"camera <ID>"`` with group ids)."""
        g = check_integer(g, "g", 0, len(self.distortions) - 1)
        if self.group_intrinsics is not None:
            K, i = self.group_intrinsics, g
        else:
            assert self.groups is not None
            members = np.flatnonzero(self.groups == g)
            if not members.size:
                raise CamcalError(f"group {g} has no camera and no group_intrinsics")
            K, i = self.intrinsics, int(members[0])
        name = f"camera {int(self.group_ids[g])}" if self.group_ids is not None else None
        return Camera(_one(K, i), self.distortions[g], name=name, source_format=self.source_format)

    def _record(self, i: int) -> Camera:
        return self._records(np.array([i]))[0]

    def _records(self, chosen: np.ndarray) -> list[Camera]:
        """The records of entries ``chosen``, built from the already validated arrays (the
        checks of ``Intrinsics`` and ``Camera`` ran on the whole batch in ``__post_init__``)."""
        assert self.names is not None
        assert self.groups is not None
        columns = [np.asarray(getattr(self.intrinsics, f))[chosen].tolist() for f in _FIELDS]
        groups = self.groups[chosen].tolist()
        R, t = self.rotations, self.translations
        near = None if self.near is None else self.near[chosen].tolist()
        far = None if self.far is None else self.far[chosen].tolist()
        out = []
        for k, i in enumerate(chosen.tolist()):
            fx, fy, cx, cy, w, h, s = (column[k] for column in columns)
            K = _validated(Intrinsics, fx=fx, fy=fy, cx=cx, cy=cy, width=int(w), height=int(h), skew=s)
            out.append(
                _validated(
                    Camera,
                    intrinsics=K,
                    distortion=self.distortions[groups[k]],
                    rotation=None if R is None else R[i],
                    translation=None if t is None else t[i],
                    name=self.names[i],
                    source_format=self.source_format,
                    near=None if near is None else near[k],
                    far=None if far is None else far[k],
                )
            )
        return out

    @overload
    def __getitem__(self, index: int) -> Camera: ...

    @overload
    def __getitem__(self, index: slice | np.ndarray | Sequence[int]) -> CameraBatch: ...

    def __getitem__(self, index: Any) -> Camera | CameraBatch:
        """``batch[i]`` → :class:`Camera`; a slice, index array or boolean mask → a CameraBatch."""
        n = len(self)
        if isinstance(index, int | np.integer) and not isinstance(index, bool):
            i = int(index)
            if not -n <= i < n:
                raise CamcalError(f"index {i} is out of range for a batch of {n} cameras")
            return self._record(i % n)
        try:
            chosen = np.arange(n)[index]
        except (IndexError, TypeError, ValueError, RuntimeError) as error:
            raise CamcalError(f"cannot index a batch of {n} cameras with {excerpt(index)}: {error}") from None
        assert self.names is not None
        if chosen.ndim != 1:
            raise CamcalError(f"indexing a batch must give a 1-D selection; got shape {chosen.shape}")
        K = Intrinsics(*(np.asarray(getattr(self.intrinsics, f))[chosen] for f in _FIELDS))
        R = None if self.rotations is None else self.rotations[chosen]
        t = None if self.translations is None else self.translations[chosen]
        return CameraBatch(
            K,
            R,
            t,
            tuple(self.names[i] for i in chosen.tolist()),
            self.distortions,
            self.groups[chosen] if self.groups is not None else None,
            None if self.ids is None else self.ids[chosen],
            self.group_ids,
            self.group_intrinsics,
            self.source_format,
            None if self.quaternions is None else self.quaternions[chosen],
            self.group_models,
            None if self.near is None else self.near[chosen],
            None if self.far is None else self.far[chosen],
        )

    def __iter__(self) -> Iterator[Camera]:
        for start in range(0, len(self), 4096):
            yield from self._records(np.arange(start, min(start + 4096, len(self))))

    def records(self) -> list[Camera]:
        """Every entry as a :class:`Camera` record (what :func:`camcal.load_all` returns)."""
        return self._records(np.arange(len(self)))

    def describe(self) -> list[dict[str, Any]]:
        """``[camcal.formats.describe(c) for c in batch]`` (what ``camcal info`` prints), with
        the intrinsic part computed once per distinct camera.

        >>> from camcal import Intrinsics
        >>> one = Camera(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), name="a")
        >>> CameraBatch.from_cameras([one, one]).describe()[1]["fov_horizontal_deg"] > 65.2
        True
        """
        from ._describe import camera_centres, describe

        assert self.groups is not None
        assert self.names is not None
        keys = np.column_stack([self.groups, *(np.asarray(getattr(self.intrinsics, f)) for f in _FIELDS)])
        _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
        shared = [
            describe(
                Camera(
                    _one(self.intrinsics, int(i)),
                    self.distortions[int(self.groups[i])],
                    source_format=self.source_format,
                )
            )
            for i in first
        ]
        centres: list[Any] = [None] * len(self)
        if self.rotations is not None and self.translations is not None:
            centres = camera_centres(self.rotations, self.translations).tolist()
        out = []
        for k, name, centre in zip(inverse.reshape(-1).tolist(), self.names, centres, strict=True):
            summary = shared[k] | {"name": name, "principal_point_offset": list(shared[k]["principal_point_offset"])}
            if summary["distortion_coefficients"] is not None:
                summary["distortion_coefficients"] = dict(summary["distortion_coefficients"])
            if centre is not None:
                summary["has_pose"] = True
                summary["camera_centre"] = centre
            out.append(summary)
        return out

    # -- lens distortion and render matrices -------------------------------------------------

    @property
    def is_distorted(self) -> np.ndarray:
        """(N,) bool: the entry's group has a distortion with a non-zero coefficient."""
        per_group = np.array([d is not None and not d.is_zero for d in self.distortions])
        assert self.groups is not None
        return per_group[self.groups]

    def _warn_distortion(self, stacklevel: int = 3) -> None:
        distorted = self.is_distorted
        count = int(distorted.sum())
        if count:
            models = sorted({d.model for d in self.distortions if d is not None and not d.is_zero})
            warnings.warn(
                f"{count} of {len(self)} cameras have lens distortion ({', '.join(models)}) that a projection "
                "matrix cannot express; the result is exact only for undistorted images. Undistort the images "
                "first (cv2.undistort, or cv2.initUndistortRectifyMap + cv2.remap) and use the new camera matrix.",
                DistortionIgnoredWarning,
                stacklevel=stacklevel,
            )

    def _check_planes(self, near: Any, far: Any) -> None:
        """``near`` and ``far`` are each one number or one per camera."""
        n = len(self)
        for name, value in (("near", near), ("far", far)):
            shape = tuple(value.shape) if hasattr(value, "shape") else np.shape(value)
            if shape not in ((), (n,)):
                raise CamcalError(f"{name} must be one number or one per camera, shape ({n},); got shape {shape}")

    def projection(self, near: Any, far: Any, *, api: str | ClipSpace = "opengl") -> np.ndarray:
        """Render projection matrices of every camera, shape (N, 4, 4)
        (:func:`camcal.projection_from_intrinsics`, OpenCV pixel convention); ``near``, ``far``
        scalars or (N,) arrays. Warns :class:`DistortionIgnoredWarning` once, with the count of
        distorted cameras. For ``api="opengl"`` the near and far clip planes correspond to NDC
        z of -1 and +1 respectively (OpenGL clip volume definition)."""
        self._check_planes(near, far)
        self._warn_distortion()
        return np.asarray(projection_from_intrinsics(self.intrinsics, near, far, pixel_convention="opencv", api=api))

    def view_projection(self, near: Any, far: Any, *, api: str | ClipSpace = "opengl") -> np.ndarray:
        """P · V of every posed camera, shape (N, 4, 4) (:func:`camcal.view_projection_from_camera`);
        warns as :meth:`projection` does; :class:`CamcalError` for a batch without poses."""
        if self.rotations is None or self.translations is None:  # given together (__post_init__)
            raise CamcalError("the batch has no poses (rotations, translations) for view matrices")
        self._check_planes(near, far)
        self._warn_distortion()
        return np.asarray(
            view_projection_from_camera(
                self.intrinsics, self.rotations, self.translations, near, far, pixel_convention="opencv", api=api
            )
        )


def _validated(cls: type[Any], **values: Any) -> Any:
    """An instance of the frozen dataclass ``cls`` from values that already passed its checks
    (as whole-batch arrays), without running them again per record; unnamed fields get their
    defaults."""
    record = object.__new__(cls)
    for f in fields(cls):
        if f.name not in values and f.default is MISSING:
            raise CamcalError(f"{cls.__name__}.{f.name} has no value")  # a field added to the record
        object.__setattr__(record, f.name, values.get(f.name, f.default))
    return record


def _one(K: Intrinsics, i: int) -> Intrinsics:
    values = [float(np.asarray(getattr(K, f))[i]) for f in _FIELDS]
    return Intrinsics(values[0], values[1], values[2], values[3], int(values[4]), int(values[5]), values[6])


def load_batch(
    path: str | os.PathLike[str], format: str | None = None, *, image_size: tuple[int, int] | None = None
) -> CameraBatch:
    """Every camera of a calibration file or COLMAP model as one :class:`CameraBatch`.

    COLMAP (a model folder such as ``sparse/0``, cameras/images ``.txt`` or ``.bin``) and
    NeRF transforms.json and intrinsics tables (``cameras.csv`` / ``.npy``) are parsed straight
    into arrays; other formats are batches of their :func:`camcal.load_all` records.
    ``list(load_batch(p))`` equals ``load_all(p)``.

    Args:
        path: the file or COLMAP model folder.
        format: one of :data:`camcal.formats.FORMATS`, or None to detect it.
        image_size: ``(width, height)`` for files that do not store it (as :func:`load_all`).

    >>> import os, tempfile
    >>> folder = tempfile.mkdtemp()
    >>> with open(os.path.join(folder, "cameras.txt"), "w") as f:
    ...     _ = f.write("3 PINHOLE 640 480 500 500 320 240\\n")
    >>> batch = load_batch(folder)
    >>> batch.group_ids.tolist(), batch.intrinsics.cx.tolist()
    ([3], [319.5])
    """
    from . import _api, colmap, nerf_batch
    from ._io import Source, read_text

    p = check_path(path)
    chosen = None if format is None else check_choice(format, "format", _api.FORMATS)
    size = _api._image_size(image_size)
    if chosen in (None, "colmap") and colmap.claims(p):
        return colmap.load_batch(p, size)
    if (binary := _api._binary_module(p, chosen)) is not None:  # .npy: LLFF, an intrinsics table
        if hasattr(binary, "read_batch_file"):
            return binary.read_batch_file(p, Source(p), size)
        return CameraBatch.from_cameras(binary.read_file(p, Source(p), size))
    text = read_text(p)
    document = nerf_batch.parse(text, Source(p)) if chosen in (None, "nerf") and text.lstrip()[:1] == "{" else None
    name = chosen if chosen is not None else _api.detect_format(p, nerf_batch.sniff_text(document, text))
    if name == "colmap":
        return colmap.read_batch(text, Source(p), p)
    if name == "nerf":
        return nerf_batch.read_batch(text, Source(p), size, document)
    if hasattr(_api._MODULES[name], "read_batch"):  # parsed straight into arrays (intrinsics_table)
        return _api._MODULES[name].read_batch(text, Source(p), size)
    return CameraBatch.from_cameras(_api._MODULES[name].read(text, Source(p), size))
