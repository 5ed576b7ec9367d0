"""Gait references: Fourier series, file readers, clinical -> joint mapping."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import write_csv

import swingleg_pin as sl
from swingleg_pin.conventions import clinical_to_absolute
from swingleg_pin.errors import GaitDataError
from swingleg_pin.reference import (
    ClinicalGait,
    FourierSeries,
    GaitColumns,
    estimate_period,
    fit_fourier,
    gait_reference,
    load_gait,
    normal_gait,
    read_gait_file,
)
from swingleg_pin.reference.fourier import POLYNOMIAL_HARMONICS, harmonic_polynomials

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"


def random_series(rng, n=3, harmonics=5, period=1.3) -> FourierSeries:
    return FourierSeries(
        period,
        rng.normal(size=n),
        rng.normal(size=(n, harmonics)) / np.arange(1, harmonics + 1),
        rng.normal(size=(n, harmonics)) / np.arange(1, harmonics + 1),
    )


def test_series_derivatives_match_finite_differences(rng):
    s = random_series(rng)
    h = 1e-6
    for t in rng.uniform(-3, 3, 20):
        y, yd, ydd = s.evaluate(t)
        yp, ydp, _ = s.evaluate(t + h)
        ym, ydm, _ = s.evaluate(t - h)
        np.testing.assert_allclose(yd, (yp - ym) / (2 * h), atol=1e-7)
        np.testing.assert_allclose(ydd, (ydp - ydm) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(y, s.sample([t])[:, 0], atol=1e-14)


def test_series_is_periodic_and_matches_its_formula(rng):
    s = random_series(rng, n=1, harmonics=3, period=0.7)
    t = 0.123
    k = np.arange(1, 4)
    w = 2 * math.pi / 0.7
    by_hand = s.mean[0] + s.cos[0] @ np.cos(k * w * t) + s.sin[0] @ np.sin(k * w * t)
    assert s.evaluate(t)[0][0] == pytest.approx(by_hand, abs=1e-14)
    np.testing.assert_allclose(s.evaluate(t + 0.7 * 5)[0], s.evaluate(t)[0], atol=1e-12)


@pytest.mark.parametrize("harmonics", [0, 1, 2, 7, 10, 12, 13, 20])
def test_many_times_at_once_equal_the_direct_sum(rng, harmonics):
    # sample_all evaluates up to POLYNOMIAL_HARMONICS as polynomials in cos(w t)
    # (Chebyshev); longer series directly: both equal the formula, derivatives too
    s = FourierSeries(
        1.3,
        rng.normal(size=2),
        rng.normal(size=(2, harmonics)),
        rng.normal(size=(2, harmonics)),
    )
    assert (s._poly is not None) == (harmonics <= POLYNOMIAL_HARMONICS)
    t = np.concatenate((rng.uniform(-3, 12, 400), [0.0, 1.3, 2.6]))
    k = np.arange(1, harmonics + 1)
    phase = np.multiply.outer(k * (2 * math.pi / 1.3), t)
    c, sn = np.cos(phase), np.sin(phase)
    w = k * 2 * math.pi / 1.3
    by_hand = (
        s.mean[:, None] + s.cos @ c + s.sin @ sn,
        (s.sin * w) @ c - (s.cos * w) @ sn,
        -(s.cos * w**2) @ c - (s.sin * w**2) @ sn,
    )
    for got, want, order in zip(s.sample_all(t), by_hand, range(3), strict=True):
        scale = (np.abs(s.cos).sum() + np.abs(s.sin).sum() + 1.0) * max([1.0, *w]) ** order
        assert np.abs(got - want).max() <= 1e-13 * scale


def test_chebyshev_tables_are_the_multiple_angle_formulas():
    T, U = harmonic_polynomials(6)
    a = np.linspace(-4, 4, 101)
    x = np.cos(a)
    for k in range(1, 7):
        np.testing.assert_allclose(
            np.polynomial.polynomial.polyval(x, T[k - 1]), np.cos(k * a), atol=1e-13
        )
        np.testing.assert_allclose(
            np.sin(a) * np.polynomial.polynomial.polyval(x, U[k - 1]), np.sin(k * a), atol=1e-13
        )
    assert T[2].tolist() == [0, -3, 0, 4, 0, 0, 0]  # cos 3a = 4 cos^3 a - 3 cos a
    assert U[2].tolist() == [-1, 0, 4, 0, 0, 0, 0]  # sin 3a = sin a (4 cos^2 a - 1)
    assert not T.flags.writeable


def test_shift_stretch_and_linear_map(rng):
    s = random_series(rng)
    t = np.linspace(0, 2, 9)
    np.testing.assert_allclose(s.shifted(0.31).sample(t), s.sample(t + 0.31), atol=1e-12)
    np.testing.assert_allclose(s.with_period(2.6).sample(2 * t), s.sample(t), atol=1e-12)
    A = rng.normal(size=(2, 3))
    b = rng.normal(size=2)
    np.testing.assert_allclose(s.linear_map(A, b).sample(t, 1), A @ s.sample(t, 1), atol=1e-12)
    np.testing.assert_allclose(
        s.linear_map(A, b).sample(t), A @ s.sample(t) + b[:, None], atol=1e-12
    )


def test_fit_recovers_a_series_and_its_period(rng):
    s = random_series(rng, n=2, harmonics=4, period=1.17)
    t = np.linspace(0, 1.3, 80)
    fit = fit_fourier(t, s.sample(t), 1.17, 4)
    np.testing.assert_allclose(fit.cos, s.cos, atol=1e-10)
    np.testing.assert_allclose(fit.sin, s.sin, atol=1e-10)
    assert estimate_period(t, s.sample(t), (0.9, 1.5), harmonics=4) == pytest.approx(1.17, abs=2e-4)


def test_fit_refuses_too_few_samples():
    with pytest.raises(GaitDataError, match="cannot determine 5 harmonics"):
        fit_fourier(np.arange(6.0), np.zeros(6), 6.0, 5)


def test_shipped_coefficients_state_their_fit_error():
    doc = json.loads((ROOT / "swingleg_pin/reference/normal_gait.json").read_text())
    for name in ("hip_flexion", "knee_flexion"):
        assert doc["fit_error_deg"][name]["max"] < 0.2
        assert doc["fit_error_deg"][name]["rms"] < 0.05
    assert 1.0 < doc["trial_stride_s"] < 1.4


@pytest.mark.skipif(not DATA.exists(), reason="shared gait data not available")
def test_normal_gait_reproduces_the_data_file():
    trial = read_gait_file(DATA / "normal_gait_cycle.csv")
    gait = normal_gait()
    fitted = gait.angles.sample(trial.time)
    err = np.rad2deg(fitted - np.vstack([trial.hip_flexion, trial.knee_flexion]))
    assert np.abs(err).max() < 0.15
    # the file's own numbers, read by hand: 40 % of the cycle
    row = trial.time.tolist().index(0.40)
    assert np.rad2deg(trial.hip_flexion[row]) == pytest.approx(-10.06)
    assert np.rad2deg(trial.knee_flexion[row]) == pytest.approx(2.37)  # knee_angle -2.37


@pytest.mark.skipif(not DATA.exists(), reason="shared gait data not available")
def test_fit_script_is_up_to_date():
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts/fit_gait.py"), "--check", "--data-dir", str(DATA)],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stdout + out.stderr


def test_fit_check_tolerates_round_off_only():
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import fit_gait
    finally:
        sys.path.pop(0)
    doc = json.loads((ROOT / "swingleg_pin/reference/normal_gait.json").read_text())
    same = json.loads(json.dumps(doc))
    same["angles_deg"]["sin"][0][0] *= 1 + 1e-13  # another CPU's last bits
    assert fit_gait._difference(doc, same) is None
    changed = json.loads(json.dumps(doc))
    changed["angles_deg"]["sin"][0][0] += 1e-6  # a real change of the fit
    assert "angles_deg.sin[0][0]" in fit_gait._difference(doc, changed)
    changed = json.loads(json.dumps(doc))
    changed["name"] = "other"
    assert fit_gait._difference(doc, changed) is not None


def test_fixed_leg_reference_follows_the_clinical_mapping():
    leg = sl.load_leg("fixed")
    gait = normal_gait()
    ref = gait_reference(leg, gait, stride_s=1.25)
    t = np.linspace(0, 2.5, 37)
    q, v, a = ref.sample(t)
    hip, knee = gait.angles.sample(t / 1.25)
    th1, th2 = clinical_to_absolute(hip, knee)
    theta = np.array([leg.to_absolute(qi) for qi in q])
    np.testing.assert_allclose(theta[:, 0], th1, atol=1e-12)
    np.testing.assert_allclose(theta[:, 1], th2, atol=1e-12)
    # velocity and acceleration are the derivatives of position
    h = 1e-6
    qp, qm = ref.sample(t + h)[0], ref.sample(t - h)[0]
    np.testing.assert_allclose(v, (qp - qm) / (2 * h), atol=1e-6)
    vp, vm = ref.sample(t + h)[1], ref.sample(t - h)[1]
    np.testing.assert_allclose(a, (vp - vm) / (2 * h), atol=1e-4)
    for i, ti in enumerate(t[:5]):
        np.testing.assert_allclose(ref.evaluate(ti)[0], q[i], atol=1e-13)


def test_human_leg_gets_the_same_absolute_angles():
    fixed = sl.load_leg("fixed")
    human = sl.load_leg("human")
    t = np.linspace(0, 1.1, 23)
    qf = gait_reference(fixed).sample(t)[0]
    qh = gait_reference(human).sample(t)[0]
    for a, b in zip(qf, qh, strict=True):
        np.testing.assert_allclose(fixed.to_absolute(a), human.to_absolute(b), atol=1e-12)
    # human knee coordinate is positive in flexion: opposite sign to ours
    assert np.all(np.sign(qh[:, 1]) == -np.sign(qf[:, 1]))


def test_movable_leg_hip_origin_progresses_and_oscillates():
    leg = sl.load_leg("movable")
    ref = gait_reference(leg, speed=1.4, strides=2)
    t = np.linspace(0, 2.2, 441)
    q, v, _ = ref.sample(t)
    ix, iz = leg.joints.hip_x, leg.joints.hip_z
    assert (q[-1, ix] - q[0, ix]) / 2.2 == pytest.approx(1.4, abs=1e-12)  # whole strides
    osc = q[:, ix] - 1.4 * t
    assert 0.005 < np.ptp(osc) < 0.05  # centimetre-scale sway, as measured
    assert 0.02 < np.ptp(q[:, iz]) < 0.06  # vertical excursion of walking, 2-6 cm
    assert abs(np.mean(q[:, iz])) < 1e-3
    # vertical motion has two bumps per stride: dominant second harmonic
    z = gait_reference(leg).series
    amp = np.hypot(z.cos[iz], z.sin[iz])
    assert int(np.argmax(amp)) == 1


def test_reference_refuses_a_leg_without_knee():
    with pytest.raises(GaitDataError, match="no knee"):
        gait_reference(sl.load_leg("inverted"))


# ------------------------------------------------------------------- files
MOT = """Coordinates
version=1
nRows=10
nColumns=3
inDegrees=yes
endheader
time\thip_flexion_r\tknee_angle_r
"""


def write_mot(path: Path, rows: list[tuple[float, float, float]], header: str = MOT) -> Path:
    path.write_text(header + "".join(f"{a}\t{b}\t{c}\n" for a, b, c in rows))
    return path


def sample_rows(n=12, t0=0.0):
    return [(t0 + 0.1 * i, 20.0 * math.sin(i / 2), -30.0 + 10 * math.cos(i / 3)) for i in range(n)]


def test_read_opensim_mot(tmp_path):
    f = write_mot(tmp_path / "walk.mot", sample_rows())
    trial = read_gait_file(f)
    assert trial.time.shape == (12,)
    assert trial.hip_flexion[1] == pytest.approx(math.radians(20 * math.sin(0.5)))
    # OpenSim knee_angle is negative in flexion: flexion = -angle
    assert trial.knee_flexion[0] == pytest.approx(math.radians(20.0))


def test_read_mot_in_radians_and_custom_signs(tmp_path):
    rows = [(t, hip / 100, knee / 100) for t, hip, knee in sample_rows()]  # plausible radians
    f = write_mot(tmp_path / "r.mot", rows, MOT.replace("inDegrees=yes", "inDegrees=no"))
    trial = read_gait_file(f, GaitColumns(knee_sign=1.0, hip_sign=-1.0))
    assert trial.hip_flexion[1] == pytest.approx(-20 * math.sin(0.5) / 100)
    assert trial.knee_flexion[0] == pytest.approx(-20.0 / 100)


def test_read_csv_named_columns(tmp_path):
    f = tmp_path / "lab.csv"
    lines = ["# my lab", "t_s,thigh,knee_flex"]
    lines += [f"{0.05 * i},{i},{2 * i}" for i in range(10)]
    f.write_text("\n".join(lines) + "\n")
    cols = GaitColumns(hip_flexion="thigh", knee="knee_flex", time="t", knee_sign=1.0, degrees=True)
    trial = read_gait_file(f, cols)
    assert trial.knee_flexion[3] == pytest.approx(math.radians(6))
    assert not trial.cycle_time


def test_csv_without_units_needs_them(tmp_path):
    f = tmp_path / "x.csv"
    f.write_text("time,hip_flexion_r,knee_angle_r\n" + "".join(f"{i},{i},{i}\n" for i in range(9)))
    with pytest.raises(GaitDataError, match="degrees or radians"):
        read_gait_file(f)


def test_missing_column_lists_the_columns_found(tmp_path):
    f = write_mot(tmp_path / "a.mot", sample_rows())
    with pytest.raises(GaitDataError, match=r"no column 'hip_flexion_l'.*columns found: time, hip"):
        read_gait_file(f, GaitColumns(hip_flexion="hip_flexion_l"))


def test_non_monotonic_time_is_named(tmp_path):
    rows = sample_rows()
    rows[5] = (rows[4][0], *rows[5][1:])
    f = write_mot(tmp_path / "b.mot", rows)
    with pytest.raises(GaitDataError, match="not strictly increasing.*rows 5 and 6"):
        read_gait_file(f)


def test_nan_is_named(tmp_path):
    rows = sample_rows()
    rows[3] = (rows[3][0], float("nan"), rows[3][2])
    f = write_mot(tmp_path / "c.mot", rows)
    with pytest.raises(GaitDataError, match="'hip_flexion_r' has a non-finite value.*row 4"):
        read_gait_file(f)


def test_too_few_samples(tmp_path):
    f = write_mot(tmp_path / "d.mot", sample_rows(n=5))
    with pytest.raises(GaitDataError, match="5 samples, too few"):
        read_gait_file(f)


def test_bad_cells_and_missing_files(tmp_path):
    f = tmp_path / "e.mot"
    f.write_text(MOT + "0\t1\tabc\n")
    with pytest.raises(GaitDataError, match="not a number: 'abc'"):
        read_gait_file(f)
    with pytest.raises(GaitDataError, match="not found"):
        read_gait_file(tmp_path / "none.mot")
    with pytest.raises(GaitDataError, match="not found"):
        load_gait(tmp_path / "none.csv")
    g = tmp_path / "f.mot"
    g.write_text("time\thip\n0\t1\n")
    with pytest.raises(GaitDataError, match="endheader"):
        read_gait_file(g)


def test_trial_in_seconds_gets_its_period_estimated(tmp_path):
    period = 1.08
    t = np.arange(0, 1.2, 1 / 60)
    hip = 20 * np.sin(2 * np.pi * t / period) + 5
    knee = -30 - 25 * np.cos(2 * np.pi * t / period + 0.4) + 3 * np.sin(4 * np.pi * t / period)
    f = tmp_path / "g.csv"
    f.write_text(
        "time_s,hip_flexion_r_deg,knee_angle_r_deg\n"
        + "".join(f"{a},{b},{c}\n" for a, b, c in zip(t, hip, knee, strict=True))
    )
    gait = ClinicalGait.from_trial(read_gait_file(f))
    assert gait.stride_s == pytest.approx(period, abs=1e-3)
    s = t / period
    np.testing.assert_allclose(np.rad2deg(gait.angles.sample(s)[0]), hip, atol=1e-2)


def _cycle(n: int = 40) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Cycle percent and a synthetic stride's hip and knee (degrees, OpenSim signs)."""
    s = np.arange(n) / n * 100.0
    w = 2 * np.pi * s / 100.0
    return w, {
        "cycle_percent": s,
        "hip_flexion_r_deg": 10.0 + 20.0 * np.cos(w),
        "knee_angle_r_deg": -(30.0 - 28.0 * np.cos(w)),  # OpenSim: negative = flexion
    }


def _tilt_csv(path: Path) -> Path:
    """One synthetic stride with a pelvis tilt column (posterior, as the measured trial's)."""
    w, columns = _cycle()
    return write_csv(path, {**columns, "pelvis_tilt_deg": 4.0 + 1.5 * np.sin(2 * w)})


def test_pelvis_tilt_is_read_only_when_named(tmp_path):
    f = _tilt_csv(tmp_path / "tilt.csv")
    assert read_gait_file(f).pelvis_tilt is None
    trial = read_gait_file(f, GaitColumns(pelvis_tilt="pelvis_tilt"))
    assert np.rad2deg(trial.pelvis_tilt[0]) == pytest.approx(4.0)
    flipped = read_gait_file(f, GaitColumns(pelvis_tilt="pelvis_tilt", pelvis_tilt_sign=-1.0))
    np.testing.assert_allclose(flipped.pelvis_tilt, -trial.pelvis_tilt)
    with pytest.raises(GaitDataError, match="no column 'tilt' for the pelvis tilt"):
        read_gait_file(f, GaitColumns(pelvis_tilt="tilt"))


def test_pelvis_tilt_rotates_the_whole_leg_forward(tmp_path):
    """theta1 = hip + tilt, theta2 = theta1 - knee: the knee angle stays, the leg turns."""
    f = _tilt_csv(tmp_path / "tilt.csv")
    upright = load_gait(f)
    tilted = load_gait(f, GaitColumns(pelvis_tilt="pelvis_tilt"))
    leg = sl.load_leg("fixed")
    t = np.linspace(0.0, 1.1, 23)
    q0 = gait_reference(leg, upright).sample(t)[0]
    q1 = gait_reference(leg, tilted).sample(t)[0]
    tilt = np.deg2rad(4.0 + 1.5 * np.sin(2 * 2 * np.pi * t / 1.1))
    hip, knee = tilted.angles.sample(t / 1.1)
    th1, th2 = clinical_to_absolute(hip, knee, tilt)
    theta = np.array([leg.to_absolute(qi) for qi in q1])
    np.testing.assert_allclose(theta[:, 0], th1, atol=1e-6)
    np.testing.assert_allclose(theta[:, 1], th2, atol=1e-6)
    np.testing.assert_allclose(q1[:, 1], q0[:, 1], atol=1e-12)  # the relative knee joint
    # physically: a posterior tilt of the pelvis carries the knee forward (+x)
    data = leg.model.createData()
    knee_id = leg.model.getJointId(leg.joints.names[leg.joints.knee])
    import pinocchio as pin

    for a, b in zip(q0, q1, strict=True):
        pin.forwardKinematics(leg.model, data, a)
        x_upright = data.oMi[knee_id].translation[0]
        pin.forwardKinematics(leg.model, data, b)
        assert data.oMi[knee_id].translation[0] > x_upright


@pytest.mark.skipif(not DATA.exists(), reason="shared gait data not available")
def test_measured_trial_pelvis_tilt():
    """subject01's pelvis is tilted 3.7-6.7 deg posteriorly (file header: positive = posterior)."""
    cols = GaitColumns(pelvis_tilt="pelvis_tilt")
    trial = read_gait_file(DATA / "subject01_walk1.csv", cols)
    assert np.rad2deg(trial.pelvis_tilt[0]) == pytest.approx(5.18629404)
    assert 3.0 < np.rad2deg(trial.pelvis_tilt.mean()) < 6.0
    gait = load_gait(DATA / "subject01_walk1.csv", cols)
    s = trial.time[:-1] - trial.time[0]
    fit = gait.pelvis_tilt.sample(s / gait.stride_s)[0]
    assert np.abs(np.rad2deg(fit - trial.pelvis_tilt[:-1])).max() < 0.5


def _ankle_csv(path: Path) -> Path:
    """One synthetic stride with an ankle column (OpenSim: positive = dorsiflexion)."""
    w, columns = _cycle()
    return write_csv(path, {**columns, "ankle_angle_r_deg": 5.0 + 10.0 * np.sin(w)})


def test_ankle_follows_the_gait_on_a_leg_with_an_ankle(tmp_path):
    """theta3 = theta2 + dorsiflexion; without an ankle column the ankle is held at 0."""
    f = _ankle_csv(tmp_path / "ankle.csv")
    cols = GaitColumns(ankle="ankle_angle_r")
    trial = read_gait_file(f, cols)
    assert np.rad2deg(trial.ankle_dorsiflexion[0]) == pytest.approx(5.0)
    gait = load_gait(f, cols)
    leg = sl.load_leg("human", ankle_joint=True)
    t = np.linspace(0.0, 1.1, 23)
    q = gait_reference(leg, gait).sample(t)[0]
    theta = np.array([leg.to_absolute(qi) for qi in q])
    dorsi = np.deg2rad(5.0 + 10.0 * np.sin(2 * np.pi * t / 1.1))
    np.testing.assert_allclose(theta[:, 2] - theta[:, 1], dorsi, atol=1e-6)
    held = gait_reference(leg, load_gait(f)).sample(t)[0]
    np.testing.assert_allclose(held[:, 2], 0.0, atol=1e-15)
    np.testing.assert_allclose(held[:, :2], q[:, :2], atol=1e-12)
    # a leg without an ankle ignores the column
    fixed = sl.load_leg("fixed")
    np.testing.assert_allclose(
        gait_reference(fixed, gait).sample(t)[0], gait_reference(fixed, load_gait(f)).sample(t)[0]
    )


def test_dorsiflexion_lifts_the_toes():
    """Physical sign: at the standing pose a positive ankle coordinate raises the foot's
    centre of mass (forward of the ankle), so positive = dorsiflexion, as the mapping assumes."""
    import pinocchio as pin

    leg = sl.load_leg("human", ankle_joint=True)
    model, data = leg.model, leg.model.createData()
    ankle = model.getJointId(leg.joints.names[leg.joints.ankle])
    heights = []
    for qa in (0.0, 0.2):
        pin.forwardKinematics(model, data, np.array([0.0, 0.0, qa]))
        com = data.oMi[ankle].act(model.inertias[ankle].lever)
        assert com[0] > data.oMi[ankle].translation[0]  # the foot's mass is ahead of the ankle
        heights.append(com[2])
    assert heights[1] > heights[0]


def test_ankle_column_errors(tmp_path):
    f = _ankle_csv(tmp_path / "ankle.csv")
    with pytest.raises(GaitDataError, match="no column 'ankle' for the ankle angle"):
        read_gait_file(f, GaitColumns(ankle="ankle"))
    with pytest.raises(sl.InvalidParameterError, match="human leg's ankle"):
        from swingleg_pin.experiments.tracking import TrackingSetup

        TrackingSetup(case="A", leg="fixed", ankle=True)


def test_the_fit_residual_of_a_known_offset_is_max_then_rms(tmp_path):
    """A cycle of 100 samples whose hip carries a 15th harmonic of 2 deg: the 10-harmonic fit
    cannot take it (orthogonal on the samples), so the hip's residual is that harmonic
    exactly, ``(max, rms) = (2, 2 / sqrt 2)`` deg, in that order; the knee's, none."""
    n, a = 100, 2.0
    s = np.arange(n) / n * 100.0
    w = 2 * np.pi * s / 100.0
    hip = 10.0 + 20.0 * np.cos(w) + a * np.cos(15 * w)
    columns = {"cycle_percent": s, "hip_flexion_r_deg": hip,
               "knee_angle_r_deg": -(30.0 - 28.0 * np.cos(w))}  # fmt: skip
    gait = ClinicalGait.from_trial(read_gait_file(write_csv(tmp_path / "h15.csv", columns)))
    assert gait.fit is not None
    hip_max, hip_rms = gait.fit.angle_residual_deg()["hip_flexion"]
    assert hip_max == pytest.approx(a, rel=1e-9)
    assert hip_rms == pytest.approx(a / math.sqrt(2.0), rel=1e-9)
    knee_max, knee_rms = gait.fit.angle_residual_deg()["knee_flexion"]
    assert knee_max < 1e-9 and knee_rms < 1e-9
    doc = gait.fit.as_dict()["fit_residual_deg"]["hip_flexion"]
    assert doc == {"max": pytest.approx(a, rel=1e-9),
                   "rms": pytest.approx(a / math.sqrt(2), rel=1e-9)}
