"""Allocation-free kernels of the straight line and the circular helix (arc of a circle).

Shared by :mod:`.paths` and :mod:`.polyline`: one arc length gives nine Python
floats, an array of arc lengths three (N, 3) arrays.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from . import _validate as _v
from .path import PathComponents, PathPoint


def line_components(p: _v.Vec3f, d: _v.Vec3f, u: float) -> PathComponents:
    """p0 + u d, d, 0 at u [m] along the unit direction d."""
    return (p[0] + u * d[0], p[1] + u * d[1], p[2] + u * d[2], d[0], d[1], d[2], 0.0, 0.0, 0.0)


def line_arrays(
    p: np.ndarray, d: np.ndarray, u: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """p0 + u d, d, 0 at arc lengths u (N,) [m], each (N, 3)."""
    pos = p + u[:, None] * d
    return pos, np.broadcast_to(d, pos.shape).copy(), np.zeros(pos.shape)


class Helix(NamedTuple):
    """Coefficients of p(s) = p0 + R sin φ t + R(1 − cos φ) n + c φ b, φ = s/k."""

    p0: _v.Vec3f
    t: _v.Vec3f
    n: _v.Vec3f
    b: _v.Vec3f
    radius: float  # R [m]
    rise: float  # c = pitch / 2π [m/rad]
    k: float  # √(R² + c²) [m/rad], ds/dφ


def helix_components(h: Helix, u: float) -> PathComponents:
    """p, p', p'' of the helix ``h`` at arc length u [m]."""
    phi = u / h.k
    sn, cs = math.sin(phi), math.cos(phi)
    r, c, k = h.radius, h.rise, h.k
    a1, a2, a3 = r * sn, r * (1.0 - cs), c * phi  # position coefficients on t, n, b
    b1, b2, b3 = r * cs / k, r * sn / k, c / k  # tangent coefficients
    g = r / (k * k)
    c1, c2 = -g * sn, g * cs  # curvature coefficients
    p0, t, n, b = h.p0, h.t, h.n, h.b
    return (
        p0[0] + a1 * t[0] + a2 * n[0] + a3 * b[0],
        p0[1] + a1 * t[1] + a2 * n[1] + a3 * b[1],
        p0[2] + a1 * t[2] + a2 * n[2] + a3 * b[2],
        b1 * t[0] + b2 * n[0] + b3 * b[0],
        b1 * t[1] + b2 * n[1] + b3 * b[1],
        b1 * t[2] + b2 * n[2] + b3 * b[2],
        c1 * t[0] + c2 * n[0],
        c1 * t[1] + c2 * n[1],
        c1 * t[2] + c2 * n[2],
    )


def helix_arrays(h: Helix, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """p, p', p'' of the helix ``h`` at arc lengths u (N,) [m], each (N, 3)."""
    t, n, b = np.array(h.t), np.array(h.n), np.array(h.b)
    r, c, k = h.radius, h.rise, h.k
    phi = (u / k)[:, None]
    sn, cs = np.sin(phi), np.cos(phi)
    pos = np.array(h.p0) + r * sn * t + r * (1.0 - cs) * n + c * phi * b
    tan = (r / k) * (cs * t + sn * n) + (c / k) * b
    cur = (r / (k * k)) * (cs * n - sn * t)
    return pos, tan, cur


def flat(s: npt.ArrayLike) -> tuple[np.ndarray, tuple[int, ...]]:
    """The arc lengths as a flat float array, and their shape."""
    a = _v.times(s, "s")
    return a.reshape(-1), a.shape


def shaped(out: tuple[np.ndarray, np.ndarray, np.ndarray], shape: tuple[int, ...]) -> PathPoint:
    """(N, 3) outputs reshaped to ``(*shape, 3)``."""
    return PathPoint(*(x.reshape((*shape, 3)) for x in out))
