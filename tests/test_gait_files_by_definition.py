"""reference/gait.py's files and reports by definition (issue 31): a coefficient file read
back, its fit errors, every malformed one refused naming the file, load_gait's refusals, a
cycle's own checks, and a fit report as JSON by hand."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from swingleg_pin.errors import GaitDataError, InvalidParameterError
from swingleg_pin.reference.fourier import FourierSeries
from swingleg_pin.reference.gait import (
    ClinicalGait,
    FitReport,
    load_gait,
    load_gait_coefficients,
    normal_gait,
)


def _coefficients(**extra) -> dict:
    return {"angles_deg": {"mean": [10.0, 20.0], "cos": [[5.0], [-30.0]], "sin": [[2.0], [1.0]]},
            **extra}  # fmt: skip


def test_a_coefficient_file_is_read_in_radians(tmp_path) -> None:
    path = tmp_path / "mine.json"
    path.write_text(json.dumps(_coefficients(
        pelvis_m={"mean": [0.0, 0.0], "cos": [[0.01], [0.02]], "sin": [[0.0], [0.005]]},
        stride_s=1.1, fit_error_deg={"hip_flexion": {"max": 1.5, "rms": 0.5},
                                     "pelvis_up": {"max": 9.0, "rms": 9.0}})))  # fmt: skip
    gait = load_gait_coefficients(path)
    assert gait.name == "mine" and gait.stride_s == 1.1
    s = np.array([0.0, 0.25])
    expected = np.radians([[10 + 5, 10 + 2], [20 - 30, 20 + 1]])
    np.testing.assert_allclose(gait.angles.sample(s), expected, atol=1e-12)
    np.testing.assert_allclose(gait.pelvis.sample(s), [[0.01, 0.0], [0.02, 0.005]], atol=1e-12)
    fit = gait.fit
    assert (fit.follow, fit.stride_s, fit.strides_detected, fit.stride_source) == (
        "cycle", 1.1, 1, "coefficients")  # fmt: skip
    assert fit.residual == {"hip_flexion": (math.radians(1.5), math.radians(0.5))}
    assert fit.estimate_at_edge is False and fit.as_dict()["estimate_at_edge"] is False
    # a name of its own; no stride; fit errors that are not a table give no report
    path.write_text(json.dumps(_coefficients(name="A", fit_error_deg={"hip_flexion": 3})))
    gait = load_gait_coefficients(path)
    assert gait.name == "A" and gait.stride_s is None and gait.fit is None
    assert gait.pelvis is None
    # the built-in normal gait is such a file
    normal = normal_gait()
    assert normal.name == "normal" and normal.fit is not None


@pytest.mark.parametrize(
    "doc, what",
    [
        ([1, 2], "TypeError: not a JSON object"),
        ({"name": "x"}, "its key 'angles_deg' is missing"),
        ({"angles_deg": {"mean": [1, 2], "cos": [[1]], "sin": [[1], [1]]}}, ""),
    ],
)
def test_a_malformed_coefficient_file_is_refused_by_name(tmp_path, doc, what) -> None:
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(GaitDataError) as err:
        load_gait_coefficients(path)
    message = str(err.value)
    assert message.startswith(f"{path}: ")
    if what:
        assert message == (f"{path}: not a gait coefficient file as scripts/fit_gait.py writes "
                           f"them ({what}; expected 'angles_deg' with 'mean', 'cos', 'sin')")
    path.write_text(json.dumps(_coefficients(name=3)))
    with pytest.raises(GaitDataError, match=r"'name' must be a string, got 3$"):
        load_gait_coefficients(path)
    path.write_text(json.dumps(_coefficients(stride_s=50.0)))
    with pytest.raises(GaitDataError, match=rf"^{path}: 'stride_s' \(s\)"):
        load_gait_coefficients(path)


def test_load_gaits_refusals(tmp_path) -> None:
    with pytest.raises(InvalidParameterError) as err:
        load_gait("normal", follow="stride")
    assert str(err.value) == "follow must be 'cycle' or 'trial', got 'stride'"
    with pytest.raises(InvalidParameterError) as err:
        load_gait("normal", follow="trial")
    assert str(err.value) == "the built-in 'normal' gait is a cycle: follow='cycle'"
    assert load_gait("normal").name == normal_gait().name
    missing = tmp_path / "none.csv"
    with pytest.raises(GaitDataError) as err:
        load_gait(missing)
    assert str(err.value) == (
        f"{missing}: gait file not found (--gait takes 'normal', a gait file .csv, .mot or "
        ".sto, or a coefficient file .json)"
    )
    coeffs = tmp_path / "c.json"
    coeffs.write_text(json.dumps(_coefficients()))
    for kwargs in ({"follow": "trial"}, {"stride_starts": [0.0, 1.0]}):
        with pytest.raises(InvalidParameterError) as err:
            load_gait(coeffs, **kwargs)
        assert str(err.value) == f"{coeffs}: a coefficient file is a cycle, not a trial"
    assert isinstance(load_gait(coeffs), ClinicalGait)
    trial = tmp_path / "t.csv"
    t = np.arange(0.0, 3.0, 0.01)
    rows = "\n".join(f"{x},{20 * math.cos(2 * math.pi * x)},{-30 - 25 * math.sin(2 * math.pi * x)}"
                     for x in t)  # fmt: skip
    trial.write_text("time,hip_flexion_r_deg,knee_angle_r_deg\n" + rows + "\n")
    for kwargs in ({"stride_s": 1.0}, {"stride_starts": [0.0, 1.0]}):
        with pytest.raises(InvalidParameterError) as err:
            load_gait(trial, follow="trial", **kwargs)
        assert str(err.value) == ("stride_s and stride_starts do not apply to follow='trial' "
                                  "(the run follows the trial's own time)")  # fmt: skip
    assert load_gait(trial, follow="trial").fit.follow == "trial"
    assert load_gait(trial).fit.follow == "cycle"


def test_a_cycles_own_checks() -> None:
    one = FourierSeries(1.0, np.zeros(1), np.zeros((1, 1)), np.zeros((1, 1)))
    two = FourierSeries(1.0, np.zeros(2), np.zeros((2, 1)), np.zeros((2, 1)))
    slow = FourierSeries(2.0, np.zeros(2), np.zeros((2, 1)), np.zeros((2, 1)))
    for kwargs, message in (
        ({"angles": one}, "gait angles must be 2 channels with period 1 (cycle fraction)"),
        ({"angles": slow}, "gait angles must be 2 channels with period 1 (cycle fraction)"),
        ({"angles": two, "pelvis": one}, "pelvis motion must be 2 channels with period 1 "
                                         "(cycle fraction)"),
        ({"angles": two, "pelvis": slow}, "pelvis motion must be 2 channels with period 1 "
                                          "(cycle fraction)"),
        ({"angles": two, "pelvis_tilt": two}, "pelvis tilt must be 1 channel with period 1 "
                                              "(cycle fraction)"),
        ({"angles": two, "ankle": two}, "ankle angle must be 1 channel with period 1 "
                                        "(cycle fraction)"),
    ):  # fmt: skip
        with pytest.raises(GaitDataError) as err:
            ClinicalGait(**kwargs)
        assert str(err.value) == message
    ClinicalGait(two, two, pelvis_tilt=one, ankle=one)


def _rounded(doc):
    """``doc`` with every float rounded to 12 digits (radians to degrees and back)."""
    if isinstance(doc, dict):
        return {k: _rounded(v) for k, v in doc.items()}
    return round(doc, 12) if isinstance(doc, float) else doc


def test_a_fit_report_as_json_by_hand() -> None:
    r = math.radians
    report = FitReport("cycle", 1.05, 4, 0.02, "detected", True,
                       {"hip_flexion": (r(2.0), r(0.5)), "knee_flexion": (r(4.0), r(1.5)),
                        "pelvis_up": (0.003, 0.001)},
                       {"hip_flexion": r(1.0), "pelvis_up": 0.002}, 1.3)  # fmt: skip
    doc = _rounded(report.as_dict())
    assert doc == _rounded({
        "follow": "cycle", "stride_s": 1.05, "strides_detected": 4, "stride_sd_s": 0.02,
        "stride_source": "detected", "estimate_at_edge": True,
        "fit_residual_deg": {"hip_flexion": {"max": 2.0, "rms": 0.5},
                             "knee_flexion": {"max": 4.0, "rms": 1.5}},
        "fit_residual_m": {"pelvis_up": {"max": 0.003, "rms": 0.001}},
        "between_stride_sd_deg": {"hip_flexion": 1.0},
    })  # fmt: skip
    assert list(doc) == ["follow", "stride_s", "strides_detected", "stride_sd_s",
                         "stride_source", "estimate_at_edge", "fit_residual_deg",
                         "fit_residual_m", "between_stride_sd_deg"]  # fmt: skip
    residual = report.angle_residual_deg()
    assert list(residual) == ["hip_flexion", "knee_flexion"]
    assert residual["hip_flexion"] == pytest.approx((2.0, 0.5))
    assert residual["knee_flexion"] == pytest.approx((4.0, 1.5))
    assert report.worst_rms_deg() == ("knee_flexion", pytest.approx(1.5))
    no_sd = FitReport("trial", None, 0, None, "trial", False, {"hip_flexion": (0.1, 0.05)},
                      None, None)  # fmt: skip
    assert "between_stride_sd_deg" not in no_sd.as_dict()


def test_the_worst_residual_is_the_largest_not_the_last_name() -> None:
    """``worst_rms_deg`` takes the angle with the largest RMS residual (the hip's here, though
    ``knee_flexion`` and ``pelvis_tilt`` sort after it), the pelvis's metres left out."""
    from swingleg_pin.reference.gait import FitReport

    residual = {"hip_flexion": (0.1, math.radians(2.0)), "knee_flexion": (0.1, math.radians(0.5)),
                "pelvis_tilt": (0.1, math.radians(1.0)), "pelvis_up": (5.0, 5.0)}  # fmt: skip
    report = FitReport("cycle", 1.1, 3, 0.01, "detected", False, residual, None, None)
    name, value = report.worst_rms_deg()
    assert name == "hip_flexion" and value == pytest.approx(2.0, rel=1e-12)
