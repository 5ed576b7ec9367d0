"""The powered simplest walker (issue 29, section 1; Kuo 2002) against hand-derived
equations: the push-off-plus-heel-strike transition from the hip mass's momentum, the
energy balance over a cycle, the passive gait at P = 0, the step on a slope as energy
says, and the step map's Jacobian against central differences."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.forces import JointSpring
from swingleg_pin.walking.cycles import find_cycles, newton
from swingleg_pin.walking.models import WalkerParameters
from swingleg_pin.walking.powered import PoweredParameters, PoweredSimplestWalker
from swingleg_pin.walking.walker import step_map
from swingleg_pin.walking.walkers import models_for

G = 9.81
#: Energy balances to 1e-9 need the fixed point closer than Newton's default 1e-9.
TIGHT = 1e-12


def _tight(walker, cycle):
    """The gait polished to ``TIGHT``."""
    polished = newton(walker, cycle.z, tolerance=TIGHT)
    assert polished is not None
    return polished


def _shortest(cycles):
    """Of a sprung walker's gaits, Kuo's (the fastest steps): others keep the swing foot
    through the ground for half the step (scuffing ignored, as in Garcia's), and may sit
    next to the border where the stance leg passes the normal (docs/walking.md)."""
    return min(cycles, key=lambda c: c.step_periods_s[0])


@pytest.fixture(scope="module")
def level_gait():
    """Kuo's walker on level ground, P = 0.06, no spring: the walker and its gait."""
    walker = models_for(PoweredParameters(push_off=0.06), 0.0)
    return walker, find_cycles(walker)[0]


def _kuo_transition(x_minus: np.ndarray, push: float, length: float) -> np.ndarray:
    """The push-off and heel strike of a point hip mass on massless legs (feet of no mass),
    written out from the hip's momentum: the push adds ``P sqrt(g l)`` to the hip's
    velocity along the trailing leg; the plastic heel strike removes the hip's velocity
    along the new stance leg; the trailing foot's velocity across its leg stays zero (a
    massless leg carries force only along itself), which gives the new swing rate."""
    t1, t2, w1, _ = x_minus
    a1, a2 = t1, t1 + t2  # the legs' absolute angles (models.py's convention)
    v = length * w1 * np.array([math.cos(a1), -math.sin(a1)])  # the hip's velocity
    v = v + push * math.sqrt(G * length) * np.array([math.sin(a1), math.cos(a1)])
    u2 = np.array([math.sin(a2), math.cos(a2)])  # new stance leg, foot to hip
    v = v - (v @ u2) * u2
    stance_rate = v @ np.array([math.cos(a2), -math.sin(a2)]) / length
    trailing_rate = v @ np.array([math.cos(a1), -math.sin(a1)]) / length
    return np.array([a2, a1 - a2, stance_rate, trailing_rate - stance_rate])


@pytest.mark.parametrize("push", [0.0, 0.03, 0.2])
def test_push_off_and_heel_strike_equal_the_hip_momentum_by_hand(push) -> None:
    """The models' transition (feet of 1e-10 the hip's mass) against
    :func:`_kuo_transition` to 1e-9, and Kuo's ``theta1'+ = cos(2 alpha) theta1'- +
    sin(2 alpha) P`` (his units) to the same."""
    walker = PoweredSimplestWalker(PoweredParameters(push_off=push, mass_ratio=1e-10), 0.0)
    for alpha, rate, swing in ((0.2, 1.1, -0.3), (0.35, 0.7, 0.4), (0.1, 1.6, -1.2)):
        x_minus = np.array([alpha, -2 * alpha, rate, swing])
        hit = walker.heel_strike(x_minus)
        np.testing.assert_allclose(hit.x_plus, _kuo_transition(x_minus, push, 1.0), atol=1e-9)
        kuo = math.cos(2 * alpha) * rate / math.sqrt(G) + math.sin(2 * alpha) * push
        assert hit.x_plus[2] / math.sqrt(G) == pytest.approx(kuo, abs=1e-9)
        # the push-off's work: P^2 M g l / 2 (the push is across the hip's velocity)
        assert hit.work == pytest.approx(0.5 * push**2 * G, rel=1e-9, abs=1e-15)


def test_push_off_work_equals_heel_strike_loss_over_a_cycle(level_gait) -> None:
    """On level ground nothing else puts energy in or takes it out: over a period-one gait
    the push-off's work equals the heel strike's loss (1e-9 relative), with a hip spring
    too (its energy returns over the cycle); the cost of transport is the work over the
    weight times the step (Kuo's P^2 / 2 over the step in leg lengths as the feet vanish)."""
    walker, cycle = level_gait
    spring = models_for(PoweredParameters(push_off=0.06, hip_spring=5.0), 0.0)
    for w, c in ((walker, cycle), (spring, _shortest(find_cycles(spring)))):
        c = _tight(w, c)
        work, lost = c.energy_per_step()
        assert work["push_off"] == pytest.approx(lost["heel"], rel=1e-9)
        row = c.as_dict(w)
        d = row["step_length_m"]
        assert row["cost_of_transport"] == pytest.approx(
            work["push_off"] / (w.parameters.total_mass * G * d), rel=1e-12
        )
    assert cycle.as_dict(walker)["cost_of_transport"] == pytest.approx(
        0.5 * 0.06**2 / cycle.as_dict(walker)["step_length_m"], rel=1e-5
    )


def test_the_hip_spring_is_kuos_swing_stiffness() -> None:
    """``k = K beta M g l``: the stance model's hip torque is ``-k theta2`` and its energy
    ``k theta2^2 / 2`` (the walker's energy includes it)."""
    p = PoweredParameters(push_off=0.06, hip_spring=4.0, mass_ratio=1e-3, hip_mass=2.0,
                          leg_length=0.8)  # fmt: skip
    walker = PoweredSimplestWalker(p, 0.0)
    k = 4.0 * 1e-3 * 2.0 * G * 0.8
    assert p.hip_stiffness == pytest.approx(k, rel=1e-15)
    springs = [la for la in walker.leg.layers if isinstance(la, JointSpring)]
    assert len(springs) == 1 and springs[0].index == 1
    x = np.array([0.1, -0.3, 0.5, 0.2])
    passive = models_for(p.passive(), 0.0)
    assert walker.energy(x) - passive.energy(x) == pytest.approx(0.5 * k * 0.09, rel=1e-12)
    assert walker.leg.layer_torque(x[:2], x[2:])[1] == pytest.approx(-k * -0.3, rel=1e-15)


def test_no_push_off_on_a_slope_is_the_passive_walker() -> None:
    """P = 0, K = 0 at Garcia's 0.009 rad: the same gait as the passive simplest walker
    (1e-12) and a zero cost of transport."""
    passive = models_for(WalkerParameters(kind="simplest", hip_mass=1.0), 0.009)
    powered = models_for(PoweredParameters(push_off=0.0), 0.009)
    a, b = find_cycles(passive)[0], find_cycles(powered)[0]
    np.testing.assert_allclose(b.z, a.z, atol=1e-12)
    assert b.step_periods_s[0] == pytest.approx(a.step_periods_s[0], abs=1e-12)
    assert b.as_dict(powered)["cost_of_transport"] == 0.0


def test_a_push_off_on_a_slope_lengthens_the_step_as_energy_says() -> None:
    """On Garcia's slope a push-off puts energy in at each step: over a period-one gait
    the push-off's work plus gravity's (the weight times the drop, ``d sin(slope)``)
    equals the heel strike's loss (1e-9 relative), and since that loss grows with the
    step the step lengthens with the push."""
    slope = 0.009
    lengths = []
    for push in (0.0, 0.005, 0.01, 0.02):
        p = PoweredParameters(push_off=push)
        walker = models_for(p, slope)
        c = _tight(walker, find_cycles(walker)[0])
        row = c.as_dict(walker)
        work, lost = c.energy_per_step()
        gravity = p.total_mass * G * row["step_length_m"] * math.sin(slope)
        assert work.get("push_off", 0.0) + gravity == pytest.approx(lost["heel"], rel=1e-9)
        lengths.append(row["step_length_m"])
    assert np.all(np.diff(lengths) > 0.0)


def _central(fn, z, steps):
    return np.column_stack([(fn(z + e) - fn(z - e)) / (2 * e[j])
                            for j, e in enumerate(np.diag(steps))])  # fmt: skip


@pytest.mark.parametrize("spring", [0.0, 5.0])
def test_powered_step_map_jacobian_equals_central_differences(spring) -> None:
    """The exact Jacobian (the push-off's ``d(M^-1 b)/dq`` included) against central
    differences of the map (steps 1e-5 of each coordinate's size, as for the passive
    walkers), at the level-ground gait."""
    walker = models_for(PoweredParameters(push_off=0.06, hip_spring=spring), 0.0)
    z = _shortest(find_cycles(walker)).z
    jac = step_map(walker, z, True).jacobian
    fd = _central(lambda y: step_map(walker, y).z_plus, z, 1e-5 * np.maximum(np.abs(z), 0.05))
    np.testing.assert_allclose(jac, fd, atol=1e-5 * np.abs(fd).max())


def test_push_off_jacobian_equals_differences_of_the_impulse() -> None:
    """``dv'/dq`` of the applied impulse against central differences (step 1e-6: algebraic)."""
    walker = PoweredSimplestWalker(PoweredParameters(push_off=0.1, mass_ratio=0.05), 0.0)
    impact = walker.heel_strike
    q, v = impact.floating_state(np.array([0.25, -0.5, 1.1, -0.4]))
    b, db = impact.generalized_push(q)
    exact = impact.impulse.applied(q, v, b, db).dv_dq

    def after(qq):
        bb, _ = impact.generalized_push(qq)
        return impact.impulse.applied(qq, v, bb).v_after

    np.testing.assert_allclose(exact, _central(after, q, np.full(4, 1e-6)), atol=1e-8)


def test_a_batch_of_powered_steps_equals_the_steps_one_by_one(level_gait) -> None:
    walker, cycle = level_gait
    rng = np.random.default_rng(7)
    X = (cycle.z + rng.normal(scale=[0.02, 0.1, 0.3], size=(16, 3))) @ walker.embedding.T
    batch = walker.step_batch(X)
    alone = [walker.step(x) for x in X]
    assert batch.outcome == [r.outcome for r in alone]
    assert "step" in batch.outcome
    for j, r in enumerate(alone):
        if r.outcome == "step":
            np.testing.assert_allclose(batch.x_plus[j], r.impact.x_plus, atol=1e-7)


def test_powered_parameters_refuse_bad_values() -> None:
    for bad in ({"push_off": -0.1}, {"push_off": math.nan}, {"hip_spring": -1.0},
                {"push_off": 20.0}, {"mass_ratio": 0.0}):  # fmt: skip
        with pytest.raises(InvalidParameterError):
            PoweredParameters(**bad)


def _walk(tmp_path, capsys, *args: str) -> tuple[int, list[str]]:
    from swingleg_pin.cli import main

    code = main(["walk", *args, "--no-figures", "--out", str(tmp_path / "w")])
    return code, capsys.readouterr().err.strip().splitlines()


def test_walk_command_on_level_ground_reports_the_cost_of_transport(tmp_path, capsys) -> None:
    code, err = _walk(tmp_path, capsys, "--model", "simplest", "--slope-deg", "0",
                      "--push-off", "0.06")  # fmt: skip
    assert code == 0, err
    summary = json.loads((tmp_path / "w" / "summary.json").read_text())
    c = summary["cycle"]
    assert summary["parameters"]["push_off"] == 0.06
    assert c["stable"] and c["cost_of_transport"] > 0
    assert c["work_per_step_J"]["push_off"] == pytest.approx(
        c["energy_lost_per_step_J"]["heel"], rel=1e-9
    )


@pytest.mark.parametrize(
    "args, message",
    [
        (("--model", "simplest", "--slope-deg", "0"), "--slope-deg must be > 0 deg"),
        (("--model", "compass", "--slope-deg", "1", "--push-off", "0.1"),
         "--push-off applies to --model simplest"),
        (("--model", "simplest", "--slope-deg", "1", "--push-off", "-0.1"),
         "--push-off must be >= 0"),
        (("--model", "simplest", "--slope-deg", "-1", "--push-off", "0.1"),
         "--slope-deg must be > 0 deg"),
        (("--model", "simplest", "--slope-deg", "0", "--hip-spring", "2"),
         "--slope-deg must be > 0 deg"),
    ],
)  # fmt: skip
def test_walk_command_refuses_what_a_powered_walker_cannot_do(tmp_path, capsys, args,
                                                              message) -> None:  # fmt: skip
    code, err = _walk(tmp_path, capsys, *args)
    assert code == 2
    assert len(err) == 1 and message in err[0], err
    assert not (tmp_path / "w").exists()


def test_continuation_in_the_push_off_finds_its_period_doubling() -> None:
    """The gait followed over Kuo's push-off on level ground: each point is the fixed point
    Newton finds afresh there (1e-9), and stability is lost where a multiplier crosses -1:
    a period doubling, bisected (|lambda| = 1 within 1e-4 at the boundary, stable below it,
    unstable above)."""
    from swingleg_pin.walking.cycles import parameter_continuation

    def build(push: float):
        return models_for(PoweredParameters(push_off=push), 0.0)

    start = find_cycles(build(0.1))[0]
    points, boundary = parameter_continuation(build, [0.1, 0.12, 0.14, 0.16], start.z)
    assert [c is not None for _, c in points] == [True] * 4
    for value, c in points[1:]:
        fresh = newton(build(value), c.z + 1e-4)
        np.testing.assert_allclose(fresh.z, c.z, atol=1e-9)
    assert boundary is not None and boundary["bisected"] and boundary["kind"] == "period-doubling"
    at = boundary["value"]
    assert 0.12 < at < 0.14
    lo, hi = boundary["bracket"]
    below, above = newton(build(lo), points[1][1].z), newton(build(hi), points[2][1].z)
    assert below.stable and not above.stable
    assert abs(complex(*boundary["multiplier"])) == pytest.approx(1.0, abs=1e-4)
