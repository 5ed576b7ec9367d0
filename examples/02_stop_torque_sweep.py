"""Evaluate the knee self-impact torque over a sweep of knee angles."""

import numpy as np

import swingleg_pin as sl

leg = sl.load_leg("fixed")
stop = leg.stop
knee_deg = np.linspace(-2.0, 2.0, 9)  # knee joint angle, + = hyperextension
print(f"{'knee (deg)':>10s} {'smooth (N m)':>13s} {'exact (N m)':>12s}")
exact = sl.SelfImpactParameters(switch="exact")
for deg in knee_deg:
    delta = np.deg2rad(deg) - stop.stop_position  # penetration past the stop
    smooth = sl.self_impact_torque(delta, 0.0, stop.params)
    step = sl.self_impact_torque(delta, 0.0, exact)
    print(f"{deg:10.2f} {float(smooth):13.6f} {float(step):12.6f}")

# the same through the leg: the layer's generalized force on the knee coordinate
q = np.array([0.0, np.deg2rad(1.0)])
print("layer torque at 1 deg hyperextension:", leg.layer_torque(q, np.zeros(2)), "N m")
