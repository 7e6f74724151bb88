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

from ..model.dynamics import (
    _composite_inertia,
    _newton_euler,
    _newton_euler_into,
    dynamics_workspace,
    forward_dynamics_into,
)
from ..model.kinematics import (
    relative_poses,
    relative_poses_into,
    state_transform_inverse,
    state_transform_inverse_into,
)

__all__: list[str] = []

_FD_STEP = math.sqrt(np.finfo(float).eps)  # relative forward-difference step
_ANGLE_STEP = 1e-6  # central-difference step of J_ξ^{-1} in the Euler angles [rad]


@njit(cache=True)
def _wrap_to_pi(a: float) -> float:
    """The angle a [rad] in (−π, π]."""
    return a - 2.0 * math.pi * math.ceil((a - math.pi) / (2.0 * math.pi))


@njit(cache=True)
def _cholesky_solve(low: np.ndarray, b: np.ndarray) -> np.ndarray:
    """X with ``L Lᵀ X = B`` for the lower Cholesky factor L (m, m) and B (m, k).

    Row by row over all k columns at once (contiguous, so the compiler
    vectorizes it); each entry gets the operations of the column-by-column
    substitutions in their order, so the same numbers.
    """
    m, k = b.shape
    y = np.empty((m, k))
    for i in range(m):  # L Y = B
        row = y[i]
        row[:] = b[i]
        for j in range(i):
            lij = low[i, j]
            prev = y[j]
            for c in range(k):
                row[c] -= lij * prev[c]
        d = low[i, i]
        for c in range(k):
            row[c] /= d
    for i in range(m - 1, -1, -1):  # Lᵀ X = Y
        row = y[i]
        for j in range(i + 1, m):
            lji = low[j, i]
            prev = y[j]
            for c in range(k):
                row[c] -= lji * prev[c]
        d = low[i, i]
        for c in range(k):
            row[c] /= d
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
    return _derivative_ws(
        x, tau, channels, mount_rotation, mount_position, dh, I_rb, I_a, I_total, restoring,
        D_quadratic, D_lift, link_hydro, rho, strips, dynamics_workspace(m), np.eye(m),
        np.empty(m),
    )  # fmt: skip


@njit(cache=True)
def _derivative_ws(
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
    ws: tuple[np.ndarray, ...],
    j_inv: np.ndarray,
    force: np.ndarray,
) -> np.ndarray:
    """:func:`_derivative` on scratch.

    ``ws`` is the forward dynamics' (:func:`dynamics_workspace`); ``j_inv``
    (6+n, 6+n) holds J_ξ^{-1} outside its two rotation blocks (the identity and
    zeros: ``np.eye`` or an earlier J_ξ^{-1}); ``force`` is (6+n,).
    """
    m = tau.shape[0]
    xi = x[:m]
    zeta = x[m : 2 * m]
    force[:] = tau
    for i in range(channels.shape[0]):  # d on the estimated channels
        force[channels[i]] += x[2 * m + i]
    still = np.zeros(3)
    out = np.zeros(x.shape[0])
    state_transform_inverse_into(xi, j_inv)
    np.dot(j_inv, zeta, out[:m])  # the BLAS product of ``j_inv @ zeta``
    forward_dynamics_into(
        xi, zeta, force, still, still, mount_rotation, mount_position, dh, I_rb, I_a, I_total,
        restoring, D_quadratic, D_lift, link_hydro, rho, strips, ws, out[m : 2 * m],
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

    # the links' relative poses depend on q alone: computed once here, reused for M, the
    # bias and every column but the joints' (inverse_dynamics and mass_matrix each
    # compute them so, from the same q)
    rel_r, rel_p = relative_poses(xi[6:], mount_rotation, mount_position, dh)
    bias = _newton_euler(
        xi, zeta, np.zeros(m), still, still, rel_r, rel_p, I_rb, I_a, restoring,
        D_quadratic, D_lift, link_hydro, rho, strips,
    )  # fmt: skip
    low = np.linalg.cholesky(_composite_inertia(rel_r, rel_p, I_total))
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
    # (J_ξ^{-1}(ξ + h e_j) − J_ξ^{-1}(ξ − h e_j)) ζ / 2h on scratch: only the two rotation
    # blocks of J_ξ^{-1} change with the angles, the rest stays j_inv's
    j_plus, j_minus, diff = j_inv.copy(), j_inv.copy(), np.empty((m, m))
    col = np.empty(m)
    for j in range(3, 6):
        xp = xi.copy()
        xm = xi.copy()
        xp[j] += _ANGLE_STEP
        xm[j] -= _ANGLE_STEP
        state_transform_inverse_into(xp, j_plus)
        state_transform_inverse_into(xm, j_minus)
        for r in range(m):
            for c in range(m):
                diff[r, c] = j_plus[r, c] - j_minus[r, c]
        np.dot(diff, zeta, col)
        for r in range(m):
            jac[r, j] = col[r] / (2.0 * _ANGLE_STEP)

    # ζ̇ rows: −M^{-1} ∂ID/∂[ξ; ζ] at fixed ζ̇ (forward differences), M^{-1} on d.
    rhs = np.zeros((m, n_x))  # columns ξ, ζ, then d
    # the columns' scratch: the perturbed state, τ, the Newton–Euler pass, the joints' poses
    xp = np.empty(m)
    zp = np.empty(m)
    perturbed = np.empty(m)
    wrench = np.empty((rel_r.shape[0], 6))
    work = np.empty((5, 6))
    rot = np.empty((3, 3))
    q_r = np.empty_like(rel_r)
    q_p = np.empty_like(rel_p)
    for j in range(3, 2 * m):
        if j == 5:  # ψ: in still water ID does not depend on it (nor on η1, j < 3)
            continue
        xp[:] = xi
        zp[:] = zeta
        if j < m:
            h = _FD_STEP * max(1.0, abs(xi[j]))
            xp[j] = xi[j] + h
            h = xp[j] - xi[j]
        else:
            h = _FD_STEP * max(1.0, abs(zeta[j - m]))
            zp[j - m] = zeta[j - m] + h
            h = zp[j - m] - zeta[j - m]
        if 6 <= j < m:  # a joint angle: the relative poses change (inverse_dynamics)
            relative_poses_into(xp[6:], mount_rotation, mount_position, dh, q_r, q_p)
            _newton_euler_into(
                xp, zp, zeta_dot, still, still, q_r, q_p, I_rb, I_a, restoring, D_quadratic,
                D_lift, link_hydro, rho, strips, perturbed, wrench, work, rot,
            )  # fmt: skip
        else:
            _newton_euler_into(
                xp, zp, zeta_dot, still, still, rel_r, rel_p, I_rb, I_a, restoring,
                D_quadratic, D_lift, link_hydro, rho, strips, perturbed, wrench, work, rot,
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
        m = tau.shape[0]
        ws = dynamics_workspace(m)
        j_inv, force = np.eye(m), np.empty(m)
        k2 = _derivative_ws(
            x + h * f, tau, channels, mount_rotation, mount_position, dh, I_rb, I_a, I_total,
            restoring, D_quadratic, D_lift, link_hydro, rho, strips, ws, j_inv, force,
        )  # fmt: skip
        k3 = _derivative_ws(
            x + h * k2, tau, channels, mount_rotation, mount_position, dh, I_rb, I_a, I_total,
            restoring, D_quadratic, D_lift, link_hydro, rho, strips, ws, j_inv, force,
        )  # fmt: skip
        k4 = _derivative_ws(
            x + dt * k3, tau, channels, mount_rotation, mount_position, dh, I_rb, I_a,
            I_total, restoring, D_quadratic, D_lift, link_hydro, rho, strips, ws, j_inv, force,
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


@njit(cache=True)
def _all_finite(v: np.ndarray) -> bool:
    """True if every entry of the vector v is finite."""
    for i in range(v.shape[0]):
        if not math.isfinite(v[i]):
            return False
    return True


@njit(cache=True)
def _step(
    x: np.ndarray,
    cov: np.ndarray,
    tau: np.ndarray,
    z: np.ndarray,
    measured: bool,
    q_noise: np.ndarray,
    r_noise: np.ndarray,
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
) -> tuple[bool, np.ndarray, np.ndarray]:
    """One period in one call: :func:`_predict` with τ, then :func:`_correct` with z if measured.

    Returns (False, x, cov) untouched when τ (or a measured z) is not finite, so
    that the caller reports it; else (True, X̂, P), the same numbers as the two
    kernels called one after the other.
    """
    if not (_all_finite(tau) and (not measured or _all_finite(z))):
        return False, x, cov
    x_new, p_new = _predict(
        x, cov, tau, q_noise, dt, rk4, channels, mount_rotation, mount_position, dh, I_rb,
        I_a, I_total, restoring, D_quadratic, D_lift, link_hydro, rho, strips,
    )  # fmt: skip
    if measured:
        x_new, p_new = _correct(x_new, p_new, z, r_noise)
    return True, x_new, p_new
