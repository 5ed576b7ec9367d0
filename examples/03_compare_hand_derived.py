"""Compare Pinocchio's mass matrix and gravity with seed 000's Appendix A."""

import numpy as np

import swingleg_pin as sl

m1 = m2 = 0.1  # kg (Table 1)
l1 = l2 = 0.55  # m
g = 9.81

leg = sl.load_leg("fixed")
q = np.array([0.4, -0.7])
theta1, theta2 = leg.to_absolute(q)

# Appendix A, written out by hand
b = m2 * l1 * l2 / 2
M_hand = np.array(
    [
        [(m1 + 3 * m2) * l1**2 / 3, b * np.cos(theta1 - theta2)],
        [b * np.cos(theta1 - theta2), m2 * l2**2 / 3],
    ]
)
G_hand = np.array([(m1 + 2 * m2) * g * l1 * np.sin(theta1) / 2, m2 * g * l2 * np.sin(theta2) / 2])

M_pin, _, G_pin = leg.absolute_dynamics(q, np.zeros(2))
print("max |M_pin - M_hand| =", np.abs(M_pin - M_hand).max())
print("max |G_pin - G_hand| =", np.abs(G_pin - G_hand).max())
assert np.allclose(M_pin, M_hand, atol=1e-12) and np.allclose(G_pin, G_hand, atol=1e-12)
