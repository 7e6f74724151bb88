"""Hydrodynamic wrenches on the vehicle and on the links (docs/model.md §4).

All take the body's twist relative to the local current, ``V_r = [v_r; ω]`` in
the body frame, and return the wrench ``[f; m]`` [N, N·m] acting *on* the body
(right-hand side of (3)). The ``*_into`` variants write it into a given (6,)
array instead, for the allocation-free passes of :mod:`uvms_opt.model.dynamics`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["link_drag", "link_drag_into", "vehicle_damping", "vehicle_damping_into"]


@njit(cache=True)
def vehicle_damping_into(
    nu_r: np.ndarray, quadratic: np.ndarray, lift: np.ndarray, out: np.ndarray
) -> None:
    """:func:`vehicle_damping` written into ``out`` (6,), which must not alias ``nu_r``."""
    u = nu_r[0]
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += quadratic[i, j] * abs(nu_r[j]) * nu_r[j] + u * lift[i, j] * nu_r[j]
        out[i] = s


@njit(cache=True)
def vehicle_damping(nu_r: np.ndarray, quadratic: np.ndarray, lift: np.ndarray) -> np.ndarray:
    """Hull drag and lift: ``D'_NL (|ν_r| ∘ ν_r) + u_r D'_L ν_r``, shape (6,).

    ``quadratic`` and ``lift`` are the (6, 6) coefficient matrices of
    :mod:`uvms_opt.model.vehicle`; lift scales with the relative surge speed u_r
    (Prestero 2001), docs/model.md §2.
    """
    out = np.empty(6)
    vehicle_damping_into(nu_r, quadratic, lift, out)
    return out


@njit(cache=True)
def link_drag_into(
    twist_r: np.ndarray,
    length: float,
    diameter: float,
    c_d: float,
    c_x: float,
    rho: float,
    strips: int,
    out: np.ndarray,
) -> None:
    """:func:`link_drag` written into ``out`` (6,), which must not alias ``twist_r``."""
    v0, v1, v2 = twist_r[0], twist_r[1], twist_r[2]
    w1, w2 = twist_r[4], twist_r[5]
    fy_sum = fz_sum = my_sum = mz_sum = 0.0
    dx = length / strips
    k = -0.5 * rho * c_d * diameter * dx
    for i in range(strips):
        x = (i + 0.5) * dx
        vy = v1 + w2 * x
        vz = v2 - w1 * x
        s = k * math.sqrt(vy * vy + vz * vz)
        fy = s * vy
        fz = s * vz
        fy_sum += fy
        fz_sum += fz
        my_sum -= x * fz
        mz_sum += x * fy
    out[0] = -0.5 * rho * c_x * math.pi * (0.5 * diameter) ** 2 * abs(v0) * v0
    out[1] = fy_sum
    out[2] = fz_sum
    out[3] = 0.0
    out[4] = my_sum
    out[5] = mz_sum


@njit(cache=True)
def link_drag(
    twist_r: np.ndarray,
    length: float,
    diameter: float,
    c_d: float,
    c_x: float,
    rho: float,
    strips: int,
) -> np.ndarray:
    """Drag on a cylinder along +x from the frame origin, integrated over strips.

    Cross-flow: each strip of width Δx at x feels ``−½ ρ C_d d Δx |v⊥| v⊥`` with
    v⊥ the (y, z) components of the relative velocity at (x, 0, 0); axial:
    ``−½ ρ C_x π r² |u| u`` on the end area, acting on the axis. Shape (6,).
    """
    out = np.empty(6)
    link_drag_into(twist_r, length, diameter, c_d, c_x, rho, strips, out)
    return out
