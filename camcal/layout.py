"""Matrix layouts in memory and as shader source literals.

camcal's matrices are math matrices for column vectors, clip = M @ [x, y, z, 1]
(docs/conventions.md, "Matrix layout"). Renderers want them as:

- ``"row_major"``: M's rows one after another (numpy's order; the printed form);
- ``"column_major"``: M's columns one after another — what ``glUniformMatrix4fv(…,
  GL_FALSE, …)``, WebGL, three.js ``Matrix4.fromArray``, GLSL/WGSL uniform buffers expect;
- ``"row_vector"``: the transposed matrix Mᵀ for row vectors, v' = v · Mᵀ
  (DirectXMath, HLSL ``mul(v, M)``); its row-major memory equals M's column-major memory.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._backend import Array, coerce
from ._checks import check_choice, check_rule, check_shape, real_array

__all__ = ["LANGUAGES", "LAYOUTS", "flatten_matrix", "matrix_for_layout", "matrix_from_memory", "shader_literal"]

LAYOUTS: tuple[str, ...] = ("row_major", "column_major", "row_vector")
LANGUAGES: tuple[str, ...] = ("glsl", "hlsl", "wgsl", "c")


def _matrices(M: Any) -> tuple[Any, Array]:
    xp, (A,) = coerce([M], ["M"])
    check_shape(A, (4, 4), "M")
    return xp, A


def matrix_for_layout(M: Any, *, layout: str = "row_major") -> Array:
    """The math matrix a renderer of ``layout`` multiplies with: M, or Mᵀ for ``row_vector``;
    ``(*, 4, 4)``, numpy or torch as ``M`` is.

    >>> matrix_for_layout(np.arange(16.0).reshape(4, 4), layout="row_vector")[0]
    array([ 0.,  4.,  8., 12.])
    """
    layout = check_choice(layout, "layout", LAYOUTS)
    xp, A = _matrices(M)
    return xp.matrix_transpose(A) if layout == "row_vector" else A


def flatten_matrix(M: Any, *, layout: str = "row_major") -> Array:
    """The 16 numbers of each ``(*, 4, 4)`` matrix in ``layout``'s memory order, ``(*, 16)``,
    numpy or torch as ``M`` is.

    >>> M = np.arange(16.0).reshape(4, 4)
    >>> flatten_matrix(M, layout="column_major")[:4]
    array([ 0.,  4.,  8., 12.])
    """
    layout = check_choice(layout, "layout", LAYOUTS)
    xp, A = _matrices(M)
    ordered = A if layout == "row_major" else xp.matrix_transpose(A)
    return xp.reshape(ordered, (*A.shape[:-2], 16))


def _float32(value: float) -> str:
    return np.format_float_positional(np.float32(value), unique=True, trim="0")


def shader_literal(M: Any, language: str, *, layout: str = "row_major") -> str:
    """Source text of one 4x4 matrix (numpy or torch) as a float32 literal in ``language``.

    The literal denotes M for column vectors — GLSL/WGSL ``M * v``, HLSL ``mul(M, v)`` — or,
    with ``layout="row_vector"``, Mᵀ for ``v * M`` / ``mul(v, M)``. GLSL ``mat4`` and WGSL
    ``mat4x4<f32>`` take their arguments column by column, HLSL ``float4x4`` row by row; the
    C array holds the memory order of ``layout`` (column_major for OpenGL/WebGPU uploads).
    Numbers are the shortest decimals that round-trip in float32.

    >>> print(shader_literal(np.eye(4), "glsl"))
    mat4(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    """
    language = check_choice(language, "language", LANGUAGES)
    layout = check_choice(layout, "layout", LAYOUTS)
    host = real_array(M, "M", (4, 4), batched=False, finite=True)
    largest = float(np.finfo(np.float32).max)
    check_rule(np, np.abs(host) <= largest, host, "M", f"fit a float32 shader literal (|entry| <= {largest:.8g})")
    target = matrix_for_layout(host, layout=layout)
    if language in ("glsl", "wgsl"):
        numbers = ", ".join(_float32(v) for v in target.T.reshape(16))
        return f"mat4({numbers})" if language == "glsl" else f"mat4x4<f32>({numbers})"
    if language == "hlsl":
        return f"float4x4({', '.join(_float32(v) for v in target.reshape(16))})"
    memory = flatten_matrix(host, layout=layout)
    return "{" + ", ".join(_float32(v) + "f" for v in memory) + "}"


# --- reading 16 numbers back (the inverse of flatten_matrix) -------------------------------------


def matrix_from_memory(values: Any, *, layout: str) -> np.ndarray:
    """The math matrix M, ``(*, 4, 4)``, of 16 numbers per matrix, ``(*, 16)``, stored in
    ``layout``'s memory order: the inverse of ``flatten_matrix(M, layout=layout)``. ``layout`` has no
    default: a centred camera's matrix is a valid camera read either way (with other focal
    lengths and planes), so the order must be said, never guessed.

    >>> M = np.arange(16.0).reshape(4, 4)
    >>> bool(np.array_equal(matrix_from_memory(M.T.reshape(16), layout="column_major"), M))
    True
    """
    layout = check_choice(layout, "layout", LAYOUTS)
    host = real_array(values, "values")
    check_shape(host, (16,), "values")
    grid = host.reshape(*host.shape[:-1], 4, 4)
    return grid if layout == "row_major" else np.swapaxes(grid, -1, -2)
