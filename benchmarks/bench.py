"""camcal speed, as ratios measured side by side in one run (never in tests).

    python benchmarks/bench.py [--cameras 1000000] [--loop 20000] [--repeat 5]

Each line prints camcal's time next to its reference and the ratio:
- batch conversion of N cameras against the memory floor (zero-filling the (N, 4, 4) output,
  or reading N matrices) and against a Python loop over the scalar API (timed on --loop
  cameras and scaled to N);
- the CLI's `camcal to-gl … --json` wall time against `python -c "import numpy"`;
- MVP construction for N posed cameras and linearizing a 4096 x 4096 float32 depth buffer,
  each against its memory floor;
- the torch path on the CPU, and on CUDA when a GPU is present.
"""

from __future__ import annotations

import argparse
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


def line(name: str, seconds: float, reference_name: str, reference: float, goal: str) -> None:
    ratio = seconds / reference
    print(f"{name:<38} {seconds * 1e3:9.1f} ms | {reference_name:<30} {reference * 1e3:9.1f} ms | "
          f"ratio {ratio:7.2f}  ({goal})")


def cameras(n: int, rng: np.random.Generator) -> camcal.Intrinsics:
    return camcal.Intrinsics(fx=rng.uniform(300, 3000, n), fy=rng.uniform(300, 3000, n),
                             cx=rng.uniform(0, 1920, n), cy=rng.uniform(0, 1080, n), width=1920, height=1080)


def scalar(K: camcal.Intrinsics, i: int) -> camcal.Intrinsics:
    return camcal.Intrinsics(float(K.fx[i]), float(K.fy[i]), float(K.cx[i]), float(K.cy[i]), 1920, 1080)


def bench_conversion(n: int, loop: int, repeat: int) -> None:
    rng = np.random.default_rng(0)
    K = cameras(n, rng)
    floor = best_of(lambda: np.full((n, 4, 4), 0.0), repeat)
    forward = best_of(lambda: camcal.projection_from_intrinsics(K, 0.1, 100.0), repeat)
    line(f"K -> P, {n:,} cameras (float64)", forward, "zero-fill (N, 4, 4) output", floor, "goal <= 3")
    singles = [scalar(K, i) for i in range(loop)]
    looped = best_of(lambda: [camcal.projection_from_intrinsics(k, 0.1, 100.0) for k in singles], 1) * n / loop
    line(f"K -> P, {n:,} cameras", forward, f"Python loop (scaled from {loop:,})", looped,
         f"speed-up {looped / forward:,.0f}x, goal >= 200x")
    P = camcal.projection_from_intrinsics(K, 0.1, 100.0)
    read_floor = best_of(lambda: P.sum(), repeat)
    backward = best_of(lambda: camcal.intrinsics_from_projection(P, 1920, 1080), repeat)
    line(f"P -> K, {n:,} matrices (float64)", backward, "zero-fill (N, 4, 4) output", floor, "goal <= 3")
    line(f"P -> K, {n:,} matrices", backward, "read the (N, 4, 4) input once", read_floor, "reference")
    single_P = [np.asarray(P[i]) for i in range(loop)]
    looped = best_of(lambda: [camcal.intrinsics_from_projection(p, 1920, 1080) for p in single_P], 1) * n / loop
    line(f"P -> K, {n:,} matrices", backward, f"Python loop (scaled from {loop:,})", looped,
         f"speed-up {looped / backward:,.0f}x, goal >= 200x")


def bench_posed(n: int, repeat: int) -> None:
    rng = np.random.default_rng(2)
    K = cameras(n, rng)
    R = camcal.rotation_from_rvec(rng.normal(size=(n, 3)))
    t = rng.normal(size=(n, 3))
    floor = best_of(lambda: np.full((n, 4, 4), 0.0), repeat)
    mvp = best_of(lambda: camcal.view_projection_from_camera(K, R, t, 0.1, 100.0, api="vulkan"), repeat)
    line(f"MVP (P · V), {n:,} posed cameras", mvp, "zero-fill (N, 4, 4) output", floor,
         "reference; includes validating every R")


def bench_depth(repeat: int) -> None:
    buffer = np.random.default_rng(3).uniform(0, 1, (4096, 4096)).astype(np.float32)
    floor = best_of(lambda: np.multiply(buffer, 1.0, dtype=np.float32), repeat)
    linear = best_of(lambda: camcal.distance_from_depth_buffer(buffer, 0.1, 100.0), repeat)
    line("depth buffer → metric, 4096 x 4096 f32", linear, "one pass: buffer * 1 (read+write)", floor, "reference")


def bench_cli(repeat: int) -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    command = [sys.executable, "-m", "cli", "to-gl", "--fx", "525", "--fy", "525", "--cx", "319.5", "--cy",
               "239.5", "--width", "640", "--height", "480", "--near", "0.1", "--far", "100", "--json"]
    baseline = [sys.executable, "-c", "import numpy"]

    def wall(argv: list[str]) -> float:
        runs = []
        for _ in range(max(repeat, 5)):
            start = time.perf_counter()
            subprocess.run(argv, env=env, check=True, stdout=subprocess.DEVNULL)
            runs.append(time.perf_counter() - start)
        return statistics.median(runs)

    wall(command)
    line("camcal to-gl ... --json (median)", wall(command), 'python -c "import numpy"', wall(baseline), "goal <= 1.5")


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

        def sync() -> None:
            if device == "cuda":
                torch.cuda.synchronize()

        def forward() -> None:
            camcal.projection_from_intrinsics(K, 0.1, 100.0)
            sync()

        def floor() -> None:
            torch.zeros((n, 4, 4), dtype=torch.float64, device=device)
            sync()

        line(f"torch {device}: K -> P, {n:,} cameras", best_of(forward, repeat), "torch.zeros (N, 4, 4)",
             best_of(floor, repeat), "reference")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cameras", type=int, default=1_000_000)
    parser.add_argument("--loop", type=int, default=20_000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    print(f"camcal benchmarks: numpy {np.__version__}, {os.cpu_count()} CPUs, N = {args.cameras:,}")
    bench_conversion(args.cameras, args.loop, args.repeat)
    bench_posed(args.cameras, args.repeat)
    bench_depth(args.repeat)
    bench_cli(args.repeat)
    bench_torch(args.cameras, args.repeat)


if __name__ == "__main__":
    main()
