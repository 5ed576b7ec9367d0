"""The derivative layer (ABA derivatives + layer Jacobians) against finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_states

import swingleg_pin as sl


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
