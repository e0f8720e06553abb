"""The scalar fast path (one camera of Python numbers) gives bit for bit the batch path's
results: the same camera as a one-element array batch, over wide camera ranges, every clip-space
preset, reversed Z and an infinite far plane; invalid scalars raise the batch path's errors."""

from __future__ import annotations

import math
import struct
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import camcal
from camcal._perspective import api_signs, perspective_terms_scalar
from camcal.conventions import API_PRESETS, clip_space
from camcal.errors import CamcalError
from camcal.projection import scalar_perspective
from camcal.view_projection import _scalar_view_projection

positive = st.floats(1e-3, 1e6, allow_nan=False)
offsets = st.floats(-1e5, 1e5, allow_nan=False)
sizes = st.integers(1, 100_000)
spaces = st.builds(lambda name, rev: clip_space(name, reversed_z=rev) if rev else name,
                   st.sampled_from(sorted(API_PRESETS)), st.booleans())


@st.composite
def cameras(draw: st.DrawFn) -> tuple[dict[str, float], float, float]:
    fields = {"fx": draw(positive), "fy": draw(positive), "cx": draw(offsets), "cy": draw(offsets),
              "width": draw(sizes), "height": draw(sizes), "skew": draw(st.one_of(st.just(0.0), offsets))}
    near = draw(st.floats(1e-4, 1e3))
    far = draw(st.one_of(st.just(math.inf), st.floats(1.0001, 1e6).map(lambda r: near * r)))
    return fields, near, far


def batch_of(fields: dict[str, float]) -> camcal.Intrinsics:
    return camcal.Intrinsics(**{k: np.array([float(v)]) for k, v in fields.items()})


def same(scalar: object, batched: object) -> None:
    """Bit for bit: the same type, dtype, shape and bytes (so -0.0 differs from 0.0)."""
    assert type(scalar) is type(batched)
    if isinstance(scalar, np.ndarray):
        assert scalar.dtype == batched.dtype  # type: ignore[attr-defined]
        assert scalar.shape == batched.shape  # type: ignore[attr-defined]
        assert scalar.flags.c_contiguous
        assert scalar.flags.writeable
        assert scalar.flags.owndata
        assert scalar.tobytes() == batched.tobytes(), (scalar, batched)  # type: ignore[attr-defined]
    else:
        assert struct.pack("d", scalar) == struct.pack("d", batched), (scalar, batched)


@settings(max_examples=300, deadline=None)
@given(cameras(), spaces, st.sampled_from(["opencv", "corner"]))
def test_projection_matches_batch(camera: tuple[dict[str, float], float, float], api: Any, convention: str) -> None:
    fields, near, far = camera
    K = camcal.Intrinsics(**fields)
    assert K._scalars is not None  # the fast path is the one under test
    P = camcal.projection_from_intrinsics(K, near, far, pixel_convention=convention, api=api)
    batch = camcal.projection_from_intrinsics(batch_of(fields), np.array([near]), np.array([far]),
                                              pixel_convention=convention, api=api)
    same(P, batch[0])
    assert perspective_terms_scalar(P, api_signs(api) or (0.0,) * 4) is not None  # P -> K takes the fast path too
    for got, want in zip(camcal.intrinsics_from_projection(P, fields["width"], fields["height"],
                                                           pixel_convention=convention, api=api),
                         camcal.intrinsics_from_projection(P[None], np.array([fields["width"]]),
                                                           np.array([fields["height"]]),
                                                           pixel_convention=convention, api=api), strict=True):
        if isinstance(got, camcal.Intrinsics):
            for name in ("fx", "fy", "cx", "cy", "skew"):
                same(getattr(got, name), float(getattr(want, name)[0]))
            assert (got.width, got.height) == (fields["width"], fields["height"])
        else:
            same(got, float(np.asarray(want)[0]))


@settings(max_examples=200, deadline=None)
@given(cameras(), st.sampled_from(["opencv", "corner"]))
def test_frustum_matches_batch(camera: tuple[dict[str, float], float, float], convention: str) -> None:
    fields, near, far = camera
    fields["skew"] = 0.0
    frustum = camcal.frustum_from_intrinsics(camcal.Intrinsics(**fields), near, far, pixel_convention=convention)
    batch = camcal.frustum_from_intrinsics(batch_of(fields), np.array([near]), np.array([far]),
                                           pixel_convention=convention)
    for name in ("left", "right", "bottom", "top", "near", "far"):
        same(getattr(frustum, name), float(np.reshape(getattr(batch, name), -1)[0]))


@settings(max_examples=200, deadline=None)
@given(cameras(), spaces, st.lists(st.floats(-10, 10), min_size=3, max_size=3),
       st.lists(st.floats(-1e4, 1e4), min_size=3, max_size=3))
def test_view_projection_matches_batch(camera: tuple[dict[str, float], float, float], api: Any,
                                       rvec: list[float], t: list[float]) -> None:
    fields, near, far = camera
    R = camcal.rotation_from_rvec(np.array(rvec))
    K = camcal.Intrinsics(**fields)
    entries = scalar_perspective(K, near, far, "opencv", api)
    assert entries is not None  # the fast path is the one under test
    assert _scalar_view_projection(entries, R, np.array(t)) is not None
    M = camcal.view_projection_from_camera(K, R, np.array(t), near, far, api=api)
    batch = camcal.view_projection_from_camera(batch_of(fields), R[None], np.array([t]), np.array([near]),
                                               np.array([far]), api=api)
    same(M, batch[0])


def test_intrinsics_fields_match_the_array_rule() -> None:
    K = camcal.Intrinsics(500, np.float64(510.0), 319.5, np.int64(240), 640.0, np.int32(480))
    assert [type(getattr(K, n)) for n in ("fx", "fy", "cx", "cy", "width", "height", "skew")] == \
        [float, float, float, float, int, int, float]
    assert K._scalars == (500.0, 510.0, 319.5, 240.0, 640.0, 480.0, 0.0)
    assert camcal.Intrinsics(np.float32(500.0), 500.0, 1.0, 1.0, 4, 4)._scalars is None
    assert camcal.Intrinsics(np.array([500.0]), 500.0, 1.0, 1.0, 4, 4)._scalars is None


@settings(max_examples=200, deadline=None)
@given(cameras(), st.sampled_from([float, np.float64, int]))
def test_intrinsics_of_any_scalar_type_store_the_same_fields(camera: tuple[dict[str, float], float, float],
                                                            kind: type) -> None:
    """Both scalar branches of Intrinsics (floats and ints; any scalar type) store what the
    array path stores, and keep the fast path's values."""
    fields = camera[0]
    given = {k: (kind(round(v)) if kind is int else kind(v)) if k not in ("width", "height") else kind(v)
             for k, v in fields.items()}
    if kind is int and not given["fx"] > 0 < given["fy"]:
        return
    K = camcal.Intrinsics(**given)
    batch = batch_of(given)
    for name in ("fx", "fy", "cx", "cy", "skew"):
        same(getattr(K, name), float(getattr(batch, name)[0]))
    assert (type(K.width), type(K.height)) == (int, int)
    assert (K.width, K.height) == (int(given["width"]), int(given["height"]))
    assert K._scalars == tuple(float(given[n]) for n in ("fx", "fy", "cx", "cy", "width", "height", "skew"))


def error_of(fn: object, *args: object, **kwargs: object) -> str:
    with pytest.raises(CamcalError) as raised:
        fn(*args, **kwargs)  # type: ignore[operator]
    return str(raised.value)


@pytest.mark.parametrize(("field", "value"), [("fx", -1.0), ("fy", math.inf), ("cx", math.nan), ("width", 10.5),
                                          ("height", 0), ("skew", math.inf)])
def test_invalid_scalar_intrinsics_same_error(field: str, value: object) -> None:
    fields: dict[str, object] = {"fx": 5.0, "fy": 5.0, "cx": 1.0, "cy": 1.0, "width": 4, "height": 4, "skew": 0.0}
    scalar = error_of(camcal.Intrinsics, **{**fields, field: value})
    batch = error_of(camcal.Intrinsics, **{**fields, field: np.array(value)})
    assert scalar == batch.replace(f"{field}[]", field)


@pytest.mark.parametrize(("near", "far"), [(0.0, 1.0), (-1.0, 1.0), (2.0, 1.0), (1.0, math.nan), (math.inf, math.inf)])
def test_invalid_scalar_planes_same_error(near: object, far: object) -> None:
    K = camcal.Intrinsics(5.0, 5.0, 1.0, 1.0, 4, 4)
    arrays = np.asarray(near), np.asarray(far)
    for fn, args in ((camcal.projection_from_intrinsics, ()), (camcal.frustum_from_intrinsics, ()),
                     (camcal.view_projection_from_camera, (np.eye(3), np.zeros(3)))):
        assert error_of(fn, K, *args, near, far) == error_of(fn, K, *args, *arrays)


def test_invalid_scalar_matrix_and_rotation_same_error() -> None:
    K = camcal.Intrinsics(5.0, 5.0, 1.0, 1.0, 4, 4)
    assert error_of(camcal.Intrinsics, True, 5.0, 1.0, 1.0, 4, 4) == \
        "fx must be a number; got True (a boolean is not a number)"
    assert error_of(camcal.projection_from_intrinsics, K, True, 2.0) == \
        "near must be a number; got True (a boolean is not a number)"
    P = np.asarray(camcal.projection_from_intrinsics(K, 1.0, 2.0))
    bad = P.copy()
    bad[0, 3] = 0.5
    assert "P[0, 3]" in error_of(camcal.intrinsics_from_projection, bad, 4, 4)
    mirrored = P * np.diag([-1.0, 1.0, 1.0, 1.0])
    assert error_of(camcal.intrinsics_from_projection, mirrored, 4, 4) == \
        error_of(camcal.intrinsics_from_projection, mirrored[None], np.array([4]), 4).replace("P[0]", "P")
    assert "rotation" in error_of(camcal.view_projection_from_camera, K, np.diag([1.0, 1.0, -1.0]), np.zeros(3),
                                  1.0, 2.0)
    assert "pixel_convention" in error_of(camcal.projection_from_intrinsics, K, 1.0, 2.0, pixel_convention="x")
    assert "skew" in error_of(camcal.frustum_from_intrinsics, camcal.Intrinsics(5.0, 5.0, 1.0, 1.0, 4, 4, 1.0),
                              1.0, 2.0)


def test_a_huge_pixel_count_takes_the_general_rule() -> None:
    """Beyond 2**53 a float64 no longer holds every integer: such a width is stored as the
    array path stores it, not by the float/int shortcut."""
    K = camcal.Intrinsics(5.0, 5.0, 1.0, 1.0, 2**53 + 1, 4)
    assert K.width == int(float(2**53 + 1))


def test_rotations_at_the_tolerance_same_decision() -> None:
    """A rotation scaled just inside or just outside ROTATION_TOLERANCE gets the batch path's
    decision (result or error); NaN or infinite entries the batch path's error."""
    from camcal._checks import ROTATION_TOLERANCE

    K = camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    R0 = np.asarray(camcal.rotation_from_rvec(np.array([0.3, -0.2, 0.1])))
    t = np.array([0.1, 0.2, 3.0])
    for factor in (1 + ROTATION_TOLERANCE * 0.49, 1 + ROTATION_TOLERANCE * 0.51, 1 - ROTATION_TOLERANCE * 0.49,
                   1 - ROTATION_TOLERANCE * 0.51):
        R = R0 * factor
        R_list: Any = R.tolist()  # nested lists take the array path
        t_list: Any = t.tolist()
        try:
            batch = camcal.view_projection_from_camera(K, R_list, t_list, 0.1, 100.0)
        except CamcalError:
            assert error_of(camcal.view_projection_from_camera, K, R, t, 0.1, 100.0) == \
                error_of(camcal.view_projection_from_camera, K, R_list, t_list, 0.1, 100.0)
        else:
            same(camcal.view_projection_from_camera(K, R, t, 0.1, 100.0), batch)
    for bad in (math.nan, math.inf, 1e300):
        R = R0.copy()
        R[1, 2] = bad
        assert error_of(camcal.view_projection_from_camera, K, R, t, 0.1, 100.0) == \
            error_of(camcal.view_projection_from_camera, K, R.tolist(), t.tolist(), 0.1, 100.0)


def test_a_frustum_that_overflows_gets_the_batch_error() -> None:
    """Valid camera and planes whose frustum edges overflow: the scalar path builds the
    Frustum the usual way, which names the infinite edge as the batch path does."""
    K = camcal.Intrinsics(1e-300, 1e-300, 1e10, 1e10, 640, 480)
    scalar = error_of(camcal.frustum_from_intrinsics, K, 1e300, 1e301)
    assert scalar == error_of(camcal.frustum_from_intrinsics, batch_of(
        {"fx": 1e-300, "fy": 1e-300, "cx": 1e10, "cy": 1e10, "width": 640, "height": 480, "skew": 0.0}),
        np.array([1e300]), np.array([1e301])).replace("[0]", "")


@pytest.mark.parametrize("api", [*sorted(API_PRESETS), clip_space("vulkan", reversed_z=True)])
def test_matrices_that_are_not_plainly_valid_get_the_batch_error(api: Any) -> None:
    """P -> K on a matrix with a structural entry, a non-finite entry, a zero w row or planes
    out of order: the scalar path declines and the batch path names the problem."""
    K = camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    P = np.asarray(camcal.projection_from_intrinsics(K, 0.1, 100.0, api=api))
    edits = [((1, 0), 1e-3), ((2, 2), math.nan), ((0, 0), math.inf), ((3, 2), 0.0), ((2, 3), 0.0),
             ((2, 3), -P[2, 3]), ((1, 1), -P[1, 1])]
    for (i, j), value in edits:
        bad = P.copy()
        bad[i, j] = value
        assert error_of(camcal.intrinsics_from_projection, bad, 640, 480, api=api) == \
            error_of(camcal.intrinsics_from_projection, bad.tolist(), 640, 480, api=api)  # lists: the array path
