"""The batch's vectorized root finder (simulation/batch/events.py ``bracketed_roots``) by
definition: the roots of functions known in closed form, as scipy's brentq finds them, in a
Newton method's few iterations; the brackets' special cases as the scalar root search's."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from swingleg_pin.simulation.batch.events import ROOT_ITERATIONS, bracketed_roots


def _cubic(c: np.ndarray):
    """``g(x) = x^3 + x - c`` per bracket and its slope."""

    def g_slope(x: np.ndarray):
        return x**3 + x - c, 3 * x**2 + 1.0

    return g_slope


def test_roots_of_smooth_functions_in_a_newtons_few_iterations() -> None:
    c = np.array([0.3, 1.0, 1.9, 0.05])
    lo, hi = np.zeros(4), np.ones(4) * 1.5
    roots, iterations = bracketed_roots(_cubic(c), lo, hi, np.full(4, 1e-15))
    for ci, r in zip(c, roots, strict=True):
        assert r == pytest.approx(brentq(lambda x, ci=ci: x**3 + x - ci, 0.0, 1.5, xtol=1e-16),
                                  abs=2e-15)  # fmt: skip
    assert 3 <= iterations <= 7  # Newton's quadratic convergence from the secant
    # a falling function: the same roots
    def falling(x):
        return c - x**3 - x, -(3 * x**2 + 1.0)

    np.testing.assert_allclose(bracketed_roots(falling, lo, hi, np.full(4, 1e-15))[0], roots,
                               atol=2e-15)  # fmt: skip


def test_a_bad_slope_bisects_and_still_converges() -> None:
    """With a slope that sends Newton out of the bracket (or nowhere) every time, the
    bracket halves each iteration: the root to the tolerance in about log2(width / xtol)
    iterations, within the bound."""

    def g_wrong_slope(x):
        return np.tanh(20 * (x - 0.3137)), np.full_like(x, 1e-9)  # a Newton step far away

    roots, iterations = bracketed_roots(g_wrong_slope, np.zeros(1), np.ones(1), np.full(1, 1e-12))
    assert roots[0] == pytest.approx(0.3137, abs=2e-12)
    assert 30 <= iterations <= 45 < ROOT_ITERATIONS  # bisection: log2(1 / 1e-12) = 40

    def g_lying_slope(x):  # a slope that is right in size, wrong in sign: leaves the bracket
        return x - 0.7, -np.ones_like(x)

    roots, _ = bracketed_roots(g_lying_slope, np.zeros(1), np.ones(1), np.full(1, 1e-12))
    assert roots[0] == pytest.approx(0.7, abs=2e-12)


def test_the_brackets_special_cases_are_the_scalar_searchs() -> None:
    def line(x):
        return x - np.array([0.0, 1.0, 2.0, 0.5]), np.ones_like(x)

    lo, hi = np.zeros(4), np.ones(4)
    roots, _ = bracketed_roots(line, lo, hi, np.full(4, 1e-14))
    # the start on the surface: lo; the end on it: hi; no sign change: lo; a crossing inside
    np.testing.assert_allclose(roots, [0.0, 1.0, 0.0, 0.5], atol=1e-14)
    # brackets that are not [0, 1]: each iterates on its own
    roots, _ = bracketed_roots(line, np.array([0.0, 0.5, 0.0, 0.25]),
                               np.array([0.5, 2.0, 0.5, 0.75]), np.full(4, 1e-14))  # fmt: skip
    np.testing.assert_allclose(roots, [0.0, 1.0, 0.0, 0.5], atol=1e-14)
    # nothing open: no iteration
    assert bracketed_roots(line, np.array([0.0]), np.array([0.0]), np.full(1, 1e-14))[1] == 0


def test_the_tolerance_ends_the_search() -> None:
    c = np.array([0.3])
    loose = bracketed_roots(_cubic(c), np.zeros(1), np.ones(1), np.full(1, 1e-3))
    tight = bracketed_roots(_cubic(c), np.zeros(1), np.ones(1), np.full(1, 1e-15))
    assert loose[1] < tight[1] and abs(loose[0][0] - tight[0][0]) < 1e-3
