r"""Extended Kalman filter (9)–(15) of the UVMS, optionally with a disturbance state.

State ``X = [ξ; ζ]`` (2(6+n)), or ``X = [ξ; ζ; d]`` (3(6+n)) with the lumped
generalized disturbance d as a random walk (the H∞-EKF baseline, SPEC §7).
Model, on the nominal (controller's) system in still water:

.. math::

    ξ̇ = J_ξ^{-1}(ξ)\, ζ, \qquad
    ζ̇ = M(ξ)^{-1} (τ + d − n(ξ, ζ)), \qquad ḋ = 0,

measurement ``Z = h(X) = ξ``, ``H = [I 0]`` (SPEC §8).

**Prediction** over one control period Δt with the applied generalized force
τ held: the mean by one classical RK4 step of f (default) or by the paper's
Euler step ``X⁻ = X̂ + Δt f(X̂, τ)`` (``prediction="euler"``); the covariance
``P⁻ = Φ P Φᵀ + Q`` with ``Φ = I + Δt ∂f/∂X`` at X̂ in both cases. RK4 is the
default because through a dropout the filter integrates the model alone: on
the excitation run of ``tests/test_ekf.py``, one second of prediction from the
exact state drifts by 0.016 rad (joints) and 0.034 rad/s with Euler steps and
by less than 10⁻⁶ with RK4. With a measurement every period the two give the
same RMS errors (the correction hides the truncation error). RK4 costs three
forward-dynamics evaluations more (≈ 40 µs).

**Jacobian.** ∂ξ̇/∂ζ = J_ξ^{-1} exactly; ∂ξ̇/∂ξ by central differences of
``state_transform_inverse`` in the three Euler angles (nothing else enters
J_ξ^{-1}). For ζ̇, differentiating the identity ``ID(ξ, ζ, ζ̇(X)) = τ + d``
(inverse dynamics ``ID = M ζ̇ + n``) gives, by the implicit function theorem,

.. math::

    \frac{∂ζ̇}{∂[ξ; ζ]} = −M^{-1} \frac{∂ID}{∂[ξ; ζ]}\Big|_{ζ̇\ \text{fixed}},
    \qquad \frac{∂ζ̇}{∂d} = M^{-1},

so one Cholesky factor of M and forward differences of the compiled inverse
dynamics at the filter's own ζ̇ replace differences of the (costlier) forward
dynamics. The base value of the differences is ``τ + d`` itself (ID at ζ̇ is
τ + d up to rounding). Columns that are exactly zero are skipped: ID does not
depend on the position η1 (the model is uniform in space), nor, in still
water, on the yaw ψ (the restoring forces use the third row of R_B^I only), so
2 + n + 6 + n columns are differenced. Step ``h_j = √ε max(1, |X_j|)``
(ε the double-precision epsilon): truncation ``h |∂²ID|`` and rounding
``ε |ID| / h`` (|ID| ≈ 800 N from weight and buoyancy) are both ≈ 10⁻⁵ in the
units of ∂ID, against entries up to ≈ 10² (the test checks against central
differences of f).

**Correction** (13)–(15): innovation ``y = z − ξ̂⁻`` with the Euler-angle
components wrapped to (−π, π], ``S = P_ξξ + R`` (Cholesky), ``K = P Hᵀ S^{-1}``,
``X̂ = X̂⁻ + K y``, Joseph form ``P = (I − KH) P (I − KH)ᵀ + K R Kᵀ``,
symmetrized; the estimated Euler angles are wrapped after every step.

**Default noise** (:func:`default_process_noise`,
:func:`default_initial_covariance`). The process noise stands for a model error
of 10 % of typical generalized forces F_typ = (20, 20, 20 N; 2, 5, 5 N·m;
1 N·m per joint) — about half the peaks of the prototype's closed loop
(37.5 N, 2.03 N·m, SPEC §7) — acting as a force error held over each period:
acceleration error covariance ``Σ_a = M^{-1} diag((0.1 F_typ)²) M^{-1}`` at the
initial configuration, and ``Q = diag((Δt²/2)² σ_a², Δt² σ_a²)`` on (ξ, ζ) with
σ_a² the diagonal of Σ_a (the piecewise-constant acceleration model, its ξ–ζ
cross terms dropped). At the paper's initial configuration and Δt = 20 ms
this is σ_a ≈ 0.012–0.024 m/s² on the vehicle, 0.28 rad/s² in roll (small
roll inertia) and 1–5 rad/s² on the joints (light links). The disturbance
random walk lets d drift by F_typ in T_d = 5 s, ``Q_dd = diag(F_typ²) Δt / T_d``:
about the time in which the fastest term of the paper's current (cos 0.3t,
SPEC §9) swings its drag through half its range. A shorter T_d follows faster
changes with a noisier d̂ (with the paper's sensor noise, a 1 s walk doubles
the spread of d̂); P0 = diag(F_typ²) on d makes the initial convergence fast
(≈ 2 s) whatever T_d.
"""

from __future__ import annotations

import math
from enum import StrEnum

import numpy as np
import numpy.typing as npt
from numba import njit

from ..exceptions import DimensionError, ParameterError
from ..model.dynamics import forward_dynamics, inverse_dynamics, mass_matrix
from ..model.kinematics import state_transform_inverse
from ..model.uvms import UVMSModel
from .base import Estimator, StateEstimate
from .noise import paper_noise

__all__ = [
    "ExtendedKalmanFilter",
    "Prediction",
    "default_initial_covariance",
    "default_process_noise",
    "typical_forces",
]

MODEL_ERROR = 0.1
"""Relative model error behind the default process noise [-]."""

DISTURBANCE_TIME = 5.0
"""Time T_d [s] in which the default random walk lets d drift by F_typ."""

_FD_STEP = math.sqrt(np.finfo(float).eps)  # relative forward-difference step
_ANGLE_STEP = 1e-6  # central-difference step of J_ξ^{-1} in the Euler angles [rad]


class Prediction(StrEnum):
    """How the mean is propagated over one period."""

    RK4 = "rk4"
    """One classical Runge–Kutta step of f (default)."""
    EULER = "euler"
    """``X⁻ = X̂ + Δt f(X̂, τ)`` as printed in (9)."""


def typical_forces(n_joints: int = 3) -> np.ndarray:
    """F_typ = (20, 20, 20 N; 2, 5, 5 N·m; 1 N·m per joint), shape (6+n,)."""
    return np.concatenate([[20.0, 20.0, 20.0, 2.0, 5.0, 5.0], np.full(n_joints, 1.0)])


# --------------------------------------------------------------------------- kernels


@njit(cache=True)
def _wrap_to_pi(a: float) -> float:
    """The angle a [rad] in (−π, π]."""
    return a - 2.0 * math.pi * math.ceil((a - math.pi) / (2.0 * math.pi))


@njit(cache=True)
def _cholesky_solve(low: np.ndarray, b: np.ndarray) -> np.ndarray:
    """X with ``L Lᵀ X = B`` for the lower Cholesky factor L (m, m) and B (m, k)."""
    m, k = b.shape
    y = np.empty((m, k))
    for c in range(k):
        for i in range(m):
            s = b[i, c]
            for j in range(i):
                s -= low[i, j] * y[j, c]
            y[i, c] = s / low[i, i]
        for i in range(m - 1, -1, -1):
            s = y[i, c]
            for j in range(i + 1, m):
                s -= low[j, i] * y[j, c]
            y[i, c] = s / low[i, i]
    return y


@njit(cache=True)
def _derivative(
    x: np.ndarray,
    tau: np.ndarray,
    channels: np.ndarray,
    mount_rotation: np.ndarray,
    mount_position: np.ndarray,
    dh: np.ndarray,
    I_rb: np.ndarray,
    I_a: np.ndarray,
    I_total: np.ndarray,
    restoring: np.ndarray,
    D_quadratic: np.ndarray,
    D_lift: np.ndarray,
    link_hydro: np.ndarray,
    rho: float,
    strips: int,
) -> np.ndarray:
    """f(X, τ) (N,): ξ̇ = J_ξ^{-1} ζ, ζ̇ by the forward dynamics, ḋ = 0."""
    m = tau.shape[0]
    xi = x[:m].copy()
    zeta = x[m : 2 * m].copy()
    force = tau.copy()
    for i in range(channels.shape[0]):  # d on the estimated channels
        force[channels[i]] += x[2 * m + i]
    still = np.zeros(3)
    out = np.zeros(x.shape[0])
    out[:m] = state_transform_inverse(xi) @ zeta
    out[m : 2 * m] = forward_dynamics(
        xi, zeta, force, still, still, mount_rotation, mount_position, dh, I_rb, I_a, I_total,
        restoring, D_quadratic, D_lift, link_hydro, rho, strips,
    )  # fmt: skip
    return out


@njit(cache=True)
def _derivative_and_jacobian(
    x: np.ndarray,
    tau: np.ndarray,
    channels: np.ndarray,
    mount_rotation: np.ndarray,
    mount_position: np.ndarray,
    dh: np.ndarray,
    I_rb: np.ndarray,
    I_a: np.ndarray,
    I_total: np.ndarray,
    restoring: np.ndarray,
    D_quadratic: np.ndarray,
    D_lift: np.ndarray,
    link_hydro: np.ndarray,
    rho: float,
    strips: int,
) -> tuple[np.ndarray, np.ndarray]:
    """f(X, τ) (N,) and ∂f/∂X (N, N) by the implicit-function identity (module docstring)."""
    m = tau.shape[0]
    n_x = x.shape[0]
    xi = x[:m].copy()
    zeta = x[m : 2 * m].copy()
    force = tau.copy()
    for i in range(channels.shape[0]):  # d on the estimated channels
        force[channels[i]] += x[2 * m + i]
    still = np.zeros(3)

    bias = inverse_dynamics(
        xi, zeta, np.zeros(m), still, still, mount_rotation, mount_position, dh, I_rb, I_a,
        restoring, D_quadratic, D_lift, link_hydro, rho, strips,
    )  # fmt: skip
    low = np.linalg.cholesky(mass_matrix(xi, mount_rotation, mount_position, dh, I_total))
    rhs = np.empty((m, 1))
    rhs[:, 0] = force - bias
    zeta_dot = _cholesky_solve(low, rhs)[:, 0]
    j_inv = state_transform_inverse(xi)

    f = np.zeros(n_x)
    f[:m] = j_inv @ zeta
    f[m : 2 * m] = zeta_dot
    jac = np.zeros((n_x, n_x))

    # ξ̇ rows: J_ξ^{-1} on ζ, central differences in φ, θ, ψ.
    jac[:m, m : 2 * m] = j_inv
    for j in range(3, 6):
        xp = xi.copy()
        xm = xi.copy()
        xp[j] += _ANGLE_STEP
        xm[j] -= _ANGLE_STEP
        col = (state_transform_inverse(xp) - state_transform_inverse(xm)) @ zeta
        jac[:m, j] = col / (2.0 * _ANGLE_STEP)

    # ζ̇ rows: −M^{-1} ∂ID/∂[ξ; ζ] at fixed ζ̇ (forward differences), M^{-1} on d.
    rhs = np.zeros((m, n_x))  # columns ξ, ζ, then d
    for j in range(3, 2 * m):
        if j == 5:  # ψ: in still water ID does not depend on it (nor on η1, j < 3)
            continue
        xp = xi.copy()
        zp = zeta.copy()
        if j < m:
            h = _FD_STEP * max(1.0, abs(xi[j]))
            xp[j] = xi[j] + h
            h = xp[j] - xi[j]
        else:
            h = _FD_STEP * max(1.0, abs(zeta[j - m]))
            zp[j - m] = zeta[j - m] + h
            h = zp[j - m] - zeta[j - m]
        perturbed = inverse_dynamics(
            xp, zp, zeta_dot, still, still, mount_rotation, mount_position, dh, I_rb, I_a,
            restoring, D_quadratic, D_lift, link_hydro, rho, strips,
        )  # fmt: skip
        for i in range(m):
            rhs[i, j] = -(perturbed[i] - force[i]) / h
    for i in range(channels.shape[0]):
        rhs[channels[i], 2 * m + i] = 1.0
    jac[m : 2 * m, :] = _cholesky_solve(low, rhs)
    return f, jac


@njit(cache=True)
def _predict(
    x: np.ndarray,
    cov: np.ndarray,
    tau: np.ndarray,
    q_noise: np.ndarray,
    dt: float,
    rk4: bool,
    channels: np.ndarray,
    mount_rotation: np.ndarray,
    mount_position: np.ndarray,
    dh: np.ndarray,
    I_rb: np.ndarray,
    I_a: np.ndarray,
    I_total: np.ndarray,
    restoring: np.ndarray,
    D_quadratic: np.ndarray,
    D_lift: np.ndarray,
    link_hydro: np.ndarray,
    rho: float,
    strips: int,
) -> tuple[np.ndarray, np.ndarray]:
    """(X⁻ (N,), P⁻ (N, N)) over one period; Euler angles of X⁻ wrapped."""
    f, jac = _derivative_and_jacobian(
        x, tau, channels, mount_rotation, mount_position, dh, I_rb, I_a, I_total, restoring,
        D_quadratic, D_lift, link_hydro, rho, strips,
    )  # fmt: skip
    if rk4:
        h = 0.5 * dt
        k2 = _derivative(
            x + h * f, tau, channels, mount_rotation, mount_position, dh, I_rb, I_a, I_total,
            restoring, D_quadratic, D_lift, link_hydro, rho, strips,
        )  # fmt: skip
        k3 = _derivative(
            x + h * k2, tau, channels, mount_rotation, mount_position, dh, I_rb, I_a, I_total,
            restoring, D_quadratic, D_lift, link_hydro, rho, strips,
        )  # fmt: skip
        k4 = _derivative(
            x + dt * k3, tau, channels, mount_rotation, mount_position, dh, I_rb, I_a,
            I_total, restoring, D_quadratic, D_lift, link_hydro, rho, strips,
        )  # fmt: skip
        x_new = x + dt / 6.0 * (f + 2.0 * k2 + 2.0 * k3 + k4)
    else:
        x_new = x + dt * f
    for j in range(3, 6):
        x_new[j] = _wrap_to_pi(x_new[j])
    phi = dt * jac
    for i in range(x.shape[0]):
        phi[i, i] += 1.0
    p_new = phi @ cov @ phi.T + q_noise
    return x_new, 0.5 * (p_new + p_new.T)


@njit(cache=True)
def _correct(
    x: np.ndarray, cov: np.ndarray, z: np.ndarray, r_noise: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(X̂ (N,), P (N, N)) after fusing z = ξ + noise (m,), Joseph form."""
    m = z.shape[0]
    n_x = x.shape[0]
    innovation = z - x[:m]
    for j in range(3, 6):
        innovation[j] = _wrap_to_pi(innovation[j])
    low = np.linalg.cholesky(cov[:m, :m] + r_noise)
    gain = _cholesky_solve(low, cov[:m, :].copy()).T  # K = P Hᵀ S^{-1}, S and P symmetric
    x_new = x + gain @ innovation
    for j in range(3, 6):
        x_new[j] = _wrap_to_pi(x_new[j])
    a = np.eye(n_x)  # I − K H with H = [I 0]
    a[:, :m] -= gain
    p_new = a @ cov @ a.T + gain @ r_noise @ gain.T
    return x_new, 0.5 * (p_new + p_new.T)


# --------------------------------------------------------------------------- helpers


def default_process_noise(
    model: UVMSModel,
    dt: float,
    augment_disturbance: bool = False,
    xi: npt.ArrayLike | None = None,
    model_error: float = MODEL_ERROR,
    disturbance_time: float = DISTURBANCE_TIME,
    disturbance_channels: npt.ArrayLike | None = None,
) -> np.ndarray:
    """Q (N, N) for a 10 % model error of :func:`typical_forces` (module docstring).

    Parameters
    ----------
    model
        The filter's (nominal) model.
    dt
        Control period Δt [s], > 0.
    augment_disturbance
        Append the disturbance random walk block (N = 3(6+n), else 2(6+n)).
    xi
        Configuration (6+n,) [m, rad] at which M is evaluated; default the
        model's initial state.
    model_error
        Relative error of :func:`typical_forces` behind Q on ζ [-], ≥ 0.
    disturbance_time
        T_d [s], > 0: the random walk lets d drift by F_typ in T_d.
    disturbance_channels
        Indices of the coordinates the disturbance block estimates (k of
        them, N = 2(6+n) + k); default all.

    Returns
    -------
    numpy.ndarray
        Diagonal Q (N, N) [m², rad², (m/s)², (rad/s)², N², (N·m)²].
    """
    dt = _period(dt)
    xi0 = model.initial_state()[0] if xi is None else _finite_vector(xi, "xi", model.n_dof)
    m_inv = np.linalg.inv(model.mass_matrix(xi0))
    f_typ = typical_forces(model.n_joints)
    if not (math.isfinite(model_error) and model_error >= 0.0):
        raise ParameterError("estimator.model_error", f"must be >= 0, got {model_error}")
    if not (math.isfinite(disturbance_time) and disturbance_time > 0.0):
        raise ParameterError(
            "estimator.disturbance_time", f"must be > 0 [s], got {disturbance_time}"
        )
    sigma_a2 = np.diag(m_inv @ np.diag((model_error * f_typ) ** 2) @ m_inv)  # (m/s²)², (rad/s²)²
    blocks = [(0.5 * dt * dt) ** 2 * sigma_a2, dt * dt * sigma_a2]
    if augment_disturbance:
        blocks.append(
            f_typ[_channels(disturbance_channels, model.n_dof)] ** 2 * dt / disturbance_time
        )
    return np.diag(np.concatenate(blocks))


def default_initial_covariance(
    model: UVMSModel,
    augment_disturbance: bool = False,
    measurement_variance: npt.ArrayLike | None = None,
    zeta_sigma: float = 0.1,
    disturbance_channels: npt.ArrayLike | None = None,
) -> np.ndarray:
    """P0 (N, N): one measurement on ξ, ``zeta_sigma`` on ζ, F_typ on d.

    Parameters
    ----------
    model
        The filter's model.
    augment_disturbance
        Append the disturbance block.
    measurement_variance
        Variances (6+n,) [m², rad²] of ξ (the diagonal of R); default the
        paper's sensor noise (SPEC §9).
    zeta_sigma
        Initial standard deviation of ζ [m/s, rad/s], > 0 (0.1 by default; a
        run that starts at rest knows ζ far better).
    disturbance_channels
        As in :func:`default_process_noise`.

    Returns
    -------
    numpy.ndarray
        Diagonal P0 (N, N).
    """
    m = model.n_dof
    if measurement_variance is None:
        var_xi = paper_noise(model.n_joints).sigma ** 2
    else:
        var_xi = _finite_vector(measurement_variance, "measurement_variance", m)
    if not (math.isfinite(zeta_sigma) and zeta_sigma > 0.0):
        raise ParameterError("estimator.zeta_sigma", f"must be > 0, got {zeta_sigma}")
    blocks = [var_xi, np.full(m, zeta_sigma**2)]
    if augment_disturbance:
        f_typ = typical_forces(model.n_joints)
        blocks.append(f_typ[_channels(disturbance_channels, m)] ** 2)
    return np.diag(np.concatenate(blocks))


def _channels(channels: npt.ArrayLike | None, m: int) -> np.ndarray:
    """The disturbance channels as a sorted int array (default all m)."""
    if channels is None:
        return np.arange(m)
    c = np.asarray(channels)
    if (
        c.ndim != 1
        or c.size == 0
        or not np.issubdtype(c.dtype, np.integer)
        or np.unique(c).size != c.size
        or c.min() < 0
        or c.max() >= m
    ):
        raise ParameterError(
            "estimator.disturbance_channels",
            f"expected distinct coordinate indices in [0, {m}), got {channels!r}",
        )
    return np.sort(c).astype(np.int64)


def _period(dt: float) -> float:
    try:
        value = float(dt)
    except (TypeError, ValueError):
        raise ParameterError("ekf.dt", f"expected a number > 0 [s], got {dt!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise ParameterError("ekf.dt", f"must be finite and > 0 [s], got {value}")
    return value


def _finite_vector(value: object, name: str, size: int) -> np.ndarray:
    a = np.array(value, dtype=float)
    if a.shape != (size,):
        raise DimensionError(name, (size,), a.shape)
    if not np.isfinite(a).all():
        raise ParameterError(name, "must be finite (no NaN or inf)")
    return a


def _covariance(value: npt.ArrayLike, name: str, size: int, definite: bool) -> np.ndarray:
    """A covariance (size, size) from a matrix or its diagonal; checked, symmetrized, C-order."""
    a = np.array(value, dtype=float)
    if a.ndim == 1 and a.shape == (size,):
        a = np.diag(a)
    if a.shape != (size, size):
        raise DimensionError(name, (size, size), a.shape)
    kind = "positive definite" if definite else "positive semidefinite"
    if not np.isfinite(a).all():
        raise ParameterError(name, f"must be finite and symmetric {kind}")
    scale = float(np.abs(a).max())
    if np.abs(a - a.T).max() > 1e-12 * scale:
        raise ParameterError(name, f"must be symmetric {kind}")
    a = np.ascontiguousarray(0.5 * (a + a.T))
    if definite:
        try:
            np.linalg.cholesky(a)
        except np.linalg.LinAlgError:
            raise ParameterError(name, f"must be symmetric {kind}") from None
    elif np.linalg.eigvalsh(a).min() < -1e-12 * scale:
        raise ParameterError(name, f"must be symmetric {kind}")
    return a


# --------------------------------------------------------------------------- filter


class ExtendedKalmanFilter(Estimator):
    """EKF of (9)–(15) on the nominal model, optionally with a disturbance state.

    See the module docstring for the model, the Jacobian and the default
    noise. Covariances may be given as matrices or as their diagonals
    (variances, 1-D); N = 2(6+n), or 2(6+n) + k with ``augment_disturbance``
    on k disturbance channels.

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
