r"""End-effector reference trajectories of SPEC §6: a speed profile along a path.

A reference is the composition of three independent pieces,

* a :class:`SpeedProfile`: the arc length travelled, s(t) [m], with ṡ [m/s]
  and s̈ [m/s²], on ``0 ≤ t ≤ T``;
* a :class:`Path`: the point p(s) in NED [m], parameterized by arc length, with
  its unit tangent p'(s) = dp/ds and its curvature vector p''(s) = d²p/ds²
  [1/m];
* a held orientation R_Ed (body-to-NED rotation matrix, (3, 3)),

joined by :class:`Trajectory` through the chain rule

.. math::

    p_{Ed}(t) = p(s(t)), \qquad
    \dot p_{Ed} = p'(s)\,\dot s, \qquad
    \ddot p_{Ed} = p''(s)\,\dot s^2 + p'(s)\,\ddot s,

with ω_Ed = ω̇_Ed = 0. The velocity ``ẋ_Ed = [ṗ (3); ω (3)]`` is the one of
(1) (SPEC §1: angular velocity in NED, not Euler rates).

Outside ``[0, T]`` the time is clamped: before the start the reference rests
at the start point, after the end at the end point (zero velocity and
acceleration).

:func:`paper_line` and :func:`paper_circle` build the two references of §5.1 as
read in SPEC §6.

Every scalar evaluation works on Python floats and allocates only its output
arrays (a few µs per call); ``evaluate_many`` vectorizes over an array of times.
"""

from __future__ import annotations

import bisect
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from ..exceptions import DimensionError, ParameterError

__all__ = [
    "CirclePath",
    "HalfSineProfile",
    "HelixPath",
    "LinePath",
    "Path",
    "PathComponents",
    "PathPoint",
    "PolylinePath",
    "ProfileSamples",
    "ProfileState",
    "SpeedProfile",
    "Trajectory",
    "TrajectoryPoint",
    "TrajectorySamples",
    "paper_circle",
    "paper_line",
]

#: Tolerance on unit norms and orthogonality of direction vectors and rotations.
_UNIT_TOL = 1e-9

#: p, p', p'' at one arc length as nine Python floats (x, y, z of each).
PathComponents = tuple[float, float, float, float, float, float, float, float, float]

_Vec3f = tuple[float, float, float]


# --------------------------------------------------------------------------- validation
def _number(
    value: Any,
    name: str,
    *,
    low: float = -math.inf,
    low_open: bool = False,
) -> float:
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


def _vec3(value: object, name: str) -> np.ndarray:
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


def _unit3(value: Any, name: str) -> np.ndarray:
    """A vector of shape (3,) that must already have unit norm."""
    a = _vec3(value, name)
    norm = float(np.linalg.norm(a))
    if abs(norm - 1.0) > _UNIT_TOL:
        raise ParameterError(
            name, f"must be a unit vector (|·| = 1 ± {_UNIT_TOL:g}), got |·| = {norm:.12g}"
        )
    return a


def _normalized3(value: Any, name: str) -> np.ndarray:
    """A non-zero vector of shape (3,), normalized."""
    a = _vec3(value, name)
    norm = float(np.linalg.norm(a))
    if norm <= 1e-12:
        raise ParameterError(name, f"must be a non-zero direction, got {a.tolist()}")
    out = a / norm
    out.setflags(write=False)
    return out


def _orthogonal(t: np.ndarray, n: np.ndarray, name: str) -> None:
    dot = float(t @ n)
    if abs(dot) > _UNIT_TOL:
        raise ParameterError(
            name, f"must be orthogonal to the tangent (|t·n| ≤ {_UNIT_TOL:g}), got t·n = {dot:.3g}"
        )


def _rotation(value: Any, name: str) -> np.ndarray:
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


def _times(times: npt.ArrayLike, name: str = "times") -> np.ndarray:
    t = np.asarray(times, dtype=float)
    if np.any(np.isnan(t)):
        raise ParameterError(name, "must not contain NaN")
    return t


def _tuple3(a: np.ndarray) -> _Vec3f:
    return (float(a[0]), float(a[1]), float(a[2]))


def _readonly(*arrays: np.ndarray) -> None:
    for a in arrays:
        a.setflags(write=False)


# --------------------------------------------------------------------------- speed profiles
class ProfileState(NamedTuple):
    """Arc length and its rates at one time (Python floats)."""

    s: float
    """Arc length travelled [m]."""
    s_dot: float
    """Path speed ṡ [m/s]."""
    s_ddot: float
    """Path acceleration s̈ [m/s²]."""


class ProfileSamples(NamedTuple):
    """Arc length and its rates at an array of times, each of the times' shape."""

    s: np.ndarray
    """Arc length travelled [m]."""
    s_dot: np.ndarray
    """Path speed ṡ [m/s]."""
    s_ddot: np.ndarray
    """Path acceleration s̈ [m/s²]."""


class SpeedProfile(ABC):
    """A rest-to-rest arc-length profile s(t) on ``[0, T]``.

    Contract: s(0) = 0 and s(T) = :attr:`length`, ṡ(0) = ṡ(T) = 0, s̈(0) = s̈(T)
    = 0, s non-decreasing; outside ``[0, T]`` the profile is clamped to rest at
    s = 0 (before) or s = length (after).
    """

    @property
    @abstractmethod
    def duration(self) -> float:
        """Total time T [s]."""

    @property
    @abstractmethod
    def length(self) -> float:
        """Total arc length L = s(T) [m]."""

    @abstractmethod
    def evaluate(self, t: float) -> ProfileState:
        """The arc length s and its rates ṡ, s̈ at time t [s] (clamped to ``[0, T]``)."""

    @abstractmethod
    def evaluate_many(self, times: npt.ArrayLike) -> ProfileSamples:
        """The arc length s and its rates ṡ, s̈ at an array of times [s], of the times' shape."""


@dataclass(frozen=True)
class HalfSineProfile(SpeedProfile):
    r"""Accelerate, cruise, decelerate, with half-sine acceleration phases (§5.1).

    With ``T_a, T_c, T_d`` the accel, cruise and decel times and v_c the cruise
    speed,

    .. math::

        \ddot s = a_{max} \sin(\pi t / T_a), \quad a_{max} = \frac{\pi v_c}{2 T_a},
        \qquad 0 \le t \le T_a,

    so ṡ = (v_c/2)(1 − cos(π t/T_a)) rises from 0 to v_c with zero acceleration at
    both ends of the phase; then ṡ = v_c for T_c; then the mirror image
    s̈ = −(π v_c / 2 T_d) sin(π τ / T_d), τ = t − T_a − T_c, brings the speed back
    to 0 in T_d. Speed and acceleration are continuous (the jerk is not: it
    jumps at the phase boundaries). The distance is

    .. math::

        L = v_c \left(\tfrac{T_a}{2} + T_c + \tfrac{T_d}{2}\right),

    and the mean speed is L / T. Use :meth:`from_length` to give L instead of v_c.

    Parameters
    ----------
    accel_time
        T_a [s], > 0.
    cruise_time
        T_c [s], ≥ 0 (0: no cruise phase).
    decel_time
        T_d [s], > 0.
    cruise_speed
        v_c [m/s], > 0; the peak speed.

    Raises
    ------
    ParameterError
        If a time or the speed is out of range or not finite.
    """

    accel_time: float
    cruise_time: float
    decel_time: float
    cruise_speed: float
    _w_a: float = field(init=False, repr=False, compare=False)
    _w_d: float = field(init=False, repr=False, compare=False)
    _half_v: float = field(init=False, repr=False, compare=False)
    _t_cruise_end: float = field(init=False, repr=False, compare=False)
    _t_end: float = field(init=False, repr=False, compare=False)
    _s_accel: float = field(init=False, repr=False, compare=False)
    _s_cruise_end: float = field(init=False, repr=False, compare=False)
    _length: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        t_a = _number(self.accel_time, "accel_time", low=0.0, low_open=True)
        t_c = _number(self.cruise_time, "cruise_time", low=0.0)
        t_d = _number(self.decel_time, "decel_time", low=0.0, low_open=True)
        v_c = _number(self.cruise_speed, "cruise_speed", low=0.0, low_open=True)
        put = object.__setattr__
        put(self, "accel_time", t_a)
        put(self, "cruise_time", t_c)
        put(self, "decel_time", t_d)
        put(self, "cruise_speed", v_c)
        put(self, "_w_a", math.pi / t_a)
        put(self, "_w_d", math.pi / t_d)
        put(self, "_half_v", 0.5 * v_c)
        put(self, "_t_cruise_end", t_a + t_c)
        put(self, "_t_end", t_a + t_c + t_d)
        put(self, "_s_accel", 0.5 * v_c * t_a)
        put(self, "_s_cruise_end", 0.5 * v_c * t_a + v_c * t_c)
        put(self, "_length", v_c * (0.5 * t_a + t_c + 0.5 * t_d))

    @classmethod
    def from_length(
        cls, length: float, accel_time: float, cruise_time: float, decel_time: float
    ) -> HalfSineProfile:
        """The profile covering ``length`` [m] in the given phase times [s].

        Solves ``v_c = L / (T_a/2 + T_c + T_d/2)``; e.g. 7.0 m in 10/10/10 s gives
        v_c = 0.35 m/s.

        Raises
        ------
        ParameterError
            If ``length`` is not > 0, or a time is out of range.
        """
        l = _number(length, "length", low=0.0, low_open=True)
        t_a = _number(accel_time, "accel_time", low=0.0, low_open=True)
        t_c = _number(cruise_time, "cruise_time", low=0.0)
        t_d = _number(decel_time, "decel_time", low=0.0, low_open=True)
        return cls(t_a, t_c, t_d, l / (0.5 * t_a + t_c + 0.5 * t_d))

    @property
    def duration(self) -> float:
        """T = T_a + T_c + T_d [s]."""
        return self._t_end

    @property
    def length(self) -> float:
        """L = v_c (T_a/2 + T_c + T_d/2) [m]."""
        return self._length

    @property
    def peak_acceleration(self) -> float:
        """Largest s̈ of the accel phase, π v_c / (2 T_a) [m/s²]."""
        return self._half_v * self._w_a

    @property
    def peak_deceleration(self) -> float:
        """Largest −s̈ of the decel phase, π v_c / (2 T_d) [m/s²]."""
        return self._half_v * self._w_d

    def evaluate(self, t: float) -> ProfileState:
        """Arc length s [m], ṡ [m/s], s̈ [m/s²] at time t [s], clamped to ``[0, T]``.

        Raises
        ------
        ParameterError
            If t is NaN.
        """
        if t <= 0.0:
            return ProfileState(0.0, 0.0, 0.0)
        hv = self._half_v
        if t < self.accel_time:
            w = self._w_a
            x = w * t
            return ProfileState(
                hv * (t - math.sin(x) / w), hv * (1.0 - math.cos(x)), hv * w * math.sin(x)
            )
        if t < self._t_cruise_end:
            return ProfileState(
                self._s_accel + self.cruise_speed * (t - self.accel_time), self.cruise_speed, 0.0
            )
        if t < self._t_end:
            w = self._w_d
            tau = t - self._t_cruise_end
            x = w * tau
            return ProfileState(
                self._s_cruise_end + hv * (tau + math.sin(x) / w),
                hv * (1.0 + math.cos(x)),
                -hv * w * math.sin(x),
            )
        if t >= self._t_end:
            return ProfileState(self._length, 0.0, 0.0)
        raise ParameterError("t", f"must be a number, got {t!r}")

    def evaluate_many(self, times: npt.ArrayLike) -> ProfileSamples:
        """Arc length s, ṡ, s̈ at an array of times [s]; outputs have the times' shape.

        Raises
        ------
        ParameterError
            If a time is NaN.
        """
        t = _times(times)
        s = np.zeros(t.shape)
        v = np.zeros(t.shape)
        a = np.zeros(t.shape)
        hv = self._half_v

        m = (t > 0.0) & (t < self.accel_time)
        w = self._w_a
        x = w * t[m]
        s[m] = hv * (t[m] - np.sin(x) / w)
        v[m] = hv * (1.0 - np.cos(x))
        a[m] = hv * w * np.sin(x)

        m = (t >= self.accel_time) & (t < self._t_cruise_end)
        s[m] = self._s_accel + self.cruise_speed * (t[m] - self.accel_time)
        v[m] = self.cruise_speed

        m = (t >= self._t_cruise_end) & (t < self._t_end)
        w = self._w_d
        tau = t[m] - self._t_cruise_end
        x = w * tau
        s[m] = self._s_cruise_end + hv * (tau + np.sin(x) / w)
        v[m] = hv * (1.0 + np.cos(x))
        a[m] = -hv * w * np.sin(x)

        s[t >= self._t_end] = self._length
        return ProfileSamples(s, v, a)


# --------------------------------------------------------------------------- paths
class PathPoint(NamedTuple):
    """A path's point and derivatives: shape (3,) at one s, (…, 3) at an array of s."""

    point: np.ndarray
    """p(s) in NED [m]."""
    tangent: np.ndarray
    """Unit tangent p'(s) = dp/ds [–]."""
    curvature: np.ndarray
    """Curvature vector p''(s) = d²p/ds² [1/m] (norm κ, pointing to the centre)."""


class Path(ABC):
    """A curve in NED parameterized by arc length s [m], ``|dp/ds| = 1``.

    Subclasses implement :meth:`components` (one s, nine Python floats, the
    allocation-free path that :class:`Trajectory` uses) and :meth:`evaluate_many`
    (an array of s). Paths are defined for every real s; an unbounded path has
    :attr:`length` = ``inf``.
    """

    @property
    def length(self) -> float:
        """Length of the path [m] (``inf`` if it does not end)."""
        return math.inf

    @abstractmethod
    def components(self, s: float) -> PathComponents:
        """p(s), p'(s), p''(s) at arc length s [m], as nine floats (x, y, z of each)."""

    @abstractmethod
    def evaluate_many(self, s: npt.ArrayLike) -> PathPoint:
        """p, p', p'' at an array of arc lengths [m]; each output has shape ``s.(*shape, 3)``."""

    def evaluate(self, s: float) -> PathPoint:
        """p(s) [m], p'(s) [–] and p''(s) [1/m] at arc length s [m], each shape (3,)."""
        c = self.components(s)
        return PathPoint(np.array(c[0:3]), np.array(c[3:6]), np.array(c[6:9]))

    def point(self, s: float) -> np.ndarray:
        """p(s) in NED [m], shape (3,)."""
        return np.array(self.components(s)[0:3])

    def tangent(self, s: float) -> np.ndarray:
        """Unit tangent p'(s), shape (3,)."""
        return np.array(self.components(s)[3:6])

    def curvature(self, s: float) -> np.ndarray:
        """Curvature vector p''(s) [1/m], shape (3,)."""
        return np.array(self.components(s)[6:9])


def _line_components(p: _Vec3f, d: _Vec3f, u: float) -> PathComponents:
    return (p[0] + u * d[0], p[1] + u * d[1], p[2] + u * d[2], d[0], d[1], d[2], 0.0, 0.0, 0.0)


def _line_arrays(
    p: np.ndarray, d: np.ndarray, u: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    pos = p + u[:, None] * d
    return pos, np.broadcast_to(d, pos.shape).copy(), np.zeros(pos.shape)


class _Helix(NamedTuple):
    """Coefficients of p(s) = p0 + R sin φ t + R(1 − cos φ) n + c φ b, φ = s/k."""

    p0: _Vec3f
    t: _Vec3f
    n: _Vec3f
    b: _Vec3f
    radius: float  # R [m]
    rise: float  # c = pitch / 2π [m/rad]
    k: float  # √(R² + c²) [m/rad], ds/dφ


def _helix_components(h: _Helix, u: float) -> PathComponents:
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


def _helix_arrays(h: _Helix, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t, n, b = np.array(h.t), np.array(h.n), np.array(h.b)
    r, c, k = h.radius, h.rise, h.k
    phi = (u / k)[:, None]
    sn, cs = np.sin(phi), np.cos(phi)
    pos = np.array(h.p0) + r * sn * t + r * (1.0 - cs) * n + c * phi * b
    tan = (r / k) * (cs * t + sn * n) + (c / k) * b
    cur = (r / (k * k)) * (cs * n - sn * t)
    return pos, tan, cur


def _flat(s: npt.ArrayLike) -> tuple[np.ndarray, tuple[int, ...]]:
    a = _times(s, "s")
    return a.reshape(-1), a.shape


def _shaped(out: tuple[np.ndarray, np.ndarray, np.ndarray], shape: tuple[int, ...]) -> PathPoint:
    return PathPoint(*(x.reshape((*shape, 3)) for x in out))


@dataclass(frozen=True, eq=False)
class LinePath(Path):
    """The straight line p(s) = p0 + s d.

    Parameters
    ----------
    start
        p0 in NED [m], shape (3,).
    direction
        Direction d, shape (3,), any non-zero length (normalized on construction;
        the attribute holds the unit vector).

    Raises
    ------
    ParameterError
        If ``direction`` is zero or a value is not finite.
    DimensionError
        If an argument does not have shape (3,).
    """

    start: np.ndarray
    direction: np.ndarray
    _p: _Vec3f = field(init=False, repr=False)
    _d: _Vec3f = field(init=False, repr=False)

    def __init__(self, start: npt.ArrayLike, direction: npt.ArrayLike) -> None:
        p0 = _vec3(start, "start")
        d = _normalized3(direction, "direction")
        object.__setattr__(self, "start", p0)
        object.__setattr__(self, "direction", d)
        object.__setattr__(self, "_p", _tuple3(p0))
        object.__setattr__(self, "_d", _tuple3(d))

    def components(self, s: float) -> PathComponents:  # noqa: D102
        return _line_components(self._p, self._d, s)

    def evaluate_many(self, s: npt.ArrayLike) -> PathPoint:  # noqa: D102
        u, shape = _flat(s)
        return _shaped(_line_arrays(self.start, self.direction, u), shape)


@dataclass(frozen=True, eq=False)
class CirclePath(Path):
    r"""The circle of SPEC §6 through ``start`` with initial tangent t.

    .. math::

        p(s) = p_0 + R \sin(s/R)\, t + R\,(1 - \cos(s/R))\, n,

    centre ``p0 + R n``; it keeps turning (:attr:`length` = inf, period 2πR).

    Parameters
    ----------
    start
        p0 in NED [m], shape (3,).
    tangent
        Initial unit tangent t, shape (3,).
    normal
        Unit normal n pointing from p0 to the centre, shape (3,), ⟂ t.
    radius
        R [m], > 0.

    Raises
    ------
    ParameterError
        If t or n is not a unit vector, they are not orthogonal, or R ≤ 0.
    DimensionError
        If a vector does not have shape (3,).
    """

    start: np.ndarray
    initial_tangent: np.ndarray
    normal: np.ndarray
    radius: float
    _h: _Helix = field(init=False, repr=False)

    def __init__(
        self, start: npt.ArrayLike, tangent: npt.ArrayLike, normal: npt.ArrayLike, radius: float
    ) -> None:
        p0 = _vec3(start, "start")
        t = _unit3(tangent, "tangent")
        n = _unit3(normal, "normal")
        _orthogonal(t, n, "normal")
        r = _number(radius, "radius", low=0.0, low_open=True)
        b = np.cross(t, n)
        put = object.__setattr__
        put(self, "start", p0)
        put(self, "initial_tangent", t)
        put(self, "normal", n)
        put(self, "radius", r)
        put(self, "_h", _Helix(_tuple3(p0), _tuple3(t), _tuple3(n), _tuple3(b), r, 0.0, r))

    @property
    def center(self) -> np.ndarray:
        """Centre p0 + R n in NED [m], shape (3,)."""
        return self.start + self.radius * self.normal

    @property
    def circumference(self) -> float:
        """2πR [m]."""
        return 2.0 * math.pi * self.radius

    def components(self, s: float) -> PathComponents:  # noqa: D102
        return _helix_components(self._h, s)

    def evaluate_many(self, s: npt.ArrayLike) -> PathPoint:  # noqa: D102
        u, shape = _flat(s)
        return _shaped(_helix_arrays(self._h, u), shape)


@dataclass(frozen=True, eq=False)
class HelixPath(Path):
    r"""A circular helix through ``start``: the circle of :class:`CirclePath` plus a climb.

    With b = t × n the helix axis, c = pitch / 2π and k = √(R² + c²),

    .. math::

        p(s) = p_0 + R \sin\varphi\, t + R\,(1 - \cos\varphi)\, n + c\,\varphi\, b,
        \qquad \varphi = s / k,

    so it advances ``pitch`` along b per turn, each turn being 2πk long. The
    initial unit tangent is (R t + c b)/k: t is the tangent of the projection on
    the plane ⟂ b. pitch = 0 is the circle.

    Parameters
    ----------
    start
        p0 in NED [m], shape (3,).
    tangent
        Unit vector t, shape (3,): the initial tangent of the projected circle.
    normal
        Unit normal n towards the axis, shape (3,), ⟂ t.
    radius
        R [m], > 0.
    pitch
        Advance along b = t × n per turn [m], any finite value (negative: along −b).

    Raises
    ------
    ParameterError
        If t or n is not a unit vector, they are not orthogonal, R ≤ 0 or the
        pitch is not finite.
    DimensionError
        If a vector does not have shape (3,).
    """

    start: np.ndarray
    initial_tangent: np.ndarray
    normal: np.ndarray
    radius: float
    pitch: float
    _h: _Helix = field(init=False, repr=False)

    def __init__(
        self,
        start: npt.ArrayLike,
        tangent: npt.ArrayLike,
        normal: npt.ArrayLike,
        radius: float,
        pitch: float,
    ) -> None:
        p0 = _vec3(start, "start")
        t = _unit3(tangent, "tangent")
        n = _unit3(normal, "normal")
        _orthogonal(t, n, "normal")
        r = _number(radius, "radius", low=0.0, low_open=True)
        h = _number(pitch, "pitch")
        b = np.cross(t, n)
        c = h / (2.0 * math.pi)
        put = object.__setattr__
        put(self, "start", p0)
        put(self, "initial_tangent", t)
        put(self, "normal", n)
        put(self, "radius", r)
        put(self, "pitch", h)
        put(
            self,
            "_h",
            _Helix(_tuple3(p0), _tuple3(t), _tuple3(n), _tuple3(b), r, c, math.hypot(r, c)),
        )

    @property
    def axis(self) -> np.ndarray:
        """Unit axis b = t × n, shape (3,)."""
        return np.array(self._h.b)

    @property
    def turn_length(self) -> float:
        """Arc length of one turn, 2π √(R² + (pitch/2π)²) [m]."""
        return 2.0 * math.pi * self._h.k

    def components(self, s: float) -> PathComponents:  # noqa: D102
        return _helix_components(self._h, s)

    def evaluate_many(self, s: npt.ArrayLike) -> PathPoint:  # noqa: D102
        u, shape = _flat(s)
        return _shaped(_helix_arrays(self._h, u), shape)


class _Line(NamedTuple):
    p0: _Vec3f
    d: _Vec3f


@dataclass(frozen=True, eq=False)
class PolylinePath(Path):
    r"""Straight segments through waypoints, corners sharp or blended by circular arcs.

    ``blend_radius = 0`` (default): the path is the polyline itself. At a corner
    the *speed* ṡ stays continuous but the *direction* p'(s) jumps, so the
    reference velocity changes direction instantly there; the implied impulsive
    acceleration is not represented (p'' = 0 on every segment). Right at a corner
    the outgoing segment is used.

    ``blend_radius = r > 0``: each interior corner turning by θ is replaced by
    a circular arc of radius r tangent to both segments, starting r tan(θ/2)
    before the corner and ending as far after it. The path is then C¹ (the
    velocity is continuous) and its curvature jumps between 0 and 1/r at the
    arc ends (the acceleration jumps by ṡ²/r there). The arcs shorten the
    path: :attr:`length` is the blended length, shorter than the polyline's.

    For s < 0 or s > length the path continues along its end tangents.

    Parameters
    ----------
    waypoints
        Points in NED [m], shape (m, 3), m ≥ 2; consecutive points distinct.
    blend_radius
        Corner radius r [m], ≥ 0.

    Raises
    ------
    ParameterError
        If there are fewer than two waypoints, consecutive ones coincide, the
        radius is negative, a blended corner reverses direction (θ = 180°), or
        the blends at the two ends of a segment need more than its length.
    DimensionError
        If ``waypoints`` does not have shape (m, 3).
    """

    waypoints: np.ndarray
    blend_radius: float = 0.0
    _starts: list[float] = field(init=False, repr=False)
    _pieces: list[_Line | _Helix] = field(init=False, repr=False)
    _length: float = field(init=False, repr=False)

    def __init__(self, waypoints: npt.ArrayLike, blend_radius: float = 0.0) -> None:
        try:
            w = np.array(waypoints, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ParameterError(
                "waypoints", f"expected an (m, 3) array, got {waypoints!r}"
            ) from exc
        if w.ndim != 2 or w.shape[1] != 3:
            raise DimensionError("waypoints", (-1, 3), w.shape)
        if w.shape[0] < 2:
            raise ParameterError("waypoints", f"need at least 2 points, got {w.shape[0]}")
        if not np.all(np.isfinite(w)):
            raise ParameterError("waypoints", "must be finite")
        r = _number(blend_radius, "blend_radius", low=0.0)
        w.setflags(write=False)
        object.__setattr__(self, "waypoints", w)
        object.__setattr__(self, "blend_radius", r)

        seg = np.diff(w, axis=0)  # (m−1, 3)
        seg_len = np.linalg.norm(seg, axis=1)
        for i, length in enumerate(seg_len):
            if length <= 1e-12:
                raise ParameterError("waypoints", f"waypoints {i} and {i + 1} coincide")
        dirs = seg / seg_len[:, None]
        n_seg = len(seg_len)

        # Corner blends: cut[j] is the distance from waypoint j at which its arc starts/ends.
        cut = np.zeros(n_seg + 1)
        arcs: dict[int, tuple[_Helix, float]] = {}  # corner j: (arc, turning angle θ)
        if r > 0.0:
            for j in range(1, n_seg):
                d_in, d_out = dirs[j - 1], dirs[j]
                cos_th = float(np.clip(d_in @ d_out, -1.0, 1.0))
                perp = d_out - cos_th * d_in
                sin_th = float(np.linalg.norm(perp))
                if sin_th <= 1e-12 and cos_th > 0.0:
                    continue  # collinear, no corner
                if sin_th <= 1e-9:
                    raise ParameterError(
                        "waypoints",
                        f"the path reverses at waypoint {j}; a corner blend cannot turn by 180°",
                    )
                theta = math.atan2(sin_th, cos_th)
                cut[j] = r * math.tan(0.5 * theta)
                start = w[j] - cut[j] * d_in
                n = perp / sin_th
                b = np.cross(d_in, n)
                arc = _Helix(_tuple3(start), _tuple3(d_in), _tuple3(n), _tuple3(b), r, 0.0, r)
                arcs[j] = (arc, theta)
            for i in range(n_seg):
                need = cut[i] + cut[i + 1]
                if need > seg_len[i] * (1.0 + 1e-12):
                    raise ParameterError(
                        "blend_radius",
                        f"{r:g} m is too large: the blends at waypoints {i} and {i + 1} need "
                        f"{need:.6g} m of segment {i}, which is {seg_len[i]:.6g} m long",
                    )

        starts: list[float] = []
        pieces: list[_Line | _Helix] = []
        s = 0.0
        for i in range(n_seg):
            if i in arcs:
                arc, theta = arcs[i]
                starts.append(s)
                pieces.append(arc)
                s += r * theta
            straight = seg_len[i] - cut[i] - cut[i + 1]
            if straight > 1e-12 or not pieces:
                starts.append(s)
                pieces.append(_Line(_tuple3(w[i] + cut[i] * dirs[i]), _tuple3(dirs[i])))
                s += max(straight, 0.0)
        object.__setattr__(self, "_starts", starts)
        object.__setattr__(self, "_pieces", pieces)
        object.__setattr__(self, "_length", s)

    @property
    def length(self) -> float:
        """Arc length from the first to the last waypoint, blends included [m]."""
        return self._length

    def _piece(self, i: int, u: float) -> PathComponents:
        piece = self._pieces[i]
        if isinstance(piece, _Line):
            return _line_components(piece.p0, piece.d, u)
        return _helix_components(piece, u)

    def components(self, s: float) -> PathComponents:  # noqa: D102
        if s < 0.0:
            c = self._piece(0, 0.0)
            return _line_components(c[0:3], c[3:6], s)
        if s > self._length:
            c = self._piece(len(self._pieces) - 1, self._length - self._starts[-1])
            return _line_components(c[0:3], c[3:6], s - self._length)
        i = bisect.bisect_right(self._starts, s) - 1
        return self._piece(i, s - self._starts[i])

    def evaluate_many(self, s: npt.ArrayLike) -> PathPoint:  # noqa: D102
        u, shape = _flat(s)
        pos = np.empty((u.size, 3))
        tan = np.empty((u.size, 3))
        cur = np.zeros((u.size, 3))
        sc = np.clip(u, 0.0, self._length)
        idx = np.searchsorted(np.asarray(self._starts), sc, side="right") - 1
        for i, piece in enumerate(self._pieces):
            m = idx == i
            if not np.any(m):
                continue
            local = sc[m] - self._starts[i]
            if isinstance(piece, _Line):
                out = _line_arrays(np.array(piece.p0), np.array(piece.d), local)
            else:
                out = _helix_arrays(piece, local)
            pos[m], tan[m], cur[m] = out
        # Beyond the ends: continue along the end tangent, no curvature.
        beyond = u != sc
        if np.any(beyond):
            pos[beyond] += (u[beyond] - sc[beyond])[:, None] * tan[beyond]
            cur[beyond] = 0.0
        return _shaped((pos, tan, cur), shape)


# --------------------------------------------------------------------------- trajectory
class TrajectoryPoint(NamedTuple):
    """The reference x_Ed at one time."""

    position: np.ndarray
    """p_Ed in NED [m], shape (3,)."""
    rotation: np.ndarray
    """R_Ed, end-effector-to-NED rotation, shape (3, 3) (read-only, shared)."""
    velocity: np.ndarray
    """ẋ_Ed = [ṗ_Ed (3) [m/s]; ω_Ed (3) [rad/s]] in NED, shape (6,)."""
    acceleration: np.ndarray
    """ẍ_Ed = [p̈_Ed (3) [m/s²]; ω̇_Ed (3) [rad/s²]] in NED, shape (6,)."""


@dataclass(frozen=True, eq=False)
class TrajectorySamples:
    """The reference at N times (or any array shape ``(…)`` of times).

    Attributes
    ----------
    time
        Times [s], shape (…).
    arc_length
        s(t) [m], shape (…).
    position
        p_Ed in NED [m], shape (…, 3).
    rotation
        R_Ed, shape (…, 3, 3) (a read-only broadcast view of the held rotation).
    velocity
        [ṗ_Ed; ω_Ed] [m/s, rad/s], shape (…, 6).
    acceleration
        [p̈_Ed; ω̇_Ed] [m/s², rad/s²], shape (…, 6).
    """

    time: np.ndarray
    arc_length: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


@dataclass(frozen=True, eq=False)
class Trajectory:
    """An end-effector reference: a speed profile along a path, orientation held.

    Parameters
    ----------
    path
        The geometric path, parameterized by arc length.
    profile
        The arc-length profile s(t); its length must not exceed the path's.
    orientation
        Held R_Ed (end-effector to NED), shape (3, 3), a proper rotation.

    Raises
    ------
    ParameterError
        If ``path`` or ``profile`` has the wrong type, the orientation is not a
        rotation, or the profile is longer than the path.
    DimensionError
        If ``orientation`` is not (3, 3).

    Examples
    --------
    >>> import numpy as np
    >>> ref = paper_line(np.zeros(3), np.eye(3))
    >>> x = ref.evaluate(15.0)
    >>> round(float(np.linalg.norm(x.velocity[:3])), 6)
    0.35
    """

    path: Path
    profile: SpeedProfile
    orientation: np.ndarray

    def __post_init__(self) -> None:
        if not isinstance(self.path, Path):
            raise ParameterError("path", f"expected a Path, got {type(self.path).__name__}")
        if not isinstance(self.profile, SpeedProfile):
            raise ParameterError(
                "profile", f"expected a SpeedProfile, got {type(self.profile).__name__}"
            )
        object.__setattr__(self, "orientation", _rotation(self.orientation, "orientation"))
        if self.profile.length > self.path.length * (1.0 + 1e-12):
            raise ParameterError(
                "profile",
                f"length {self.profile.length:.6g} m exceeds the path's {self.path.length:.6g} m",
            )

    @property
    def duration(self) -> float:
        """T [s]."""
        return self.profile.duration

    @property
    def length(self) -> float:
        """Arc length travelled [m]."""
        return self.profile.length

    @property
    def start_position(self) -> np.ndarray:
        """p_Ed(0) in NED [m], shape (3,)."""
        return self.path.point(0.0)

    @property
    def end_position(self) -> np.ndarray:
        """p_Ed(T) in NED [m], shape (3,)."""
        return self.path.point(self.profile.length)

    def evaluate(self, t: float) -> TrajectoryPoint:
        """Pose, velocity and acceleration of the reference at time t [s] (clamped to [0, T])."""
        s, sd, sdd = self.profile.evaluate(t)
        px, py, pz, tx, ty, tz, kx, ky, kz = self.path.components(s)
        sd2 = sd * sd
        return TrajectoryPoint(
            np.array((px, py, pz)),
            self.orientation,
            np.array((tx * sd, ty * sd, tz * sd, 0.0, 0.0, 0.0)),
            np.array(
                (kx * sd2 + tx * sdd, ky * sd2 + ty * sdd, kz * sd2 + tz * sdd, 0.0, 0.0, 0.0)
            ),
        )

    def pose(self, t: float) -> np.ndarray:
        """The reference pose as a 4×4 homogeneous matrix in NED (as ``forward_kinematics``)."""
        s = self.profile.evaluate(t).s
        out = np.eye(4)
        out[:3, :3] = self.orientation
        out[:3, 3] = self.path.components(s)[0:3]
        return out

    def evaluate_many(self, times: npt.ArrayLike) -> TrajectorySamples:
        """The reference at an array of times [s] (any shape ``(…)``), vectorized.

        Raises
        ------
        ParameterError
            If a time is NaN.
        """
        t = _times(times)
        prof = self.profile.evaluate_many(t)
        pp = self.path.evaluate_many(prof.s)
        sd = prof.s_dot[..., None]
        sdd = prof.s_ddot[..., None]
        vel = np.zeros((*t.shape, 6))
        acc = np.zeros((*t.shape, 6))
        vel[..., :3] = pp.tangent * sd
        acc[..., :3] = pp.curvature * (sd * sd) + pp.tangent * sdd
        rot = np.broadcast_to(self.orientation, (*t.shape, 3, 3))
        out = (t.copy(), prof.s, pp.point, vel, acc)
        _readonly(*out)
        return TrajectorySamples(out[0], out[1], out[2], rot, out[3], out[4])


# --------------------------------------------------------------------------- the paper's references
#: Line of §5.1 as read in SPEC §6: direction in NED (normalized), length [m], phases [s].
_LINE_DIRECTION = (1.0, 0.5, 0.5)
_LINE_LENGTH = 7.0
_LINE_PHASES = (10.0, 10.0, 10.0)
#: Circle of §5.1: diameter [m], phases [s]; one turn during the cruise.
_CIRCLE_DIAMETER = 2.24
_CIRCLE_PHASES = (10.0, 30.0, 10.0)


def paper_line(p0: npt.ArrayLike, R0: npt.ArrayLike) -> Trajectory:
    """The straight-line reference of §5.1 (SPEC §6).

    7.0 m along ``normalize(1, 0.5, 0.5)`` in NED from p0, half-sine profile
    10/10/10 s (T = 30 s, v_c = 0.35 m/s), orientation held at R0.

    Parameters
    ----------
    p0
        Initial end-effector position in NED [m], shape (3,).
    R0
        Initial (held) end-effector orientation, shape (3, 3).
    """
    return Trajectory(
        LinePath(p0, _LINE_DIRECTION),
        HalfSineProfile.from_length(_LINE_LENGTH, *_LINE_PHASES),
        np.asarray(R0, dtype=float),
    )


def paper_circle(p0: npt.ArrayLike, R0: npt.ArrayLike) -> Trajectory:
    """The circular reference of §5.1 (SPEC §6).

    Diameter 2.24 m (R = 1.12 m) starting at p0 with initial tangent +x_I and
    normal n = (y_I + z_I)/√2, half-sine profile 10/30/10 s (T = 50 s) with
    v_c = π·2.24/30 ≈ 0.2346 m/s: one turn during the cruise, 4/3 turns in all.

    Parameters
    ----------
    p0
        Initial end-effector position in NED [m], shape (3,).
    R0
        Initial (held) end-effector orientation, shape (3, 3).
    """
    t_a, t_c, t_d = _CIRCLE_PHASES
    h = math.sqrt(0.5)
    return Trajectory(
        CirclePath(p0, (1.0, 0.0, 0.0), (0.0, h, h), 0.5 * _CIRCLE_DIAMETER),
        HalfSineProfile(t_a, t_c, t_d, cruise_speed=math.pi * _CIRCLE_DIAMETER / t_c),
        np.asarray(R0, dtype=float),
    )
