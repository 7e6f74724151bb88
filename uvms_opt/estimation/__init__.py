"""State estimation: the estimator contract, measurement noise, the EKF of (9)–(15)."""

from .base import Estimator, StateEstimate
from .ekf import (
    ExtendedKalmanFilter,
    Prediction,
    default_initial_covariance,
    default_process_noise,
    typical_forces,
)
from .noise import MeasurementNoise, paper_noise

__all__ = [
    "Estimator",
    "ExtendedKalmanFilter",
    "MeasurementNoise",
    "Prediction",
    "StateEstimate",
    "default_initial_covariance",
    "default_process_noise",
    "paper_noise",
    "typical_forces",
]
