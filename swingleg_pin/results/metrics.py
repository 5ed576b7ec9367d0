"""The metrics the summaries report, each defined once as a pure function of a run's arrays.

Every number a summary, a sweep row or a printed table gives about a run is one
of these, applied to the run's own output samples (docs/metrics.md lists every
key with its formula, units and samples). A metric that is undefined for a run
(a range of zero, a response that never settles, a stop that never engages) is
``None`` (JSON ``null``), never 0 or NaN; the docstrings say when.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: A desired range (rad, m, or per s) at most this is round-off, not a range: an error as a
#: percentage of it is undefined (None).
DEGENERATE_RANGE = 1e-9
#: The settling band: within 2 % of the step's size of the final target.
SETTLING_BAND = 0.02
#: A torque within this fraction of its limit is at the limit (saturated).
AT_LIMIT = 1e-12


def max_abs(x: np.ndarray) -> float:
    """``max |x|`` over the samples, (m,) -> float."""
    return float(np.max(np.abs(x)))


def rms(x: np.ndarray) -> float:
    """The root mean square ``sqrt(mean(x^2))`` over the samples, (m,) -> float."""
    return float(np.sqrt(np.mean(np.square(x))))


def span(x: np.ndarray) -> float:
    """The range ``max x - min x`` over the samples, (m,) -> float."""
    return float(np.ptp(x))


def percent_of_range(error: float, value_range: float) -> float | None:
    """``100 error / value_range``; None when the range is round-off (``DEGENERATE_RANGE``)."""
    return 100.0 * error / value_range if value_range > DEGENERATE_RANGE else None


def saturation_fraction(tau: np.ndarray, limit: float) -> float:
    """The fraction (0-1) of the samples at which ``|tau|`` is at ``limit`` (within
    ``AT_LIMIT`` of it): how much of the run the actuator spends saturated."""
    return float(np.mean(np.abs(tau) >= limit * (1.0 - AT_LIMIT)))


def engaged_time(intervals: Sequence[Sequence[float]]) -> float:
    """The total time (s) of the ``(start, end)`` intervals (each contact of a stop)."""
    return float(sum(end - start for start, end in intervals))


def engaged_samples(t: np.ndarray, intervals: Sequence[Sequence[float]]) -> np.ndarray:
    """Per sample of ``t``: whether it lies in one of the ``(start, end)`` intervals, (m,)."""
    on = np.zeros(t.size, dtype=bool)
    for start, end in intervals:
        on |= (t >= start) & (t <= end)
    return on


def peak_penetration(delta: np.ndarray) -> float | None:
    """The deepest penetration past a stop (rad), ``max delta`` over the samples with
    ``delta > 0``; None when the joint never passed the stop."""
    past = delta[np.isfinite(delta) & (delta > 0.0)]
    return float(past.max()) if past.size else None


def step_size(start: float, target: float) -> float:
    """The size ``|target - start|`` of a step response."""
    return abs(target - start)


def settling_time(
    t: np.ndarray, x: np.ndarray, target: float, start: float, band: float = SETTLING_BAND
) -> float | None:
    """The time (s) after which ``x`` stays within ``band`` (a fraction of the step's size)
    of ``target``: the first sample after the last one outside the band (``t[0]`` if none
    is outside). None when the step has no size (``DEGENERATE_RANGE``) or when the last
    sample is still outside the band (the response did not settle within the run)."""
    size = step_size(start, target)
    if size <= DEGENERATE_RANGE:
        return None
    outside = np.flatnonzero(np.abs(x - target) > band * size)
    if not outside.size:
        return float(t[0])
    last = int(outside[-1])
    return float(t[last + 1]) if last + 1 < t.size else None


def overshoot(x: np.ndarray, target: float, start: float) -> float | None:
    """How far ``x`` goes past ``target`` in the step's direction (the response's units,
    >= 0): ``max(sign(target - start) (x - target), 0)``. None when the step has no size."""
    if step_size(start, target) <= DEGENERATE_RANGE:
        return None
    past = np.sign(target - start) * (x - target)
    return float(max(np.max(past), 0.0))


def steady_state_error(x: np.ndarray, target: float) -> float:
    """``|x - target|`` at the last sample."""
    return float(abs(x[-1] - target))
