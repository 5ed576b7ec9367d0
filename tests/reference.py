"""Hand-derived equations of motion, written independently of Pinocchio.

Each function states which paper equation it encodes and, where the paper has a
typo, the corrected form (see docs/errata.md). Angles are seed coordinates:
absolute link angles from the downward vertical, positive = distal end forward.
"""

from __future__ import annotations

import math

import numpy as np

G0 = 9.81


# --------------------------------------------------------------- seed 000, Case A
def case_a(theta, dtheta, m1=0.1, m2=0.1, l1=0.55, l2=0.55, g=G0):
    """Seed 000 Appendix A / eqs. (1)-(2): ``(M, C, G)`` for ``q = (theta1, theta2)``.

    Eq. (2) as printed has ``theta1_dot`` in the coupling term; the Lagrangian
    gives ``theta1_ddot`` (as in eq. 5), which is what Appendix A's ``m_A21`` uses.
    """
    t1, t2 = theta
    w1, w2 = dtheta
    b = m2 * l1 * l2 / 2.0
    cd, sd = math.cos(t1 - t2), math.sin(t1 - t2)
    M = np.array([[(m1 + 3 * m2) * l1**2 / 3.0, b * cd], [b * cd, m2 * l2**2 / 3.0]])
    C = np.array([[0.0, b * sd * w2], [-b * sd * w1, 0.0]])
    G = np.array([(m1 + 2 * m2) * g * l1 * math.sin(t1) / 2.0, m2 * g * l2 * math.sin(t2) / 2.0])
    return M, C, G


def case_a_equations(theta, dtheta, ddtheta, **p):
    """Left-hand side of eqs. (1)-(2) (corrected), i.e. the torques ``(tau1, tau2)``."""
    m1, m2 = p.get("m1", 0.1), p.get("m2", 0.1)
    l1, l2 = p.get("l1", 0.55), p.get("l2", 0.55)
    g = p.get("g", G0)
    t1, t2 = theta
    w1, w2 = dtheta
    a1, a2 = ddtheta
    b = m2 * l1 * l2 / 2.0
    tau1 = (
        (m1 + 3 * m2) * l1**2 * a1 / 3.0
        + b * a2 * math.cos(t1 - t2)
        + b * w2**2 * math.sin(t1 - t2)
        + (m1 + 2 * m2) * g * l1 * math.sin(t1) / 2.0
    )
    tau2 = (
        m2 * l2**2 * a2 / 3.0
        + b * a1 * math.cos(t1 - t2)
        - b * w1**2 * math.sin(t1 - t2)
        + m2 * g * l2 * math.sin(t2) / 2.0
    )
    return np.array([tau1, tau2])


def stop_tau_f(theta, dtheta, k=42.0, c=2.4, r=1.0e6):
    """Seed 000 eqs. (9)-(10) / Appendix A ``tau_fA``: the stop's left-hand-side term.

    Written with plain ``exp`` as in the paper; call only where it cannot overflow.
    """
    t1, t2 = theta
    w1, w2 = dtheta
    lin = k * (t2 - t1) + c * (w2 - w1)
    den = (1.0 + math.exp(-2 * r * (t2 - t1))) * (1.0 + math.exp(-2 * r * lin))
    return np.array([(k * (t1 - t2) + c * (w1 - w2)) / den, lin / den])


# --------------------------------------------------------------- seed 000, Case B
def case_b(q, dq, m1=0.1, m2=0.1, l1=0.55, l2=0.55, g=G0):
    """Seed 000 Appendix B: ``(M, C, G)`` for ``q = (x, y, theta1, theta2)``, y up.

    Corrections (derived from the Lagrangian, see docs/errata.md):
    ``m_B11 = m1 + m2`` (printed 0) and ``g_B1 = 0`` (printed
    ``m2 l2 cos(theta2) / 2``, which has no gravity in it and would push the
    hip origin horizontally).
    """
    _, _, t1, t2 = q
    _, _, w1, w2 = dq
    I1 = m1 * l1**2 / 12.0
    I2 = m2 * l2**2 / 12.0
    a = 0.5 * l1 * (m1 + 2 * m2)
    e = 0.5 * m2 * l2
    b = 0.5 * m2 * l1 * l2
    c1, s1, c2, s2 = math.cos(t1), math.sin(t1), math.cos(t2), math.sin(t2)
    cd, sd = math.cos(t1 - t2), math.sin(t1 - t2)
    M = np.array(
        [
            [m1 + m2, 0.0, a * c1, e * c2],
            [0.0, m1 + m2, a * s1, e * s2],
            [a * c1, a * s1, 0.25 * m1 * l1**2 + I1 + m2 * l1**2, b * cd],
            [e * c2, e * s2, b * cd, 0.25 * m2 * l2**2 + I2],
        ]
    )
    C = np.array(
        [
            [0.0, 0.0, -a * s1 * w1, -e * s2 * w2],
            [0.0, 0.0, a * c1 * w1, e * c2 * w2],
            [0.0, 0.0, 0.0, b * sd * w2],
            [0.0, 0.0, -b * sd * w1, 0.0],
        ]
    )
    G = np.array([0.0, (m1 + m2) * g, a * g * s1, e * g * s2])
    return M, C, G


# ------------------------------------------------------------ seed 001, inverted
def inverted(theta, dtheta, m1=2.0, m2=2.0, l1=1.0, l2=1.0, g=G0):
    """Seed 001 eqs. (A8), (A13): ``(M, C, G)`` for ``(theta_A, theta_B)``.

    Generalized forces are ``(T1, Tbar2)`` (the paper's input definition).
    """
    ta, tb = theta
    wa, wb = dtheta
    cd, sd = math.cos(ta - tb), math.sin(ta - tb)
    b = m2 * l1 * l2
    M = np.array([[(m1 + m2) * l1**2, b * cd], [b * cd, m2 * l2**2]])
    C = np.array([[0.0, b * sd * wb], [-b * sd * wa, 0.0]])
    G = np.array([(m1 + m2) * g * l1 * math.sin(ta), m2 * g * l2 * math.sin(tb)])
    return M, C, G


def inverted_accelerations(theta, dtheta, T1, T2bar, m1=2.0, m2=2.0, l1=1.0, l2=1.0, g=G0):
    """Seed 001 eq. (A16), corrected: ``(theta_A_ddot, theta_B_ddot)``.

    The printed second line has ``T1 cos(th1 - th3) / l1``; solving (A8), (A13)
    gives ``T1 cos(th1 - th3) / ((m1 + m2) l1 l2)`` inside the bracket.
    """
    t1, t3 = theta
    t2, t4 = dtheta
    c, s = math.cos(t1 - t3), math.sin(t1 - t3)
    p = 1.0 / (m1 + m2 - m2 * c**2)
    na = (
        T1 / l1**2
        - T2bar * c / (l1 * l2)
        - t4**2 * m2 * l2 * s / l1
        - g * (m1 + m2) * math.sin(t1) / l1
        - t2**2 * m2 * s * c
        + g * m2 * math.sin(t3) * c / l1
    )
    nb = (
        T2bar / (m2 * l2**2)
        - T1 * c / ((m1 + m2) * l1 * l2)
        + t2**2 * l1 * s / l2
        - g * math.sin(t3) / l2
        + t4**2 * m2 * s * c / (m1 + m2)
        + g * math.sin(t1) * c / l2
    )
    return np.array([p * na, p * (m1 + m2) * nb]), (p, na, nb)


def inverted_linearization(theta, dtheta, T1, T2bar, m1=2.0, m2=2.0, l1=1.0, l2=1.0, g=G0):
    """Seed 001 Appendix B, corrected: ``(A, B)`` of eq. (28) in the order
    ``(theta1, theta3, theta2, theta4) = (th_A, th_B, th_A_dot, th_B_dot)``.

    Derived by differentiating the corrected (A16) by hand, with
    ``p = 1 / (m1 + m2 - m2 cos^2(th1 - th3))`` and ``dp/dth1 = -2 m2 s c p^2``.
    The printed coefficients divide by ``p`` where they should multiply by it
    (e.g. ``a5 = 1/(p l1^2)`` instead of ``p / l1^2``; eq. 35 likewise).
    """
    t1, t3 = theta
    t2, t4 = dtheta
    c, s = math.cos(t1 - t3), math.sin(t1 - t3)
    c2s2 = c**2 - s**2
    _, (p, na, nb) = inverted_accelerations(theta, dtheta, T1, T2bar, m1, m2, l1, l2, g)
    mm = m1 + m2
    dna_1 = (
        T2bar * s / (l1 * l2)
        - m2 * l2 * t4**2 * c / l1
        - g * mm * math.cos(t1) / l1
        - m2 * t2**2 * c2s2
        - g * m2 * math.sin(t3) * s / l1
    )
    dna_3 = (
        -T2bar * s / (l1 * l2)
        + m2 * l2 * t4**2 * c / l1
        + m2 * t2**2 * c2s2
        + g * m2 * math.cos(t3) * c / l1
        + g * m2 * math.sin(t3) * s / l1
    )
    dnb_1 = (
        T1 * s / (mm * l1 * l2)
        + t2**2 * l1 * c / l2
        + t4**2 * m2 * c2s2 / mm
        + g * math.cos(t1) * c / l2
        - g * math.sin(t1) * s / l2
    )
    dnb_3 = (
        -T1 * s / (mm * l1 * l2)
        - t2**2 * l1 * c / l2
        - g * math.cos(t3) / l2
        - t4**2 * m2 * c2s2 / mm
        + g * math.sin(t1) * s / l2
    )
    q = 2.0 * m2 * s * c * p  # p' = -q p w.r.t. th1, +q p w.r.t. th3
    a1 = p * (dna_1 - q * na)
    a3 = p * (dna_3 + q * na)
    a2 = -2.0 * p * m2 * t2 * s * c
    a4 = -2.0 * p * m2 * l2 * t4 * s / l1
    a5 = p / l1**2
    a6 = -p * c / (l1 * l2)
    b1 = mm * p * (dnb_1 - q * nb)
    b3 = mm * p * (dnb_3 + q * nb)
    b2 = 2.0 * mm * p * t2 * l1 * s / l2
    b4 = 2.0 * p * m2 * t4 * s * c
    b5 = -p * c / (l1 * l2)
    b6 = p * mm / (m2 * l2**2)
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [a1, a3, a2, a4], [b1, b3, b2, b4]], dtype=float)
    B = np.array([[0, 0], [0, 0], [a5, a6], [b5, b6]], dtype=float)
    return A, B


# ------------------------------------------------------- general planar chains
def rotate_sagittal(x, z, theta):
    """Point (x, z) of a link frame in the world when the link has absolute angle theta.

    Rotation about -y by theta: the link's -z axis goes to (sin theta, -cos theta).
    """
    c, s = math.cos(theta), math.sin(theta)
    return np.array([x * c - z * s, x * s + z * c])


def planar_chain(theta, dtheta, joints, bodies, g=G0):
    """``(M, C v, G)`` of a planar serial chain in absolute link angles.

    Args:
        joints: per link ``j`` (j >= 1), position (x, z) of joint j in link j-1's
            frame; joint 0 sits at the world origin.
        bodies: ``(link, mass, (x, z) of the centre of mass in the link frame,
            centroidal inertia about the axis)``.

    Derived from ``T = sum 1/2 (m |r_dot|^2 + I theta_dot^2)``: with ``r_dot = J
    theta_dot``, ``M = sum m J^T J + I e e^T``, ``C v = sum m J^T J_dot theta_dot``
    and ``G = sum m g dz/dtheta``.
    """
    n = len(theta)
    M = np.zeros((n, n))
    cv = np.zeros(n)
    G = np.zeros(n)
    for link, mass, com, inertia in bodies:
        J = np.zeros((2, n))
        Jd = np.zeros((2, n))
        for j in range(link + 1):
            vec = joints[j + 1] if j < link else com
            c, s = math.cos(theta[j]), math.sin(theta[j])
            x, z = vec
            # d/dtheta of (x c - z s, x s + z c)
            J[:, j] = [-x * s - z * c, x * c - z * s]
            Jd[:, j] = np.array([-x * c + z * s, -x * s - z * c]) * dtheta[j]
        e = np.zeros(n)
        e[link] = 1.0
        M += mass * J.T @ J + inertia * np.outer(e, e)
        cv += mass * J.T @ (Jd @ dtheta)
        G += mass * g * J[1, :]
    return M, cv, G


def restitution(k, c, inertia):
    """Coefficient of restitution of a linear spring-damper contact released
    when its force ``k delta + c delta_dot`` returns to zero (no adhesion).

    Derivation (docs/theory.md): with ``zeta = c / (2 sqrt(k I))`` and
    ``wn = sqrt(k / I)``, for ``zeta < 1``
    ``e = exp(-zeta (pi - 2 asin(zeta)) / sqrt(1 - zeta^2))``; for ``zeta > 1``,
    with real roots ``s1 > s2``, release at ``t = 2 ln(s2/s1) / (s1 - s2)`` and
    ``e = (s1 / s2) exp(s1 t)``.
    """
    wn = math.sqrt(k / inertia)
    zeta = c / (2.0 * math.sqrt(k * inertia))
    if zeta < 1.0:
        return math.exp(-zeta * (math.pi - 2.0 * math.asin(zeta)) / math.sqrt(1.0 - zeta**2))
    root = math.sqrt(zeta**2 - 1.0)
    s1 = -wn * (zeta - root)
    s2 = -wn * (zeta + root)
    t = 2.0 * math.log(s2 / s1) / (s1 - s2)
    return (s1 / s2) * math.exp(s1 * t)
