"""Pinocchio's dynamics of seed 000's legs against the paper's equations (corrected)."""

from __future__ import annotations

import numpy as np
import pytest
import reference as ref
from conftest import random_states

import swingleg_pin as sl

TOL = 1e-10


@pytest.fixture(scope="module")
def fixed():
    return sl.load_leg("fixed")


@pytest.fixture(scope="module")
def movable():
    return sl.load_leg("movable")


def _assert_rigid_body_is(leg, hand_derived, q, v, a):
    """``leg``'s M, C dth, G (in absolute angles), RNEA and ABA without the stop equal the
    hand-derived ``hand_derived(th, dth) -> (M, C, G)``; returns the RNEA torque."""
    amap = leg.absolute_map
    th, dth, ddth = amap.to_absolute(q), amap.matrix @ v, amap.matrix @ a
    M, C, G = hand_derived(th, dth)
    Mp, Cp, Gp = leg.absolute_dynamics(q, v)
    np.testing.assert_allclose(Mp, M, atol=TOL)
    np.testing.assert_allclose(Cp @ dth, C @ dth, atol=TOL)
    np.testing.assert_allclose(Gp, G, atol=TOL)
    tau_q = leg.inverse_dynamics(q, v, a, layers=False)
    np.testing.assert_allclose(tau_q, amap.force_to_joint(M @ ddth + C @ dth + G), atol=TOL)
    # ABA inverts it
    np.testing.assert_allclose(leg.forward_dynamics(q, v, tau_q, layers=False), a, atol=1e-8)
    return tau_q


def test_case_a_m_c_g_rnea_aba(fixed, rng):
    amap = fixed.absolute_map
    for q, v, a in random_states(rng, 2):
        tau_q = _assert_rigid_body_is(fixed, ref.case_a, q, v, a)
        # RNEA without the stop equals eqs. (1)-(2), written out, mapped to joint torques
        th, dth, ddth = amap.to_absolute(q), amap.matrix @ v, amap.matrix @ a
        tau_abs = ref.case_a_equations(th, dth, ddth)
        np.testing.assert_allclose(tau_q, amap.force_to_joint(tau_abs), atol=TOL)


def test_case_a_coriolis_matrix_is_appendix_a(fixed, rng):
    """Pinocchio's C, mapped to absolute angles, is Appendix A's C entry by entry."""
    for q, v, _ in random_states(rng, 2, n=30):
        th, dth = fixed.to_absolute(q), fixed.absolute_map.matrix @ v
        _, C, _ = ref.case_a(th, dth)
        np.testing.assert_allclose(fixed.absolute_dynamics(q, v)[1], C, atol=TOL)


def test_case_a_with_stop_equals_eqs_9_10(fixed, rng):
    """Full equations (9)-(10): rigid body plus the smoothed, no-adhesion stop."""
    amap = fixed.absolute_map
    r = 5.0  # moderate so the paper's plain exp cannot overflow in the reference
    leg = sl.load_leg("fixed", r=r)
    for q, v, a in random_states(rng, 2, spread=0.3):
        th, dth, ddth = amap.to_absolute(q), amap.matrix @ v, amap.matrix @ a
        tau_abs = ref.case_a_equations(th, dth, ddth) + ref.stop_tau_f(th, dth, r=r)
        np.testing.assert_allclose(
            leg.inverse_dynamics(q, v, a), amap.force_to_joint(tau_abs), atol=TOL
        )
        np.testing.assert_allclose(
            leg.forward_dynamics(q, v, amap.force_to_joint(tau_abs)), a, atol=1e-8
        )


def test_case_b_m_c_g_rnea_aba(movable, rng):
    for q, v, a in random_states(rng, 4):
        _assert_rigid_body_is(movable, ref.case_b, q, v, a)


def test_case_b_stop_acts_on_the_knee_only(movable):
    """tau_fB = (0, 0, -F, F) on (x, y, theta1, theta2) is (0, 0, 0, F) on the joints."""
    q = np.array([0.1, -0.2, 0.3, 0.01])
    v = np.array([0.0, 0.0, 0.2, 0.5])
    tau = movable.layer_torque(q, v)
    f = 42.0 * 0.01 + 2.4 * 0.5
    np.testing.assert_allclose(tau, [0, 0, 0, -f], atol=1e-9)


@pytest.mark.parametrize("name", ["fixed", "movable", "inverted", "human"])
def test_skew_property(name, rng):
    """dM/dt - 2 C is skew-symmetric (dM/dt by central differences along v)."""
    leg = sl.load_leg(name)
    for q, v, _ in random_states(rng, leg.nv, n=100):
        h = 1e-6
        mdot = (leg.mass_matrix(q + h * v) - leg.mass_matrix(q - h * v)) / (2 * h)
        n = mdot - 2 * leg.coriolis_matrix(q, v)
        np.testing.assert_allclose(n + n.T, 0.0, atol=1e-7)
        m = leg.mass_matrix(q)
        np.testing.assert_array_equal(m, m.T)
