"""The fused numpy block kernels (camcal/_kernels.py) give bit for bit the array-API path's
results (run here on torch CPU float64 tensors, which take the generic path), signed zeros
included, blocked or not; their block-reduction checks accept exactly what the element-wise
checks accept."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import camcal
import camcal._backend as backend
import camcal._kernels as kernels
from camcal._checks import ROTATION_TOLERANCE, check_rotation, rotation_tolerance, rotations_plainly_valid
from camcal.conventions import API_PRESETS, clip_space
from camcal.errors import CamcalError

torch = pytest.importorskip("torch")

SPACES = [*sorted(API_PRESETS), clip_space("vulkan", reversed_z=True), clip_space("direct3d", reversed_z=True)]


def identical(got: np.ndarray, want: np.ndarray) -> None:
    """Equal values, dtype and signs of zero."""
    want = np.asarray(want)
    assert got.dtype == want.dtype
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(np.signbit(got), np.signbit(want))


def fields(n: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    width, height = rng.integers(1, 5000, n), rng.integers(1, 5000, n)  # integer arrays, converted per block
    return {"fx": rng.uniform(1e-3, 1e5, n), "fy": rng.uniform(1e-3, 1e5, n), "cx": rng.uniform(-1, 1, n) * width,
            "cy": rng.uniform(-1, 1, n) * height, "width": width, "height": height,
            "skew": np.where(rng.random(n) < 0.5, 0.0, rng.uniform(-50, 50, n))}


def as_torch(values: dict[str, np.ndarray]) -> dict[str, object]:
    return {k: torch.as_tensor(np.asarray(v, dtype=np.float64)) for k, v in values.items()}


@pytest.mark.parametrize("api", SPACES)
@pytest.mark.parametrize("convention", ["opencv", "corner"])
def test_projection_kernel_equals_the_array_api_path(api: object, convention: str, monkeypatch) -> None:
    n = 20_000
    values = fields(n, 1)
    rng = np.random.default_rng(2)
    near = rng.uniform(1e-3, 10, n)
    far = np.where(rng.random(n) < 0.3, math.inf, near * rng.uniform(1.001, 1e6, n))
    K, K_torch = camcal.Intrinsics(**values), camcal.Intrinsics(**as_torch(values))
    for planes in ((near, far), (0.1, 100.0), (0.1, math.inf)):
        got = camcal.projection_from_intrinsics(K, *planes, pixel_convention=convention, api=api)
        torch_planes = [torch.as_tensor(p) if isinstance(p, np.ndarray) else p for p in planes]
        want = camcal.projection_from_intrinsics(K_torch, *torch_planes, pixel_convention=convention, api=api)
        identical(got, want.numpy())
        monkeypatch.setattr(backend, "BLOCK_BYTES", 1 << 40)  # one block: the same values
        identical(camcal.projection_from_intrinsics(K, *planes, pixel_convention=convention, api=api), got)
        monkeypatch.undo()


@pytest.mark.parametrize("api", SPACES)
@pytest.mark.parametrize("skewed", [True, False])
def test_inverse_kernel_equals_the_array_api_path(api: object, skewed: bool) -> None:
    n = 20_000
    values = fields(n, 3)
    if not skewed:
        values["skew"] = np.zeros(n)
    rng = np.random.default_rng(4)
    near = rng.uniform(1e-3, 10, n)
    far = np.where(rng.random(n) < 0.3, math.inf, near * rng.uniform(1.001, 1e6, n))
    P = camcal.projection_from_intrinsics(camcal.Intrinsics(**values), near, far, api=api)
    P *= rng.uniform(0.5, 2.0, (n, 1, 1)) * np.where(rng.random((n, 1, 1)) < 0.5, -1, 1)  # any homogeneous scale
    P[::7, 0, 3] = 1e-17 * P[::7, 0, 0]  # within the tolerance of "zero": the element-wise checks decide
    width, height = values["width"], values["height"]
    K, near_got, far_got = camcal.intrinsics_from_projection(P, width, height, api=api)
    K_t, near_t, far_t = camcal.intrinsics_from_projection(torch.as_tensor(P), torch.as_tensor(width * 1.0),
                                                           torch.as_tensor(height * 1.0), api=api)
    for name in ("fx", "fy", "cx", "cy", "skew"):
        identical(getattr(K, name), getattr(K_t, name).numpy())
    identical(near_got, near_t.numpy())
    identical(far_got, far_t.numpy())


@pytest.mark.parametrize("api", SPACES)
def test_inverse_kernel_with_one_matrix_and_per_camera_sizes(api: object) -> None:
    """One matrix against 30,000 image sizes (past in_blocks' blocking): the matrix is
    broadcast block by block, bit for bit the torch path's result."""
    P = camcal.projection_from_intrinsics(camcal.Intrinsics(500.0, 510.0, 300.25, 250.5, 640, 480), 0.2, 80.0, api=api)
    rng = np.random.default_rng(9)
    width, height = rng.integers(1, 5000, 30_000), rng.integers(1, 5000, 30_000)
    K, near, far = camcal.intrinsics_from_projection(P, width, height, api=api)
    K_t, near_t, far_t = camcal.intrinsics_from_projection(torch.as_tensor(P), torch.as_tensor(width * 1.0),
                                                           torch.as_tensor(height * 1.0), api=api)
    assert K.fx.shape == (30_000,)
    for name in ("fx", "fy", "cx", "cy", "skew"):
        identical(getattr(K, name), np.broadcast_to(getattr(K_t, name).numpy(), (30_000,)))
    identical(np.broadcast_to(near, (30_000,)), np.broadcast_to(near_t.numpy(), (30_000,)))
    identical(np.broadcast_to(far, (30_000,)), np.broadcast_to(far_t.numpy(), (30_000,)))


HOSTILE = [math.nan, math.inf, -math.inf, 0.0, -0.0, 5e-324, -5e-324, 1e-300, 1e300, -1e300, 1.7e308, 1e-17, 3.0]


def inverse_outcome(P: object, api: object) -> object:
    """intrinsics_from_projection's values, or its error message."""
    try:
        K, near, far = camcal.intrinsics_from_projection(P, 640, 480, api=api)
    except CamcalError as error:
        return str(error)
    return [np.asarray(v.numpy() if hasattr(v, "numpy") else v) for v in (K.fx, K.fy, K.cx, K.cy, K.skew, near, far)]


@settings(max_examples=12, deadline=None, derandomize=True, database=None)
@given(
    api=st.sampled_from(SPACES),
    index=st.integers(0, 399),
    other=st.tuples(st.integers(0, 399), st.integers(0, 15), st.sampled_from(HOSTILE)),
    scale=st.sampled_from([1.0, -1.0, 0.5, 1e-200, 1e200]),
)
def test_inverse_block_checks_accept_exactly_the_elementwise_rules(api: object, index: int, other: tuple,
                                                                  scale: float) -> None:
    """The P → K kernel's reductions (structural entries exactly zero, finite quotients, signs,
    planes) give the element-wise path's answer when any entry of a matrix is hostile (every
    entry × every value in HOSTILE, with a second hostile entry drawn): the same values bit
    for bit, or the same error naming the same matrix and entry."""
    values = fields(400, 8)
    base = camcal.projection_from_intrinsics(camcal.Intrinsics(**{**values, "width": 640, "height": 480}), 0.1,
                                             100.0, api=api) * scale
    for k in range(16):
        for value in HOSTILE:
            P = base.copy()
            P[index].reshape(16)[k] = value
            if other[0] != index:
                P[other[0]].reshape(16)[other[1]] = other[2]
            got, want = inverse_outcome(P, api), inverse_outcome(torch.as_tensor(P), api)
            if isinstance(want, str):
                assert got == want, (k, value)
            else:
                assert not isinstance(got, str), (k, value, got)
                for g, w in zip(got, want, strict=True):
                    identical(g, w)


def rotations(n: int, seed: int) -> np.ndarray:
    return camcal.rotation_from_rvec(np.random.default_rng(seed).normal(size=(n, 3)) * 3)


@pytest.mark.parametrize("api", SPACES)
def test_view_projection_kernel_equals_the_array_api_path(api: object) -> None:
    n = 20_000
    values = fields(n, 5)
    R, t = rotations(n, 6), np.random.default_rng(7).normal(size=(n, 3)) * 10
    t[::5] = 0.0
    R[::11] = camcal.rotation_from_rvec(np.array([0.0, 0.0, -0.5]))  # exact zeros, some of them -0.0
    K, K_torch = camcal.Intrinsics(**values), camcal.Intrinsics(**as_torch(values))
    for planes in ((0.1, 100.0), (np.full(n, 0.2), np.full(n, math.inf))):
        got = camcal.view_projection_from_camera(K, R, t, *planes, api=api)
        torch_planes = [torch.as_tensor(p) if isinstance(p, np.ndarray) else p for p in planes]
        want = camcal.view_projection_from_camera(K_torch, torch.as_tensor(R), torch.as_tensor(t), *torch_planes,
                                                  api=api)
        identical(got, want.numpy())


def test_a_bad_rotation_is_named_by_its_index_in_the_whole_batch() -> None:
    R = np.broadcast_to(np.eye(3), (3, 5000, 3, 3)).copy()
    K = camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    R[2, 1234] = np.diag([1.0, -1.0, 1.0])
    with pytest.raises(CamcalError, match=r"R\[2, 1234\] is not a rotation: its determinant is -1"):
        camcal.view_projection_from_camera(K, R, np.zeros(3), 0.1, 10.0)
    R[2, 1234] = np.eye(3) * (1 - 1e-4)
    with pytest.raises(CamcalError, match=r"R\[2, 1234\] is not a rotation: max \|RRᵀ - I\| = 0.0002"):
        camcal.view_projection_from_camera(K, R, np.zeros(3), 0.1, 10.0)
    R[2, 1234] = np.eye(3)
    R[1, 7, 2, 2] = np.nan
    with pytest.raises(CamcalError, match=r"R\[1, 7\] must be finite"):
        camcal.view_projection_from_camera(K, R, np.zeros(3), 0.1, 10.0)


def elementwise_accepts(R: np.ndarray) -> bool:
    """check_rotation's element-wise rule for one matrix, in Python floats."""
    rows = R.tolist()
    if not all(math.isfinite(x) for row in rows for x in row):
        return False
    if any(abs(x) > 1 + ROTATION_TOLERANCE for row in rows for x in row):
        return False
    for i in range(3):
        for j in range(i, 3):
            a, b = rows[i], rows[j]
            if not abs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] - (1.0 if i == j else 0.0)) <= ROTATION_TOLERANCE:
                return False
    (a, b, c), (d, f, g), (p, q, r) = rows
    return a * (f * r - g * q) - b * (d * r - g * p) + c * (d * q - f * p) > 0


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-10, 10), min_size=3, max_size=3), st.floats(1e-8, 1e-3), st.integers(0, 2**32 - 1),
       st.booleans(), st.sampled_from([None, math.nan, math.inf, 1e300]))
def test_block_rotation_test_accepts_exactly_the_elementwise_rule(rvec, scale, seed, reflect, odd) -> None:
    R = camcal.rotation_from_rvec(np.array(rvec))
    noise = np.random.default_rng(seed).normal(size=(3, 3)) * scale
    R = R + noise * (np.abs(noise) < 3 * ROTATION_TOLERANCE)  # near the tolerance, either side
    if reflect:
        R[2] *= -1
    if odd is not None:
        R[seed % 3, seed % 2] = odd
    valid = np.broadcast_to(rotations(1, seed % 100)[0], (5, 3, 3)).copy()
    batch = np.concatenate([valid, R[None]])
    assert rotations_plainly_valid(np.ascontiguousarray(batch.transpose(1, 2, 0)), ROTATION_TOLERANCE) == \
        elementwise_accepts(R)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-10, 10), min_size=3, max_size=3), st.floats(1e-9, 1e-3), st.integers(0, 2**32 - 1),
       st.booleans(), st.sampled_from([None, math.nan, math.inf, 1e300]), st.sampled_from([np.float64, np.float32]))
def test_kernel_rotation_test_is_sound_and_exact_with_its_fallback(rvec, scale, seed, reflect, odd, dtype) -> None:
    """The P · V kernel's shortcut (norms, r0 · r1 and r2 - r0 × r1 within tolerance/8) never
    accepts a matrix check_rotation refuses; with its fallback it accepts exactly what
    check_rotation accepts."""
    R = camcal.rotation_from_rvec(np.array(rvec))
    noise = np.random.default_rng(seed).normal(size=(3, 3)) * scale
    R = R + noise * (np.abs(noise) < 3 * ROTATION_TOLERANCE)
    if reflect:
        R[2] *= -1
    if odd is not None:
        R[seed % 3, seed % 2] = odd
    valid = np.broadcast_to(rotations(1, seed % 100)[0], (5, 3, 3))
    with np.errstate(over="ignore"):  # 1e300 is inf in float32
        batch = np.concatenate([valid, R[None]]).astype(dtype)
    rows = np.ascontiguousarray(batch.transpose(1, 2, 0))
    try:
        check_rotation(np, batch)
        accepted = True
    except CamcalError:
        accepted = False
    tolerance = rotation_tolerance(dtype)
    with np.errstate(all="ignore"):  # as view_projection_from_camera calls it
        assert kernels._rotations_plain(rows, tolerance) == accepted
    with pytest.MonkeyPatch.context() as patch, np.errstate(all="ignore"):  # the shortcut alone
        patch.setattr(kernels, "rotations_plainly_valid", lambda r, tolerance: False)
        shortcut = kernels._rotations_plain(rows, tolerance)
    assert not shortcut or accepted
    if scale < 1e-7 and odd is None and not reflect:  # a rotation to 7 digits takes the shortcut
        assert shortcut
