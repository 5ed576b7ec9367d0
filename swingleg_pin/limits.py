"""Every resource limit and accepted range of the package, in one table.

A run is refused before any work when its size (output samples, replay frames,
file bytes, controller updates) would pass a limit here, with a one-line
:class:`~swingleg_pin.errors.ResourceLimitError` naming the option and the
limit; the integrator ends a run that uses up its work budget with a
:class:`~swingleg_pin.errors.WorkBudgetError`. Overrides, where a user may
really want more:

- output samples: ``IntegratorOptions(max_samples=...)``, ``--max-samples``;
- right-hand sides: ``IntegratorOptions(max_rhs_evaluations=...)``, ``--max-rhs``;
- replay frames: ``max_frames=`` of the replay functions, ``--max-frames``.

File sizes and the ranges of options are fixed: the ranges are the physically
sensible values of each quantity, refused outside with the option's name.
"""

from __future__ import annotations

MiB = 2**20

#: Output samples of one run (rows of the result arrays, 60-260 bytes each for 2-4 joints):
#: 500 s at the default 1 ms spacing, at most about 130 MB of results.
MAX_SAMPLES = 500_000
#: Frames of one replay (live or offline HTML): 20 minutes at 30 frames per second.
MAX_FRAMES = 36_000
#: Right-hand-side budget of one simulation: this many, plus ``RHS_BUDGET_PER_S`` per simulated
#: second. A stride of normal gait needs about 70 (compensated) to 4,000 (not compensated,
#: r = 1e9); seed 001's 5 s relinearize run with a 1 ms control period about 35,000.
RHS_BUDGET_BASE = 100_000
RHS_BUDGET_PER_S = 100_000
#: Sampled-controller updates of one run (duration / control period): 200 s at 1 ms, about
#: 15 s of computing in relinearize mode.
MAX_CONTROL_UPDATES = 200_000

#: Largest input files read (bytes). Only regular files are read (no devices, FIFOs).
MAX_URDF_BYTES = 16 * MiB
MAX_GAIT_BYTES = 512 * MiB
MAX_GRAPH_BYTES = 1 * MiB
MAX_SPEC_BYTES = 1 * MiB  # a sweep spec (TOML)
#: Largest result file, compressed or not, and the largest array in it once unpacked.
MAX_RESULT_BYTES = 2048 * MiB

#: Accepted ranges (inclusive) of options, in SI units unless the name says otherwise.
STRIDE_RANGE_S = (0.2, 5.0)
NATURAL_FREQUENCY_RANGE = (1e-3, 1e4)  # rad/s
DAMPING_RATIO_RANGE = (1e-3, 1e2)
SHARPNESS_RANGE = (1e-3, 1e12)  # r, 1/rad
STOP_FLEXION_RANGE_DEG = (-30.0, 90.0)  # knee flexion at the stop (deg; < 0 = hyperextension)
STOP_STIFFNESS_RANGE = (0.0, 1.0e6)  # knee stop k (N m/rad)
STOP_DAMPING_RANGE = (0.0, 1.0e4)  # knee stop c (N m s/rad)
SPEED_RANGE = (-15.0, 15.0)  # m/s
RTOL_RANGE = (1e-14, 1e-1)
ATOL_RANGE = (1e-16, 1.0)
FPS_RANGE = (1e-3, 240.0)
REPLAY_SPEED_RANGE = (1e-4, 1e4)
SERVE_RANGE_S = (0.0, 30 * 86400.0)
CONTROL_PERIOD_RANGE_S = (1e-7, 1.0)
CONSENSUS_ALPHA_RANGE = (1e-6, 1e3)  # velocity coupling
CONSENSUS_BETA_RANGE = (1e-6, 1e7)  # Laplacian scale

#: Fit of a gait reference to its file's samples (RMS of the worst angle, deg): above the
#: first a warning, above the second a refusal unless ``accept_poor_fit`` (--accept-poor-fit).
RESIDUAL_WARN_DEG = 2.0
RESIDUAL_REFUSE_DEG = 10.0

#: Walking (``swingleg walk``): the largest basin grid a side (a 2000 x 2000 slice, 4
#: million cells, some hours on 2 cores; bigger on the Dask engine), the longest period-k
#: sought, the most continuation points and replay steps (each step a few ms to draw).
BASIN_MAX_CELLS_PER_SIDE = 2000
WALK_MAX_PERIOD = 16
WALK_MAX_POINTS = 2001
WALK_MAX_REPLAY_STEPS = 1000
WALK_MAX_STEPS = 100_000

#: Optimal swings (``swingleg optimal``): the most knot intervals, the swing frequencies
#: accepted (Hz: a human swing's natural frequency is near 0.6 Hz), and how far the replay of
#: the optimal torques in ``simulate`` may end from the target state before the solution is
#: no success (the largest absolute error, rad and rad/s: 1e-4 to 4e-4 on converged swings).
OPTIMAL_MAX_KNOTS = 5000
SWING_FREQUENCY_RANGE_HZ = (0.05, 10.0)
REPLAY_TOLERANCE = 0.05
