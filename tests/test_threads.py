"""The blocks of a large numpy batch run on several threads (camcal/threads.py): the result is
bit for bit the same for every thread count, an error names the first failing element in
batch order, numpy's errstate of the caller holds in every thread, and dask chunks and
kernels called inside a block stay on their own thread."""

from __future__ import annotations

import math
import threading
import time
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import camcal
import camcal._backend as backend
import camcal.threads as threads
import camcal.view_projection as view_projection
from camcal.errors import CamcalError

N = 9000  # 9 blocks of 1024 rows (in_blocks' least, with the threaded scale set to 1)


@pytest.fixture(autouse=True)
def small_blocks(monkeypatch):
    """Many blocks for a small batch, and the thread count restored afterwards."""
    monkeypatch.setattr(backend, "BLOCK_BYTES", 1)
    monkeypatch.setattr(backend, "THREADED_BLOCK_SCALE", 1)
    monkeypatch.setattr(view_projection, "PV_BLOCK_BYTES", 1)
    yield
    camcal.set_num_threads(None)


def batch(seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    width, height = rng.integers(1, 5000, N), rng.integers(1, 5000, N)
    return {
        "K": camcal.Intrinsics(fx=rng.uniform(1, 1e4, N), fy=rng.uniform(1, 1e4, N), cx=rng.uniform(0, 1, N) * width,
                               cy=rng.uniform(0, 1, N) * height, width=width, height=height,
                               skew=np.where(rng.random(N) < 0.5, 0.0, rng.uniform(-5, 5, N))),
        "near": rng.uniform(1e-3, 1, N),
        "far": np.where(rng.random(N) < 0.2, math.inf, rng.uniform(2, 1e4, N)),
        "R": camcal.rotation_from_rvec(rng.normal(size=(N, 3))),
        "t": rng.normal(size=(N, 3)),
        "depth": rng.uniform(0, 1, (N,)).astype(np.float32),
    }


def conversions(b: dict[str, np.ndarray]) -> list[np.ndarray]:
    """Every blocked batch conversion of ``b``, as arrays."""
    K, near, far = b["K"], b["near"], b["far"]
    P = camcal.projection_from_intrinsics(K, near, far, api="vulkan")
    back, n, f = camcal.intrinsics_from_projection(P, K.width, K.height, api="vulkan")
    return [
        P,
        camcal.projection_from_intrinsics(K, 0.1, 100.0),
        back.fx, back.fy, back.cx, back.cy, back.skew, n, f,
        camcal.view_projection_from_camera(K, b["R"], b["t"], near, far, api="direct3d"),
        camcal.view_projection_from_camera(camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480), b["R"], b["t"],
                                           0.1, 100.0),
        np.asarray(camcal.distance_from_depth_buffer(b["depth"], near, far)),
        np.asarray(camcal.distance_from_depth_buffer(b["depth"], 0.1, 100.0, api="vulkan")),
    ]


def test_every_thread_count_gives_the_same_bits() -> None:
    b = batch(0)
    camcal.set_num_threads(1)
    want = conversions(b)
    for count in (2, 3, 7):
        camcal.set_num_threads(count)
        for got, expected in zip(conversions(b), want, strict=True):
            assert got.dtype == expected.dtype
            np.testing.assert_array_equal(got, expected)
            np.testing.assert_array_equal(np.signbit(got), np.signbit(expected))


@settings(max_examples=25, deadline=None)
@given(count=st.integers(1, 6), first=st.integers(0, N - 1), second=st.integers(0, N - 1))
def test_the_error_names_the_first_bad_matrix_in_batch_order(count: int, first: int, second: int) -> None:
    K = camcal.Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)
    P = np.broadcast_to(camcal.projection_from_intrinsics(K, 0.1, 100.0), (N, 4, 4)).copy()
    P[first, 3, 0] = 0.25
    P[second, 3, 0] = 0.5
    camcal.set_num_threads(count)
    with pytest.raises(CamcalError, match=rf"got P\[{min(first, second)}\]\[3, 0\] = "):
        camcal.intrinsics_from_projection(P, 640, 480)


def test_no_block_starts_after_a_failing_one_beyond_those_running() -> None:
    """Block 3 fails at once while the others take 20 ms: when a thread comes back for more,
    the failure is recorded, so no block after it starts beyond the three other threads' next
    ones; block 5 fails too, and block 3's error is the one raised."""
    started: list[int] = []
    lock = threading.Lock()

    def task(i: int) -> None:
        with lock:
            started.append(i)
        if i in (3, 5):
            raise CamcalError(f"block {i}")
        time.sleep(0.02)

    camcal.set_num_threads(4)
    with pytest.raises(CamcalError, match="block 3"):
        threads.run_blocks(task, 40)
    assert set(range(4)) <= set(started)  # every block before the failing one ran
    assert max(started) < 3 + 4


def test_the_callers_errstate_holds_in_every_thread() -> None:
    """A P · V batch whose last matrix is far from a rotation (its rotation test overflows):
    refused by name, with no RuntimeWarning from any thread."""
    b = batch(1)
    R = b["R"].copy()
    R[N - 1] = 1e200
    camcal.set_num_threads(3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(CamcalError, match=rf"R\[{N - 1}\]"):
            camcal.view_projection_from_camera(b["K"], R, b["t"], 0.1, 100.0)


def test_blocks_and_dask_chunks_stay_on_their_own_thread() -> None:
    camcal.set_num_threads(4)
    inside: list[int] = []
    threads.run_blocks(lambda i: inside.append(threads.block_threads()), 8)
    assert inside == [1] * 8
    da = pytest.importorskip("dask.array")
    seen: list[int] = []

    def chunk(x: np.ndarray) -> np.ndarray:
        seen.append(threads.block_threads())
        return np.zeros((*x.shape, 4, 4))

    backend.dask_blocks(chunk, [da.zeros(4000, chunks=1000)], (4, 4)).compute()
    assert seen
    assert set(seen) == {1}
    assert threads.block_threads() == 4


@pytest.mark.parametrize("bad", [0, -1, True, 1.5, "2", None])
def test_a_thread_count_is_a_whole_number_of_at_least_one(bad: object, monkeypatch) -> None:
    if bad is None:
        monkeypatch.setenv("CAMCAL_NUM_THREADS", "many")
        with pytest.raises(CamcalError, match=r"CAMCAL_NUM_THREADS must be an integer in \[1, 1024\]; got CAMCAL_NUM_THREADS = 'many'"):
            camcal.get_num_threads()
        return
    with pytest.raises(CamcalError, match=r"n must be an integer in \[1, 1024\]; got n = "):
        camcal.set_num_threads(bad)  # type: ignore[arg-type]


def test_the_thread_count_comes_from_the_call_then_the_environment(monkeypatch) -> None:
    monkeypatch.setenv("CAMCAL_NUM_THREADS", " 3 ")
    assert camcal.get_num_threads() == 3
    camcal.set_num_threads(5)
    assert camcal.get_num_threads() == 5
    camcal.set_num_threads(None)
    monkeypatch.delenv("CAMCAL_NUM_THREADS")
    assert 1 <= camcal.get_num_threads() <= threads.DEFAULT_MAX_THREADS
