"""Gait references: Fourier series, gait data files, joint trajectories."""

from swingleg_pin.reference.files import GaitColumns, GaitTrial, read_gait_file
from swingleg_pin.reference.fourier import FourierSeries, estimate_period, fit_fourier
from swingleg_pin.reference.gait import (
    DEFAULT_SPEED,
    DEFAULT_STRIDE_S,
    ClinicalGait,
    JointReference,
    gait_reference,
    load_gait,
    load_gait_coefficients,
    normal_gait,
)

__all__ = [
    "DEFAULT_SPEED",
    "DEFAULT_STRIDE_S",
    "ClinicalGait",
    "FourierSeries",
    "GaitColumns",
    "GaitTrial",
    "JointReference",
    "estimate_period",
    "fit_fourier",
    "gait_reference",
    "load_gait",
    "load_gait_coefficients",
    "normal_gait",
    "read_gait_file",
]
