"""The walking engine (issue 28): the impulse's exact Jacobian, the reported multipliers of
every walker against central differences of its own step map at default and extreme
parameters, the simplest walker's limit beta -> 0 (Garcia et al. 1998's reduced model,
integrated independently), and the engine's phases (scuffs, layers, dense samples)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, fsolve

from swingleg_pin.forces import ViscousDamping
from swingleg_pin.walking.cycles import find_cycles, newton
from swingleg_pin.walking.impulse import ImpulseModel
from swingleg_pin.walking.kneed import KneedParameters
from swingleg_pin.walking.models import WalkerParameters
from swingleg_pin.walking.step import build_models
from swingleg_pin.walking.walker import section_state, step_map
from swingleg_pin.walking.walkers import WALKERS, models_for


def _central_differences(fn, x: np.ndarray, steps: np.ndarray) -> np.ndarray:
    return np.column_stack(
        [(fn(x + e) - fn(x - e)) / (2 * e[j]) for j, e in enumerate(np.diag(steps))]
    )


# ------------------------------------------------------------------ the impulse
def _compass_impact_model(beta: float | None = None) -> tuple[ImpulseModel, np.ndarray, np.ndarray]:
    p = (WalkerParameters(kind="compass") if beta is None
         else WalkerParameters(kind="simplest", hip_mass=1.0, mass_ratio=beta))  # fmt: skip
    walker = build_models(p, 0.05)
    x_minus = np.array([0.25, -0.5, -1.1, 0.4])
    q, v = walker.heel_strike.floating_state(x_minus)
    return walker.heel_strike.impulse, q, v


def test_impulse_jacobian_equals_central_differences() -> None:
    """dv+/dq, dv+/dv from the differentiated KKT system against central differences of
    the impulse (step 1e-6: the impulse is algebraic, its round-off 1e-16): a frame
    constraint (the compass's foot), a joint constraint (the kneed walker's knee lock) and
    both at once (the knee-stop walker's bent-leg impact)."""
    from swingleg_pin.walking.knee_stop import KneeStopWalker

    impulse, q, v = _compass_impact_model()
    kneed = models_for(KneedParameters(), 0.04)
    stop = KneeStopWalker(KneedParameters(knee="stop"), 0.04)
    cases = [
        (impulse, q, v),
        (kneed.knee_lock, np.array([0.1, -0.3, 0.2]), np.array([0.5, -1.0, -2.0])),
        (stop.impulse, np.array([0.2, 0.97, 0.3, 0.15, -0.25]),
         np.array([0.9, -0.2, 1.3, -0.7, 1.1])),
    ]  # fmt: skip
    for model, q0, v0 in cases:
        hit = model.apply(q0, v0, derivatives=True)
        n = q0.size
        h = np.full(n, 1e-6)
        fd_q = _central_differences(lambda qq, m=model, v=v0: m.apply(qq, v).v_plus, q0, h)
        fd_v = _central_differences(lambda vv, m=model, q=q0: m.apply(q, vv).v_plus, v0, h)
        np.testing.assert_allclose(hit.dv_dq, fd_q, atol=1e-8 * max(1.0, np.abs(fd_q).max()))
        np.testing.assert_allclose(hit.dv_dv, fd_v, atol=1e-8)
        # the KKT system holds: M (v+ - v) = J^T lambda, J v+ = 0
        J = model.jacobian(q0)
        M = pin.crba(model.model, model.model.createData(), q0)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(M @ (hit.v_plus - v0), J.T @ hit.impulse, atol=1e-12)
        np.testing.assert_allclose(J @ hit.v_plus, 0.0, atol=1e-12)


@pytest.mark.parametrize("beta", [1e-6, 1e-10, 1e-12])
def test_impulse_stays_exact_with_light_feet(beta: float) -> None:
    """With feet of beta times the hip's mass, cond(M) ~ 1/beta: the KKT solve agrees with
    an independent solve in the constraint's null space (the new stance leg's coordinates)
    to round-off, where Pinocchio's impulseDynamics (through the Delassus matrix) drifts."""
    impulse, q, v = _compass_impact_model(beta)
    ours = impulse.apply(q, v).v_plus
    J = impulse.jacobian(q)
    M = pin.crba(impulse.model, impulse.model.createData(), q)
    M = np.triu(M) + np.triu(M, 1).T
    null = np.linalg.svd(J)[2][J.shape[0] :].T  # an orthonormal basis of J's null space
    reference = null @ np.linalg.solve(null.T @ M @ null, null.T @ M @ v)
    np.testing.assert_allclose(ours, reference, rtol=0, atol=1e-13)


# ---------------------------------------------- multipliers against the map's differences
def _cases():
    lb = WalkerParameters(kind="compass")
    return [
        ("simplest beta 1e-2", WalkerParameters(kind="simplest", hip_mass=1.0,
                                                mass_ratio=1e-2), 0.009),
        ("simplest beta 1e-6 (default)", WalkerParameters(kind="simplest", hip_mass=1.0), 0.009),
        ("simplest beta 1e-10", WalkerParameters(kind="simplest", hip_mass=1.0,
                                                 mass_ratio=1e-10), 0.009),
        ("compass (default)", lb, math.radians(3.0)),
        ("compass legs 0.1 m", WalkerParameters(kind="compass", leg_length=0.1, a=0.05), 0.0525),
        ("compass legs 10 m", WalkerParameters(kind="compass", leg_length=10.0, a=5.0), 0.0525),
        ("compass just inside its stability boundary (4.391 deg)", lb, math.radians(4.38)),
        ("kneed (default)", KneedParameters(), 0.04),
        ("kneed light shank (0.02 kg)", KneedParameters(shank_mass=0.02), 0.04),
    ]  # fmt: skip


@pytest.mark.parametrize("name, p, slope", _cases(), ids=[c[0] for c in _cases()])
def test_reported_multipliers_equal_central_differences_of_the_map(name, p, slope) -> None:
    """The multipliers that a run reports (the exact Jacobian's eigenvalues) against those
    of the map's central differences. Steps of 1e-5 times each coordinate's size (at least
    0.05): the map curves strongly along theta1 (at steps of 1e-4 relative the truncation
    error, h^2, reaches 1e-5), while its round-off (the integration at rtol 1e-11, over h)
    stays near 1e-6 relative at 1e-5; for legs of 0.1 m and 10 m alike (their rates scale
    with sqrt(g/l), and so do the steps)."""
    walker = models_for(p, slope)
    cycle = find_cycles(walker)[0]
    _check_against_differences(walker, cycle)


def _check_against_differences(walker, cycle) -> None:
    jac = step_map(walker, cycle.z, True).jacobian
    steps = 1e-5 * np.maximum(np.abs(cycle.z), 0.05)
    fd = _central_differences(lambda z: step_map(walker, z).z_plus, cycle.z, steps)
    np.testing.assert_allclose(jac, fd, atol=1e-5 * np.abs(fd).max())
    ours = np.sort_complex(cycle.multipliers)
    theirs = np.sort_complex(np.linalg.eigvals(fd))
    np.testing.assert_allclose(np.sort(np.abs(ours)), np.sort(np.abs(theirs)), atol=1e-5)


def test_knee_stop_walker_multipliers_equal_central_differences() -> None:
    lock = find_cycles(models_for(KneedParameters(), 0.04))[0]
    walker = models_for(KneedParameters(knee="stop"), 0.04)
    cycle = newton(walker, lock.z)
    assert cycle is not None and cycle.stable
    _check_against_differences(walker, cycle)


def _garcia_step(z: np.ndarray, slope: float) -> tuple[np.ndarray, float]:
    """Garcia et al. (1998)'s reduced map (beta = 0, g = l = 1): ``(theta, theta')`` just
    after heel strike to the next, integrated here with scipy (independent of the package)."""

    def rhs(t, y):
        th, thd, ph, phd = y
        return [thd, math.sin(th - slope), phd,
                math.sin(ph) * (thd**2 - math.cos(th - slope)) + math.sin(th - slope)]  # fmt: skip

    th, thd = z
    sol = solve_ivp(rhs, (0, 6), [th, thd, 2 * th, (1 - math.cos(2 * th)) * thd],
                    rtol=1e-13, atol=1e-14, dense_output=True)  # fmt: skip
    t = np.linspace(0, 6, 6001)
    y = sol.sol(t)
    g = y[2] - 2 * y[0]
    k = next(i for i in range(1, t.size) if y[0, i] < -0.05 and g[i - 1] * g[i] <= 0)
    te = brentq(lambda tt: sol.sol(tt)[2] - 2 * sol.sol(tt)[0], t[k - 1], t[k], xtol=1e-15)
    thm, thdm = sol.sol(te)[:2]
    return np.array([-thm, math.cos(2 * thm) * thdm]), float(te)


def test_simplest_walker_multipliers_converge_to_garcias_reduced_model() -> None:
    """As beta -> 0 the two multipliers of the gait equal those of Garcia's two-dimensional
    reduced map (its Jacobian by central differences of the independent integration, step
    1e-5): within 1e-5 at beta = 1e-8. The third is zero at every beta, not only in the
    limit: the swing foot's point mass sits where the impulse acts, so its velocity before
    the heel strike (the swing rate) is absorbed by the impulse and changes nothing after."""
    slope = 0.009
    z0 = fsolve(lambda z: _garcia_step(z, slope)[0] - z, [0.2003, -0.1998], xtol=1e-13)
    jac = _central_differences(lambda z: _garcia_step(z, slope)[0], z0, np.full(2, 1e-5))
    garcia = np.sort(np.abs(np.linalg.eigvals(jac)))
    gaps = []
    for beta in (1e-4, 1e-6, 1e-8):
        p = WalkerParameters(kind="simplest", hip_mass=1.0, mass_ratio=beta)
        cycle = find_cycles(build_models(p, slope))[0]
        moduli = np.sort(np.abs(cycle.multipliers))
        assert moduli[0] < 1e-12
        gaps.append(float(np.max(np.abs(moduli[1:] - garcia))))
    assert gaps[-1] < 1e-5
    assert gaps[0] > gaps[-1]  # closer as beta falls


# ------------------------------------------------------------------ the engine
def test_every_walker_is_in_the_table_and_builds_from_its_parameters() -> None:
    for p in (WalkerParameters(kind="simplest"), WalkerParameters(kind="compass"),
              KneedParameters(), KneedParameters(knee="stop")):  # fmt: skip
        walker = models_for(p, 0.04)
        assert type(walker) is WALKERS[p.walker_kind]
        x = section_state(walker, np.array([-0.2, 1.0, -0.3]))
        assert x.shape == (len(walker.state_names),)
        assert walker.on_slope(0.05).slope == 0.05


def test_a_force_layer_on_a_walker_applies_as_on_a_leg() -> None:
    """Viscous damping at the compass's hip: the stance phase dissipates exactly the
    damper's work (energy at the heel strike = energy after the start - int c w2^2 dt)."""
    p = WalkerParameters(kind="compass")
    c = 0.5
    damped = build_models(p, math.radians(3.0), layers=[ViscousDamping((1,), (c,))])
    plain = build_models(p, math.radians(3.0))
    z = find_cycles(plain)[0].z
    x0 = section_state(damped, z)
    result = damped.step(x0, dense=True)
    assert result.outcome == "step"
    t, x = result.t, result.x
    keep = np.concatenate([[True], np.diff(t) > 0])  # phase joins repeat a sample
    t, x = t[keep], x[keep]
    from scipy.interpolate import CubicSpline

    rate = CubicSpline(t, x[:, 3])
    fine = np.linspace(t[0], t[-1], 20001)
    work = np.trapezoid(c * rate(fine) ** 2, fine)
    lost = damped.energy(x0) - damped.energy(result.x_minus)
    assert lost == pytest.approx(work, rel=1e-5)
    assert plain.step(x0).time != pytest.approx(result.time, abs=1e-6)  # the layer acts


def test_dense_samples_lie_on_the_solution_and_scuffs_are_passed() -> None:
    """The compass's swing foot scuffs through the slope at mid-stance: the step goes on
    past it to the heel strike; its dense samples agree with scipy's DOP853 at the same
    times (an independent integration of the same Pinocchio right-hand side)."""
    walker = build_models(WalkerParameters(kind="compass"), math.radians(3.0))
    z = find_cycles(walker)[0].z
    x0 = section_state(walker, z)
    result = walker.step(x0, dense=True)
    h = result.x[:, 1] + 2 * result.x[:, 0]
    mid = result.x[:, 0] <= 0
    assert np.any(h[mid] > 0)  # the scuff: the swing foot below the slope before mid-stance
    assert result.outcome == "step" and result.x_minus[0] > 0

    def rhs(t, y):
        return np.concatenate([y[2:], pin.aba(walker.stance, walker.stance.createData(), y[:2],
                                              y[2:], np.zeros(2))])  # fmt: skip

    keep = np.concatenate([[True], np.diff(result.t) > 0])
    ts = result.t[keep]
    ref = solve_ivp(rhs, (0, ts[-1]), x0, method="DOP853", rtol=1e-12, atol=1e-13, t_eval=ts)
    np.testing.assert_allclose(result.x[keep], ref.y.T, atol=1e-8)


# ------------------------------------------------------------------ batches and basins
@pytest.fixture(scope="module")
def compass_gait():
    walker = build_models(WalkerParameters(kind="compass"), math.radians(3.0))
    return walker, find_cycles(walker)[0]


def test_a_batch_of_steps_equals_the_steps_one_by_one(compass_gait) -> None:
    """Lockstep steps of perturbed states (walks and every kind of fall) against the scalar
    engine's steps from the same states: the same outcomes, the post-impact states and
    times to the batch's tolerance (dopri5 at rtol 1e-9 against DOP853 at 1e-11)."""
    walker, cycle = compass_gait
    rng = np.random.default_rng(4)
    Z = cycle.z + rng.normal(scale=[0.02, 0.2, 0.5], size=(60, 3))
    X = Z @ walker.embedding.T
    batch = walker.step_batch(X)
    alone = [walker.step(x) for x in X]
    assert batch.outcome == [r.outcome for r in alone]
    assert {"step", "fell_backward", "hip_below_ground"} <= set(batch.outcome)
    for j, r in enumerate(alone):
        if r.outcome == "step":
            np.testing.assert_allclose(batch.x_plus[j], r.impact.x_plus, atol=1e-7)
        assert batch.time[j] == pytest.approx(r.time, abs=1e-7)
    # a member's result does not depend on the batch it is in
    one = walker.step_batch(X[5:6])
    np.testing.assert_array_equal(one.x_plus[0], batch.x_plus[5])


@pytest.mark.parametrize("kind", ["kneed", "kneed-stop"])
def test_kneed_batches_equal_their_steps_one_by_one(kind) -> None:
    p = KneedParameters(knee="lock" if kind == "kneed" else "stop")
    walker = models_for(p, 0.04)
    lock = find_cycles(models_for(KneedParameters(), 0.04))[0]
    rng = np.random.default_rng(5)
    Z = lock.z + rng.normal(scale=[0.01, 0.1, 0.2], size=(12, 3))
    X = Z @ walker.embedding.T
    batch = walker.step_batch(X)
    alone = [walker.step(x) for x in X]
    assert batch.outcome == [r.outcome for r in alone]
    for j, r in enumerate(alone):
        if r.outcome == "step":
            np.testing.assert_allclose(batch.x_plus[j], r.impact.x_plus, atol=1e-7)


def test_batched_heel_strikes_equal_pinocchios(compass_gait) -> None:
    """The batched impact (batched RNEA for M, the foot's Jacobian written out) against the
    scalar one (Pinocchio's CRBA and frame Jacobians)."""
    from swingleg_pin.pools import ModelPools

    walker, cycle = compass_gait
    rng = np.random.default_rng(6)
    t1 = rng.uniform(0.1, 0.4, 20)
    X = np.column_stack([t1, -2 * t1, rng.uniform(-2, 2, 20), rng.uniform(-3, 3, 20)])
    pool = ModelPools([walker.floating] * 20)
    x_plus, trailing = walker.heel_strike.batch(X, pool)
    for j, x in enumerate(X):
        hit = walker.heel_strike(x)
        np.testing.assert_allclose(x_plus[j], hit.x_plus, atol=1e-12)
        assert trailing[j] == pytest.approx(hit.trailing_normal_velocity, abs=1e-12)


def test_the_basin_holds_a_neighbourhood_of_the_gait_and_converges_at_its_rate(
    compass_gait,
) -> None:
    """A slice 2e-3 wide about the gait: every cell converges, and in the number of steps
    that the linearization (the exact Jacobian's powers) predicts, to within one."""
    from swingleg_pin.walking.basin import BasinSpec, basin, cell_states

    walker, cycle = compass_gait
    z = cycle.z
    spec = BasinSpec(grid=7, ranges=((z[0] - 1e-3, z[0] + 1e-3), (z[1] - 1e-3, z[1] + 1e-3)),
                     tolerance=1e-5, max_steps=60)  # fmt: skip
    result = basin(walker, z, spec)
    assert result.area_fraction == 1.0
    assert result.steps[3, 3] == 0  # the centre is the gait
    J = cycle.jacobian
    _, Z = cell_states(spec, z)
    for (i, j), steps in np.ndenumerate(result.steps):
        d = Z[i * 7 + j] - z
        k = 0
        while np.max(np.abs(d)) >= spec.tolerance:
            d, k = J @ d, k + 1
        assert abs(int(steps) - k) <= 1, (i, j, steps, k)
    # and at the multipliers' rate: the deviation shrinks by max |lambda| a step, on average
    far = Z[0] - z
    rate = (np.max(np.abs(np.linalg.matrix_power(J, 20) @ far)) / np.max(np.abs(far))) ** (1 / 20)
    assert rate == pytest.approx(cycle.max_abs_multiplier, rel=0.1)


def test_a_cells_outcome_equals_its_steps_one_by_one(compass_gait) -> None:
    """Every cell of a coarse, wide slice: its outcome and step count equal those of the
    scalar engine stepping the same state (walking.run.walk's loop)."""
    from swingleg_pin.walking.basin import OUTCOMES, BasinSpec, basin, cell_states

    walker, cycle = compass_gait
    spec = BasinSpec(grid=6, max_steps=12, tolerance=1e-3)
    result = basin(walker, cycle.z, spec)
    _, Z = cell_states(spec, cycle.z)
    seen = set()
    for (i, j), code in np.ndenumerate(result.outcome):
        x = section_state(walker, Z[i * 6 + j])
        outcome, steps = "max_steps", spec.max_steps
        for k in range(1, spec.max_steps + 1):
            r = walker.step(x)
            if r.outcome != "step":
                outcome, steps = r.outcome, k
                break
            x = r.impact.x_plus
            if np.max(np.abs(walker.selection @ x - cycle.z)) < spec.tolerance:
                outcome, steps = "converged", k
                break
        assert (OUTCOMES[code], result.steps[i, j]) == (outcome, steps), (i, j)
        seen.add(outcome)
    assert {"converged", "fell_backward", "hip_below_ground"} <= seen


# ------------------------------------------------------------------ robustness
def test_gait_sensitivity_norm_equals_the_nonlinear_response(compass_gait) -> None:
    """The norm from the linearized map against the walker itself: one step on a slope
    steeper by e = 1e-6 rad, then the nominal slope; the step periods' and lengths'
    deviations summed over 200 steps, over e (agreement to O(e) and the deviations'
    round-off, 1e-3)."""
    from swingleg_pin.walking.robustness import gait_sensitivity_norm

    walker, cycle = compass_gait
    gsn = gait_sensitivity_norm(walker, cycle.z, cycle.jacobian)
    assert gsn["indicators"] == ["step_period_s", "step_length_m"]
    e = 1e-6
    length = walker.parameters.leg_length
    period, step_length = cycle.step_periods_s[0], 2 * length * math.sin(-cycle.z[0])
    x = section_state(walker, cycle.z)
    total = 0.0
    for k in range(200):
        r = (walker.on_slope(walker.slope + e) if k == 0 else walker).step(x)
        x = r.impact.x_plus
        total += (r.time - period) ** 2 + (2 * length * math.sin(-x[0]) - step_length) ** 2
    assert gsn["value"] == pytest.approx(math.sqrt(total) / e, rel=1e-3)
    # given Newton's own map at the gait (as the walk summary gives it) it is the same norm
    assert len(cycle.steps) == 1 and cycle.steps[0].step.time_gradient is not None
    again = gait_sensitivity_norm(walker, cycle.z, cycle.jacobian, cycle.steps[0])
    assert again["value"] == pytest.approx(gsn["value"], rel=1e-12)


def test_an_unstable_gait_has_no_sensitivity_norm() -> None:
    from swingleg_pin.walking.robustness import gait_sensitivity_norm

    walker = build_models(WalkerParameters(kind="compass"), math.radians(3.0))
    unstable = [c for c in find_cycles(walker) if not c.stable][0]
    assert gait_sensitivity_norm(walker, unstable.z, unstable.jacobian)["value"] is None


def test_the_largest_push_is_the_first_failure_bracket(compass_gait) -> None:
    """Each way: the reported push survives 20 steps of the scalar engine, the first
    failure falls within them, at most the resolution apart; a '+' push makes the walker
    faster (its next step shorter in time), a '-' push slower."""
    from swingleg_pin.walking.robustness import largest_push

    walker, cycle = compass_gait
    doc = largest_push(walker, cycle.z, steps=20, resolution=1e-3)

    def walks(push: float) -> tuple[bool, float]:
        x = section_state(walker, cycle.z)
        x[2] += push  # the stance rate theta1'
        first = None
        for _ in range(20):
            r = walker.step(x)
            if r.outcome != "step":
                return False, first if first is not None else r.time
            first = r.time if first is None else first
            x = r.impact.x_plus
        return True, first

    for key, sign in (("faster", 1.0), ("slower", -1.0)):
        ok, survived = doc[f"{key}_rad_s"], doc[f"{key}_first_failure_rad_s"]
        assert 0 < ok < survived <= ok + 1e-3 + 1e-12
        assert walks(sign * ok)[0] and not walks(sign * survived)[0]
    t_fast, t_slow = walks(0.5 * doc["faster_rad_s"])[1], walks(-0.5 * doc["slower_rad_s"])[1]
    assert t_fast < cycle.step_periods_s[0] < t_slow


def test_a_basin_sweep_equals_the_basin_slice(tmp_path, compass_gait) -> None:
    """kind = "basin" on the sweep engine: each cell's outcome and steps equal the slice's
    (walk --basin's computation) at the same section states; a cell outside the section
    is refused when the spec is read."""
    from swingleg_pin.errors import InvalidParameterError
    from swingleg_pin.sweep.execute import run_in_process
    from swingleg_pin.sweep.spec import read_spec
    from swingleg_pin.walking.basin import OUTCOMES, BasinSpec, basin

    walker, cycle = compass_gait
    ranges = ((-0.35, -0.2), (0.9, 1.3))
    result = basin(walker, cycle.z, BasinSpec(grid=4, ranges=ranges, max_steps=20))
    spec = tmp_path / "basin.toml"
    spec.write_text('kind = "basin"\n[base]\nmodel = "compass"\nslope_deg = 3.0\n'
                    "max_steps = 20\n[grid]\ntheta1 = { linspace = [-0.35, -0.2, 4] }\n"
                    "theta1_dot = { linspace = [0.9, 1.3, 4] }\n")  # fmt: skip
    rows = run_in_process(read_spec(spec))
    assert len(rows) == 16 and all(r["status"] == "ok" for r in rows)
    for r in rows:
        i = int(np.argmin(np.abs(result.values[0] - r["theta1"])))
        j = int(np.argmin(np.abs(result.values[1] - r["theta1_dot"])))
        assert (r["outcome"], r["steps"]) == (OUTCOMES[result.outcome[i, j]], result.steps[i, j])
    assert {r["outcome"] for r in rows} >= {"converged"}
    spec.write_text('kind = "basin"\n[grid]\ntheta1 = [0.1, -0.2]\n')
    with pytest.raises(InvalidParameterError, match="outside the section"):
        read_spec(spec)


# ------------------------------------------------------------ Phi's own tolerance
def test_an_error_group_under_a_loose_tolerance_does_not_set_the_steps() -> None:
    """Two copies of ``y' = -y``: with the second copy under a tolerance 1e6 looser, the
    steps are those of the first copy alone, and the first copy is as accurate (a step's
    error is the largest group's, each group under its own tolerance)."""
    from swingleg_pin.simulation.integrator import (
        DOP853_METHOD,
        IntegrationStats,
        integrate,
    )

    def rhs(t, y):
        return -y

    runs = {}
    for name, y0, groups in (
        ("alone", np.array([1.0]), None),
        ("grouped", np.array([1.0, 1.0]),
         ((np.array([0]), 1e-10, 1e-12), (np.array([1]), 1e-4, 1e-6))),
        ("second tighter", np.array([1.0, 1.0]),
         ((np.array([0]), 1e-10, 1e-12), (np.array([1]), 1e-13, 1e-15))),
    ):  # fmt: skip
        st = IntegrationStats()
        end = integrate(rhs, 0.0, y0, 5.0, np.zeros(0), np.zeros((0, y0.size)), rtol=1e-10,
                        atol=1e-12, method=DOP853_METHOD, stats=st, first_step=0.01,
                        error_groups=groups)  # fmt: skip
        runs[name] = (st.accepted_steps, end.y)
    assert runs["grouped"][0] == runs["alone"][0]
    assert runs["grouped"][1][0] == pytest.approx(runs["alone"][1][0], rel=1e-14)
    assert abs(runs["alone"][1][0] - math.exp(-5.0)) < 1e-10
    assert runs["second tighter"][0] > runs["alone"][0]  # the tighter group sets the steps
    # the grouped second copy rides the same steps: it equals the first (to round-off)
    assert runs["grouped"][1][1] == pytest.approx(runs["grouped"][1][0], rel=1e-14)


def test_phi_under_its_own_tolerance_matches_a_tight_run(monkeypatch) -> None:
    """A closed-loop biped step through the knee stop's sharp switch (r = 1e6): its
    transition matrix with ``Phi`` at PHI_TOLERANCE_FACTOR times the state's tolerance is
    within 1e-7 of the one integrated with everything at rtol 1e-13, and the state is the
    same to 1e-10."""
    from swingleg_pin.walking import engine
    from swingleg_pin.walking.biped import BipedParameters, BipedWalker, passive_reference

    reference = passive_reference(KneedParameters(knee="stop"), math.radians(2.3))
    walker = BipedWalker(BipedParameters(push_off=0.3), 0.0, reference=reference)
    x0 = section_state(walker, np.array(reference.gait))
    step = walker.step(x0, variational=True)
    assert engine.PHI_TOLERANCE_FACTOR > 1.0
    monkeypatch.setattr(engine, "PHI_TOLERANCE_FACTOR", 1.0)
    tight = BipedWalker(BipedParameters(push_off=0.3), 0.0, reference=reference,
                        tolerance=(1e-13, 1e-14)).step(x0, variational=True)  # fmt: skip
    assert step.outcome == tight.outcome == "step"
    assert np.abs(step.transition - tight.transition).max() < 1e-7
    assert np.abs(step.impact.x_plus - tight.impact.x_plus).max() < 1e-10
