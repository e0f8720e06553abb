"""COLMAP sparse models, text or binary: the ``colmap`` format.

Input paths (:func:`load_batch`, and ``load_all`` through it):

- a model folder such as ``sparse/0/``: the binary model when it holds cameras.bin (as
  COLMAP's ``Reconstruction::Read`` prefers it), else the text model; images when it holds
  images.*, else the cameras alone;
- ``cameras.txt`` / ``cameras.bin``: one record per camera, named ``"camera <CAMERA_ID>"``;
- ``images.txt`` / ``images.bin``: one record per image (named by NAME, posed), with the
  intrinsics of the cameras file of the same kind beside it;
- any other ``.txt`` whose first data line is a camera line (or an image list by its header).

Output paths (:func:`save`): a folder (an existing one, or a name without a suffix) gets the
whole model COLMAP opens — cameras, images and an empty points3D (COLMAP's FAQ: known poses
need an empty points3D file), text, or binary with ``binary=True``. Naming ``cameras.txt``,
``images.txt``, ``cameras.bin`` or ``images.bin`` names that model in its folder (a ``.bin``
name writes the binary model); naming ``cameras.txt`` / ``cameras.bin`` for records without
poses writes that file alone, as does any other name. Posed records under any other name are
refused: their model is several files. The files are written all or nothing
(:func:`camcal.formats._io.write_files_atomic`). Ids: a batch read from COLMAP keeps its
IMAGE_IDs and its whole camera table (CAMERA_IDs, unused cameras included); records named
``"camera <ID>"`` keep that CAMERA_ID; other records get ids 1, 2, ... in order, identical
cameras sharing one.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..rotations import quaternion_from_rotation
from . import colmap_binary, colmap_text
from ._io import Source, write_files_atomic
from ._record import Camera
from .colmap_model import MAX_ID, MODELS, NAME, Model, batch_from_model, model_and_params, params_in_model

if TYPE_CHECKING:
    from ._batch import CameraBatch

__all__ = ["claims", "dumps", "load_batch", "read", "save", "sniff"]

SUFFIXES = (".txt", ".bin")
MODEL_FILES = ("cameras.txt", "images.txt", "cameras.bin", "images.bin")
_OTHER_MODEL_FILES = ("rigs", "frames")


def claims(path: Path) -> bool:
    """True for a path only the COLMAP reader opens: a folder or a COLMAP model file name."""
    return path.is_dir() or path.name in MODEL_FILES


# -- reading -----------------------------------------------------------------------------------


def _model_folder(path: Path) -> tuple[Path, Path | None, bool]:
    """(cameras file, images file or None, binary) of a model folder."""
    for binary, suffix in ((True, ".bin"), (False, ".txt")):
        cameras = path / f"cameras{suffix}"
        if cameras.is_file():
            images = path / f"images{suffix}"
            return cameras, images if images.exists() else None, binary
    Source(path).fail(None, "is a directory, and not a COLMAP model folder (no cameras.bin or cameras.txt in it)")


def load_batch(path: Path, image_size: tuple[int, int] | None = None) -> CameraBatch:
    """The :class:`~camcal.formats.CameraBatch` of a COLMAP model folder or file."""
    del image_size  # COLMAP stores the image size of every camera
    if path.is_dir():
        cameras_path, images_path, binary = _model_folder(path)
    elif path.name in ("images.txt", "images.bin"):
        if not path.exists():
            Source(path).fail(None, "no such file")
        binary = path.suffix == ".bin"
        cameras_path, images_path = path.with_name(f"cameras{path.suffix}"), path
        if not cameras_path.is_file():
            Source(path).fail(
                None, f"an {path.name} needs the {cameras_path.name} next to it; {str(cameras_path)!r} does not exist"
            )
    elif path.suffix.lower() == ".bin":
        cameras_path, images_path, binary = path, None, True
    else:
        from ._io import read_text

        return read_batch(read_text(path), Source(path), path)
    allow_empty = path.is_dir()  # a model folder of cameras only has an images file without images
    if binary:
        cameras = colmap_binary.read_cameras_file(cameras_path)
        model = None if images_path is None else colmap_binary.read_images_file(images_path, allow_empty)
        if model is None:
            return batch_from_model(Model(cameras), Source(cameras_path), "camera record", str(cameras_path))
        return batch_from_model(
            Model(cameras, *_image_fields(model)), Source(str(images_path)), "image record", str(cameras_path)
        )
    cameras, camera_token = colmap_text.read_cameras_file(cameras_path)
    found = None if images_path is None else colmap_text.read_images_file(images_path, allow_empty)
    if found is not None:
        assert images_path is not None
        _check_pair(camera_token, found[1], cameras_path, images_path)
    if found is None or found[0] is None:
        return batch_from_model(Model(cameras), Source(cameras_path), "line", str(cameras_path))
    return batch_from_model(
        Model(cameras, *_image_fields(found[0])), Source(str(images_path)), "line", str(cameras_path)
    )


def _image_fields(model: Model) -> tuple[Any, ...]:
    return (model.image_ids, model.quaternions, model.translations, model.camera_ids, model.names, model.where)


def _check_pair(camera_token: str | None, image_token: str | None, cameras: Path, images: Path) -> None:
    if image_token is not None and camera_token is None:
        Source(images).fail(
            None,
            f"was written by camcal with a cameras file (model token {image_token}), but "
            f"{str(cameras)!r} carries none: the pair does not belong together; write the model again",
        )
    if camera_token is not None and image_token is not None and camera_token != image_token:
        Source(images).fail(
            None,
            f"and {str(cameras)!r} come from two different camcal writes (model tokens "
            f"{image_token} and {camera_token}): an interrupted write left a mismatched pair; "
            "write the model again",
        )


def _is_images_text(path: Path, text: str) -> bool:
    if path.name == "images.txt":
        return True
    if path.name == "cameras.txt":
        return False
    first = _first_data_line(text)
    return not _is_camera_line(first) and _is_image_line(first)


def read_batch(text: str, source: Source, path: Path) -> CameraBatch:
    """The batch of cameras.txt or images.txt text (images.txt: with the cameras.txt beside ``path``)."""
    if not _is_images_text(path, text):
        return batch_from_model(Model(colmap_text.parse_cameras(text, source)), source, "line", source.name)
    cameras_path = path.with_name("cameras.txt")
    if not cameras_path.is_file():
        source.fail(None, f"an images.txt needs the cameras.txt next to it; {str(cameras_path)!r} does not exist")
    cameras, camera_token = colmap_text.read_cameras_file(cameras_path)
    model, image_token = colmap_text.parse_images(text.splitlines(keepends=True), source)
    assert model is not None
    _check_pair(camera_token, image_token, cameras_path, path)
    return batch_from_model(Model(cameras, *_image_fields(model)), source, "line", str(cameras_path))


def read(
    text: str, source: Source, image_size: tuple[int, int] | None = None, path: Path | None = None
) -> list[Camera]:
    """The records of cameras.txt or images.txt text: the batch of :func:`read_batch`, as a list."""
    return list(read_batch(text, source, path if path is not None else Path(source.name)))


def _first_data_line(text: str) -> list[str]:
    for line in text[:65536].splitlines():
        if not line.startswith("#") and line.strip():
            return line.split()
    return []


def _is_id(token: str) -> bool:
    return token.isascii() and token.isdigit()


def _is_numbers(tokens: Sequence[str]) -> bool:
    return all(t.isascii() and t and not t.encode().translate(None, b"0123456789+-.eE") for t in tokens)


def _is_camera_line(tokens: list[str]) -> bool:
    return len(tokens) >= 5 and _is_id(tokens[0]) and tokens[1] in MODELS and _is_numbers(tokens[2:])


def _is_image_line(tokens: list[str]) -> bool:
    return len(tokens) >= 10 and _is_id(tokens[0]) and _is_id(tokens[8]) and _is_numbers(tokens[1:8])


def sniff(path: Path, text: str) -> bool:
    """True for cameras.txt / images.txt text (by name, or by the first data line)."""
    if path.name in MODEL_FILES:
        return True
    first = _first_data_line(text)
    return _is_camera_line(first) or (_is_image_line(first) and "Image list" in text[:500])


# -- writing -----------------------------------------------------------------------------------

Table = list[tuple[int, str, int, int, list[float]]]


def _camera_id_of_name(name: str | None) -> int | None:
    if name is None or not name.startswith("camera "):
        return None
    token = name[len("camera ") :]
    return int(token) if _is_id(token) and len(token) <= 10 and int(token) <= MAX_ID else None


def _table_from_records(records: Sequence[Camera], source: Source) -> tuple[Table, list[int]]:
    """The camera table and each record's CAMERA_ID: ``"camera <ID>"`` names keep their id
    (when every record has one, all distinct); otherwise identical cameras share ids 1, 2, ..."""
    rows = [
        model_and_params(c, source, f"camera {i} ({c.name!r})" if c.name else f"camera {i}")
        for i, c in enumerate(records)
    ]
    named = [_camera_id_of_name(c.name) for c in records]
    known = [i for i in named if i is not None]
    if len(known) == len(named) and len(set(known)) == len(known) and not any(c.has_pose for c in records):
        table = [
            (i, m, int(c.intrinsics.width), int(c.intrinsics.height), p)
            for i, c, (m, p) in zip(known, records, rows, strict=True)
        ]
        return table, known
    table = []
    ids: dict[tuple[Any, ...], int] = {}
    assigned = []
    for c, (model, params) in zip(records, rows, strict=True):
        key = (model, int(c.intrinsics.width), int(c.intrinsics.height), tuple(params))
        if key not in ids:
            ids[key] = len(ids) + 1
            table.append((ids[key], model, key[1], key[2], params))
        assigned.append(ids[key])
    return table, assigned


def _table_from_batch(batch: CameraBatch, source: Source) -> tuple[Table, np.ndarray]:
    """The batch's own camera table (its group ids, unused groups too) and each entry's id."""
    assert batch.group_ids is not None
    assert batch.group_intrinsics is not None
    table = []
    for g, camera_id in enumerate(batch.group_ids.tolist()):
        record = batch.group(g)
        kept = None if batch.group_models is None else batch.group_models[g]
        params_kept = None if kept is None else params_in_model(kept, record)
        if kept is not None and params_kept is not None:
            model, params = kept, params_kept  # the file's own model, where it still holds the camera
        else:
            model, params = model_and_params(record, source, f"camera {camera_id}")
        table.append((int(camera_id), model, int(record.intrinsics.width), int(record.intrinsics.height), params))
    return table, batch.group_ids[batch.groups]


def _names(names: Sequence[str | None], source: Source) -> list[str]:
    out = []
    for index, name in enumerate(names):
        name = name if name is not None else f"image_{index + 1}"
        if not name.strip() or name != name.strip() or not name.isprintable() or "\0" in name:
            source.fail(
                None,
                f"image name {name[:60]!r} cannot be written in a COLMAP model "
                "(empty, surrounding spaces or control characters)",
            )
        try:
            name.encode("utf-8")
        except UnicodeEncodeError:
            source.fail(None, f"image name {name[:60]!r} is not encodable as UTF-8")
        out.append(name)
    return out


def _contents(
    cameras: Sequence[Camera] | CameraBatch, binary: bool, with_images: bool, source: Source
) -> tuple[bytes, bytes | None, bytes | None]:
    """(cameras, images, points3D) file contents; images and points3D only ``with_images``."""
    from ._batch import CameraBatch

    batch = cameras if isinstance(cameras, CameraBatch) else None
    records = None if batch is not None else list(cameras)
    if batch is not None and batch.group_ids is not None and batch.group_intrinsics is not None:
        table, camera_ids = _table_from_batch(batch, source)
    else:
        records = records if records is not None else list(batch)  # type: ignore[arg-type]
        table, assigned = _table_from_records(records, source)
        camera_ids = np.array(assigned, dtype=np.int64)
    if not with_images:
        if binary:
            return colmap_binary.cameras_binary(table), None, None
        rows = colmap_text.camera_rows(table)
        return colmap_text.cameras_text(rows, len(table), colmap_text.model_token(rows, "")), None, None
    if not _any_posed(cameras):  # a model of cameras only: no images, no points
        R, t, names = np.zeros((0, 3, 3)), np.zeros((0, 3)), []
        image_ids = camera_ids = np.zeros(0, dtype=np.int64)
    elif batch is not None:
        if batch.rotations is None or batch.translations is None:
            source.fail(None, "the batch has no poses for images of a COLMAP model")
        R, t, names = batch.rotations, batch.translations, list(batch.names)  # type: ignore[arg-type]
        image_ids = batch.ids if batch.ids is not None and batch.source_format == NAME else np.arange(1, len(batch) + 1)
    else:
        assert records is not None
        unposed = [i for i, c in enumerate(records) if not c.has_pose]
        if unposed:
            i = unposed[0]
            source.fail(None, f"camera {i} ({records[i].name!r}) has no pose for the images of a COLMAP model")
        R = np.stack([c.rotation for c in records])  # type: ignore[misc]
        t = np.stack([c.translation for c in records])  # type: ignore[misc]
        names = [c.name for c in records]
        image_ids = np.arange(1, len(records) + 1)
    kept = batch.quaternions if batch is not None and batch.source_format == NAME else None
    # a COLMAP batch writes the file's own digits back unchanged
    q = (
        kept
        if kept is not None
        else (np.asarray(quaternion_from_rotation(np.asarray(R))) if len(R) else np.zeros((0, 4)))
    )
    written = _names(names, source)
    image_ids = np.asarray(image_ids, dtype=np.int64)
    t = np.asarray(t)
    if binary:
        return (
            colmap_binary.cameras_binary(table),
            colmap_binary.images_binary(image_ids, q, t, camera_ids, written),
            colmap_binary.points3d_binary(),
        )
    rows = colmap_text.camera_rows(table)
    lines = colmap_text.image_rows(image_ids, q, t, camera_ids, written)
    token = colmap_text.model_token(rows, lines)
    return (
        colmap_text.cameras_text(rows, len(table), token),
        colmap_text.images_text(lines, len(written), token),
        colmap_text.points3d_text(),
    )


def dumps(cameras: Sequence[Camera], path: Path | None) -> str:
    """cameras.txt text of ``cameras`` (what ``convert --to colmap`` prints without -o)."""
    data, _, _ = _contents(cameras, False, False, Source(path if path is not None else "the output"))
    return data.decode("utf-8")


def _any_posed(cameras: Sequence[Camera] | CameraBatch) -> bool:
    from ._batch import CameraBatch

    if isinstance(cameras, CameraBatch):
        return cameras.rotations is not None
    return any(c.has_pose for c in cameras)


def save(
    cameras: Sequence[Camera] | CameraBatch,
    path: str | Path,
    *,
    binary: bool | None = None,
    overwrite: bool | None = None,
) -> list[Path]:
    """Write a COLMAP model (or one cameras file) to ``path``, all or nothing; returns the files.

    ``binary``: None picks from the name (``.bin`` → binary, else text). ``overwrite``: True
    replaces existing files; False refuses any that exists (the CLI without ``--force``);
    None (the library default) replaces the named file and refuses to replace the files
    beside it that were not named. Always refused: a folder that holds COLMAP 4's rigs/frames
    files (COLMAP would pair them with the new images) or the model of the other kind
    (COLMAP reads binary in preference to text).

    >>> import os, tempfile, numpy as np
    >>> from camcal import Intrinsics
    >>> image = Camera(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), None, np.eye(3), np.zeros(3), "a.png")
    >>> folder = os.path.join(tempfile.mkdtemp(), "sparse")
    >>> [p.name for p in save([image], folder, binary=True)]
    ['images.bin', 'points3D.bin', 'cameras.bin']
    """
    p = Path(path)
    source = Source(p)
    posed = _any_posed(cameras)
    folder_target = p.is_dir() or (p.suffix == "" and not p.exists())
    if folder_target:
        folder, named = p, None
        kind_binary = bool(binary)
    else:
        folder, named = (p.parent if str(p.parent) else Path(".")), p
        by_name = p.suffix.lower() == ".bin"
        if binary is not None and binary != by_name:
            source.fail(
                None,
                f"the {'binary' if binary else 'text'} model was asked for, but the name {p.name!r} names "
                f"the {'binary' if by_name else 'text'} one ('.bin' for the binary model, '.txt' for the text model)",
            )
        kind_binary = by_name
    suffix = ".bin" if kind_binary else ".txt"
    model_name = p.name in MODEL_FILES
    if named is not None and not model_name and posed:
        source.fail(
            None,
            "posed cameras make a COLMAP model of several files (cameras, images, points3D); "
            "give its folder (e.g. sparse/0) or name cameras"
            f"{suffix} / images{suffix} in it",
        )
    if named is not None and p.name.startswith("images") and model_name and not posed:
        source.fail(None, "every record needs a pose to write images" + suffix)
    whole_model = folder_target or posed
    if whole_model:
        if named is not None and not model_name:
            source.fail(None, "a COLMAP model is named by its folder")
        targets = [folder / f"cameras{suffix}", folder / f"images{suffix}", folder / f"points3D{suffix}"]
        _refuse_foreign_files(folder, suffix, source)
    else:
        targets = [p]
    if folder_target and not p.exists() and not (p.parent if str(p.parent) else Path(".")).is_dir():
        source.fail(None, f"cannot be written: folder {str(p.parent)!r} does not exist")
    for target in targets:
        if not target.exists():
            continue
        if overwrite is False or (overwrite is None and named is not None and target != named):
            what = "exists" if target == named or named is None else f"exists beside {p.name!r} and was not named"
            Source(target).fail(
                None,
                f"{what}; writing the model would replace it (pass overwrite=True, or --force on the command line)",
            )
    camera_bytes, image_bytes, point_bytes = _contents(cameras, kind_binary, whole_model, source)
    files = {targets[0]: camera_bytes}
    if whole_model:
        assert image_bytes is not None
        assert point_bytes is not None
        # images and points3D first, cameras last: a crash in between leaves a new images file
        # with the old cameras file, which the write token (text) or CAMERA_IDs reveal
        files = {targets[1]: image_bytes, targets[2]: point_bytes, targets[0]: camera_bytes}
    if folder_target and not p.exists():
        try:
            p.mkdir()
        except OSError as error:
            source.fail(None, f"cannot create the model folder: {error.strerror or error}")
    write_files_atomic(files)
    return list(files)


def _refuse_foreign_files(folder: Path, suffix: str, source: Source) -> None:
    other = ".txt" if suffix == ".bin" else ".bin"
    for stem in _OTHER_MODEL_FILES:
        for ending in (".txt", ".bin"):
            if (folder / f"{stem}{ending}").exists():
                source.fail(
                    None,
                    f"folder {str(folder)!r} holds {stem}{ending} of a COLMAP 4 model, which COLMAP "
                    "would pair with the new images; write to an empty folder",
                )
    for stem in ("cameras", "images", "points3D"):
        if (folder / f"{stem}{other}").exists():
            kind = "binary" if other == ".bin" else "text"
            source.fail(
                None,
                f"folder {str(folder)!r} holds a {kind} model ({stem}{other}); COLMAP would read "
                "one and ignore the other: write to an empty folder, or the same kind",
            )
