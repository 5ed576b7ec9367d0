"""Powered walking on level ground: Kuo's push-off, and the package's controllers on a biped.

Kuo's simplest walker (2002) walks on level ground on a push-off along its trailing leg: its
gait, stability and cost of transport. Then the kneed biped, its hip and swing knee driven by
the package's computed-torque and consensus controllers tracking the passive gait's targets,
each with a push-off: one step from the brain's gait, what the actuators put in and what the
heel strike and the knee stop take out. (``swingleg walk --model biped`` finds the closed
loop's gait and its multipliers; a minute each.)
"""

from swingleg_pin.walking.biped import BipedParameters, BipedWalker
from swingleg_pin.walking.cycles import find_cycles
from swingleg_pin.walking.powered import PoweredParameters
from swingleg_pin.walking.walkers import models_for

kuo = models_for(PoweredParameters(push_off=0.06), 0.0)  # level ground
gait = find_cycles(kuo)[0]
row = gait.as_dict(kuo)
print(f"Kuo's walker: step {row['step_length_m']:.3f} m in {row['step_period_s']:.3f} s, "
      f"max |multiplier| {row['max_abs_multiplier']:.3f}, cost of transport "
      f"{row['cost_of_transport']:.5f}")

for controller in ("computed-torque", "consensus"):
    biped = BipedWalker(BipedParameters(controller=controller, push_off=0.3), 0.0)
    step = biped.step(biped.embedding @ biped.reference.gait)
    work = ", ".join(f"{k} {v:.3f}" for k, v in step.work.items())
    lost = ", ".join(f"{k} {v:.3f}" for k, v in step.energy_lost.items())
    print(f"biped, {controller}: {step.outcome} in {step.time:.3f} s; work (J): {work}; "
          f"lost (J): {lost}")
