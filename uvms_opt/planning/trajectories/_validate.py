"""Argument checks shared by the path, profile and trajectory constructors."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from ...exceptions import DimensionError, ParameterError

#: Tolerance on unit norms and orthogonality of direction vectors and rotations.
UNIT_TOL = 1e-9

Vec3f = tuple[float, float, float]


def number(value: Any, name: str, *, low: float = -math.inf, low_open: bool = False) -> float:
    """A finite real number ≥ ``low`` (> ``low`` if ``low_open``)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ParameterError(name, f"expected a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ParameterError(name, f"must be finite, got {x}")
    if (x <= low) if low_open else (x < low):
        bracket = "(" if low_open else "["
        raise ParameterError(name, f"must lie in {bracket}{low:g}, inf), got {x:g}")
    return x


def vec3(value: object, name: str) -> np.ndarray:
    """A finite, read-only float vector of shape (3,)."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(name, f"expected 3 numbers, got {value!r}") from exc
    if a.shape != (3,):
        raise DimensionError(name, (3,), a.shape)
    if not np.all(np.isfinite(a)):
        raise ParameterError(name, f"must be finite, got {a.tolist()}")
    a.setflags(write=False)
    return a


def unit3(value: Any, name: str) -> np.ndarray:
    """A vector of shape (3,) that must already have unit norm."""
    a = vec3(value, name)
    norm = float(np.linalg.norm(a))
    if abs(norm - 1.0) > UNIT_TOL:
        raise ParameterError(
            name, f"must be a unit vector (|·| = 1 ± {UNIT_TOL:g}), got |·| = {norm:.12g}"
        )
    return a


def normalized3(value: Any, name: str) -> np.ndarray:
    """A non-zero vector of shape (3,), normalized."""
    a = vec3(value, name)
    norm = float(np.linalg.norm(a))
    if norm <= 1e-12:
        raise ParameterError(name, f"must be a non-zero direction, got {a.tolist()}")
    out = a / norm
    out.setflags(write=False)
    return out


def orthogonal(t: np.ndarray, n: np.ndarray, name: str) -> None:
    """Reject ``n`` unless it is orthogonal to the unit tangent ``t``."""
    dot = float(t @ n)
    if abs(dot) > UNIT_TOL:
        raise ParameterError(
            name, f"must be orthogonal to the tangent (|t·n| ≤ {UNIT_TOL:g}), got t·n = {dot:.3g}"
        )


def rotation(value: Any, name: str) -> np.ndarray:
    """A read-only rotation matrix (3, 3): RᵀR = I within tolerance and det R = +1."""
    try:
        r = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(name, f"expected a 3×3 rotation matrix, got {value!r}") from exc
    if r.shape != (3, 3):
        raise DimensionError(name, (3, 3), r.shape)
    if not np.all(np.isfinite(r)):
        raise ParameterError(name, "must be finite")
    err = float(np.max(np.abs(r.T @ r - np.eye(3))))
    if err > 1e-6:
        raise ParameterError(name, f"must be orthonormal (max |RᵀR − I| ≤ 1e-6), got {err:.3g}")
    det = float(np.linalg.det(r))
    if det <= 0.0:
        raise ParameterError(name, f"must be a proper rotation (det = +1), got det = {det:.6g}")
    r.setflags(write=False)
    return r


def times(values: npt.ArrayLike, name: str = "times") -> np.ndarray:
    """A float array without NaN (any shape)."""
    t = np.asarray(values, dtype=float)
    if np.any(np.isnan(t)):
        raise ParameterError(name, "must not contain NaN")
    return t


def tuple3(a: np.ndarray) -> Vec3f:
    """The three entries of ``a`` as Python floats."""
    return (float(a[0]), float(a[1]), float(a[2]))


def readonly(*arrays: np.ndarray) -> None:
    """Mark arrays read-only."""
    for a in arrays:
        a.setflags(write=False)
