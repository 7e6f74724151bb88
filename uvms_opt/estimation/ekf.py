r"""Extended Kalman filter (9)–(15) of the UVMS, optionally with a disturbance state.

State ``X = [ξ; ζ]`` (2(6+n)), or ``X = [ξ; ζ; d]`` (2(6+n) + k) with the lumped
generalized disturbance d on k chosen channels as a random walk. Model, on the
nominal (controller's) system in still water:

.. math::

    ξ̇ = J_ξ^{-1}(ξ)\, ζ, \qquad
    ζ̇ = M(ξ)^{-1} (τ + S d − n(ξ, ζ)), \qquad ḋ = 0,

measurement ``Z = h(X) = ξ``, ``H = [I 0]``. The kernels are in
:mod:`.ekf_kernels`, the default covariances in :mod:`.ekf_noise`; the
readings of (9)–(15) and the measured behaviour are in ``docs/model.md`` §9,
"EKF".
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np
import numpy.typing as npt

from ..exceptions import ParameterError
from ..model.uvms import UVMSModel
from .base import Estimator, StateEstimate
from .ekf_kernels import (
    _correct,
    _derivative,
    _derivative_and_jacobian,
    _predict,
    _step,
    _wrap_to_pi,
)
from .ekf_noise import (
    DISTURBANCE_TIME,
    MODEL_ERROR,
    _channels,
    _covariance,
    _finite_vector,
    _period,
    default_initial_covariance,
    default_process_noise,
    typical_forces,
)
from .noise import paper_noise

__all__ = [
    "DISTURBANCE_TIME",
    "MODEL_ERROR",
    "ExtendedKalmanFilter",
    "Prediction",
    "default_initial_covariance",
    "default_process_noise",
    "typical_forces",
]


class Prediction(StrEnum):
    r"""How the mean is propagated over one period.

    Over one control period Δt with the applied generalized force τ held: the
    mean by one classical RK4 step of f (default) or by the paper's Euler step
    ``X⁻ = X̂ + Δt f(X̂, τ)``; the covariance ``P⁻ = Φ P Φᵀ + Q`` with
    ``Φ = I + Δt ∂f/∂X`` at X̂ in both cases. RK4 is the default because through
    a dropout the filter integrates the model alone, where Euler steps drift
    (``docs/model.md`` §9); with a measurement every period the two give the
    same RMS errors. RK4 costs three forward-dynamics evaluations more.
    """

    RK4 = "rk4"
    """One classical Runge–Kutta step of f (default)."""
    EULER = "euler"
    """``X⁻ = X̂ + Δt f(X̂, τ)`` as printed in (9)."""


class ExtendedKalmanFilter(Estimator):
    """EKF of (9)–(15) on the nominal model, optionally with a disturbance state.

    The model is the module docstring's; the prediction :class:`Prediction`'s,
    with Φ from the Jacobian of :mod:`.ekf_kernels`. **Correction** (13)–(15):
    innovation ``y = z − ξ̂⁻`` with the Euler-angle components wrapped to
    (−π, π], ``S = P_ξξ + R`` (Cholesky), ``K = P Hᵀ S^{-1}``, ``X̂ = X̂⁻ + K y``,
    Joseph form ``P = (I − KH) P (I − KH)ᵀ + K R Kᵀ``, symmetrized; the
    estimated Euler angles are wrapped after every step. Covariances may be
    given as matrices or as their diagonals (variances, 1-D); N = 2(6+n), or
    2(6+n) + k with ``augment_disturbance`` on k disturbance channels.

    Parameters
    ----------
    model
        The nominal model (the controller's: no current, no payload).
    dt
        Control period Δt [s], > 0.
    Q
        Process noise per period (N, N) or (N,), symmetric positive
        semidefinite; default :func:`default_process_noise`.
    R
        Measurement noise (6+n, 6+n) or (6+n,) [m², rad²], symmetric positive
        definite; default the paper's sensor variances
        (``paper_noise(n).covariance``).
    P0
        Initial covariance (N, N) or (N,), symmetric positive semidefinite;
        default :func:`default_initial_covariance` with ξ's block diag(R).
    xi0, zeta0
        Initial state (6+n,) [m, rad], [m/s, rad/s]; default the model's
        initial state.
    d0
        Initial disturbance (6+n,) [N, N·m] (only with
        ``augment_disturbance``); default 0.
    augment_disturbance
        Carry the lumped disturbance d as a random-walk state:
        ``ζ̇ = M^{-1}(τ + S d − n)``, ``ḋ = 0``.
    prediction
        ``"rk4"`` (default) or ``"euler"``, see :class:`Prediction`.
    disturbance_channels
        Indices of the coordinates d acts on (S selects them; the estimate's
        ``disturbance`` is 0 on the others); default all 6+n. A payload acts
        on heave, pitch and the joints only (docs/model.md §9).

    Raises
    ------
    DimensionError
        An array of the wrong shape (named ``ekf.Q``, ``ekf.xi0``, ...).
    ParameterError
        Non-finite values, a covariance that is not symmetric positive
        (semi)definite, dt ≤ 0, d0 without augmentation, an unknown prediction.
    """

    def __init__(
        self,
        model: UVMSModel,
        dt: float,
        Q: npt.ArrayLike | None = None,
        R: npt.ArrayLike | None = None,
        P0: npt.ArrayLike | None = None,
        xi0: npt.ArrayLike | None = None,
        zeta0: npt.ArrayLike | None = None,
        d0: npt.ArrayLike | None = None,
        augment_disturbance: bool = False,
        prediction: Prediction | str = Prediction.RK4,
        disturbance_channels: npt.ArrayLike | None = None,
    ) -> None:
        self.model = model
        self.dt = _period(dt)
        self.augment_disturbance = bool(augment_disturbance)
        try:
            self.prediction = Prediction(prediction)
        except ValueError:
            choices = ", ".join(p.value for p in Prediction)
            raise ParameterError(
                "ekf.prediction", f"expected one of {choices}, got {prediction!r}"
            ) from None
        m = model.n_dof
        self._m = m
        if disturbance_channels is not None and not self.augment_disturbance:
            raise ParameterError(
                "ekf.disturbance_channels", "given without augment_disturbance=True"
            )
        self.disturbance_channels = (
            _channels(disturbance_channels, m) if self.augment_disturbance
            else np.zeros(0, dtype=np.int64)
        )  # fmt: skip
        """Coordinates whose disturbance the state carries (k,), empty without it."""
        self.n_states = 2 * m + self.disturbance_channels.shape[0]
        """Size N of the filter state, 2(6+n) + k."""
        n_x = self.n_states

        if R is None:
            R = paper_noise(model.n_joints).covariance
        self.R = _covariance(R, "ekf.R", m, definite=True)
        """Measurement noise (6+n, 6+n) [m², rad²]."""
        if Q is None:
            Q = default_process_noise(
                model, self.dt, self.augment_disturbance,
                disturbance_channels=self.disturbance_channels,
            )  # fmt: skip
        self.Q = _covariance(Q, "ekf.Q", n_x, definite=False)
        """Process noise per period (N, N)."""
        if P0 is None:
            P0 = default_initial_covariance(
                model, self.augment_disturbance, np.diag(self.R),
                disturbance_channels=self.disturbance_channels,
            )  # fmt: skip
        self.P0 = _covariance(P0, "ekf.P0", n_x, definite=False)
        """Initial covariance (N, N)."""
        for cov in (self.R, self.Q, self.P0):
            cov.setflags(write=False)

        if d0 is not None and not self.augment_disturbance:
            raise ParameterError("ekf.d0", "given without augment_disturbance=True")
        self._d0 = np.zeros(m) if d0 is None else _finite_vector(d0, "ekf.d0", m)
        xi_init, zeta_init = model.initial_state()
        xi_init = xi_init if xi0 is None else _finite_vector(xi0, "ekf.xi0", m)
        zeta_init = zeta_init if zeta0 is None else _finite_vector(zeta0, "ekf.zeta0", m)

        k = model._a  # the packed arrays of the compiled kernels
        self._kernel_args = (
            k.mount_rotation, k.mount_position, k.dh, k.I_rb, k.I_a, k.I_total, k.restoring,
            k.D_quadratic, k.D_lift, k.link_hydro, k.rho, k.strips,
        )  # fmt: skip
        self._x = np.zeros(n_x)
        self._P = self.P0.copy()
        self._shape = (m,)
        self._no_z = np.zeros(m)  # the z of a step without a measurement (not read)
        self._corrected = True
        self._set_state(xi_init, zeta_init)

    # ---------------------------------------------------------------- contract
    def reset(self, xi: np.ndarray, zeta: np.ndarray) -> None:
        """Restart from (ξ, ζ) (6+n,) with P0 and d0; Euler angles wrapped."""
        m = self._m
        self._set_state(_finite_vector(xi, "xi", m), _finite_vector(zeta, "zeta", m))

    def predict(self, tau: np.ndarray) -> None:
        """Propagate X̂ and P over Δt with the applied τ (6+n,) [N, N·m] held.

        Raises
        ------
        DimensionError, ParameterError
            ``tau`` of the wrong shape or not finite.
        """
        tau = _finite_vector(tau, "tau", self._m)
        self._x, self._P = _predict(
            self._x, self._P, tau, self.Q, self.dt, self.prediction is Prediction.RK4,
            self.disturbance_channels, *self._kernel_args,
        )  # fmt: skip
        self._corrected = False

    def step(self, z: np.ndarray | None, tau: np.ndarray) -> StateEstimate:
        """:meth:`predict` with τ (6+n,), then :meth:`correct` with z (or None), in one kernel.

        The same numbers as the two calls; float vectors of the right shape go
        straight to the compiled step, anything else through the checks of
        :meth:`predict` and :meth:`correct` (which raise on bad input).
        """
        shape = self._shape
        if (
            type(tau) is np.ndarray
            and tau.dtype == np.float64
            and tau.shape == shape
            and tau.flags.c_contiguous
            and (
                z is None
                or (
                    type(z) is np.ndarray
                    and z.dtype == np.float64
                    and z.shape == shape
                    and z.flags.c_contiguous
                )
            )
        ):
            measured = z is not None
            z_in = self._no_z if z is None else z
            ok, x, cov = _step(
                self._x, self._P, tau, z_in, measured, self.Q,
                self.R, self.dt, self.prediction is Prediction.RK4, self.disturbance_channels,
                *self._kernel_args,
            )  # fmt: skip
            if ok:
                self._x, self._P, self._corrected = x, cov, measured
                return self.estimate
        self.predict(tau)
        return self.correct(z)

    def correct(self, z: np.ndarray | None) -> StateEstimate:
        """Fuse z = ξ + noise (6+n,) [m, rad]; None (dropout) keeps the prediction.

        Raises
        ------
        DimensionError, ParameterError
            ``z`` of the wrong shape or not finite.
        """
        if z is None:
            self._corrected = False
        else:
            z = _finite_vector(z, "z", self._m)
            self._x, self._P = _correct(self._x, self._P, z, self.R)
            self._corrected = True
        return self.estimate

    @property
    def estimate(self) -> StateEstimate:
        """The current estimate (copies); ``corrected`` False after a predict or a dropout."""
        m = self._m
        return StateEstimate(
            xi=self._x[:m].copy(),
            zeta=self._x[m : 2 * m].copy(),
            covariance=self._P.copy(),
            disturbance=self._disturbance() if self.augment_disturbance else None,
            corrected=self._corrected,
        )

    def _disturbance(self) -> np.ndarray:
        """d̂ (6+n,) [N, N·m]: the state's channels, 0 on the others."""
        d = np.zeros(self._m)
        d[self.disturbance_channels] = self._x[2 * self._m :]
        return d

    # ---------------------------------------------------------------- model access
    @property
    def state(self) -> np.ndarray:
        """X̂ = [ξ̂; ζ̂(; d̂)] (N,), a copy."""
        return self._x.copy()

    def state_derivative(self, x: npt.ArrayLike, tau: npt.ArrayLike) -> np.ndarray:
        """f(X, τ) (N,) of the filter's model for X (N,) and τ (6+n,)."""
        x = _finite_vector(x, "x", self.n_states)
        tau = _finite_vector(tau, "tau", self._m)
        return _derivative(x, tau, self.disturbance_channels, *self._kernel_args)

    def state_jacobian(self, x: npt.ArrayLike, tau: npt.ArrayLike) -> np.ndarray:
        """∂f/∂X (N, N) at X (N,) and τ (6+n,), as used for Φ = I + Δt ∂f/∂X."""
        x = _finite_vector(x, "x", self.n_states)
        tau = _finite_vector(tau, "tau", self._m)
        return _derivative_and_jacobian(x, tau, self.disturbance_channels, *self._kernel_args)[1]

    def _set_state(self, xi: np.ndarray, zeta: np.ndarray) -> None:
        m = self._m
        x = np.zeros(self.n_states)
        x[:m] = xi
        x[3:6] = [float(_wrap_to_pi(v)) for v in x[3:6]]
        x[m : 2 * m] = zeta
        if self.augment_disturbance:
            x[2 * m :] = self._d0[self.disturbance_channels]
        self._x = x
        self._P = self.P0.copy()
        self._corrected = True

    def __repr__(self) -> str:
        return (
            f"ExtendedKalmanFilter(n_states={self.n_states}, dt={self.dt}, "
            f"prediction={self.prediction.value!r})"
        )
