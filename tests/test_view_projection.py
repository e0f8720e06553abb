"""Posed cameras: the view-projection matrix reprojects world points exactly where
cv2.projectPoints(points, rvec, tvec, K, None) does, for every preset, batched, in torch too."""

from __future__ import annotations

import itertools
import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import camcal
from camcal import CamcalError, Intrinsics, view_projection_from_camera
from camcal.conventions import API_PRESETS, DEPTH_RANGES

SPACES = [camcal.clip_space(api, depth_range=d, reversed_z=r)
          for api, d, r in itertools.product(API_PRESETS, DEPTH_RANGES, (False, True))]


def project_world(M, X, width, height, space):
    clip = np.c_[X, np.ones(len(X))] @ np.asarray(M).T
    assert np.all(clip[:, 3] > 0)
    return np.stack(camcal.pixel_from_ndc(clip[:, 0] / clip[:, 3], clip[:, 1] / clip[:, 3], width, height,
                                          api=space), axis=-1), clip


@settings(max_examples=60)
@given(space=st.sampled_from(SPACES), rvec=st.lists(st.floats(-3, 3), min_size=3, max_size=3),
       fx=st.floats(50, 5000), aspect=st.floats(0.5, 2), cx=st.floats(-100, 1000), cy=st.floats(-100, 800),
       far=st.one_of(st.just(math.inf), st.floats(20, 1e4)), seed=st.integers(0, 1000))
def test_view_projection_lands_where_cv2_projectpoints_does(space, rvec, fx, aspect, cx, cy, far, seed):
    rng = np.random.default_rng(seed)
    K = camcal.Intrinsics(fx, fx * aspect, cx, cy, 800, 600)
    rvec = np.array(rvec)
    R = camcal.rotation_from_rvec(rvec)
    tvec = rng.uniform(-2, 2, 3)
    camera_points, _ = camcal.synthetic_points(K, 0.5, min(far, 1e4), count=200, seed=seed)
    world = (camera_points - tvec) @ R  # R^T (X_cam - t)
    expected, _ = cv2.projectPoints(world, rvec, tvec, K.matrix(), None)
    M = camcal.view_projection_from_camera(K, R, tvec, 0.5, far, api=space)
    got, clip = project_world(M, world, 800, 600, space)
    scale = max(1.0, float(np.abs(expected).max()))
    assert np.max(np.abs(got - expected.reshape(-1, 2))) <= 1e-6 * scale
    z_low = -clip[:, 3] if space.depth_range == "negative_one_to_one" else 0 * clip[:, 3]
    assert np.all((clip[:, 2] >= z_low - 1e-9) & (clip[:, 2] <= clip[:, 3] * (1 + 1e-12)))


@pytest.mark.parametrize("space", SPACES, ids=[s.name for s in SPACES])
def test_view_projection_is_projection_times_view(space):
    rng = np.random.default_rng(3)
    K = camcal.Intrinsics(rng.uniform(300, 900, 4), 500.0, 320.0, 240.0, 640, 480, skew=0.5)
    R = camcal.rotation_from_rvec(rng.normal(size=(4, 3)))
    t = rng.normal(size=(4, 3))
    M = camcal.view_projection_from_camera(K, R, t, 0.1, 50.0, api=space)
    P = camcal.projection_from_intrinsics(K, 0.1, 50.0, api=space)
    V = camcal.view_from_extrinsics(R, t, api=space)
    np.testing.assert_allclose(M, P @ V, rtol=1e-13, atol=1e-13)
    R2, t2 = camcal.extrinsics_from_view(V, api=space)
    np.testing.assert_allclose(R2, R, atol=1e-15)
    np.testing.assert_allclose(t2, t, atol=1e-15)


def test_view_projection_rejects_a_non_rotation_by_index():
    R = np.stack([np.eye(3), np.diag([1.0, 1.0, -1.0])])
    with pytest.raises(camcal.CamcalError, match=r"R\[1\] is not a rotation"):
        camcal.view_projection_from_camera(camcal.Intrinsics(500.0, 500.0, 320.0, 240.0, 640, 480), R,
                                           np.zeros(3), 0.1, 10.0)


def test_view_projection_is_differentiable():
    torch = pytest.importorskip("torch")
    K = camcal.Intrinsics(500.0, 510.0, 320.0, 240.0, 640, 480)

    def forward(rvec, t, fx):
        R = camcal.rotation_from_rvec(rvec)
        return camcal.view_projection_from_camera(camcal.Intrinsics(fx, K.fy, K.cx, K.cy, 640, 480), R, t, 0.1, 10.0)

    inputs = (torch.tensor([0.1, -0.2, 0.3], dtype=torch.float64, requires_grad=True),
              torch.tensor([0.5, 0.1, 2.0], dtype=torch.float64, requires_grad=True),
              torch.tensor(500.0, dtype=torch.float64, requires_grad=True))
    assert torch.autograd.gradcheck(forward, inputs)


def test_camera_projection_to_render_matrices_matches_cv2_decomposition():
    """A 3x4 P → K, R, t (camcal's RQ) agrees with cv2.decomposeProjectionMatrix, and the
    render matrices rebuilt from it reproject exactly as P does."""
    rng = np.random.default_rng(5)
    K = camcal.Intrinsics(721.5377, 721.5377, 609.5593, 172.854, 1242, 375)
    R = camcal.rotation_from_rvec(np.array([0.02, -0.1, 0.03]))
    t = np.array([0.06, -0.001, 0.003])
    P34 = K.matrix() @ np.c_[R, t]
    K2, R2, t2 = camcal.intrinsics_from_camera_projection(P34, 1242, 375)
    Kc, Rc, centre = cv2.decomposeProjectionMatrix(P34)[:3]
    np.testing.assert_allclose(K2.matrix(), Kc / Kc[2, 2], rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(R2, Rc, atol=1e-12)
    np.testing.assert_allclose(-R2.T @ t2, (centre[:3] / centre[3]).ravel(), atol=1e-9)
    world = rng.uniform(-5, 5, (50, 3)) + [0, 0, 20]
    homogeneous = np.c_[world, np.ones(50)] @ P34.T
    expected = homogeneous[:, :2] / homogeneous[:, 2:]
    for space in SPACES:
        M = camcal.view_projection_from_camera(K2, R2, t2, 0.5, 100.0, api=space)
        got, _ = project_world(M, world, 1242, 375, space)
        assert np.max(np.abs(got - expected)) <= 1e-9


@settings(max_examples=30, deadline=None)
@given(
    n=st.integers(1, 40),
    data=st.data(),
    bad=st.sampled_from([float("nan"), float("inf"), float("-inf")]),
)
def test_a_non_finite_translation_is_refused_naming_its_camera(n, data, bad):
    """A NaN or infinite entry of t, in any camera of a batch (or the one camera), is a
    CamcalError naming its index, never a matrix of NaN."""
    K = Intrinsics(500.0, 510.0, 319.5, 239.5, 640, 480)
    t = np.tile([0.1, -0.2, 3.0], (n, 1))
    i, j = data.draw(st.integers(0, n - 1)), data.draw(st.integers(0, 2))
    t[i, j] = bad
    R = np.broadcast_to(np.eye(3), (n, 3, 3))
    with pytest.raises(CamcalError, match=rf"t must be finite; got t\[{i}, {j}\] = "):
        view_projection_from_camera(K, R, t, 0.1, 100.0)
    with pytest.raises(CamcalError, match=rf"t must be finite; got t\[{j}\] = "):
        view_projection_from_camera(K, np.eye(3), t[i], 0.1, 100.0)
