r"""The EKF linearized at a point, its gain frozen at the steady state, and its noise in IDC.

At the filter state X̂ and applied force τ, the EKF's own transition
Φ = I + Δt ∂f/∂X (:meth:`ExtendedKalmanFilter.state_jacobian`, the Φ its
covariance prediction uses), H = [I 0], and its Q and R define the
steady-state Kalman filter: P⁻ the stabilizing solution of the discrete
Riccati equation (``control.dlqe``), the filter gain
:math:`K = P^- H^T (H P^- H^T + R)^{-1}` held fixed. With
:math:`\hat X_k = Φ \hat X_{k−1} + K (z_k − H Φ \hat X_{k−1})` the estimation
error :math:`\tilde X = \hat X − X` obeys

.. math::

    \tilde X_k = (I − K H) Φ\, \tilde X_{k−1} − (I − K H) w_k + K v_k,

so the estimator's poles are the eigenvalues of :math:`(I − K H) Φ` (those of
``dlqe``'s :math:`Φ − L H`, L = ΦK). Their equivalent continuous poles
:math:`\ln z / Δt` give the natural frequencies and damping ratios
(``control.damp``).

**Sensor noise through IDC.** With only the measurement noise v (covariance
R, white; its mean is a bias no filter removes), the velocity estimate's
error is :math:`\tilde ζ_k = C_ζ \tilde X_k`, and IDC turns it into
:math:`\hat δ_k = β \hat δ_{k−1} + \frac{1 − β}{Δt} M^* (\tilde ζ_k − \tilde ζ_{k−1})`
(:mod:`uvms_opt.analysis.idc`). :func:`estimator_noise` returns the stationary
standard deviation of that δ̂ per channel from the discrete Lyapunov equation
of the series system. It leaves out the closed loop's reaction to the noise
(the noisy command moves the plant, which the next δ̄ sees again); the
measured residual of a run includes it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.linalg

from ..estimation.ekf import ExtendedKalmanFilter
from ..exceptions import ParameterError

__all__ = ["EstimatorLinearization", "ekf_linearization", "estimator_noise"]


@dataclass(frozen=True, eq=False)
class EstimatorLinearization:
    """The steady-state EKF at one point.

    Attributes
    ----------
    dt
        Period [s].
    Phi
        Transition Φ = I + Δt ∂f/∂X (N, N).
    H
        Measurement matrix [I 0] (m, N).
    Q, R
        Process (N, N) and measurement (m, m) noise of the filter.
    P_prior
        Steady-state predicted covariance P⁻ (N, N).
    gain
        Frozen filter gain K (N, m).
    system
        ``control.StateSpace`` (discrete, dt) of the error X̃: inputs [w (N); v (m)],
        output X̃ (N).
    poles
        Eigenvalues of (I − KH)Φ (N,) (z-plane), sorted by modulus, largest first.
    natural_frequency
        Of the equivalent continuous poles ln z/Δt (N,) [rad/s].
    damping
        Their damping ratios (N,) [-].
    """

    dt: float
    Phi: np.ndarray
    H: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    P_prior: np.ndarray
    gain: np.ndarray
    system: ct.StateSpace
    poles: np.ndarray
    natural_frequency: np.ndarray
    damping: np.ndarray

    @property
    def spectral_radius(self) -> float:
        """The largest |z| of the estimator poles [-]."""
        return float(np.abs(self.poles).max())

    @property
    def error_matrix(self) -> np.ndarray:
        """(I − KH)Φ (N, N)."""
        return np.asarray(self.system.A)


def ekf_linearization(
    ekf: ExtendedKalmanFilter, x: np.ndarray, tau: np.ndarray
) -> EstimatorLinearization:
    """The EKF ``ekf`` linearized at its state X = ``x`` (N,) and applied force τ (6+n,)."""
    n_x = ekf.n_states
    m = ekf.R.shape[0]
    phi = np.eye(n_x) + ekf.dt * ekf.state_jacobian(x, tau)
    H = np.hstack([np.eye(m), np.zeros((m, n_x - m))])
    Q = np.asarray(ekf.Q)
    R = np.asarray(ekf.R)
    _L, P, _E = ct.dlqe(phi, np.eye(n_x), H, Q, R)
    P = 0.5 * (P + P.T)
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    A = (np.eye(n_x) - K @ H) @ phi
    B = np.hstack([-(np.eye(n_x) - K @ H), K])
    sys = ct.ss(A, B, np.eye(n_x), np.zeros((n_x, n_x + m)), ekf.dt, name="ekf_error")
    wn, zeta, poles = ct.damp(sys, doprint=False)
    order = np.argsort(-np.abs(poles), kind="stable")
    return EstimatorLinearization(
        dt=float(ekf.dt), Phi=phi, H=H, Q=Q, R=R, P_prior=P, gain=K, system=sys,
        poles=poles[order], natural_frequency=wn[order], damping=zeta[order],
    )  # fmt: skip


def estimator_noise(lin: EstimatorLinearization, T: float, M: np.ndarray) -> np.ndarray:
    """σ of δ̂ (6+n,) [N, N·m] from the sensor noise through the frozen EKF and IDC of T [s].

    Parameters
    ----------
    lin
        The linearized EKF (its R is the noise; its gain the filter).
    T
        IDC time constant [s].
    M
        Nominal mass matrix M* (6+n, 6+n) at the point.
    """
    if not (math.isfinite(T) and T > 0.0):
        raise ParameterError("controller.T", f"must be finite and > 0 [s], got {T}")
    n_x = lin.Phi.shape[0]
    m = lin.R.shape[0]
    A_e = lin.error_matrix
    K = lin.gain
    C_z = np.zeros((m, n_x))
    C_z[:, m : 2 * m] = np.eye(m)
    beta = math.exp(-lin.dt / T)
    c = (1.0 - beta) / lin.dt
    # state [X̃_{k−1}; δ̂_{k−1}], input v_k, output δ̂_k
    row = c * M @ C_z @ (A_e - np.eye(n_x))
    A = np.block([[A_e, np.zeros((n_x, m))], [row, beta * np.eye(m)]])
    B = np.vstack([K, c * M @ C_z @ K])
    C = np.hstack([row, beta * np.eye(m)])
    D = c * M @ C_z @ K
    W = scipy.linalg.solve_discrete_lyapunov(A, B @ lin.R @ B.T)
    cov = C @ W @ C.T + D @ lin.R @ D.T
    return np.asarray(np.sqrt(np.clip(np.diag(cov), 0.0, None)))
