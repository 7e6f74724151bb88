"""Forward kinematics and Jacobians of the UVMS, (1)–(2) and (39).

Bodies are numbered 0 (vehicle, frame {B}) and 1..n (links, D-H frames); the
end-effector frame {E} is fixed to body n. ``xi = [η1, η2, q]`` and
``zeta = [ν1, ν2, q̇]`` as in docs/model.md §1.

Frame data used by the kernels:

``mount_rotation`` (3, 3), ``mount_position`` (3,)
    Pose of the arm base frame {0} in {B} (R_0^B, p_0^B).
``dh`` (n + 1, 3)
    Modified D-H rows (α_{k−1}, a_{k−1}, d_k) of joints 1..n, then of {E}.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .rotations import rzyx, rzyx_into, tzyx, tzyx_into, tzyx_inverse
from .spatial import cross3, mm3, mv3

__all__ = [
    "end_effector_jacobian",
    "frame_poses",
    "relative_poses",
    "relative_poses_into",
    "state_transform",
    "state_transform_inverse",
    "state_transform_inverse_into",
    "task_jacobian",
]


@njit(cache=True)
def relative_poses(
    q: np.ndarray, mount_rotation: np.ndarray, mount_position: np.ndarray, dh: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Poses of each frame in its parent: bodies 1..n, then {E}.

    Row k (0-based) is the pose of frame k+1 in frame k, with frame 0 meaning
    {B} (the mount is folded into row 0); row n is {E} in body n. Modified
    D-H: ``T = Rx(α) Tx(a) Rz(θ) Tz(d)``.

    Returns
    -------
    rotations
        (n + 1, 3, 3), child-to-parent.
    positions
        (n + 1, 3), child origin in the parent [m].
    """
    n = q.shape[0]
    rotations = np.empty((n + 1, 3, 3))
    positions = np.empty((n + 1, 3))
    relative_poses_into(q, mount_rotation, mount_position, dh, rotations, positions)
    return rotations, positions


@njit(cache=True)
def relative_poses_into(
    q: np.ndarray,
    mount_rotation: np.ndarray,
    mount_position: np.ndarray,
    dh: np.ndarray,
    rotations: np.ndarray,
    positions: np.ndarray,
) -> None:
    """:func:`relative_poses` written into rotations (n + 1, 3, 3) and positions (n + 1, 3)."""
    n = q.shape[0]
    for k in range(n + 1):
        alpha, a, d = dh[k, 0], dh[k, 1], dh[k, 2]
        theta = q[k] if k < n else 0.0
        ca, sa = math.cos(alpha), math.sin(alpha)
        ct, st = math.cos(theta), math.sin(theta)
        r = rotations[k]  # Rx(α) Rz(θ)
        r[0, 0], r[0, 1], r[0, 2] = ct, -st, 0.0
        r[1, 0], r[1, 1], r[1, 2] = ca * st, ca * ct, -sa
        r[2, 0], r[2, 1], r[2, 2] = sa * st, sa * ct, ca
        p = positions[k]
        p[0], p[1], p[2] = a, -sa * d, ca * d
    # Fold the mount into row 0: R ← R_0^B R, p ← p_0^B + R_0^B p, column by column
    # (each column of R and p is read once, before it is overwritten).
    mr, r, p = mount_rotation, rotations[0], positions[0]
    for j in range(3):
        c0, c1, c2 = r[0, j], r[1, j], r[2, j]
        for i in range(3):
            r[i, j] = mr[i, 0] * c0 + mr[i, 1] * c1 + mr[i, 2] * c2
    p0, p1, p2 = p[0], p[1], p[2]
    for i in range(3):
        p[i] = mount_position[i] + (mr[i, 0] * p0 + mr[i, 1] * p1 + mr[i, 2] * p2)


@njit(cache=True)
def frame_poses(
    xi: np.ndarray, mount_rotation: np.ndarray, mount_position: np.ndarray, dh: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Poses in {I} of {B}, the link frames 1..n and {E}.

    Returns
    -------
    rotations
        (n + 2, 3, 3), frame-to-NED.
    positions
        (n + 2, 3), frame origins in NED [m].
    """
    q = xi[6:]
    n = q.shape[0]
    rel_r, rel_p = relative_poses(q, mount_rotation, mount_position, dh)
    rotations = np.empty((n + 2, 3, 3))
    positions = np.empty((n + 2, 3))
    rotations[0] = rzyx(xi[3], xi[4], xi[5])
    positions[0] = xi[:3]
    for k in range(n + 1):
        positions[k + 1] = positions[k] + mv3(rotations[k], rel_p[k])
        rotations[k + 1] = mm3(rotations[k], rel_r[k])
    return rotations, positions


@njit(cache=True)
def end_effector_jacobian(rotations: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """J of (1): ``[ṗ_E; ω_E] = J ζ`` in {I}, shape (6, 6 + n).

    ``ṗ_E = R ν1 − S(p_E − η1) R ν2 + Σ z_k × (p_E − o_k) q̇_k``,
    ``ω_E = R ν2 + Σ z_k q̇_k`` with R = R_B^I and z_k, o_k the axis and
    origin of joint k in {I}; inputs from :func:`frame_poses`.
    """
    n = rotations.shape[0] - 2
    jac = np.zeros((6, 6 + n))
    r_b = rotations[0]
    p_e = positions[n + 1]
    arm = p_e - positions[0]
    jac[:3, :3] = r_b
    jac[3:, 3:6] = r_b
    for j in range(3):
        col = r_b[:, j]
        jac[:3, 3 + j] = cross3(col, arm)
    for k in range(n):
        z = rotations[k + 1][:, 2].copy()
        jac[:3, 6 + k] = cross3(z, p_e - positions[k + 1])
        jac[3:, 6 + k] = z
    return jac


@njit(cache=True)
def state_transform(xi: np.ndarray) -> np.ndarray:
    """J_ξ(η2) of (2): ``ζ = J_ξ ξ̇`` = blockdiag(R_I^B, T(η2)^{-1}, I_n), (6+n, 6+n)."""
    m = xi.shape[0]
    out = np.eye(m)
    out[:3, :3] = rzyx(xi[3], xi[4], xi[5]).T
    out[3:6, 3:6] = tzyx_inverse(xi[3], xi[4])
    return out


@njit(cache=True)
def state_transform_inverse(xi: np.ndarray) -> np.ndarray:
    """J_ξ^{-1}: ``ξ̇ = J_ξ^{-1} ζ`` = blockdiag(R_B^I, T(η2), I_n); singular at θ = ±90°."""
    m = xi.shape[0]
    out = np.eye(m)
    out[:3, :3] = rzyx(xi[3], xi[4], xi[5])
    out[3:6, 3:6] = tzyx(xi[3], xi[4])
    return out


@njit(cache=True)
def state_transform_inverse_into(xi: np.ndarray, out: np.ndarray) -> None:
    """:func:`state_transform_inverse` into ``out`` (6+n, 6+n), whose other entries it has.

    Writes the R_B^I and T(η2) blocks only: ``out`` must hold the identity
    outside them (and T's zeros), as after one call of :func:`state_transform_inverse`.
    """
    rzyx_into(xi[3], xi[4], xi[5], out[:3, :3])
    tzyx_into(xi[3], xi[4], out[3:6, 3:6])


@njit(cache=True)
def task_jacobian(xi: np.ndarray, n_task_joints: int) -> np.ndarray:
    """J_s of (39): η̇_s = J_s ζ for η_s = [φ, θ, ψ, q_1..q_m], shape (3 + m, 6 + n).

    ``m = n_task_joints`` (the paper: 2, i.e. q1 and q2).
    """
    m_dof = xi.shape[0]
    jac = np.zeros((3 + n_task_joints, m_dof))
    jac[:3, 3:6] = tzyx(xi[3], xi[4])
    for k in range(n_task_joints):
        jac[3 + k, 6 + k] = 1.0
    return jac
