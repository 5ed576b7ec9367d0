"""``ClinicalGait.from_trial`` by definition (issue 31): each branch's fit recomputed by hand.

A cycle-percent file is one cycle, its repeated 100 % row dropped; a one-stride trial is
fitted from its first sample; a trial of several strides is cut at its hip events and the
mean of its time-normalized strides fitted. The fits are least squares on a design matrix
written here, the harmonics capped by the samples, the speed the pelvis's travel between the
first and last stride start over their time, and every refusal names the file.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import swingleg_pin.reference.gait as gait_module
from swingleg_pin.errors import GaitDataError, InvalidParameterError
from swingleg_pin.reference.files import GaitTrial
from swingleg_pin.reference.gait import PELVIS_HARMONICS, ClinicalGait
from swingleg_pin.reference.strides import detect_strides, mean_cycle, phase_of

TAU = 2.0 * math.pi


def _lstsq_fourier(s: np.ndarray, y: np.ndarray, n: int) -> np.ndarray:
    """``[mean, cos_1..n, sin_1..n]`` of the least-squares fit of ``y`` at fractions ``s``."""
    k = np.arange(1, n + 1)
    design = np.hstack([np.ones((s.size, 1)), np.cos(TAU * np.outer(s, k)),
                        np.sin(TAU * np.outer(s, k))])  # fmt: skip
    return np.linalg.lstsq(design, y, rcond=None)[0]


def _coefficients(series, row: int) -> np.ndarray:
    return np.r_[series.mean[row], series.cos[row], series.sin[row]]


def _rich(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hip and knee flexion with harmonics beyond a 2-harmonic fit (rad), at fractions s."""
    hip = 0.3 * np.cos(TAU * s) + 0.05 * np.sin(3 * TAU * s) + 0.02 * np.cos(5 * TAU * s) + 0.1
    knee = 0.5 - 0.4 * np.cos(TAU * s) + 0.1 * np.sin(2 * TAU * s) + 0.03 * np.sin(4 * TAU * s)
    return hip, knee


def test_a_cycle_file_drops_its_repeated_last_row() -> None:
    """0 % .. 100 % in 101 rows: the fit is the least squares over the 100 rows before 100 %
    (the data's higher harmonics make the repeated row matter), the report that of a cycle."""
    s = np.linspace(0.0, 1.0, 101)
    hip, knee = _rich(s)
    gait = ClinicalGait.from_trial(GaitTrial(s, hip, knee, cycle_time=True, source="c.csv"),
                                   harmonics=2)  # fmt: skip
    for row, y in enumerate((hip, knee)):
        want = _lstsq_fourier(s[:100], y[:100], 2)
        np.testing.assert_allclose(_coefficients(gait.angles, row), want, atol=1e-13)
    fit = gait.fit
    assert (fit.follow, fit.stride_s, fit.strides_detected, fit.stride_sd_s) == (
        "cycle", None, 0, None)  # fmt: skip
    assert fit.stride_source == "cycle" and fit.estimate_at_edge is False
    assert fit.between_stride_sd is None and fit.speed_m_s is None
    assert gait.stride_s is None and gait.speed is None and gait.name == "c"
    # the residual (max, rms) over the rows used
    e = gait.angles.sample(s[:100])[0] - hip[:100]
    assert fit.residual["hip_flexion"] == pytest.approx(
        (np.abs(e).max(), math.sqrt(np.mean(e**2))), rel=1e-9
    )


def test_the_harmonics_are_capped_by_the_samples() -> None:
    """At most ``(m - 1) // 2`` harmonics from ``m`` samples (a cycle of 9 rows after its
    100 % one: 4), and ``(points - 1) // 2`` from a mean cycle of 200 points (99)."""
    s = np.linspace(0.0, 1.0, 10)
    hip, knee = _rich(s)
    gait = ClinicalGait.from_trial(GaitTrial(s, hip, knee, cycle_time=True), harmonics=10)
    assert gait.angles.harmonics == 4
    np.testing.assert_allclose(_coefficients(gait.angles, 0),
                               _lstsq_fourier(s[:9], hip[:9], 4), atol=1e-12)  # fmt: skip
    t = np.arange(0.0, 6.0, 0.005)
    hip, knee = _rich(t / 1.2)
    many = ClinicalGait.from_trial(GaitTrial(t, hip, knee, source="w.csv"), harmonics=150)
    assert many.angles.harmonics == 99
    assert many.fit.strides_detected >= 3


def test_several_strides_are_averaged_and_fitted_by_hand() -> None:
    """A 1.2 s stride over 6 s: the strides at the hip's maximum flexion
    (``detect_strides``), their mean at 200 cycle fractions (``mean_cycle``) fitted by least
    squares, the stride statistics and between-stride spread in the report."""
    t = np.arange(0.0, 6.0, 0.005)
    hip, knee = _rich(t / 1.2)
    tilt = 0.05 * np.sin(TAU * t / 1.2)
    trial = GaitTrial(t, hip, knee, pelvis_tilt=tilt, source="lab/w.csv")
    gait = ClinicalGait.from_trial(trial, harmonics=3)
    strides = detect_strides(t, hip, knee)
    cycle = mean_cycle(t, [hip, knee, tilt], strides)
    for row in range(2):
        want = _lstsq_fourier(cycle.fraction, cycle.mean[row], 3)
        np.testing.assert_allclose(_coefficients(gait.angles, row), want, atol=1e-12)
    want = _lstsq_fourier(cycle.fraction, cycle.mean[2], 3)
    np.testing.assert_allclose(_coefficients(gait.pelvis_tilt, 0), want, atol=1e-12)
    fit = gait.fit
    assert fit.stride_source == "detected" and fit.strides_detected == strides.count
    assert fit.stride_s == pytest.approx(strides.period_s, rel=1e-15)
    assert fit.stride_sd_s == pytest.approx(strides.sd_s, rel=1e-12, abs=1e-15)
    assert gait.stride_s == fit.stride_s and abs(fit.stride_s - 1.2) < 1e-3
    # a channel missing between present ones (no pelvis) does not end the residuals
    assert list(fit.residual) == ["hip_flexion", "knee_flexion", "pelvis_tilt"]
    assert list(fit.between_stride_sd) == ["hip_flexion", "knee_flexion", "pelvis_tilt"]
    for row, name in enumerate(["hip_flexion", "knee_flexion", "pelvis_tilt"]):
        want = math.sqrt(np.mean(cycle.sd[row] ** 2))
        assert fit.between_stride_sd[name] == pytest.approx(want, rel=1e-12, abs=1e-15)
    assert gait.pelvis is None and gait.ankle is None and gait.name == "w"


def test_the_speed_is_the_travel_between_the_first_and_last_stride_start() -> None:
    """With a slow acceleration in the pelvis's forward position the mean slope depends on
    the span: it is ``(x(s_last) - x(s_first)) / (s_last - s_first)`` over the detected
    strides; the pelvis keeps at most ``PELVIS_HARMONICS`` harmonics, about its mean."""
    t = np.arange(0.3, 6.3, 0.005)
    hip, knee = _rich(t / 1.2)
    forward = 2.0 + 1.1 * t + 0.01 * t**2 + 0.02 * np.sin(TAU * t / 1.2)
    up = 0.95 + 0.01 * np.cos(2 * TAU * t / 1.2)
    trial = GaitTrial(t, hip, knee, pelvis_forward=forward, pelvis_up=up)
    gait = ClinicalGait.from_trial(trial, harmonics=8)
    s = detect_strides(t, hip, knee).starts
    xa, xb = np.interp([s[0], s[-1]], t, forward)
    assert gait.speed == pytest.approx((xb - xa) / (s[-1] - s[0]), rel=1e-13)
    assert gait.fit.speed_m_s == gait.speed
    assert gait.pelvis.harmonics == min(PELVIS_HARMONICS, 8)
    assert np.all(gait.pelvis.mean == 0.0)
    # one stride: the travel from the first sample to the last
    short = t <= 1.5
    one = ClinicalGait.from_trial(GaitTrial(t[short], hip[short], knee[short],
                                            pelvis_forward=forward[short]))  # fmt: skip
    assert one.fit.stride_source == "one stride"
    tt = t[short]
    want = (forward[short][-1] - forward[short][0]) / (tt[-1] - tt[0])
    assert one.speed == pytest.approx(want, rel=1e-13)


def test_a_cycle_file_has_no_speed_even_with_a_forward_column() -> None:
    s = np.linspace(0.0, 1.0, 51)
    hip, knee = _rich(s)
    gait = ClinicalGait.from_trial(GaitTrial(s, hip, knee, pelvis_forward=0.01 * np.sin(TAU * s),
                                             cycle_time=True), harmonics=3)  # fmt: skip
    assert gait.speed is None and gait.pelvis is not None
    assert gait.pelvis.harmonics == min(PELVIS_HARMONICS, 3)


def test_refusals_name_the_file() -> None:
    t = np.arange(0.0, 6.0, 0.005)
    hip, knee = _rich(t / 1.2)
    trial = GaitTrial(t, hip, knee, source="lab/w.csv")
    with pytest.raises(InvalidParameterError) as info:
        ClinicalGait.from_trial(trial, stride_s=9.0)
    assert str(info.value) == "stride duration (s) must be in [0.2, 5], got 9.0"
    with pytest.raises(GaitDataError) as err:
        ClinicalGait.from_trial(trial, stride_starts=[1.0, 0.5])
    assert str(err.value) == "lab/w.csv: stride starts must increase, got [1.0, 0.5]"
    # the given stride is used for the events (not re-estimated): a stride of 2.4 s (two
    # of the trial's) finds every other hip maximum
    double = ClinicalGait.from_trial(trial, stride_s=2.4)
    assert double.fit.stride_s == pytest.approx(2.4, abs=0.01)


@pytest.mark.parametrize("chunk", [None, 7])
def test_the_residuals_are_of_every_sample_in_a_stride(monkeypatch, chunk) -> None:
    """The fit's residual (max, rms) over the samples inside the detected strides, each at
    its own phase (``phase_of``), recomputed here in one piece: the same whether the trial
    is taken in one chunk or in chunks of 7 samples (and a cycle file's, in chunks too)."""
    if chunk is not None:
        monkeypatch.setattr(gait_module, "RESIDUAL_CHUNK", chunk)
    t = np.arange(0.0, 6.0, 0.005)
    hip, knee = _rich(t / 1.2)
    gait = ClinicalGait.from_trial(GaitTrial(t, hip, knee), harmonics=3)
    mask, phase = phase_of(t, detect_strides(t, hip, knee))
    for row, (name, y) in enumerate((("hip_flexion", hip), ("knee_flexion", knee))):
        e = gait.angles.sample(phase[mask])[row] - y[mask]
        want = (float(np.abs(e).max()), math.sqrt(float(np.mean(e**2))))
        assert gait.fit.residual[name] == pytest.approx(want, rel=1e-12)
    s = np.linspace(0.0, 1.0, 101)
    hip, knee = _rich(s)
    cycle = ClinicalGait.from_trial(GaitTrial(s, hip, knee, cycle_time=True), harmonics=2)
    e = cycle.angles.sample(s[:100])[1] - knee[:100]
    want = (float(np.abs(e).max()), math.sqrt(float(np.mean(e**2))))
    assert cycle.fit.residual["knee_flexion"] == pytest.approx(want, rel=1e-12)


def test_the_first_sample_counts_when_a_stride_starts_there() -> None:
    """Strides given from the trial's first sample: that sample (a spike, the largest error)
    is in the residual's maximum."""
    t = np.arange(0.0, 6.0, 0.005)
    hip, knee = _rich(t / 1.2)
    hip[0] += 0.5
    starts = [0.0, 1.2, 2.4, 3.6, 4.8]
    gait = ClinicalGait.from_trial(GaitTrial(t, hip, knee), harmonics=3, stride_starts=starts)
    strides = detect_strides(t, hip, knee, stride_starts=np.array(starts))
    mask, phase = phase_of(t, strides)
    assert mask[0]
    e = gait.angles.sample(phase[mask])[0] - hip[mask]
    assert np.argmax(np.abs(e)) == 0
    assert gait.fit.residual["hip_flexion"][0] == pytest.approx(np.abs(e).max(), rel=1e-12)


def test_sample_deg_is_the_cycle_in_degrees() -> None:
    """``sample_deg``: hip and knee flexion at cycle fractions, in degrees (for files and
    plots), from the cycle's own series."""
    s = np.linspace(0.0, 1.0, 101)
    hip, knee = _rich(s)
    gait = ClinicalGait.from_trial(GaitTrial(s, hip, knee, cycle_time=True), harmonics=5)
    at = np.array([0.0, 0.13, 0.5, 0.91])
    hip_deg, knee_deg = gait.sample_deg(at)
    rad = gait.angles.sample(at)
    np.testing.assert_allclose(hip_deg, np.degrees(rad[0]), rtol=1e-15)
    np.testing.assert_allclose(knee_deg, np.degrees(rad[1]), rtol=1e-15)
    assert hip_deg.shape == knee_deg.shape == (4,)
