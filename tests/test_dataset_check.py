"""camcal.check_dataset on synthetic datasets: cameras on a sphere looking at its centre, clean
and corrupted in each way of issue 13. Every corruption is detected and named, and applying
the proposed reading restores the original poses within 1e-9."""

from __future__ import annotations

import json

import numpy as np
import pytest
from dataset_rigs import angle_to, corrupt, scene_points, sphere_rig
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from camcal import CamcalError, Camera, DatasetReport, Intrinsics, check_dataset
from camcal.dataset_check import FINDING_KINDS, READINGS

MISTAKES = ("inverted", "opengl_axes", "inverted_opengl", "extrinsics_as_opengl_pose", "y_flip")

rigs = st.fixed_dictionaries({
    "count": st.integers(6, 40),
    "radius": st.floats(1e-2, 1e4),
    "offset": st.tuples(*[st.floats(-3, 3)] * 3),
    "seed": st.integers(0, 2**32 - 1),
    "focal": st.floats(0.6, 1.5),
    "size": st.sampled_from([(640, 480), (1920, 1080), (1080, 1920), (801, 601), (64, 64)]),
})


# Where the scene must sit for each mistake to be told from its look-alike: a y flip mirrors
# the rig about y = 0; `inverted` and `extrinsics_as_opengl_pose` give rigs that differ by a
# rotation of the world about x, so a scene on the x axis cannot tell them apart (reported as
# a tie, tested below).
SHIFT = {"y_flip": (0.0, 4.0, 0.0), "inverted": (0.0, 2.0, 2.0), "extrinsics_as_opengl_pose": (0.0, 2.0, 2.0)}


def _build(spec: dict, mistake: str | None = None):
    radius = spec["radius"]
    centre = (np.array(spec["offset"]) + SHIFT.get(mistake, 0.0)) * radius
    width, height = spec["size"]
    return sphere_rig(spec["count"], radius, centre, spec["seed"], width, height, spec["focal"]), centre, radius


def _assert_same_poses(fixed, original):
    for a, b in zip(fixed, original, strict=True):
        scale = max(1.0, float(np.linalg.norm(b.translation)))
        assert np.abs(a.rotation - b.rotation).max() <= 1e-9
        assert np.abs(a.translation - b.translation).max() <= 1e-9 * scale


@settings(max_examples=60)
@given(spec=rigs, with_points=st.booleans())
def test_a_clean_dataset_reports_nothing(spec, with_points):
    cameras, centre, radius = _build(spec)
    points = scene_points(500, 0.3 * radius, centre, spec["seed"]) if with_points else None
    report = check_dataset(cameras, points)
    assert report.clean, report.text()
    assert report.findings == ()
    assert not report.fixable
    json.dumps(report.to_dict(), allow_nan=False)


@pytest.mark.parametrize("mistake", MISTAKES)
@settings(max_examples=25)
@given(spec=rigs, with_points=st.booleans(), data=st.data())
def test_each_corruption_of_some_cameras_is_named_and_fixed(mistake, spec, with_points, data):
    cameras, centre, radius = _build(spec, mistake)
    n = len(cameras)
    chosen = data.draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=(n - 1) // 2, unique=True))
    corrupted = [corrupt(c, mistake) if k in chosen else c for k, c in enumerate(cameras)]
    # each corrupted camera really looks away (its axis far from the scene centre)
    assume(all(angle_to(corrupted[k], centre) > 75 for k in chosen))
    points = scene_points(500, 0.3 * radius, centre, spec["seed"]) if with_points else None
    report = check_dataset(corrupted, points)
    away = [f for f in report.findings if f.kind == "looks_away"]
    assert len(away) == 1, report.text()
    finding = away[0]
    assert sorted(finding.indices) == sorted(chosen)
    assert set(finding.cameras) == {cameras[k].name for k in chosen}
    assert finding.fix == mistake, report.text()
    best = finding.readings[0]
    assert best.name == mistake
    assert len(best.fixes) == len(chosen)
    assert [f.kind for f in report.findings] == ["looks_away"], report.text()
    fixed = report.fixed_cameras()
    _assert_same_poses(fixed, cameras)
    assert check_dataset(fixed, points).clean


@pytest.mark.parametrize("mistake", MISTAKES)
@settings(max_examples=25)
@given(spec=rigs, with_points=st.booleans())
def test_each_corruption_of_every_camera_is_named_and_fixed(mistake, spec, with_points):
    if mistake == "y_flip":
        # a y flip of every camera is the mirror image of a consistent rig: only the points show it
        with_points = True
    cameras, centre, radius = _build(spec, mistake)
    corrupted = [corrupt(c, mistake) for c in cameras]
    away = {k for k, c in enumerate(corrupted) if angle_to(c, centre) > 75}
    assume(len(away) > len(cameras) / 2)        # most of the corrupted cameras really look away
    points = scene_points(500, 0.3 * radius, centre, spec["seed"]) if with_points else None
    report = check_dataset(corrupted, points)
    finding = next(f for f in report.findings if f.kind == "looks_away")
    if mistake in ("inverted", "extrinsics_as_opengl_pose") and not with_points:
        # the two readings give rigs that differ by a rotation of the whole world: a tie
        assert finding.fix is None, report.text()
        assert "inverted" in finding.summary
        assert "extrinsics_as_opengl_pose" in finding.summary
        return
    assert away <= set(finding.indices), report.text()
    assert finding.fix == mistake, report.text()
    assert len(finding.fix_indices) == len(cameras)
    fixed = report.fixed_cameras()
    _assert_same_poses(fixed, cameras)
    assert check_dataset(fixed, points).clean


@pytest.mark.parametrize("every_camera", [False, True])
def test_a_scene_at_the_origin_cannot_tell_inverted_from_extrinsics_as_opengl_pose(every_camera):
    cameras = sphere_rig(16, 3.0, np.zeros(3), seed=8)
    chosen = range(16) if every_camera else (3, 7)
    wrong = [corrupt(c, "extrinsics_as_opengl_pose") if k in chosen else c for k, c in enumerate(cameras)]
    finding = check_dataset(wrong).findings[0]
    assert finding.kind == "looks_away"
    assert finding.fix is None
    assert "inverted" in finding.summary
    assert "extrinsics_as_opengl_pose" in finding.summary
    assert "both explain them" in finding.summary


def test_the_report_counts_what_each_reading_fixes():
    cameras = sphere_rig(20, 3.0, np.zeros(3), seed=4)
    mixed = list(cameras)
    for k in (1, 5, 9):
        mixed[k] = corrupt(cameras[k], "inverted")
    for k in (2, 12):
        mixed[k] = corrupt(cameras[k], "opengl_axes")
    report = check_dataset(mixed)
    finding = report.findings[0]
    assert finding.kind == "looks_away"
    assert sorted(finding.indices) == [1, 2, 5, 9, 12]
    fixes = {r.name: set(r.fixes) for r in finding.readings}
    assert fixes["inverted"] >= {cameras[k].name for k in (1, 5, 9)}
    assert fixes["opengl_axes"] >= {cameras[k].name for k in (2, 12)}
    assert all(len(f) < 5 for f in fixes.values())
    assert finding.fix is None      # no one reading explains all five
    assert f"fixes {len(fixes['inverted'])} of 5" in report.text()
    with pytest.raises(CamcalError, match="nothing to fix"):
        report.fixed_cameras()


@given(count=st.integers(5, 30), seed=st.integers(0, 2**32 - 1), factor=st.floats(1.2, 5.0),
       jitter=st.floats(0, 2e-3), parameter=st.sampled_from(["fx", "fy", "cx", "cy"]))
def test_an_outlier_intrinsic_is_named(count, seed, factor, jitter, parameter):
    rng = np.random.default_rng(seed)
    cameras = []
    for k in range(count):
        j = 1 + jitter * rng.standard_normal(4)
        cameras.append(Camera(Intrinsics(800 * j[0], 800 * j[1], 319.5 * j[2], 239.5 * j[3], 640, 480),
                              name=f"cam{k}"))
    bad = int(rng.integers(count))
    K = cameras[bad].intrinsics
    values = {"fx": K.fx, "fy": K.fy, "cx": K.cx, "cy": K.cy}
    if parameter in ("fx", "fy"):
        values[parameter] *= factor                        # 20 % to 400 % off
    else:
        size = 640 if parameter == "cx" else 480
        values[parameter] += ((factor - 1) / 10 + 0.06) * size    # 8 % to 46 % of the image off
    cameras[bad] = Camera(Intrinsics(values["fx"], values["fy"], values["cx"], values["cy"], 640, 480),
                          name=f"cam{bad}")
    report = check_dataset(cameras)
    kinds = [f.kind for f in report.findings if f.kind != "image_size"]
    assert kinds == ["outlier_intrinsics"], report.text()
    assert report.findings[0].indices == (bad,)
    assert parameter in report.findings[0].evidence["parameters"]


def test_identical_intrinsics_and_small_spread_are_not_outliers():
    cameras = [Camera(Intrinsics(800 + k * 0.5, 800 + k * 0.5, 319.5, 239.5, 640, 480)) for k in range(12)]
    assert check_dataset(cameras).clean


def test_duplicate_poses_are_grouped():
    cameras = sphere_rig(10, 2.0, np.zeros(3), seed=1)
    cameras += [Camera(cameras[3].intrinsics, None, cameras[3].rotation, cameras[3].translation, "copy_of_3"),
                Camera(cameras[7].intrinsics, None, cameras[7].rotation, cameras[7].translation, "copy_of_7")]
    report = check_dataset(cameras)
    assert [f.kind for f in report.findings] == ["duplicate_poses"]
    groups = sorted(sorted(g) for g in report.findings[0].evidence["groups"])
    assert groups == [["copy_of_3", cameras[3].name], ["copy_of_7", cameras[7].name]]


def test_a_rotation_accepted_but_not_orthonormal_is_reported():
    cameras = sphere_rig(8, 2.0, np.zeros(3), seed=2)
    R = np.asarray(cameras[4].rotation) * (1 + 4e-6)      # within camcal's 1e-5 acceptance
    cameras[4] = Camera(cameras[4].intrinsics, None, R, cameras[4].translation, "scaled")
    report = check_dataset(cameras)
    assert [f.kind for f in report.findings] == ["non_rigid_rotation"]
    assert report.findings[0].cameras == ("scaled",)


@given(width=st.integers(2, 8000), height=st.integers(2, 8000), count=st.integers(1, 6))
def test_principal_point_of_the_other_pixel_convention(width, height, count):
    # W/2, H/2 in an OpenCV-convention file: the corner convention's centre
    ros = [Camera(Intrinsics(1000.0, 1000.0, width / 2, height / 2, width, height), name=f"c{k}",
                  source_format="ros") for k in range(count)]
    report = check_dataset(ros)
    assert [f.kind for f in report.findings] == ["pixel_convention"]
    assert report.findings[0].fix == "corner_principal_point"
    fixed = report.fixed_cameras()
    assert all(c.intrinsics.cx == (width - 1) / 2 and c.intrinsics.cy == (height - 1) / 2 for c in fixed)
    assert check_dataset(fixed).clean
    # (W-1)/2 stored in a corner-convention file (COLMAP) is W/2 - 1 in the record
    colmap = [Camera(Intrinsics(1000.0, 1000.0, width / 2 - 1, height / 2 - 1, width, height),
                     source_format="colmap") for _ in range(count)]
    report = check_dataset(colmap)
    assert [f.kind for f in report.findings] == ["pixel_convention"]
    assert report.findings[0].fix == "opencv_principal_point"
    assert all(c.intrinsics.cx == (width - 1) / 2 for c in report.fixed_cameras())
    # the file's own centre is fine in both
    assert check_dataset([Camera(Intrinsics(1000.0, 1000.0, (width - 1) / 2, (height - 1) / 2, width, height),
                                 source_format=f) for f in ("ros", "colmap", "nerf")]).clean


@pytest.mark.parametrize(("cx", "cy", "reason"), [
    (700.0, 239.5, "outside"), (319.5, -3.0, "outside"),
    (239.5, 319.5, "swapped"), (639.5, 479.5, "scaled"), (159.5, 119.5, "scaled")])
def test_image_size_that_disagrees_with_the_intrinsics(cx, cy, reason):
    report = check_dataset([Camera(Intrinsics(500.0, 500.0, cx, cy, 640, 480), name="cam")])
    assert [f.kind for f in report.findings] == ["image_size"]
    assert report.findings[0].evidence["reason"] == reason


def test_report_shape_and_text():
    cameras = sphere_rig(6, 2.0, np.zeros(3), seed=3)
    cameras[0] = corrupt(cameras[0], "opengl_axes")
    report = check_dataset(cameras)
    assert isinstance(report, DatasetReport)
    assert {f.kind for f in report.findings} <= set(FINDING_KINDS)
    assert all(r.name in READINGS for f in report.findings for r in f.readings)
    text = report.text()
    assert "looks_away" in text
    assert "opengl_axes" in text
    assert "--fix applies it" in text
    json.dumps(report.to_dict(), allow_nan=False)


def test_notes_when_the_scene_cannot_be_found():
    K = Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    two = sphere_rig(2, 2.0, np.zeros(3), seed=5)
    assert any("at least 3" in note for note in check_dataset(two).notes)
    # an inside-out capture: cameras at the origin looking outward in every direction
    from dataset_rigs import look_at
    rng = np.random.default_rng(0)
    outward = []
    for k in range(24):
        d = rng.normal(size=3)
        R, t = look_at(np.zeros(3) + 0.01 * rng.normal(size=3), d, np.array([0.0, 0.0, 1.0]))
        outward.append(Camera(K, None, R, t, f"o{k}"))
    report = check_dataset(outward)
    assert report.clean
    assert any("no common look-at region" in note for note in report.notes)
    assert any("only the intrinsics" in note for note in check_dataset([Camera(K)]).notes)


def test_invalid_input():
    K = Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    with pytest.raises(CamcalError, match="at least one"):
        check_dataset([])
    with pytest.raises(CamcalError, match=r"cameras\[1\]"):
        check_dataset([Camera(K), "not a camera"])
    with pytest.raises(CamcalError, match=r"points must have shape \(N, 3\); got shape \(4, 2\)"):
        check_dataset([Camera(K)], points=np.zeros((4, 2)))
    with pytest.raises(CamcalError, match="points must hold at least one point"):
        check_dataset([Camera(K)], points=np.zeros((0, 3)))
    with pytest.raises(CamcalError, match=r"points must be finite; got points\[1, 1\] = nan"):
        check_dataset([Camera(K)], points=np.array([[0.0, 0.0, 1.0], [0.0, np.nan, 1.0]]))
