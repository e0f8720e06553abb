"""Batch conversions accept dask arrays: lazy, chunk by chunk, the numpy results exactly."""

from __future__ import annotations

import numpy as np
import pytest

import camcal
from camcal.errors import CamcalError

da = pytest.importorskip("dask.array")


def cameras(n: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(5)
    return {"fx": rng.uniform(100, 3000, n), "fy": rng.uniform(100, 3000, n), "cx": rng.uniform(0, 640, n),
            "cy": rng.uniform(0, 480, n), "skew": rng.uniform(-2, 2, n)}


@pytest.mark.parametrize("api", ["opengl", "vulkan", camcal.clip_space("direct3d", reversed_z=True)])
def test_chunked_projection_equals_numpy(api: object) -> None:
    fields = cameras(1000)
    near = np.linspace(0.01, 1, 1000)
    lazy = camcal.Intrinsics(**{k: da.from_array(v, chunks=128) for k, v in fields.items()}, width=640, height=480)
    P = camcal.projection_from_intrinsics(lazy, da.from_array(near, chunks=300), np.inf, api=api)
    assert isinstance(P, da.Array)
    assert P.shape == (1000, 4, 4)
    assert P.numblocks[0] > 1
    want = camcal.projection_from_intrinsics(camcal.Intrinsics(**fields, width=640, height=480), near, np.inf,
                                             api=api)
    np.testing.assert_array_equal(P.compute(), want)
    assert float(P[:, 0, 0].sum().compute()) == pytest.approx(float(want[:, 0, 0].sum()), rel=1e-12)


def test_float32_chunks_stay_float32() -> None:
    fx = da.from_array(np.full(10, 500.0, dtype=np.float32), chunks=4)
    P = camcal.projection_from_intrinsics(camcal.Intrinsics(fx, fx, 319.5, 239.5, 640, 480), 0.1, 100.0)
    assert P.dtype == np.float32
    assert P.compute().dtype == np.float32


def test_invalid_camera_in_a_chunk_is_named_at_compute() -> None:
    fx = np.full(10, 500.0)
    fx[7] = -1.0
    K = camcal.Intrinsics(da.from_array(fx, chunks=5), 500.0, 319.5, 239.5, 640, 480)
    P = camcal.projection_from_intrinsics(K, 0.1, 100.0)
    with pytest.raises(CamcalError, match=r"fx must be positive and finite; got fx\[2\] = -1.0"):
        P.compute()


def test_chunked_inverse_equals_numpy() -> None:
    fields = cameras(900)
    P = camcal.projection_from_intrinsics(camcal.Intrinsics(**fields, width=640, height=480), 0.05, 80.0, api="vulkan")
    K, near, far = camcal.intrinsics_from_projection(da.from_array(P, chunks=(200, 4, 4)), 640, 480, api="vulkan")
    want_K, want_near, want_far = camcal.intrinsics_from_projection(P, 640, 480, api="vulkan")
    for name in ("fx", "fy", "cx", "cy", "skew"):
        lazy = getattr(K, name)
        assert isinstance(lazy, da.Array)
        assert lazy.numblocks == (5,)
        np.testing.assert_array_equal(lazy.compute(), getattr(want_K, name))
    np.testing.assert_array_equal(near.compute(), want_near)
    np.testing.assert_array_equal(far.compute(), want_far)


def test_an_invalid_matrix_in_a_chunk_is_named_at_compute() -> None:
    P = np.broadcast_to(camcal.projection_from_intrinsics(camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480),
                                                          0.1, 100.0), (12, 4, 4)).copy()
    P[9, 3, 0] = 0.5
    K, _, _ = camcal.intrinsics_from_projection(da.from_array(P, chunks=(4, 4, 4)), 640, 480)
    with pytest.raises(CamcalError, match=r"got P\[1\]\[3, 0\] = "):  # index 1 of the third chunk
        K.fx.compute()


@pytest.mark.parametrize("api", ["opengl", "metal"])
def test_chunked_view_projection_equals_numpy(api: str) -> None:
    n = 700
    fields = cameras(n)
    rng = np.random.default_rng(8)
    R = camcal.rotation_from_rvec(rng.normal(size=(n, 3)))
    t = rng.normal(size=(n, 3))
    lazy_K = camcal.Intrinsics(**{k: da.from_array(v, chunks=250) for k, v in fields.items()}, width=640, height=480)
    lazy_R, lazy_t = da.from_array(R, chunks=(100, 3, 3)), da.from_array(t, chunks=(300, 1))
    M = camcal.view_projection_from_camera(lazy_K, lazy_R, lazy_t, 0.1, 50.0, api=api)
    assert isinstance(M, da.Array)
    assert M.shape == (n, 4, 4)
    assert M.numblocks[0] > 1
    want = camcal.view_projection_from_camera(camcal.Intrinsics(**fields, width=640, height=480), R, t, 0.1, 50.0,
                                              api=api)
    np.testing.assert_array_equal(M.compute(), want)
    # numpy rotations against a dask batch of cameras broadcast too
    np.testing.assert_array_equal(camcal.view_projection_from_camera(lazy_K, R, t, 0.1, 50.0, api=api).compute(), want)


def test_a_reflection_in_a_chunk_is_named_at_compute() -> None:
    R = np.broadcast_to(np.eye(3), (10, 3, 3)).copy()
    R[6] = np.diag([1.0, 1.0, -1.0])
    K = camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    M = camcal.view_projection_from_camera(K, da.from_array(R, chunks=(5, 3, 3)), np.zeros(3), 0.1, 10.0)
    with pytest.raises(CamcalError, match=r"R\[1\] is not a rotation: its determinant is -1"):
        M.compute()


@pytest.mark.parametrize("api", ["opengl", camcal.clip_space("vulkan", reversed_z=True)])
def test_chunked_depth_conversions_equal_numpy(api: object) -> None:
    rng = np.random.default_rng(9)
    buffer = rng.uniform(0, 1, (300, 200)).astype(np.float32)
    lazy = da.from_array(buffer, chunks=(64, 128))
    got = camcal.distance_from_depth_buffer(lazy, 0.1, 100.0, api=api)
    assert isinstance(got, da.Array)
    assert got.dtype == np.float32
    np.testing.assert_array_equal(got.compute(), camcal.distance_from_depth_buffer(buffer, 0.1, 100.0, api=api))
    codes = (buffer * 65535).astype(np.uint16)
    np.testing.assert_array_equal(camcal.distance_from_depth_buffer(da.from_array(codes, chunks=100), 0.1, 100.0,
                                                                    api=api).compute(),
                                  camcal.distance_from_depth_buffer(codes, 0.1, 100.0, api=api))
    distance = rng.uniform(0.1, 100.0, 1000)
    lazy_distance = da.from_array(distance, chunks=300)
    near = da.from_array(np.full(1000, 0.1), chunks=450)
    for function in (camcal.depth_buffer_from_distance, camcal.ndc_depth_from_distance):
        lazy_result = function(lazy_distance, near, 100.0, api=api)
        assert isinstance(lazy_result, da.Array)
        np.testing.assert_array_equal(lazy_result.compute(), function(distance, 0.1, 100.0, api=api))
    ndc = camcal.ndc_depth_from_distance(distance, 0.1, 100.0, api=api)
    np.testing.assert_array_equal(camcal.distance_from_ndc_depth(da.from_array(ndc, chunks=250), 0.1, 100.0,
                                                                 api=api).compute(),
                                  camcal.distance_from_ndc_depth(ndc, 0.1, 100.0, api=api))
    np.testing.assert_array_equal(camcal.depth_resolution(lazy_distance, 0.1, 100.0, "float32", api=api).compute(),
                                  camcal.depth_resolution(distance, 0.1, 100.0, "float32", api=api))


def test_a_bad_depth_value_in_a_chunk_is_named_at_compute() -> None:
    buffer = np.full((4, 6), 0.5)
    buffer[3, 4] = 1.5
    got = camcal.distance_from_depth_buffer(da.from_array(buffer, chunks=(2, 3)), 0.1, 100.0)
    with pytest.raises(CamcalError, match=r"value\[1, 1\] = 1.5"):  # in its chunk
        got.compute()
