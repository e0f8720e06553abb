"""``camcal to-gl``: intrinsics (+ near/far) → projection matrix and glFrustum arguments."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

import camcal
from camcal.errors import CamcalError
from camcal.layout import LANGUAGES, LAYOUTS, flatten_matrix, matrix_for_layout, shader_literal

from . import adapters_output, options, output

FORMATS = ("text", "json", *LANGUAGES, *adapters_output.FORMATTERS)


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "to-gl",
        help="intrinsics → projection matrix",
        description="Intrinsics → render projection matrix (and glFrustum arguments). " + _conventions_note(),
    )
    options.add_camera(parser, from_file=True)
    options.add_pose(parser)
    options.add_clip_space(parser)
    parser.add_argument(
        "--layout",
        default="row_major",
        choices=LAYOUTS,
        help="row_major (math layout, default), column_major (glUniformMatrix4fv/WebGL "
        "memory order), row_vector (transposed, for HLSL mul(v, M) / DirectXMath)",
    )
    parser.add_argument("--format", choices=FORMATS, help="output format (default text)")
    parser.add_argument("--json", action="store_true", help="the same as --format json")
    batch = parser.add_argument_group("every camera of a file (--input FILE --all)")
    batch.add_argument(
        "--all",
        action="store_true",
        help="every camera/image of --input: JSON Lines on stdout (one --json document per camera), or -o",
    )
    batch.add_argument(
        "-o",
        "--output",
        type=options.file_name,
        metavar="OUT",
        help="with --all: OUT.npz (arrays projection, view, view_projection, names, intrinsics, …) "
        "or OUT.json (one JSON array of the documents); written atomically",
    )
    options.add_quiet(batch)
    parser.set_defaults(run=run)


def _conventions_note() -> str:
    return (
        "Matrices act on column vectors, clip = M · [x, y, z, 1], in the API's eye space "
        "(OpenGL: x right, y up, looking down -z); pixels in OpenCV convention unless --pixel-convention corner."
    )


def document(
    K: camcal.Intrinsics,
    near: float,
    far: float,
    pixel_convention: str,
    space: camcal.ClipSpace,
    api: str,
    layout: str,
    pose: tuple[np.ndarray, np.ndarray] | None = None,
    record: camcal.Camera | None = None,
) -> dict[str, Any]:
    """The ``to-gl --json`` document (keys documented in the README): camcal's JSON layout
    (``camcal.formats.camcal_json.layout``: intrinsics, pixel_convention, distortion, pose,
    name), so that ``camcal.load`` reads it back, plus the render matrices."""
    from camcal.formats.camcal_json import layout as camera_layout

    M = camcal.projection_from_intrinsics(K, near, far, pixel_convention=pixel_convention, api=space)
    frustum = None
    if K.skew == 0:
        f = camcal.frustum_from_intrinsics(K, near, far, pixel_convention=pixel_convention)
        frustum = {
            k: output.number(getattr(f, k), f"frustum.{k}") for k in ("left", "right", "bottom", "top", "near", "far")
        }
    doc = {
        "matrix": output.rows(M),
        "column_major": [float(v) for v in flatten_matrix(M, layout="column_major")],
        "layout": layout,
        "layout_matrix": output.rows(matrix_for_layout(M, layout=layout)),
        "memory": [float(v) for v in flatten_matrix(M, layout=layout)],
        "frustum": frustum,
    }
    doc |= camera_layout(
        K,
        pixel_convention=pixel_convention,
        distortion=None if record is None else record.distortion,
        rotation=None if pose is None else pose[0],
        translation=None if pose is None else pose[1],
        name=None if record is None else record.name,
    )
    doc |= {
        "near": output.number(near, "near"),
        "far": output.number(far, "far"),
        "api": api,
        "clip_space": clip_space_fields(space),
    }
    return doc | (_posed(K, near, far, pixel_convention, space, pose) if pose is not None else {})


def clip_space_fields(space: camcal.ClipSpace) -> dict[str, Any]:
    """The ``clip_space`` object of the ``to-gl --json`` document."""
    fields = ("depth_range", "reversed_z", "ndc_y", "handedness", "framebuffer_origin", "name")
    return {field: getattr(space, field) for field in fields}


def _posed(
    K: camcal.Intrinsics,
    near: float,
    far: float,
    pixel_convention: str,
    space: camcal.ClipSpace,
    pose: tuple[np.ndarray, np.ndarray],
) -> dict[str, Any]:
    R, t = pose
    V = camcal.view_from_extrinsics(R, t, api=space)
    M = camcal.view_projection_from_camera(K, R, t, near, far, pixel_convention=pixel_convention, api=space)
    return {
        "view": output.rows(V),
        "view_column_major": [float(v) for v in flatten_matrix(V, layout="column_major")],
        "view_projection": output.rows(M),
        "view_projection_column_major": [float(v) for v in flatten_matrix(M, layout="column_major")],
    }


SHADER_LABELS = (
    ("matrix", "projection (eye → clip)"),
    ("view", "view (world → eye)"),
    ("view_projection", "view-projection (world → clip)"),
)


def shader_text(doc: dict[str, Any], language: str, layout: str) -> str:
    """The projection as a ``language`` literal; with a pose also the view and view-projection
    matrices, each after a ``//`` comment naming it (valid in GLSL, HLSL, WGSL and C)."""

    def literal(key: str, label: str) -> str:
        try:
            return shader_literal(doc[key], language, layout=layout)
        except CamcalError as error:  # an entry past float32's range
            name = label.split(" (")[0]
            problem = error.problem.replace("M must", f"the {name} matrix must", 1).replace("got M[", f"got {name}[")
            raise CamcalError(f"{problem}; --format json prints it in float64") from None

    if "view" not in doc:
        return literal("matrix", "projection")
    return "\n".join(f"// {label}\n{literal(key, label)}" for key, label in SHADER_LABELS)


def run(args: argparse.Namespace) -> int:
    if args.all:
        from . import to_gl_all

        return to_gl_all.run(args)
    if args.output is not None:
        raise CamcalError("-o/--output writes the cameras of --input FILE --all; for one camera, redirect stdout")
    K, record = options.camera_and_record(args)
    if record is not None:
        with output.distortion_warnings():
            camcal.formats.warn_distortion_ignored(record)
    space = options.clip_space(args)
    fmt = "json" if args.json else (args.format or "text")
    args.near, args.far = adapters_output.planes(args.near, args.far, record)
    doc = document(
        K, args.near, args.far, args.pixel_convention, space, args.api, args.layout, options.pose(args, record), record
    )
    if fmt == "json":
        output.emit_json(doc)
    elif fmt in adapters_output.FORMATTERS:
        print(adapters_output.render(fmt, args, K, options.pose(args, record)))
    elif fmt in LANGUAGES:
        output.check_finite(doc)  # a non-finite result names the input that caused it, before any literal
        output.emit(shader_text(doc, fmt, args.layout), doc)
    else:
        output.emit(text(doc), doc)
    return 0


def text(doc: dict[str, Any]) -> str:
    """The readable form of a ``to-gl`` document."""
    cs = doc["clip_space"]
    lines = [
        f"{doc['api']} projection ({cs['name']}: NDC depth {cs['depth_range']}"
        f"{', reversed' if cs['reversed_z'] else ''}, NDC y {cs['ndc_y']}, {cs['handedness']}-handed eye space), "
        f"pixel convention {doc['pixel_convention']}",
        "matrix (row-major; clip = M · [x, y, z, 1]):",
        output.matrix_text(doc["matrix"]),
    ]
    if doc["layout"] == "row_vector":
        lines += ["row-vector form (v · Mᵀ, HLSL mul(v, M)):", output.matrix_text(doc["layout_matrix"])]
    lines.append(f"{doc['layout'].replace('_', '-')} memory order: " + ", ".join(repr(v) for v in doc["memory"]))
    if "view" in doc:
        lines += [
            "view matrix (world → eye; from the OpenCV extrinsics R, t):",
            output.matrix_text(doc["view"]),
            "view-projection matrix (world → clip, P · V):",
            output.matrix_text(doc["view_projection"]),
        ]
    f = doc["frustum"]
    if f is None:
        lines.append("glFrustum: none (a skewed camera has no frustum; use the matrix)")
    else:
        args = ", ".join(output.plane(v if v is not None else float("inf")) for v in f.values())
        lines.append(f"glFrustum({args})  # left, right, bottom, top, near, far")
    return "\n".join(lines)
