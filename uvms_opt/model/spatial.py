"""6-D spatial algebra in Fossen's ordering ``[linear; angular]``.

A twist is ``V = [v; ω]`` and a wrench ``F = [f; m]``, both in one frame's
coordinates. For a child frame whose pose in its parent is (R, p) — R maps
child to parent coordinates, p is the child origin in the parent — the motion
transform parent→child is ``X = [[Rᵀ, −Rᵀ S(p)], [0, Rᵀ]]`` and wrenches go
child→parent by ``Xᵀ``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .rotations import skew

__all__ = ["motion_transform", "spatial_inertia_at", "transform_inertia"]


# ---------------------------------------------------------------- small kernels
# Loops instead of ``@`` keep numba away from BLAS calls on 3- and 6-vectors.
@njit(cache=True, inline="always")
def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A × b for 3-vectors."""
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit(cache=True, inline="always")
def mv3(r: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R v for R (3, 3), v (3,)."""
    out = np.empty(3)
    for i in range(3):
        out[i] = r[i, 0] * v[0] + r[i, 1] * v[1] + r[i, 2] * v[2]
    return out


@njit(cache=True, inline="always")
def mtv3(r: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rᵀ v for R (3, 3), v (3,)."""
    out = np.empty(3)
    for i in range(3):
        out[i] = r[0, i] * v[0] + r[1, i] * v[1] + r[2, i] * v[2]
    return out


@njit(cache=True, inline="always")
def mm3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A B for (3, 3) matrices."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]
    return out


@njit(cache=True, inline="always")
def mtv6(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Mᵀ v for M (6, 6), v (6,)."""
    out = np.zeros(6)
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += m[j, i] * v[j]
        out[i] = s
    return out


@njit(cache=True)
def congruence6(x: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Xᵀ M X for (6, 6) matrices."""
    mx = np.zeros((6, 6))
    for i in range(6):
        for j in range(6):
            s = 0.0
            for k in range(6):
                s += m[i, k] * x[k, j]
            mx[i, j] = s
    out = np.zeros((6, 6))
    for i in range(6):
        for j in range(6):
            s = 0.0
            for k in range(6):
                s += x[k, i] * mx[k, j]
            out[i, j] = s
    return out


@njit(cache=True, inline="always")
def mv6(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """M v for M (6, 6), v (6,)."""
    out = np.zeros(6)
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += m[i, j] * v[j]
        out[i] = s
    return out


@njit(cache=True, inline="always")
def cross_force(twist: np.ndarray, momentum: np.ndarray) -> np.ndarray:
    """V ×* h = [ω × p; v × p + ω × l] for twist V = [v; ω], momentum h = [p; l].

    Kirchhoff's velocity-product term; equals C(V) V of Fossen's ``m2c`` when
    h = M V. Shape (6,).
    """
    v, w = twist[:3], twist[3:]
    p, l = momentum[:3], momentum[3:]
    out = np.empty(6)
    out[:3] = cross3(w, p)
    out[3:] = cross3(v, p) + cross3(w, l)
    return out


@njit(cache=True)
def motion_transform(r: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Motion transform X (6, 6) from parent to child coordinates for the child pose (R, p)."""
    x = np.zeros((6, 6))
    rt = r.T
    x[:3, :3] = rt
    x[3:, 3:] = rt
    x[:3, 3:] = -mm3(rt, skew(p))
    return x


@njit(cache=True)
def transform_inertia(inertia: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Xᵀ I X: a child's spatial inertia (6, 6) expressed in the parent frame."""
    return x.T @ inertia @ x


def spatial_inertia_at(inertia_c: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Move a 6×6 inertia from a point r to the frame origin: H(r)ᵀ M_c H(r).

    ``H(r) = [[I, S(r)ᵀ], [0, I]]`` maps the origin's twist to the twist at r
    (Fossen's parallel-axis transform). ``r`` [m], shape (3,); returns (6, 6).
    """
    h = np.eye(6)
    h[:3, 3:] = skew(np.asarray(r, dtype=float)).T
    return h.T @ np.asarray(inertia_c, dtype=float) @ h
