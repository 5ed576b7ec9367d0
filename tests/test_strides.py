"""reference/strides.py by definition (issue 31): each function on a synthetic trial whose
answer is known in closed form (periods, event times between samples, means and spreads of
strides built to have them), and every refusal with the message a user reads."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swingleg_pin.errors import GaitDataError
from swingleg_pin.reference.strides import (
    DETECTION_RATE_HZ,
    MIN_STRIDE_S,
    PERIODIC_CORRELATION,
    Strides,
    autocorrelation,
    detect_strides,
    estimate_stride,
    hip_events,
    mean_cycle,
    phase_of,
    uniform_grid,
)


def _hip(t: np.ndarray, period: float, t0: float = 0.0) -> np.ndarray:
    """A hip angle (rad) whose maxima lie at ``t0 + k period`` exactly: a cosine and a
    second harmonic in phase with it (both peak there; 0.3 rad amplitude)."""
    w = 2.0 * math.pi * (t - t0) / period
    return 0.3 * np.cos(w) + 0.05 * np.cos(2.0 * w)


def _knee(t: np.ndarray, period: float) -> np.ndarray:
    return 0.5 + 0.4 * np.sin(2.0 * math.pi * t / period)


# ------------------------------------------------------------------ uniform grid
def test_the_uniform_grid_keeps_the_datas_rate_below_the_cap_and_caps_it_above() -> None:
    t = np.linspace(0.0, 2.0, 9)  # 4 Hz: below the cap, kept
    grid, y = uniform_grid(t, (3.0 * t + 1.0, -t), DETECTION_RATE_HZ)
    np.testing.assert_array_equal(grid, t)
    np.testing.assert_allclose(y, np.vstack([3.0 * grid + 1.0, -grid]), atol=1e-12)
    fast = 1.0 + np.arange(1025) / 1024  # 1024 Hz: resampled at the cap, from the first sample
    grid, y = uniform_grid(fast, (fast * fast,), 256.0)
    np.testing.assert_array_equal(grid, 1.0 + np.arange(257) / 256)
    np.testing.assert_allclose(y[0], grid * grid, atol=1e-5)  # linear interpolation of t^2
    # the step is the median sample spacing: one long gap does not change it
    gappy = np.concatenate([np.linspace(0.0, 1.0, 51), [1.5]])
    assert uniform_grid(gappy, (gappy,), 200.0)[0][1] == pytest.approx(0.02, rel=1e-12)


# ---------------------------------------------------------------- autocorrelation
def test_the_autocorrelation_of_a_sinusoid_is_its_cosine() -> None:
    """``(1/(n-k)) sum x_i x_{i+k}`` of a unit-variance sinusoid is ``cos(w k dt)`` up to
    the ends' partial periods; a second row with the same sinusoid averages to the same; a
    constant row is left out of the average (its variance is 0, its detrended round-off
    too small to count)."""
    dt, period = 0.005, 0.8
    t = dt * np.arange(2000)  # 10 s: 12.5 periods
    x = np.sin(2.0 * math.pi * t / period)
    lags = np.array([0, 40, 80, 160, 400])
    expected = np.cos(2.0 * math.pi * lags * dt / period)
    one = autocorrelation(x[None, :].copy())
    np.testing.assert_allclose(one[lags], expected, atol=0.02)
    assert one[0] == pytest.approx(1.0, abs=1e-12)
    two = autocorrelation(np.vstack([x, x, np.full_like(x, 3.0)]))
    np.testing.assert_allclose(two, one, atol=1e-12)
    # a linear trend is removed first: a ramp plus the sinusoid correlates as the sinusoid
    ramp = autocorrelation((x + 5.0 * t)[None, :])
    np.testing.assert_allclose(ramp[lags], one[lags], atol=0.03)


# ------------------------------------------------------------------ the period
@pytest.mark.parametrize("period", [0.55, 1.1, 1.37])
def test_the_period_is_found_between_samples(period: float) -> None:
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0.0, 8.0 * period, 3000))  # irregular samples
    estimate, at_edge = estimate_stride(t, (_hip(t, period), _knee(t, period)))
    assert estimate is not None and not at_edge
    # the grid is 5 ms; the parabola through the peak puts it within half a sample
    assert abs(estimate - period) < 2.5e-3


def test_a_period_outside_the_range_is_at_its_edge_and_no_periodicity_is_none() -> None:
    period = 1.0
    t = np.linspace(0.0, 8.0, 1601)
    angles = (_hip(t, period), _knee(t, period))
    # the range stops short of the period: the best correlation is at its upper end
    estimate, at_edge = estimate_stride(t, angles, bounds=(0.4, 0.8))
    assert at_edge and estimate is not None and 0.8 <= estimate <= 0.8 * 1.05 + 0.005
    # a range that is empty, or shorter than three samples, has no period
    assert estimate_stride(t, angles, bounds=(0.8, 0.8)) == (None, False)
    assert estimate_stride(t, angles, bounds=(0.001, 0.012)) == (None, False)
    noise = np.random.default_rng(0).standard_normal((2, t.size))
    assert estimate_stride(t, noise) == (None, False)
    # the default range: from MIN_STRIDE_S to two thirds of the trial
    short = np.linspace(0.0, 3.0 * MIN_STRIDE_S / 2.0 - 0.01, 100)
    assert estimate_stride(short, (_hip(short, 0.3),)) == (None, False)
    assert PERIODIC_CORRELATION == 0.5


# ------------------------------------------------------------------ hip events
def test_hip_events_are_the_hips_maxima_between_samples() -> None:
    period, t0 = 1.05, 3.237  # maxima at 3.237 + k 1.05: never on the 100 Hz samples
    t = 3.0 + np.arange(0.0, 7.0, 0.01)  # a record that starts at 3 s
    events = hip_events(t, _hip(t, period, t0), period)
    truth = t0 + period * np.arange(-1, 7)
    truth = truth[(truth > t[1]) & (truth < t[-2])]
    assert events.size == truth.size
    np.testing.assert_allclose(events, truth, atol=2e-4)
    # a short record (at most 30 grid samples) is searched unfiltered
    few = np.linspace(0.0, 0.14, 29)
    peak = 0.0713
    assert hip_events(few, -((few - peak) ** 2), 0.3) == pytest.approx([peak], abs=1e-9)


# ---------------------------------------------------------------- detect strides
def test_detected_strides_are_the_hip_events_and_their_statistics() -> None:
    period, t0 = 0.98, 0.41
    t = np.arange(0.0, 9.0, 0.005)
    s = detect_strides(t, _hip(t, period, t0), _knee(t, period), source="trial.csv")
    truth = t0 + period * np.arange(9)
    np.testing.assert_allclose(s.starts, truth[truth < 9.0], atol=2e-4)
    assert s.source == "detected" and s.count == s.starts.size - 1
    assert s.period_s == pytest.approx(np.diff(s.starts).mean(), rel=1e-12)
    assert s.sd_s == pytest.approx(np.diff(s.starts).std(), rel=1e-9, abs=1e-12)
    assert s.estimate_s == pytest.approx(period, abs=1e-3) and not s.at_edge
    np.testing.assert_array_equal(s.durations, np.diff(s.starts))
    # a known stride: only the events are searched, the estimate is the one given
    given = detect_strides(t, _hip(t, period, t0), _knee(t, period), stride_s=0.98)
    assert given.estimate_s == 0.98 and given.source == "detected"
    np.testing.assert_allclose(given.starts, s.starts, atol=1e-12)


def test_a_trial_of_about_one_stride_is_one_stride() -> None:
    t = np.linspace(0.0, 1.2, 241)
    s = detect_strides(t, _hip(t, 1.2), _knee(t, 1.2))
    assert s.source == "one stride" and s.count == 1 and s.estimate_s is None
    np.testing.assert_array_equal(s.starts, [0.0, 1.2])
    assert s.period_s == 1.2 and s.sd_s == 0.0
    # a known stride longer than half the trial: one event, one stride with the estimate
    one = detect_strides(t, _hip(t, 1.2, 0.6), _knee(t, 1.2), stride_s=1.0)
    assert one.source == "one stride" and one.estimate_s == 1.0 and one.count == 1
    np.testing.assert_array_equal(one.starts, [t[0], t[-1]])  # the whole trial
    assert one.at_edge is False


def test_a_missed_hip_event_names_the_stride_and_its_times() -> None:
    period = 1.0
    t = np.arange(0.0, 8.0, 0.005)
    hip = _hip(t, period)
    flat = (t > 3.5) & (t < 4.5)  # held at the trough: the maximum at 4 s is gone
    hip[flat] = _hip(np.array([3.5]), period)[0]
    with pytest.raises(GaitDataError) as err:
        detect_strides(t, hip, _knee(t, period), stride_s=period, source="walk.mot")
    assert str(err.value) == (
        "walk.mot: stride 3 (3.000-5.000 s) lasts 2.000 s, far from the typical 1.000 s: a "
        "missed or extra hip event; give the strides with stride_starts (--stride-starts)"
    )
    # an extra event (a stride far too short; events are searched 0.6 of the stride given
    # apart, so it needs a stride given too short) is refused too
    hip2 = _hip(t, period) + 0.6 * np.exp(-(((t - 2.4) / 0.04) ** 2))
    short = r"^stride 2 \(2\.000-2\.(39|40)\d s\) lasts 0\.(39|40)\d s"
    with pytest.raises(GaitDataError, match=short):
        detect_strides(t, hip2, _knee(t, period), stride_s=0.5)


@pytest.mark.parametrize(
    "starts, message",
    [
        ([0.5], "f.csv: stride starts must be at least 2 finite times (s)"),
        ([[0.5, 1.5]], "f.csv: stride starts must be at least 2 finite times (s)"),
        ([0.5, float("nan"), 2.0], "f.csv: stride starts must be at least 2 finite times (s)"),
        ([0.5, 1.5, 1.5], "f.csv: stride starts must increase, got [0.5, 1.5, 1.5]"),
        ([0.5, 1.5, 1.0], "f.csv: stride starts must increase, got [0.5, 1.5, 1.0]"),
        ([-0.1, 1.5], "f.csv: stride starts -0.1-1.5 s lie outside the trial (0-3 s)"),
        ([0.5, 3.01], "f.csv: stride starts 0.5-3.01 s lie outside the trial (0-3 s)"),
        ([0.5, 1.5, 3.5], "f.csv: stride starts 0.5-3.5 s lie outside the trial (0-3 s)"),
    ],
)
def test_given_stride_starts_are_checked(starts, message) -> None:
    t = np.linspace(0.0, 3.0, 301)
    with pytest.raises(GaitDataError) as err:
        detect_strides(t, _hip(t, 1.0), _knee(t, 1.0), stride_starts=starts, source="f.csv")
    assert str(err.value) == message
    with pytest.raises(GaitDataError) as err:  # no source: no prefix
        detect_strides(t, _hip(t, 1.0), _knee(t, 1.0), stride_starts=starts)
    assert str(err.value) == message.removeprefix("f.csv: ")


def test_given_stride_starts_are_taken_as_they_are() -> None:
    t = np.linspace(0.0, 3.0, 301)
    # the trial's own ends are allowed, to round-off
    s = detect_strides(t, _hip(t, 1.0), _knee(t, 1.0), stride_starts=[1e-10, 1.0, 3.0 + 1e-10])
    assert s.source == "given" and s.estimate_s is None and not s.at_edge
    np.testing.assert_array_equal(s.starts, [1e-10, 1.0, 3.0 + 1e-10])
    s = detect_strides(t, _hip(t, 1.0), _knee(t, 1.0), stride_starts=(0.2, 1.0, 2.4))
    assert s.period_s == pytest.approx(1.1) and s.sd_s == pytest.approx(0.3)
    assert s.count == 2 and s.durations == pytest.approx([0.8, 1.4])


# ------------------------------------------------------------------ mean cycle
def test_the_mean_cycle_and_its_spread_by_hand() -> None:
    """Strides of different lengths, each ``a_k sin(2 pi phase)`` with its own amplitude:
    the mean is the mean amplitude's sine, the spread the amplitudes' SD (ddof 1)."""
    starts = np.array([0.0, 0.9, 2.0, 3.0])
    amplitudes = np.array([1.0, 1.5, 2.5])
    t = np.linspace(0.0, 3.0, 30001)
    k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, 2)
    phase = (t - starts[k]) / (starts[k + 1] - starts[k])
    values = (amplitudes[k] * np.sin(2 * math.pi * phase), np.cos(2 * math.pi * phase))
    strides = Strides(starts, 1.0, 0.0, None, False, "given")
    cycle = mean_cycle(t, values, strides, points=50)
    f = np.arange(50) / 50
    assert cycle.strides == 3
    np.testing.assert_array_equal(cycle.fraction, f)
    np.testing.assert_allclose(cycle.mean[0], amplitudes.mean() * np.sin(2 * math.pi * f),
                               atol=2e-3)  # fmt: skip
    np.testing.assert_allclose(cycle.mean[1], np.cos(2 * math.pi * f), atol=2e-3)
    spread = amplitudes.std(ddof=1) * np.abs(np.sin(2 * math.pi * f))
    np.testing.assert_allclose(cycle.sd[0], spread, atol=2e-3)
    np.testing.assert_allclose(cycle.sd[1], 0.0, atol=2e-3)
    single = mean_cycle(t, values, Strides(starts[:2], 0.9, 0.0, None, False, "given"), 50)
    assert single.strides == 1 and np.all(single.sd == 0.0)
    np.testing.assert_allclose(single.mean[0], np.sin(2 * math.pi * f), atol=2e-3)


def test_phase_of_by_hand() -> None:
    strides = Strides(np.array([1.0, 2.0, 4.0]), 1.5, 0.5, None, False, "given")
    t = np.array([0.5, 1.0, 1.5, 2.0, 3.0, 3.999, 4.0, 5.0])
    mask, fraction = phase_of(t, strides)
    np.testing.assert_array_equal(mask, [False, True, True, True, True, True, False, False])
    np.testing.assert_allclose(fraction, [0.0, 0.0, 0.5, 0.0, 0.5, 0.9995, 1.0, 1.0])


@pytest.mark.parametrize("period", [1.1025, 0.8013, 1.3371])
def test_the_parabola_places_the_period_between_grid_samples(period: float) -> None:
    """On the detection grid itself (200 Hz: 5 ms samples) a pure sinusoid's period, half a
    sample off the grid, is placed by the parabola through the peak to 0.2 ms (the nearest
    sample alone would be up to 2.5 ms off)."""
    t = np.arange(0.0, 8.0 * period, 1.0 / DETECTION_RATE_HZ)
    w = 2.0 * math.pi * t / period
    estimate, at_edge = estimate_stride(t, (np.cos(w), np.sin(w)))
    assert estimate is not None and not at_edge
    assert abs(estimate - period) < 2e-4
    nearest = round(period * DETECTION_RATE_HZ) / DETECTION_RATE_HZ
    assert abs(nearest - period) > 1e-3  # the test is about the refinement


def test_edges_are_false_unless_an_estimate_says_so_and_two_events_make_one_stride() -> None:
    """``at_edge`` is False (not merely falsy) for a given stride and for a trial of one
    stride; two hip events are one detected stride between them (not the whole trial)."""
    t = np.arange(0.0, 6.0, 0.005)
    given = detect_strides(t, _hip(t, 1.2), _knee(t, 1.2), stride_s=1.2)
    assert given.at_edge is False and given.source == "detected" and given.estimate_s == 1.2
    short = np.linspace(0.0, 1.2, 241)
    one = detect_strides(short, _hip(short, 1.2), _knee(short, 1.2))
    assert one.at_edge is False and one.source == "one stride"
    two = np.arange(0.0, 2.3, 0.005)  # maxima at 0.3 s and 1.5 s only
    s = detect_strides(two, _hip(two, 1.2, 0.3), _knee(two, 1.2), stride_s=1.2)
    assert s.source == "detected" and s.count == 1
    np.testing.assert_allclose(s.starts, [0.3, 1.5], atol=2e-3)
    assert s.sd_s == 0.0


def test_a_missed_event_on_short_strides_names_that_stride() -> None:
    """The thresholds are multiples of the typical stride (1.6 and 0.6 of 0.5 s here), so a
    missed event on half-second strides is found and named as on second-long ones."""
    period = 0.5
    t = np.arange(0.0, 5.0, 0.005)
    hip = _hip(t, period)
    flat = (t > 1.75) & (t < 2.25)  # the maximum at 2 s held at its trough
    hip[flat] = _hip(np.array([1.75]), period)[0]
    with pytest.raises(GaitDataError) as err:
        detect_strides(t, hip, _knee(t, period), stride_s=period)
    assert str(err.value) == (
        "stride 3 (1.500-2.500 s) lasts 1.000 s, far from the typical 0.500 s: a "
        "missed or extra hip event; give the strides with stride_starts (--stride-starts)"
    )


def test_hip_events_skip_a_bump_closer_than_most_of_a_stride() -> None:
    """A second maximum 0.45 of a stride after each true one (prominent enough to be a peak
    of its own) is not an event: peaks are searched 0.6 of the stride apart."""
    period = 1.2
    t = np.arange(0.0, 6.0, 0.005)
    phase = np.mod(t, period) / period
    hip = _hip(t, period) + 0.4 * np.exp(-(((phase - 0.45) / 0.08) ** 2))
    events = hip_events(t, hip, period)
    np.testing.assert_allclose(events, period * np.arange(1, 5), atol=5e-3)


def test_two_strides_have_a_spread() -> None:
    """Two strides of different amplitude: the spread is their sample standard deviation
    (ddof 1) at each fraction, not zero."""
    t = np.linspace(0.0, 2.0, 401)
    y = np.where(t < 1.0, 1.0, 3.0) * np.sin(2 * math.pi * t)
    strides = Strides(np.array([0.0, 1.0, 2.0]), 1.0, 0.0, None, False, "given")
    cycle = mean_cycle(t, [y], strides, points=50)
    f = cycle.fraction
    first, second = np.sin(2 * math.pi * f), 3.0 * np.sin(2 * math.pi * (1.0 + f))
    np.testing.assert_allclose(cycle.mean[0], 0.5 * (first + second), atol=2e-3)
    np.testing.assert_allclose(cycle.sd[0], np.abs(second - first) / math.sqrt(2.0), atol=2e-3)
    assert cycle.strides == 2


def test_a_constant_channel_far_from_zero_is_left_out() -> None:
    """A constant row of 1000 (a height in millimetres) leaves round-off far above 1e-10 after
    detrending: flat relative to its own size, it is left out, so a sinusoid's
    autocorrelation is the sinusoid's alone."""
    t = np.arange(0.0, 4.0, 0.01)
    x = np.vstack([np.sin(2 * math.pi * t), np.full(t.size, 1000.0)])
    np.testing.assert_allclose(autocorrelation(x), autocorrelation(x[:1]), atol=1e-12)


def test_each_row_is_scaled_to_unit_variance_on_its_own() -> None:
    """Rows of amplitudes 1 and 1000 (radians and millimetres) each count once: at lag 0 the
    average of the rows' unit variances, 1 (the whole array's variance would weight the
    large row), and the same sum as each row's autocorrelation averaged."""
    t = np.arange(0.0, 4.0, 0.01)
    x = np.vstack([np.sin(2 * math.pi * t), 1000.0 * np.cos(2 * math.pi * t / 1.3)])
    acf = autocorrelation(x)
    assert acf[0] == pytest.approx(1.0, rel=1e-12)
    both = 0.5 * (autocorrelation(x[:1]) + autocorrelation(x[1:]))
    np.testing.assert_allclose(acf, both, atol=1e-12)


def test_the_default_search_reaches_two_thirds_of_the_trial() -> None:
    """Without bounds the period is searched up to 2/3 of the trial's span (measured from
    its first sample, whatever its clock reads): a period of 0.6 span is found inside the
    range; one of 0.7 span, on a trial starting at 10 s, lies at the range's end."""
    for t0, fraction, edge in ((0.0, 0.6, False), (10.0, 0.7, True)):
        t = t0 + np.arange(0.0, 4.0, 0.005)
        period = fraction * 4.0
        estimate, at_edge = estimate_stride(t, [_hip(t, period, t0), _knee(t - t0, period)])
        assert bool(at_edge) is edge
        if not edge:
            assert estimate == pytest.approx(period, rel=2e-3)


def test_an_estimate_within_a_sample_of_the_upper_bound_is_at_the_edge() -> None:
    t = np.arange(0.0, 6.0, 0.005)
    angles = [_hip(t, 1.0), _knee(t, 1.0)]
    estimate, at_edge = estimate_stride(t, angles, (0.5, 1.002))
    assert estimate == pytest.approx(1.0, abs=2e-3) and bool(at_edge) is True
    estimate, at_edge = estimate_stride(t, angles, (0.5, 1.3))
    assert bool(at_edge) is False


def test_a_range_beyond_the_record_gives_no_estimate() -> None:
    """Bounds past the record's last lag: ``(None, False)``, not an edge."""
    t = np.arange(0.0, 0.2, 0.005)
    assert estimate_stride(t, [_hip(t, 0.1), _knee(t, 0.1)], (0.215, 0.22)) == (None, False)


def test_flatness_is_judged_row_by_row() -> None:
    """A unit sinusoid beside a row of amplitude 1e12 is not flat: each row's spread is
    compared with its own peak (against the array's, 1e-10 of 1e12 would drop it)."""
    t = np.arange(0.0, 4.0, 0.01)
    x = np.vstack([np.sin(2 * math.pi * t), 1e12 * np.cos(2 * math.pi * t / 1.3)])
    both = 0.5 * (autocorrelation(x[:1]) + autocorrelation(x[1:]))
    np.testing.assert_allclose(autocorrelation(x), both, atol=1e-12)
