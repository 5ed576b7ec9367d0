"""Elementwise kernels of the lockstep, over rows of members: error norms, stage sums,
the dense output and the stop's switching law."""

from __future__ import annotations

import numpy as np


def rms_rows(x: np.ndarray) -> np.ndarray:
    """Per-row root mean square of (m, n), summed column by column (order fixed)."""
    total = x[:, 0] * x[:, 0]
    for c in range(1, x.shape[1]):
        total = total + x[:, c] * x[:, c]
    return np.sqrt(total / x.shape[1])


#: x-derivative factors of the dense output's coefficients (x, x^2, x^3, x^4)
DENSE_DERIVATIVE = np.array([1.0, 2.0, 3.0, 4.0])


def switching_law(
    s: np.ndarray,
    position: np.ndarray,
    k: np.ndarray,
    c: np.ndarray,
    qi: np.ndarray,
    vi: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The stop's switching function from the knee's angle and rate, elementwise.

    As :meth:`~swingleg_pin.forces.KneeStop.switching_function`:
    ``g = min(k delta, k delta + c delta_dot)`` (``delta`` where ``k = 0``), with
    ``delta = s (q - position)``, ``delta_dot = s v``.

    Returns:
        ``(g, delta, k delta, k delta + c delta_dot)``.
    """
    delta = s * (qi - position)
    spring = k * delta
    both = spring + c * (s * vi)
    return np.where(k == 0.0, delta, np.minimum(spring, both)), delta, spring, both


def weighted(weights: np.ndarray, K: np.ndarray) -> np.ndarray:
    """``sum_j w_j K_j`` of stacked stages (j, m, n), each element summed in stage order."""
    return np.einsum("j,jmn->mn", weights, K)


def interpolate(y: np.ndarray, h: np.ndarray, Q: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The dense output ``y + h x (Q_0 + x (Q_1 + x (Q_2 + x Q_3)))`` of rows, (m, n).

    ``Q`` is (4, m, n); ``x`` (m,) the rows' step fractions.
    """
    xc = x[:, None]
    return y + (h * x)[:, None] * (Q[0] + xc * (Q[1] + xc * (Q[2] + xc * Q[3])))
