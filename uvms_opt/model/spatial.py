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

__all__ = ["motion_transform", "spatial_inertia_at"]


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


# ---------------------------------------------------------------- in-place kernels
# The recursive passes of :mod:`uvms_opt.model.dynamics` run these on views of
# one scratch buffer per call: a numba array temporary costs an allocation, and
# the allocations used to dominate the passes. Each does the same floating-point
# operations, in the same order, as the allocating helper above it names.
@njit(cache=True, inline="always")
def row_dot6(m: np.ndarray, i: int, v: np.ndarray) -> float:
    """(M v)_i for M (6, 6), v (6,): one element of :func:`mv6`."""
    s = 0.0
    for j in range(6):
        s += m[i, j] * v[j]
    return s


@njit(cache=True, inline="always")
def motion_to_child(r: np.ndarray, p: np.ndarray, x: np.ndarray) -> None:
    """Move a motion vector x = [v; ω] (6,) to child coordinates in place: x ← X x.

    ``v ← Rᵀ (v + ω × p)``, ``ω ← Rᵀ ω`` for the child pose (R (3, 3), p (3,))
    in the parent, i.e. :func:`motion_transform` applied without building X.
    """
    w0, w1, w2 = x[3], x[4], x[5]
    t0 = x[0] + (w1 * p[2] - w2 * p[1])
    t1 = x[1] + (w2 * p[0] - w0 * p[2])
    t2 = x[2] + (w0 * p[1] - w1 * p[0])
    for i in range(3):
        x[i] = r[0, i] * t0 + r[1, i] * t1 + r[2, i] * t2
        x[3 + i] = r[0, i] * w0 + r[1, i] * w1 + r[2, i] * w2


@njit(cache=True, inline="always")
def inertial_wrench(
    inertia: np.ndarray, twist: np.ndarray, accel: np.ndarray, out: np.ndarray
) -> None:
    """Write I A + V ×* (I V), the wrench (6,) moving a body of inertia I (6, 6), to out.

    ``twist`` V and ``accel`` A (6,) in the body frame; :func:`mv6` and
    :func:`cross_force` without temporaries. ``out`` must not alias V or A.
    """
    p0 = row_dot6(inertia, 0, twist)  # momentum I V = [p; l]
    p1 = row_dot6(inertia, 1, twist)
    p2 = row_dot6(inertia, 2, twist)
    l0 = row_dot6(inertia, 3, twist)
    l1 = row_dot6(inertia, 4, twist)
    l2 = row_dot6(inertia, 5, twist)
    v0, v1, v2, w0, w1, w2 = twist[0], twist[1], twist[2], twist[3], twist[4], twist[5]
    out[0] = row_dot6(inertia, 0, accel) + (w1 * p2 - w2 * p1)
    out[1] = row_dot6(inertia, 1, accel) + (w2 * p0 - w0 * p2)
    out[2] = row_dot6(inertia, 2, accel) + (w0 * p1 - w1 * p0)
    out[3] = row_dot6(inertia, 3, accel) + ((v1 * p2 - v2 * p1) + (w1 * l2 - w2 * l1))
    out[4] = row_dot6(inertia, 4, accel) + ((v2 * p0 - v0 * p2) + (w2 * l0 - w0 * l2))
    out[5] = row_dot6(inertia, 5, accel) + ((v0 * p1 - v1 * p0) + (w0 * l1 - w1 * l0))


@njit(cache=True, inline="always")
def add_wrench_to_parent(
    r: np.ndarray, p: np.ndarray, child: np.ndarray, parent: np.ndarray
) -> None:
    """Add a child's wrench [f; m] (6,), moved to parent coordinates: parent += Xᵀ child.

    ``f_p = R f``, ``m_p = R m + p × f_p`` for the child pose (R (3, 3), p (3,))
    in the parent; ``parent`` must not alias ``child``.
    """
    f0 = r[0, 0] * child[0] + r[0, 1] * child[1] + r[0, 2] * child[2]
    f1 = r[1, 0] * child[0] + r[1, 1] * child[1] + r[1, 2] * child[2]
    f2 = r[2, 0] * child[0] + r[2, 1] * child[1] + r[2, 2] * child[2]
    m0 = r[0, 0] * child[3] + r[0, 1] * child[4] + r[0, 2] * child[5]
    m1 = r[1, 0] * child[3] + r[1, 1] * child[4] + r[1, 2] * child[5]
    m2 = r[2, 0] * child[3] + r[2, 1] * child[4] + r[2, 2] * child[5]
    parent[0] += f0
    parent[1] += f1
    parent[2] += f2
    parent[3] += m0 + (p[1] * f2 - p[2] * f1)
    parent[4] += m1 + (p[2] * f0 - p[0] * f2)
    parent[5] += m2 + (p[0] * f1 - p[1] * f0)


@njit(cache=True, inline="always")
def mtv6_into(m: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
    """Write Mᵀ v for M (6, 6), v (6,) to ``out`` (:func:`mtv6`); ``out`` must not alias v."""
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += m[j, i] * v[j]
        out[i] = s


@njit(cache=True, inline="always")
def add_congruence6(x: np.ndarray, m: np.ndarray, work: np.ndarray, out: np.ndarray) -> None:
    """Add Xᵀ M X to ``out`` (6, 6) for a motion transform X (:func:`motion_transform_into`).

    ``work`` (6, 6) is scratch. X's lower-left block is zero, and its terms are
    left out of the sums; the others are added in :func:`congruence6`'s order,
    so, X and M finite, the same numbers.
    """
    for i in range(6):
        for j in range(6):
            s = 0.0
            for k in range(3 if j < 3 else 6):  # x[k, j] = 0 for k >= 3 > j
                s += m[i, k] * x[k, j]
            work[i, j] = s
    for i in range(6):
        for j in range(6):
            s = 0.0
            for k in range(3 if i < 3 else 6):  # x[k, i] = 0 for k >= 3 > i
                s += x[k, i] * work[k, j]
            out[i, j] += s


@njit(cache=True, inline="always")
def motion_transform_into(r: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """Write the motion transform X (6, 6) of the child pose (R, p) into ``out``.

    Same entries as :func:`motion_transform`: ``[[Rᵀ, −Rᵀ S(p)], [0, Rᵀ]]``.
    """
    for i in range(3):
        for j in range(3):
            out[i, j] = r[j, i]
            out[3 + i, 3 + j] = r[j, i]
            out[3 + i, j] = 0.0
        # −(Rᵀ S(p))[i, :], S(p) = [[0, −p2, p1], [p2, 0, −p0], [−p1, p0, 0]]
        out[i, 3] = -(r[1, i] * p[2] + r[2, i] * -p[1])
        out[i, 4] = -(r[0, i] * -p[2] + r[2, i] * p[0])
        out[i, 5] = -(r[0, i] * p[1] + r[1, i] * -p[0])


@njit(cache=True)
def motion_transform(r: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Motion transform X (6, 6) from parent to child coordinates for the child pose (R, p)."""
    x = np.zeros((6, 6))
    rt = r.T
    x[:3, :3] = rt
    x[3:, 3:] = rt
    x[:3, 3:] = -mm3(rt, skew(p))
    return x


def spatial_inertia_at(inertia_c: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Move a 6×6 inertia from a point r to the frame origin: H(r)ᵀ M_c H(r).

    ``H(r) = [[I, S(r)ᵀ], [0, I]]`` maps the origin's twist to the twist at r
    (Fossen's parallel-axis transform). ``r`` [m], shape (3,); returns (6, 6).
    """
    h = np.eye(6)
    h[:3, 3:] = skew(np.asarray(r, dtype=float)).T
    return h.T @ np.asarray(inertia_c, dtype=float) @ h
