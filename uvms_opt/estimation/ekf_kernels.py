r"""The compiled kernels of the EKF: f(X, τ), its Jacobian, one prediction, one correction.

State ``X = [ξ; ζ]`` or ``[ξ; ζ; d]`` with d on k chosen channels; the model
is the nominal one in still water, the measurement ``Z = ξ`` (``H = [I 0]``).
:class:`~uvms_opt.estimation.ekf.ExtendedKalmanFilter` calls these with the
packed arrays of its :class:`~uvms_opt.model.UVMSModel` (``docs/model.md`` §9,
"EKF").
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..model.dynamics import forward_dynamics, inverse_dynamics, mass_matrix
from ..model.kinematics import state_transform_inverse

__all__: list[str] = []

_FD_STEP = math.sqrt(np.finfo(float).eps)  # relative forward-difference step
_ANGLE_STEP = 1e-6  # central-difference step of J_ξ^{-1} in the Euler angles [rad]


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
    r"""f(X, τ) (N,) and ∂f/∂X (N, N) by the implicit-function identity.

    ∂ξ̇/∂ζ = J_ξ^{-1} exactly; ∂ξ̇/∂ξ by central differences of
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
    2 + n + 6 + n columns are differenced. Step ``h_j = √ε max(1, |X_j|)`` (ε the
    double-precision epsilon), which balances the truncation ``h |∂²ID|``
    against the rounding ``ε |ID| / h``.
    """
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
