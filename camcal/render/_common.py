"""What every backend shares: the result type, the error, the validated job, the probe."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from dataclasses import dataclass

import numpy as np

from ..errors import CamcalError

__all__ = [
    "BACKENDS",
    "DEPTH_FORMATS",
    "ORIGINS",
    "PROBE_TIMEOUT_S",
    "RenderJob",
    "RenderResult",
    "RendererUnavailable",
    "require_module",
    "run_probe",
]

BACKENDS = ("opengl", "webgpu", "vulkan")
DEPTH_FORMATS = ("depth24", "depth32f")
ORIGINS = ("lower_left", "upper_left")

#: Seconds a driver probe (run in a child process) may take before the backend counts as
#: unavailable. Starting llvmpipe or lavapipe takes well under a second; a driver that hangs
#: must not hang the caller. Override with the environment variable CAMCAL_PROBE_TIMEOUT_S.
PROBE_TIMEOUT_S = float(os.environ.get("CAMCAL_PROBE_TIMEOUT_S", "30"))


class RendererUnavailable(CamcalError, RuntimeError):
    """A rendering backend cannot start here.

    The one-line message names what is missing and the command that installs it, e.g.
    ``opengl backend needs the Python package moderngl: pip install 'moderngl>=5.8'``.
    """


@dataclass(frozen=True)
class RenderResult:
    """What a real rasterizer drew, read back with row 0 the top image row.

    Attributes:
        attributes: (H, W, 3) float32, the perspective-correct interpolated vertex attribute
            at each pixel centre; NaN where no triangle covered the pixel.
        covered: (H, W) bool, True where a fragment was written.
        depth: (H, W) float64, the window depth read back from the depth buffer (the clear
            value where nothing was drawn: 1.0, or 0.0 with reversed Z).
        renderer: the driver's renderer string, e.g. ``"llvmpipe (LLVM 15.0.6, 256 bits)"``.
        backend: ``"opengl"``, ``"webgpu"`` or ``"vulkan"``.
    """

    attributes: np.ndarray
    covered: np.ndarray
    depth: np.ndarray
    renderer: str
    backend: str


@dataclass(frozen=True)
class RenderJob:
    """Validated, backend-neutral input to one draw (see :func:`camcal.render.rasterize`)."""

    matrix: np.ndarray  # (4, 4) float64, clip = matrix @ [x, y, z, 1]
    width: int
    height: int
    positions: np.ndarray  # (N, 3) float32
    triangles: np.ndarray  # (M, 3) uint32
    attributes: np.ndarray  # (N, 3) float32
    depth_zero_to_one: bool
    reversed_z: bool
    depth_format: str
    origin: str

    @property
    def depth_clear(self) -> float:
        """1.0 with depth test LESS, 0.0 with GREATER for reversed Z."""
        return 0.0 if self.reversed_z else 1.0

    @property
    def vertex_data(self) -> np.ndarray:
        """(N, 6) float32: position then attribute, interleaved, C order."""
        return np.ascontiguousarray(np.hstack([self.positions, self.attributes]), np.float32)


def require_module(module: str, backend: str, install: str) -> None:
    """Raise :class:`RendererUnavailable` unless the Python ``module`` can be imported."""
    if importlib.util.find_spec(module) is None:
        raise RendererUnavailable(
            f"{backend} backend needs the Python package {module}: {install}"
        )


def run_probe(backend: str, code: str, install_hint: str) -> str:
    """Run ``code`` in a child Python with a bounded timeout; return its last stdout line.

    The child starts the driver and prints the renderer string. A crash, an error or a hang
    past :data:`PROBE_TIMEOUT_S` raises :class:`RendererUnavailable` with the child's last
    error line and ``install_hint``.
    """
    try:
        done = subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            timeout=PROBE_TIMEOUT_S,
            stdin=subprocess.DEVNULL,
        )
    except subprocess.TimeoutExpired:
        raise RendererUnavailable(
            f"{backend} backend: starting the driver took over {PROBE_TIMEOUT_S:g} s; "
            f"{install_hint}"
        ) from None
    lines = done.stdout.strip().splitlines()
    if done.returncode == 0 and lines:
        return lines[-1]
    errors = [line.strip() for line in done.stderr.strip().splitlines() if line.strip()]
    reason = errors[-1] if errors else f"exit status {done.returncode}"
    raise RendererUnavailable(f"{backend} backend cannot start ({reason}); {install_hint}")
