"""One sagittal leg of a full robot: Talos by name, Solo 12 from its URDF file."""

import numpy as np

import swingleg_pin as sl
from swingleg_pin.experiments.legs import dynamically_similar_stride
from swingleg_pin.experiments.tracking import TrackingSetup, run_tracking
from swingleg_pin.models.robots import robot_files

# by name: every other joint locked at the robot's SRDF reference posture, the leg turned
# into our x-z plane, each joint limit a self-impact stop
leg = sl.load_leg("talos", leg="left")
print(leg.summary())
print("stops:", [layer.name for layer in leg.layers])

# any URDF: name the chain; the rest is locked at zero unless lock={joint: rad} says otherwise
solo = sl.load_leg(robot_files("solo12").urdf, hip="FL_HFE", knee="FL_KFE", lock={"FL_HAA": 0.0})
print("Solo 12 front-left leg, G(q = 0.3, -0.6) =", solo.gravity(np.array([0.3, -0.6])), "N m")

# normal gait on the robot, its stride scaled to the leg's length (equal Froude number)
length, stride = dynamically_similar_stride(leg)
run = run_tracking(TrackingSetup(leg="talos", stride_s=round(stride, 3)))
print(f"leg {length:.3f} m, stride {stride:.3f} s:", run.summary["stop"]["activations_s"])
