"""The inverted leg against seed 001's equations (A8), (A13), (A16) and Appendix B."""

from __future__ import annotations

import numpy as np
import pytest
import reference as ref
from conftest import random_states

import swingleg_pin as sl
from swingleg_pin.conventions import (
    joint_torques_to_seed001_inputs,
    seed001_inputs_to_joint_torques,
)

TOL = 1e-10


@pytest.fixture(scope="module")
def leg():
    return sl.load_leg("inverted")


def _absolute(leg, q, v):
    return leg.to_absolute(q), leg.absolute_map.matrix @ v


def _random_inputs(leg, rng):
    """Random states and seed 001 inputs: ``(q, v, th, dth, u, tau)``, ``tau`` the joint
    torques of the inputs ``u = (T1, Tbar2)``."""
    for q, v, _ in random_states(rng, 2, spread=3.0):
        th, dth = _absolute(leg, q, v)
        u = rng.uniform(-50, 50, 2)
        yield q, v, th, dth, u, seed001_inputs_to_joint_torques(u, leg.absolute_map)


def test_default_point_is_upright(leg):
    np.testing.assert_allclose(leg.to_absolute([0.0, 0.0]), [np.pi, 0.0])
    np.testing.assert_allclose(leg.from_absolute([np.pi, 0.0]), [0.0, 0.0], atol=1e-15)


def test_m_c_g_rnea_against_a8_a13(leg, rng):
    for q, v, a in random_states(rng, 2, spread=3.0):
        th, dth = _absolute(leg, q, v)
        ddth = leg.absolute_map.matrix @ a
        M, C, G = ref.inverted(th, dth)
        Mp, Cp, Gp = leg.absolute_dynamics(q, v)
        np.testing.assert_allclose(Mp, M, atol=TOL)
        np.testing.assert_allclose(Cp @ dth, C @ dth, atol=TOL)
        np.testing.assert_allclose(Gp, G, atol=TOL)
        u = M @ ddth + C @ dth + G  # (T1, Tbar2)
        tau = leg.inverse_dynamics(q, v, a)
        np.testing.assert_allclose(
            joint_torques_to_seed001_inputs(tau, leg.absolute_map), u, atol=1e-9
        )


def test_aba_against_a16(leg, rng):
    for q, v, th, dth, u, tau in _random_inputs(leg, rng):
        ddth, _ = ref.inverted_accelerations(th, dth, *u)
        a = leg.forward_dynamics(q, v, tau)
        np.testing.assert_allclose(leg.absolute_map.matrix @ a, ddth, atol=1e-9)


def test_input_map(leg):
    """tau_ankle = T1 + Tbar2 and tau_hip = Tbar2 for the generated leg."""
    np.testing.assert_allclose(
        seed001_inputs_to_joint_torques([3.0, 5.0], leg.absolute_map), [8.0, 5.0]
    )
    assert sl.conventions.seed001_t2(3.0, 5.0) == -2.0


def test_derivatives_against_appendix_b(leg, rng):
    """Pinocchio's ABA derivatives, in seed 001's state order, equal corrected Appendix B."""
    S = leg.absolute_map.matrix
    Si = np.linalg.inv(S)
    for q, v, th, dth, u, tau in _random_inputs(leg, rng):
        A, B = ref.inverted_linearization(th, dth, *u)
        d = leg.forward_dynamics_derivatives(q, v, tau)
        Aq = S @ d.da_dq @ Si
        Av = S @ d.da_dv @ Si
        Bu = S @ d.da_dtau @ S.T
        np.testing.assert_allclose(Aq, A[2:, :2], atol=1e-8)
        np.testing.assert_allclose(Av, A[2:, 2:], atol=1e-8)
        np.testing.assert_allclose(Bu, B[2:, :], atol=1e-10)


def test_eq35_input_matrix_is_nonsingular_everywhere(leg):
    """Eq. (35) (corrected: factor p, not 1/p): det > 0 for all angles since m1 > 0."""
    for delta in np.linspace(-np.pi, np.pi, 73):
        q = leg.from_absolute([np.pi, np.pi - delta])
        B = (
            leg.absolute_map.matrix
            @ leg.forward_dynamics_derivatives(q, np.zeros(2), np.zeros(2)).da_dtau
            @ leg.absolute_map.matrix.T
        )
        p = 1.0 / (2.0 + 2.0 - 2.0 * np.cos(delta) ** 2)
        expected = p * np.array([[1.0, -np.cos(delta)], [-np.cos(delta), 2.0]])
        np.testing.assert_allclose(B, expected, atol=1e-12)
        assert np.linalg.det(B) > 0
