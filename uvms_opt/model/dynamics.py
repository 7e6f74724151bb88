"""Rigid-body and hydrodynamic dynamics of the UVMS, (3)–(5), as compiled kernels.

``M(ξ) ζ̇ + C(ξ,ζ) ζ + D(ξ,ζ) ζ + g(ξ) = τ`` is built from the bodies
b ∈ {vehicle, link 1..n}, each with a 6×6 rigid inertia ``I_rb[b]`` and added
mass ``I_a[b]`` at its frame origin (SPEC §5):

* :func:`inverse_dynamics` — recursive Newton–Euler in body coordinates. Per
  body, with twist V and its body-coordinate derivative A,
  ``F_b = I_rb A + V ×* (I_rb V) + I_a (A − A_c) + V_r ×* (I_a V_r)
  − F_hydro(V_r) − F_restoring``, V_r = V − V_c the twist relative to the
  current, A_c the current's acceleration seen in the body frame.
* :func:`mass_matrix` — composite rigid-body algorithm on ``I_rb + I_a``.
* :func:`forward_dynamics` — ``ζ̇ = M^{-1} (τ − n)`` with n the inverse
  dynamics at ζ̇ = 0.

``restoring`` rows are point forces ``(body, f_down [N], x, y, z [m])``:
weight (positive) or buoyancy (negative) acting along NED z at a point of the
body. ``link_hydro`` rows are ``(length, diameter, C_d, C_x)`` of links 1..n.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .hydrodynamics import link_drag, vehicle_damping
from .kinematics import relative_poses
from .rotations import rzyx
from .spatial import (
    congruence6,
    cross3,
    cross_force,
    mm3,
    motion_transform,
    mtv3,
    mtv6,
    mv3,
    mv6,
)

__all__ = ["forward_dynamics", "inverse_dynamics", "mass_matrix"]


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
    """Newton–Euler pass on precomputed relative poses (see :func:`inverse_dynamics`)."""
    n = xi.shape[0] - 6
    nb = n + 1
    twist = np.empty((nb, 6))
    accel = np.empty((nb, 6))
    rot = np.empty((nb, 3, 3))
    twist[0] = zeta[:6]
    accel[0] = zeta_dot[:6]
    rot[0] = rzyx(xi[3], xi[4], xi[5])
    for k in range(1, nb):
        r, p = rel_r[k - 1], rel_p[k - 1]
        qd, qdd = zeta[5 + k], zeta_dot[5 + k]
        v_p, w_p = twist[k - 1, :3], twist[k - 1, 3:]
        a_p, al_p = accel[k - 1, :3], accel[k - 1, 3:]
        w = mtv3(r, w_p)
        v = mtv3(r, v_p + cross3(w_p, p))
        al = mtv3(r, al_p)
        a = mtv3(r, a_p + cross3(al_p, p))
        # + S q̈ + (V ×) S q̇ with S = [0; e_z]
        al[0] += w[1] * qd
        al[1] -= w[0] * qd
        al[2] += qdd
        a[0] += v[1] * qd
        a[1] -= v[0] * qd
        w[2] += qd
        twist[k, :3] = v
        twist[k, 3:] = w
        accel[k, :3] = a
        accel[k, 3:] = al
        rot[k] = mm3(rot[k - 1], r)

    wrench = np.empty((nb, 6))
    for b in range(nb):
        vc_b = mtv3(rot[b], v_c)
        w_b = twist[b, 3:]
        twist_r = twist[b].copy()
        twist_r[:3] -= vc_b
        accel_r = accel[b].copy()
        accel_r[:3] -= mtv3(rot[b], v_c_dot) - cross3(w_b, vc_b)
        f = mv6(I_rb[b], accel[b]) + cross_force(twist[b], mv6(I_rb[b], twist[b]))
        f += mv6(I_a[b], accel_r) + cross_force(twist_r, mv6(I_a[b], twist_r))
        if b == 0:
            f -= vehicle_damping(twist_r, D_quadratic, D_lift)
        else:
            h = link_hydro[b - 1]
            f -= link_drag(twist_r, h[0], h[1], h[2], h[3], rho, strips)
        wrench[b] = f
    for i in range(restoring.shape[0]):
        b = int(restoring[i, 0])
        down = rot[b][2, :] * restoring[i, 1]  # NED +z force in body-b coordinates
        wrench[b, :3] -= down
        wrench[b, 3:] -= cross3(restoring[i, 2:5], down)

    tau = np.empty(6 + n)
    for k in range(nb - 1, 0, -1):
        tau[5 + k] = wrench[k, 5]
        r, p = rel_r[k - 1], rel_p[k - 1]
        f_par = mv3(r, wrench[k, :3])
        wrench[k - 1, :3] += f_par
        wrench[k - 1, 3:] += mv3(r, wrench[k, 3:]) + cross3(p, f_par)
    tau[:6] = wrench[0]
    return tau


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
    """Composite rigid-body algorithm on precomputed relative poses."""
    nb = rel_r.shape[0]  # n + 1 rows: bodies 1..n, then {E}
    n = nb - 1
    x = np.empty((nb, 6, 6))
    composite = I_total.copy()
    for k in range(1, nb):
        x[k] = motion_transform(rel_r[k - 1], rel_p[k - 1])
    for k in range(nb - 1, 0, -1):
        composite[k - 1] += congruence6(x[k], composite[k])
    m = np.zeros((6 + n, 6 + n))
    m[:6, :6] = composite[0]
    for k in range(1, nb):
        f = composite[k][:, 5].copy()
        m[5 + k, 5 + k] = f[5]
        j = k
        while j > 1:
            f = mtv6(x[j], f)
            j -= 1
            m[5 + k, 5 + j] = f[5]
            m[5 + j, 5 + k] = f[5]
        f = mtv6(x[1], f)
        m[5 + k, :6] = f
        m[:6, 5 + k] = f
    return m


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
    rel_r, rel_p = relative_poses(xi[6:], mount_rotation, mount_position, dh)
    bias = _newton_euler(
        xi, zeta, np.zeros_like(zeta), v_c, v_c_dot, rel_r, rel_p, I_rb, I_a, restoring,
        D_quadratic, D_lift, link_hydro, rho, strips,
    )  # fmt: skip
    m = _composite_inertia(rel_r, rel_p, I_total)
    return np.linalg.solve(m, tau - bias)
