"""Hydrodynamic wrenches on the vehicle and on the links (SPEC §2–3).

All take the body's twist relative to the local current, ``V_r = [v_r; ω]`` in
the body frame, and return the wrench ``[f; m]`` [N, N·m] acting *on* the body
(right-hand side of (3)).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["link_drag", "vehicle_damping"]


@njit(cache=True)
def vehicle_damping(nu_r: np.ndarray, quadratic: np.ndarray, lift: np.ndarray) -> np.ndarray:
    """Hull drag and lift: ``D'_NL (|ν_r| ∘ ν_r) + u_r D'_L ν_r``, shape (6,).

    ``quadratic`` and ``lift`` are the (6, 6) coefficient matrices of
    :mod:`uvms_opt.model.vehicle`; lift scales with the relative surge speed u_r
    (Prestero 2001), SPEC §2.
    """
    out = np.zeros(6)
    u = nu_r[0]
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += quadratic[i, j] * abs(nu_r[j]) * nu_r[j] + u * lift[i, j] * nu_r[j]
        out[i] = s
    return out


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
    v0, v1, v2 = twist_r[0], twist_r[1], twist_r[2]
    w1, w2 = twist_r[4], twist_r[5]
    out = np.zeros(6)
    dx = length / strips
    k = -0.5 * rho * c_d * diameter * dx
    for i in range(strips):
        x = (i + 0.5) * dx
        vy = v1 + w2 * x
        vz = v2 - w1 * x
        s = k * math.sqrt(vy * vy + vz * vz)
        fy = s * vy
        fz = s * vz
        out[1] += fy
        out[2] += fz
        out[4] -= x * fz
        out[5] += x * fy
    out[0] = -0.5 * rho * c_x * math.pi * (0.5 * diameter) ** 2 * abs(v0) * v0
    return out
