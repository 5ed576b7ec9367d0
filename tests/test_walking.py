"""Passive walkers (swingleg_pin.walking) against hand-derived equations, Garcia et al.'s
reduced model, conservation laws, finite differences and Drake's CompassGait."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, fsolve

from swingleg_pin.cli import main
from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.walking.cycles import find_cycles, k_fold_map
from swingleg_pin.walking.models import WalkerParameters
from swingleg_pin.walking.step import (
    build_models,
    energy,
    full_state,
    impact,
    step_map,
    take_step,
    to_floating,
)

COMPASS = WalkerParameters(kind="compass")
SIMPLEST = WalkerParameters(kind="simplest", hip_mass=1.0, mass_ratio=1e-6)
GOSWAMI_SLOPE = math.radians(3.0)


@pytest.fixture(scope="module")
def compass_cycle():
    models = build_models(COMPASS, GOSWAMI_SLOPE)
    return models, find_cycles(models)


def _compass_closed_form(p: WalkerParameters, slope: float, q, v):
    """M, C v, G of the compass in (theta1, theta2), from the Lagrangian in the absolute
    angles (theta1, psi = theta1 + theta2) written out by hand (docs/walking.md)."""
    m, mh, a, b, g = p.leg_mass, p.hip_mass, p.a, p.b, p.gravity
    l = p.leg_length  # noqa: E741 - the papers' name
    t1, t2 = q
    psi = t1 + t2
    w1, wpsi = v[0], v[0] + v[1]
    c = math.cos(t1 - psi)
    s = math.sin(t1 - psi)
    m_abs = np.array([[m * a * a + (mh + m) * l * l, -m * l * b * c], [-m * l * b * c, m * b * b]])
    # Coriolis: d/dt(dT/dqdot) - dT/dq for T = 1/2 qdot' M(q) qdot with M12 = -k cos(t1 - psi),
    # k = m l b: for theta1, k s (w1 - wpsi) wpsi - k s w1 wpsi = -k s wpsi^2; for psi,
    # k s (w1 - wpsi) w1 + k s w1 wpsi = k s w1^2 (s = sin(t1 - psi))
    cv_abs = np.array([-m * l * b * s * wpsi**2, m * l * b * s * w1**2])
    # gravity g (sin slope, 0, -cos slope): V = sum m_i g (cos(slope) z_i - sin(slope) x_i)
    gx, gz = math.sin(slope), math.cos(slope)
    # x, z of the masses: stance mass a (sin t1, cos t1), hip l (sin t1, cos t1),
    # swing mass hip - b (sin psi, cos psi)
    dv_dt1 = g * (m * a + mh * l + m * l) * (-gz * math.sin(t1) - gx * math.cos(t1))
    dv_dpsi = g * m * b * (gz * math.sin(psi) + gx * math.cos(psi))
    g_abs = np.array([dv_dt1, dv_dpsi])
    S = np.array([[1.0, 0.0], [1.0, 1.0]])  # (theta1, psi) = S (theta1, theta2)
    return S.T @ m_abs @ S, S.T @ cv_abs, S.T @ g_abs


def test_compass_dynamics_equal_the_hand_derived_equations() -> None:
    models = build_models(COMPASS, GOSWAMI_SLOPE)
    rng = np.random.default_rng(3)
    for _ in range(10):
        q, v = rng.uniform(-0.6, 0.6, 2), rng.uniform(-2, 2, 2)
        M, Cv, G = _compass_closed_form(COMPASS, GOSWAMI_SLOPE, q, v)
        data = models.leg.data
        Mp = pin.crba(models.stance, data, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        np.testing.assert_allclose(Mp, M, atol=1e-9)
        Gp = pin.computeGeneralizedGravity(models.stance, data, q)
        np.testing.assert_allclose(Gp, G, atol=1e-9)
        nle = pin.nonLinearEffects(models.stance, data, q, v)
        np.testing.assert_allclose(nle - Gp, Cv, atol=1e-9)


def _angular_momentum_y(points, about):
    """y component of sum m (r - P) x v over planar point masses (x, z)."""
    total = 0.0
    for m, r, v in points:
        dx, dz = r[0] - about[0], r[1] - about[1]
        total += m * (dz * v[0] - dx * v[1])
    return total


def _compass_points(p: WalkerParameters, qf, vf):
    """Point masses (m, (x, z), (vx, vz)) of the floating model's state."""
    xh, zh, a1, a2 = qf
    vxh, vzh, w1, w2 = vf
    pts = [(p.hip_mass, (xh, zh), (vxh, vzh))]
    for alpha, w in ((a1, w1), (a2, w2)):
        r = (xh - p.b * math.sin(alpha), zh - p.b * math.cos(alpha))
        vel = (vxh - p.b * math.cos(alpha) * w, vzh + p.b * math.sin(alpha) * w)
        pts.append((p.leg_mass, r, vel))
    return pts


def test_heel_strike_conserves_angular_momentum(compass_cycle) -> None:
    """Plastic impact at the new foot: the whole walker's angular momentum about the new
    contact point and the trailing leg's about the hip are conserved (hand formula)."""
    models, cycles = compass_cycle
    x_minus = take_step(models, full_state(cycles[0].z)).x_minus
    hit = impact(models, x_minus)
    q, v = to_floating(models, x_minus)
    # after the impact, in the old labels: leg 2 is the new stance, leg 1 the trailing
    t1p, t2p, w1p, w2p = hit.x_plus
    a2, a1 = t1p, t1p + t2p
    w2, w1 = w1p, w1p + w2p
    length = COMPASS.leg_length
    foot = (q[0] - length * math.sin(q[3]), q[1] - length * math.cos(q[3]))
    assert abs(foot[1]) < 1e-9  # the new foot is on the slope
    hip_v = (-length * math.cos(a2) * w2 * -1, length * math.sin(a2) * w2 * -1)
    qf_after = np.array([q[0], q[1], a1, a2])
    vf_after = np.array([hip_v[0], hip_v[1], w1, w2])
    before = _compass_points(COMPASS, q, v)
    after = _compass_points(COMPASS, qf_after, vf_after)
    # the new stance foot is at rest after the impact (no slip, no bounce)
    vfoot = (hip_v[0] - length * math.cos(a2) * w2, hip_v[1] + length * math.sin(a2) * w2)
    assert np.allclose(vfoot, 0.0, atol=1e-9)
    np.testing.assert_allclose(
        _angular_momentum_y(after, foot), _angular_momentum_y(before, foot), rtol=1e-9
    )
    hip = (q[0], q[1])
    np.testing.assert_allclose(
        _angular_momentum_y(after[1:2], hip), _angular_momentum_y(before[1:2], hip), rtol=1e-9
    )
    # the impulse removes kinetic energy; the trailing foot lifts off
    assert hit.kinetic_energy_lost > 0 and hit.trailing_normal_velocity > 0


def _garcia_fixed_point(slope: float) -> tuple[np.ndarray, float]:
    """Garcia et al. (1998)'s reduced equations (beta -> 0, g = l = 1), integrated here:
    theta'' = sin(theta - slope),
    phi'' = sin(phi)(theta'^2 - cos(theta - slope)) + sin(theta - slope);
    heel strike at phi = 2 theta (theta < 0); theta+ = -theta, theta'+ = cos(2 theta) theta',
    phi'+ = cos(2 theta)(1 - cos(2 theta)) theta'."""

    def rhs(t, y):
        th, thd, ph, phd = y
        return [thd, math.sin(th - slope), phd,
                math.sin(ph) * (thd**2 - math.cos(th - slope)) + math.sin(th - slope)]  # fmt: skip

    def step(z):
        th, thd = z
        ph, phd = 2 * th, (1 - math.cos(2 * th)) * thd
        sol = solve_ivp(rhs, (0, 6), [th, thd, ph, phd], rtol=1e-12, atol=1e-13,
                        dense_output=True)  # fmt: skip
        # the heel strike: phi - 2 theta = 0 once the stance leg is well past the normal
        t = np.linspace(0, 6, 6001)
        y = sol.sol(t)
        g = y[2] - 2 * y[0]
        k = next(i for i in range(1, t.size) if y[0, i] < -0.05 and g[i - 1] * g[i] <= 0)
        te = brentq(lambda tt: sol.sol(tt)[2] - 2 * sol.sol(tt)[0], t[k - 1], t[k], xtol=1e-14)
        thm, thdm = sol.sol(te)[:2]
        return np.array([-thm, math.cos(2 * thm) * thdm]), float(te)

    z = fsolve(lambda z: step(z)[0] - z, [0.2003, -0.1998], xtol=1e-13)
    return z, step(z)[1]


def test_simplest_walker_matches_garcias_reduced_model() -> None:
    slope = 0.009
    (theta, theta_dot), period = _garcia_fixed_point(slope)
    # the paper's stable gait at 0.009 rad, to its first four digits
    assert theta == pytest.approx(0.2003, abs=1e-4)
    assert theta_dot == pytest.approx(-0.1998, abs=1e-4)
    cycles = find_cycles(build_models(SIMPLEST, slope))
    stable = cycles[0]
    assert stable.stable
    w = math.sqrt(SIMPLEST.gravity / SIMPLEST.leg_length)
    # ours in Garcia's variables and units: theta_G = -theta1, theta_G' = -theta1' / sqrt(g/l)
    assert -stable.z[0] == pytest.approx(theta, abs=1e-6)
    assert -stable.z[1] / w == pytest.approx(theta_dot, abs=1e-6)
    assert stable.step_periods_s[0] * w == pytest.approx(period, abs=1e-5)
    # and the short-period (unstable) gait exists too
    assert any(not c.stable for c in cycles)


def test_energy_bookkeeping(compass_cycle) -> None:
    models, cycles = compass_cycle
    cycle = cycles[0]
    result = take_step(models, full_state(cycle.z), dense=True)
    e = np.array([energy(models, x) for x in result.x])
    assert np.ptp(e) < 1e-8 * abs(e).max()  # conserved within the stance phase
    hit = result.impact
    assert hit is not None
    # the impact's loss is the kinetic energy the impulse removed
    e_minus = energy(models, result.x_minus)
    e_plus_same_origin = e_minus - hit.kinetic_energy_lost
    q, v = to_floating(models, result.x_minus)
    # over a cycle: the loss equals the potential energy released by a step down the slope
    total_mass = COMPASS.hip_mass + 2 * COMPASS.leg_mass
    step_length = 2 * COMPASS.leg_length * math.sin(cycle.half_interleg_angle())
    released = total_mass * COMPASS.gravity * step_length * math.sin(GOSWAMI_SLOPE)
    assert hit.kinetic_energy_lost == pytest.approx(released, rel=1e-8)
    assert e_plus_same_origin < e_minus


def _assert_jacobian_matches_central_differences(map_at, z: np.ndarray) -> None:
    """``map_at(z, jacobian)`` (a MapValue)'s Jacobian against central differences (step 1e-6)."""
    value = map_at(z, True)
    h = 1e-6
    fd = np.zeros((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        fd[:, j] = (map_at(z + e, False).z_plus - map_at(z - e, False).z_plus) / (2 * h)
    np.testing.assert_allclose(value.jacobian, fd, atol=1e-5 * np.abs(fd).max())


def test_step_map_jacobian_matches_finite_differences(compass_cycle) -> None:
    models, cycles = compass_cycle
    z = cycles[0].z + np.array([0.003, -0.01, 0.02])
    _assert_jacobian_matches_central_differences(lambda zz, j: step_map(models, zz, j), z)


def test_compass_gait_at_3_deg_and_its_period_doubling(compass_cycle) -> None:
    _, cycles = compass_cycle
    stable = cycles[0]
    assert stable.stable and stable.period == 1
    # period doubling up the slope: a stable period-2 gait at 4.6 deg, unstable at 5.0 deg
    m46 = build_models(COMPASS, math.radians(4.6))
    assert not find_cycles(m46, 1)[0].stable
    two = find_cycles(m46, 2)
    assert two and two[0].stable
    t = two[0].step_periods_s
    assert abs(t[0] - t[1]) > 0.03  # two different steps


def test_falls_are_outcomes(compass_cycle) -> None:
    models, cycles = compass_cycle
    z = cycles[0].z
    slow = take_step(models, full_state(np.array([z[0], 0.2 * z[1], z[2]])))
    assert slow.outcome == "fell_backward" and slow.time > 0
    short = take_step(models, full_state(z), max_time=0.1)
    assert short.outcome == "no_heel_strike"
    fast = take_step(models, full_state(np.array([z[0], 6.0, 3.0])))
    assert fast.outcome in ("hip_below_ground", "no_heel_strike")
    assert k_fold_map(models, np.array([z[0], 0.2 * z[1], z[2]]), 1)[0] is None


def test_drake_compass_gait_steps_from_our_fixed_point_onto_it() -> None:
    pytest.importorskip("pydrake")
    from pydrake.examples import CompassGait
    from pydrake.systems.analysis import Simulator

    slope = 0.0525  # Drake's default ramp, with Goswami's masses and lengths
    cycle = find_cycles(build_models(COMPASS, slope))[0]
    th1, th2, w1, w2 = full_state(cycle.z)
    # Drake: angles from the world vertical, the swing leg's absolute
    state = np.array([th1 + slope, th1 + th2 + slope, w1, w1 + w2])
    plant = CompassGait()
    context = plant.CreateDefaultContext()
    context.SetAccuracy(1e-10)
    context.get_mutable_continuous_state_vector().SetFromVector(state)
    Simulator(plant, context).AdvanceTo(cycle.step_periods_s[0] + 1e-7)
    after = np.array(context.get_continuous_state_vector().CopyToVector())
    np.testing.assert_allclose(after, state, atol=1e-4)


def _summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


def test_walk_command_writes_the_contract(tmp_path: Path) -> None:
    out = tmp_path / "w"
    args = ["--slope-deg", "3.8", "--continue-to-deg", "4.6", "--points", "5", "--steps", "10"]
    code = main(["walk", "--model", "compass", *args, "--perturb", "0.05", "--replay-steps", "3",
                 "--out", str(out)])  # fmt: skip
    assert code == 0
    s = _summary(out)
    assert s["model"] == "compass" and s["slope_rad"] == pytest.approx(math.radians(3.8))
    assert s["parameters"]["gravity_m_s2"] == 9.81 and s["parameters"]["leg_length_m"] == 1.0
    c = s["cycle"]
    for key in ("step_period_s", "step_periods_s", "half_interleg_angle_rad", "step_length_m",
                "speed_m_s", "multipliers", "max_abs_multiplier", "stable", "map_residual",
                "solve_time_s", "state_after_heel_strike", "convention"):  # fmt: skip
        assert key in c
    assert c["stable"] and c["half_interleg_angle_rad"] > 0
    assert c["speed_m_s"] == pytest.approx(c["step_length_m"] / c["step_period_s"])
    assert len(s["continuation"]) == 5
    slopes = [r["slope_rad"] for r in s["continuation"]]
    np.testing.assert_allclose(slopes, np.radians(np.linspace(3.8, 4.6, 5)))
    b = s["stability_boundary"]
    assert b["kind"] == "period-doubling" and b["multiplier"][0] == pytest.approx(-1, abs=1e-4)
    assert math.radians(4.0) < b["slope_rad"] < math.radians(4.6)
    sim = s["simulation"]
    assert sim["outcome"] == "walking" and sim["steps_taken"] == 10 and sim["fall"] is None
    # the period-two branch past the doubling (stable, two different inter-leg angles)
    branch = s["period_two_branch"]
    assert branch and all(x["slope_rad"] > b["slope_rad"] for x in branch)
    assert all(len(b["half_interleg_angles_rad"]) == 2 for b in branch)
    # figures and the self-contained HTML replay beside the summary
    names = {Path(f).name for f in s["figures"]}
    assert {"walk_gait.png", "walk_phase_portrait.png", "walk_bifurcation.png",
            "walk_multipliers.png", "walk_replay.html"} <= names  # fmt: skip
    html = (out / "walk_replay.html").read_text()
    assert "MeshCat.Viewer" in html and "http://" not in html.split("<script>")[0]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--slope-deg", "40"], "no period-1 gait found from"),
        (["--slope-deg", "nan"], "finite"),
        (["--slope-deg", "3", "--slope-rad", "0.05"], "not allowed with"),
        (["--slope-deg", "3", "--hip-mass", "-1"], "> 0"),
        (["--slope-deg", "3", "--leg-length", "-1"], "> 0"),
        (["--slope-deg", "3", "--period", "0"], "> 0"),
        (["--slope-deg", "3", "--continue-to-deg", "4", "--points", "1"], "--points"),
        (["--slope-deg", "3", "--a", "2"], "a (m)"),
    ],
)
def test_walk_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, args, message) -> None:
    out = tmp_path / "bad"
    code = main(["walk", "--model", "compass", *args, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0
    assert len(err) == 1 and message in err[0], err
    assert not out.exists()


def test_bad_parameters_are_refused() -> None:
    with pytest.raises(InvalidParameterError, match="walker model"):
        WalkerParameters(kind="kneeless")
    with pytest.raises(InvalidParameterError, match="mass_ratio"):
        WalkerParameters(kind="simplest", mass_ratio=0.0)


def test_walk_cells_run_on_the_sweep_engine(tmp_path: Path) -> None:
    """kind = "walk": a stability map row per cell; no gait is an outcome, not an error."""
    from swingleg_pin.sweep.execute import run_in_process
    from swingleg_pin.sweep.spec import read_spec

    spec = tmp_path / "walk.toml"
    spec.write_text('kind = "walk"\n[base]\nmodel = "compass"\nsteps = 5\n'
                    "[grid]\nslope_deg = [3.0, 40.0]\nperturb = [0.0, -0.9]\n")  # fmt: skip
    rows = {(r["slope_deg"], r["perturb"]): r for r in run_in_process(read_spec(spec))}
    assert all(r["status"] == "ok" for r in rows.values())
    ok = rows[(3.0, 0.0)]
    assert ok["outcome"] == "walking" and ok["steps_taken"] == 5
    assert ok["last_step_period_s"] == pytest.approx(0.7343, abs=1e-3)
    assert ok["max_abs_multiplier"] < 1
    assert rows[(3.0, -0.9)]["outcome"] == "fell"
    assert rows[(40.0, 0.0)]["outcome"] == "no_gait"


# ------------------------------------------------------------------ the kneed walker
KNEED_SLOPE = 0.04


@pytest.fixture(scope="module")
def kneed_cycles():
    from swingleg_pin.walking.kneed import KneedParameters, build_kneed_models

    models = build_kneed_models(KneedParameters(), KNEED_SLOPE)
    return models, find_cycles(models)


def test_kneed_walker_has_two_period_one_gaits(kneed_cycles) -> None:
    _, cycles = kneed_cycles
    assert len(cycles) >= 2
    assert cycles[0].stable and not cycles[-1].stable
    assert abs(cycles[0].step_periods_s[0] - cycles[-1].step_periods_s[0]) > 0.02


def test_kneed_step_map_jacobian_matches_finite_differences(kneed_cycles) -> None:
    from swingleg_pin.walking.kneed import kneed_step_map

    models, cycles = kneed_cycles
    z = cycles[0].z + np.array([0.002, -0.01, 0.01])
    _assert_jacobian_matches_central_differences(lambda zz, j: kneed_step_map(models, zz, j), z)


def _stance_foot_momentum(model, data, q, v) -> float:
    """y angular momentum about the origin (the stance foot) from Pinocchio's centroidal
    momentum (an algorithm independent of the impulse dynamics)."""
    h = pin.computeCentroidalMomentum(model, data, q, v)
    c = pin.centerOfMass(model, data, q)
    mass = pin.computeTotalMass(model)
    vc = h.linear / mass
    return float(h.angular[1] + (c[2] * vc[0] - c[0] * vc[2]) * mass)


def test_kneed_knee_lock_conserves_angular_momentum_and_the_cycle_balances_energy(
    kneed_cycles,
) -> None:
    from swingleg_pin.walking.kneed import knee_lock, kneed_full_state, kneed_step

    models, cycles = kneed_cycles
    result, pieces = kneed_step(models, kneed_full_state(cycles[0].z))
    assert result.outcome == "step"
    x6 = pieces["x6_minus"]
    x4 = knee_lock(models, x6)
    # before: the unlocked model; after: the same walker with the knee straight and still
    ul, uld = models.unlocked, models.unlocked_leg.data
    before = _stance_foot_momentum(ul, uld, x6[:3], x6[3:])
    after_v = np.array([x4[2], x4[3], 0.0])
    after = _stance_foot_momentum(ul, uld, x6[:3], after_v)
    assert after == pytest.approx(before, rel=1e-9)
    ke = pin.computeKineticEnergy
    knee_loss = ke(ul, uld, x6[:3], x6[3:]) - ke(ul, uld, x6[:3], after_v)
    assert knee_loss > 0
    # over the cycle, the knee's and the heel's losses are the potential energy released
    p = models.parameters
    mass = p.hip_mass + 2 * (p.thigh_mass + p.shank_mass)
    step = 2 * p.leg_length * math.sin(cycles[0].half_interleg_angle())
    released = mass * p.gravity * step * math.sin(KNEED_SLOPE)
    assert knee_loss + result.impact.kinetic_energy_lost == pytest.approx(released, rel=1e-7)


def test_walk_command_kneed(tmp_path: Path) -> None:
    out = tmp_path / "k"
    assert main(["walk", "--model", "kneed", "--slope-rad", str(KNEED_SLOPE), "--steps", "5",
                 "--out", str(out)]) == 0  # fmt: skip
    s = _summary(out)
    assert s["model"] == "kneed" and len(s["cycles"]) >= 2
    assert (out / "walk_replay.html").is_file() and (out / "figures" / "walk_gait.png").is_file()
    assert s["parameters"]["thigh_com_below_hip_m"] == 0.325
    assert len(s["cycle"]["state_after_heel_strike"]["values"]) == 6
    assert s["simulation"]["outcome"] == "walking"


def test_kneed_walker_with_the_knee_stop_approaches_the_lock_as_it_stiffens(kneed_cycles) -> None:
    from swingleg_pin.walking.cycles import newton
    from swingleg_pin.walking.knee_stop import stop_step_map
    from swingleg_pin.walking.kneed import KneedParameters
    from swingleg_pin.walking.walkers import models_for

    _, cycles = kneed_cycles
    lock = cycles[0]
    gaps = []
    for k, c in ((1e2, 1.0), (1e3, 3.0), (1e4, 10.0)):
        p = KneedParameters(knee="stop", stop_stiffness=k, stop_damping=c)
        models = models_for(p, KNEED_SLOPE)
        cycle = newton(models, lock.z)
        assert cycle is not None and cycle.stable
        gaps.append(float(np.max(np.abs(cycle.z - lock.z))))
        assert abs(cycle.step_periods_s[0] - lock.step_periods_s[0]) < 1e-3
    assert gaps[0] > gaps[1] > gaps[2] and gaps[2] < 1e-5
    # its map's Jacobian (through the stop's layer derivatives) against central differences
    walker = models
    z = cycle.z + np.array([0.002, -0.01, 0.01])
    _assert_jacobian_matches_central_differences(lambda zz, j: stop_step_map(walker, zz, j), z)


def test_a_kneed_walker_from_the_seed_leg(tmp_path: Path) -> None:
    """--leg fixed: seed 000's uniform rods (Table 1: 0.1 kg, 0.55 m each) as thigh and shank."""
    from swingleg_pin import load_leg
    from swingleg_pin.walking.kneed import kneed_from_leg

    p = kneed_from_leg(load_leg("fixed"), 0.2)
    assert (p.thigh_mass, p.shank_mass) == pytest.approx((0.1, 0.1))
    assert (p.thigh_length, p.shank_length) == pytest.approx((0.55, 0.55))
    assert (p.thigh_com, p.shank_com) == pytest.approx((0.275, 0.275))
    rod = 0.1 * 0.55**2 / 12  # a uniform rod about its centre
    assert (p.thigh_inertia, p.shank_inertia) == pytest.approx((rod, rod))
    out = tmp_path / "seed-leg"
    assert main(["walk", "--model", "kneed", "--leg", "fixed", "--hip-mass", "0.2",
                 "--slope-rad", "0.05", "--no-figures", "--out", str(out)]) == 0  # fmt: skip
    s = _summary(out)
    assert s["parameters"]["leg"] == "fixed" and s["cycle"]["stable"]


def test_walk_view_serves_on_loopback_only_then_stops(tmp_path: Path) -> None:
    import subprocess
    import sys

    from sockets import is_loopback, listening

    from swingleg_pin.visualization.server import port_is_free

    proc = subprocess.Popen(
        [sys.executable, "-m", "swingleg_pin", "walk", "--model", "compass", "--slope-deg", "3",
         "--no-figures", "--replay-steps", "2", "--view", "--serve-s", "3",
         "--out", str(tmp_path / "v")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        url = None
        for line in proc.stdout:
            if "meshcat viewer:" in line:
                url = next(w for w in line.split() if w.startswith("http://"))
                break
        assert url is not None and url.startswith("http://127.0.0.1:")
        kids = [int(k) for task in Path(f"/proc/{proc.pid}/task").iterdir()
                for k in (task / "children").read_text().split()]  # fmt: skip
        found = [a for kid in kids for a in listening(kid)]
        assert found and all(is_loopback(addr) for addr, _ in found), found
        assert listening(proc.pid) == []  # the command itself listens on nothing
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 0, err
        assert "viewer stopped" in out
        assert port_is_free(int(url.split(":")[2].split("/")[0]))
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_continuation_goes_through_the_kneed_walkers_fold(kneed_cycles) -> None:
    """Down the slope the stable kneed gait meets the unstable one at a fold (a multiplier
    at +1); pseudo-arclength continuation turns there and comes back on the unstable gait."""
    from swingleg_pin.walking.kneed import KneedParameters
    from swingleg_pin.walking.run import WalkSetup, run_walk

    _, cycles = kneed_cycles
    s = run_walk(WalkSetup(KneedParameters(), KNEED_SLOPE, continue_to_deg=math.degrees(0.028),
                           points=7))  # fmt: skip
    fold = s["fold"]
    assert 0.030 < fold["slope_rad"] < 0.0325
    assert fold["multiplier"][0] == pytest.approx(1.0, abs=0.15)
    b = s["stability_boundary"]
    assert b["kind"] == "fold" and b["slope_rad"] == fold["slope_rad"]
    back = {round(r["slope_rad"], 6): r for r in fold["other_branch"]}
    unstable = cycles[-1]
    assert back[KNEED_SLOPE]["step_period_s"] == pytest.approx(unstable.step_periods_s[0], abs=1e-6)
    assert not back[KNEED_SLOPE]["stable"]


# ------------------------------------------------------------------ what the browser shows
def _recorded_poses(models, trajectory):
    """The animation's transforms as recorded (the HTML replay's commands): per frame, the
    walk root's pose and each node's pose under it (4, 4), as meshcat's viewer composes them."""
    import meshcat
    import umsgpack
    from scipy.spatial.transform import Rotation

    from swingleg_pin.visualization.recorder import RecordingWindow
    from swingleg_pin.walking.replay import WALK_ROOT, draw_walk

    window = RecordingWindow()
    draw_walk(meshcat.Visualizer(window=window), models, trajectory)
    anim = [c for c in map(umsgpack.unpackb, window.commands) if c["type"] == "set_animation"]
    clips = {e["path"].removeprefix("/meshcat/"): e["clip"] for e in anim[-1]["animations"]}

    def track(clip, name):
        return {k["time"]: np.asarray(k["value"], float) for t in clip["tracks"]
                if t["name"] == f".{name}" for k in t["keys"]}  # fmt: skip

    def poses(path):
        pos, quat = track(clips[path], "position"), track(clips[path], "quaternion")
        out = {}
        for k in sorted(pos):
            T = np.eye(4)
            T[:3, :3] = Rotation.from_quat(quat[k]).as_matrix()  # meshcat: (x, y, z, w)
            T[:3, 3] = pos[k]
            out[k] = T
        return out

    nodes = {p.removeprefix(f"{WALK_ROOT}/"): poses(p) for p in clips
             if p.startswith(WALK_ROOT + "/")}  # fmt: skip
    return poses(WALK_ROOT), nodes


def _feet(poses, thigh_l: float, shank_l: float, straight: bool) -> list[np.ndarray]:
    """Each leg's foot (3,) from its segments' poses; asserts that the segments meet."""
    tip = np.array([0.0, 0.0, -1.0, 0.0])
    feet = []
    for leg in (0, 1):
        thigh, shank = poses[f"walker/thigh{leg}"], poses[f"walker/shank{leg}"]
        knee = thigh[:3, 3] + thigh_l * (thigh @ tip)[:3]
        np.testing.assert_allclose(knee, shank[:3, 3], atol=1e-6)  # the segments meet
        if straight:  # a straight leg: thigh and shank in line
            np.testing.assert_allclose(thigh[:3, :3], shank[:3, :3], atol=1e-6)
        feet.append(shank[:3, 3] + shank_l * (shank @ tip)[:3])
    return feet


@pytest.mark.parametrize("kind", ["compass", "kneed"])
def test_the_replay_draws_the_walk_from_its_recorded_poses(kind) -> None:
    """From the replay's recorded transforms: each leg's thigh ends where its shank starts
    (a compass leg stays straight: no diamond), the lower foot is on the slope in every
    frame, the hip stays at the camera's target (the view follows it), and at every heel
    strike both feet are on the slope."""
    from swingleg_pin.walking.kneed import KneedParameters
    from swingleg_pin.walking.replay import frame_samples, segment_poses, walk_trajectory
    from swingleg_pin.walking.walkers import models_for

    p = COMPASS if kind == "compass" else KneedParameters()
    slope = GOSWAMI_SLOPE if kind == "compass" else KNEED_SLOPE
    models = models_for(p, slope)
    trajectory = walk_trajectory(models, find_cycles(models)[0].z, 3)
    thigh_l, shank_l = models.segment_lengths()
    root, nodes = _recorded_poses(models, trajectory)
    # the slope's plane (under the walk root): slope-frame z = 0, normal (sin, 0, cos) of it
    normal = np.array([math.sin(slope), 0.0, math.cos(slope)])
    frames = sorted(root)
    samples = frame_samples(trajectory)
    assert len(frames) == len(samples) > 30
    for k, i in zip(frames, samples, strict=True):
        poses = {name: track[k] for name, track in nodes.items()}
        hip = root[k] @ poses["walker/hip"]
        np.testing.assert_allclose(hip[:3, 3], 0.0, atol=1e-9)  # at the camera's target
        heights = [float(f @ normal) for f in _feet(poses, thigh_l, shank_l, kind == "compass")]
        # the stance foot on the slope (the swing foot may scuff through it at mid-stance)
        assert heights[int(trajectory.stance_leg[i])] == pytest.approx(0.0, abs=1e-9)
    # at each heel strike (the last sample of each step, at the next one's start) both feet
    # are on the slope
    ends = [int(np.searchsorted(trajectory.t, t0)) for t0 in trajectory.step_starts[1:]]
    assert len(ends) == 2 and all(trajectory.stance_leg[i] != trajectory.stance_leg[i + 1]
                                  for i in ends)  # fmt: skip
    for i in ends:
        feet = _feet(segment_poses(models, trajectory, i), thigh_l, shank_l, kind == "compass")
        assert [float(f @ normal) for f in feet] == pytest.approx([0.0, 0.0], abs=1e-9)


def test_walk_basin_writes_its_table_figure_and_summary(tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    out = tmp_path / "basin"
    assert main(["walk", "--model", "compass", "--slope-deg", "3", "--basin", "--grid", "9",
                 "--max-steps", "15", "--replay-steps", "1", "--out", str(out)]) == 0  # fmt: skip
    b = _summary(out)["basin"]
    assert b["axes"] == ["theta1", "theta1_dot"] and b["units"] == ["rad", "rad/s"]
    assert b["grid"] == 9 and b["cells"] == 81 and sum(b["counts"].values()) == 81
    assert b["area_fraction"] == pytest.approx(b["counts"]["converged"] / 81)
    assert 0 < b["area_fraction"] < 1
    table = pq.read_table(out / "basin.parquet").to_pandas()
    assert list(table.columns) == ["theta1_rad", "theta1_dot_rad_s", "outcome", "steps"]
    assert len(table) == 81 and (table.outcome == "converged").sum() == b["counts"]["converged"]
    lo, hi = b["ranges"][0]
    assert (table.theta1_rad.min(), table.theta1_rad.max()) == pytest.approx((lo, hi))
    with np.load(out / "basin.npz") as arrays:
        assert arrays["outcome"].shape == (9, 9)
    assert {"basin.npz", "basin.parquet", "figures/walk_basin.png"} <= set(b["files"])
    assert (out / "figures" / "walk_basin.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    "args, message",
    [
        (["--basin", "--grid", "0"], "--grid"),
        (["--basin", "--grid", "100000"], "from 2 to 2000"),
        (["--basin", "theta1,theta3"], "unknown axis 'theta3'"),
        (["--basin", "theta1,theta1"], "two different axes"),
        (["--basin", "--range", "0.1,0.3,0.5,1.5"], "outside the section"),
        (["--basin", "--range", "1,2,3"], "four numbers"),
        (["--grid", "9"], "--grid needs --basin"),
        (["--max-steps", "9"], "--max-steps needs --basin"),
    ],
)
def test_walk_basin_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, args,
                                                             message) -> None:  # fmt: skip
    out = tmp_path / "bad"
    code = main(["walk", "--model", "compass", "--slope-deg", "3", *args, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and message in err[0], err
    assert not out.exists()
