r"""Compiled kernels of the transcription: the predicted effort along the spline and its Jacobian.

At a collocation point the spline gives (ξ, ξ̇, ξ̈); the kernel maps them to

    ζ = J_ξ(ξ) ξ̇,   ζ̇ = J_ξ(ξ) ξ̈ + J̇_ξ ξ̇,   F = B⁺ τ,   τ = M*(ξ) ζ̇ + n*(ξ, ζ)

(τ by the Newton–Euler inverse dynamics of the plan's model, in the current the
plan declares — still water by default, [v_c, v̇_c] per point;
J̇_ξ ξ̇ by a central difference of J_ξ along ξ̇) and, for the linearization,
the Jacobians of F, ζ and ζ̇ with respect to [ξ, ξ̇, ξ̈] (27 columns for the
paper's arm) by central differences.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numba import njit

from ...model.currents import CurrentModel
from ...model.dynamics import _newton_euler, inverse_dynamics
from ...model.kinematics import end_effector_jacobian, frame_poses, relative_poses, state_transform
from ...model.rotations import attitude_error
from ...model.uvms import UVMSModel

__all__ = [
    "DynamicsArrays",
    "dynamics_arrays",
    "ee_curvature",
    "ee_errors",
    "point_currents",
    "point_hessians",
    "point_values",
    "point_values_and_jacobians",
]

_EPS_TIME = 1e-6  # [s]: the central difference of J_ξ along ξ̇
_EPS = 1e-6  # the central difference of the Jacobians (m, rad, per s, per s²)
_EPS_HESSIAN = 1e-4  # the second differences of the Hessians (m, rad, per s, per s²)


class DynamicsArrays(NamedTuple):
    """The packed arrays of a model's inverse dynamics (what the kernel calls it with)."""

    mount_rotation: np.ndarray
    mount_position: np.ndarray
    dh: np.ndarray
    I_rb: np.ndarray
    I_a: np.ndarray
    restoring: np.ndarray
    D_quadratic: np.ndarray
    D_lift: np.ndarray
    link_hydro: np.ndarray
    rho: float
    strips: int


def point_currents(current: CurrentModel | None, times: np.ndarray) -> np.ndarray:
    """The ``current`` argument of the point kernels: [v_c, v̇_c] (n_p, 6) in NED at ``times`` [s].

    [m/s, m/s²]; zeros (still water) when ``current`` is None.
    """
    if current is None:
        return np.zeros((np.shape(times)[0], 6))
    v, a = current.samples(times)
    return np.ascontiguousarray(np.concatenate([v, a], axis=1))


def dynamics_arrays(model: UVMSModel) -> DynamicsArrays:
    """The inverse-dynamics arrays of ``model`` (its parameters and options, payload included)."""
    a: Any = model._a  # the model's own packed arrays (uvms_opt.model.uvms)
    return DynamicsArrays(
        a.mount_rotation, a.mount_position, a.dh, a.I_rb, a.I_a, a.restoring,
        a.D_quadratic, a.D_lift, a.link_hydro, float(a.rho), int(a.strips),
    )  # fmt: skip


@njit(cache=True)
def _one(
    xi: np.ndarray,
    xd: np.ndarray,
    xdd: np.ndarray,
    current: np.ndarray,
    b_pinv: np.ndarray,
    mount_rotation: np.ndarray,
    mount_position: np.ndarray,
    dh: np.ndarray,
    I_rb: np.ndarray,
    I_a: np.ndarray,
    restoring: np.ndarray,
    D_quadratic: np.ndarray,
    D_lift: np.ndarray,
    link_hydro: np.ndarray,
    rho: float,
    strips: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(F (5+n,), ζ (6+n,), ζ̇ (6+n,)) at one point; ``current`` [v_c, v̇_c] (6,) in NED."""
    jx = state_transform(xi)
    jp = state_transform(xi + _EPS_TIME * xd)
    jm = state_transform(xi - _EPS_TIME * xd)
    zeta = jx @ xd
    zeta_dot = jx @ xdd + (jp - jm) @ xd / (2.0 * _EPS_TIME)
    tau = inverse_dynamics(
        xi, zeta, zeta_dot, current[:3], current[3:], mount_rotation, mount_position, dh, I_rb, I_a,
        restoring, D_quadratic, D_lift, link_hydro, rho, strips,
    )  # fmt: skip
    return b_pinv @ tau, zeta, zeta_dot


@njit(cache=True)
def point_values(
    xi: np.ndarray,
    xd: np.ndarray,
    xdd: np.ndarray,
    current: np.ndarray,
    b_pinv: np.ndarray,
    mount_rotation: np.ndarray,
    mount_position: np.ndarray,
    dh: np.ndarray,
    I_rb: np.ndarray,
    I_a: np.ndarray,
    restoring: np.ndarray,
    D_quadratic: np.ndarray,
    D_lift: np.ndarray,
    link_hydro: np.ndarray,
    rho: float,
    strips: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """F (n_p, 5+n) [N, N·m], ζ (n_p, 6+n), ζ̇ (n_p, 6+n) at the points (ξ, ξ̇, ξ̈ each (n_p, 6+n)).

    ``current`` (n_p, 6): the current's [v_c, v̇_c] in NED [m/s, m/s²] at each point.
    """
    n_p, m = xi.shape
    f = np.empty((n_p, b_pinv.shape[0]))
    z = np.empty((n_p, m))
    zd = np.empty((n_p, m))
    for i in range(n_p):
        f[i], z[i], zd[i] = _one(
            xi[i], xd[i], xdd[i], current[i], b_pinv, mount_rotation, mount_position, dh, I_rb, I_a,
            restoring, D_quadratic, D_lift, link_hydro, rho, strips,
        )  # fmt: skip
    return f, z, zd


@njit(cache=True)
def point_values_and_jacobians(
    xi: np.ndarray,
    xd: np.ndarray,
    xdd: np.ndarray,
    current: np.ndarray,
    free: np.ndarray,
    b_pinv: np.ndarray,
    mount_rotation: np.ndarray,
    mount_position: np.ndarray,
    dh: np.ndarray,
    I_rb: np.ndarray,
    I_a: np.ndarray,
    restoring: np.ndarray,
    D_quadratic: np.ndarray,
    D_lift: np.ndarray,
    link_hydro: np.ndarray,
    rho: float,
    strips: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`point_values` and ∂F, ∂ζ, ∂ζ̇ / ∂[ξ, ξ̇, ξ̈].

    Shapes (n_p, 5+n, 3(6+n)), (n_p, 6+n, 3(6+n)) and (n_p, 6+n, 3(6+n)).
    ``free`` (6+n,) bool: the coordinates a step may move; the columns of the
    others (held by the problem's equalities at every control point, so in ξ,
    ξ̇ and ξ̈ alike) are left zero, and so are those of the vehicle's position
    (zero by the structure: a current uniform in space, depth-independent restoring
    forces). ``current`` (n_p, 6) as in :func:`point_values`.
    """
    n_p, m = xi.shape
    r = b_pinv.shape[0]
    f = np.empty((n_p, r))
    z = np.empty((n_p, m))
    zd = np.empty((n_p, m))
    df = np.zeros((n_p, r, 3 * m))
    dz = np.zeros((n_p, m, 3 * m))
    dzd = np.zeros((n_p, m, 3 * m))
    for i in range(n_p):
        base = np.empty((3, m))
        base[0], base[1], base[2] = xi[i], xd[i], xdd[i]
        f[i], z[i], zd[i] = _one(
            base[0], base[1], base[2], current[i], b_pinv, mount_rotation, mount_position, dh,
            I_rb, I_a, restoring, D_quadratic, D_lift, link_hydro, rho, strips,
        )  # fmt: skip
        # the arm's relative poses at the point: reused by every perturbation but a joint's
        r0, p0 = relative_poses(base[0][6:], mount_rotation, mount_position, dh)
        for a in range(3):
            for j in range(m):
                if not free[j] or (a == 0 and j < 3):
                    continue
                plus = base.copy()
                minus = base.copy()
                plus[a, j] += _EPS
                minus[a, j] -= _EPS
                if a == 0 and j >= 6:
                    fp, zp, zdp = _one(
                        plus[0], plus[1], plus[2], current[i], b_pinv, mount_rotation,
                        mount_position, dh, I_rb, I_a, restoring, D_quadratic, D_lift,
                        link_hydro, rho, strips,
                    )  # fmt: skip
                    fm, zm, zdm = _one(
                        minus[0], minus[1], minus[2], current[i], b_pinv, mount_rotation,
                        mount_position, dh, I_rb, I_a, restoring, D_quadratic, D_lift,
                        link_hydro, rho, strips,
                    )  # fmt: skip
                else:
                    fp, zp, zdp = _one_at(
                        plus[0], plus[1], plus[2], r0, p0, current[i], b_pinv, I_rb, I_a,
                        restoring, D_quadratic, D_lift, link_hydro, rho, strips,
                    )  # fmt: skip
                    fm, zm, zdm = _one_at(
                        minus[0], minus[1], minus[2], r0, p0, current[i], b_pinv, I_rb, I_a,
                        restoring, D_quadratic, D_lift, link_hydro, rho, strips,
                    )  # fmt: skip
                col = a * m + j
                df[i, :, col] = (fp - fm) / (2.0 * _EPS)
                dz[i, :, col] = (zp - zm) / (2.0 * _EPS)
                dzd[i, :, col] = (zdp - zdm) / (2.0 * _EPS)
    return f, z, zd, df, dz, dzd


@njit(cache=True)
def _weighted(
    y: np.ndarray,
    c: np.ndarray,
    current: np.ndarray,
    b_pinv: np.ndarray,
    mount_rotation: np.ndarray,
    mount_position: np.ndarray,
    dh: np.ndarray,
    I_rb: np.ndarray,
    I_a: np.ndarray,
    restoring: np.ndarray,
    D_quadratic: np.ndarray,
    D_lift: np.ndarray,
    link_hydro: np.ndarray,
    rho: float,
    strips: int,
) -> float:
    """cᵀ[F; ζ; ζ̇] at y = [ξ, ξ̇, ξ̈] (3, 6+n)."""
    f, z, zd = _one(
        y[0], y[1], y[2], current, b_pinv, mount_rotation, mount_position, dh, I_rb, I_a,
        restoring, D_quadratic, D_lift, link_hydro, rho, strips,
    )  # fmt: skip
    r, m = f.size, z.size
    return float(c[:r] @ f + c[r : r + m] @ z + c[r + m :] @ zd)


@njit(cache=True)
def _one_at(
    xi: np.ndarray,
    xd: np.ndarray,
    xdd: np.ndarray,
    rel_r: np.ndarray,
    rel_p: np.ndarray,
    current: np.ndarray,
    b_pinv: np.ndarray,
    I_rb: np.ndarray,
    I_a: np.ndarray,
    restoring: np.ndarray,
    D_quadratic: np.ndarray,
    D_lift: np.ndarray,
    link_hydro: np.ndarray,
    rho: float,
    strips: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_one` with the arm's relative poses of ``xi[6:]`` given (the same numbers).

    The poses depend on the joints alone, so a perturbation of any other
    coordinate reuses them (what :func:`inverse_dynamics` computes first).
    """
    jx = state_transform(xi)
    jp = state_transform(xi + _EPS_TIME * xd)
    jm = state_transform(xi - _EPS_TIME * xd)
    zeta = jx @ xd
    zeta_dot = jx @ xdd + (jp - jm) @ xd / (2.0 * _EPS_TIME)
    tau = _newton_euler(
        xi, zeta, zeta_dot, current[:3], current[3:], rel_r, rel_p, I_rb, I_a, restoring,
        D_quadratic, D_lift, link_hydro, rho, strips,
    )  # fmt: skip
    return b_pinv @ tau, zeta, zeta_dot


@njit(cache=True)
def _weighted_at(
    y: np.ndarray,
    rel_r: np.ndarray,
    rel_p: np.ndarray,
    c: np.ndarray,
    current: np.ndarray,
    b_pinv: np.ndarray,
    I_rb: np.ndarray,
    I_a: np.ndarray,
    restoring: np.ndarray,
    D_quadratic: np.ndarray,
    D_lift: np.ndarray,
    link_hydro: np.ndarray,
    rho: float,
    strips: int,
) -> float:
    """cᵀ[F; ζ; ζ̇] at y = [ξ, ξ̇, ξ̈] (3, 6+n), the relative poses given (:func:`_one_at`)."""
    f, z, zd = _one_at(y[0], y[1], y[2], rel_r, rel_p, current, b_pinv, I_rb, I_a, restoring,
                       D_quadratic, D_lift, link_hydro, rho, strips)  # fmt: skip
    r, m = f.size, z.size
    return float(c[:r] @ f + c[r : r + m] @ z + c[r + m :] @ zd)


@njit(cache=True)
def point_hessians(
    xi: np.ndarray,
    xd: np.ndarray,
    xdd: np.ndarray,
    weights: np.ndarray,
    current: np.ndarray,
    free: np.ndarray,
    b_pinv: np.ndarray,
    mount_rotation: np.ndarray,
    mount_position: np.ndarray,
    dh: np.ndarray,
    I_rb: np.ndarray,
    I_a: np.ndarray,
    restoring: np.ndarray,
    D_quadratic: np.ndarray,
    D_lift: np.ndarray,
    link_hydro: np.ndarray,
    rho: float,
    strips: int,
) -> np.ndarray:
    """∇² of cᵢᵀ[Fᵢ; ζᵢ; ζ̇ᵢ] with respect to [ξ, ξ̇, ξ̈] at each point (n_p, 3(6+n), 3(6+n)).

    ``weights`` c (n_p, (5+n) + 2(6+n)). Forward second differences of step
    :data:`_EPS_HESSIAN` (one evaluation per pair of coordinates) on the
    blocks that are not zero by the structure of (2)–(3): the vehicle's
    position enters none of F, ζ, ζ̇ (a current uniform in space, depth-independent
    restoring forces), and ξ̈ enters them linearly with a coefficient of ξ
    alone (ζ̇ = J_ξ ξ̈ + J̇_ξ ξ̇, τ = M* ζ̇ + n*), so the ξ̈ rows are non-zero
    only against ξ. ``free`` (6+n,) bool as in :func:`point_values_and_jacobians`:
    the rows and columns of the coordinates it excludes are left zero. ``current``
    (n_p, 6) as in :func:`point_values`.
    """
    n_p, m = xi.shape
    h = _EPS_HESSIAN
    # coordinates (group, index): the free ones of ξ[3:], ξ̇, ξ̈
    n_c = 0
    for g in range(3):
        for j in range(3 if g == 0 else 0, m):
            if free[j]:
                n_c += 1
    grp = np.empty(n_c, dtype=np.int64)
    idx = np.empty(n_c, dtype=np.int64)
    k = 0
    for g in range(3):
        for j in range(3 if g == 0 else 0, m):
            if free[j]:
                grp[k], idx[k] = g, j
                k += 1
    out = np.zeros((n_p, 3 * m, 3 * m))
    single = np.empty(n_c)
    # the arm's relative poses: at the point, and with a joint coordinate a of ξ perturbed
    # (joint[a] ≥ 0 its index among the joints), computed once per point and reused
    joint = np.full(n_c, -1, dtype=np.int64)
    for a in range(n_c):
        if grp[a] == 0 and idx[a] >= 6:
            joint[a] = idx[a] - 6
    n_q = m - 6
    for i in range(n_p):
        c = weights[i]
        if not np.any(c != 0.0):
            continue
        base = np.empty((3, m))
        base[0], base[1], base[2] = xi[i], xd[i], xdd[i]
        r0, p0 = relative_poses(base[0][6:], mount_rotation, mount_position, dh)
        rq = np.empty((n_q, r0.shape[0], 3, 3))
        pq = np.empty((n_q, p0.shape[0], 3))
        for j in range(n_q):
            q = base[0][6:].copy()
            q[j] += h
            rq[j], pq[j] = relative_poses(q, mount_rotation, mount_position, dh)
        s0 = _weighted_at(base, r0, p0, c, current[i], b_pinv, I_rb, I_a, restoring,
                          D_quadratic, D_lift, link_hydro, rho, strips)  # fmt: skip
        for a in range(n_c):
            y = base.copy()
            y[grp[a], idx[a]] += h
            if joint[a] >= 0:
                ra, pa = rq[joint[a]], pq[joint[a]]
            else:
                ra, pa = r0, p0
            single[a] = _weighted_at(y, ra, pa, c, current[i], b_pinv, I_rb, I_a, restoring,
                                     D_quadratic, D_lift, link_hydro, rho, strips)  # fmt: skip
        for a in range(n_c):
            for b in range(a, n_c):
                ga, gb = grp[a], grp[b]
                if gb == 2 and ga != 0:  # ξ̈ against ξ̇ or ξ̈: zero
                    continue
                y = base.copy()
                y[ga, idx[a]] += h
                y[gb, idx[b]] += h
                if joint[a] >= 0 and joint[b] >= 0:
                    rab, pab = relative_poses(y[0][6:], mount_rotation, mount_position, dh)
                elif joint[a] >= 0:
                    rab, pab = rq[joint[a]], pq[joint[a]]
                elif joint[b] >= 0:
                    rab, pab = rq[joint[b]], pq[joint[b]]
                else:
                    rab, pab = r0, p0
                sab = _weighted_at(y, rab, pab, c, current[i], b_pinv, I_rb, I_a, restoring,
                                   D_quadratic, D_lift, link_hydro, rho, strips)  # fmt: skip
                v = (sab - single[a] - single[b] + s0) / (h * h)
                ra, rb = ga * m + idx[a], gb * m + idx[b]
                out[i, ra, rb] = v
                out[i, rb, ra] = v
    return out


@njit(cache=True)
def ee_hessians(
    xi: np.ndarray,
    lam: np.ndarray,
    free: np.ndarray,
    mount_rotation: np.ndarray,
    mount_position: np.ndarray,
    dh: np.ndarray,
) -> np.ndarray:
    """Σ_a λ_ia ∇²e_a at each point (n_p, 6+n, 6+n), central differences of J J_ξ, symmetric.

    :func:`ee_curvature` without the projection on the PSD cone. ``lam`` (n_p, 6); ``free``
    as in :func:`point_values_and_jacobians` (e_E is linear in the vehicle's position: those
    rows and columns are zero).
    """
    n_p, m = xi.shape
    out = np.zeros((n_p, m, m))
    eps = 1e-6
    for i in range(n_p):
        if not np.any(lam[i] != 0.0):
            continue
        H = np.zeros((m, m))
        for j in range(3, m):
            if not free[j]:
                continue
            xp = xi[i].copy()
            xm = xi[i].copy()
            xp[j] += eps
            xm[j] -= eps
            jp = _ee_state_jacobian(xp, mount_rotation, mount_position, dh)
            jm = _ee_state_jacobian(xm, mount_rotation, mount_position, dh)
            H[j] = lam[i] @ ((jp - jm) / (2.0 * eps))
        out[i] = 0.5 * (H + H.T)
    return out


@njit(cache=True)
def ee_errors(
    xi: np.ndarray,
    ref_position: np.ndarray,
    ref_rotation: np.ndarray,
    jacobian: bool,
    mount_rotation: np.ndarray,
    mount_position: np.ndarray,
    dh: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """e_E at every point (n_p, 6) [m, rad] and, if ``jacobian``, J J_ξ (n_p, 6, 6+n).

    e_E = [p_E − p_Ed; 2 vec q(R_E R_Edᵀ)] (docs/model.md §8) against the
    reference's positions (n_p, 3) and rotations (n_p, 3, 3); without
    ``jacobian`` the second array is empty, (0, 6, 6+n).
    """
    n_p, m = xi.shape
    e = np.empty((n_p, 6))
    jac = np.zeros((n_p if jacobian else 0, 6, m))
    for i in range(n_p):
        rot, pos = frame_poses(xi[i], mount_rotation, mount_position, dh)
        e[i, :3] = pos[-1] - ref_position[i]
        e[i, 3:] = attitude_error(rot[-1], ref_rotation[i])
        if jacobian:
            jac[i] = end_effector_jacobian(rot, pos) @ state_transform(xi[i])
    return e, jac


@njit(cache=True)
def _ee_state_jacobian(
    xi: np.ndarray, mount_rotation: np.ndarray, mount_position: np.ndarray, dh: np.ndarray
) -> np.ndarray:
    """∂e_E/∂ξ ≈ J(ξ) J_ξ(ξ) (6, 6+n) (exact for the position, at zero error for the attitude)."""
    rot, pos = frame_poses(xi, mount_rotation, mount_position, dh)
    return end_effector_jacobian(rot, pos) @ state_transform(xi)


@njit(cache=True)
def ee_curvature(
    xi: np.ndarray,
    lam: np.ndarray,
    free: np.ndarray,
    mount_rotation: np.ndarray,
    mount_position: np.ndarray,
    dh: np.ndarray,
) -> np.ndarray:
    """Σ_a λ_ia ∇²e_a at each point (n_p, 6+n, 6+n), central differences of J J_ξ, made PSD.

    ``lam`` (n_p, 6); a point whose λ are all zero gets a zero block; ``free`` as in
    :func:`ee_hessians`.
    """
    n_p, m = xi.shape
    out = np.zeros((n_p, m, m))
    eps = 1e-6
    for i in range(n_p):
        if not np.any(lam[i] != 0.0):
            continue
        H = np.zeros((m, m))
        for j in range(3, m):
            if not free[j]:
                continue
            xp = xi[i].copy()
            xm = xi[i].copy()
            xp[j] += eps
            xm[j] -= eps
            jp = _ee_state_jacobian(xp, mount_rotation, mount_position, dh)
            jm = _ee_state_jacobian(xm, mount_rotation, mount_position, dh)
            dj = (jp - jm) / (2.0 * eps)
            H[j] = lam[i] @ dj
        H = 0.5 * (H + H.T)
        w, v = np.linalg.eigh(H)
        out[i] = (v * np.maximum(w, 0.0)) @ v.T
    return out
