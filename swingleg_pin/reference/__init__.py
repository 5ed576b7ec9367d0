"""Gait references: Fourier series, gait data files, strides of a trial, joint trajectories."""

from swingleg_pin.reference.files import GaitColumns, GaitTrial, read_gait_file
from swingleg_pin.reference.fourier import FourierSeries, estimate_period, fit_fourier
from swingleg_pin.reference.gait import (
    DEFAULT_SPEED,
    DEFAULT_STRIDE_S,
    ClinicalGait,
    FitReport,
    JointReference,
    MeasuredGait,
    gait_reference,
    load_gait,
    load_gait_coefficients,
    normal_gait,
)
from swingleg_pin.reference.spline import SplineSeries, smooth_channels
from swingleg_pin.reference.strides import MeanCycle, Strides, detect_strides, mean_cycle

__all__ = [
    "DEFAULT_SPEED",
    "DEFAULT_STRIDE_S",
    "ClinicalGait",
    "FitReport",
    "FourierSeries",
    "GaitColumns",
    "GaitTrial",
    "JointReference",
    "MeanCycle",
    "MeasuredGait",
    "SplineSeries",
    "Strides",
    "detect_strides",
    "estimate_period",
    "fit_fourier",
    "gait_reference",
    "load_gait",
    "load_gait_coefficients",
    "mean_cycle",
    "normal_gait",
    "read_gait_file",
    "smooth_channels",
]
