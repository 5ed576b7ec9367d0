"""Users' own gait data: multi-stride trials the tests make themselves, both ways of following them,
units and plausibility, the fit report, and the shared measured trial."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import write_csv

import swingleg_pin as sl
from swingleg_pin.cli import main
from swingleg_pin.errors import GaitDataError, GaitFitWarning
from swingleg_pin.experiments.tracking import run_tracking
from swingleg_pin.reference import GaitColumns, read_gait_file
from swingleg_pin.reference.gait import (
    ClinicalGait,
    MeasuredGait,
    gait_reference,
    load_gait,
    normal_gait,
)
from swingleg_pin.reference.spline import smooth_channels
from swingleg_pin.reference.strides import autocorrelation, detect_strides

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
NORMAL = normal_gait()


def cycle_deg(fraction: np.ndarray, running: bool = False) -> np.ndarray:
    """The generating cycle (hip, knee flexion, deg) at cycle fractions: the shipped normal gait,
    or a running-like one (knee flexing twice as far)."""
    y = np.rad2deg(NORMAL.angles.sample(fraction))
    if running:
        y[1] = 1.9 * y[1] + 8.0  # swing knee flexion about 120 deg
    return y


def make_trial(
    period: float = 1.0,
    strides: int = 12,
    variation: float = 0.03,
    noise_deg: float = 0.5,
    drift_deg: float = 1.0,
    start: float = 0.37,
    rate: float = 100.0,
    seed: int = 7,
    running: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t, angles deg (2, m), stride durations)``: strides of random length (time-scaled copies
    of one cycle), white noise and a slow drift (two sine periods over the trial, zero mean),
    starting ``start`` of a cycle into a stride."""
    rng = np.random.default_rng(seed)
    durations = period * (1.0 + variation * rng.standard_normal(strides + 1))
    edges = np.concatenate([[0.0], np.cumsum(durations)])
    t = np.arange(0.0, edges[-1] - (1 - start) * durations[0], 1.0 / rate)
    shifted = t + start * durations[0]  # the trial starts mid-stride
    k = np.searchsorted(edges, shifted, side="right") - 1
    fraction = (shifted - edges[k]) / durations[k]
    y = cycle_deg(fraction, running)
    y += noise_deg * rng.standard_normal(y.shape)
    y += drift_deg * np.sin(4 * np.pi * t / t[-1])
    return t, y, durations


def write_trial(path: Path, t: np.ndarray, y: np.ndarray, **extra: object) -> Path:
    columns = {"time": t, "hip_flexion_r_deg": y[0], "knee_angle_r_deg": -y[1], **extra}
    return write_csv(path, columns)


def aligned_error(fitted: ClinicalGait, running: bool = False) -> np.ndarray:
    """Fitted mean cycle minus the generating cycle (deg, (2, 400)) at the best phase shift."""
    s = np.arange(400) / 400
    fit = np.rad2deg(fitted.angles.sample(s))
    best = min(
        (cycle_deg((s + d) % 1.0, running) for d in np.arange(1000) / 1000),
        key=lambda ref: float(np.sum((fit - ref) ** 2)),
    )
    return fit - best


# ---------------------------------------------------------------- strides
@pytest.mark.parametrize("period", [0.6, 0.8, 1.0, 1.2, 1.4])
def test_multi_stride_trials_give_their_period_and_mean_cycle(tmp_path, period):
    t, y, durations = make_trial(period)
    gait = ClinicalGait.from_trial(read_gait_file(write_trial(tmp_path / "w.csv", t, y)))
    report = gait.fit
    assert report.stride_source == "detected" and report.strides_detected >= 10
    # the strides found lie inside the trial: their mean is the generating strides' mean
    assert gait.stride_s == pytest.approx(durations.mean(), rel=0.01)
    assert report.stride_sd_s == pytest.approx(durations.std(), rel=0.5, abs=0.01)
    err = aligned_error(gait)
    # within the noise: 0.5 deg noise, 1 deg drift of zero mean, averaged over >= 10 strides
    assert np.abs(err).max() < 1.0 and np.sqrt(np.mean(err**2)) < 0.4
    residual = report.angle_residual_deg()
    assert 0.4 < residual["hip_flexion"][1] < 2.0  # the noise and drift left in the samples
    sd = report.as_dict()["between_stride_sd_deg"]
    assert 0.3 < sd["knee_flexion"] < 3.0


def test_a_running_trial_with_fast_strides(tmp_path):
    t, y, durations = make_trial(0.7, strides=14, running=True, rate=200.0)
    assert np.max(y[1]) > 110  # a runner's swing knee
    gait = ClinicalGait.from_trial(read_gait_file(write_trial(tmp_path / "run.csv", t, y)))
    assert gait.stride_s == pytest.approx(durations.mean(), rel=0.01)
    err = aligned_error(gait, running=True)
    assert np.abs(err).max() < 1.5
    # the whole trial is 10 s: the old search (0.8-1.25 x the span) would have made it one stride
    assert t[-1] > 9.0 and gait.fit.strides_detected >= 12


def test_the_autocorrelation_peaks_at_the_period():
    t = np.arange(0, 20, 0.01)
    x = np.vstack([np.sin(2 * np.pi * t / 1.25), np.cos(4 * np.pi * t / 1.25)])
    acf = autocorrelation(x)
    assert acf[0] == pytest.approx(1.0, rel=1e-3)
    assert int(np.argmax(acf[50:200])) + 50 == 125


def test_given_stride_starts_and_a_given_stride_refit(tmp_path):
    t, y, durations = make_trial(1.1, strides=8, variation=0.0, start=0.0, noise_deg=0.0,
                                 drift_deg=0.0)  # fmt: skip
    trial = read_gait_file(write_trial(tmp_path / "w.csv", t, y))
    starts = np.arange(0, 7) * 1.1
    gait = ClinicalGait.from_trial(trial, stride_starts=starts)
    assert gait.fit.stride_source == "given" and gait.fit.strides_detected == 6
    assert gait.stride_s == pytest.approx(1.1)
    # strides from heel strike: the cycle equals the generating one without any shift
    s = np.arange(200) / 200
    assert np.abs(np.rad2deg(gait.angles.sample(s)) - cycle_deg(s)).max() < 0.05
    refit = ClinicalGait.from_trial(trial, stride_s=1.1)  # refits: events searched at 1.1 s
    assert refit.fit.stride_source == "detected" and refit.stride_s == pytest.approx(1.1, rel=1e-3)
    with pytest.raises(GaitDataError, match="outside the trial"):
        ClinicalGait.from_trial(trial, stride_starts=[0.0, 100.0])
    with pytest.raises(GaitDataError, match="must increase"):
        ClinicalGait.from_trial(trial, stride_starts=[1.0, 0.5])


def test_a_one_stride_file_keeps_its_fit(tmp_path):
    period = 1.08
    t = np.arange(0, 1.2, 1 / 60)
    y = cycle_deg((t / period) % 1.0)
    trial = read_gait_file(write_trial(tmp_path / "one.csv", t, y))
    gait = ClinicalGait.from_trial(trial)
    assert gait.fit.stride_source == "one stride" and gait.fit.strides_detected == 1
    assert gait.stride_s == pytest.approx(period, rel=2e-3)
    assert gait.fit.angle_residual_deg()["knee_flexion"][1] < 0.5


def test_the_stride_estimate_at_its_edge_is_a_warning(tmp_path):
    t, y, _ = make_trial(0.3, strides=30, variation=0.0)  # at the shortest stride searched
    path = write_trial(tmp_path / "fast.csv", t, y)
    report = detect_strides(t, np.radians(y[0]), np.radians(y[1]))
    assert report.estimate_s == pytest.approx(0.3, rel=0.02)
    with pytest.warns(GaitFitWarning, match="edge of its search range"):
        run_tracking(gait=str(path), integrator=sl.simulation.IntegratorOptions(), strides=1)


# ------------------------------------------------------------- follow trial
def test_follow_trial_reproduces_the_samples_within_the_smoothing(tmp_path):
    t, y, _ = make_trial(1.0, strides=5, noise_deg=0.0, drift_deg=2.0)
    gait = load_gait(write_trial(tmp_path / "w.csv", t, y), follow="trial")
    assert isinstance(gait, MeasuredGait)
    assert gait.duration == pytest.approx(t[-1] - t[0])
    fitted = np.rad2deg(gait.channels.sample(t - t[0])[:2])
    # H(f) = 1 / (1 + (f / 10 Hz)^4): gait harmonics below 6 Hz change by < 12 %, mostly far less;
    # the natural spline's ends (zero curvature) pull the first and last 50 ms a little further
    inside = (t > t[0] + 0.05) & (t < t[-1] - 0.05)
    assert np.abs(fitted - y)[:, inside].max() < 0.3
    assert np.abs(fitted - y).max() < 1.0
    assert gait.fit.angle_residual_deg()["knee_flexion"][1] < 0.2
    leg = sl.load_leg("fixed")
    ref = gait_reference(leg, gait)
    assert ref.duration == pytest.approx(gait.duration)
    q, v, a = ref.sample(np.array([1.0, 1.0 + 1e-6]))
    assert (q[1] - q[0]) / 1e-6 == pytest.approx(v[0], rel=1e-4, abs=1e-6)  # velocity is dq/dt


def test_the_smoothing_spline_is_the_stated_low_pass():
    t = np.arange(0, 20, 0.01)
    for f in (1.0, 5.0, 10.0, 20.0):
        spline = smooth_channels(t, np.sin(2 * np.pi * f * t)[None, :], cutoff_hz=10.0)
        gain = np.abs(spline.sample(t[500:1500])[0]).max()
        assert gain == pytest.approx(1.0 / (1.0 + (f / 10.0) ** 4), abs=0.03)


def test_a_tracking_run_never_goes_past_the_trial(tmp_path, capsys):
    t, y, _ = make_trial(1.0, strides=3)
    path = write_trial(tmp_path / "w.csv", t, y)
    out = tmp_path / "run"
    assert main(["track", "--gait", str(path), "--follow", "trial", "--no-figures", "--quiet",
                 "--out", str(out)]) == 0  # fmt: skip
    s = json.loads((out / "summary.json").read_text())
    assert s["duration_s"] == pytest.approx(t[-1] - t[0], abs=1e-3)
    assert s["reference"]["follow"] == "trial" and s["strides"] is None
    assert "follow trial" in capsys.readouterr().out
    assert main(["track", "--gait", str(path), "--follow", "trial", "--strides", "2",
                 "--out", str(tmp_path / "x")]) == 2  # fmt: skip
    assert "strides do not apply" in capsys.readouterr().err


# ------------------------------------------------------- units and plausibility
@pytest.mark.parametrize(
    "header, columns, message",
    [
        ("inDegrees=maybe", {}, "line 5: inDegrees='maybe'; OpenSim writes yes or no"),
        ("inDegrees=yes", {"degrees": False}, "--angle-unit rad contradicts the file's inDegrees"),
        ("inDegrees=no", {}, "read in rad gives hip flexion of .* are the angles in degrees"),
    ],
)
def test_opensim_units_are_checked(tmp_path, header, columns, message):
    t, y, _ = make_trial(1.0, strides=3)
    rows = "".join(f"{a}\t{b}\t{-c}\n" for a, b, c in zip(t, y[0], y[1], strict=True))
    text = f"Coordinates\nversion=1\nnRows={t.size}\nnColumns=3\n{header}\nendheader\n"
    path = tmp_path / "ik.mot"
    path.write_text(text + "time\thip_flexion_r\tknee_angle_r\n" + rows)
    with pytest.raises(GaitDataError, match=message):
        read_gait_file(path, GaitColumns(**columns))


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda t, y: (t, y * [[1], [10]]), "knee flexion of .* outside the plausible -30 to 180"),
        (lambda t, y: (t, np.vstack([y[0] + 200, y[1]])), "hip flexion of .* -150 to 150"),
        (lambda t, y: (t, np.vstack([y[0], -y[1]])), "is its sign right"),
        (lambda t, y: (t * 1000, y), "gives a stride of .* s, outside 0.2-5 s; is 'time' in ms"),
        (lambda t, y: (t / 100, y), "outside 0.2-5 s; is 'time' in minutes"),
        (lambda t, y: (t[::8], y[:, ::8]), "samples per stride"),
    ],
)
def test_implausible_files_are_refused_naming_the_column(tmp_path, change, message):
    t, y, _ = make_trial(1.0, strides=6)
    t2, y2 = change(t, y)
    path = write_trial(tmp_path / "w.csv", t2, y2)
    with pytest.raises(GaitDataError, match=message.replace(" ms", " milliseconds")):
        load_gait(path)


def test_eight_rows_of_70_ms_are_not_a_stride(tmp_path):
    t = np.linspace(0, 0.07, 8)
    path = write_trial(tmp_path / "short.csv", t, cycle_deg(t / 1.1))
    with pytest.raises(GaitDataError, match="outside 0.2-5 s"):
        load_gait(path)


def test_other_extensions_need_a_format(tmp_path, capsys):
    t, y, _ = make_trial(1.0, strides=3)
    csv = write_trial(tmp_path / "w.csv", t, y)
    txt = tmp_path / "w.txt"
    txt.write_bytes(csv.read_bytes())
    with pytest.raises(GaitDataError, match="unknown gait file type '.txt'.*--format csv"):
        load_gait(txt)
    assert isinstance(load_gait(txt, file_format="csv"), ClinicalGait)
    argv = ["track", "--gait", str(txt), "--no-figures", "--quiet"]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 2
    assert main([*argv, "--format", "csv", "--out", str(tmp_path / "b")]) == 0


def test_poor_fits_warn_then_refuse(tmp_path, capsys):
    t, y, _ = make_trial(1.0, strides=6, noise_deg=4.0)
    noisy = write_trial(tmp_path / "noisy.csv", t, y)
    with pytest.warns(GaitFitWarning, match="misses the file's .* deg RMS"):
        run_tracking(gait=str(noisy))
    t = np.arange(0, 1.2, 1 / 60)  # one stride of 1.1 s, fitted with a wrong stride of 0.69 s
    awful = write_trial(tmp_path / "one.csv", t, cycle_deg((t / 1.1) % 1.0))
    argv = ["track", "--gait", str(awful), "--stride-s", "0.69", "--no-figures", "--quiet"]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err
    assert "more than 10 deg (wrong stride, columns or units?); --accept-poor-fit" in err
    assert main([*argv, "--accept-poor-fit", "--out", str(tmp_path / "b")]) in (0, 1)


# ---------------------------------------------------------------- summaries
def test_round_off_ranges_are_not_a_percentage(tmp_path):
    t, y, _ = make_trial(1.0, strides=4, noise_deg=0.0)
    path = write_trial(tmp_path / "w.csv", t, y, pelvis_ty=1.02 + 0 * t)  # a constant height
    out = tmp_path / "b"
    argv = ["track", "--case", "B", "--gait", str(path), "--pelvis-up-column", "pelvis_ty"]
    assert main([*argv, "--no-figures", "--quiet", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["coordinates"]["hip_z"]["range"] < 1e-9
    assert s["coordinates"]["hip_z"]["max_error_percent_of_range"] is None
    assert s["coordinates"]["hip"]["max_error_percent_of_range"] is not None


def test_case_b_speed_comes_from_the_pelvis_forward_column(tmp_path):
    t, y, durations = make_trial(1.0, strides=6, noise_deg=0.0)
    forward = 1.42 * t + 0.01 * np.sin(4 * np.pi * t)
    path = write_trial(tmp_path / "w.csv", t, y, pelvis_tx=forward)
    cols = GaitColumns(pelvis_forward="pelvis_tx")
    run = run_tracking(case="B", gait=str(path), gait_columns=cols)
    assert run.summary["speed_m_s"] == pytest.approx(1.42, rel=0.01)
    assert run.summary["speed_source"] == "pelvis forward column"
    given = run_tracking(case="B", gait=str(path), gait_columns=cols, speed=1.0)
    assert given.summary["speed_m_s"] == 1.0 and given.summary["speed_source"] == "--speed"
    default = run_tracking(case="B")
    assert default.summary["speed_m_s"] == 1.3 and default.summary["speed_source"] == "default"


def test_the_summary_reference_section(tmp_path):
    t, y, _ = make_trial(1.0, strides=6)
    run = run_tracking(gait=str(write_trial(tmp_path / "w.csv", t, y)))
    ref = run.summary["reference"]
    for key in ("follow", "stride_s", "strides_detected", "stride_sd_s", "fit_residual_deg",
                "between_stride_sd_deg"):  # fmt: skip
        assert key in ref
    assert set(ref["fit_residual_deg"]["knee_flexion"]) == {"max", "rms"}
    shipped = run_tracking().summary["reference"]
    assert shipped["stride_source"] == "coefficients"
    assert shipped["fit_residual_deg"]["knee_flexion"]["max"] == pytest.approx(0.138)


# ----------------------------------------------------------- measured trial
@pytest.mark.skipif(not DATA.exists(), reason="shared gait data not available")
@pytest.mark.parametrize("follow", ["cycle", "trial"])
def test_the_measured_trial_both_ways(tmp_path, follow):
    cols = GaitColumns(pelvis_forward="pelvis_tx", pelvis_up="pelvis_ty", pelvis_tilt="pelvis_tilt")
    run = run_tracking(case="B", gait=str(DATA / "subject01_walk1.csv"), gait_columns=cols,
                       follow=follow, stop_deg=0.0)  # fmt: skip
    ref = run.summary["reference"]
    assert ref["follow"] == follow
    rms = {k: v["rms"] for k, v in ref["fit_residual_deg"].items()}
    assert max(rms.values()) < 0.5
    # the pelvis barely progresses in this file (its header says so): about 1 cm in 1.2 s
    assert abs(run.summary["speed_m_s"]) < 0.02
    if follow == "trial":
        assert run.summary["duration_s"] == pytest.approx(1.2, abs=1e-3)
    else:
        assert ref["stride_source"] == "one stride" and ref["stride_s"] == pytest.approx(
            1.2418, abs=1e-4
        )
    # the trial hyperextends to +1.06 deg near t = 0.58 s: a straight-knee stop engages
    assert run.summary["stop"]["activations_s"]
    assert math.isfinite(run.summary["coordinates"]["knee"]["max_error"])


def test_cli_stride_starts_and_stride_refit(tmp_path, capsys):
    t, y, _ = make_trial(1.1, strides=8, variation=0.0, start=0.0, noise_deg=0.0, drift_deg=0.0)
    path = write_trial(tmp_path / "w.csv", t, y)
    base = ["track", "--gait", str(path), "--no-figures", "--quiet"]
    out = tmp_path / "given"
    assert main([*base, "--stride-starts", "0,1.1,2.2,3.3", "--out", str(out)]) == 0
    ref = json.loads((out / "summary.json").read_text())["reference"]
    assert ref["stride_source"] == "given" and ref["strides_detected"] == 3
    assert ref["stride_s"] == pytest.approx(1.1)
    assert "3 stride(s) (given) of 1.100 s" in capsys.readouterr().out
    assert main([*base, "--stride-starts", "1,0.5", "--out", str(tmp_path / "x")]) == 2
    assert "argument --stride-starts: at least 2 increasing times" in capsys.readouterr().err


def test_the_pelvis_height_is_taken_about_its_mean(tmp_path):
    """A trial whose pelvis height is 0.9 m + 2 cm cos(2 w) over whole strides (mean 0.9 m,
    known): followed as the trial, its height channel is the 2 cm oscillation alone (the mean
    taken out, 1e-4 m away from the smoothing's first and last 0.1 s);
    as the mean cycle, the pelvis series' mean is 0 and its swing the same."""
    t, y, _ = make_trial(1.0, strides=6, variation=0.0, noise_deg=0.0, drift_deg=0.0, start=0.0)
    w = 2 * np.pi * t / 1.0
    height = 0.9 + 0.02 * np.cos(2 * w)
    keep = t < 6.0  # whole strides: the sample mean of the cosine is 0
    t, y, height = t[keep], y[:, keep], height[keep]
    path = write_trial(tmp_path / "lab.csv", t, y, height=height)
    trial = read_gait_file(path, GaitColumns(pelvis_up="height"))
    followed = MeasuredGait.from_trial(trial)
    assert followed.has_pelvis
    channel = followed.channels.sample(t - t[0])[3]
    inner = (t > 0.1) & (t < t[-1] - 0.1)  # the smoothing spline's ends aside
    np.testing.assert_allclose(channel[inner], height[inner] - 0.9, atol=1e-4)
    assert abs(float(channel.mean())) < 1e-4
    cycle = ClinicalGait.from_trial(trial)
    assert cycle.pelvis is not None
    s = np.arange(200) / 200
    up = cycle.pelvis.sample(s)[1]
    assert abs(float(up.mean())) < 1e-4
    assert up.max() - up.min() == pytest.approx(0.04, rel=1e-2)


@pytest.mark.parametrize("offset", [0.1, 0.4, 0.7])
def test_hip_events_are_placed_between_samples(offset):
    """A 100 Hz trial whose hip flexion peaks ``offset`` of the 200 Hz detection grid's
    spacing after a grid point, every 1.07 s: each event the parabola places is the known
    peak time within 1e-5 s (a grid point would be up to 2.5 ms off)."""
    from swingleg_pin.reference.strides import DETECTION_RATE_HZ, hip_events

    period, dt = 1.07, 1.0 / DETECTION_RATE_HZ
    t = np.arange(0.0, 10.0, 0.01)
    t0 = 0.3 + offset * dt
    events = hip_events(t, 0.4 * np.cos(2 * np.pi * (t - t0) / period), period)
    known = t0 + period * np.arange(events.size)
    assert events.size == 9
    np.testing.assert_allclose(events, known, atol=1e-5)
