"""EKF settings from the scenario file (``[estimator]``)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import ParameterError
from ..model.coordinates import coordinate_names
from ..model.uvms import UVMSModel
from ..validation import choice, flag, number
from .ekf import ExtendedKalmanFilter, default_initial_covariance, default_process_noise

__all__ = ["EkfConfig"]


def _channel_indices(value: Any, n_dof: int, path: str) -> tuple[int, ...] | None:
    """``"all"`` (None) or a list of coordinate names as indices."""
    names = coordinate_names(n_dof - 6)
    if value == "all":
        return None
    if (
        not isinstance(value, (list, tuple))
        or not value
        or any(v not in names for v in value)
        or len(set(value)) != len(value)
    ):
        raise ParameterError(
            f"{path}.disturbance_channels",
            f'expected "all" or a list of distinct names from {list(names)}, got {value!r}',
        )
    return tuple(sorted(names.index(v) for v in value))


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
    disturbance_channels
        Indices (into ξ's coordinates) of the channels whose disturbance the
        augmented filter carries as states, or None for all. A payload acts
        on heave, pitch and the joints only; a disturbance state on every
        channel also lets the filter explain the sensors' constant offsets
        and its own model error as forces, which costs accuracy
        (docs/model.md §9).
    """

    prediction: str = "rk4"
    model_error: float = 0.1
    disturbance_time: float = 5.0
    sigma_floor: float = 1e-4
    zeta_sigma: float = 0.1
    augment: bool = False
    disturbance_channels: tuple[int, ...] | None = None

    @classmethod
    def from_table(cls, d: Mapping[str, Any], n_dof: int) -> EkfConfig:
        """Validated from the ``[estimator]`` table, for ``n_dof`` = 6 + n coordinates."""
        p = "estimator"
        return cls(
            prediction=choice(d, "prediction", ("rk4", "euler"), p),
            model_error=number(d, "model_error", 0.0, 10.0, p),
            disturbance_time=number(d, "disturbance_time", 1e-3, 1e4, p),
            sigma_floor=number(d, "sigma_floor", 1e-9, 1.0, p),
            zeta_sigma=number(d, "zeta_sigma", 1e-6, 10.0, p),
            augment=flag(d, "augment", p),
            disturbance_channels=_channel_indices(d.get("disturbance_channels", "all"), n_dof, p),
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
        channels = self.disturbance_channels if augment_disturbance else None
        Q = default_process_noise(
            model, dt, augment_disturbance, xi0, self.model_error, self.disturbance_time,
            channels,
        )  # fmt: skip
        P0 = default_initial_covariance(
            model, augment_disturbance, measurement_variance, self.zeta_sigma, channels
        )
        return ExtendedKalmanFilter(
            model, dt, Q, measurement_variance, P0, xi0, np.zeros(model.n_dof),
            augment_disturbance=augment_disturbance, prediction=self.prediction,
            disturbance_channels=channels,
        )  # fmt: skip
