"""reference/gait.py's ``MeasuredGait.from_trial`` by definition (issue 31): a synthetic trial
that does not start at 0 s or 0 m, its progression, oscillations about their means, flags,
name and fit report recomputed by hand, and every refusal with the message a user reads."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swingleg_pin.errors import GaitDataError, InvalidParameterError
from swingleg_pin.reference.files import GaitTrial
from swingleg_pin.reference.gait import MIN_TRIAL_RATE_HZ, MeasuredGait


def _trial(t: np.ndarray, **columns) -> GaitTrial:
    w = 2.0 * math.pi * t
    return GaitTrial(t, 0.4 * np.cos(w), 0.6 + 0.5 * np.sin(w), source="data/walk_03.csv",
                     time_column="Time", **columns)  # fmt: skip


def test_a_trial_is_followed_about_its_progression_and_means() -> None:
    t = 5.0 + np.arange(0.0, 3.0, 0.01)  # starts at 5 s, 100 Hz
    tau = t - 5.0
    forward = 3.0 + 1.2 * tau + 0.02 * np.sin(2.0 * math.pi * t)  # from 3 m, at 1.2 m/s
    up = 0.9 + 0.03 * np.cos(4.0 * math.pi * t)
    gait = MeasuredGait.from_trial(_trial(t, pelvis_forward=forward, pelvis_up=up),
                                   cutoff_hz=10.0)  # fmt: skip
    slope = float(np.polyfit(tau, forward, 1)[0])  # the line through the samples
    assert gait.speed == pytest.approx(slope, rel=1e-12) and abs(gait.speed - 1.2) < 0.01
    assert gait.name == "walk_03" and gait.has_pelvis and not gait.has_tilt
    assert not gait.has_ankle and gait.duration == pytest.approx(2.99, abs=1e-9)
    # the channels, from 0 s: the angles, the forward oscillation about the progression and
    # its mean, the height about its mean, zero tilt and ankle, and the constant 1
    osc = forward - slope * tau
    expected = np.vstack([0.4 * np.cos(2 * math.pi * t), 0.6 + 0.5 * np.sin(2 * math.pi * t),
                          osc - osc.mean(), up - up.mean(), 0 * t, 0 * t, 1 + 0 * t])  # fmt: skip
    sampled = gait.channels.sample(tau)
    assert abs(expected[2].mean()) < 1e-12 and abs(osc.mean() - 3.0) < 0.01
    np.testing.assert_allclose(sampled, expected, atol=5e-3)  # a 10 Hz smoothing at the ends
    # the report: followed as a trial, no strides, the residual (max, rms) per present column
    fit = gait.fit
    assert (fit.follow, fit.stride_s, fit.strides_detected, fit.stride_sd_s) == (
        "trial", None, 0, None)  # fmt: skip
    assert fit.stride_source == "trial" and fit.estimate_at_edge is False
    assert fit.between_stride_sd is None and fit.speed_m_s == gait.speed
    names = ["hip_flexion", "knee_flexion", "pelvis_forward", "pelvis_up"]
    assert list(fit.residual) == names
    for row, name in enumerate(names):
        e = sampled[row] - expected[row]
        assert fit.residual[name] == pytest.approx(
            (np.abs(e).max(), math.sqrt(np.mean(e**2))), rel=1e-6, abs=1e-15)


def test_a_trial_without_pelvis_or_source_name() -> None:
    t = np.arange(0.0, 2.0, 0.02)
    trial = GaitTrial(t, np.cos(2 * math.pi * t), np.sin(2 * math.pi * t) + 1.0,
                      pelvis_tilt=0.1 * t, ankle_dorsiflexion=0.2 + 0 * t)  # fmt: skip
    gait = MeasuredGait.from_trial(trial)
    assert gait.name == "trial" and gait.speed is None and gait.fit.speed_m_s is None
    assert not gait.has_pelvis and gait.has_tilt and gait.has_ankle
    assert list(gait.fit.residual) == ["hip_flexion", "knee_flexion", "pelvis_tilt",
                                       "ankle_dorsiflexion"]  # fmt: skip
    assert MeasuredGait.from_trial(trial, name="mine").name == "mine"
    # a height alone counts as a pelvis, about its mean
    up = 1.0 + 0.01 * np.sin(2 * math.pi * t)
    with_up = MeasuredGait.from_trial(GaitTrial(t, trial.hip_flexion, trial.knee_flexion,
                                                pelvis_up=up))  # fmt: skip
    assert with_up.has_pelvis and with_up.speed is None
    np.testing.assert_allclose(with_up.channels.sample(t)[3], up - up.mean(), atol=1e-3)


def test_what_a_trial_to_follow_refuses() -> None:
    t = np.arange(0.0, 3.0, 0.01)
    cycle = GaitTrial(np.linspace(0, 1, 50), np.zeros(50), np.zeros(50), cycle_time=True,
                      source="cycle.csv")  # fmt: skip
    with pytest.raises(GaitDataError) as err:
        MeasuredGait.from_trial(cycle)
    assert str(err.value) == (
        "cycle.csv: a cycle-percent file has no time of its own to follow; use follow='cycle'"
    )
    with pytest.raises(InvalidParameterError, match=r"smoothing cutoff \(Hz\)"):
        MeasuredGait.from_trial(_trial(t), cutoff_hz=0.0)
    # samples too far apart: in seconds (no hint), or in milliseconds (a hint)
    slow = np.arange(0.0, 30.0, 0.1)
    with pytest.raises(GaitDataError) as err:
        MeasuredGait.from_trial(_trial(slow))
    assert str(err.value) == (
        "data/walk_03.csv: time column 'Time' spaces samples 0.1 s apart: a trial to follow "
        f"needs {MIN_TRIAL_RATE_HZ:g} Hz or more"
    )
    millis = np.arange(0.0, 3000.0, 10.0)
    with pytest.raises(GaitDataError) as err:
        MeasuredGait.from_trial(_trial(millis))
    assert "spaces samples 10 s apart (is it in milliseconds?): a trial" in str(err.value)
    second = np.arange(0.0, 300.0, 1.0)  # 1 s apart: slow, but not milliseconds
    with pytest.raises(GaitDataError, match=r"1 s apart: a trial"):
        MeasuredGait.from_trial(_trial(second))
    # just above the slowest rate allowed is followed, just below it refused
    spacing = 1.0 / MIN_TRIAL_RATE_HZ
    assert MeasuredGait.from_trial(_trial(np.arange(0.0, 3.0, 0.998 * spacing))).speed is None
    with pytest.raises(GaitDataError, match="0.0501 s apart"):
        MeasuredGait.from_trial(_trial(np.arange(0.0, 3.0, 1.002 * spacing)))
