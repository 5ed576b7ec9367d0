"""The batched simulator against the scalar one, member by member.

References: :func:`simulate` of each member alone (the same algorithm, so the
two agree to the integrator's rounding, far below 1e-9 rad), and the batch
itself in other orders and sizes (bit for bit).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest

from swingleg_pin import load_leg, simulate
from swingleg_pin.control import ComputedTorque, TrackingGains, perturbed_leg
from swingleg_pin.control.computed_torque import ComputedTorqueBatch
from swingleg_pin.errors import InvalidParameterError, SimulationError, WorkBudgetError
from swingleg_pin.experiments.consensus import ConsensusSetup, run_consensus, run_consensus_batch
from swingleg_pin.experiments.tracking import TrackingSetup, run_tracking, run_tracking_batch
from swingleg_pin.forces import (
    ForceLayer,
    KneeStop,
    KneeStopBatch,
    LayerBatch,
    LayerStack,
    SelfImpactParameters,
    ViscousDamping,
)
from swingleg_pin.pools import ModelPools
from swingleg_pin.reference import FourierSeries, gait_reference
from swingleg_pin.reference.batch import ReferenceBatch
from swingleg_pin.reference.gait import JointReference
from swingleg_pin.reference.spline import smooth_channels
from swingleg_pin.simulation import BatchMember, IntegratorOptions, simulate_batch

TOL_RAD = 1e-9


def _same(a, b) -> None:
    """Two results equal bit for bit."""
    for name in ("t", "q", "v", "tau", "tau_layers", "stop_torque", "penetration"):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    assert a.activations == b.activations
    assert a.events == b.events
    assert a.stats["rhs_evaluations"] == b.stats["rhs_evaluations"]


def _close(batch, scalar, tol: float = TOL_RAD) -> None:
    """A batch result equal to the scalar run of the same member."""
    assert batch.q.shape == scalar.q.shape
    assert np.abs(batch.q - scalar.q).max() <= tol
    assert np.abs(batch.v - scalar.v).max() <= 1e3 * tol
    assert np.abs(batch.tau - scalar.tau).max() <= 1e-6 * max(1.0, np.abs(scalar.tau).max())
    assert len(batch.activations) == len(scalar.activations)
    for (a0, a1), (b0, b1) in zip(batch.activations, scalar.activations, strict=True):
        assert abs(a0 - b0) < 1e-7 and abs(a1 - b1) < 1e-7
    assert np.array_equal(batch.stop_engaged, scalar.stop_engaged) or (
        np.mean(batch.stop_engaged != scalar.stop_engaged) < 1e-3
    )


@pytest.fixture(scope="module")
def tracking_grid() -> list[TrackingSetup]:
    """Cases A and B, compensated and not, stop engaged (3 deg) and clear (straight knee),
    plus model mismatch and a torque limit."""
    grid = [
        TrackingSetup(case=case, impact_compensation=comp, stop_deg=stop, strides=0.6)
        for case in ("A", "B")
        for comp in (True, False)
        for stop in (3.0, None)
    ]
    grid.append(TrackingSetup(case="A", mismatch=0.1, impact_compensation=False, strides=0.6))
    grid.append(TrackingSetup(case="A", torque_limit=0.5, strides=0.6))
    return grid


def test_tracking_grid_matches_scalar_runs(tracking_grid):
    for case in ("A", "B"):
        setups = [s for s in tracking_grid if s.case == case]
        runs = run_tracking_batch(setups)
        engaged = 0
        for setup, run in zip(setups, runs, strict=True):
            assert not isinstance(run, Exception), run
            single = run_tracking(setup)
            _close(run.result, single.result)
            engaged += bool(single.result.activations)
            a = run.summary["coordinates"]["knee"]
            b = single.summary["coordinates"]["knee"]
            assert abs(a["max_error"] - b["max_error"]) <= TOL_RAD
            assert abs(a["peak_torque"] - b["peak_torque"]) <= 1e-6 * b["peak_torque"]
            mine = np.array(run.summary["stop"]["activations_s"]).ravel()
            theirs = np.array(single.summary["stop"]["activations_s"]).ravel()
            assert mine.shape == theirs.shape and np.allclose(mine, theirs, atol=1e-7, rtol=0)
        assert 0 < engaged < len(setups)  # the grid mixes engaged and clear runs


def test_torque_limit_saturations_are_counted(tracking_grid):
    setup = tracking_grid[-1]
    (run,) = run_tracking_batch([setup])
    single = run_tracking(setup)
    assert single.result.stats["saturated_evaluations"] > 0
    assert run.result.stats["saturated_evaluations"] > 0
    assert np.abs(run.result.tau).max() <= 0.5 + 1e-12


def _passive_members(n: int = 4) -> list[BatchMember]:
    """Swings from rest at absolute angles; the fourth one's stop is out of reach (clear)."""
    leg = load_leg("fixed")
    far = load_leg("fixed", stop_angle=0.6)
    starts = [(0.3, -0.6), (0.6, 0.2), (0.1, -0.9), (0.3, 0.0), (0.2, 0.0)][:n]
    return [
        BatchMember(
            far if i == 3 else leg, None, 0.6, q0=leg.from_absolute(np.array(th)), v0=np.zeros(2)
        )
        for i, th in enumerate(starts)
    ]


def _tracking_member(stride: float, compensate: bool, k: float = 42.0) -> BatchMember:
    leg = load_leg("fixed", knee_stop=SelfImpactParameters(stiffness=k), stop_angle=-0.05)
    ref = gait_reference(leg, stride_s=stride, strides=0.5)
    ctl = ComputedTorque(leg, ref, TrackingGains.from_frequency(2), compensate_impact=compensate)
    return BatchMember(leg, ctl, ref.duration, ref)


def test_passive_swings_match_scalar_runs():
    members = _passive_members(5)
    batch = simulate_batch(members)
    engaged = 0
    for m, r in zip(members, batch.results(), strict=True):
        s = simulate(m.plant, None, m.duration, q0=m.q0, v0=m.v0)
        _close(r, s)
        engaged += bool(s.activations)
    assert 0 < engaged < len(members)


def test_results_do_not_depend_on_batch_size_or_order():
    members = _passive_members(4) + [
        _tracking_member(1.0, False),
        _tracking_member(1.2, True),
        _tracking_member(1.1, False, k=20.0),
    ]
    whole = simulate_batch(members).results()
    backwards = simulate_batch(members[::-1]).results()[::-1]
    for a, b in zip(whole, backwards, strict=True):
        _same(a, b)
    for j in (0, 4, 5):
        (alone,) = simulate_batch([members[j]]).results()
        _same(whole[j], alone)
    pair = simulate_batch([members[6], members[1]]).results()
    _same(whole[6], pair[0])
    _same(whole[1], pair[1])


def test_a_failing_member_drops_out_alone():
    members = _passive_members(3)
    members[1] = replace(members[1], options=IntegratorOptions(max_rhs_evaluations=40))
    members.append(replace(members[0], options=IntegratorOptions(state_bound=0.5)))
    seen = []
    batch = simulate_batch(members, progress=lambda done, failed, total: seen.append(failed))
    assert batch.failed == [1, 3]
    assert isinstance(batch.outcomes[1], WorkBudgetError)
    assert "fixed: the simulation" in str(batch.outcomes[1])
    assert isinstance(batch.outcomes[3], SimulationError)
    assert "diverged" in str(batch.outcomes[3])
    with pytest.raises(SimulationError):
        batch.result(3)
    with pytest.raises(SimulationError):
        batch.results()
    for j in (0, 2):
        m = members[j]
        _close(batch.result(j), simulate(m.plant, None, m.duration, q0=m.q0, v0=m.v0))
    # the scalar simulator fails the same members the same way
    for j in (1, 3):
        m = members[j]
        with pytest.raises(type(batch.outcomes[j])):
            simulate(m.plant, None, m.duration, q0=m.q0, v0=m.v0, options=m.options)
    assert seen[-1] == 2 and batch.stats["failed"] == 2


def test_a_sampled_controller_fault_fails_its_member_as_the_scalar_run_does():
    """Controllers whose arithmetic overflows at the first sample (t = 0) or at t = 0.3 s, and
    one returning NaN: each member fails alone with the scalar run's message, and numpy warns
    of nothing."""
    import warnings

    leg = load_leg("fixed")

    def overflowing(after):
        def controller(t, q, v, desired=None):
            return np.array([0.0, np.exp(1000.0 + q[1]) if t >= after else 0.0])

        return controller

    def nan_at(t, q, v, desired=None):
        return np.array([0.0, np.nan if t >= 0.3 else 0.0])

    start = dict(q0=np.zeros(2), v0=np.zeros(2), control_period=0.01)
    members = [
        BatchMember(leg, overflowing(0.0), 0.6, **start),
        BatchMember(leg, overflowing(0.3), 0.6, **start),
        BatchMember(leg, nan_at, 0.6, **start),
        BatchMember(leg, None, 0.6, **start),
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        batch = simulate_batch(members)
        assert batch.failed == [0, 1, 2]
        for j, m in enumerate(members[:3]):
            with pytest.raises(SimulationError) as scalar:
                simulate(m.plant, m.controller, m.duration, q0=m.q0, v0=m.v0, control_period=0.01)
            assert str(batch.outcomes[j]) == str(scalar.value)
    assert "controller failed at t = 0 s" in str(batch.outcomes[0])
    assert "controller failed at t = 0.3 s" in str(batch.outcomes[1])
    assert "torque is not finite at t = 0.3 s" in str(batch.outcomes[2])


def test_sampled_controller_and_mixed_models_match_scalar_runs():
    base = _tracking_member(1.1, False)
    sampled = replace(base, control_period=0.004)
    other_model = perturbed_leg(base.plant, 0.05)
    mismatched = ComputedTorque(
        other_model,
        base.reference,
        TrackingGains.from_frequency(2, 20.0),
        compensate_impact=False,
    )
    members = [base, sampled, replace(base, controller=mismatched), _passive_members(1)[0]]
    batch = simulate_batch(members)
    for m, r in zip(members, batch.results(), strict=True):
        s = simulate(
            m.plant, m.controller, m.duration, m.reference, m.q0, m.v0, None, None, m.control_period
        )
        _close(r, s)


@dataclass(frozen=True)
class HipSpring(ForceLayer):
    """A user layer without a batch method: a linear spring on the hip."""

    stiffness: float = 3.0
    name: str = "hip_spring"

    def add_torque(self, q, v, out):
        out[0] -= self.stiffness * q[0]

    def jacobians(self, q, v):
        jq = np.zeros((v.size, v.size))
        jq[0, 0] = -self.stiffness
        return jq, np.zeros_like(jq)


def test_layers_without_a_batch_method_fall_back_member_by_member():
    leg = load_leg("fixed")
    sprung = replace(leg, layers=[*leg.layers, HipSpring(), ViscousDamping((0, 1), (0.01, 0.02))])
    assert type(LayerStack([sprung.layers])._groups[1][0]) is LayerBatch
    members = [
        BatchMember(sprung, None, 0.5, q0=[0.2, -0.5], v0=[0.0, 0.0]),
        BatchMember(leg, None, 0.5, q0=[0.2, -0.5], v0=[0.0, 0.0]),
    ]
    batch = simulate_batch(members)
    for m, r in zip(members, batch.results(), strict=True):
        _close(r, simulate(m.plant, None, m.duration, q0=m.q0, v0=m.v0))
    assert not np.allclose(batch.result(0).q, batch.result(1).q)


def test_consensus_runs_in_a_batch_match_single_runs():
    setups = [
        ConsensusSetup(mode="relinearize", alpha=2.0, duration=0.6),
        ConsensusSetup(mode="exact", alpha=3.0, duration=0.6),
        ConsensusSetup(mode="linear", duration=0.6),
    ]
    runs = run_consensus_batch(setups)
    for setup, run in zip(setups, runs, strict=True):
        single = run_consensus(setup)
        assert np.abs(run.x - single.x).max() <= TOL_RAD
        assert np.abs(run.tau - single.tau).max() <= 1e-6 * np.abs(single.tau).max()


def test_stop_batch_matches_the_scalar_law(rng):
    stops = [
        KneeStop(1, 1.0, 0.0),
        KneeStop(1, -1.0, 0.1, SelfImpactParameters(stiffness=10.0, damping=0.5, sharpness=30.0)),
        KneeStop(0, 1.0, -0.05, SelfImpactParameters(switch="exact")),
        KneeStop(1, 1.0, 0.0, SelfImpactParameters(stiffness=0.0, damping=1.0)),
    ]
    batch = KneeStop.batch(stops)
    assert isinstance(batch, KneeStopBatch)
    q = rng.uniform(-2e-6, 2e-6, (400, 2)) + rng.choice([0.0, 0.1, -0.05], (400, 1))
    v = rng.uniform(-3.0, 3.0, (400, 2))
    members = rng.integers(0, len(stops), 400)
    out = np.zeros((400, 2))
    batch.add_torque(members, q, v, out)
    # torques are O(1-10) N m; far in the smooth law's tails (1e-15 N m) the last bits of
    # numpy's and math's tanh differ relatively by more than 1e-13: an absolute 1e-12 N m
    expected = np.array([stops[j].torque(q[r], v[r]) for r, j in enumerate(members.tolist())])
    assert np.allclose(out, expected, rtol=1e-13, atol=1e-12)
    assert np.count_nonzero(expected) > 50
    forces = batch.force(members, q, v)
    assert np.allclose(
        forces,
        [stops[j].stop_torque(q[r], v[r]) for r, j in enumerate(members.tolist())],
        rtol=1e-13,
        atol=1e-12,
    )


def test_reference_batch_matches_each_reference(rng):
    leg = load_leg("movable")
    refs: list[JointReference | None] = [gait_reference(leg, stride_s=s) for s in (0.9, 1.3)]
    t = np.linspace(0.0, 2.0, 60)
    spline = smooth_channels(t, np.vstack([np.sin(t + i) for i in range(4)]))
    refs.append(JointReference(spline, np.array([1.1, 0.0, 0.0, 0.0]), refs[0].names, 2.0))
    refs.append(None)
    # a series longer than the polynomial route takes: evaluated member by member
    long = FourierSeries(
        1.2, rng.normal(size=4), rng.normal(size=(4, 20)), rng.normal(size=(4, 20))
    )
    refs.append(JointReference(long, np.zeros(4), refs[0].names, 1.2))
    batch = ReferenceBatch(refs, 4)
    assert batch.kind.tolist() == [1, 1, 2, 0, 2]
    members = np.array([0, 1, 2, 3, 2, 0, 4])
    times = np.array([0.1, 0.77, 0.5, 0.3, 1.9, 1.4, 0.8])
    q, v, a = batch.evaluate(members, times)
    for r, j in enumerate(members.tolist()):
        ref = refs[j]
        want = ref.evaluate(times[r]) if ref is not None else (np.zeros(4),) * 3
        for got, exp in zip((q[r], v[r], a[r]), want, strict=True):
            assert np.allclose(got, exp, rtol=1e-12, atol=1e-12)
    knee = ReferenceBatch(refs, 4, coordinate=np.array([3, 3, 3, 3, 3]))
    qk, vk, _ = knee.evaluate(members, times)
    assert np.allclose(qk[:, 0], q[:, 3], atol=1e-12) and np.allclose(vk[:, 0], v[:, 3], atol=1e-12)


def test_pools_group_equal_models_and_compute_per_column(rng):
    a, b = load_leg("fixed"), load_leg("fixed")
    c = perturbed_leg(a, 0.2)
    pools = ModelPools([a.model, b.model, c.model, a.model])
    assert len(pools.pools) == 2 and pools.group.tolist() == [0, 0, 1, 0]
    members = np.array([0, 2, 3, 2])
    q, v, tau = (rng.standard_normal((4, 2)) for _ in range(3))
    acc = pools.aba(members, q, v, tau)
    legs = [a, b, c, a]
    for r, j in enumerate(members.tolist()):
        exp = legs[j].forward_dynamics(q[r], v[r], tau[r], layers=False)
        assert np.allclose(acc[r], exp, rtol=1e-12, atol=1e-12)
    one = pools.rnea(members[:1], q[:1], v[:1], tau[:1])
    assert one.shape == (1, 2)


def test_computed_torque_batch_matches_the_controller(rng):
    leg = load_leg("fixed")
    ref = gait_reference(leg)
    ctls = [
        ComputedTorque(leg, ref, TrackingGains.from_frequency(2, w), compensate_impact=comp)
        for w, comp in ((30.0, True), (10.0, False))
    ]
    batch = ComputedTorqueBatch(ctls)
    q, v = rng.uniform(-0.3, 0.3, (2, 2)), rng.uniform(-1, 1, (2, 2))
    q[0, 1] = 0.001  # the first one inside its stop
    desired = [np.array(x) for x in zip(ref.evaluate(0.2), ref.evaluate(0.4), strict=True)]
    tau = batch.torque(np.array([0, 1]), q, v, tuple(np.array(d) for d in desired))
    for r in range(2):
        exp = ctls[r](0.0, q[r], v[r], tuple(d[r] for d in desired))
        assert np.allclose(tau[r], exp, rtol=1e-12, atol=1e-12)


def test_bad_batches_are_refused_naming_the_member():
    leg = load_leg("fixed")
    with pytest.raises(InvalidParameterError, match="at least one member"):
        simulate_batch([])
    with pytest.raises(InvalidParameterError, match="batch member 1"):
        simulate_batch([BatchMember(leg, None, 0.5), BatchMember(leg, None, -1.0)])
    with pytest.raises(InvalidParameterError, match="batch member 1.*nv = 4"):
        simulate_batch([BatchMember(leg, None, 0.5), BatchMember(load_leg("movable"), None, 0.5)])
    with pytest.raises(InvalidParameterError, match="threads"):
        simulate_batch([BatchMember(leg, None, 0.5)], threads=0)


def test_members_with_limit_stops_locate_them_as_their_scalar_runs_do():
    limited = load_leg("fixed", limit_stops=True)
    plain = load_leg("fixed")
    members = [BatchMember(limited, None, 0.4, q0=[1.2, -0.3], v0=[6.0, 0.0]),
               BatchMember(plain, None, 0.4, q0=[0.3, -0.6], v0=[0.0, 0.0])]  # fmt: skip
    batch = simulate_batch(members)
    assert batch.stats["scalar_members"] == 1
    alone = simulate(limited, None, 0.4, q0=[1.2, -0.3], v0=[6.0, 0.0])
    first = batch.result(0)
    np.testing.assert_array_equal(first.q, alone.q)  # the scalar run itself
    assert first.stop_contacts == alone.stop_contacts and first.stop_contacts["hip:upper"]
    assert batch.result(1).stop_contacts == {"knee_stop": batch.result(1).activations}


@pytest.mark.parametrize("switch", ["exact", "smooth"])
def test_every_contact_of_a_bouncing_knee_is_timed_as_the_scalar_run_times_it(switch):
    """A lightly damped knee stop that the swing hits again and again (5 and 6 contacts in
    3 s): every engagement and release of each batch member (not the first alone) at the
    scalar run's time within 1e-8 s (the two integrations' own steps differ; their states
    agree to about 1e-8 rad)."""
    leg = load_leg("fixed", knee_stop=SelfImpactParameters(stiffness=42.0, damping=0.3,
                                                            switch=switch))  # fmt: skip
    members = [BatchMember(leg, None, 3.0, q0=[0.9, 0.0], v0=[0.0, 3.0]),
               BatchMember(leg, None, 3.0, q0=[0.6, -0.2], v0=[-2.0, 4.0])]  # fmt: skip
    batch = simulate_batch(members)
    for j, m in enumerate(members):
        alone = simulate(leg, None, 3.0, q0=m.q0, v0=m.v0)
        events = np.array(batch.result(j).activations)
        assert len(alone.activations) >= 5 and events.shape == (len(alone.activations), 2)
        np.testing.assert_allclose(events, np.array(alone.activations), rtol=0, atol=1e-8)
        # the event logs too: each engagement and release, labelled, at the scalar's times
        mine, theirs = batch.result(j).events, alone.events
        assert [k for _, k in mine] == [k for _, k in theirs]
        assert {k for _, k in mine} == {"engage", "release"}
        np.testing.assert_allclose([t for t, _ in mine], [t for t, _ in theirs], atol=1e-8)
        assert batch.result(j).stats["events"] == len(theirs) == alone.stats["events"]


def test_with_no_landings_left_every_event_is_interpolated_as_the_scalar_run_does(monkeypatch):
    """With its landings used up (none allowed here) a step that crosses the stop's surface is
    kept and the event put on its interpolant, by the batch as by the scalar integrator: each
    member's engagements and releases at the scalar run's times (1e-8 s), its final state as
    the scalar's (1e-7), and the run not the one that lands on its events (which redoes its
    steps, so its states differ)."""
    import swingleg_pin.simulation.batch.events as batch_events
    import swingleg_pin.simulation.integrator as integrator

    leg = load_leg("fixed", knee_stop=SelfImpactParameters(stiffness=42.0, damping=0.3,
                                                            switch="exact"))  # fmt: skip
    from swingleg_pin.simulation.records import IntegratorOptions

    fine = IntegratorOptions(output_dt=1e-4)  # samples inside the steps that cross
    members = [
        BatchMember(leg, None, 3.0, q0=[0.9, 0.0], v0=[0.0, 3.0], options=fine),
        BatchMember(leg, None, 3.0, q0=[0.6, -0.2], v0=[-2.0, 4.0], options=fine),
    ]
    landed = simulate_batch(members)
    monkeypatch.setattr(batch_events, "_MAX_LANDINGS", 0)
    monkeypatch.setattr(integrator, "_MAX_LANDINGS", 0)
    batch = simulate_batch(members)
    for j, m in enumerate(members):
        alone = simulate(leg, None, 3.0, q0=m.q0, v0=m.v0, options=fine)
        mine, theirs = batch.result(j).events, alone.events
        assert len(theirs) >= 5 and [k for _, k in mine] == [k for _, k in theirs]
        np.testing.assert_allclose([t for t, _ in mine], [t for t, _ in theirs], atol=1e-8)
        np.testing.assert_allclose(batch.result(j).q[-1], alone.q[-1], atol=1e-7)
        np.testing.assert_allclose(batch.result(j).q, alone.q, atol=1e-7)  # every sample
        steps = batch.result(j).stats["accepted_steps"]
        assert steps != landed.result(j).stats["accepted_steps"]


def _check_slopes(monkeypatch) -> dict[str, int]:
    """Wrap the events' ``x -> (g, dg/dx)`` on each step's interpolant: at fractions along
    the step, the slope against central differences of ``g`` (where ``g`` is smooth there:
    the one-sided differences agree), counting the points checked with and without the
    knee's desired motion (error coordinates)."""
    from swingleg_pin.simulation.batch.events import LockstepEvents

    checked = {"plain": 0, "refs": 0}
    original = LockstepEvents._switching_on_steps

    def wrapped(self, rows, t0, y, h, Q):
        g_slope = original(self, rows, t0, y, h, Q)

        def five_point(at: np.ndarray, eps: float) -> np.ndarray:
            """Exact for a quartic in ``x`` (the interpolant's; in error coordinates, nearly)."""
            p1, p2 = g_slope(at + eps)[0], g_slope(at + 2 * eps)[0]
            m1, m2 = g_slope(at - eps)[0], g_slope(at - 2 * eps)[0]
            return (m2 - 8 * m1 + 8 * p1 - p2) / (12 * eps)

        for x in (0.1, 0.35, 0.6, 0.85):
            at = np.full(rows.size, x)
            g, slope = g_slope(at)
            wide, narrow = five_point(at, 0.04), five_point(at, 0.02)
            scale = np.abs(slope) + 1e-12
            # the two agree where no branch switch lies within 0.08 of x
            # (on steps of 1e-5 s or more: a landing's last steps of 1e-12 s change g by
            # its round-off)
            smooth = (np.abs(wide - narrow) <= 1e-6 * scale + 1e-13) & (h >= 1e-5)
            bound = 1e-6 * scale + 1e-13
            bad = smooth & (np.abs(slope - narrow) > bound)
            assert not bad.any(), (self.knee_refs.any, slope[bad], narrow[bad], h[bad], x)
            checked["refs" if self.knee_refs.any else "plain"] += int(smooth.sum())
        return g_slope

    monkeypatch.setattr(LockstepEvents, "_switching_on_steps", wrapped)
    return checked


def test_the_event_search_slopes_are_the_switching_functions_derivative(monkeypatch,
                                                                       tracking_grid):  # fmt: skip
    """The Newton slope the event search uses (the interpolant's derivative through the
    stop's law, both of its branches, and the knee's desired rate and acceleration in error
    coordinates) is ``dg/dx`` of the function it searches: central differences, 1e-5."""
    checked = _check_slopes(monkeypatch)
    leg = load_leg("fixed", knee_stop=SelfImpactParameters(stiffness=42.0, damping=0.3,
                                                            switch="exact"))  # fmt: skip
    damper = load_leg("fixed", knee_stop=SelfImpactParameters(stiffness=0.0, damping=2.0,
                                                               switch="exact"))  # fmt: skip
    simulate_batch([BatchMember(leg, None, 3.0, q0=[0.9, 0.0], v0=[0.0, 3.0]),
                    BatchMember(leg, None, 3.0, q0=[0.6, -0.2], v0=[-2.0, 4.0]),
                    BatchMember(damper, None, 1.0, q0=[0.9, 0.0], v0=[0.0, 3.0])])  # fmt: skip
    run_tracking_batch([s for s in tracking_grid if s.case == "A"])
    assert checked["plain"] >= 20 and checked["refs"] >= 10, checked


def test_output_samples_inside_the_steps_that_land_on_events_are_the_scalars() -> None:
    """On a fine output grid (every 0.1 ms) samples fall inside the steps redone to end on
    each stop event and inside the event's own step: they are filled from those steps'
    interpolants, as the scalar run fills them (1e-7 rad)."""
    from swingleg_pin.simulation.records import IntegratorOptions

    leg = load_leg("fixed", knee_stop=SelfImpactParameters(stiffness=42.0, damping=0.3,
                                                            switch="exact"))  # fmt: skip
    opts = IntegratorOptions(output_dt=1e-4)
    m = BatchMember(leg, None, 1.5, q0=[0.9, 0.0], v0=[0.0, 3.0], options=opts)
    batch = simulate_batch([m]).result(0)
    alone = simulate(leg, None, 1.5, q0=m.q0, v0=m.v0, options=opts)
    assert len(alone.events) >= 3 and batch.q.shape == alone.q.shape
    np.testing.assert_allclose(batch.q, alone.q, atol=1e-7)
    np.testing.assert_allclose(batch.v, alone.v, atol=1e-6)
