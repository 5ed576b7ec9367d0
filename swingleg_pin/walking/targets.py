"""The brain's targets of the actuated biped (:mod:`swingleg_pin.walking.biped`): the swing
leg's ``(psi_t, theta3)`` as smooth functions of the stance angle (the phase clock) or of the
time since heel strike (the time clock), from the passive knee-stop walker's own gait or from
a gait cycle's swing (the package's normal gait, a gait file's mean cycle)."""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy.interpolate import PPoly, make_lsq_spline, make_splrep

from swingleg_pin.conventions import WALKER_SWING_FROM_ABSOLUTE
from swingleg_pin.errors import InvalidParameterError, NoGaitError
from swingleg_pin.reference.gait import (
    DEFAULT_STRIDE_S,
    TOE_OFF_FRACTION,
    ClinicalGait,
    load_gait,
)
from swingleg_pin.walking.knee_stop import KneeStopWalker
from swingleg_pin.walking.kneed import KneedParameters

#: A gait reference's heel-strike stance angle below this (rad) is no step.
MIN_GAIT_HALF_ANGLE = 0.05
#: How far past toe-off and heel strike a gait reference's phase map goes on (cycle fraction).
GAIT_MARGIN = 0.2

_POWERS = np.arange(5, -1, -1.0)


@dataclass(frozen=True)
class PhaseReference:
    """The brain's targets ``q_c,d = S(theta1)`` (2,) over the stance angle (rad): per
    coordinate a quintic smoothing spline through the samples (scipy's ``make_splrep``; its
    third derivative continuous, as the layer's Jacobian needs; smoothing, because the knee's
    catch by its stop is a kink that an interpolant would ring around), evaluated as its
    piecewise polynomials (one interval lookup and one small product a call: the targets are
    evaluated at every right-hand side).

    Attributes:
        theta1: the samples of the targets' variable, increasing, (m,): the stance angle (rad)
            on the phase clock, the time since heel strike (s) on the time clock;
            targets: ``q_c`` there, (m, 2).
        smoothing: the splines' mean squared residual per sample (rad^2).
        gait: the section state ``z`` of the gait the samples came from, if any.
        heel_strike: a gait reference's heel strike ``(theta1, theta1')`` (rad, rad/s): the
            stance angle and a guess of its rate there (the biped's Newton guess follows).
    """

    theta1: np.ndarray
    targets: np.ndarray
    smoothing: float = 1e-10
    gait: tuple[float, ...] | None = None
    heel_strike: tuple[float, float] | None = None
    clock: str = "phase"
    _pieces: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        x = np.asarray(self.theta1, dtype=float)
        y = np.asarray(self.targets, dtype=float)
        if x.ndim != 1 or y.shape != (x.size, 2) or x.size < 8 or np.any(np.diff(x) <= 0):
            raise InvalidParameterError(
                "a phase reference needs >= 8 increasing stance angles and (m, 2) targets"
            )
        # both coordinates on one set of breakpoints (the union of their own smoothing
        # splines' knots, refitted by least squares): one lookup and one product a call
        own = [make_splrep(x, y[:, i], k=5, s=x.size * self.smoothing) for i in range(2)]
        inner = np.unique(np.concatenate([sp.t[6:-6] for sp in own]))
        knots = np.concatenate([np.full(6, x[0]), inner, np.full(6, x[-1])])
        pps = [PPoly.from_spline(make_lsq_spline(x, y[:, i], knots, k=5)) for i in range(2)]
        keep = np.diff(pps[0].x) > 0.0  # the end knots repeat: empty intervals
        breaks = pps[0].x[:-1][keep]
        coefs = np.stack([pp.c[:, keep] for pp in pps], axis=-1)  # (6, intervals, 2), dx^5 first
        table = np.zeros((coefs.shape[1], 4, 2, 6))  # the value's and 3 derivatives' terms
        for d in range(4):
            for k in range(6 - d):  # c_k dx^(5 - k), differentiated d times
                table[:, d, :, k + d] = coefs[k] * math.perm(5 - k, d)
        object.__setattr__(self, "_pieces", (breaks.tolist(), table.reshape(-1, 8, 6)))

    def derivatives(self, theta1: float) -> np.ndarray:
        """``S`` and its first three derivatives at ``theta1`` (rad), (4, 2)."""
        breaks, table = self._pieces
        j = min(max(bisect_right(breaks, theta1) - 1, 0), len(breaks) - 1)
        return (table[j] @ ((theta1 - breaks[j]) ** _POWERS)).reshape(4, 2)

    def at_time(self, t: float) -> tuple[np.ndarray, ...]:
        """A time clock's ``(q_d, v_d, a_d)`` (2,) each at ``t`` (s from heel strike; the last
        pose held, at rest, after the last sample), and zeros for the derivatives along the
        phase (the targets do not depend on the state)."""
        zero = np.zeros(2)
        end = float(self.theta1[-1])
        if t > end:
            return (self.derivatives(end)[0], zero, zero, zero, zero, zero, zero, zero)
        s0, s1, s2, _ = self.derivatives(t)
        return (s0, s1, s2, zero, zero, zero, zero, zero)

    def desired(self, theta1: float, rate: float) -> tuple[np.ndarray, ...]:
        """``(q_d, v_d, a_d)`` (2,) each at stance angle ``theta1`` (rad) and rate (rad/s),
        and their derivatives ``dq_d/dtheta1, dv_d/dtheta1, dv_d/drate, da_d/dtheta1,
        da_d/drate``."""
        s0, s1, s2, s3 = self.derivatives(theta1)
        return (s0, s1 * rate, s2 * rate * rate,
                s1, s2 * rate, s1, s3 * rate * rate, 2.0 * s2 * rate)  # fmt: skip


@lru_cache(maxsize=16)
def passive_reference(legs: KneedParameters, slope_rad: float,
                      clock: str = "phase") -> PhaseReference:  # fmt: skip
    """The passive knee-stop walker's first stable period-one gait at ``slope_rad`` as a
    phase reference, or on the ``"time"`` clock over its step's time (raises
    :class:`NoGaitError` when it has none). Memoized (a few seconds of Newton per legs and
    slope; the parameters are frozen, the result immutable)."""
    from swingleg_pin.walking.cycles import newton

    walker = KneeStopWalker(legs, slope_rad)
    found = (newton(walker, z0) for z0 in walker.starting_guesses())
    cycle = next((c for c in found if c is not None and c.stable), None)  # the first stable
    if cycle is None:
        raise NoGaitError(
            f"no stable passive knee-stop gait at {math.degrees(slope_rad):.4g} deg to take "
            "the brain's targets from (reference_slope_deg)"
        )
    step = walker.step(walker.embedding @ cycle.z, dense=True)
    x, t = step.x, step.t
    along = t if clock == "time" else x[:, 0]
    keep = np.concatenate([[True], np.diff(along) > 1e-9])
    x, along = x[keep], along[keep]
    return PhaseReference(along, np.column_stack([x[:, 0] + x[:, 1], x[:, 2]]),
                          gait=tuple(float(v) for v in cycle.z), clock=clock)  # fmt: skip


def gait_phase_reference(gait: ClinicalGait, legs: KneedParameters,
                         toe_off_fraction: float = TOE_OFF_FRACTION,
                         samples: int = 161, clock: str = "phase",
                         stride_s: float | None = None) -> PhaseReference:  # fmt: skip
    """A gait cycle's swing (``toe_off_fraction`` to heel strike) as the brain's targets over
    the stance angle: the thigh's absolute angle is the hip flexion (plus the pelvis tilt, if
    the gait has one; seed 000's mapping), the shank's that minus the knee flexion, mapped to
    ``(psi_t, theta3)`` by :data:`~swingleg_pin.conventions.WALKER_SWING_FROM_ABSOLUTE`; the
    swing's cycle fraction maps linearly onto ``theta1`` in ``[-theta_e, theta_e]``, where
    ``theta_e`` puts the swing foot of the gait's heel-strike pose on the ground (a symmetric
    step: ``L cos theta_e = l_t cos psi_t + l_s cos psi_s``), with the guess of a stance rate
    there that sweeps ``2 theta_e`` in the swing's time (``stride_s``, else the gait's stride,
    else 1.1 s; the walker's Newton guess is that pose's heel strike). The map goes on, with
    the cycle, :data:`GAIT_MARGIN` of the cycle past both ends (a step that starts early or
    strikes late follows the gait's own late stance and loading response: no extrapolation).
    On the ``"time"`` clock the swing is played over ``(1 - toe_off_fraction) stride``, and
    the cycle on from heel strike to the next toe-off (a whole stride from toe-off). Raises
    :class:`InvalidParameterError` when the heel-strike pose makes no step (``theta_e``
    below :data:`MIN_GAIT_HALF_ANGLE`)."""
    swing = 1.0 - toe_off_fraction
    lo, hi = (0.0, 1.0) if clock == "time" else (-GAIT_MARGIN, swing + GAIT_MARGIN)
    s = toe_off_fraction + np.linspace(lo, hi, samples)  # cycle fractions, toe-off at 0
    flexion = gait.angles.sample_all(s)[0]  # (hip, knee) flexion (2, m), rad
    thigh = flexion[0] + (gait.pelvis_tilt.sample_all(s)[0][0] if gait.pelvis_tilt else 0.0)
    targets = (WALKER_SWING_FROM_ABSOLUTE @ np.vstack([thigh, thigh - flexion[1]])).T
    hip_hs, knee_hs = gait.angles.evaluate(1.0)[0]
    tilt_hs = gait.pelvis_tilt.evaluate(1.0)[0][0] if gait.pelvis_tilt else 0.0
    psi_t, knee = WALKER_SWING_FROM_ABSOLUTE @ np.array([hip_hs + tilt_hs,
                                                         hip_hs + tilt_hs - knee_hs])  # fmt: skip
    reach = (legs.thigh_length * math.cos(psi_t)
             + legs.shank_length * math.cos(psi_t + knee)) / legs.leg_length  # fmt: skip
    half = math.acos(min(reach, 1.0))
    if half < MIN_GAIT_HALF_ANGLE:
        raise InvalidParameterError(
            f"gait {gait.name!r}: its heel-strike pose (hip flexion {math.degrees(hip_hs):.3g} "
            f"deg, knee flexion {math.degrees(knee_hs):.3g} deg) puts the swing foot under the "
            f"hip: a stance angle of {half:.3g} rad, no step"
        )
    swing_s = swing * (stride_s or gait.stride_s or DEFAULT_STRIDE_S)
    if clock == "time":
        along = (s - toe_off_fraction) / swing * swing_s
    else:
        along = -half + 2.0 * half * (s - toe_off_fraction) / swing
    return PhaseReference(along, targets, heel_strike=(half, 2.0 * half / swing_s), clock=clock)


@lru_cache(maxsize=16)
def cached_gait_reference(name: str, legs: KneedParameters, toe_off_fraction: float, clock: str,
                    stride_s: float) -> PhaseReference:  # fmt: skip
    gait = load_gait(name)
    if not isinstance(gait, ClinicalGait):  # load_gait's default follow is the cycle
        raise InvalidParameterError(f"--reference {name}: the brain's targets need a gait cycle")
    return gait_phase_reference(gait, legs, toe_off_fraction, clock=clock, stride_s=stride_s)
