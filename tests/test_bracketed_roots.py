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


def test_a_line_is_solved_by_the_first_secant() -> None:
    """The secant through the bracket's ends is a line's root: found at the first evaluation
    (one iteration), exactly, on brackets off zero too."""

    def line(x):
        return x - 0.25, np.ones_like(x)

    roots, iterations = bracketed_roots(line, np.zeros(1), np.ones(1), np.full(1, 1e-15))
    assert roots[0] == 0.25 and iterations == 1
    roots, iterations = bracketed_roots(line, np.array([-1.75]), np.array([2.25]),
                                        np.full(1, 1e-15))  # fmt: skip
    assert roots[0] == 0.25 and iterations == 1

    def steep(x):  # slope 2: the secant's division by g(hi) - g(lo) = 2 matters
        return 2.0 * x - 0.5, np.full_like(x, 2.0)

    roots, iterations = bracketed_roots(steep, np.zeros(1), np.ones(1), np.full(1, 1e-15))
    assert roots[0] == 0.25 and iterations == 1


def test_brackets_on_negative_x_converge_to_their_root() -> None:
    """The bracket's width (not its ends' sum) ends the search: roots in [-2, -1]."""
    c = np.array([-3.0, -9.0])  # x^3 + x = c: x = -1.2134..., -1.9...
    roots, iterations = bracketed_roots(_cubic(c), np.full(2, -2.5), np.full(2, -1.0),
                                        np.full(2, 1e-14))  # fmt: skip
    for ci, r in zip(c, roots, strict=True):
        assert r == pytest.approx(brentq(lambda x, ci=ci: x**3 + x - ci, -2.5, -1.0,
                                         xtol=1e-16), abs=1e-13)  # fmt: skip
    assert iterations >= 3


def test_the_ends_on_the_surface_exactly() -> None:
    """``g(hi) = 0`` with ``g(lo) = 1`` gives ``hi``; ``g(lo) = 0`` gives ``lo`` with no
    iteration (the start already on the surface), whatever ``g(hi)``'s sign."""

    def falling(x):
        return 1.0 - x, -np.ones_like(x)

    roots, iterations = bracketed_roots(falling, np.zeros(1), np.ones(1), np.full(1, 1e-14))
    assert roots[0] == 1.0 and iterations == 0
    for sign in (1.0, -1.0):

        def through_zero(x, sign=sign):
            return sign * x, sign * np.ones_like(x)

        roots, iterations = bracketed_roots(through_zero, np.zeros(1), np.ones(1),
                                            np.full(1, 1e-14))  # fmt: skip
        assert roots[0] == 0.0 and iterations == 0


def test_a_slowly_converging_newton_is_interleaved_with_bisections() -> None:
    """rtsafe's rule, checked on every iterate: the next point is the Newton step only if it
    stays inside the bracket and is at most half the step before the last (the bracket's
    width at first), else the bracket's midpoint. On ``g = (x - r)^3 |x - r|`` (Newton's error
    shrinks by only 3/4 a step) bisections interleave and the root is found to 1e-12; on a
    bracket off zero too."""
    r = 0.4137

    def quartic(x):
        e = x - r
        return e**3 * np.abs(e), 4.0 * e**2 * np.abs(e)

    for lo, hi in ((0.0, 1.0), (-2.5, 0.9)):
        calls: list[float] = []

        def recorded(x, calls=calls):
            calls.append(float(x[0]))
            return quartic(x)

        roots, iterations = bracketed_roots(recorded, np.array([lo]), np.array([hi]),
                                            np.full(1, 1e-12))  # fmt: skip
        assert roots[0] == pytest.approx(r, abs=1e-11)
        xs = calls[2:]  # after g(lo), g(hi): one point an iteration
        assert len(xs) == iterations
        a, b = lo, hi
        steps = [b - a, b - a]
        bisections = 0
        for x, x_next in zip(xs[:-1], xs[1:], strict=True):
            g, slope = quartic(np.array([x]))
            if g[0] > 0:
                b = x
            else:
                a = x
            newton = x - g[0] / slope[0]
            if a < newton < b and abs(newton - x) <= 0.5 * abs(steps[-2]):
                assert x_next == newton
            else:
                assert x_next == 0.5 * (a + b)
                bisections += 1
            steps.append(x_next - x)
        assert bisections >= 5


def test_a_zero_slope_is_quiet_and_the_iterations_are_bounded() -> None:
    """A zero slope (Newton's step infinite, or 0/0 at the root) raises no numpy warning and
    bisects; a search that cannot converge (a negative tolerance) stops after
    ``ROOT_ITERATIONS`` with the bracket's far end."""
    import warnings

    def flat_slope(x):
        return x - 0.3, np.zeros_like(x)

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        roots, _ = bracketed_roots(flat_slope, np.zeros(1), np.array([0.7]), np.full(1, 1e-12))

        def zero_at_root(x):
            return (x - 0.5) * 0.0 + np.where(x > 0.5, 1.0, -1.0), np.zeros_like(x)

        bracketed_roots(zero_at_root, np.zeros(1), np.ones(1), np.full(1, 1e-12))
    assert roots[0] == pytest.approx(0.3, abs=1e-12)
    roots, iterations = bracketed_roots(_cubic(np.array([0.3])), np.zeros(1), np.ones(1),
                                        np.full(1, -1.0))  # fmt: skip
    assert iterations == ROOT_ITERATIONS
    assert roots[0] == pytest.approx(brentq(lambda x: x**3 + x - 0.3, 0, 1, xtol=1e-16), abs=1e-14)
