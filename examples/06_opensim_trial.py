"""Track your own OpenSim trial (hip, knee, ankle, pelvis tilt) on the human leg with its ankle."""

import tempfile
from pathlib import Path

import numpy as np

from swingleg_pin.experiments.tracking import run_tracking
from swingleg_pin.reference import GaitColumns
from swingleg_pin.reports.tables import metrics_table

# A stand-in for an inverse-kinematics result (.mot, degrees, OpenSim's signs: knee_angle is
# negative in flexion, ankle_angle positive in dorsiflexion, pelvis_tilt positive posterior).
t = np.arange(0.0, 1.1, 0.01)
w = 2 * np.pi * t / 1.1
columns = {
    "time": t,
    "pelvis_tilt": 4.0 + 1.0 * np.sin(2 * w),
    "hip_flexion_r": 10.0 + 20.0 * np.cos(w),
    "knee_angle_r": -(32.0 - 28.0 * np.cos(w + 0.5)),
    "ankle_angle_r": 2.0 + 10.0 * np.sin(w),
}
header = f"trial\nversion=1\nnRows={t.size}\nnColumns={len(columns)}\ninDegrees=yes\nendheader\n"
table = "\n".join(
    "\t".join(f"{x:.6f}" for x in row) for row in np.column_stack([*columns.values()])
)
path = Path(tempfile.mkdtemp()) / "walk_ik.mot"
path.write_text(header + "\t".join(columns) + "\n" + table + "\n")

# Name the optional columns to use them: the thigh turns with the pelvis, the foot follows
# the ankle.
cols = GaitColumns(pelvis_tilt="pelvis_tilt", ankle="ankle_angle_r")
run = run_tracking(case="A", leg="human", ankle=True, gait=str(path), gait_columns=cols)
print(metrics_table([run.summary]))

hip, knee, ankle = np.rad2deg(np.ptp(run.result.q_des, axis=0))
print(f"desired ranges: hip {hip:.1f} deg, knee {knee:.1f} deg, ankle {ankle:.1f} deg")
print(f"stride estimated from the file: {run.summary['stride_s']:.3f} s")
