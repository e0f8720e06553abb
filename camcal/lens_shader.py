"""The lens as a fragment shader (GLSL, HLSL, WGSL), and the map as an ST-map EXR
(docs/distortion.md, "A shader instead of a map" and "ST maps").

:func:`distortion_shader` writes a fragment shader for one :class:`~camcal.DistortedRender`
(a single pinhole render): for its fragment's pixel (u, v) of the distorted image (OpenCV
convention) it inverts the lens exactly as :func:`camcal.rays_from_pixels` does (the tilt
undone as a homography, a safeguarded Newton–bisection on the radial profile or on θd(θ),
then 2-D Newton for the tangential, prism terms), in float32, and samples the pinhole
render at K_r (x, y, 1): the same render pixel as ``map_x``, ``map_y`` within 1e-3 px.
The camera and render constants are baked into the source; the shader has one input, the
render image. Sampling reads texels (``texelFetch``, ``Texture2D.Load``, ``textureLoad``)
and interpolates bilinearly itself, in float32, so unfilterable rgba32float textures work
and no driver's filtering precision enters; it falls back to the nearest texel next to an
uncovered one (alpha < 0.5), and ``interpolation="nearest"`` never blends (depth, ids).

Window conventions: GLSL reads ``gl_FragCoord`` with OpenGL's default lower-left origin
(the output's row 0 is the image's bottom row, as ``glReadPixels`` returns it); HLSL's
``SV_Position`` and WGSL's ``@builtin(position)`` have their origin at the top left. The
render texture's row 0 is its bottom image row for GLSL (an OpenGL render target drawn with
camcal's ``"opengl"`` projection) and its top image row for HLSL and WGSL (a Vulkan,
Direct3D or WebGPU render target); ``texture_origin`` overrides it.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._checks import check_choice, check_instance, check_path
from .errors import CamcalError
from .lens import lens_from_camera
from .lens_render import DistortedRender

__all__ = ["SHADER_LANGUAGES", "distortion_shader", "read_st_map", "run_distortion_shader", "st_map", "write_st_map"]

SHADER_LANGUAGES = ("glsl", "hlsl", "wgsl")
TOLERANCE_PX = 1e-3
"""How far (in distorted pixels) the shader's float32 lens equation may miss and still count."""

_MODEL = {"pinhole": 0, "plumb_bob": 1, "rational_polynomial": 1, "thin_prism": 1, "tilted": 1, "equidistant": 2}


def _constants(result: DistortedRender) -> dict[str, float]:
    lens = lens_from_camera(result.camera)
    K = result.render_intrinsics
    c = lens.coefficients
    values = {
        "FX": lens.fx,
        "FY": lens.fy,
        "CX": lens.cx,
        "CY": lens.cy,
        "SKEW": lens.skew,
        "W": lens.width,
        "H": lens.height,
        "LIMIT": lens.limit,
        "RFX": float(K.fx),
        "RFY": float(K.fy),
        "RCX": float(K.cx),
        "RCY": float(K.cy),
        "RW": float(K.width),
        "RH": float(K.height),
        "TOL": TOLERANCE_PX / max(lens.fx, lens.fy),
    }
    if lens.is_fisheye:
        values.update({name.upper(): c[name] for name in ("k1", "k2", "k3", "k4")})
    else:
        names = ("k1", "k2", "k3", "k4", "k5", "k6", "p1", "p2", "s1", "s2", "s3", "s4")
        values.update({name.upper(): c.get(name, 0.0) for name in names})
        inverse = np.linalg.inv(lens.tilt)
        values.update({f"TI{i}{j}": float(inverse[i, j]) for i in range(3) for j in range(3)})
    return values


def _literal(value: float | bool) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    text = repr(float(value))
    return text if ("." in text or "e" in text) else text + ".0"


# The shader is written once, in a neutral notation that _translate spells as GLSL, HLSL or
# WGSL: WGSL's declarations (``fn f(a: f32) -> v2 {``, ``let x: f32 = …;``, ``var`` for a local
# that changes, ``const K: f32 = …;``), the type names f32, i32, bool, v2, v3, v4 (float
# vectors) and ``mix``. Everything else (operators, if/else, for, swizzles, the built-ins dot,
# length, floor, min, max, abs, tan) is written the same in all three languages.

# The radial profile of each model (increasing on [0, LIMIT]) and its slope: r a(r^2) for the
# standard model (r the undistorted normalized radius), theta_d(theta) for the equidistant one.
_STANDARD_PROFILE = """
fn radial(r2: f32) -> f32 { return (1.0 + r2 * (K1 + r2 * (K2 + r2 * K3))) / (1.0 + r2 * (K4 + r2 * (K5 + r2 * K6))); }
fn radial_slope(r2: f32) -> f32 {
    let n: f32 = 1.0 + r2 * (K1 + r2 * (K2 + r2 * K3));
    let d: f32 = 1.0 + r2 * (K4 + r2 * (K5 + r2 * K6));
    return ((K1 + r2 * (2.0 * K2 + 3.0 * r2 * K3)) * d - n * (K4 + r2 * (2.0 * K5 + 3.0 * r2 * K6))) / (d * d);
}
fn profile(r: f32) -> f32 { return r * radial(r * r); }
fn profile_slope(r: f32) -> f32 { return radial(r * r) + 2.0 * r * r * radial_slope(r * r); }
"""

_FISHEYE_PROFILE = """
fn profile(t: f32) -> f32 { let t2: f32 = t * t; return t * (1.0 + t2 * (K1 + t2 * (K2 + t2 * (K3 + t2 * K4)))); }
fn profile_slope(t: f32) -> f32 {
    let t2: f32 = t * t;
    return 1.0 + t2 * (3.0 * K1 + t2 * (5.0 * K2 + t2 * (7.0 * K3 + t2 * 9.0 * K4)));
}
"""

_INVERT_PROFILE = """
// the x in [0, LIMIT] with profile(x) = y: safeguarded Newton (bisection where a step leaves the bracket)
fn invert_profile(y: f32) -> f32 {
    var lo: f32 = 0.0;
    var hi: f32 = LIMIT;
    var x: f32 = min(y, LIMIT);
    for (var i: i32 = 0; i < 40; i++) {
        let f: f32 = profile(x) - y;
        if (f > 0.0) { hi = x; } else { lo = x; }
        let next: f32 = x - f / profile_slope(x);
        if (next > lo && next < hi) { x = next; } else { x = 0.5 * (lo + hi); }
    }
    return x;
}
"""

_STANDARD_UNDISTORT = """
fn distort(p: v2) -> v2 {
    let r2: f32 = dot(p, p);
    let a: f32 = radial(r2);
    return v2(p.x * a + 2.0 * P1 * p.x * p.y + P2 * (r2 + 2.0 * p.x * p.x) + r2 * (S1 + S2 * r2),
              p.y * a + P1 * (r2 + 2.0 * p.y * p.y) + 2.0 * P2 * p.x * p.y + r2 * (S3 + S4 * r2));
}
fn jacobian(p: v2) -> v4 {
    let r2: f32 = dot(p, p);
    let a: f32 = radial(r2);
    let da: f32 = radial_slope(r2);
    let qx: f32 = S1 + 2.0 * S2 * r2;
    let qy: f32 = S3 + 2.0 * S4 * r2;
    return v4(a + 2.0 * p.x * p.x * da + 2.0 * P1 * p.y + 6.0 * P2 * p.x + 2.0 * p.x * qx,
              2.0 * p.x * p.y * da + 2.0 * P1 * p.x + 2.0 * P2 * p.y + 2.0 * p.y * qx,
              2.0 * p.x * p.y * da + 2.0 * P1 * p.x + 2.0 * P2 * p.y + 2.0 * p.x * qy,
              a + 2.0 * p.y * p.y * da + 6.0 * P1 * p.y + 2.0 * P2 * p.x + 2.0 * p.y * qy);
}
// (x, y, valid) = the normalized pinhole point X/Z, Y/Z that the lens images at distorted pd
fn undistort(pd: v2) -> v3 {
    let h: v3 = v3(TI00 * pd.x + TI01 * pd.y + TI02, TI10 * pd.x + TI11 * pd.y + TI12,
                   TI20 * pd.x + TI21 * pd.y + TI22);
    if (h.z <= 0.0) { return v3(0.0, 0.0, 0.0); }
    let t: v2 = h.xy / h.z;
    let rho: f32 = length(t);
    let r: f32 = invert_profile(rho);  // r a(r^2) = rho
    var p: v2 = t;
    if (rho > 0.0) { p = t * (r / rho); }
    for (var i: i32 = 0; i < 8; i++) {  // Newton on the full model
        let e: v2 = distort(p) - t;
        let j: v4 = jacobian(p);
        let det: f32 = j.x * j.w - j.y * j.z;
        p = p - v2(j.w * e.x - j.y * e.y, j.x * e.y - j.z * e.x) / det;
    }
    let j: v4 = jacobian(p);
    let ok: bool = length(p) < LIMIT && j.x * j.w - j.y * j.z > 0.0 && length(distort(p) - t) <= TOL * max(1.0, rho);
    return v3(p.x, p.y, f32(ok));
}
"""

_FISHEYE_UNDISTORT = """
fn undistort(pd: v2) -> v3 {
    let td: f32 = length(pd);
    let t: f32 = invert_profile(td);  // theta_d(theta) = td
    let ok: bool = t < LIMIT && t < 1.5707 && abs(profile(t) - td) <= TOL * max(1.0, td);
    var s: f32 = 1.0;
    if (td > 0.0) { s = tan(t) / td; }
    return v3(pd.x * s, pd.y * s, f32(ok));
}
"""

_PINHOLE = """
fn undistort(pd: v2) -> v3 { return v3(pd.x, pd.y, 1.0); }
"""

_LENS_CODE = {
    0: _PINHOLE,
    1: _STANDARD_PROFILE + _INVERT_PROFILE + _STANDARD_UNDISTORT,
    2: _FISHEYE_PROFILE + _INVERT_PROFILE + _FISHEYE_UNDISTORT,
}

# load_texel(c, r), the texel at column c and texture row r, comes with each language's
# resources; texel(c, r) takes image rows (row 0 the top).
_SAMPLE = """
fn texel(c: i32, r: i32) -> v4 {
    var row: i32 = r;
    if (TEXTURE_ROW0_BOTTOM) { row = i32(RH) - 1 - r; }
    return load_texel(c, row);
}
fn sample_render(m: v2) -> v4 {
    let n: v2 = floor(m + 0.5);
    let nearest: v4 = texel(i32(n.x), i32(n.y));
    if (NEAREST_ONLY) { return nearest; }
    let f: v2 = floor(m);
    let w: v2 = m - f;
    let c: i32 = i32(f.x);
    let r: i32 = i32(f.y);
    let a: v4 = texel(c, r);
    let b: v4 = texel(c + 1, r);
    let d: v4 = texel(c, r + 1);
    let e: v4 = texel(c + 1, r + 1);
    if (min(min(a.w, b.w), min(d.w, e.w)) < 0.5) { return nearest; }
    return mix(mix(a, b, w.x), mix(d, e, w.x), w.y);
}
// the output at the distorted image's pixel (u, v), OpenCV convention
fn shade(u: f32, v: f32) -> v4 {
    let yd: f32 = (v - CY) / FY;
    let p: v3 = undistort(v2((u - CX - SKEW * yd) / FX, yd));
    let m: v2 = v2(RFX * p.x + RCX, RFY * p.y + RCY);
    if (COORDINATES) { return v4(m.x, m.y, p.z, 1.0); }
    if (p.z == 0.0) { return v4(0.0, 0.0, 0.0, 0.0); }
    return sample_render(m);
}
"""


@dataclass(frozen=True)
class _Language:
    """What one shading language spells its own way; the rest is the neutral code translated."""

    words: dict[str, str]  # the neutral type names (and mix) in this language
    const: str  # the keyword(s) declaring a constant in a C-like language; "" for WGSL
    version: str  # the first line (GLSL's #version), or ""
    resources: str  # the render texture (binding 0), the output, and load_texel(c, r)
    entry: str  # the entry point: shade() at the fragment's OpenCV pixel


_LANGUAGES = {
    "glsl": _Language(
        {"f32": "float", "i32": "int", "v2": "vec2", "v3": "vec3", "v4": "vec4"},
        "const",
        "#version 330 core\n",
        "uniform sampler2D render_image;  // the pinhole render, RGBA; alpha 0 where nothing was drawn\n"
        "out vec4 frag_colour;\n"
        "vec4 load_texel(int c, int r) { return texelFetch(render_image, ivec2(c, r), 0); }\n",
        "void main() {  // lower-left window origin; OpenCV rows count from the top\n"
        "    frag_colour = shade(gl_FragCoord.x - 0.5, H - gl_FragCoord.y - 0.5);\n}\n",
    ),
    "hlsl": _Language(
        {"f32": "float", "i32": "int", "v2": "float2", "v3": "float3", "v4": "float4", "mix": "lerp"},
        "static const",
        "",
        "[[vk::binding(0, 0)]] Texture2D<float4> render_image : register(t0);  // the pinhole render, RGBA\n"
        "float4 load_texel(int c, int r) { return render_image.Load(int3(c, r, 0)); }\n",
        "float4 main(float4 position : SV_Position) : SV_Target0 {  // top-left window origin\n"
        "    return shade(position.x - 0.5, position.y - 0.5);\n}\n",
    ),
    "wgsl": _Language(
        {"v2": "vec2<f32>", "v3": "vec3<f32>", "v4": "vec4<f32>"},
        "",
        "",
        "@group(0) @binding(0) var render_image: texture_2d<f32>;  // the pinhole render, RGBA\n"
        "fn load_texel(c: i32, r: i32) -> vec4<f32> { return textureLoad(render_image, vec2<i32>(c, r), 0); }\n",
        "@fragment  // top-left window origin\n"
        "fn fragment_main(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {\n"
        "    return shade(position.x - 0.5, position.y - 0.5);\n}\n",
    ),
}


def _translate(code: str, language: _Language) -> str:
    """The neutral code in ``language``: C-like declarations (``T name``, ``T f(T a)``) unless
    it is WGSL, then the language's names for the neutral types."""
    if language.const:
        code = re.sub(r"\bfn (\w+)\(([^)]*)\) -> (\w+)", _c_function, code)
        code = re.sub(r"\b(?:let|var) (\w+): (\w+)", _c_declaration, code)
        code = re.sub(r"\bconst (\w+): (\w+)", lambda m: f"{language.const} {_c_declaration(m)}", code)
    return re.sub(r"\b\w+\b", lambda m: language.words.get(m[0], m[0]), code)


def _c_declaration(match: re.Match[str]) -> str:
    """``name: T`` as C declares it: ``T name``."""
    return f"{match[2]} {match[1]}"


def _c_function(match: re.Match[str]) -> str:
    """``fn f(a: T, …) -> R`` as C declares it: ``R f(T a, …)``."""
    parameters = re.sub(r"(\w+): (\w+)", _c_declaration, match[2])
    return f"{match[3]} {match[1]}({parameters})"


FULLSCREEN_VERTEX = {
    "glsl": "#version 330 core\nvoid main() {\n"
    "    vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));\n"
    "    gl_Position = vec4(2.0 * p - 1.0, 0.0, 1.0);\n}\n",
    "wgsl": "@vertex\nfn vertex_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {\n"
    "    let p = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));\n"
    "    return vec4<f32>(2.0 * p - 1.0, 0.0, 1.0);\n}\n",
}
"""A vertex shader drawing one triangle that covers the viewport (3 vertices, no buffers)."""


def distortion_shader(
    result: DistortedRender,
    language: str = "glsl",
    *,
    output: str = "image",
    interpolation: str = "linear",
    texture_origin: str | None = None,
) -> str:
    """Fragment shader source that turns ``result``'s pinhole render into the distorted image.

    Draw it over the distorted image (W x H viewport, e.g. :data:`FULLSCREEN_VERTEX`) with
    the render bound as ``render_image`` (binding 0 of group 0 for HLSL and WGSL). The lens
    runs per fragment (module docstring); ``output="image"`` writes the sampled render
    (alpha 0 where the lens sees no ray), ``output="coordinates"`` writes (map_x, map_y,
    valid, 1): the render pixel, OpenCV convention, that ``result.map_x``, ``result.map_y``
    hold, within 1e-3 px. ``interpolation``: ``"linear"`` (bilinear, nearest next to an
    uncovered texel) or ``"nearest"``. ``texture_origin``: ``"bottom"`` or ``"top"``, where
    the render texture's row 0 lies (default bottom for GLSL, top for HLSL and WGSL).

    >>> from camcal import Intrinsics, distorted_render
    >>> from camcal.formats import Camera, Distortion
    >>> camera = Camera(Intrinsics(80.0, 80.0, 39.5, 29.5, 80, 60), Distortion("plumb_bob", (-0.2, 0, 0, 0, 0)))
    >>> source = distortion_shader(distorted_render(camera, 0.1, 10.0), "wgsl")
    >>> "@fragment" in source and "const K1: f32 = -0.2;" in source
    True
    """
    language = check_choice(language, "language", SHADER_LANGUAGES)
    output = check_choice(output, "output", ("image", "coordinates"))
    interpolation = check_choice(interpolation, "interpolation", ("linear", "nearest"))
    origin = (
        ("bottom" if language == "glsl" else "top")
        if texture_origin is None
        else check_choice(texture_origin, "texture_origin", ("bottom", "top"))
    )
    if not isinstance(result, DistortedRender):
        raise CamcalError(
            f"result must be a camcal.DistortedRender (from distorted_render); got {type(result).__name__}"
        )
    if result.is_cubemap:
        raise CamcalError(
            "distortion_shader samples a single pinhole render; this lens's render is a cubemap "
            "(use result.warp or its map)"
        )
    lens = lens_from_camera(result.camera)
    switches = {
        "COORDINATES": output == "coordinates",
        "NEAREST_ONLY": interpolation == "nearest",
        "TEXTURE_ROW0_BOTTOM": origin == "bottom",
    }
    constants = [f"const {name}: f32 = {_literal(value)};" for name, value in _constants(result).items()]
    constants += [f"const {name}: bool = {_literal(value)};" for name, value in switches.items()]
    if output == "coordinates":
        output_doc = "(map_x, map_y, valid, 1): the render pixel (OpenCV convention) this pixel samples"
    else:
        output_doc = f"the render sampled ({interpolation}) at the lens's ray; alpha 0 where the lens sees none"
    title = (
        f"{lens.model} camera {lens.width}x{lens.height} from a {int(result.render_intrinsics.width)}x"
        f"{int(result.render_intrinsics.height)} pinhole render; texture row 0 = its {origin} row"
    )
    spelling = _LANGUAGES[language]
    return (
        f"{spelling.version}// camcal.distortion_shader: {title}\n// Output: {output_doc}\n{spelling.resources}"
        + _translate("\n".join(constants) + _LENS_CODE[_MODEL[lens.model]] + _SAMPLE, spelling)
        + spelling.entry
    )


def _texture_data(image: np.ndarray, flip: bool) -> np.ndarray:
    """RGBA float32, alpha 1 where every channel is finite (0 and alpha 0 elsewhere)."""
    array = np.asarray(image, dtype=np.float32)
    if array.ndim == 2:
        array = array[..., None]
    covered = np.asarray(np.isfinite(array).all(axis=-1))
    rgba = np.zeros((*array.shape[:2], 4), np.float32)
    channels = min(array.shape[-1], 3)
    rgba[..., :channels] = np.where(covered[..., None], array[..., :channels], 0.0)
    rgba[..., 3] = covered
    return np.ascontiguousarray(rgba[::-1] if flip else rgba)


def run_distortion_shader(
    result: DistortedRender,
    image: np.ndarray,
    *,
    backend: str,
    language: str,
    output: str = "image",
    interpolation: str = "linear",
) -> np.ndarray:
    """Run :func:`distortion_shader` on a real GPU over ``image`` (the pinhole render, (H_r,
    W_r, C) with row 0 the top image row, NaN where nothing was drawn); (H, W, 3) float32
    result, row 0 the top row, NaN where alpha is 0 (``output="coordinates"``: (H, W, 4)).

    ``"glsl"`` runs on OpenGL (moderngl, EGL); ``"wgsl"`` on WebGPU (wgpu); ``"hlsl"`` is
    compiled to SPIR-V by glslang (``glslangValidator -D``) and run by wgpu.
    """
    language = check_choice(language, "language", SHADER_LANGUAGES)
    need = {"glsl": "opengl", "wgsl": "webgpu", "hlsl": "webgpu"}[language]
    if backend != need:
        raise CamcalError(f"a {language} shader runs on the {need} backend here; got backend = {backend!r}")
    source = distortion_shader(result, language, output=output, interpolation=interpolation)
    width, height = int(result.camera.intrinsics.width), int(result.camera.intrinsics.height)
    if language == "glsl":
        rgba = _run_glsl(source, _texture_data(image, flip=True), width, height)
    else:
        shader: str | bytes = source if language == "wgsl" else compile_hlsl(source)
        rgba = _run_wgpu(shader, _texture_data(image, flip=False), width, height)
    if output == "coordinates":
        return rgba
    return np.where(rgba[..., 3:] > 0.5, rgba[..., :3], np.float32(np.nan))


def compile_hlsl(source: str) -> bytes:
    """SPIR-V of an HLSL fragment shader (entry ``main``), by ``glslangValidator -D -V``."""
    import shutil
    import subprocess
    import tempfile

    tool = shutil.which("glslangValidator")
    if tool is None:
        raise CamcalError("compiling HLSL needs glslang's glslangValidator: apt-get install -y glslang-tools")
    with tempfile.TemporaryDirectory() as folder:
        path, out = os.path.join(folder, "lens.frag.hlsl"), os.path.join(folder, "lens.spv")
        with open(path, "w", encoding="utf-8") as stream:
            stream.write(source)
        done = subprocess.run(
            [tool, "-D", "-V", "-S", "frag", "-e", "main", "-o", out, path],
            capture_output=True,
            text=True,
            timeout=60,
            check=False,
        )
        if done.returncode != 0:
            raise CamcalError(f"glslangValidator rejected the HLSL shader: {done.stdout.strip()} {done.stderr.strip()}")
        with open(out, "rb") as stream:
            return stream.read()


_contexts: dict[str, Any] = {}


def _run_glsl(fragment: str, texture: np.ndarray, width: int, height: int) -> np.ndarray:
    import moderngl

    if "gl" not in _contexts:
        _contexts["gl"] = moderngl.create_standalone_context(backend="egl", require=330)  # type: ignore[arg-type]
    ctx = _contexts["gl"]
    with ctx:  # make it current: camcal.render keeps its own context
        program = ctx.program(vertex_shader=FULLSCREEN_VERTEX["glsl"], fragment_shader=fragment)
        tex = ctx.texture((texture.shape[1], texture.shape[0]), 4, data=texture.tobytes(), dtype="f4")
        tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
        target = ctx.texture((width, height), 4, dtype="f4")
        fbo = ctx.framebuffer(color_attachments=[target])
        vao = ctx.vertex_array(program, [])
        try:
            fbo.use()
            ctx.viewport = (0, 0, width, height)
            fbo.clear(0.0, 0.0, 0.0, 0.0)
            tex.use(0)
            if "render_image" in program:
                program["render_image"].value = 0
            vao.render(moderngl.TRIANGLES, vertices=3)
            data = np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(height, width, 4)
        finally:
            for thing in (vao, fbo, target, tex, program):
                thing.release()
    return data[::-1].copy()  # glReadPixels' row 0 is the bottom row


def _run_wgpu(fragment: str | bytes, texture: np.ndarray, width: int, height: int) -> np.ndarray:
    import wgpu

    if "wgpu" not in _contexts:
        adapter = wgpu.gpu.request_adapter_sync(power_preference="high-performance")
        _contexts["wgpu"] = adapter.request_device_sync()
    device = _contexts["wgpu"]
    vertex = device.create_shader_module(code=FULLSCREEN_VERTEX["wgsl"])
    module = device.create_shader_module(code=fragment)
    entry = "fragment_main" if isinstance(fragment, str) else "main"
    layout = device.create_bind_group_layout(
        entries=[
            {
                "binding": 0,
                "visibility": wgpu.ShaderStage.FRAGMENT,
                "texture": {"sample_type": "unfilterable-float", "view_dimension": "2d"},
            }
        ]
    )
    pipeline = device.create_render_pipeline(
        layout=device.create_pipeline_layout(bind_group_layouts=[layout]),
        vertex={"module": vertex, "entry_point": "vertex_main", "buffers": []},
        primitive={"topology": "triangle-list", "cull_mode": "none"},
        fragment={"module": module, "entry_point": entry, "targets": [{"format": "rgba32float"}]},
    )
    source = device.create_texture(
        size=(texture.shape[1], texture.shape[0], 1),
        format="rgba32float",
        usage=wgpu.TextureUsage.TEXTURE_BINDING | wgpu.TextureUsage.COPY_DST,
    )
    device.queue.write_texture(
        {"texture": source, "mip_level": 0, "origin": (0, 0, 0)},
        texture.tobytes(),
        {"offset": 0, "bytes_per_row": texture.shape[1] * 16},
        (texture.shape[1], texture.shape[0], 1),
    )
    target = device.create_texture(
        size=(width, height, 1),
        format="rgba32float",
        usage=wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC,
    )
    group = device.create_bind_group(layout=layout, entries=[{"binding": 0, "resource": source.create_view()}])
    encoder = device.create_command_encoder()
    render_pass = encoder.begin_render_pass(
        color_attachments=[
            {"view": target.create_view(), "clear_value": (0.0, 0.0, 0.0, 0.0), "load_op": "clear", "store_op": "store"}
        ]
    )
    render_pass.set_pipeline(pipeline)
    render_pass.set_bind_group(0, group)
    render_pass.set_viewport(0, 0, width, height, 0.0, 1.0)
    render_pass.draw(3)
    render_pass.end()
    device.queue.submit([encoder.finish()])
    data = device.queue.read_texture(
        {"texture": target, "mip_level": 0, "origin": (0, 0, 0)},
        {"offset": 0, "bytes_per_row": width * 16},
        (width, height, 1),
    )
    source.destroy()
    target.destroy()
    return np.frombuffer(data, np.float32).reshape(height, width, 4).copy()


# -- ST maps -----------------------------------------------------------------------------------


def st_map(result: DistortedRender) -> np.ndarray:
    """(H, W, 4) float32 ST map of a single pinhole render: for each distorted pixel,
    R = s = (map_x + 1/2) / W_r, G = t = 1 - (map_y + 1/2) / H_r, B = 0, A = valid.

    The ST-map convention of Nuke's STMap node (and Blender's Map UV, Unreal's
    distortion UVs): (s, t) are normalised coordinates of the source (the pinhole render)
    with (0, 0) its bottom-left corner and (1, 1) its top-right corner, so the centre of
    render pixel (column j, row i from the top) is ((j + 1/2)/W_r, 1 - (i + 1/2)/H_r).
    Invalid pixels hold (-1, -1, 0, 0).

    >>> from camcal import Intrinsics, distorted_render
    >>> from camcal.formats import Camera, Distortion
    >>> camera = Camera(Intrinsics(80.0, 80.0, 39.5, 29.5, 80, 60), Distortion("plumb_bob", (-0.2, 0, 0, 0, 0)))
    >>> st = st_map(distorted_render(camera, 0.1, 10.0))
    >>> st.shape, bool((st[..., 0][st[..., 3] == 1] > 0).all())
    ((60, 80, 4), True)
    """
    if result.is_cubemap:
        raise CamcalError("an ST map addresses one source image; this lens's render is a cubemap")
    width, height = result.render_size
    out = np.zeros((*result.valid.shape, 4), np.float32)
    out[..., 0] = np.where(result.valid, (result._map[..., 0] + 0.5) / width, -1.0)
    out[..., 1] = np.where(result.valid, 1.0 - (result._map[..., 1] + 0.5) / height, -1.0)
    out[..., 3] = result.valid
    return out


def _openexr(action: str) -> Any:
    """The ``OpenEXR`` module, or a :class:`CamcalError` that says how to install it."""
    try:
        import OpenEXR
    except ModuleNotFoundError:
        raise CamcalError(f"{action} an EXR ST map needs the OpenEXR package: pip install 'OpenEXR>=3.3'") from None
    return OpenEXR


def write_st_map(result: DistortedRender, path: str | os.PathLike[str]) -> None:
    """Write :func:`st_map` as a float32 (FLOAT) RGBA OpenEXR file, ZIP-compressed, written
    atomically. Needs the ``OpenEXR`` package (``pip install OpenEXR``; the OpenCV wheels
    ship no EXR writer).

    >>> import os, tempfile
    >>> from camcal import Intrinsics, distorted_render
    >>> from camcal.formats import Camera, Distortion
    >>> camera = Camera(Intrinsics(80.0, 80.0, 39.5, 29.5, 80, 60), Distortion("plumb_bob", (-0.2, 0, 0, 0, 0)))
    >>> path = os.path.join(tempfile.mkdtemp(), "stmap.exr")
    >>> write_st_map(distorted_render(camera, 0.1, 10.0), path)
    >>> read_st_map(path).shape
    (60, 80, 4)
    """
    check_instance(result, DistortedRender, "result")
    check_path(path)
    OpenEXR = _openexr("writing")
    from ._staging import staged

    data = st_map(result)
    channels = {name: np.ascontiguousarray(data[..., i]) for i, name in enumerate("RGBA")}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with staged(path) as (temporary,), OpenEXR.File(header, channels) as exr:
        exr.write(str(temporary))


def read_st_map(path: str | os.PathLike[str]) -> np.ndarray:
    """(H, W, 4) float32 RGBA of an ST-map EXR (as :func:`write_st_map` writes it)."""
    p = check_path(path)
    OpenEXR = _openexr("reading")
    try:
        exr = OpenEXR.File(str(p), separate_channels=True)
    except RuntimeError as error:  # OpenEXR's error for a missing or unreadable file
        raise CamcalError(f"{path}: cannot read it as an EXR ST map ({error})") from None
    with exr:
        channels = exr.channels()
        missing = [c for c in "RGBA" if c not in channels]
        if missing:
            raise CamcalError(f"{path}: not an RGBA ST map (missing channels {missing})")
        return np.stack([np.asarray(channels[c].pixels, np.float32) for c in "RGBA"], axis=-1)
