"""The derivative layer (ABA derivatives + layer Jacobians) against finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_states

import swingleg_pin as sl
from swingleg_pin.forces import ForceLayer


def _fd(leg, q, v, tau, h=1e-6):
    nv = leg.nv
    out = []
    for which in range(3):
        cols = []
        for i in range(nv):
            e = np.zeros(nv)
            e[i] = h
            args_p = [q.copy(), v.copy(), tau.copy()]
            args_m = [q.copy(), v.copy(), tau.copy()]
            args_p[which] += e
            args_m[which] -= e
            cols.append((leg.forward_dynamics(*args_p) - leg.forward_dynamics(*args_m)) / (2 * h))
        out.append(np.array(cols).T)
    return out


LEGS = [
    ("fixed", {"r": 20.0}),
    ("movable", {"r": 20.0}),
    ("inverted", {}),
    ("human", {"r": 20.0, "joint_damping": 0.3}),
    ("fixed", {"r": 20.0, "joint_damping": [0.1, 0.2]}),
]


@pytest.mark.parametrize("name,kw", LEGS)
def test_derivatives_match_finite_differences(name, kw, rng):
    leg = sl.load_leg(name, **kw)
    for q, v, _ in random_states(rng, leg.nv, n=100, spread=0.6):
        q = np.clip(q, leg.model.lowerPositionLimit, leg.model.upperPositionLimit)
        tau = rng.uniform(-2, 2, leg.nv)
        d = leg.forward_dynamics_derivatives(q, v, tau)
        fq, fv, ft = _fd(leg, q, v, tau)
        scale = 1.0 + np.abs(fq).max()
        np.testing.assert_allclose(d.da_dq, fq, atol=2e-6 * scale)
        np.testing.assert_allclose(d.da_dv, fv, atol=2e-6 * (1.0 + np.abs(fv).max()))
        np.testing.assert_allclose(d.da_dtau, ft, atol=2e-6 * (1.0 + np.abs(ft).max()))


def test_stop_contributes_when_engaged():
    """With the knee past the stop, da/dq differs from the bare rigid body by M^-1 dtau/dq."""
    leg = sl.load_leg("fixed")
    q = np.array([0.2, 0.01])
    v = np.array([0.0, 0.3])
    tau = np.zeros(2)
    full = leg.forward_dynamics_derivatives(q, v, tau)
    bare = leg.forward_dynamics_derivatives(q, v, tau + leg.layer_torque(q, v), layers=False)
    jq, jv = leg.layer_jacobians(q, v)
    np.testing.assert_allclose(full.da_dq - bare.da_dq, full.da_dtau @ jq, atol=1e-12)
    np.testing.assert_allclose(full.da_dv - bare.da_dv, full.da_dtau @ jv, atol=1e-12)
    assert jq[1, 1] == pytest.approx(-42.0) and jv[1, 1] == pytest.approx(-2.4)


class _Coupling(ForceLayer):
    """A user layer with off-diagonal, state-dependent Jacobians (hip-knee spring)."""

    def add_torque(self, q, v, out):
        out[0] += -3.0 * np.sin(q[1]) - 0.4 * v[1] * v[0]
        out[1] += 1.5 * q[0] * q[1]

    def jacobians(self, q, v):
        jq = np.array([[0.0, -3.0 * np.cos(q[1])], [1.5 * q[1], 1.5 * q[0]]])
        jv = np.array([[-0.4 * v[1], -0.4 * v[0]], [0.0, 0.0]])
        return jq, jv


def test_user_layer_with_off_diagonal_jacobians(rng):
    """Several layers, one of them dense and coupled: still exact against finite differences."""
    leg = sl.load_leg("fixed", r=20.0, joint_damping=[0.1, 0.2])
    leg.layers.append(_Coupling())
    for q, v, _ in random_states(rng, leg.nv, n=30, spread=0.6):
        tau = rng.uniform(-2, 2, leg.nv)
        d = leg.forward_dynamics_derivatives(q, v, tau)
        fq, fv, _ = _fd(leg, q, v, tau)
        np.testing.assert_allclose(d.da_dq, fq, atol=2e-6 * (1.0 + np.abs(fq).max()))
        np.testing.assert_allclose(d.da_dv, fv, atol=2e-6 * (1.0 + np.abs(fv).max()))


def test_results_are_new_arrays():
    """A second call does not overwrite the first call's result (Pinocchio's are views)."""
    leg = sl.load_leg("fixed")
    q, v = np.array([0.2, 0.01]), np.array([0.0, 0.3])
    first = leg.forward_dynamics_derivatives(q, v, np.zeros(2))
    kept = [a.copy() for a in first]
    leg.forward_dynamics_derivatives(-q, -v, np.ones(2))
    for a, b in zip(first, kept, strict=True):
        np.testing.assert_array_equal(a, b)


def test_non_finite_input_is_named():
    leg = sl.load_leg("fixed")
    for which, label in ((0, "configuration q"), (1, "velocity v"), (2, "torque tau")):
        args = [np.zeros(2), np.zeros(2), np.zeros(2)]
        args[which][0] = np.nan if which != 1 else np.inf
        with pytest.raises(sl.InvalidStateError, match=label):
            leg.forward_dynamics_derivatives(*args)


def test_replacing_data_keeps_the_hot_paths_correct():
    """The Leg's views of Pinocchio's work space follow a new Data object."""
    leg = sl.load_leg("fixed")
    q, v, tau = np.array([0.2, 0.01]), np.array([0.0, 0.3]), np.zeros(2)
    before = leg.forward_dynamics_derivatives(q, v, tau)
    leg.data = leg.model.createData()
    after = leg.forward_dynamics_derivatives(q, v, tau)
    for a, b in zip(before, after, strict=True):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(sl.InvalidStateError, match="velocity v"):
        leg.forward_dynamics_derivatives(q, np.array([np.nan, 0.0]), tau)


@pytest.mark.parametrize("name", ["fixed", "human"])
def test_leg_copies_and_pickles(name):
    """A deep copy or an unpickled leg (e.g. sent to a worker process) has its own work space."""
    import copy
    import pickle

    leg = sl.load_leg(name)
    q, v = np.zeros(leg.nq), np.zeros(leg.nv)
    q[leg.stop.index], v[leg.stop.index] = 0.01 * leg.stop.direction, 0.3 * leg.stop.direction
    expected = leg.forward_dynamics_derivatives(q, v, np.zeros(leg.nv))
    for other in (copy.deepcopy(leg), pickle.loads(pickle.dumps(leg))):
        assert other.data is not leg.data
        got = other.forward_dynamics_derivatives(q, v, np.zeros(leg.nv))
        for a, b in zip(got, expected, strict=True):
            np.testing.assert_array_equal(a, b)
        assert len(other.geometry()[0].geometryObjects) > 0
