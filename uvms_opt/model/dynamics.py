"""Rigid-body and hydrodynamic dynamics of the UVMS, (3)–(5), as compiled kernels.

``M(ξ) ζ̇ + C(ξ,ζ) ζ + D(ξ,ζ) ζ + g(ξ) = τ`` is built from the bodies
b ∈ {vehicle, link 1..n}, each with a 6×6 rigid inertia ``I_rb[b]`` and added
mass ``I_a[b]`` at its frame origin (the body equations: docs/model.md §4):

* :func:`inverse_dynamics` — recursive Newton–Euler in body coordinates, the
  hydrodynamic terms on each body's twist relative to the current.
* :func:`mass_matrix` — composite rigid-body algorithm on ``I_rb + I_a``.
* :func:`forward_dynamics` — ``ζ̇ = M^{-1} (τ − n)`` with n the inverse
  dynamics at ζ̇ = 0, solved by Cholesky.

``restoring`` rows are point forces ``(body, f_down [N], x, y, z [m])``:
weight (positive) or buoyancy (negative) acting along NED z at a point of the
body. ``link_hydro`` rows are ``(length, diameter, C_d, C_x)`` of links 1..n.

The kernels take the model's packed arrays as flat arguments, and so do the
kernels of :mod:`.integration` and the EKF that call them (why not one
NamedTuple: docs/model.md §7).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .hydrodynamics import link_drag_into, vehicle_damping_into
from .kinematics import relative_poses, relative_poses_into
from .rotations import rzyx_into
from .spatial import (
    add_congruence6,
    add_wrench_to_parent,
    inertial_wrench,
    motion_to_child,
    motion_transform_into,
    mtv6_into,
)

__all__ = [
    "Workspace",
    "dynamics_workspace",
    "forward_dynamics",
    "forward_dynamics_into",
    "inverse_dynamics",
    "mass_matrix",
]


Workspace = tuple[np.ndarray, ...]
"""The scratch arrays of :func:`forward_dynamics_into` (:func:`dynamics_workspace`)."""


@njit(cache=True)
def _newton_euler(
    xi: np.ndarray,
    zeta: np.ndarray,
    zeta_dot: np.ndarray,
    v_c: np.ndarray,
    v_c_dot: np.ndarray,
    rel_r: np.ndarray,
    rel_p: np.ndarray,
    I_rb: np.ndarray,
    I_a: np.ndarray,
    restoring: np.ndarray,
    D_quadratic: np.ndarray,
    D_lift: np.ndarray,
    link_hydro: np.ndarray,
    rho: float,
    strips: int,
) -> np.ndarray:
    """Newton–Euler pass on precomputed relative poses (see :func:`inverse_dynamics`).

    The outward pass carries the twist V, acceleration A and rotation R_b^I of
    one body at a time, updated in place from parent to child, and computes each
    body's wrench as soon as its motion is known; the inward pass adds the
    wrenches into the parents. Besides τ, one call allocates only the wrenches
    (n + 1, 6), a (5, 6) scratch block and R_B^I.
    """
    n = xi.shape[0] - 6
    tau = np.empty(6 + n)
    wrench = np.empty((n + 1, 6))  # F_b in body-b coordinates
    work = np.empty((5, 6))
    rot = np.empty((3, 3))
    _newton_euler_into(
        xi, zeta, zeta_dot, v_c, v_c_dot, rel_r, rel_p, I_rb, I_a, restoring, D_quadratic,
        D_lift, link_hydro, rho, strips, tau, wrench, work, rot,
    )  # fmt: skip
    return tau


@njit(cache=True)
def _newton_euler_into(
    xi: np.ndarray,
    zeta: np.ndarray,
    zeta_dot: np.ndarray,
    v_c: np.ndarray,
    v_c_dot: np.ndarray,
    rel_r: np.ndarray,
    rel_p: np.ndarray,
    I_rb: np.ndarray,
    I_a: np.ndarray,
    restoring: np.ndarray,
    D_quadratic: np.ndarray,
    D_lift: np.ndarray,
    link_hydro: np.ndarray,
    rho: float,
    strips: int,
    tau: np.ndarray,
    wrench: np.ndarray,
    work: np.ndarray,
    rot: np.ndarray,
) -> None:
    """:func:`_newton_euler` into τ (6+n,).

    Scratch: ``wrench`` (n + 1, 6), ``work`` (5, 6), ``rot`` (3, 3); no allocation.
    """
    n = xi.shape[0] - 6
    nb = n + 1
    twist, accel, twist_r, accel_r, f_h = work[0], work[1], work[2], work[3], work[4]
    rzyx_into(xi[3], xi[4], xi[5], rot)  # R_b^I of the current body b
    for i in range(6):
        twist[i] = zeta[i]
        accel[i] = zeta_dot[i]
    for b in range(nb):
        if b > 0:  # parent b − 1 → body b
            r, p = rel_r[b - 1], rel_p[b - 1]
            qd, qdd = zeta[5 + b], zeta_dot[5 + b]
            motion_to_child(r, p, twist)
            motion_to_child(r, p, accel)
            # + S q̈ + (V ×) S q̇ with S = [0; e_z]
            accel[3] += twist[4] * qd
            accel[4] -= twist[3] * qd
            accel[5] += qdd
            accel[0] += twist[1] * qd
            accel[1] -= twist[0] * qd
            twist[5] += qd
            for i in range(3):  # R_b^I = R_{b-1}^I R, row i from row i
                c0, c1, c2 = rot[i, 0], rot[i, 1], rot[i, 2]
                for j in range(3):
                    rot[i, j] = c0 * r[0, j] + c1 * r[1, j] + c2 * r[2, j]

        # Motion relative to the water: V_r = V − [Rᵀ v_c; 0],
        # A_r = A − [Rᵀ v̇_c − ω × Rᵀ v_c; 0] (the current's acceleration seen in {b}).
        w0, w1, w2 = twist[3], twist[4], twist[5]
        vc0 = rot[0, 0] * v_c[0] + rot[1, 0] * v_c[1] + rot[2, 0] * v_c[2]
        vc1 = rot[0, 1] * v_c[0] + rot[1, 1] * v_c[1] + rot[2, 1] * v_c[2]
        vc2 = rot[0, 2] * v_c[0] + rot[1, 2] * v_c[1] + rot[2, 2] * v_c[2]
        ac0 = rot[0, 0] * v_c_dot[0] + rot[1, 0] * v_c_dot[1] + rot[2, 0] * v_c_dot[2]
        ac1 = rot[0, 1] * v_c_dot[0] + rot[1, 1] * v_c_dot[1] + rot[2, 1] * v_c_dot[2]
        ac2 = rot[0, 2] * v_c_dot[0] + rot[1, 2] * v_c_dot[1] + rot[2, 2] * v_c_dot[2]
        for i in range(6):
            twist_r[i] = twist[i]
            accel_r[i] = accel[i]
        twist_r[0] -= vc0
        twist_r[1] -= vc1
        twist_r[2] -= vc2
        accel_r[0] -= ac0 - (w1 * vc2 - w2 * vc1)
        accel_r[1] -= ac1 - (w2 * vc0 - w0 * vc2)
        accel_r[2] -= ac2 - (w0 * vc1 - w1 * vc0)

        f = wrench[b]
        inertial_wrench(I_rb[b], twist, accel, f)
        inertial_wrench(I_a[b], twist_r, accel_r, f_h)
        for i in range(6):
            f[i] += f_h[i]
        if b == 0:
            vehicle_damping_into(twist_r, D_quadratic, D_lift, f_h)
        else:
            h = link_hydro[b - 1]
            link_drag_into(twist_r, h[0], h[1], h[2], h[3], rho, strips, f_h)
        for i in range(6):
            f[i] -= f_h[i]
        for i in range(restoring.shape[0]):
            if int(restoring[i, 0]) != b:
                continue
            # the point force along NED +z, in body-b coordinates, at x
            down, x = restoring[i, 1], restoring[i, 2:5]
            d0, d1, d2 = rot[2, 0] * down, rot[2, 1] * down, rot[2, 2] * down
            f[0] -= d0
            f[1] -= d1
            f[2] -= d2
            f[3] -= x[1] * d2 - x[2] * d1
            f[4] -= x[2] * d0 - x[0] * d2
            f[5] -= x[0] * d1 - x[1] * d0

    for k in range(nb - 1, 0, -1):
        tau[5 + k] = wrench[k, 5]
        add_wrench_to_parent(rel_r[k - 1], rel_p[k - 1], wrench[k], wrench[k - 1])
    for i in range(6):
        tau[i] = wrench[0, i]


@njit(cache=True)
def inverse_dynamics(
    xi: np.ndarray,
    zeta: np.ndarray,
    zeta_dot: np.ndarray,
    v_c: np.ndarray,
    v_c_dot: np.ndarray,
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
    """Generalized force τ (6+n,) that produces ζ̇ at (ξ, ζ) in the current v_c (NED).

    ``v_c`` and ``v_c_dot`` are the current's velocity [m/s] and acceleration
    [m/s²] in NED, shape (3,).
    """
    rel_r, rel_p = relative_poses(xi[6:], mount_rotation, mount_position, dh)
    return _newton_euler(
        xi, zeta, zeta_dot, v_c, v_c_dot, rel_r, rel_p, I_rb, I_a, restoring,
        D_quadratic, D_lift, link_hydro, rho, strips,
    )  # fmt: skip


@njit(cache=True)
def _composite_inertia(rel_r: np.ndarray, rel_p: np.ndarray, I_total: np.ndarray) -> np.ndarray:
    """Composite rigid-body algorithm on precomputed relative poses.

    Allocates the motion transforms (n + 1, 6, 6) (row 0, which body 0 does
    not need, is the 6×6 scratch), the composite inertias and M.
    """
    nb = rel_r.shape[0]  # n + 1 rows: bodies 1..n, then {E}
    n = nb - 1
    x = np.empty((nb, 6, 6))  # x[k]: motion transform from body k − 1 to body k
    composite = np.empty_like(I_total)
    m = np.empty((6 + n, 6 + n))
    _composite_inertia_into(rel_r, rel_p, I_total, x, composite, m)
    return m


@njit(cache=True)
def _composite_inertia_into(
    rel_r: np.ndarray,
    rel_p: np.ndarray,
    I_total: np.ndarray,
    x: np.ndarray,
    composite: np.ndarray,
    m: np.ndarray,
) -> None:
    """:func:`_composite_inertia` into m (6+n, 6+n); scratch x, composite (n + 1, 6, 6)."""
    nb = rel_r.shape[0]
    work = x[0]
    composite[:] = I_total
    for k in range(1, nb):
        motion_transform_into(rel_r[k - 1], rel_p[k - 1], x[k])
    for k in range(nb - 1, 0, -1):
        add_congruence6(x[k], composite[k], work, composite[k - 1])
    m[:] = 0.0
    m[:6, :6] = composite[0]
    for k in range(1, nb):
        # F = composite inertia times joint k's axis S = e_6, carried down to {B}
        f, g = work[0], work[1]
        for i in range(6):
            f[i] = composite[k, i, 5]
        m[5 + k, 5 + k] = f[5]
        j = k
        while j > 1:
            mtv6_into(x[j], f, g)
            f, g = g, f
            j -= 1
            m[5 + k, 5 + j] = f[5]
            m[5 + j, 5 + k] = f[5]
        mtv6_into(x[1], f, g)
        m[5 + k, :6] = g
        m[:6, 5 + k] = g


@njit(cache=True)
def mass_matrix(
    xi: np.ndarray,
    mount_rotation: np.ndarray,
    mount_position: np.ndarray,
    dh: np.ndarray,
    I_total: np.ndarray,
) -> np.ndarray:
    """M(ξ) (6+n, 6+n), rigid and added mass, by the composite rigid-body algorithm."""
    rel_r, rel_p = relative_poses(xi[6:], mount_rotation, mount_position, dh)
    return _composite_inertia(rel_r, rel_p, I_total)


@njit(cache=True)
def _cholesky_solve(m: np.ndarray, b: np.ndarray) -> bool:
    """Solve M x = b in place for M (k, k) symmetric positive definite, b (k,).

    Cholesky ``M = L Lᵀ`` on M's lower triangle (overwritten by L; the strict
    upper triangle is not used), then ``x`` over ``b``. Returns False, with ``b``
    untouched, if M or b is not finite or a pivot is not positive; the caller
    then falls back to :func:`numpy.linalg.solve`. For the 9×9 M of the UVMS
    this is about three times faster than LAPACK's LU through
    ``np.linalg.solve`` (no copies, no pivoting) and agrees with it to rounding
    (≈ 1e-14 relative at cond(M) ≈ 1e4).
    """
    k = b.shape[0]
    for i in range(k):
        if not math.isfinite(b[i]):
            return False
        for j in range(k):
            if not math.isfinite(m[i, j]):
                return False
    for j in range(k):
        d = m[j, j]
        for c in range(j):
            d -= m[j, c] * m[j, c]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        m[j, j] = d
        for i in range(j + 1, k):
            s = m[i, j]
            for c in range(j):
                s -= m[i, c] * m[j, c]
            m[i, j] = s / d
    for i in range(k):  # L y = b
        s = b[i]
        for c in range(i):
            s -= m[i, c] * b[c]
        b[i] = s / m[i, i]
    for i in range(k - 1, -1, -1):  # Lᵀ x = y
        s = b[i]
        for c in range(i + 1, k):
            s -= m[c, i] * b[c]
        b[i] = s / m[i, i]
    return True


@njit(cache=True)
def forward_dynamics(
    xi: np.ndarray,
    zeta: np.ndarray,
    tau: np.ndarray,
    v_c: np.ndarray,
    v_c_dot: np.ndarray,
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
    """ζ̇ (6+n,) from ``M ζ̇ = τ − n(ξ, ζ)``.

    Arguments as in :func:`inverse_dynamics`, plus ``I_total = I_rb + I_a``
    (packed once per model, not summed per call).
    """
    out = np.empty(zeta.shape[0])
    forward_dynamics_into(
        xi, zeta, tau, v_c, v_c_dot, mount_rotation, mount_position, dh, I_rb, I_a, I_total,
        restoring, D_quadratic, D_lift, link_hydro, rho, strips,
        dynamics_workspace(zeta.shape[0]), out,
    )  # fmt: skip
    return out


@njit(cache=True)
def dynamics_workspace(n_dof: int) -> Workspace:
    """Scratch arrays of :func:`forward_dynamics_into` for 6 + n = ``n_dof`` coordinates."""
    nb = n_dof - 5
    return (
        np.empty((nb, 3, 3)), np.empty((nb, 3)),  # relative poses
        np.empty((nb, 6)), np.empty((5, 6)), np.empty((3, 3)),  # Newton–Euler
        np.zeros(n_dof),  # ζ̇ = 0 of the bias
        np.empty((nb, 6, 6)), np.empty((nb, 6, 6)), np.empty((n_dof, n_dof)),  # M
    )  # fmt: skip


@njit(cache=True)
def forward_dynamics_into(
    xi: np.ndarray,
    zeta: np.ndarray,
    tau: np.ndarray,
    v_c: np.ndarray,
    v_c_dot: np.ndarray,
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
    ws: Workspace,
    out: np.ndarray,
) -> None:
    """:func:`forward_dynamics` into ``out`` (6+n,), on the scratch :func:`dynamics_workspace`.

    No allocation (but in the fallback below); the same numbers as
    :func:`forward_dynamics`, which calls it.
    """
    rel_r, rel_p, wrench, work, rot, zero, x, composite, mass = ws
    relative_poses_into(xi[6:], mount_rotation, mount_position, dh, rel_r, rel_p)
    _newton_euler_into(
        xi, zeta, zero, v_c, v_c_dot, rel_r, rel_p, I_rb, I_a, restoring, D_quadratic,
        D_lift, link_hydro, rho, strips, out, wrench, work, rot,
    )  # fmt: skip
    for i in range(out.shape[0]):  # τ − n, in place of the bias n
        out[i] = tau[i] - out[i]
    _composite_inertia_into(rel_r, rel_p, I_total, x, composite, mass)
    if _cholesky_solve(mass, out):
        return
    # M or τ − n not finite, or M not positive definite: LAPACK's LU, which
    # raises LinAlgError as before on non-finite or singular input.
    out[:] = np.linalg.solve(_composite_inertia(rel_r, rel_p, I_total), out)
