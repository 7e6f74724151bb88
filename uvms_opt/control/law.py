"""The controllers' laws as one compiled call per period (the loop's path).

:class:`~.tracking.TrackingController` (law (20) with the end-effector term,
IDC and the exact fuzzy compensator) and :class:`~.hinf.HInfinityController`
(law (42)) call these kernels instead of their Python steps when they can:
every operation is the Python step's, in its order, on the same layout (the
matrix–vector products are the same BLAS calls numpy makes), so the outputs
are the same numbers. The Python steps stay the reference and the path of
everything else (the priority law, a discretized fuzzy system, odd inputs).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..model.dynamics import _composite_inertia, _newton_euler
from ..model.kinematics import end_effector_jacobian, frame_poses, relative_poses
from ..model.rotations import attitude_error, rzyx
from .base import Reference
from .fuzzy import _gains_exact

__all__: list[str] = []


def _pose_arrays(reference: Reference) -> bool:
    """True if the reference's end-effector pose is float arrays of shapes (3,) and (3, 3)."""
    p, r = reference.ee_position, reference.ee_rotation
    return (
        type(p) is np.ndarray and p.dtype == np.float64 and p.shape == (3,)
        and type(r) is np.ndarray and r.dtype == np.float64 and r.shape == (3, 3)
    )  # fmt: skip


def _float_vectors(shape: tuple[int], *vectors: object) -> bool:
    """True if every vector is a float64 array of ``shape``."""
    for v in vectors:
        if not (type(v) is np.ndarray and v.dtype == np.float64 and v.shape == shape):
            return False
    return True


@njit(cache=True)
def _operational_force(M: np.ndarray, J: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Λ_E f = (J M^{-1} Jᵀ)^{-1} f (6,), for M (6+n, 6+n) and J (6, 6+n)."""
    lam_inv = J @ np.linalg.solve(M, np.ascontiguousarray(J.T))  # (6, 6)
    return np.linalg.solve(lam_inv, f)


@njit(cache=True)
def _errors_and_model(
    xi: np.ndarray,
    zeta: np.ndarray,
    xi_d: np.ndarray,
    zeta_d: np.ndarray,
    ee_position: np.ndarray,
    ee_rotation: np.ndarray,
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
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """e, ė, e_E, J of :func:`~.errors.tracking_errors`; M*, n* (still water)."""
    m = xi.shape[0]
    r_b = rzyx(xi[3], xi[4], xi[5])
    r_bd = rzyx(xi_d[3], xi_d[4], xi_d[5])
    e = np.empty(m)
    e[:3] = r_b.T @ (xi[:3] - xi_d[:3])
    e[3:6] = r_bd.T @ attitude_error(r_b, r_bd)
    e[6:] = xi[6:] - xi_d[6:]
    rot, pos = frame_poses(xi, mount_rotation, mount_position, dh)
    jac = end_effector_jacobian(rot, pos)
    e_E = np.empty(6)
    e_E[:3] = pos[-1] - ee_position
    e_E[3:] = attitude_error(rot[-1], ee_rotation)
    rel_r, rel_p = relative_poses(xi[6:], mount_rotation, mount_position, dh)
    mass = _composite_inertia(rel_r, rel_p, I_total)
    still = np.zeros(3)
    bias = _newton_euler(
        xi, zeta, np.zeros(m), still, still, rel_r, rel_p, I_rb, I_a, restoring,
        D_quadratic, D_lift, link_hydro, rho, strips,
    )  # fmt: skip
    return e, zeta - zeta_d, e_E, jac, mass, bias


@njit(cache=True)
def _proposed_law(
    xi: np.ndarray,
    zeta: np.ndarray,
    xi_d: np.ndarray,
    zeta_d: np.ndarray,
    zeta_dot_d: np.ndarray,
    ee_position: np.ndarray,
    ee_rotation: np.ndarray,
    tau_prev: np.ndarray,
    k1: np.ndarray,
    k2: np.ndarray,
    k_E: np.ndarray,
    operational: bool,
    idc: bool,
    beta: np.ndarray,
    dt: float,
    delta_hat: np.ndarray,
    previous: bool,
    M0: np.ndarray,
    zeta0: np.ndarray,
    n0: np.ndarray,
    fuzzy: bool,
    fuzzy_params: np.ndarray,
    fuzzy_pairs: np.ndarray,
    epsilon: np.ndarray,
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
) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Law (20) with the end-effector term, IDC (if ``idc``) and the fuzzy term (if ``fuzzy``).

    ``delta_hat`` and (``previous``) M0, ζ0, n0 are the IDC's state;
    returns (ok, rows, e_E, M*, n*) with ``rows`` (6, 6+n) = [u_c; u; δ̂; u_fuzzy;
    e; ė] (one array to box, not six); ok is False when e holds a NaN with the
    fuzzy term on (the Python step raises then).
    """
    e, e_dot, e_E, jac, M, n = _errors_and_model(
        xi, zeta, xi_d, zeta_d, ee_position, ee_rotation, mount_rotation, mount_position,
        dh, I_rb, I_a, I_total, restoring, D_quadratic, D_lift, link_hydro, rho, strips,
    )  # fmt: skip
    m = xi.shape[0]
    if idc:  # InertialDelayControl.update
        d = delta_hat.copy()
        if previous:
            delta_bar = 0.5 * (M + M0) @ (zeta - zeta0) / dt + 0.5 * (n + n0) - tau_prev
            d = beta * d + (1.0 - beta) * delta_bar
    else:
        d = np.zeros(m)
    a0 = zeta_dot_d - k2 * e_dot - k1 * e
    u = M @ a0 + n - d
    if np.any(k_E != 0.0):
        f = k_E * e_E
        if operational:
            f = _operational_force(M, jac, f)
        u -= jac.T @ f
    rows = np.empty((6, m))
    if fuzzy:  # FuzzyCompensator.compensation
        gains = np.empty(m)
        if not _gains_exact(e, fuzzy_params, fuzzy_pairs, gains):
            return False, rows, e_E, M, n
        u_fuzzy = gains * d + epsilon
    else:
        u_fuzzy = np.zeros(m)
    rows[0] = u - u_fuzzy
    rows[1] = u
    rows[2] = d
    rows[3] = u_fuzzy
    rows[4] = e
    rows[5] = e_dot
    return True, rows, e_E, M, n


@njit(cache=True)
def _hinf_law(
    xi: np.ndarray,
    zeta: np.ndarray,
    xi_d: np.ndarray,
    zeta_d: np.ndarray,
    zeta_dot_d: np.ndarray,
    ee_position: np.ndarray,
    ee_rotation: np.ndarray,
    disturbance: np.ndarray,
    K_p: np.ndarray,
    K_v: np.ndarray,
    K_h: np.ndarray,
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
    """Law (42) with the EKF's disturbance estimate: (rows (3, 6+n) = [u; e; ė], e_E)."""
    e, e_dot, e_E, _, M, n = _errors_and_model(
        xi, zeta, xi_d, zeta_d, ee_position, ee_rotation, mount_rotation, mount_position,
        dh, I_rb, I_a, I_total, restoring, D_quadratic, D_lift, link_hydro, rho, strips,
    )  # fmt: skip
    m = xi.shape[0]
    x_tilde = np.empty(2 * m)
    x_tilde[:m] = e
    x_tilde[m:] = e_dot
    v = zeta_dot_d - K_v * e_dot - K_p * e - K_h @ x_tilde
    rows = np.empty((3, m))
    rows[0] = M @ v + n - disturbance
    rows[1] = e
    rows[2] = e_dot
    return rows, e_E
