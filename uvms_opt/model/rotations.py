"""Rotation and quaternion utilities (Fossen's notation, ZYX Euler angles).

All functions are compiled with numba so the dynamics and planning kernels can
call them; they accept and return float64 arrays. Quaternions are scalar-first
``(w, x, y, z)``. ``R_body_to_ned`` style names: :func:`rzyx` returns the
rotation that maps body-frame coordinates to NED coordinates.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "attitude_error",
    "euler_from_rotation",
    "quaternion_from_rotation",
    "quaternion_multiply",
    "rotation_from_quaternion",
    "rotation_log",
    "rx",
    "rz",
    "rzyx",
    "rzyx_into",
    "skew",
    "tzyx",
    "tzyx_into",
    "tzyx_inverse",
]


@njit(cache=True)
def skew(a: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrix S(a) with S(a) b = a × b, shape (3, 3)."""
    s = np.zeros((3, 3))
    s[0, 1] = -a[2]
    s[0, 2] = a[1]
    s[1, 0] = a[2]
    s[1, 2] = -a[0]
    s[2, 0] = -a[1]
    s[2, 1] = a[0]
    return s


@njit(cache=True)
def rx(angle: float) -> np.ndarray:
    """Rotation about x by ``angle`` [rad], shape (3, 3)."""
    c, s = math.cos(angle), math.sin(angle)
    out = np.zeros((3, 3))
    out[0, 0] = 1.0
    out[1, 1] = c
    out[1, 2] = -s
    out[2, 1] = s
    out[2, 2] = c
    return out


@njit(cache=True)
def rz(angle: float) -> np.ndarray:
    """Rotation about z by ``angle`` [rad], shape (3, 3)."""
    c, s = math.cos(angle), math.sin(angle)
    out = np.zeros((3, 3))
    out[0, 0] = c
    out[0, 1] = -s
    out[1, 0] = s
    out[1, 1] = c
    out[2, 2] = 1.0
    return out


@njit(cache=True)
def rzyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """R_B^I = Rz(ψ) Ry(θ) Rx(φ): body-to-NED rotation of ZYX Euler angles, (3, 3)."""
    r = np.empty((3, 3))
    rzyx_into(phi, theta, psi, r)
    return r


@njit(cache=True)
def rzyx_into(phi: float, theta: float, psi: float, r: np.ndarray) -> None:
    """:func:`rzyx` written into r (3, 3) (no allocation)."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    r[0, 0] = cpsi * cth
    r[0, 1] = -spsi * cphi + cpsi * sth * sphi
    r[0, 2] = spsi * sphi + cpsi * cphi * sth
    r[1, 0] = spsi * cth
    r[1, 1] = cpsi * cphi + sphi * sth * spsi
    r[1, 2] = -cpsi * sphi + sth * spsi * cphi
    r[2, 0] = -sth
    r[2, 1] = cth * sphi
    r[2, 2] = cth * cphi


@njit(cache=True)
def tzyx(phi: float, theta: float) -> np.ndarray:
    """T(η2) with η̇2 = T ν2 (ZYX Euler rates from body rates), (3, 3).

    Singular at θ = ±90°.
    """
    t = np.zeros((3, 3))
    tzyx_into(phi, theta, t)
    return t


@njit(cache=True)
def tzyx_into(phi: float, theta: float, t: np.ndarray) -> None:
    """:func:`tzyx` written into t (3, 3), whose zero entries must be zero already."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, tth = math.cos(theta), math.tan(theta)
    t[0, 0] = 1.0
    t[0, 1] = sphi * tth
    t[0, 2] = cphi * tth
    t[1, 1] = cphi
    t[1, 2] = -sphi
    t[2, 1] = sphi / cth
    t[2, 2] = cphi / cth


@njit(cache=True)
def tzyx_inverse(phi: float, theta: float) -> np.ndarray:
    """J_v = T(η2)^{-1} with ν2 = J_v η̇2, (3, 3); regular everywhere."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    t = np.zeros((3, 3))
    t[0, 0] = 1.0
    t[0, 2] = -sth
    t[1, 1] = cphi
    t[1, 2] = cth * sphi
    t[2, 1] = -sphi
    t[2, 2] = cth * cphi
    return t


@njit(cache=True)
def euler_from_rotation(r: np.ndarray) -> np.ndarray:
    """ZYX Euler angles (φ, θ, ψ) [rad] of a rotation matrix, shape (3,)."""
    out = np.empty(3)
    out[0] = math.atan2(r[2, 1], r[2, 2])
    out[1] = -math.asin(min(1.0, max(-1.0, r[2, 0])))
    out[2] = math.atan2(r[1, 0], r[0, 0])
    return out


@njit(cache=True)
def quaternion_from_rotation(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w ≥ 0, of a rotation matrix (Shepperd's method)."""
    q = np.empty(4)
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q[0] = 0.25 * s
        q[1] = (r[2, 1] - r[1, 2]) / s
        q[2] = (r[0, 2] - r[2, 0]) / s
        q[3] = (r[1, 0] - r[0, 1]) / s
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q[0] = (r[2, 1] - r[1, 2]) / s
        q[1] = 0.25 * s
        q[2] = (r[0, 1] + r[1, 0]) / s
        q[3] = (r[0, 2] + r[2, 0]) / s
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q[0] = (r[0, 2] - r[2, 0]) / s
        q[1] = (r[0, 1] + r[1, 0]) / s
        q[2] = 0.25 * s
        q[3] = (r[1, 2] + r[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q[0] = (r[1, 0] - r[0, 1]) / s
        q[1] = (r[0, 2] + r[2, 0]) / s
        q[2] = (r[1, 2] + r[2, 1]) / s
        q[3] = 0.25 * s
    if q[0] < 0.0:
        q = -q
    return q / math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)


@njit(cache=True)
def rotation_from_quaternion(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a quaternion (w, x, y, z) (normalized first), shape (3, 3)."""
    n = math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    w, x, y, z = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    r = np.empty((3, 3))
    r[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    r[0, 1] = 2.0 * (x * y - w * z)
    r[0, 2] = 2.0 * (x * z + w * y)
    r[1, 0] = 2.0 * (x * y + w * z)
    r[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    r[1, 2] = 2.0 * (y * z - w * x)
    r[2, 0] = 2.0 * (x * z - w * y)
    r[2, 1] = 2.0 * (y * z + w * x)
    r[2, 2] = 1.0 - 2.0 * (x * x + y * y)
    return r


@njit(cache=True)
def quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a ⊗ b of quaternions (w, x, y, z)."""
    out = np.empty(4)
    out[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3]
    out[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2]
    out[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1]
    out[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]
    return out


@njit(cache=True)
def rotation_log(r: np.ndarray) -> np.ndarray:
    """Rotation vector θ·n (the matrix logarithm's vee) of a rotation, shape (3,), ||·|| ≤ π."""
    q = quaternion_from_rotation(r)
    s = math.sqrt(q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    out = np.zeros(3)
    if s < 1e-12:
        out[0] = 2.0 * q[1]
        out[1] = 2.0 * q[2]
        out[2] = 2.0 * q[3]
        return out
    angle = 2.0 * math.atan2(s, q[0])
    out[0] = angle * q[1] / s
    out[1] = angle * q[2] / s
    out[2] = angle * q[3] / s
    return out


@njit(cache=True)
def attitude_error(r: np.ndarray, r_d: np.ndarray) -> np.ndarray:
    """Attitude error 2·vec(q_e) of R against R_d, expressed in the frame of R_d's parent.

    q_e is the quaternion of R R_dᵀ (the rotation that takes R_d to R, in the
    parent frame), taken with w ≥ 0. For small errors this equals the rotation
    vector log(R R_dᵀ); the factor 2 makes a gain mean the same on attitude as
    on position (docs/model.md §1). Shape (3,).
    """
    q = quaternion_from_rotation(r @ r_d.T)
    out = np.empty(3)
    out[0] = 2.0 * q[1]
    out[1] = 2.0 * q[2]
    out[2] = 2.0 * q[3]
    return out
