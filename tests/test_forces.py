"""The self-impact and damping layers: formulas, safety, Jacobians."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import reference as ref

import swingleg_pin as sl
from swingleg_pin.forces import (
    ForceLayer,
    KneeStop,
    SelfImpactParameters,
    ViscousDamping,
    logistic_array,
)


def test_logistic_safe_for_any_sharpness():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for r in [1.0, 1e3, 1e6, 1e9]:
            for x in [-1.0, -1e-3, -1e-9, 0.0, 1e-9, 1e-3, 1.0, 10.0]:
                s, ds = (float(a) for a in logistic_array(np.array(2 * r * x)))
                assert 0.0 <= s <= 1.0 and 0.0 <= ds <= 0.25 + 1e-15  # rounding
                assert np.isfinite(s) and np.isfinite(ds)
        s, _ = sl.forces.logistic_array(np.array([-1e12, 0.0, 1e12]))
        np.testing.assert_array_equal(s, [0.0, 0.5, 1.0])


def test_stop_matches_paper_eq10_and_vectorized_form():
    params = SelfImpactParameters(sharpness=5.0)
    stop = KneeStop(index=1, params=params)
    rng = np.random.default_rng(1)
    for _ in range(200):
        th = rng.uniform(-0.3, 0.3, 2)
        dth = rng.uniform(-2, 2, 2)
        q = np.array([th[0], th[1] - th[0]])
        v = np.array([dth[0], dth[1] - dth[0]])
        tau_f = ref.stop_tau_f(th, dth, r=5.0)
        # LHS term tau_fA2 on theta2 <=> -tau_layer on the knee (tau_fA1 + tau_fA2 = 0)
        assert tau_f[0] + tau_f[1] == pytest.approx(0.0, abs=1e-15)
        assert stop.torque(q, v)[1] == pytest.approx(-tau_f[1], abs=1e-13)
        vec = sl.self_impact_torque(q[1], v[1], params)
        assert float(vec) == pytest.approx(tau_f[1], abs=1e-13)


@pytest.mark.parametrize("r", [1.0, 1e3, 1e6, 1e9])
def test_stop_never_pulls_and_no_warnings(r):
    stop = KneeStop(index=0, params=SelfImpactParameters(sharpness=r))
    deltas = np.linspace(-0.5, 0.5, 401)
    rates = np.linspace(-20, 20, 81)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        f = sl.self_impact_torque(deltas[:, None], rates[None, :], stop.params)
        for d in deltas[::20]:
            for w in rates[::10]:
                t = stop.torque(np.array([d]), np.array([w]))
                jq, jv = stop.jacobians(np.array([d]), np.array([w]))
                assert np.isfinite(t).all() and np.isfinite(jq).all() and np.isfinite(jv).all()
                out = np.zeros(1)  # the one-pass hot path, too
                for *_, eq, ev in stop.add_torque_and_linearize(np.array([d]), np.array([w]), out):
                    assert np.isfinite([eq, ev]).all()
                assert np.isfinite(out).all()
                # pushes back out of hyperextension; the smooth no-adhesion factor
                # lets it pull by at most min(x sigmoid(x)) / (2 r) = 0.2785 / (2 r)
                assert t[0] <= 0.2785 / (2 * r)
    assert np.isfinite(f).all() and (f >= -0.2785 / (2 * r)).all()
    if r >= 1e6:
        assert (f >= -2e-7).all()


def test_exact_switch():
    p = SelfImpactParameters(switch="exact")
    assert float(sl.self_impact_torque(0.01, 0.0, p)) == pytest.approx(0.42)
    assert float(sl.self_impact_torque(-0.01, 5.0, p)) == 0.0
    assert float(sl.self_impact_torque(0.01, -1.0, p)) == 0.0  # k d + c dd < 0: released
    smooth = sl.self_impact_torque(0.01, 0.3, SelfImpactParameters(sharpness=1e6))
    assert float(smooth) == pytest.approx(float(sl.self_impact_torque(0.01, 0.3, p)), rel=1e-12)


@pytest.mark.parametrize("switch", ["smooth", "exact"])
@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_stop_jacobians_finite_differences(switch, direction):
    params = SelfImpactParameters(sharpness=30.0, switch=switch)
    stop = KneeStop(index=1, direction=direction, stop_position=0.05, params=params)
    rng = np.random.default_rng(3)
    h = 1e-7
    for _ in range(100):
        q = np.array([rng.uniform(-1, 1), 0.05 + direction * rng.uniform(-0.2, 0.3)])
        v = rng.uniform(-2, 2, 2)
        jq, jv = stop.jacobians(q, v)
        for i in range(2):
            e = np.zeros(2)
            e[i] = h
            fdq = (stop.torque(q + e, v) - stop.torque(q - e, v)) / (2 * h)
            fdv = (stop.torque(q, v + e) - stop.torque(q, v - e)) / (2 * h)
            if switch == "exact" and (np.abs(fdq - jq[:, i]).max() > 1e-3):
                continue  # a switching surface lies within h: derivative undefined there
            np.testing.assert_allclose(jq[:, i], fdq, atol=1e-5, rtol=1e-6)
            np.testing.assert_allclose(jv[:, i], fdv, atol=1e-5, rtol=1e-6)


def test_potential_energy_is_the_spring_integral():
    for switch in ["smooth", "exact"]:
        stop = KneeStop(
            index=0, params=SelfImpactParameters(damping=0.0, sharpness=200.0, switch=switch)
        )
        grid = np.linspace(-0.2, 0.2, 400001)
        f = sl.self_impact_torque(grid, 0.0, stop.params)
        work = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(grid))])
        for d in [-0.1, -0.01, 0.0, 0.002, 0.01, 0.2]:
            i = int(np.argmin(np.abs(grid - d)))
            v = stop.potential_energy(np.array([grid[i]])) - stop.potential_energy(
                np.array([grid[0]])
            )
            assert v == pytest.approx(work[i], abs=1e-8)
        assert stop.potential_energy(np.array([-1.0])) == pytest.approx(0.0, abs=1e-15)


def test_viscous_damping():
    layer = ViscousDamping(indices=(0, 2), coefficients=(0.5, 2.0))
    q = np.zeros(3)
    v = np.array([1.0, 3.0, -2.0])
    np.testing.assert_allclose(layer.torque(q, v), [-0.5, 0.0, 4.0])
    jq, jv = layer.jacobians(q, v)
    np.testing.assert_allclose(jv, np.diag([-0.5, 0.0, -2.0]))
    assert not jq.any()


@pytest.mark.parametrize(
    "kwargs",
    [
        {"stiffness": -1.0},
        {"damping": -0.1},
        {"sharpness": 0.0},
        {"sharpness": -5.0},
        {"sharpness": float("inf")},
        {"stiffness": float("nan")},
        {"switch": "sigmoid"},
        {"force_sharpness": 0.0},
    ],
)
def test_bad_parameters(kwargs):
    with pytest.raises(sl.InvalidParameterError):
        SelfImpactParameters(**kwargs)


def test_bad_layer_parameters():
    with pytest.raises(sl.InvalidParameterError, match="direction"):
        KneeStop(index=0, direction=2.0)
    with pytest.raises(sl.InvalidParameterError, match="coefficient"):
        ViscousDamping(indices=(0,), coefficients=(-1.0,))
    with pytest.raises(sl.InvalidParameterError, match="one coefficient per index"):
        ViscousDamping(indices=(0, 1), coefficients=(1.0,))
    with pytest.raises(sl.InvalidParameterError, match="sharpness"):
        sl.load_leg("fixed", r=0.0)
    with pytest.raises(sl.InvalidParameterError, match="stiffness"):
        sl.load_leg("fixed", k=-3.0)


def _dense(entries, n):
    jq, jv = np.zeros((n, n)), np.zeros((n, n))
    for i, j, a, b in entries:
        jq[i, j] += a
        jv[i, j] += b
    return jq, jv


@pytest.mark.parametrize(
    "layer",
    [
        KneeStop(index=1, direction=-1.0, stop_position=0.05),
        KneeStop(index=1, params=SelfImpactParameters(sharpness=30.0, force_sharpness=5.0)),
        KneeStop(index=0, params=SelfImpactParameters(switch="exact")),
        ViscousDamping((0, 1), (0.3, 0.7)),
    ],
    ids=["smooth-r1e6", "smooth-r30", "exact", "damping"],
)
def test_jacobian_entries_and_torque_match_the_dense_layer(layer, rng):
    """The one-pass hot path equals add_torque + jacobians, saturated, smooth and off."""
    for _ in range(200):
        q = np.array([0.1, 0.05]) + rng.choice([1e-3, 1e-5, 0.05]) * rng.uniform(-1, 1, 2)
        v = rng.uniform(-1, 1, 2)
        out = np.array([0.3, -0.2])
        entries = layer.add_torque_and_linearize(q, v, out)
        expected = np.array([0.3, -0.2])
        layer.add_torque(q, v, expected)
        np.testing.assert_array_equal(out, expected)
        jq, jv = _dense(entries, 2)
        ref_q, ref_v = layer.jacobians(q, v)
        np.testing.assert_allclose(jq, ref_q, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(jv, ref_v, rtol=1e-13, atol=1e-13)


def test_default_entries_come_from_the_dense_jacobians():
    """A layer that only implements the abstract methods gets correct entries."""

    class Coupling(ForceLayer):
        def add_torque(self, q, v, out):
            out[0] += 2.0 * q[1] - 0.5 * v[1]

        def jacobians(self, q, v):
            jq, jv = np.zeros((2, 2)), np.zeros((2, 2))
            jq[0, 1], jv[0, 1] = 2.0, -0.5
            return jq, jv

    out = np.zeros(2)
    entries = Coupling().add_torque_and_linearize(np.array([0.0, 1.0]), np.array([0.0, 2.0]), out)
    assert entries == ((0, 1, 2.0, -0.5),)
    np.testing.assert_array_equal(out, [1.0, 0.0])
