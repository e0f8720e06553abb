"""camcal speed, as ratios measured side by side in one run (never in tests).

    python benchmarks/bench.py [--cameras 1000000] [--loop 20000] [--repeat 5] [--threads N]

Each line prints camcal's time next to its reference and the ratio:
- one camera of Python floats (the scalar fast path): K -> P, Intrinsics(...) + K -> P, P -> K,
  frustum_from_intrinsics and P · V for one posed camera, each against pyrender's
  IntrinsicsCamera.get_projection_matrix on the same camera, with numpy by hand and
  glm.frustum printed for scale;
- batch conversion of N cameras against the memory floor (zero-filling the (N, 4, 4) output,
  or reading N matrices), each run in turn with its floor so that load hits both alike, and
  against a Python loop over the scalar API (timed on --loop cameras and scaled to N);
- the CLI's `camcal to-gl … --json` wall time against `python -c "import numpy"`;
- MVP construction for N posed cameras and linearizing a 4096 x 4096 float32 depth buffer,
  each against its memory floor;
- the batch rows run on camcal's threads (camcal.threads: the CPUs available, at most 8), the
  floors on one; ``--threads 1`` gives the one-core figures.
- the torch path on the CPU, and on CUDA when a GPU is present.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import camcal  # noqa: E402


def best_of(fn: Callable[[], object], repeat: int) -> float:
    """The fastest of ``repeat`` runs, in seconds (after one warm-up run)."""
    fn()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def side_by_side(fn: Callable[[], object], reference: Callable[[], object], repeat: int) -> tuple[float, float]:
    """The fastest of ``repeat`` runs of ``fn`` and of ``reference``, in seconds, run in turn
    (after a warm-up of each), so that a shared machine's load hits both alike."""
    fn()
    reference()
    own, ref = math.inf, math.inf
    for _ in range(repeat):
        ref = min(ref, _timed(reference))
        own = min(own, _timed(fn))
    return own, ref


def _timed(fn: Callable[[], object]) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def line(name: str, seconds: float, reference_name: str, reference: float, goal: str) -> None:
    ratio = seconds / reference
    print(f"{name:<38} {seconds * 1e3:9.1f} ms | {reference_name:<30} {reference * 1e3:9.1f} ms | "
          f"ratio {ratio:7.2f}  ({goal})")


def cameras(n: int, rng: np.random.Generator) -> camcal.Intrinsics:
    return camcal.Intrinsics(fx=rng.uniform(300, 3000, n), fy=rng.uniform(300, 3000, n),
                             cx=rng.uniform(0, 1920, n), cy=rng.uniform(0, 1080, n), width=1920, height=1080)


def scalar(K: camcal.Intrinsics, i: int) -> camcal.Intrinsics:
    return camcal.Intrinsics(float(K.fx[i]), float(K.fy[i]), float(K.cx[i]), float(K.cy[i]), 1920, 1080)


def micro(fn: Callable[[], object], repeat: int, number: int = 20_000) -> float:
    """Seconds per call of ``fn``: the fastest of ``repeat`` rounds of ``number`` calls."""
    fn()
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - start) / number)
    return best


def micro_line(name: str, seconds: float, reference_name: str, reference: float, goal: str) -> None:
    print(f"{name:<38} {seconds * 1e6:9.2f} us | {reference_name:<30} {reference * 1e6:9.2f} us | "
          f"ratio {seconds / reference:7.2f}  ({goal})")


def bench_scalar(repeat: int) -> None:
    """One camera: camcal's scalar path against pyrender (and numpy by hand, glm) side by side."""
    fx, fy, cx, cy, w, h, near, far = 525.0, 530.0, 319.5, 239.5, 640, 480, 0.1, 100.0
    K = camcal.Intrinsics(fx, fy, cx, cy, w, h)
    P = camcal.projection_from_intrinsics(K, near, far)
    R = camcal.rotation_from_rvec(np.array([0.1, -0.2, 0.3]))
    t = np.array([0.1, 0.2, 3.0])
    try:
        from pyrender import IntrinsicsCamera
    except ImportError:
        print("pyrender: not installed, one-camera rows skipped")
        return
    camera = IntrinsicsCamera(fx, fy, cx, cy, near, far)

    def by_hand() -> np.ndarray:
        out = np.zeros((4, 4))
        out[0, 0], out[0, 2] = 2 * fx / w, (w - 2 * cx - 1) / w
        out[1, 1], out[1, 2] = 2 * fy / h, (2 * cy + 1 - h) / h
        out[2, 2], out[2, 3], out[3, 2] = -(far + near) / (far - near), -2 * far * near / (far - near), -1.0
        return out

    rows = [
        ("K -> P, one camera (Intrinsics built)", lambda: camcal.projection_from_intrinsics(K, near, far), "goal <= 1"),
        ("Intrinsics(...) + K -> P", lambda: camcal.projection_from_intrinsics(
            camcal.Intrinsics(fx, fy, cx, cy, w, h), near, far), "goal <= 2"),
        ("P -> K, one matrix", lambda: camcal.intrinsics_from_projection(P, w, h), "goal <= 3"),
        ("frustum_from_intrinsics, one camera", lambda: camcal.frustum_from_intrinsics(K, near, far), "goal <= 3"),
        ("P · V, one posed camera", lambda: camcal.view_projection_from_camera(K, R, t, near, far), "goal <= 3"),
        ("numpy by hand (K -> P)", by_hand, "floor"),
    ]
    try:
        import glm

        rows.append(("glm.frustum (K -> P)", lambda: glm.frustum(-0.06, 0.06, -0.05, 0.05, near, far), "floor"))
    except ImportError:
        pass
    for name, fn, goal in rows:  # alternate with the reference: a shared machine's load hits both alike
        own, reference = math.inf, math.inf
        for _ in range(repeat):
            own = min(own, micro(fn, 1))
            reference = min(reference, micro(lambda: camera.get_projection_matrix(w, h), 1))
        micro_line(name, own, "pyrender get_projection_matrix", reference, goal)


def bench_conversion(n: int, loop: int, repeat: int) -> None:
    rng = np.random.default_rng(0)
    K = cameras(n, rng)
    def zero_fill() -> np.ndarray:
        return np.full((n, 4, 4), 0.0)

    forward, floor = side_by_side(lambda: camcal.projection_from_intrinsics(K, 0.1, 100.0), zero_fill, repeat)
    line(f"K -> P, {n:,} cameras (float64)", forward, "zero-fill (N, 4, 4) output", floor, "goal <= 3")
    sizes = rng.integers(100, 4000, n)
    K_arrays = camcal.Intrinsics(fx=K.fx, fy=K.fy, cx=K.cx, cy=K.cy, width=sizes, height=sizes[::-1].copy())
    near, far = rng.uniform(0.01, 1, n), rng.uniform(10, 1000, n)
    per_camera, floor2 = side_by_side(lambda: camcal.projection_from_intrinsics(K_arrays, near, far), zero_fill,
                                      repeat)
    line("K -> P, per-camera W, H, near, far", per_camera, "zero-fill (N, 4, 4) output", floor2, "goal <= 3")
    singles = [scalar(K, i) for i in range(loop)]
    looped = best_of(lambda: [camcal.projection_from_intrinsics(k, 0.1, 100.0) for k in singles], 1) * n / loop
    line(f"K -> P, {n:,} cameras", forward, f"Python loop (scaled from {loop:,})", looped,
         f"speed-up {looped / forward:,.0f}x over the scalar fast path")
    P = camcal.projection_from_intrinsics(K, 0.1, 100.0)
    read_floor = best_of(lambda: P.sum(), repeat)
    backward, floor = side_by_side(lambda: camcal.intrinsics_from_projection(P, 1920, 1080), zero_fill, repeat)
    line(f"P -> K, {n:,} matrices (float64)", backward, "zero-fill (N, 4, 4) output", floor, "goal <= 3")
    line(f"P -> K, {n:,} matrices", backward, "read the (N, 4, 4) input once", read_floor, "reference")
    single_P = [np.asarray(P[i]) for i in range(loop)]
    looped = best_of(lambda: [camcal.intrinsics_from_projection(p, 1920, 1080) for p in single_P], 1) * n / loop
    line(f"P -> K, {n:,} matrices", backward, f"Python loop (scaled from {loop:,})", looped,
         f"speed-up {looped / backward:,.0f}x over the scalar fast path")


def bench_posed(n: int, repeat: int) -> None:
    rng = np.random.default_rng(2)
    K = cameras(n, rng)
    R = camcal.rotation_from_rvec(rng.normal(size=(n, 3)))
    t = rng.normal(size=(n, 3))
    mvp, floor = side_by_side(lambda: camcal.view_projection_from_camera(K, R, t, 0.1, 100.0, api="vulkan"),
                              lambda: np.full((n, 4, 4), 0.0), repeat)
    line(f"MVP (P · V), {n:,} posed cameras", mvp, "zero-fill (N, 4, 4) output", floor,
         "goal <= 4; includes validating every R")
    one = camcal.Intrinsics(1500.0, 1500.0, 959.5, 539.5, 1920, 1080)  # a video, a one-camera model
    mvp, floor = side_by_side(lambda: camcal.view_projection_from_camera(one, R, t, 0.1, 100.0, api="vulkan"),
                              lambda: np.full((n, 4, 4), 0.0), repeat)
    line(f"MVP (P · V), {n:,} poses, one K", mvp, "zero-fill (N, 4, 4) output", floor,
         "goal <= 4; includes validating every R")


def bench_depth(repeat: int) -> None:
    buffer = np.random.default_rng(3).uniform(0, 1, (4096, 4096)).astype(np.float32)
    linear, floor = side_by_side(lambda: camcal.distance_from_depth_buffer(buffer, 0.1, 100.0),
                                 lambda: np.multiply(buffer, 1.0, dtype=np.float32), repeat)
    line("depth buffer → metric, 4096 x 4096 f32", linear, "one pass: buffer * 1 (read+write)", floor, "goal <= 2")


def bench_cli(repeat: int) -> None:
    # bytecode caching on, as for an installed camcal (pip compiles it, as numpy's): the first
    # run below writes the checkout's __pycache__; PYTHONDONTWRITEBYTECODE would recompile each time
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"} | {"PYTHONPATH": str(ROOT)}
    command = [sys.executable, "-m", "cli", "to-gl", "--fx", "525", "--fy", "525", "--cx", "319.5", "--cy",
               "239.5", "--width", "640", "--height", "480", "--near", "0.1", "--far", "100", "--json"]
    baseline = [sys.executable, "-c", "import numpy"]

    def run(argv: list[str]) -> float:
        start = time.perf_counter()
        subprocess.run(argv, env=env, check=True, stdout=subprocess.DEVNULL)
        return time.perf_counter() - start

    def walls(argv: list[str], reference: list[str]) -> tuple[float, float]:
        """Medians of runs of ``argv`` and of ``reference`` taken in turn (load hits both alike)."""
        own, ref = [], []
        for _ in range(max(repeat, 9)):
            ref.append(run(reference))
            own.append(run(argv))
        return statistics.median(own), statistics.median(ref)

    run(command)  # writes the checkout's bytecode
    to_gl, numpy_wall = walls(command, baseline)
    line("camcal to-gl ... --json (median)", to_gl, 'python -c "import numpy"', numpy_wall, "goal <= 1.5")
    help_wall, to_gl = walls([sys.executable, "-m", "cli", "--help"], command)
    line("camcal --help (median)", help_wall, "camcal to-gl ... --json", to_gl, "goal <= 1")


def bench_torch(n: int, repeat: int) -> None:
    try:
        import torch
    except ImportError:
        print("torch: not installed (pip install 'camcal[torch]'), skipped")
        return
    devices = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
    for device in devices:
        rng = np.random.default_rng(1)
        K64 = cameras(n, rng)
        K = camcal.Intrinsics(*(torch.as_tensor(getattr(K64, f), device=device) for f in ("fx", "fy", "cx", "cy")),
                              1920, 1080)

        def sync(device: str = device) -> None:
            if device == "cuda":
                torch.cuda.synchronize()

        def forward(K: camcal.Intrinsics = K, sync: Callable[[], None] = sync) -> None:
            camcal.projection_from_intrinsics(K, 0.1, 100.0)
            sync()

        def floor(device: str = device, sync: Callable[[], None] = sync) -> None:
            torch.zeros((n, 4, 4), dtype=torch.float64, device=device)
            sync()

        line(f"torch {device}: K -> P, {n:,} cameras", best_of(forward, repeat), "torch.zeros (N, 4, 4)",
             best_of(floor, repeat), "reference")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cameras", type=int, default=1_000_000)
    parser.add_argument("--loop", type=int, default=20_000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--threads", type=int, default=None,
                        help="threads of camcal's batch kernels (camcal.set_num_threads; default: camcal's)")
    args = parser.parse_args()
    camcal.set_num_threads(args.threads)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"camcal benchmarks: numpy {np.__version__}, {os.cpu_count()} CPUs (load average {load:.2f}), "
          f"N = {args.cameras:,}, batch kernels on {camcal.get_num_threads()} thread(s)")
    bench_scalar(args.repeat)
    bench_conversion(args.cameras, args.loop, args.repeat)
    bench_posed(args.cameras, args.repeat)
    bench_depth(args.repeat)
    bench_cli(args.repeat)
    bench_torch(args.cameras, args.repeat)


if __name__ == "__main__":
    main()
