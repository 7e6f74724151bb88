r"""The path base class: a curve in NED parameterized by arc length, and its contract checks."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from ...exceptions import ParameterError
from . import _validate as _v

__all__ = ["PATH_TOLERANCES", "Path", "PathComponents", "PathPoint"]

#: p, p', p'' at one arc length as nine Python floats (x, y, z of each).
PathComponents = tuple[float, float, float, float, float, float, float, float, float]

#: What :meth:`Path.check` accepts: |p'| within ``unit`` of 1, |p'·p''| ≤ ``orthogonal``
#: (× max(1, |p''|)), one-sided differences of step ``step`` [m] within ``difference``
#: (× max(1, |p''|)) of p' and p'', ``evaluate_many`` within ``agreement`` [m, –, 1/m]
#: (× max(1, |value|)) of ``components``.
PATH_TOLERANCES = {
    "unit": 1e-6,
    "orthogonal": 1e-6,
    "step": 1e-6,
    "difference": 1e-4,
    "agreement": 1e-9,
}


class PathPoint(NamedTuple):
    """A path's point and derivatives: shape (3,) at one s, (…, 3) at an array of s."""

    point: np.ndarray
    """p(s) in NED [m]."""
    tangent: np.ndarray
    """Unit tangent p'(s) = dp/ds [–]."""
    curvature: np.ndarray
    """Curvature vector p''(s) = d²p/ds² [1/m] (norm κ, pointing to the centre)."""


class Path(ABC):
    r"""A curve p(s) in NED [m] parameterized by its arc length s [m]: subclass it for your own.

    Contract
    --------
    * **Arc length.** s is the distance travelled along the curve, so the
      tangent p'(s) = dp/ds has unit norm, and the curvature vector
      p''(s) = d²p/ds² [1/m] is orthogonal to it (its norm is the curvature
      κ = 1/ρ, it points to the centre of curvature). A curve known in another
      parameter u must be reparameterized (s(u) = ∫|dp/du| du) before it is a
      Path.
    * **Where.** s = 0 is the start. :class:`~.trajectory.Trajectory` evaluates
      only 0 ≤ s ≤ its profile's length ≤ :attr:`length`; values beyond are
      the subclass's choice (the library's paths continue along their end
      tangent, or keep turning).
    * **Units and frame.** Positions in NED [m] (z down), the tangent
      dimensionless, the curvature in 1/m.

    What to implement
    -----------------
    :meth:`components`
        p, p', p'' at one s as nine Python floats. The planner calls it a few
        times per planning period: plain ``math`` on floats, no arrays, keeps
        it at about a microsecond.
    :attr:`length` (optional)
        The path's length [m]; the default ``inf`` says the path does not end.
        A speed profile longer than it is rejected.
    :meth:`evaluate_many` (optional)
        The same at an array of s, vectorized; the default loops over
        :meth:`components` (the harness calls it once per run, on every
        control period's time).

    Checks
    ------
    :meth:`check` verifies the contract numerically at sample arc lengths,
    and :class:`~.trajectory.Trajectory` runs it on ``[0, profile.length]``
    when it is built, so a path that is not arc-length parameterized, whose
    p'' is not the derivative of p', or whose :meth:`evaluate_many` disagrees
    with :meth:`components`, is rejected with a :class:`ParameterError` naming
    the failure and the arc length (tolerances in :data:`PATH_TOLERANCES`).

    Examples
    --------
    A circle in the horizontal plane through the origin (centre (0, R, 0)):

    >>> import math
    >>> class FlatCircle(Path):
    ...     def __init__(self, radius: float) -> None:
    ...         self.radius = radius
    ...     def components(self, s: float) -> PathComponents:
    ...         r, phi = self.radius, s / self.radius
    ...         sn, cs = math.sin(phi), math.cos(phi)
    ...         return (r * sn, r * (1.0 - cs), 0.0, cs, sn, 0.0, -sn / r, cs / r, 0.0)
    >>> FlatCircle(0.5).check(3.0)
    >>> round(float(FlatCircle(0.5).point(math.pi / 2)[1]), 12)
    1.0
    """

    @property
    def length(self) -> float:
        """Length of the path [m] (``inf`` if it does not end)."""
        return math.inf

    @abstractmethod
    def components(self, s: float) -> PathComponents:
        """p(s) [m], p'(s) [–], p''(s) [1/m] at arc length s [m]: nine floats (x, y, z of each)."""

    def evaluate_many(self, s: npt.ArrayLike) -> PathPoint:
        """p, p', p'' at an array of arc lengths [m]; each output has shape ``(*s.shape, 3)``.

        The default evaluates :meth:`components` at each s; subclasses may vectorize.

        Raises
        ------
        ParameterError
            If an arc length is NaN.
        """
        u = _v.times(s, "s")
        out = np.array([self.components(float(x)) for x in u.reshape(-1)], dtype=float)
        out = out.reshape((*u.shape, 9))
        return PathPoint(out[..., 0:3], out[..., 3:6], out[..., 6:9])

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

    def check(self, s_max: float, samples: int = 33) -> None:
        """Verify the contract at ``samples`` arc lengths evenly spread on ``[0, s_max]`` [m].

        At each s: nine finite floats; |p'| = 1; p' equal to the one-sided
        difference quotient of p; p' ⟂ p''; p'' equal to that of p' (from either
        side, so a corner or a curvature jump passes; neither side looks
        below s = 0 or beyond :attr:`length`); :meth:`evaluate_many` equal to
        :meth:`components`. Tolerances in :data:`PATH_TOLERANCES`.

        Raises
        ------
        ParameterError
            ``path``: the first failure, with its arc length; ``s_max`` if it
            is negative or not finite, or exceeds :attr:`length`.
        """
        s_end = _v.number(s_max, "s_max", low=0.0)
        if s_end > self.length * (1.0 + 1e-12):
            raise ParameterError(
                "s_max", f"{s_end:.6g} m exceeds the path's length {self.length:.6g} m"
            )
        tol = PATH_TOLERANCES
        h = tol["step"]
        grid = np.linspace(0.0, s_end, max(int(samples), 2)) if s_end > 0.0 else np.zeros(1)
        name = type(self).__name__
        # one-sided difference quotients, forward and backward, inside [0, length] only
        inside = np.array([grid + h <= self.length, grid - h >= 0.0])
        inside[0, ~inside.any(axis=0)] = True
        # c[j, i]: the nine components at grid[i] + (0, +h, −h)[j] (at grid[i] if outside)
        c = np.array([[_components(self, s + dh if j == 0 or inside[j - 1, i] else s, name)
                       for i, s in enumerate(grid.tolist())]
                      for j, dh in enumerate((0.0, h, -h))])  # fmt: skip
        d, k = c[0, :, 3:6], c[0, :, 6:9]
        scale = np.maximum(1.0, np.linalg.norm(k, axis=1))
        norm = np.linalg.norm(d, axis=1)
        bad = np.abs(norm - 1.0) > tol["unit"]
        if bad.any():
            i = int(np.argmax(bad))
            _fail(name, grid[i], f"|p'| = {norm[i]:.9g}, not 1: s must be the arc length")
        for cols, what, unit in ((slice(0, 3), "p' is not dp/ds: the tangent is not the "
                                  "derivative of the point", ""),
                                 (slice(3, 6), "p'' is not dp'/ds: the curvature is not the "
                                  "derivative of the tangent", " 1/m")):  # fmt: skip
            base = c[0, :, cols]
            err = np.stack([
                np.max(np.abs((c[1, :, cols] - base) / h - c[0, :, cols.start + 3:cols.stop + 3]),
                       axis=1),
                np.max(np.abs((base - c[2, :, cols]) / h - c[0, :, cols.start + 3:cols.stop + 3]),
                       axis=1),
            ])  # fmt: skip
            best = np.where(inside, err, np.inf).min(axis=0)
            bad = best > tol["difference"] * scale
            if bad.any():
                i = int(np.argmax(bad))
                off = f"{best[i]:.3g}{unit}"
                _fail(name, grid[i], f"{what} (the difference quotient is off by {off})")
            if cols.start == 0:  # p' = dp/ds holds: p' ⟂ p'' is then |p'| constant
                dot = np.sum(d * k, axis=1)
                bad = np.abs(dot) > tol["orthogonal"] * scale
                if bad.any():
                    i = int(np.argmax(bad))
                    _fail(name, grid[i], f"p'·p'' = {dot[i]:.3g}, not 0: |p'| is not constant")
        rows = c[0]
        many = self.evaluate_many(grid)
        got = np.concatenate([np.asarray(x, dtype=float) for x in many], axis=-1)
        if got.shape != rows.shape:
            raise ParameterError(
                "path", f"{name}.evaluate_many gave shape {got.shape}, expected {rows.shape}"
            )
        gap = np.abs(got - rows) / np.maximum(1.0, np.abs(rows))
        if not np.all(gap <= tol["agreement"]):
            i = int(np.nanargmax(np.where(np.isfinite(gap), gap, np.inf)))
            _fail(name, float(grid[i // 9]), "evaluate_many differs from components")


def _components(path: Path, s: float, name: str) -> np.ndarray:
    try:
        c = np.array(path.components(s), dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(
            "path", f"{name}.components({s:g}) is not nine numbers: {exc}"
        ) from exc
    if c.shape != (9,) or not np.all(np.isfinite(c)):
        raise ParameterError(
            "path", f"{name}.components({s:g}) must be nine finite floats, got {c.tolist()}"
        )
    return c


def _fail(name: str, s: float, what: str) -> None:
    raise ParameterError("path", f"{name} at s = {s:.6g} m: {what}")
