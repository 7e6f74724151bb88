"""State estimation: the estimator contract, measurement noise, the EKF of (9)–(15)."""

from .base import Estimator, StateEstimate
from .noise import MeasurementNoise, paper_noise

__all__ = ["Estimator", "MeasurementNoise", "StateEstimate", "paper_noise"]
