"""Straight segments through waypoints, with sharp or arc-blended corners."""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from ...exceptions import DimensionError, ParameterError
from . import _kernels as _k
from . import _validate as _v
from .path import Path, PathComponents, PathPoint

__all__ = ["PolylinePath"]


class _Line(NamedTuple):
    p0: _v.Vec3f
    d: _v.Vec3f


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
    _pieces: list[_Line | _k.Helix] = field(init=False, repr=False)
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
        r = _v.number(blend_radius, "blend_radius", low=0.0)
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
        arcs: dict[int, tuple[_k.Helix, float]] = {}  # corner j: (arc, turning angle θ)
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
                arc = _k.Helix(
                    _v.tuple3(start), _v.tuple3(d_in), _v.tuple3(n), _v.tuple3(b), r, 0.0, r
                )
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
        pieces: list[_Line | _k.Helix] = []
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
                pieces.append(_Line(_v.tuple3(w[i] + cut[i] * dirs[i]), _v.tuple3(dirs[i])))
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
            return _k.line_components(piece.p0, piece.d, u)
        return _k.helix_components(piece, u)

    def components(self, s: float) -> PathComponents:  # noqa: D102
        if s < 0.0:
            c = self._piece(0, 0.0)
            return _k.line_components(c[0:3], c[3:6], s)
        if s > self._length:
            c = self._piece(len(self._pieces) - 1, self._length - self._starts[-1])
            return _k.line_components(c[0:3], c[3:6], s - self._length)
        i = bisect.bisect_right(self._starts, s) - 1
        return self._piece(i, s - self._starts[i])

    def evaluate_many(self, s: npt.ArrayLike) -> PathPoint:  # noqa: D102
        u, shape = _k.flat(s)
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
                out = _k.line_arrays(np.array(piece.p0), np.array(piece.d), local)
            else:
                out = _k.helix_arrays(piece, local)
            pos[m], tan[m], cur[m] = out
        # Beyond the ends: continue along the end tangent, no curvature.
        beyond = u != sc
        if np.any(beyond):
            pos[beyond] += (u[beyond] - sc[beyond])[:, None] * tan[beyond]
            cur[beyond] = 0.0
        return _k.shaped((pos, tan, cur), shape)
