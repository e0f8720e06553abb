"""Depth maps against exact rational arithmetic: every preset, forward and reversed-Z, finite
and infinite far, float64 and float32, for window values from 1 down to 1e-30. The bound is
the one derived in camcal/depth.py: |F̂ - F| <= c u (|F| + Σ_x |x ∂F/∂x|), a few ulps times
the condition number of the map with respect to its inputs."""

from __future__ import annotations

import itertools
import math
from fractions import Fraction

import numpy as np
import pytest

import camcal
from camcal.conventions import API_PRESETS

C = 8  # ulps: each map rounds at most 8 times (camcal/depth.py)
NEAR = 0.01
WINDOWS = [10.0**-k for k in range(31)] + [0.5, 0.75, 0.9, 1 - 2**-20, 0.0]
CASES = list(itertools.product(API_PRESETS, (False, True), (1e4, math.inf), ("float64", "float32")))


def _q(x: float) -> Fraction | None:
    return None if math.isinf(x) else Fraction(x)


class Exact:
    """The defining formulas, z = z_n + (z_f - z_n)(1/n - 1/d)/(1/n - 1/f), in rationals."""

    def __init__(self, space: camcal.ClipSpace):
        self.space = space
        z_near, z_far = space.ndc_depth_near_far
        self.z_near, self.z_far = Fraction(z_near), Fraction(z_far)

    @staticmethod
    def inverse(x: Fraction | None) -> Fraction:
        return Fraction(0) if x is None else 1 / x

    def phi(self, d, n, f):
        return (1 / n - self.inverse(d)) / (1 / n - self.inverse(f))

    def ndc(self, d, n, f):
        return self.z_near + (self.z_far - self.z_near) * self.phi(d, n, f)

    def window(self, d, n, f):
        z = self.ndc(d, n, f)
        return (z + 1) / 2 if self.space.depth_range == "negative_one_to_one" else z

    def distance_from_ndc(self, z, n, f):
        phi = (z - self.z_near) / (self.z_far - self.z_near)
        inverse_d = 1 / n - phi * (1 / n - self.inverse(f))
        return None if inverse_d == 0 else 1 / inverse_d

    def distance_from_window(self, w, n, f):
        z = 2 * w - 1 if self.space.depth_range == "negative_one_to_one" else w
        return self.distance_from_ndc(z, n, f)


def _bound(F, x, n, f, u):
    """c u (|F(x, n, f)| + Σ |x_i ∂F/∂x_i|), the derivatives by exact finite differences."""
    value = F(x, n, f)
    h = Fraction(1, 10**40)
    total = abs(value)
    for i, v in enumerate((x, n, f)):
        if v is None or v == 0:
            continue
        args = [x, n, f]
        args[i] = v * (1 + h)
        moved = F(*args)
        total += abs((moved - value) / h)
    return value, C * u * total


def _check(computed, exact, bound, what):
    computed = float(computed)
    if exact is None:
        assert computed == math.inf, what
        return
    assert math.isfinite(computed), what
    error = abs(Fraction(computed) - exact)
    assert error <= bound + Fraction(1, 2**1074), f"{what}: error {float(error):.3g} > bound {float(bound):.3g}"


@pytest.mark.parametrize(("api", "reversed_z", "far", "dtype"), CASES, ids=[f"{a}-{'rev' if r else 'fwd'}-{f:g}-{t}"
                                                                 for a, r, f, t in CASES])
def test_depth_maps_are_a_few_ulps_times_the_condition_number(api, reversed_z, far, dtype):
    space = camcal.clip_space(api, reversed_z=reversed_z)
    exact = Exact(space)
    cast = np.dtype(dtype).type
    u = Fraction(float(np.finfo(dtype).eps)) / 2
    n_float, f_float = cast(NEAR), cast(far)
    n, f = Fraction(float(n_float)), _q(float(f_float))
    low = -1.0 if space.depth_range == "negative_one_to_one" else 0.0
    for target in WINDOWS:
        w_float = cast(target)
        w = Fraction(float(w_float))
        # depth buffer → distance
        d_exact, bound = _bound(lambda w_, n_, f_: exact.distance_from_window(w_, n_, f_) or Fraction(0), w, n, f, u)
        d_exact = exact.distance_from_window(w, n, f)
        computed = camcal.distance_from_depth_buffer(np.asarray(w_float), n_float, f_float, api=space)
        _check(computed, d_exact, bound, f"distance_from_depth_buffer({target})")
        # NDC depth → distance
        z_float = cast(space.ndc_depth_from_window(float(w_float)))
        if low <= z_float <= 1:
            z = Fraction(float(z_float))
            _, bound = _bound(lambda z_, n_, f_: exact.distance_from_ndc(z_, n_, f_) or Fraction(0), z, n, f, u)
            computed = camcal.distance_from_ndc_depth(np.asarray(z_float), n_float, f_float, api=space)
            _check(computed, exact.distance_from_ndc(z, n, f), bound, f"distance_from_ndc_depth({float(z_float)})")
        # distance → depth buffer and NDC depth, at the float nearest the exact distance
        if d_exact is None:
            d_float = cast(math.inf)
        else:
            d_float = cast(min(float(d_exact), float(f_float)))
            d_float = max(d_float, n_float)
            if not math.isfinite(float(d_float)):
                continue
        d = _q(float(d_float))
        for function, F in ((camcal.depth_buffer_from_distance, exact.window),
                            (camcal.ndc_depth_from_distance, exact.ndc)):
            if d is None:
                value, bound = F(None, n, f), Fraction(0)
            else:
                value, bound = _bound(F, d, n, f, u)
            computed = function(np.asarray(d_float), n_float, f_float, api=space)
            assert np.asarray(computed).dtype == np.dtype(dtype)
            _check(computed, value, bound, f"{function.__name__}({float(d_float)!r})")


def test_the_issue_examples():
    reversed_z = camcal.clip_space("vulkan", reversed_z=True)
    assert camcal.distance_from_ndc_depth(1e-7, 0.1, math.inf, api=reversed_z) == pytest.approx(1e6, rel=1e-15)
    near, far = 0.01, 1e4
    exact = Exact(reversed_z)
    for w in (1e-7, 1e-12):
        d = camcal.distance_from_depth_buffer(w, near, far, api=reversed_z)
        truth = exact.distance_from_window(Fraction(w), Fraction(near), Fraction(far))
        assert abs(Fraction(d) - truth) / truth < 4e-16
        back = camcal.depth_buffer_from_distance(d, near, far, api=reversed_z)
        assert abs(back - w) / w < 1e-9  # limited by the representable d near far: κ ≈ 1e-6 / w
