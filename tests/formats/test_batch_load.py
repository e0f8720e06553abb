"""Datasets as batches: load_batch is load_all's parser as arrays, and CameraBatch's matrices
are the per-camera matrices, in one call."""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import camcal
from camcal import CamcalError, Intrinsics, formats, load_batch
from camcal.formats import Camera, CameraBatch, Distortion, DistortionIgnoredWarning
from camcal.rotations import rotation_from_rvec

FIXTURES = Path(__file__).parent / "fixtures"
REAL = Path(__file__).resolve().parents[2] / ".." / "shared" / "real-calibrations"


def every_fixture() -> list[Path]:
    paths = [p for p in sorted(FIXTURES.rglob("*")) if p.is_file() and p.suffix in (".txt", ".json", ".yml", ".yaml",
                                                                                     ".xml", ".bin")]
    paths = [p for p in paths if p.name not in ("points3D.txt", "rigs.txt", "frames.txt", "points3D.bin",
                                                "rigs.bin", "frames.bin")]
    if REAL.is_dir():
        paths += [p for p in sorted(REAL.rglob("*")) if p.is_file() and "unsupported" not in p.parts
                  and p.suffix != ".md"]
    return [*paths, FIXTURES / "colmap_model_text", FIXTURES / "colmap_model_bin"]


def identical(a: Camera, b: Camera) -> None:
    for field in ("fx", "fy", "cx", "cy", "width", "height", "skew"):
        x, y = getattr(a.intrinsics, field), getattr(b.intrinsics, field)
        assert type(x) is type(y), (field, x, y)
        assert x == y, (field, x, y)
    assert a.distortion == b.distortion
    assert a.has_pose == b.has_pose
    assert a.name == b.name
    assert a.source_format == b.source_format
    if a.has_pose:
        assert np.array_equal(a.rotation, b.rotation)
        assert np.array_equal(a.translation, b.translation)


@pytest.mark.parametrize("path", every_fixture(), ids=lambda p: p.name if FIXTURES in p.parents else
                         f"real/{p.parent.name}/{p.name}")
def test_load_batch_agrees_with_load_all_exactly(path):
    size = (800, 800)
    try:
        records = formats.load_all(path, image_size=size)
    except CamcalError as error:
        expected = str(error)
        with pytest.raises(CamcalError) as caught:
            load_batch(path, image_size=size)
        assert str(caught.value) == expected
        return
    if len({record.has_pose for record in records}) == 2:  # a batch is posed or not: refused by name
        with pytest.raises(CamcalError, match="posed cameras or unposed ones"):
            load_batch(path, image_size=size)
        return
    batch = load_batch(path, image_size=size)
    assert len(batch) == len(records)
    for a, b in zip(batch, records, strict=True):
        identical(a, b)
    identical(batch[-1], records[-1])


def nerf_document(frames: int, per_frame: bool = False) -> dict:
    rng = np.random.default_rng(frames)
    out = {"w": 640, "h": 480, "fl_x": 500.0, "fl_y": 505.5, "cx": 321.25, "cy": 239.0, "k1": -0.01,
           "camera_model": "OPENCV", "frames": []}
    for i in range(frames):
        R = rotation_from_rvec(rng.uniform(-2, 2, 3))
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, rng.uniform(-3, 3, 3)
        frame = {"file_path": f"images/{i:04d}.png", "transform_matrix": T.tolist()}
        if per_frame and i % 2:
            frame["fl_x"] = 600.0
        out["frames"].append(frame)
    return out


@pytest.mark.parametrize("per_frame", [False, True])
def test_nerf_batch_is_the_record_reader(tmp_path, per_frame):
    path = tmp_path / "transforms.json"
    path.write_text(json.dumps(nerf_document(30, per_frame)))
    batch = load_batch(path)
    for a, b in zip(batch, formats.load_all(path), strict=True):
        identical(a, b)
    assert len(batch.distortions) == 1


@pytest.mark.parametrize(("change", "message"), [
    (lambda d: d["frames"][7].update(transform_matrix=[[1, 0, 0, 0]] * 4), "frames\\[7\\]"),
    (lambda d: d["frames"][3]["transform_matrix"][1].__setitem__(2, True), "frames\\[3\\]"),
    (lambda d: d["frames"][5]["transform_matrix"].pop(), "frames\\[5\\]"),
    (lambda d: d["frames"][2].update(file_path=7), "file_path"),
    (lambda d: d.update(fl_x=-1.0), "fx must be positive"),
])
def test_nerf_batch_errors_are_the_record_readers(tmp_path, change, message):
    document = nerf_document(10)
    change(document)
    path = tmp_path / "transforms.json"
    path.write_text(json.dumps(document))
    try:
        records = formats.load_all(path)
    except CamcalError as error:
        expected = str(error)
        with pytest.raises(CamcalError) as caught:
            load_batch(path)
        assert str(caught.value) == expected
        assert message is not None
        assert re.search(message, expected)
        return
    for a, b in zip(load_batch(path), records, strict=True):
        identical(a, b)


# -- the CameraBatch record ---------------------------------------------------------------------

@st.composite
def batches(draw):
    n = draw(st.integers(1, 12))
    floats = st.floats(1.0, 5000.0)
    K = Intrinsics(np.array(draw(st.lists(floats, min_size=n, max_size=n))),
                   np.array(draw(st.lists(floats, min_size=n, max_size=n))),
                   np.array(draw(st.lists(st.floats(-100, 3000), min_size=n, max_size=n))),
                   np.array(draw(st.lists(st.floats(-100, 3000), min_size=n, max_size=n))),
                   np.array(draw(st.lists(st.integers(1, 4000), min_size=n, max_size=n))),
                   np.array(draw(st.lists(st.integers(1, 4000), min_size=n, max_size=n))))
    R = np.stack([rotation_from_rvec(np.array(draw(st.lists(st.floats(-3, 3), min_size=3, max_size=3))))
                  for _ in range(n)])
    t = np.array(draw(st.lists(st.lists(st.floats(-100, 100), min_size=3, max_size=3), min_size=n, max_size=n)))
    distortions = (None, Distortion("plumb_bob", (-0.1, 0.01, 0.0, 0.0, 0.0)))
    groups = np.array(draw(st.lists(st.integers(0, 1), min_size=n, max_size=n)))
    return CameraBatch(K, R, t, tuple(f"{i}.png" for i in range(n)), distortions, groups)


APIS = ["opengl", "vulkan", "direct3d", "metal", "webgpu"]


@given(batch=batches(), near=st.floats(0.01, 1.0), api=st.sampled_from(APIS))
@settings(max_examples=40, deadline=None)
def test_batch_matrices_are_the_per_camera_matrices(batch, near, api):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DistortionIgnoredWarning)
        P = batch.projection(near, 1e3, api=api)
        M = batch.view_projection(near, 1e3, api=api)
        assert P.shape == M.shape == (len(batch), 4, 4)
        for i, camera in enumerate(batch):
            np.testing.assert_array_equal(P[i], camera.projection(near, 1e3, api=api))
            np.testing.assert_allclose(M[i], camera.view_projection(near, 1e3, api=api), rtol=1e-15, atol=1e-12)


def test_batch_warns_once_with_the_count():
    K = Intrinsics(np.full(4, 500.0), np.full(4, 500.0), np.full(4, 319.5), np.full(4, 239.5), np.full(4, 640),
                   np.full(4, 480))
    batch = CameraBatch(K, distortions=(None, Distortion("plumb_bob", (-0.1, 0, 0, 0, 0))), groups=[0, 1, 1, 0])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        batch.projection(0.1, 10.0)
    assert len(caught) == 1
    assert "2 of 4 cameras have lens distortion" in str(caught[0].message)
    assert batch.is_distorted.tolist() == [False, True, True, False]
    with pytest.raises(CamcalError, match="has no poses"):
        batch.view_projection(0.1, 10.0)


def test_indexing_iteration_and_len():
    batch = load_batch(FIXTURES / "colmap_model_text")
    assert len(batch) == 3
    assert isinstance(batch[0], Camera)
    assert batch[-1].name == batch.names[2]
    sub = batch[1:]
    assert isinstance(sub, CameraBatch)
    assert len(sub) == 2
    assert sub.ids.tolist() == batch.ids[1:].tolist()
    assert sub.group_ids.tolist() == batch.group_ids.tolist()  # the camera table stays whole
    assert [c.name for c in batch[np.array([2, 0])]] == [batch.names[2], batch.names[0]]
    assert [c.name for c in batch[batch.ids > 5]] == list(batch.names[1:])
    assert [c.name for c in batch] == list(batch.names)
    with pytest.raises(CamcalError, match="out of range"):
        batch[3]
    with pytest.raises(CamcalError, match="cannot index"):
        batch["a"]
    assert camcal.CameraBatch is CameraBatch
    assert repr(batch).startswith("CameraBatch(3 cameras, 3 groups, posed")


def test_constructor_checks_name_the_element():
    K = Intrinsics(np.full(2, 500.0), np.full(2, 500.0), np.zeros(2), np.zeros(2), np.full(2, 64), np.full(2, 48))
    with pytest.raises(CamcalError, match=r"rotations\[1\]"):
        CameraBatch(K, np.stack([np.eye(3), 2 * np.eye(3)]), np.zeros((2, 3)))
    with pytest.raises(CamcalError, match=r"translations must be finite; got translations\[0, 0\] = nan"):
        CameraBatch(K, np.stack([np.eye(3)] * 2), np.array([[np.nan, 0, 0], [0, 0, 0]]))
    with pytest.raises(CamcalError, match=r"rotations must have shape \(2, 3, 3\); got shape \(1, 3, 3\)"):
        CameraBatch(K, np.eye(3)[None], np.zeros((2, 3)))
    with pytest.raises(CamcalError, match=r"near must have shape \(2,\); got shape \(3,\)"):
        CameraBatch(K, near=[1.0, 2.0, 3.0], far=[4.0, 5.0])
    with pytest.raises(CamcalError, match="must have 2 entries"):
        CameraBatch(K, names=("a",))
    with pytest.raises(CamcalError, match=r"groups\[1\] = 5"):
        CameraBatch(K, distortions=(None, None), groups=[0, 5])
    with pytest.raises(CamcalError, match="intrinsics must be a camcal.Intrinsics; got ndarray"):
        CameraBatch(np.eye(3))
    with pytest.raises(CamcalError, match="posed cameras or unposed"):
        CameraBatch.from_cameras([Camera(Intrinsics(1.0, 1.0, 0.0, 0.0, 2, 2)),
                                  Camera(Intrinsics(1.0, 1.0, 0.0, 0.0, 2, 2), None, np.eye(3), np.zeros(3))])


@pytest.mark.parametrize(("near", "far", "message"), [
    ([0.5, -1.0], [2.0, 3.0], r"near must be positive and finite; got near\[1\] = -1\.0"),
    ([0.5, 1.0], [2.0, 0.5], r"far must be greater than near .*; got far\[1\] = 0\.5"),
    ([0.5, 1.0], [np.inf, 3.0], r"far must be finite \(a scene's depth bound\); got far\[0\] = inf"),
    ([0.5, np.nan], [2.0, 3.0], r"near must be positive and finite; got near\[1\] = nan"),
    ([True, True], [2.0, 3.0], r"near must be a number; got \[True, True\] \(a boolean is not a number\)"),
])
def test_scene_bounds_follow_one_rule_in_records_and_batches(near, far, message):
    """0 < near < far < inf and numbers (a boolean is not one), named by element in a batch
    and by name in a record (camcal._checks.check_scene_bounds)."""
    K = Intrinsics(np.full(2, 500.0), np.full(2, 500.0), np.zeros(2), np.zeros(2), np.full(2, 64), np.full(2, 48))
    with pytest.raises(CamcalError, match=message):
        CameraBatch(K, near=near, far=far)
    k = Intrinsics(500.0, 500.0, 0.0, 0.0, 64, 48)
    first_bad = 0 if r"\[0\]" in message else 1
    record_message = message.replace(rf"\[{first_bad}\]", "").split("; got")[0]
    with pytest.raises(CamcalError, match=record_message):
        Camera(k, near=near[first_bad], far=far[first_bad])
    assert Camera(k, near=1, far=2).near == 1.0
    with pytest.raises(CamcalError, match="near and far must be given together"):
        Camera(k, near=1.0)


def test_a_batch_from_records_writes_and_reads_back(tmp_path):
    records = formats.load_all(FIXTURES / "colmap_sparse" / "images.txt")
    batch = CameraBatch.from_cameras(records)
    formats.save(batch, tmp_path / "transforms.json")
    for a, b in zip(formats.load_all(tmp_path / "transforms.json"), records, strict=True):
        np.testing.assert_allclose(a.rotation, b.rotation, atol=1e-12)


@pytest.mark.parametrize("path", every_fixture(), ids=lambda p: p.name if FIXTURES in p.parents else
                         f"real/{p.parent.name}/{p.name}")
def test_batch_describe_is_describe_per_record(path):
    try:
        batch = load_batch(path, image_size=(800, 800))
    except CamcalError:
        return
    assert batch.describe() == [formats.describe(c) for c in batch]


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.integers(0, 2),  # which of three cameras (shared intrinsics, some distorted)
            st.lists(st.floats(-1e6, 1e6), min_size=3, max_size=3),
            st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
        ),
        min_size=1,
        max_size=12,
    )
)
def test_batch_describe_equals_describe_per_record_bit_for_bit(entries):
    """describe() of a batch (intrinsic part once per distinct camera, camera centres as one
    array) is what describe() gives record by record, camera centres to the last bit."""
    from camcal.rotations import rotation_from_rvec

    lenses = [
        (Intrinsics(500.0, 510.0, 319.5, 239.5, 640, 480), None),
        (Intrinsics(900.0, 900.0, 600.0, 400.0, 1200, 800, 0.5), Distortion("plumb_bob", (0.1, -0.01, 0.0, 0.0, 0.0))),
        (Intrinsics(500.0, 510.0, 319.5, 239.5, 640, 480), Distortion("plumb_bob", (0.0,) * 5)),
    ]
    cameras = [
        Camera(
            lenses[k][0],
            lenses[k][1],
            rotation=np.asarray(rotation_from_rvec(np.array(r))),
            translation=np.array(t),
            name=f"image {i}",
        )
        for i, (k, t, r) in enumerate(entries)
    ]
    batch = CameraBatch.from_cameras(cameras)
    assert repr(batch.describe()) == repr([formats.describe(c) for c in cameras])  # repr: -0.0 is not 0.0
