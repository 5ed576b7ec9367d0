"""Load a leg and print its mass matrix, Coriolis matrix and gravity vector."""

import numpy as np

import swingleg_pin as sl

leg = sl.load_leg("fixed")  # seed 000 Case A, Table 1 parameters, knee stop installed
q = np.deg2rad([30.0, -45.0])  # hip 30 deg forward, knee flexed 45 deg (joint coordinates)
v = np.array([1.0, -2.0])  # rad/s

print("joints:", leg.coordinate_names)
print("M(q) =\n", leg.mass_matrix(q))
print("C(q, v) =\n", leg.coriolis_matrix(q, v))
print("G(q) =", leg.gravity(q), "N m")
print("seed 000 absolute angles theta1, theta2 (deg):", np.rad2deg(leg.to_absolute(q)))
print("free-fall acceleration (rad/s^2):", leg.forward_dynamics(q, v, np.zeros(2)))
