"""reference/gait.py's ``MeasuredGait.from_trial`` by definition (issue 31): a synthetic trial
that does not start at 0 s or 0 m, its progression, oscillations about their means, flags,
name and fit report recomputed by hand, and every refusal with the message a user reads."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swingleg_pin.errors import GaitDataError, InvalidParameterError
from swingleg_pin.reference.files import GaitTrial
from swingleg_pin.reference.gait import MIN_TRIAL_RATE_HZ, ClinicalGait, MeasuredGait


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
            (np.abs(e).max(), math.sqrt(np.mean(e**2))), rel=1e-6, abs=1e-15
        )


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


# ------------------------------------------------------------ ClinicalGait.from_trial
def _strided_trial(starts: np.ndarray, source: str = "lab/subject_7.csv") -> GaitTrial:
    """Strides of different lengths, each the same cycle in its own phase: hip, knee, pelvis
    (forward from 4 m at 1.3 m/s plus an oscillation periodic in the phase, height about
    0.95 m), tilt and ankle; 200 Hz from 2 s."""
    t = np.arange(starts[0] - 0.2, starts[-1] + 0.2, 0.005)
    k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, starts.size - 2)
    phase = 2.0 * math.pi * (t - starts[k]) / (starts[k + 1] - starts[k])
    return GaitTrial(
        t, 0.4 * np.cos(phase), 0.6 - 0.5 * np.cos(phase),
        pelvis_forward=4.0 + 1.3 * (t - starts[0]) + 0.02 * np.sin(phase),
        pelvis_up=0.95 + 0.01 * np.cos(2 * phase), cycle_time=False, source=source,
        pelvis_tilt=0.05 * np.sin(phase), ankle_dorsiflexion=0.1 * np.cos(phase),
        time_column="Time",
    )  # fmt: skip


def test_a_mean_cycle_by_hand() -> None:
    starts = np.array([2.0, 3.0, 4.1, 5.05, 6.1])
    trial = _strided_trial(starts)
    gait = ClinicalGait.from_trial(trial, stride_starts=starts)
    durations = np.diff(starts)
    assert gait.name == "subject_7" and gait.stride_s == pytest.approx(durations.mean())
    # the speed over whole strides: the oscillation is periodic, so it is exactly 1.3 (the
    # forward position interpolated linearly between samples: to 1e-12)
    assert gait.speed == pytest.approx(1.3, abs=1e-12)
    fit = gait.fit
    assert fit.follow == "cycle" and fit.stride_source == "given" and fit.strides_detected == 4
    assert fit.stride_s == pytest.approx(durations.mean(), rel=1e-12)
    assert fit.stride_sd_s == pytest.approx(durations.std(), rel=1e-12)
    assert fit.estimate_at_edge is False and fit.speed_m_s == gait.speed
    names = ["hip_flexion", "knee_flexion", "pelvis_forward", "pelvis_up", "pelvis_tilt",
             "ankle_dorsiflexion"]  # fmt: skip
    assert list(fit.residual) == names and list(fit.between_stride_sd) == names
    # every stride is the same cycle: no spread, and the fit follows each sample closely
    assert max(fit.between_stride_sd.values()) < 1e-3
    assert all(mx < 5e-3 and rms <= mx for mx, rms in fit.residual.values())
    f = np.linspace(0.0, 1.0, 11)[:-1]
    w = 2 * math.pi * f
    np.testing.assert_allclose(gait.angles.sample(f), [0.4 * np.cos(w), 0.6 - 0.5 * np.cos(w)],
                               atol=2e-3)  # fmt: skip
    # the pelvis about its mean: the forward oscillation's and the height's own
    np.testing.assert_allclose(gait.pelvis.sample(f),
                               [0.02 * np.sin(w), 0.01 * np.cos(2 * w)], atol=2e-3)  # fmt: skip
    np.testing.assert_allclose(gait.pelvis_tilt.sample(f)[0], 0.05 * np.sin(w), atol=2e-3)
    np.testing.assert_allclose(gait.ankle.sample(f)[0], 0.1 * np.cos(w), atol=2e-3)
    assert ClinicalGait.from_trial(trial, stride_starts=starts, name="x").name == "x"


def test_a_cycle_file_and_a_one_stride_trial() -> None:
    f = np.linspace(0.0, 1.0, 101)  # 0 % and 100 %: the last repeats the first
    w = 2 * math.pi * f
    cycle = GaitTrial(f, 0.4 * np.cos(w), 0.6 - 0.5 * np.cos(w), pelvis_forward=0.02 * np.sin(w),
                      cycle_time=True, source="")  # fmt: skip
    gait = ClinicalGait.from_trial(cycle)
    assert gait.name == "gait" and gait.stride_s is None and gait.speed is None
    assert gait.fit.stride_source == "cycle" and gait.fit.strides_detected == 0
    assert gait.fit.stride_s is None and gait.fit.between_stride_sd is None
    assert gait.pelvis is not None and gait.pelvis_tilt is None and gait.ankle is None
    np.testing.assert_allclose(gait.angles.sample(f[:-1]), [cycle.hip_flexion[:-1],
                               cycle.knee_flexion[:-1]], atol=1e-9)  # fmt: skip
    # one stride of 1.2 s from 3 s, moving at 0.8 m/s from 10 m: its speed from end to end
    t = 3.0 + np.arange(0.0, 1.2, 0.005)
    w = 2 * math.pi * (t - 3.0) / 1.2
    forward = 10.0 + 0.8 * (t - 3.0)
    one = GaitTrial(t, 0.4 * np.cos(w), 0.6 - 0.5 * np.cos(w), pelvis_forward=forward,
                    source="one.csv")  # fmt: skip
    gait = ClinicalGait.from_trial(one, stride_s=1.2)
    assert gait.fit.stride_source == "one stride" and gait.fit.strides_detected == 1
    assert gait.stride_s == 1.2 and gait.fit.stride_sd_s is None
    assert gait.speed == pytest.approx(0.8, rel=1e-12)
    with pytest.raises(InvalidParameterError, match=r"stride duration \(s\)"):
        ClinicalGait.from_trial(one, stride_s=50.0)


def test_a_strides_time_unit_is_checked_with_a_hint() -> None:
    """A one-stride trial whose period comes out in milliseconds, in minutes, or with too few
    samples is refused, naming the time column, the stride and the likely unit."""

    def one_cycle(t: np.ndarray) -> GaitTrial:
        w = 2 * math.pi * (t - t[0]) / (t[-1] - t[0])
        return GaitTrial(t, 0.4 * np.cos(w), 0.6 - 0.5 * np.cos(w), source="u.csv",
                         time_column="T")  # fmt: skip

    with pytest.raises(
        GaitDataError,
        match=r"^u\.csv: time column 'T' gives a stride of "
        r"1\d{3}(\.\d+)? s, outside 0\.2-5 s; is 'T' in milliseconds\?$",
    ):
        ClinicalGait.from_trial(one_cycle(np.arange(0.0, 1200.0, 5.0)))
    with pytest.raises(GaitDataError, match=r"outside 0\.2-5 s$"):  # 50 s: no hint
        ClinicalGait.from_trial(one_cycle(np.arange(0.0, 50.0, 0.2)))
    with pytest.raises(GaitDataError, match=r"outside 0\.2-5 s; is 'T' in minutes, or the "
                       r"trial too short\?$"):  # fmt: skip
        ClinicalGait.from_trial(one_cycle(np.arange(0.0, 0.02, 1e-4)))
    with pytest.raises(GaitDataError, match=r"^u\.csv: time column 'T' gives 1[45]\.?\d* samples "
                       r"per stride of 1 s, fewer than 20$"):  # fmt: skip
        ClinicalGait.from_trial(one_cycle(np.linspace(0.0, 1.0, 15)), stride_s=1.0)
    ClinicalGait.from_trial(one_cycle(np.linspace(0.0, 1.0, 22)), stride_s=1.0)  # 21 per stride


def test_the_cutoff_reaches_the_smoothing_and_refusals_read_whole() -> None:
    """A non-default cutoff is the smoothing spline's own (the channels as
    ``smooth_channels`` gives them at that cutoff); a zero cutoff's whole message; samples
    1.5 s apart get the milliseconds hint (more than 1 s apart)."""
    from swingleg_pin.reference.spline import smooth_channels

    t = np.arange(0.0, 3.0, 0.01)
    trial = _trial(t)
    gait = MeasuredGait.from_trial(trial, cutoff_hz=3.0)
    channels = np.vstack([trial.hip_flexion, trial.knee_flexion, 0 * t, 0 * t, 0 * t, 0 * t,
                          1 + 0 * t])  # fmt: skip
    mine = gait.channels.sample(t)
    np.testing.assert_allclose(mine, smooth_channels(t, channels, 3.0).sample(t), atol=1e-12)
    default = MeasuredGait.from_trial(trial).channels.sample(t)
    assert not np.allclose(mine, default, atol=1e-6)
    with pytest.raises(InvalidParameterError) as err:
        MeasuredGait.from_trial(trial, cutoff_hz=0.0)
    assert str(err.value) == "smoothing cutoff (Hz) must be a finite number > 0, got 0.0"
    with pytest.raises(GaitDataError) as info:
        MeasuredGait.from_trial(_trial(np.arange(0.0, 450.0, 1.5)))
    assert "spaces samples 1.5 s apart (is it in milliseconds?): a trial" in str(info.value)
