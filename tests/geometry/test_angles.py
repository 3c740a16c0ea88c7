"""The one angle wrap: half-open intervals, floats and arrays, the textbook formula's bits."""

from __future__ import annotations

import math

import numpy as np

from seawatch.geometry.angles import TWO_PI, wrap_angle, wrap_two_pi


def test_half_open_ends():
    assert wrap_angle(math.pi) == -math.pi and wrap_angle(-math.pi) == -math.pi
    assert wrap_two_pi(TWO_PI) == 0.0 and wrap_two_pi(0.0) == 0.0
    # the modulo of a number a hair below a multiple of 2 pi rounds up to 2 pi: still wrapped
    assert wrap_two_pi(-1e-17) == 0.0 and wrap_two_pi(np.array([-1e-17]))[0] == 0.0
    below = math.nextafter(-math.pi, -math.inf)
    assert -math.pi <= wrap_angle(below) < math.pi
    assert -math.pi <= wrap_angle(np.array([below]))[0] < math.pi


def test_float_in_float_out_array_in_array_out():
    assert type(wrap_angle(1.0)) is float and type(wrap_two_pi(-1.0)) is float
    out = wrap_angle(np.zeros((2, 3)) + 7.0)
    assert out.shape == (2, 3) and np.allclose(out, 7.0 - TWO_PI)
    assert np.allclose(wrap_two_pi([-1.0, 7.0]), [TWO_PI - 1.0, 7.0 - TWO_PI])
    assert np.ndim(wrap_angle(np.float64(4.0))) == 0 and np.ndim(wrap_angle(np.array(4.0))) == 0


def test_same_bits_as_the_textbook_formula():
    a = np.random.default_rng(0).uniform(-50.0, 50.0, 100_000)
    a = np.concatenate([a, np.arange(-8, 9) * math.pi, [0.0, -0.0, 1e-300, -1e-300]])
    formula = (a + np.pi) % (2 * np.pi) - np.pi
    ok = formula < math.pi  # where the formula itself stays in [-pi, pi)
    assert np.array_equal(wrap_angle(a)[ok], formula[ok])
    assert np.all(wrap_angle(a)[~ok] == -math.pi)
    assert all(wrap_angle(float(x)) == y for x, y in zip(a[:2000], wrap_angle(a[:2000]), strict=True))
    assert all(wrap_two_pi(float(x)) == y for x, y in zip(a[:2000], wrap_two_pi(a[:2000]), strict=True))
