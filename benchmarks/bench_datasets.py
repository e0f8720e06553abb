"""Datasets as batches: camcal's readers against plain Python, side by side in one run.

    python benchmarks/bench_datasets.py [--images 100000] [--frames 100000]
                                        [--model-images 3200] [--keypoints 4000] [--repeat 3]

Writes synthetic datasets to a temporary folder, then prints for each row camcal's time, the
reference time and their ratio (best of --repeat runs):
- images.txt of --images images (two lines per image, empty POINTS2D lines):
  ``camcal.load_batch`` against splitting the lines into ints, floats and names in plain Python;
- transforms.json of --frames frames: ``camcal.load_batch`` against ``json.load``;
- a COLMAP model whose images.txt has --keypoints POINTS2D triples per image (3,200 x 4,000 is
  about 330 MB, written as COLMAP does: 17 digits, a space after each field):
  ``camcal.load_batch``, streaming it, against reading the file line by line;
  its peak memory (tracemalloc) is printed too;
- the (N, 4, 4) view-projection matrices of the 100,000-image batch;
- ``python -m cli to-gl --input sparse --all -o out.npz`` on the --images model, end to end as a
  subprocess (target <= 2 s), against the floor any Python tool pays for the same result:
  ``python -c "import numpy"`` start-up + the plain-Python line split of images.txt + ``np.savez``
  of the same arrays;
- ``python -m cli info`` on the images.txt and the transforms.json (a text summary of every
  camera), against a fresh process that only reads the file with ``camcal.load_batch``.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import subprocess
import sys
import tempfile
import tracemalloc
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench import best_of  # noqa: E402  (the same timing rule as bench.py)

import camcal  # noqa: E402


def row(label: str, ours: float, reference: float, reference_label: str, target: str) -> None:
    print(f"{label:<44} camcal {ours * 1e3:9.1f} ms   {reference_label:<26} {reference * 1e3:9.1f} ms   "
          f"ratio {ours / reference:5.2f}   (target {target})")


def _quaternions(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 0] < 0] *= -1
    return q


def write_model(folder: Path, images: int, keypoints: int, rng: np.random.Generator) -> None:
    """cameras.txt (2 cameras) and images.txt with ``keypoints`` POINTS2D triples per image."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "cameras.txt").write_text("# Camera list\n1 PINHOLE 1920 1080 1500 1500 960 540\n"
                                        "2 SIMPLE_RADIAL 4000 3000 3000 2000 1500 -0.01\n")
    q = _quaternions(rng, images)
    t = rng.uniform(-10, 10, size=(images, 3))
    if keypoints:
        xy = rng.uniform(0, 1000, size=(keypoints, 2))
        ids = rng.integers(-1, 100000, size=keypoints)
        points = "".join(f"{x!r} {y!r} {i} " for (x, y), i in zip(xy.tolist(), ids.tolist(), strict=True))
    else:
        points = ""
    with open(folder / "images.txt", "w") as stream:
        stream.write("# Image list with two lines of data per image:\n#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, "
                     "CAMERA_ID, NAME\n#   POINTS2D[] as (X, Y, POINT3D_ID)\n")
        for i in range(images):
            values = " ".join(repr(float(v)) for v in (*q[i], *t[i]))
            stream.write(f"{i + 1} {values} {1 + i % 2} frame_{i:06d}.jpg\n{points}\n")


def plain_images(path: Path) -> list[tuple[int, list[float], int, str]]:
    """The reference: split every data line, images as (id, 7 floats, camera id, name)."""
    out = []
    with open(path) as stream:
        lines = [line for line in stream if not line.startswith("#")]
    for i in range(0, len(lines), 2):
        parts = lines[i].split()
        out.append((int(parts[0]), [float(v) for v in parts[1:8]], int(parts[8]), parts[9]))
    return out


def read_lines(path: Path) -> int:
    """The streaming floor: read the file line by line, holding nothing."""
    count = 0
    with open(path) as stream:
        for _ in stream:
            count += 1
    return count


def cli_to_npz(model: Path, out: Path) -> None:
    """The CLI end to end: a fresh ``python -m cli`` process writing every image's matrices."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    subprocess.run([sys.executable, "-m", "cli", "to-gl", "--input", str(model), "--all", "--near", "0.1", "--far",
                    "100", "-o", str(out), "--quiet"], check=True, env=env, cwd=ROOT, stderr=subprocess.DEVNULL)


def cli_info(path: Path) -> None:
    """``camcal info FILE`` in a fresh process, its text thrown away."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    subprocess.run([sys.executable, "-m", "cli", "info", str(path)], check=True, env=env, cwd=ROOT,
                   stdout=subprocess.DEVNULL)


def process_load(path: Path) -> None:
    """A fresh process that only reads FILE with ``camcal.load_batch``: the floor of ``info``."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    subprocess.run([sys.executable, "-c", "import sys, camcal; camcal.load_batch(sys.argv[1])", str(path)],
                   check=True, env=env, cwd=ROOT)


def python_start() -> None:
    subprocess.run([sys.executable, "-c", "import numpy"], check=True)


def write_transforms(path: Path, frames: int, rng: np.random.Generator) -> None:
    q = _quaternions(rng, frames)
    w, x, y, z = q.T
    R = np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                  np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                  np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)
    T = np.zeros((frames, 4, 4))
    T[:, :3, :3] = R
    T[:, :3, 3] = rng.uniform(-5, 5, size=(frames, 3))
    T[:, 3, 3] = 1
    document = {"w": 800, "h": 800, "fl_x": 1111.0, "fl_y": 1111.0, "cx": 400.0, "cy": 400.0,
                "frames": [{"file_path": f"images/{i:06d}.png", "transform_matrix": T[i].tolist()}
                           for i in range(frames)]}
    path.write_text(json.dumps(document, indent=2))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--images", type=int, default=100_000)
    parser.add_argument("--frames", type=int, default=100_000)
    parser.add_argument("--model-images", type=int, default=3_200)
    parser.add_argument("--keypoints", type=int, default=4_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        sparse = root / "sparse"
        write_model(sparse, args.images, 0, rng)
        images = sparse / "images.txt"
        ours = best_of(lambda: camcal.load_batch(images), args.repeat)
        reference = best_of(lambda: plain_images(images), args.repeat)
        row(f"images.txt, {args.images} images", ours, reference, "plain-Python line split", "<= 1 s, ratio <= 3")

        batch = camcal.load_batch(images)
        floor = best_of(lambda: np.zeros((len(batch), 4, 4)) + 1.0, args.repeat)
        vp = best_of(lambda: batch.view_projection(0.1, 100.0), args.repeat)
        row(f"view_projection, {len(batch)} images", vp, floor, "zero-fill (N,4,4) + add", "-")

        out = root / "matrices.npz"
        ours = best_of(lambda: cli_to_npz(sparse, out), args.repeat)
        with np.load(out, allow_pickle=False) as data:
            arrays = dict(data)
        start = best_of(python_start, args.repeat)
        parse = best_of(lambda: plain_images(images), args.repeat)
        save = best_of(lambda: np.savez(io.BytesIO(), **arrays), args.repeat)
        row(f"CLI to-gl --all -o .npz, {args.images} images", ours, start + parse + save,
            "start-up+line split+savez", "<= 2 s")
        print(f"{'':<44} reference parts: python -c 'import numpy' {start * 1e3:.1f} ms, line split "
              f"{parse * 1e3:.1f} ms, np.savez {save * 1e3:.1f} ms ({out.stat().st_size / 2**20:.0f} MiB)")

        ours = best_of(lambda: cli_info(images), args.repeat)
        reference = best_of(lambda: process_load(images), args.repeat)
        row(f"CLI info, images.txt of {args.images} images", ours, reference, "a process load_batch-ing it", "-")

        transforms = root / "transforms.json"
        write_transforms(transforms, args.frames, rng)
        ours = best_of(lambda: cli_info(transforms), args.repeat)
        reference = best_of(lambda: process_load(transforms), args.repeat)
        row(f"CLI info, transforms.json of {args.frames}", ours, reference, "a process load_batch-ing it", "-")

        def json_load() -> object:
            with open(transforms) as stream:
                return json.load(stream)

        ours = best_of(lambda: camcal.load_batch(transforms), args.repeat)
        reference = best_of(json_load, args.repeat)
        row(f"transforms.json, {args.frames} frames", ours, reference, "json.load", "ratio <= 3")

        big = root / "big"
        write_model(big, args.model_images, args.keypoints, rng)
        size = (big / "images.txt").stat().st_size
        ours = best_of(lambda: camcal.load_batch(big), args.repeat)
        reference = best_of(lambda: read_lines(big / "images.txt"), args.repeat)
        row(f"model, {args.model_images} x {args.keypoints} POINTS2D ({size / 2**20:.0f} MiB)", ours, reference,
            "read line by line", "ratio <= 2")
        tracemalloc.start()
        camcal.load_batch(big)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        print(f"{'':<44} peak Python memory while streaming it: {peak / 2**20:.1f} MiB "
              f"(the file is {size / 2**20:.0f} MiB)")


if __name__ == "__main__":
    main()
