"""Track normal gait with computed torque while the knee stop engages (seed 000, Case A)."""

import numpy as np

from swingleg_pin.experiments.tracking import run_tracking
from swingleg_pin.reports.tables import metrics_table

# knee stop at 3 deg of flexion: normal gait reaches 2.1 deg, so the stop engages twice
run = run_tracking(case="A", leg="fixed", gait="normal", stop_deg=3.0)
print(metrics_table([run.summary]))

res = run.result
knee = run.plant.joints.knee
for start, end in res.activations:
    i = np.searchsorted(res.t, start)
    print(
        f"stop engaged {start:.3f}-{end:.3f} s; knee motor torque steps from "
        f"{res.tau[i - 1, knee]:+.3f} to {res.tau[i + 1, knee]:+.3f} N m"
    )

# the same run with the stop left out of the controller's model
blind = run_tracking(case="A", stop_deg=3.0, impact_compensation=False)
err = np.rad2deg(np.abs(blind.result.q - blind.result.q_des).max(axis=0))
print(f"without impact compensation: max error hip {err[0]:.3f} deg, knee {err[1]:.3f} deg")
