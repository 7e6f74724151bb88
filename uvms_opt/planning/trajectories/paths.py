"""The library's smooth paths: the straight line, the circle and the circular helix."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from . import _kernels as _k
from . import _validate as _v
from .path import Path, PathComponents, PathPoint

__all__ = ["CirclePath", "HelixPath", "LinePath"]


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
    _p: _v.Vec3f = field(init=False, repr=False)
    _d: _v.Vec3f = field(init=False, repr=False)

    def __init__(self, start: npt.ArrayLike, direction: npt.ArrayLike) -> None:
        p0 = _v.vec3(start, "start")
        d = _v.normalized3(direction, "direction")
        object.__setattr__(self, "start", p0)
        object.__setattr__(self, "direction", d)
        object.__setattr__(self, "_p", _v.tuple3(p0))
        object.__setattr__(self, "_d", _v.tuple3(d))

    def components(self, s: float) -> PathComponents:  # noqa: D102
        return _k.line_components(self._p, self._d, s)

    def evaluate_many(self, s: npt.ArrayLike) -> PathPoint:  # noqa: D102
        u, shape = _k.flat(s)
        return _k.shaped(_k.line_arrays(self.start, self.direction, u), shape)


@dataclass(frozen=True, eq=False)
class CirclePath(Path):
    r"""The circle through ``start`` with initial tangent t (the paper's circle, docs/model.md §8).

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
    _h: _k.Helix = field(init=False, repr=False)

    def __init__(
        self, start: npt.ArrayLike, tangent: npt.ArrayLike, normal: npt.ArrayLike, radius: float
    ) -> None:
        p0 = _v.vec3(start, "start")
        t = _v.unit3(tangent, "tangent")
        n = _v.unit3(normal, "normal")
        _v.orthogonal(t, n, "normal")
        r = _v.number(radius, "radius", low=0.0, low_open=True)
        b = np.cross(t, n)
        put = object.__setattr__
        put(self, "start", p0)
        put(self, "initial_tangent", t)
        put(self, "normal", n)
        put(self, "radius", r)
        put(
            self, "_h", _k.Helix(_v.tuple3(p0), _v.tuple3(t), _v.tuple3(n), _v.tuple3(b), r, 0.0, r)
        )

    @property
    def center(self) -> np.ndarray:
        """Centre p0 + R n in NED [m], shape (3,)."""
        return self.start + self.radius * self.normal

    @property
    def circumference(self) -> float:
        """2πR [m]."""
        return 2.0 * math.pi * self.radius

    def components(self, s: float) -> PathComponents:  # noqa: D102
        return _k.helix_components(self._h, s)

    def evaluate_many(self, s: npt.ArrayLike) -> PathPoint:  # noqa: D102
        u, shape = _k.flat(s)
        return _k.shaped(_k.helix_arrays(self._h, u), shape)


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
    _h: _k.Helix = field(init=False, repr=False)

    def __init__(
        self,
        start: npt.ArrayLike,
        tangent: npt.ArrayLike,
        normal: npt.ArrayLike,
        radius: float,
        pitch: float,
    ) -> None:
        p0 = _v.vec3(start, "start")
        t = _v.unit3(tangent, "tangent")
        n = _v.unit3(normal, "normal")
        _v.orthogonal(t, n, "normal")
        r = _v.number(radius, "radius", low=0.0, low_open=True)
        h = _v.number(pitch, "pitch")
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
            _k.Helix(
                _v.tuple3(p0), _v.tuple3(t), _v.tuple3(n), _v.tuple3(b), r, c, math.hypot(r, c)
            ),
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
        return _k.helix_components(self._h, s)

    def evaluate_many(self, s: npt.ArrayLike) -> PathPoint:  # noqa: D102
        u, shape = _k.flat(s)
        return _k.shaped(_k.helix_arrays(self._h, u), shape)
