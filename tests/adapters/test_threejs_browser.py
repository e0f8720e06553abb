"""three.js in a real browser: headless Chromium renders a tilted plane through WebGLRenderer
with the camera set by camcal's snippet (pasted as is), reads the float render target back,
and every pixel's interpolated world point must project (K, R, t; OpenCV) onto that pixel's
centre to 0.01 px.

Needs Debian's chromium and three from npm; .ci/run installs both and points
CAMCAL_THREEJS at the three package folder. Skipped without them, except under CI."""

from __future__ import annotations

import functools
import http.server
import json
import os
import re
import shutil
import subprocess
import tempfile
import threading
from pathlib import Path

import numpy as np
import pytest

import camcal
from camcal.adapters import threejs
from camcal.render import reference_plane

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
THREE = Path(os.environ.get("CAMCAL_THREEJS", "/nonexistent"))
NEAR, FAR = 0.5, 50.0

PAGE = """<!doctype html><html><body><pre id="out">pending</pre>
<script type="module">
import * as THREE from './three/build/three.module.js';
const out = document.getElementById('out');
try {
  const W = %(width)d, H = %(height)d;
  const renderer = new THREE.WebGLRenderer({antialias: false});
  renderer.setPixelRatio(1);
  renderer.setSize(W, H);
  const target = new THREE.WebGLRenderTarget(W, H, {type: THREE.FloatType, format: THREE.RGBAFormat,
    minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter, depthBuffer: true});
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.Float32BufferAttribute(%(vertices)s, 3));
  geometry.setIndex(%(triangles)s);
  const material = new THREE.ShaderMaterial({glslVersion: THREE.GLSL3, side: THREE.DoubleSide,
    vertexShader: `out vec3 vWorld;
      void main() { vec4 w = modelMatrix * vec4(position, 1.0); vWorld = w.xyz;
                    gl_Position = projectionMatrix * viewMatrix * w; }`,
    fragmentShader: `in vec3 vWorld; out vec4 colour; void main() { colour = vec4(vWorld, 1.0); }`});
  const scene = new THREE.Scene();
  scene.add(new THREE.Mesh(geometry, material));
  const camera = new THREE.%(camera_class)s();
%(snippet)s
  renderer.setRenderTarget(target);
  renderer.setClearColor(0x000000, 0.0);
  renderer.render(scene, camera);
  const pixels = new Float32Array(W * H * 4);
  renderer.readRenderTargetPixels(target, 0, 0, W, H, pixels);
  out.textContent = JSON.stringify({revision: THREE.REVISION, pixels: Array.from(pixels)});
} catch (e) { out.textContent = JSON.stringify({error: String(e)}); }
</script></body></html>
"""


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:
        pass


def render_in_chromium(page: str) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        (root / "index.html").write_text(page)
        (root / "three").symlink_to(THREE.resolve())
        handler = functools.partial(_QuietHandler, directory=folder)
        server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
        thread = threading.Thread(target=server.serve_forever, daemon=True)
        thread.start()
        try:
            profile = root / "profile"
            profile.mkdir()
            done = subprocess.run(
                [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--no-first-run", "--disable-sync", f"--user-data-dir={profile}",
                 "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--virtual-time-budget=20000",
                 "--dump-dom", f"http://127.0.0.1:{server.server_address[1]}/index.html"],
                capture_output=True, text=True, timeout=180, check=False)
        finally:
            server.shutdown()
            server.server_close()
    match = re.search(r'<pre id="out">(.*?)</pre>', done.stdout, re.DOTALL)
    assert match, f"no result in the page (chromium exit {done.returncode}): {done.stderr[-2000:]}"
    result = json.loads(match.group(1).replace("&quot;", '"'))
    assert "error" not in result, result
    return result


def available() -> bool:
    return Path(CHROMIUM).is_file() and (THREE / "build" / "three.module.js").is_file()


pytestmark = pytest.mark.skipif(not available() and os.environ.get("CI") != "true",
                                reason="needs chromium and three from npm (CAMCAL_THREEJS); .ci/run installs both")


def plane_mesh(K: camcal.Intrinsics, R: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """camcal's reference plane (camcal.render.reference_plane: 16 px past every image
    border, at depths inside near..far), in world coordinates. Its corners sit on whole window
    coordinates, so the rasterizer's sub-pixel snapping of vertices moves nothing."""
    scene = reference_plane(K, NEAR, FAR).scene(api="opengl")
    corners = np.asarray(scene["attributes"], dtype=np.float64)  # OpenCV camera frame
    return (corners - t) @ R, np.asarray(scene["triangles"])


@pytest.mark.parametrize("camera_class", ["Camera", "PerspectiveCamera"])
def test_threejs_webgl_lands_pixels_to_a_hundredth(camera_class):
    K = camcal.Intrinsics(fx=71.3, fy=64.9, cx=29.1, cy=23.7, width=65, height=41, skew=1.7)
    R = camcal.rotation_from_rvec(np.array([0.3, -0.5, 0.2]))
    t = np.array([0.4, -1.2, 2.5])
    adapter = threejs(K, NEAR, FAR, rotation=R, translation=t)
    vertices, triangles = plane_mesh(K, R, t)
    page = PAGE % {"width": K.width, "height": K.height, "camera_class": camera_class,
                   "vertices": json.dumps(vertices.ravel().tolist()),
                   "triangles": json.dumps(triangles.ravel().tolist()),
                   "snippet": adapter.snippet("camera")}
    result = render_in_chromium(page)
    pixels = np.array(result["pixels"], dtype=np.float64).reshape(K.height, K.width, 4)
    covered = pixels[..., 3] == 1.0
    assert covered.all(), f"{(~covered).sum()} pixels not covered by the plane"
    rows, columns = np.mgrid[0:K.height, 0:K.width]
    world = pixels[..., :3].reshape(-1, 3)
    camera = world @ R.T + t
    projected = camera @ np.asarray(K.matrix(), dtype=float).T
    uv = projected[:, :2] / projected[:, 2:]
    # GL row 0 is the bottom of the image: OpenCV row v = H - 1 - row
    expected = np.stack([columns.ravel(), (K.height - 1 - rows).ravel()], axis=1)
    error = np.abs(uv - expected).max()
    assert error <= 0.01, f"three r{result['revision']}: max error {error:.4g} px"
