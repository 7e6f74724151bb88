r"""The arm's and the payload's clearance from the hull: every plan's check, a trajopt constraint.

The hull is the cylinder of the vehicle's ``length`` and ``diameter`` from the
parameter file, centred on {B}'s origin along x_B. Its signed distance φ(p)
(negative inside) is that of a convex set, so it is convex along any line.

Bodies: link k is the segment between the origins of frames k and k + 1 (the
last one's to {E}), thickened by half its diameter; the payload is the
end-effector origin (a point: the parameter file gives the payload no size).
The clearance of a link is the least ``φ − radius`` over its segment; since φ
is convex along the segment, a golden-section search finds that least point
s* (to 1e-8 of the segment), and by the envelope theorem its derivative is
that of the point s* held: ``∂c/∂q = ∇φ(p*)ᵀ ∂p(s*)/∂q``. The clearance is
piecewise-smooth: smooth while the nearest part of the hull (its side, an end
or the edge between them) and, inside the hull, the nearest face do not
change; C¹ outside the hull. It depends on the joints q alone (the hull moves
with {B}): ∂c/∂ξ has zeros on the vehicle's six coordinates.

The links at the mount. The arm hangs from a mount 0.07 m below the hull's
side (``base_position`` in the parameter file); link 1 and the base of link 2
already sit 0.040 m and 0.049 m from the hull there, whatever the plan does:

- link 1 turns about the mount's axis in the mount's plane, so its clearance is
  the parameter file's, not the plan's: it is reported, never constrained
  (:attr:`HullGeometry.constrained`);
- link 2's base (joint 2) moves only with q1, on that plane: its least
  clearance over joint 1's range is :attr:`HullGeometry.attached_floor` f.
  A margin μ above f is reached along link 2: the point a fraction s from
  joint 2 must clear ``f + (μ − f) s`` (the full margin at the elbow, which
  the plan moves; a joint error moves a point in proportion to its distance
  from the joint). At or below f (the default) the whole link must clear μ.

Each constrained body's row is its *excess* over what it must clear,
``e = min_s [φ(p(s)) − radius − required(s)] ≥ 0``: ``c − μ`` for every body
but link 2 under a margin above f. The required clearance is linear in s, so
the function minimised along the segment stays convex.

:func:`clearance_rows` gives the constraint rows of the trajectory
optimization at its collocation points; :func:`hull_clearance` the check of a
sampled plan (:class:`HullClearance`: the least clearance of each body, when
and where).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ...exceptions import ParameterError
from ...model.rotations import rzyx
from ...model.uvms import UVMSModel

__all__ = [
    "DEFAULT_CLEARANCE_MARGIN",
    "HullClearance",
    "HullGeometry",
    "check_margin",
    "clearance_rows",
    "hull_clearance",
]

DEFAULT_CLEARANCE_MARGIN = 0.03
"""The default margin [m] (``[planner.trajopt] clearance_margin``; docs/trajopt.md,
"Clearance from the hull", for the measurement behind it): below the 0.040 m at
which the parameter file's mount holds link 1, so that the default constrains
every moving link whole, and several times the closed loop's departure from the
planned clearance on the shipped line."""

MAX_CLEARANCE_MARGIN = 0.5
"""The largest margin accepted [m] (beyond it no configuration of the arm is clear)."""

_GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0
_ITERATIONS = 40  # 0.618^40 ≈ 4e-9 of the segment
_FLOOR_SAMPLES = 361


def check_margin(margin: float, field: str = "planner.trajopt.clearance_margin") -> float:
    """``margin`` as a float if it is a finite number in [0, 0.5] [m], else ParameterError."""
    if isinstance(margin, bool) or not isinstance(margin, (int, float, np.floating, np.integer)):
        raise ParameterError(field, f"expected a number in [0, {MAX_CLEARANCE_MARGIN:g}] [m], "
                                    f"got {margin!r}")  # fmt: skip
    value = float(margin)
    if not np.isfinite(value) or not 0.0 <= value <= MAX_CLEARANCE_MARGIN:
        raise ParameterError(field, f"must be in [0, {MAX_CLEARANCE_MARGIN:g}] [m], got {margin!r}")
    return value


def _signed_distance(p: np.ndarray, half_length: float, radius: float) -> np.ndarray:
    """Signed distance (…,) of points p (…, 3) in {B} to the finite cylinder's surface [m]."""
    radial = np.hypot(p[..., 1], p[..., 2]) - radius
    axial = np.abs(p[..., 0]) - half_length
    outside = np.hypot(np.maximum(radial, 0.0), np.maximum(axial, 0.0))
    inside = np.minimum(np.maximum(radial, axial), 0.0)
    return outside + inside


def _signed_distance_gradient(p: np.ndarray, half_length: float, radius: float) -> np.ndarray:
    """∇φ (…, 3) at points p (…, 3): of the nearest feature (side, end, edge; inside: face)."""
    r = np.hypot(p[..., 1], p[..., 2])
    safe = np.where(r > 1e-12, r, 1.0)
    grad_r = np.stack([np.zeros_like(r), p[..., 1] / safe, p[..., 2] / safe], axis=-1)
    grad_r[r <= 1e-12] = (0.0, 0.0, 1.0)  # on the axis: any radial direction
    grad_x = np.zeros_like(p)
    grad_x[..., 0] = np.where(p[..., 0] >= 0.0, 1.0, -1.0)
    radial, axial = r - radius, np.abs(p[..., 0]) - half_length
    a, b = np.maximum(radial, 0.0), np.maximum(axial, 0.0)
    norm = np.hypot(a, b)
    edge = (norm > 0.0)[..., None]
    outside = (a[..., None] * grad_r + b[..., None] * grad_x) / np.where(edge, norm[..., None], 1.0)
    inside = np.where((radial >= axial)[..., None], grad_r, grad_x)
    return np.where(edge, outside, inside)


@dataclass(frozen=True, eq=False)
class HullGeometry:
    """The hull and the arm's chain in {B}, read once from a model.

    Attributes
    ----------
    half_length, radius
        Half the vehicle's length and its radius [m].
    mount_rotation, mount_position
        R_0^B (3, 3) and p_0^B (3,) [m].
    dh
        The modified D-H rows (α, a, d) of the joints and {E} (n + 1, 3) [rad, m].
    link_radius, link_length
        Half each link's diameter and the length of its segment (n,) [m].
    attached_floor
        The least clearance of link 2's base over joint 1's range [m] (nan
        with one joint).
    """

    half_length: float
    radius: float
    mount_rotation: np.ndarray
    mount_position: np.ndarray
    dh: np.ndarray
    link_radius: np.ndarray
    link_length: np.ndarray
    attached_floor: float

    @classmethod
    def of(cls, model: UVMSModel) -> HullGeometry:
        """The geometry of ``model``'s hull and arm (its parameter file)."""
        v, m = model.params.vehicle, model.params.manipulator
        n = m.n_joints
        dh = np.array([[j.alpha, j.a, j.d] for j in m.joints] + [list(m.end_effector)],
                      dtype=float).reshape(n + 1, 3)  # fmt: skip
        rpy = m.base_rpy
        geometry = cls(
            0.5 * float(v.length), 0.5 * float(v.diameter),
            rzyx(float(rpy[0]), float(rpy[1]), float(rpy[2])),
            np.array(m.base_position, dtype=float), dh,
            np.array([0.5 * link.diameter for link in m.links], dtype=float),
            np.zeros(n), float("nan"),
        )  # fmt: skip
        origins, _ = geometry.frames(np.zeros((1, n)))
        length = np.linalg.norm(np.diff(origins[0], axis=0), axis=1)
        object.__setattr__(geometry, "link_length", length)
        if n >= 2:
            j1 = m.joints[0]
            q = np.zeros((_FLOOR_SAMPLES, n))
            q[:, 0] = np.linspace(j1.lower, j1.upper, _FLOOR_SAMPLES)
            base = geometry.frames(q)[0][:, 1]
            floor = _signed_distance(base, geometry.half_length, geometry.radius).min()
            object.__setattr__(geometry, "attached_floor", float(floor - geometry.link_radius[1]))
        return geometry

    @property
    def n_joints(self) -> int:
        """n, the arm's joints."""
        return int(self.link_radius.size)

    @property
    def bodies(self) -> tuple[str, ...]:
        """``link1`` … ``linkn``, ``payload``."""
        return (*(f"link{k + 1}" for k in range(self.n_joints)), "payload")

    @property
    def constrained(self) -> tuple[bool, ...]:
        """Per body: held to the margin (every body but link 1: module docstring)."""
        return tuple(k != 0 for k in range(self.n_joints + 1))

    def required(self, margin: float) -> tuple[np.ndarray, np.ndarray]:
        """(base (n + 1,), slope (n + 1,)) [m]: body k must clear ``base_k + slope_k s``.

        ``margin`` everywhere (slope 0) but for link 2 under a margin above
        :attr:`attached_floor`: from the floor at joint 2 to the margin at the
        elbow (module docstring).
        """
        base = np.full(self.n_joints + 1, float(margin))
        slope = np.zeros(self.n_joints + 1)
        if self.n_joints >= 2 and margin > self.attached_floor:
            base[1], slope[1] = self.attached_floor, margin - self.attached_floor
        return base, slope

    def frames(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Origins of frames 1..n and {E} (N, n + 1, 3) and joint axes z_1..z_n (N, n, 3) in {B}.

        ``q`` (N, n) [rad]; vectorised modified D-H, ``T = Rx(α) Tx(a) Rz(θ) Tz(d)``.
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        N, n = q.shape
        origins = np.empty((N, n + 1, 3))
        axes = np.empty((N, n, 3))
        rot = np.broadcast_to(self.mount_rotation, (N, 3, 3))
        pos = np.broadcast_to(self.mount_position, (N, 3))
        for k in range(n + 1):
            alpha, a, d = self.dh[k]
            ca, sa = np.cos(alpha), np.sin(alpha)
            theta = q[:, k] if k < n else np.zeros(N)
            ct, st = np.cos(theta), np.sin(theta)
            rel = np.zeros((N, 3, 3))
            rel[:, 0, 0], rel[:, 0, 1] = ct, -st
            rel[:, 1, 0], rel[:, 1, 1], rel[:, 1, 2] = ca * st, ca * ct, -sa
            rel[:, 2, 0], rel[:, 2, 1], rel[:, 2, 2] = sa * st, sa * ct, ca
            offset = np.array([a, -sa * d, ca * d])
            pos = pos + rot @ offset
            rot = rot @ rel
            origins[:, k] = pos
            if k < n:
                axes[:, k] = rot[:, :, 2]
        return origins, axes

    def _points(self, origins: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Points (N, n, 3) at fractions s (N, n) along the links."""
        return origins[:, :-1] + s[..., None] * (origins[:, 1:] - origins[:, :-1])

    def evaluate(
        self, q: np.ndarray, margin: float | None = None, jacobian: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
        """The clearance, or its excess over a margin, of each body at each configuration.

        Parameters
        ----------
        q
            Joint angles (N, n) [rad].
        margin
            None: the clearance c; a margin μ [m]: the excess e over what each
            body must clear (:meth:`required`; module docstring).
        jacobian
            Also return the values' derivative with respect to q.

        Returns
        -------
        values
            (N, n + 1) [m]: c (negative inside the hull) or e (negative: too close).
        fraction
            (N, n + 1): s* ∈ [0, 1] along each link of its least point (1 for the payload).
        point
            (N, n + 1, 3) [m]: that point in {B}.
        jac
            (N, n + 1, n) [m/rad] or None. The required clearance does not
            depend on q: c and e have the same derivative.
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        N, n = q.shape
        if n != self.n_joints:
            raise ParameterError("q", f"expected {self.n_joints} joint angles, got {n}")
        origins, axes = self.frames(q)
        hl, rad = self.half_length, self.radius
        base, slope = self.required(0.0 if margin is None else margin)
        if margin is None:
            base = np.zeros(n + 1)
        lo, hi = np.zeros((N, n)), np.ones((N, n))

        def phi(s: np.ndarray) -> np.ndarray:  # convex in s: φ less a linear requirement
            return _signed_distance(self._points(origins, s), hl, rad) - slope[:n] * s

        g = _GOLDEN
        c, d = hi - g * (hi - lo), lo + g * (hi - lo)
        fc, fd = phi(c), phi(d)
        for _ in range(_ITERATIONS):
            left = fc < fd  # the least point is in [lo, d]
            hi = np.where(left, d, hi)
            lo = np.where(left, lo, c)
            new = np.where(left, hi - g * (hi - lo), lo + g * (hi - lo))
            fn = phi(new)
            c, d, fc, fd = (np.where(left, new, d), np.where(left, c, new),
                            np.where(left, fn, fd), np.where(left, fc, fn))  # fmt: skip
        s = 0.5 * (lo + hi)
        for cand in (np.zeros((N, n)), np.ones((N, n))):  # the ends, if lower
            s = np.where(phi(cand) < phi(s), cand, s)
        fraction = np.concatenate([s, np.ones((N, 1))], axis=1)
        point = np.concatenate([self._points(origins, s), origins[:, -1:]], axis=1)
        dist = _signed_distance(point, hl, rad)
        values = dist - np.r_[self.link_radius, 0.0] - base - slope * fraction
        if not jacobian:
            return values, fraction, point, None
        # ∂o_j/∂q_i = z_i × (o_j − o_i) for i < j (o_1..o_n, o_E = origins[:, 0..n])
        d_origin = np.zeros((N, n + 1, 3, n))
        for i in range(n):
            for j in range(i + 1, n + 1):
                d_origin[:, j, :, i] = np.cross(axes[:, i], origins[:, j] - origins[:, i])
        w = fraction[:, :n, None, None]
        d_point = np.concatenate(
            [(1.0 - w) * d_origin[:, :n] + w * d_origin[:, 1:], d_origin[:, n:]], axis=1
        )  # (N, n + 1, 3, n)
        grad = _signed_distance_gradient(point, hl, rad)
        return values, fraction, point, np.einsum("nbk,nbki->nbi", grad, d_point)


def clearance_rows(
    geometry: HullGeometry,
    xi: np.ndarray,
    margin: float,
    spline_weights: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray | None]:
    """The hull-clearance rows of the trajectory optimization at its collocation points.

    One row per point and constrained body (link 2 … link n, the payload): its
    excess e [m] over what it must clear (module docstring), bound ``e ≥ 0``.

    Parameters
    ----------
    geometry
        :meth:`HullGeometry.of` the plan's model.
    xi
        ξ at the points (n_p, 6+n) [m, rad].
    margin
        The margin μ [m].
    spline_weights
        The spline's value weights of each point's four control points (n_p, 4)
        (:meth:`~.spline.CubicBSpline.weights`, order 0), or None for values only.

    Returns
    -------
    values
        (n_p, n_c) [m].
    local
        (n_p, n_c, 4 (6+n)) [m per unit of x]: each row's derivative with respect
        to the point's four control points (x's columns ``k m … k m + 4m − 1``),
        or None.
    """
    xi = np.atleast_2d(np.asarray(xi, dtype=float))
    n_p, m = xi.shape
    keep = np.flatnonzero(geometry.constrained)
    c, _, _, jac = geometry.evaluate(xi[:, 6:], margin, spline_weights is not None)
    values = c[:, keep]
    if spline_weights is None or jac is None:
        return values, None
    d_xi = np.zeros((n_p, keep.size, m))
    d_xi[:, :, 6:] = jac[:, keep]
    local = spline_weights[:, None, :, None] * d_xi[:, :, None, :]
    return values, local.reshape(n_p, keep.size, 4 * m)


@dataclass(frozen=True, eq=False)
class HullClearance:
    """The clearance of each body over a plan (module docstring).

    Attributes
    ----------
    bodies
        Names: ``link1`` … ``linkn``, ``payload``.
    distance
        (N, n + 1) [m]: each body's clearance at each sample (negative: inside the hull).
    margin
        The margin the constrained bodies are checked against [m].
    constrained
        Per body: held to the margin (link 1 is not: module docstring).
    excess
        (N, n + 1) [m]: each body's excess over what it must clear under the
        margin (negative: too close; module docstring).
    fraction, point
        (N, n + 1) and (N, n + 1, 3) [m]: each body's nearest point to the
        hull, as s* along the link and in {B}.
    time
        The samples' times (N,) [s].
    """

    bodies: tuple[str, ...]
    distance: np.ndarray
    margin: float
    constrained: tuple[bool, ...]
    excess: np.ndarray
    fraction: np.ndarray
    point: np.ndarray
    time: np.ndarray

    @property
    def minimum(self) -> float:
        """The least clearance over the plan and the bodies [m]."""
        return float(self.distance.min())

    def summary(self) -> dict[str, float]:
        """The least clearance of each body [m] (JSON-ready)."""
        return {b: float(self.distance[:, i].min()) for i, b in enumerate(self.bodies)}

    def violations(self) -> list[str]:
        """One phrase per body inside the hull or, if constrained, within the margin."""
        out = []
        for i, body in enumerate(self.bodies):
            k = int(np.argmin(self.distance[:, i]))
            value = float(self.distance[k, i])
            j = int(np.argmin(self.excess[:, i]))
            if value < 0.0:
                out.append(f"{body} {-1e3 * value:.1f} mm inside the hull at t = "
                           f"{self.time[k]:.2f} s")  # fmt: skip
            elif self.constrained[i] and self.excess[j, i] < 0.0:
                out.append(f"{body} {-1e3 * self.excess[j, i]:.1f} mm within the "
                           f"{1e3 * self.margin:g} mm margin at t = {self.time[j]:.2f} s "
                           f"(least clearance {1e3 * value:.1f} mm)")  # fmt: skip
        return out

    @property
    def ok(self) -> bool:
        """No body inside the hull, no constrained body within the margin."""
        return not self.violations()

    def record(self) -> dict[str, Any]:
        """Margin, each body's least clearance, when and where, and the violations (JSON-ready)."""
        bodies: dict[str, Any] = {}
        for i, body in enumerate(self.bodies):
            k = int(np.argmin(self.distance[:, i]))
            bodies[body] = {
                "least_m": float(self.distance[k, i]),
                "t_s": float(self.time[k]),
                "along": float(self.fraction[k, i]),
                "point_B_m": [float(v) for v in self.point[k, i]],
                "constrained": bool(self.constrained[i]),
                "least_excess_m": float(self.excess[:, i].min()),
            }
        return {"margin_m": self.margin, "ok": self.ok, "violations": self.violations(),
                "bodies": bodies}  # fmt: skip


def hull_clearance(
    model: UVMSModel,
    xi: np.ndarray,
    margin: float = DEFAULT_CLEARANCE_MARGIN,
    time: np.ndarray | None = None,
    geometry: HullGeometry | None = None,
) -> HullClearance:
    """The clearance of the links and the payload at each configuration of ``xi`` (N, 6+n).

    ``time`` (N,) [s] (default: the sample index); ``geometry`` to reuse
    :meth:`HullGeometry.of` ``model``.
    """
    margin = check_margin(margin)
    xi = np.atleast_2d(np.asarray(xi, dtype=float))
    geo = HullGeometry.of(model) if geometry is None else geometry
    c, fraction, point, _ = geo.evaluate(xi[:, 6:])
    excess = geo.evaluate(xi[:, 6:], margin)[0]
    t = np.arange(xi.shape[0], dtype=float) if time is None else np.asarray(time, dtype=float)
    return HullClearance(geo.bodies, c, margin, geo.constrained, excess, fraction, point, t)
