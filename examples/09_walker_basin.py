"""A passive walker's gait, how stable it is, and how robust: multipliers, basin, push.

Goswami's compass walker on a 3 degree slope: its period-one gait (a fixed point of the step
map) and its multipliers, the gait sensitivity norm, the largest push it survives, and a
small slice of its basin of attraction, all stepped in lockstep.
"""

import math

from swingleg_pin.walking.basin import BasinSpec, basin
from swingleg_pin.walking.cycles import find_cycles
from swingleg_pin.walking.models import WalkerParameters
from swingleg_pin.walking.robustness import gait_sensitivity_norm, largest_push
from swingleg_pin.walking.step import build_models

walker = build_models(WalkerParameters(kind="compass"), math.radians(3.0))
gait = find_cycles(walker)[0]  # the stable gait first
print(f"step period {gait.step_periods_s[0]:.4f} s, multipliers {abs(gait.multipliers).round(4)}")

gsn = gait_sensitivity_norm(walker, gait.z, gait.jacobian)
print(f"gait sensitivity norm {gsn['value']:.3f} {gsn['units']} ({gsn['disturbance']})")

push = largest_push(walker, gait.z, steps=10, resolution=1e-2)
print(f"largest push survived: {push['faster_rad_s']:.3f} rad/s faster, "
      f"{push['slower_rad_s']:.3f} rad/s slower")

slice_ = basin(walker, gait.z, BasinSpec(grid=15, max_steps=15))
print(f"basin: {100 * slice_.area_fraction:.1f} % of a 15 x 15 slice converges;",
      {k: v for k, v in slice_.summary()["counts"].items() if v})
