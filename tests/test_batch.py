"""Batches: one call converts one camera or many, numpy or torch, broadcasting over batch
rank 1…5; torch keeps dtype and device and is differentiable; float32 keeps its precision."""

from __future__ import annotations

import numpy as np
import pytest

import camcal

RNG = np.random.default_rng(7)


def random_cameras(shape, lib, dtype="float64"):
    width = RNG.integers(16, 4096, shape).astype(float)
    height = RNG.integers(16, 4096, shape).astype(float)
    fields = dict(
        fx=RNG.uniform(100, 5000, shape), fy=RNG.uniform(100, 5000, shape),
        cx=RNG.uniform(0, 1, shape) * width, cy=RNG.uniform(0, 1, shape) * height,
        width=width, height=height, skew=RNG.uniform(-5, 5, shape),
    )
    return camcal.Intrinsics(**{k: lib.asarray(v, dtype) for k, v in fields.items()}), fields


@pytest.mark.parametrize("shape", [(3,), (2, 3), (2, 1, 3), (1, 2, 2, 2), (2, 1, 2, 1, 2)])
def test_batch_equals_one_camera_at_a_time(xp, shape):
    K, fields = random_cameras(shape, xp)
    near = xp.asarray(RNG.uniform(0.01, 1, shape))
    P = camcal.projection_from_intrinsics(K, near, 100.0)
    assert tuple(P.shape) == (*shape, 4, 4)
    host = xp.host(P)
    for index in np.ndindex(*shape):
        one = camcal.Intrinsics(**{k: float(v[index]) for k, v in fields.items()})
        np.testing.assert_array_equal(host[index], camcal.projection_from_intrinsics(one, float(xp.host(near)[index]), 100.0))
    K2, near2, far2 = camcal.intrinsics_from_projection(P, K.width, K.height)
    np.testing.assert_allclose(xp.host(K2.fx), fields["fx"], rtol=1e-12)
    np.testing.assert_allclose(xp.host(near2), xp.host(near), rtol=1e-12)


def test_fields_broadcast_against_each_other(xp):
    K = camcal.Intrinsics(fx=xp.asarray([[500.0], [600.0]]), fy=500.0, cx=xp.asarray([300.0, 310.0, 320.0]),
                          cy=240.0, width=640, height=480)
    assert K.batch_shape == (2, 3)
    assert tuple(camcal.projection_from_intrinsics(K, 0.1, xp.asarray([10.0, 20.0, float("inf")])).shape) == (2, 3, 4, 4)


def test_one_bad_camera_in_a_batch_is_named_by_index(xp):
    fx = np.full((4, 5), 500.0)
    fx[2, 3] = -1.0
    with pytest.raises(camcal.CamcalError, match=r"fx\[2, 3\] = -1.0"):
        camcal.Intrinsics(fx=xp.asarray(fx), fy=500.0, cx=0.0, cy=0.0, width=640, height=480)
    far = np.full(6, 10.0)
    far[4] = 0.05
    K = camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    with pytest.raises(camcal.CamcalError, match=r"far\[4\] = 0.05"):
        camcal.projection_from_intrinsics(K, 0.1, xp.asarray(far))


def test_torch_keeps_dtype_and_device():
    torch = pytest.importorskip("torch")
    devices = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
    for device in devices:
        for dtype in (torch.float32, torch.float64):
            fx = torch.tensor([500.0, 600.0], dtype=dtype, device=device)
            K = camcal.Intrinsics(fx=fx, fy=fx, cx=319.5, cy=239.5, width=640, height=480)
            P = camcal.projection_from_intrinsics(K, 0.1, 100.0)
            assert isinstance(P, torch.Tensor) and P.dtype == dtype and P.device.type == device
            K2, near, far = camcal.intrinsics_from_projection(P, 640, 480)
            assert K2.fx.dtype == dtype and K2.fx.device.type == device and near.dtype == dtype


def test_torch_path_is_differentiable_gradcheck():
    torch = pytest.importorskip("torch")

    def forward(fx, fy, cx, cy, skew, near, far):
        K = camcal.Intrinsics(fx=fx, fy=fy, cx=cx, cy=cy, width=640, height=480, skew=skew)
        return camcal.projection_from_intrinsics(K, near, far)

    inputs = [torch.tensor(v, dtype=torch.float64, requires_grad=True)
              for v in ([500.0, 700.0], [510.0, 690.0], [319.5, 300.0], [239.5, 250.0], [0.5, 0.0], [0.1, 0.2], [10.0, 50.0])]
    assert torch.autograd.gradcheck(forward, inputs)

    def inverse(entries):
        """Only the entries a perspective matrix may have are perturbed (others must stay 0)."""
        P = torch.zeros(entries.shape[0], 4, 4, dtype=entries.dtype)
        for k, (i, j) in enumerate(((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2), (2, 3))):
            P[:, i, j] = entries[:, k]
        P[:, 3, 2] = -1.0
        K, near, far = camcal.intrinsics_from_projection(P, 640, 480)
        return K.fx, K.fy, K.cx, K.cy, K.skew, near, far

    P = forward(*[i.detach() for i in inputs])
    entries = torch.stack([P[:, i, j] for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2), (2, 3))], -1)
    assert torch.autograd.gradcheck(inverse, (entries.clone().requires_grad_(True),))


def test_gradient_at_an_infinite_far_plane_is_finite():
    torch = pytest.importorskip("torch")
    near = torch.tensor(0.1, dtype=torch.float64, requires_grad=True)
    far = torch.tensor(float("inf"), dtype=torch.float64, requires_grad=True)
    K = camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    camcal.projection_from_intrinsics(K, near, far).sum().backward()
    assert torch.isfinite(near.grad) and torch.isfinite(far.grad)


def test_float32_stays_float32_within_its_precision(xp):
    """A float32 matrix entry carries relative error 2^-24; u = (ndc_x + 1) W/2 - 1/2 with
    |ndc_x| <= 1 and |m02| <= 1 for a principal point inside the image, so the pixel error is
    at most about (2 + 2) eps32 W/2 per entry rounding: we allow 8 eps32 max(W, H)."""
    K64, fields = random_cameras((50,), xp)
    K32 = camcal.Intrinsics(**{k: xp.asarray(v, "float32") for k, v in fields.items()})
    P32 = camcal.projection_from_intrinsics(K32, 0.1, 100.0)
    assert str(P32.dtype).endswith("float32")
    P64 = xp.host(camcal.projection_from_intrinsics(K64, 0.1, 100.0))
    eps32 = float(np.finfo(np.float32).eps)
    for i in range(50):
        one = camcal.Intrinsics(**{k: float(v[i]) for k, v in fields.items()})
        points, pixels = camcal.synthetic_points(one, 0.1, 100.0, count=100, seed=i)
        eye = np.c_[points[:, 0], -points[:, 1], -points[:, 2], np.ones(len(points))]
        for P, tolerance in ((P64[i], 1e-9), (xp.host(P32[i]).astype(np.float64), 8 * eps32 * max(one.width, one.height))):
            clip = eye @ P.T
            u, v = camcal.pixel_from_ndc(clip[:, 0] / clip[:, 3], clip[:, 1] / clip[:, 3], one.width, one.height)
            assert np.max(np.abs(np.stack([u, v], -1) - pixels)) <= tolerance


def test_large_batches_evaluated_in_blocks_match_one_pass_and_name_the_global_index(monkeypatch):
    import camcal._backend as backend

    block = backend.BLOCK_BYTES // (8 * 7)  # seven float64 camera fields a row
    n = 5 * block + 17
    K, fields = random_cameras((n,), type("Lib", (), {"asarray": staticmethod(np.asarray)}))
    blocked = camcal.projection_from_intrinsics(K, 0.1, 100.0)
    back = camcal.intrinsics_from_projection(blocked, K.width, K.height)
    monkeypatch.setattr(backend, "BLOCK_BYTES", 10**12)
    np.testing.assert_array_equal(blocked, camcal.projection_from_intrinsics(K, 0.1, 100.0))
    np.testing.assert_array_equal(back[0].fx, camcal.intrinsics_from_projection(blocked, K.width, K.height)[0].fx)
    monkeypatch.undo()
    bad = blocked.copy()
    bad[4 * block + 3, 1, 0] = 0.5
    with pytest.raises(camcal.CamcalError, match=rf"got P\[{4 * block + 3}\]\[1, 0\] = "):
        camcal.intrinsics_from_projection(bad, K.width, K.height)


def test_an_error_in_a_block_names_the_whole_batch_index_without_a_second_pass(monkeypatch):
    """The index comes from the block's offset (camcal._checks.block_offset): the batch is
    not evaluated again to find it, and a multi-dimensional batch gets its own index."""
    import camcal.projection as projection

    K = camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    P = np.broadcast_to(camcal.projection_from_intrinsics(K, 0.1, 100.0), (3, 40000, 4, 4)).copy()
    P[2, 12345, 3, 0] = 0.25
    calls = []
    original = projection.matrix_terms_into

    def counting(out, block, *args, **kwargs):
        calls.append(block.shape[0])
        return original(out, block, *args, **kwargs)

    monkeypatch.setattr(projection, "matrix_terms_into", counting)
    with pytest.raises(camcal.CamcalError, match=r"P\[3, 0\] must be zero .*; got P\[2, 12345\]\[3, 0\] = "):
        camcal.intrinsics_from_projection(P, 640, 480)
    # evaluated block by block up to the failing one (and at most the blocks other threads
    # had started), and not again
    assert len(calls) > 1 and 2 * 40000 + 12346 <= sum(calls) <= 3 * 40000
