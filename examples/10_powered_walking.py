"""Powered walking on level ground: Kuo's push-off, and the package's controllers on a biped.

Kuo's simplest walker (2002) walks on level ground on a push-off along its trailing leg: its
gait, stability and cost of transport. Then the kneed biped, its hip and swing knee driven by
the package's computed-torque and consensus controllers tracking the passive gait's targets,
each with a push-off: one step from the brain's gait, what the actuators put in and what the
heel strike and the knee stop take out. (``swingleg walk --model biped`` finds the closed
loop's gait and its multipliers; a minute each.) Last, the biped tracking the package's normal
gait instead, played in time by the brain: its closed-loop gait, and how the step follows
the brain's stride (a continuation in the brain's speed).
"""

from swingleg_pin.walking.biped import BipedParameters, BipedWalker
from swingleg_pin.walking.cycles import find_cycles, find_gait
from swingleg_pin.walking.powered import PoweredParameters
from swingleg_pin.walking.run import WalkSetup, gain_continuation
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

human = BipedParameters(push_off=0.6, reference="normal", clock="time")  # stride 1.1 s
biped = BipedWalker(human, 0.0)
gait = find_gait(biped, biped.starting_guesses()[0])
print(f"biped on the normal gait: step {gait.step_periods_s[0]:.3f} s, max |multiplier| "
      f"{gait.max_abs_multiplier:.3f}")
faster = gain_continuation(WalkSetup(human, 0.0, continue_gain="stride_s", gain_to=1.0,
                                     points=2), gait)
for point in faster["points"]:
    print(f"  brain's stride {point['value']:.2f} s: step {point['step_period_s']:.3f} s, "
          f"stable {point['stable']}")
