"""A subject's own leg from height and mass (de Leva 1996), tracking normal gait in N m."""

import numpy as np

import swingleg_pin as sl
from swingleg_pin.experiments.tracking import TrackingSetup, run_tracking

# a 1.82 m, 78 kg man; table="winter" for Winter's (2009) table, sex="female" for women
leg = sl.load_leg("anthropometric", height=1.82, mass=78.0, sex="male", table="de_leva")
thigh, shank_and_foot = leg.model.inertias[1], leg.model.inertias[2]
print(f"thigh {thigh.mass:.2f} kg, shank with foot {shank_and_foot.mass:.2f} kg")
print("M(q = 0) =\n", leg.mass_matrix(np.zeros(2)))

# the same subject in a tracking run (the setup's subject_* fields are --height, --mass, ...)
setup = TrackingSetup(leg="anthropometric", subject_height=1.82, subject_mass=78.0)
run = run_tracking(setup)
for name, c in run.summary["coordinates"].items():
    print(f"{name}: peak torque {c['peak_torque']:.1f} N m, max error {c['max_error']:.2e} rad")
