"""camcal's batch conversions on dask arrays far larger than memory, chunk by chunk on dask's
local scheduler, each with its peak resident memory.

    python benchmarks/bench_dask.py [--cameras 100000000] [--chunk 1000000] [--pixels 32768]

Rows: K -> P and P · V for --cameras cameras, P -> K for as many matrices (built lazily from
the cameras), and depth buffer -> metres for a --pixels x --pixels float32 buffer. The inputs
are generated lazily and the results are never materialised: a reduction of each is computed,
so memory is bounded by the chunks in flight, independent of N. Each row runs in a process of
its own, so that its peak resident memory (ru_maxrss) is its own. The same graphs run on a
cluster with dask.distributed.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import camcal  # noqa: E402

CASES = ("K -> P", "P -> K", "P · V", "depth -> metres")


def lazy_cameras(n: int, chunk: int) -> camcal.Intrinsics:
    import dask.array as da

    rng = da.random.default_rng(0)
    fx = rng.uniform(300, 3000, n, chunks=chunk)
    return camcal.Intrinsics(fx=fx, fy=fx * 1.001, cx=959.5, cy=539.5, width=1920, height=1080)


def run(case: str, n: int, chunk: int, pixels: int) -> tuple[str, float, float]:
    """``(what, seconds, full result in bytes)`` of one case."""
    import dask.array as da

    if case == "K -> P":
        work = camcal.projection_from_intrinsics(lazy_cameras(n, chunk), 0.1, 100.0)[:, 0, 0].sum()
        what, size = f"{n:,} cameras", n * 128
    elif case == "P -> K":
        P = camcal.projection_from_intrinsics(lazy_cameras(n, chunk), 0.1, 100.0)
        K, near, far = camcal.intrinsics_from_projection(P, 1920, 1080)
        work = K.fx.sum() + near.sum() + far.sum()
        what, size = f"{n:,} matrices (built lazily)", n * 7 * 8
    elif case == "P · V":
        rvec = da.random.default_rng(1).normal(size=(n, 3), chunks=(chunk, 3))
        R = rvec.map_blocks(camcal.rotation_from_rvec, new_axis=2, chunks=(rvec.chunks[0], (3,), (3,)), dtype=float)
        t = da.random.default_rng(2).normal(size=(n, 3), chunks=(chunk, 3))
        work = camcal.view_projection_from_camera(lazy_cameras(n, chunk), R, t, 0.1, 100.0)[:, 2, 3].sum()
        what, size = f"{n:,} posed cameras", n * 128
    else:
        side = max(1, int(chunk**0.5))
        buffer = da.random.default_rng(3).uniform(0, 1, (pixels, pixels), chunks=(side * 4, side * 4))
        buffer = buffer.astype("float32")
        work = camcal.distance_from_depth_buffer(buffer, 0.1, 100.0).sum()
        what, size = f"{pixels:,}² float32 buffer", pixels * pixels * 4
    start = time.perf_counter()
    work.compute(scheduler="threads")
    return what, time.perf_counter() - start, size


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cameras", type=int, default=100_000_000)
    parser.add_argument("--chunk", type=int, default=1_000_000)
    parser.add_argument("--pixels", type=int, default=32768)
    parser.add_argument("--case", choices=CASES, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.case:  # one row, in this process
        what, seconds, size = run(args.case, args.cameras, args.chunk, args.pixels)
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(f"{args.case + ', ' + what:<52} {seconds:7.1f} s | peak RSS {peak:7,.0f} MiB | "
              f"full result {size / 2**30:6.1f} GiB")
        return
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"camcal on dask: chunks of {args.chunk:,}, local threaded scheduler, {os.cpu_count()} CPUs "
          f"(load average {load:.2f})")
    for case in CASES:
        subprocess.run([sys.executable, __file__, "--case", case, "--cameras", str(args.cameras), "--chunk",
                        str(args.chunk), "--pixels", str(args.pixels)], check=True)


if __name__ == "__main__":
    main()
