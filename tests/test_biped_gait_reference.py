"""The biped's brain targets from a gait cycle (issue 29, section 2a: computed torque tracking
"the package's normal gait, a user's gait file" as a function of a phase variable): the
reference by its definition, the biped walking level ground on the normal gait, and the
refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.reference.fourier import FourierSeries
from swingleg_pin.reference.gait import TOE_OFF_FRACTION, ClinicalGait, normal_gait
from swingleg_pin.walking.biped import (
    BipedParameters,
    BipedWalker,
    actuation_samples,
    gait_phase_reference,
)
from swingleg_pin.walking.cycles import find_gait
from swingleg_pin.walking.knee_stop import foot_height
from swingleg_pin.walking.kneed import KneedParameters
from swingleg_pin.walking.run import WalkCell

LEGS = KneedParameters(knee="stop")


def test_a_gait_reference_by_its_definition() -> None:
    """The targets at the step's ends are the gait's toe-off and heel-strike poses written by
    hand (thigh ``psi_t = -`` hip flexion, knee ``theta3 =`` knee flexion, the walkers' signs);
    mid-step is 80 % of the cycle; the heel-strike pose puts the swing foot on the ground; the
    stance rate guessed sweeps the step in the swing's time (40 % of the stride)."""
    gait = normal_gait()
    ref = gait_phase_reference(gait, LEGS)
    assert ref.heel_strike is not None
    half, rate = ref.heel_strike
    for theta1, s in ((-half, TOE_OFF_FRACTION), (0.0, 0.8), (half, 1.0)):
        hip, knee = gait.angles.evaluate(s)[0]
        np.testing.assert_allclose(ref.desired(theta1, 0.0)[0], [-hip, knee], atol=1e-5)
    psi_t, theta3 = ref.desired(half, 0.0)[0]
    assert abs(foot_height(LEGS, np.array([half, psi_t - half, theta3, 0, 0, 0]))) < 1e-5
    stride = gait.stride_s or 1.1
    assert rate == pytest.approx(2 * half / ((1 - TOE_OFF_FRACTION) * stride), rel=1e-12)
    # the rates follow the phase: v_d = S'(theta1) theta1'
    q0 = ref.desired(0.1, 0.0)[0]
    q1 = ref.desired(0.1 + 1e-6, 0.0)[0]
    np.testing.assert_allclose(ref.desired(0.1, 2.0)[1], 2.0 * (q1 - q0) / 1e-6, atol=1e-5)


def test_the_biped_walks_level_ground_tracking_the_normal_gait() -> None:
    """Computed torque on the normal gait's swing, a push-off of 0.6: a stable level gait
    (found from the reference's own heel-strike guess), whose swing leg follows its targets
    within 2 deg once the heel strike's error (about 12 deg at the thigh) has decayed, over
    the last 70 % of the step (not exactly: the targets' acceleration leaves out ``S'(theta1)
    theta1''``, the stance acceleration the torque itself changes; biped.py's docstring)."""
    p = BipedParameters(push_off=0.6, reference="normal")
    walker = BipedWalker(p, 0.0)
    cycle = find_gait(walker, walker.starting_guesses()[0])
    assert cycle is not None and cycle.stable
    assert np.all(np.abs(cycle.multipliers) < 0.9)
    s = actuation_samples(walker, cycle.z)
    late = s["t"] >= 0.3 * s["t"][-1]
    error = np.abs(s["q_swing"] - s["q_target"])
    assert error[0, 0] > math.radians(10.0)  # the heel strike leaves the thigh off its target
    assert error[late].max() < math.radians(2.0), math.degrees(error[late].max())
    assert np.all(np.diff(s["theta1"]) > 0)  # the phase variable grows over the step


def test_gait_references_refuse_what_makes_no_step(tmp_path, capsys) -> None:
    """A gait whose heel-strike pose puts the foot under the hip (all angles 0), a toe-off
    outside [0.3, 0.9], a missing gait file (one line, exit 2) and --reference on another
    walker are refused."""
    zeros = np.zeros((2, 1))
    still = ClinicalGait(FourierSeries(1.0, np.zeros(2), zeros, zeros), name="still")
    with pytest.raises(InvalidParameterError, match="no step"):
        gait_phase_reference(still, LEGS)
    with pytest.raises(InvalidParameterError, match="toe_off_fraction"):
        BipedParameters(toe_off_fraction=0.95)
    assert WalkCell(model="biped", reference="normal").parameters().reference == "normal"
    with pytest.raises(InvalidParameterError, match="reference applies to model biped"):
        WalkCell(model="kneed", reference="normal")
    from swingleg_pin.cli import main

    for args, message in (
        (["--model", "biped", "--reference", str(tmp_path / "no.csv")], "gait file not found"),
        (["--model", "kneed", "--knee", "stop", "--reference", "normal"], "--reference"),
    ):
        code = main(["walk", "--slope-deg", "0", *args, "--no-figures",
                     "--out", str(tmp_path / "w")])  # fmt: skip
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and message in err[0], err
        assert not (tmp_path / "w").exists()
