"""EKF settings from the scenario file (``[estimator]``)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model.uvms import UVMSModel
from ..validation import choice, flag, number
from .ekf import ExtendedKalmanFilter, default_initial_covariance, default_process_noise

__all__ = ["EkfConfig"]


@dataclass(frozen=True)
class EkfConfig:
    """How the EKF's covariances are set (module docstring of :mod:`.ekf`).

    Attributes
    ----------
    prediction
        ``"rk4"`` or ``"euler"``.
    model_error
        Relative force error behind Q on ζ [-].
    disturbance_time
        T_d [s] of the disturbance random walk (augmented filter).
    augment
        Carry the lumped disturbance as a random-walk state for every
        controller (the H∞-EKF baseline always does): the state estimate is
        then not biased by the payload and current the nominal model does not
        know; the controller still uses its own disturbance estimate (IDC).
    zeta_sigma
        Initial σ of ζ in P0 [m/s, rad/s] (the runs start at rest).
    sigma_floor
        Least standard deviation in R [m, rad], so that R stays definite when
        a scenario switches the sensor noise off.
    """

    prediction: str = "rk4"
    model_error: float = 0.1
    disturbance_time: float = 5.0
    sigma_floor: float = 1e-4
    zeta_sigma: float = 0.1
    augment: bool = False

    @classmethod
    def from_table(cls, d: Mapping[str, Any], n_dof: int = 9) -> EkfConfig:
        """Validated from the ``[estimator]`` table."""
        p = "estimator"
        return cls(
            prediction=choice(d, "prediction", ("rk4", "euler"), p),
            model_error=number(d, "model_error", 0.0, 10.0, p),
            disturbance_time=number(d, "disturbance_time", 1e-3, 1e4, p),
            sigma_floor=number(d, "sigma_floor", 1e-9, 1.0, p),
            zeta_sigma=number(d, "zeta_sigma", 1e-6, 10.0, p),
            augment=flag(d, "augment", p),
        )

    def build(
        self,
        model: UVMSModel,
        dt: float,
        measurement_variance: np.ndarray,
        augment_disturbance: bool,
        xi0: np.ndarray,
    ) -> ExtendedKalmanFilter:
        """The filter on ``model`` with R = diag(``measurement_variance``), started at ξ0, ζ = 0."""
        Q = default_process_noise(
            model, dt, augment_disturbance, xi0, self.model_error, self.disturbance_time
        )
        P0 = default_initial_covariance(
            model, augment_disturbance, measurement_variance, self.zeta_sigma
        )
        return ExtendedKalmanFilter(
            model, dt, Q, measurement_variance, P0, xi0, np.zeros(model.n_dof),
            augment_disturbance=augment_disturbance, prediction=self.prediction,
        )  # fmt: skip
