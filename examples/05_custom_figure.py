"""Make your own figure from a result file: knee angle and stop torque of a Case A run."""

import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from swingleg_pin.experiments.tracking import run_tracking, save_tracking_run

out = Path(tempfile.mkdtemp())
save_tracking_run(run_tracking(case="A", impact_compensation=False), out)  # writes out/result.npz

data = np.load(out / "result.npz")
t, q, q_des = data["t"], data["q"], data["q_des"]
knee = list(data["names"]).index("knee")

fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(6, 5))
ax1.plot(t, np.rad2deg(q_des[:, knee]), "k--", label="desired")
ax1.plot(t, np.rad2deg(q[:, knee]), label="tracked, stop not compensated")
ax1.set_ylabel("knee joint angle (deg)")
ax1.legend()
ax2.plot(t, data["stop_torque"], color="tab:red")
ax2.set_ylabel("stop torque (N m)")
ax2.set_xlabel("time (s)")
for a, b in data["activations"]:
    for ax in (ax1, ax2):
        ax.axvspan(a, b, color="tab:orange", alpha=0.2)
fig.tight_layout()
fig.savefig(out / "knee_and_stop.png")
print(f"wrote {out / 'knee_and_stop.png'}")
