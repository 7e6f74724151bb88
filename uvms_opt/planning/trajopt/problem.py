r"""The transcription: ξ_d(t) on a B-spline, objective and constraints at collocation points.

Decision vector ``x = c.ravel()``, the (K + 3) control points of the cubic
B-spline of :mod:`.spline` ((K + 3)(6+n),). Collocation points: the K + 1
knots and the K midpoints, t_i = i h/2, with Simpson's weights w_i (h/6,
4h/6, h/6 per interval), so the integrals below are Simpson's rule.

Objective (docs/trajopt.md), a sum of squares ``f = ‖r(x)‖²``:

    f = w_E Σ w_i ‖F_i‖²  +  w_s Σ w_i ‖η_s(ξ_i) − η_sd(t_i)‖²  +  w_j Σ_k h ‖ξ⃛_k‖²

with F_i = B⁺(M*ζ̇_i + n*(ξ_i, ζ_i)) the predicted effort of the plan's model
(the declared payload at the end-effector) [N, N·m] (the energy of docs/model.md
§12), η_s = [φ, θ, ψ, q1, q2] and η_sd of (39), ξ⃛_k the spline's jerk on
interval k. Constraints, every row scaled to be dimensionless:

- at every point, nonlinear: the end-effector error e_E (§8: position,
  attitude 2 vec q) within ±tolerance; F/F_s within ``mid ± (1 − μ_a)``;
  the joints' F also within ``±(τ_max − joint_torque_margin)``; ζ/v_max and ζ̇/a_max within ±1;
- at every point, linear: the joints inside their limits less a margin, |θ| ≤
  the pitch limit;
- at every point, nonlinear: links 2 … n and the payload clear of the hull by
  ``clearance_margin`` (:mod:`.clearance`: each row the excess over it, ≥ 0,
  in units of :data:`CLEARANCE_SCALE`);
- equalities: ξ(0) = ξ0, ξ̇(0) = 0 (the plant starts at rest), the roll φ held at φ0 (every roll
  control point: the roll is not actuated, B⁺ drops its torque); ξ̇(T) where given
  (``final_rate``: the offline plan with ``final_rest`` ends at rest, as the trajectories
  do). A window of the receding horizon (:mod:`.receding`) starts at ``start_time`` on the
  trajectory with ξ̇(0) and ξ̈(0) given and predicts the effort with a disturbance wrench
  δ: F = B⁺(M*ζ̇ + n* − δ).

:meth:`TrajoptProblem.subproblem` linearizes them at x into the sparse QP of
one SQP iteration (:class:`QPSubproblem`), its Hessian by ``settings.hessian``:
the Lagrangian's, convexified per point (``"exact"``,
:meth:`TrajoptProblem._lagrangian_hessian`), or Gauss–Newton's ``2 JᵀJ`` with
the end-effector rows' curvature (``"gauss_newton"``); banded either way (each
point couples four control points), plus ``ρ I``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ...exceptions import ParameterError
from ...model.currents import CurrentModel
from ...model.uvms import UVMSModel
from ..tasks.coordination import CoordinationTask
from ..tasks.step import actuator_scaling
from ..trajectories import Trajectory
from .clearance import HullGeometry, clearance_rows
from .kernels import (
    dynamics_arrays,
    ee_curvature,
    ee_errors,
    ee_hessians,
    point_currents,
    point_hessians,
    point_values,
    point_values_and_jacobians,
)
from .settings import TrajoptSettings
from .spline import CubicBSpline
from .subproblem import QPSubproblem

__all__ = ["CLEARANCE_SCALE", "Evaluation", "QPSubproblem", "RowBlock", "TrajoptProblem"]

CLEARANCE_SCALE = 0.1
"""[m] per unit of a clearance row (the feasibility tolerance is in these units)."""

_ETA_S = np.array([3, 4, 5, 6, 7])  # η_s = [φ, θ, ψ, q1, q2] in ξ
_PITCH = 4
_ROLL = 3


@dataclass(frozen=True)
class RowBlock:
    """A kind of constraint row: per point, ``size`` rows named ``names``."""

    kind: str
    names: tuple[str, ...]

    @property
    def size(self) -> int:
        """Rows per point."""
        return len(self.names)


@dataclass(frozen=True, eq=False)
class Evaluation:
    """The problem at one x: values at the collocation points, objective, constraint rows.

    Attributes
    ----------
    x
        The decision vector ((K + 3)(6+n),).
    xi, xi_dot, xi_ddot
        ξ, ξ̇, ξ̈ at the points (n_p, 6+n).
    effort, zeta, zeta_dot
        F (n_p, 5+n) [N, N·m], ζ and ζ̇ (n_p, 6+n).
    ee_error
        e_E (n_p, 6) [m, rad].
    eta_s_error
        η_s − η_sd (n_p, 5) [rad].
    energy, coordination, smoothness
        The objective's terms, weighted (energy: ``w_E Σ w_i ‖F_i‖²`` [N²·s]).
    rows
        The scaled nonlinear and linear inequality rows g (n_rows,).
    violation
        Σ of every inequality row's excess beyond its bounds (l1; the linear
        equalities, which every step keeps, are not in it).
    max_violation
        The largest single excess (scaled), |A x − b| included.
    weights
        Simpson's weights of the points (n_p,) [s].
    """

    x: np.ndarray
    xi: np.ndarray
    xi_dot: np.ndarray
    xi_ddot: np.ndarray
    effort: np.ndarray
    zeta: np.ndarray
    zeta_dot: np.ndarray
    ee_error: np.ndarray
    eta_s_error: np.ndarray
    energy: float
    coordination: float
    smoothness: float
    rows: np.ndarray
    violation: float
    max_violation: float
    weights: np.ndarray

    @property
    def objective(self) -> float:
        """f(x): the sum of the three terms."""
        return self.energy + self.coordination + self.smoothness

    @property
    def predicted_energy(self) -> float:
        """Σ w_i ‖F_i‖² [N²·s], the predicted energy (unweighted)."""
        return float(np.sum(self.effort**2, axis=1) @ self.weights)


def _state_vector(name: str, value: np.ndarray, size: int) -> np.ndarray:
    """``value`` as a finite (size,) array (a copy)."""
    out = np.asarray(value, dtype=float)
    if out.shape != (size,) or not np.all(np.isfinite(out)):
        raise ParameterError(name, f"expected {size} finite numbers, got shape {out.shape}")
    return out.copy()


class TrajoptProblem:
    """The whole-path problem on one trajectory (module docstring).

    Parameters
    ----------
    model
        The plan's model: the nominal UVMS with the declared payload (its
        kinematics are the nominal's; the payload changes M* and n*).
    trajectory
        The end-effector reference.
    settings
        The transcription's settings.
    xi0
        ξ_d(0) (6+n,) [m, rad].
    duration
        Horizon T [s].
    coordination
        The coordination task (39) whose η_sd(t) the soft term follows, or None.
    start_time
        The trajectory's time [s] at the problem's t = 0 (a window of the
        receding horizon starts there; η_sd keeps the trajectory's origin).
    initial_rate
        ξ̇(0) (6+n,) the spline starts with; default zeros (the plant at rest).
    initial_acceleration
        ξ̈(0) (6+n,) as a further equality, or None (free: the offline problem).
    final_rate
        ξ̇(T) (6+n,) as a further equality, or None (free: a window of the
        receding horizon; the offline plan with ``final_rest`` ends at rest).
    current
        The current the effort is predicted in (:class:`~uvms_opt.model.currents.CurrentModel`,
        sampled at the points on the trajectory's time), or None: still water.
    disturbance
        A constant generalized wrench δ (6+n,) [N, N·m] the effort is
        predicted with, F = B⁺(M*ζ̇ + n* − δ) (docs/model.md §9: δ = M*ζ̇ + n* −
        τ); default zeros.
    """

    def __init__(
        self,
        model: UVMSModel,
        trajectory: Trajectory,
        settings: TrajoptSettings,
        xi0: np.ndarray,
        duration: float,
        coordination: CoordinationTask | None = None,
        *,
        start_time: float = 0.0,
        initial_rate: np.ndarray | None = None,
        initial_acceleration: np.ndarray | None = None,
        final_rate: np.ndarray | None = None,
        current: CurrentModel | None = None,
        disturbance: np.ndarray | None = None,
    ) -> None:
        self.model = model
        self.trajectory = trajectory
        self.settings = settings
        self.xi0 = np.asarray(xi0, dtype=float).copy()
        m = self.xi0.shape[0]
        self.size = m
        self.start_time = float(start_time)
        self.xi_dot0 = _state_vector("initial_rate", np.zeros(m) if initial_rate is None
                                     else initial_rate, m)  # fmt: skip
        self.xi_ddot0 = (None if initial_acceleration is None
                         else _state_vector("initial_acceleration", initial_acceleration, m))
        self.xi_dot_final = (None if final_rate is None
                             else _state_vector("final_rate", final_rate, m))
        self.disturbance = _state_vector("disturbance", np.zeros(m) if disturbance is None
                                         else disturbance, m)  # fmt: skip
        self.spline = CubicBSpline.with_spacing(duration, settings.knot_spacing, m)
        sl = self.spline
        K, h = sl.n_intervals, sl.h
        self.times = np.arange(2 * K + 1) * (h / 2.0)
        w = np.zeros(2 * K + 1)
        w[0:-1:2] += h / 6.0
        w[2::2] += h / 6.0
        w[1::2] += 4.0 * h / 6.0
        self.weights = w
        self.n_points = self.times.size
        self._k, self._w0 = sl.weights(self.times, 0)
        _, self._w1 = sl.weights(self.times, 1)
        _, self._w2 = sl.weights(self.times, 2)
        self._idx = self._k[:, None] + np.arange(4)
        # [v_c, v̇_c] (n_p, 6) in NED at the points: the current the effort is predicted in
        self._current = point_currents(current, self.start_time + self.times)
        ref = trajectory.evaluate_many(self.start_time + self.times)
        self.ref_position = np.asarray(ref.position)
        self.ref_rotation = np.ascontiguousarray(ref.rotation)
        if coordination is not None:
            p0 = trajectory.evaluate(0.0).position
            self.eta_sd = coordination.eta_s0 + (self.ref_position - p0) @ coordination.matrix.T
        else:
            self.eta_sd = None
        self._dyn = dynamics_arrays(model)
        # the coordinates a step may move: the roll is held at every control point (the
        # equalities), so its derivatives are never needed
        self._free = np.ones(m, dtype=bool)
        self._free[_ROLL] = False
        self._b_pinv = np.ascontiguousarray(model.thrusters.B_pinv)
        # F = B⁺(τ − δ): the constant disturbance wrench's share of the effort
        self._disturbance_effort = self._b_pinv @ self.disturbance
        scaling = actuator_scaling(model)
        self.f_scale = scaling.half
        mu = settings.actuator_margin
        th = model.thrusters
        n_in = th.n_thrusters + th.n_joints
        joints = model.params.manipulator.joints
        margin = np.radians(settings.joint_margin_deg)
        v_max, a_max = np.asarray(settings.v_max), np.asarray(settings.a_max)
        if v_max.size != m or a_max.size != m:
            name = "v_max" if v_max.size != m else "a_max"
            raise ParameterError(
                f"planner.trajopt.{name}", f"expected {m} entries (6 + the model's joints)"
            )
        self.v_max, self.a_max = v_max, a_max
        tol = np.r_[np.full(3, settings.ee_position_tolerance),
                    np.full(3, np.radians(settings.ee_orientation_tolerance_deg))]  # fmt: skip
        self.ee_tol = tol
        inputs = [f"T{i + 1}" for i in range(th.n_thrusters)]
        inputs += [f"tau_m{i + 1}" for i in range(th.n_joints)]
        from ...model.coordinates import velocity_names

        vel = velocity_names(m - 6)
        self.hull = HullGeometry.of(model)
        bodies = tuple(b for b, c in zip(self.hull.bodies, self.hull.constrained, strict=True) if c)
        self.blocks = (
            RowBlock("end-effector", ("x", "y", "z", "roll", "pitch", "yaw")),
            RowBlock("effort", tuple(inputs)),
            RowBlock("velocity", tuple(vel)),
            RowBlock("acceleration", tuple(vel)),
            RowBlock("joint", tuple(f"q{j + 1}" for j in range(m - 6))),
            RowBlock("pitch", ("theta",)),
            RowBlock("clearance", bodies),
        )
        # a clearance is at most the arm's reach from {B}'s origin: a bound never active
        reach = float(np.linalg.norm(self.hull.mount_position) + self.hull.link_length.sum()
                      + np.abs(self.hull.dh[0, 1:]).sum())  # fmt: skip
        # bounds of the scaled rows per point: [ee (6), effort (5+n), ζ (m), ζ̇ (m)] nonlinear,
        # [q (n), θ (1)] linear, then the clearances (nonlinear)
        # the effort rows: mid ± (1 − μ_a), the joints' also within ±(τ_max − joint_torque_margin)
        room = np.full(n_in, 1.0 - mu)
        n_j = th.n_joints
        if settings.joint_torque_margin > 0.0 and n_j:
            half_j = scaling.half[-n_j:]
            if np.any(settings.joint_torque_margin >= half_j):
                raise ParameterError(
                    "planner.trajopt.joint_torque_margin",
                    f"must be below the joints' half range {float(half_j.min()):g} N·m, "
                    f"got {settings.joint_torque_margin!r}",
                )
            room[-n_j:] = np.minimum(room[-n_j:], 1.0 - settings.joint_torque_margin / half_j)
        lo = np.r_[-np.ones(6), scaling.mid - room, -np.ones(2 * m)]
        hi = np.r_[np.ones(6), scaling.mid + room, np.ones(2 * m)]
        q_lo = np.array([j.lower + margin for j in joints])
        q_hi = np.array([j.upper - margin for j in joints])
        pitch = np.radians(settings.pitch_limit_deg)
        lo = np.r_[lo, q_lo, -pitch, np.zeros(len(bodies))]
        hi = np.r_[hi, q_hi, pitch, np.full(len(bodies), reach)]
        lo[-len(bodies):] /= CLEARANCE_SCALE
        hi[-len(bodies):] /= CLEARANCE_SCALE
        self.n_nonlinear = 6 + n_in + 2 * m
        self.rows_per_point = lo.size
        self.lower = np.tile(lo, self.n_points)
        self.upper = np.tile(hi, self.n_points)
        self._jerk = self.spline.jerk_matrix()
        self._linear_rows = self._linear_matrix()
        self._eq_A, self._eq_b = self._equalities()
        self._quad_J = self._quadratic_residual_matrix()

    # ------------------------------------------------------------------ structure
    def _local_cols(self) -> np.ndarray:
        """(n_p, 4 m): the columns of x each point's four control points occupy."""
        m = self.size
        return (self._k[:, None] * m + np.arange(4 * m)).astype(np.int64)

    def _block_matrix(self, local: np.ndarray) -> sp.csr_matrix:
        """(n_p r, n_x) from per-point blocks (n_p, r, 4m) on the local columns."""
        n_p, r, c = local.shape
        cols = np.broadcast_to(self._local_cols()[:, None, :], (n_p, r, c))
        rows = np.broadcast_to(np.arange(n_p * r).reshape(n_p, r, 1), (n_p, r, c))
        return sp.csr_matrix(
            (local.ravel(), (rows.ravel(), cols.ravel())),
            shape=(n_p * r, self.spline.n_variables),
        )

    def _chain(self, d: np.ndarray) -> np.ndarray:
        """∂/∂[ξ, ξ̇, ξ̈] (n_p, r, 3m) → ∂/∂(local control points) (n_p, r, 4m)."""
        m = self.size
        out = (
            d[:, :, None, :m] * self._w0[:, None, :, None]
            + d[:, :, None, m : 2 * m] * self._w1[:, None, :, None]
            + d[:, :, None, 2 * m :] * self._w2[:, None, :, None]
        )
        return out.reshape(d.shape[0], d.shape[1], 4 * m)

    def _select(self, coords: np.ndarray, weights: np.ndarray, scale: np.ndarray) -> np.ndarray:
        """Per-point blocks (n_p, len(coords), 4m) of ξ[coords] · scale (linear in x)."""
        m = self.size
        n_p = self.n_points
        out = np.zeros((n_p, coords.size, 4, m))
        for r, c in enumerate(coords):
            out[:, r, :, c] = weights * scale[r]
        return out.reshape(n_p, coords.size, 4 * m)

    def _linear_matrix(self) -> sp.csr_matrix:
        coords = np.r_[np.arange(6, self.size), _PITCH]
        return self._block_matrix(self._select(coords, self._w0, np.ones(coords.size)))

    def _equalities(self) -> tuple[sp.csr_matrix, np.ndarray]:
        sl, m = self.spline, self.size
        keep = np.array([c for c in range(m) if c != _ROLL])
        blocks, rhs = [], []
        start = [(0.0, 0, self.xi0), (0.0, 1, self.xi_dot0)]
        if self.xi_ddot0 is not None:
            start.append((0.0, 2, self.xi_ddot0))
        if self.xi_dot_final is not None:
            start.append((sl.duration, 1, self.xi_dot_final))
        for t, order, value in start:
            mat = sl.matrix(np.array([t]), order)
            blocks.append(mat[keep])
            rhs.append(value[keep])
        roll = sp.kron(sp.eye(sl.n_points), sp.csr_matrix(([1.0], ([0], [_ROLL])), shape=(1, m)))
        blocks.append(roll)
        rhs.append(np.full(sl.n_points, self.xi0[_ROLL]))
        return sp.vstack(blocks, format="csr"), np.concatenate(rhs)

    def _quadratic_residual_matrix(self) -> sp.csr_matrix:
        """The linear residuals: √(w_s w_i) η_s (n_p 5 rows) and √(w_j h) ξ⃛ (K m rows)."""
        s = self.settings
        parts = []
        if self.eta_sd is not None and s.coordination_weight > 0.0:
            blocks = self._select(_ETA_S, self._w0, np.ones(5))
            blocks = blocks * np.sqrt(s.coordination_weight * self.weights)[:, None, None]
            parts.append(self._block_matrix(blocks))
        if s.smoothness_weight > 0.0:
            parts.append(np.sqrt(s.smoothness_weight * self.spline.h) * self._jerk)
        if not parts:
            return sp.csr_matrix((0, self.spline.n_variables))
        return sp.vstack(parts, format="csr")

    def _quadratic_target(self) -> np.ndarray:
        """The constant parts of the linear residuals (r = J_q x − target)."""
        s = self.settings
        parts = []
        if self.eta_sd is not None and s.coordination_weight > 0.0:
            parts.append((np.sqrt(s.coordination_weight * self.weights)[:, None]
                          * self.eta_sd).ravel())  # fmt: skip
        if s.smoothness_weight > 0.0:
            parts.append(np.zeros(self.spline.n_intervals * self.size))
        return np.concatenate(parts) if parts else np.zeros(0)

    @property
    def equalities(self) -> tuple[sp.csr_matrix, np.ndarray]:
        """(A, b) of the linear equalities ``A x = b``."""
        return self._eq_A, self._eq_b

    # ------------------------------------------------------------------ evaluation
    def _kinematics(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c = x.reshape(self.spline.n_points, self.size)[self._idx]
        return (
            np.einsum("tj,tjd->td", self._w0, c),
            np.einsum("tj,tjd->td", self._w1, c),
            np.einsum("tj,tjd->td", self._w2, c),
        )

    def _ee(self, xi: np.ndarray, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """e_E at every point (n_p, 6) and ∂e_E/∂ξ (n_p, 6, 6+n) (:func:`.kernels.ee_errors`)."""
        a = self._dyn
        e, jac = ee_errors(np.ascontiguousarray(xi, dtype=float),
                           np.ascontiguousarray(self.ref_position, dtype=float),
                           np.ascontiguousarray(self.ref_rotation, dtype=float),
                           jacobian, a.mount_rotation, a.mount_position, a.dh)  # fmt: skip
        return e, (jac if jacobian else None)

    def _curvature_matrix(self, xi: np.ndarray, multipliers: np.ndarray) -> sp.csr_matrix:
        """The end-effector rows' share of the Lagrangian's Hessian, convexified, (n_x, n_x).

        ``Σ_i Σ_a λ_ia ∇²g_ia`` over the knots (g = e_E / tolerance), each knot's
        (6+n)×(6+n) block projected on the PSD cone and spread over its four
        control points by the spline's weights.
        """
        m = self.size
        lam = multipliers.reshape(self.n_points, self.rows_per_point)[:, :6] / self.ee_tol
        a = self._dyn
        curvature = ee_curvature(xi, np.ascontiguousarray(lam), self._free, a.mount_rotation,
                                 a.mount_position, a.dh)  # fmt: skip
        # block (j, k) of point i: w0[i, j] w0[i, k] C_i (np.kron(outer(w0_i, w0_i), C_i))
        blocks = np.einsum("pj,pab,pk->pjakb", self._w0, curvature, self._w0, optimize=True)
        return self._point_blocks(blocks.reshape(self.n_points, 4 * m, 4 * m))

    def _point_blocks(self, blocks: np.ndarray) -> sp.csr_matrix:
        """(n_x, n_x): Σ_i of the per-point blocks (n_p, 4m, 4m) on each point's local columns."""
        m = self.size
        local = self._local_cols()
        rows = np.repeat(local, 4 * m, axis=1).ravel()
        cols = np.tile(local, (1, 4 * m)).ravel()
        n = self.spline.n_variables
        return sp.csr_matrix((blocks.ravel(), (rows, cols)), shape=(n, n))

    def _lagrangian_hessian(
        self,
        xi: np.ndarray,
        xd: np.ndarray,
        xdd: np.ndarray,
        f: np.ndarray,
        df: np.ndarray,
        multipliers: np.ndarray | None,
    ) -> sp.csr_matrix:
        """The nonlinear terms' share of the Lagrangian's Hessian, convexified (n_x, n_x).

        Per point i, with y_i = [ξ, ξ̇, ξ̈]_i (3(6+n),) and λ the previous QP's
        multipliers (zero if None):

            B_i = 2 w_E w_i (∂F/∂y)ᵀ(∂F/∂y) + ∇²_y cᵢᵀ[F; ζ; ζ̇] + ∇²_ξ Σ_a λ^E_a e_a/tol_a,
            c_i = [2 w_E w_i F_i + λ^F/F_s, λ^ζ/v_max, λ^ζ̇/a_max]

        (the energy's Gauss–Newton term, the second-order terms of the energy and
        of the effort, velocity and acceleration rows, the end-effector rows'),
        projected on the PSD cone (its negative eigenvalues set to zero) and
        spread over the point's four control points by the spline's weights.
        """
        s = self.settings
        m, n_p = self.size, self.n_points
        r = f.shape[1]
        if multipliers is None:
            lam = np.zeros((n_p, self.rows_per_point))
        else:
            lam = multipliers.reshape(n_p, self.rows_per_point)
        ew = s.energy_weight * self.weights
        c = np.concatenate(
            [2.0 * ew[:, None] * f + lam[:, 6 : 6 + r] / self.f_scale,
             lam[:, 6 + r : 6 + r + m] / self.v_max,
             lam[:, 6 + r + m : 6 + r + 2 * m] / self.a_max], axis=1,
        )  # fmt: skip
        B = point_hessians(xi, xd, xdd, np.ascontiguousarray(c), self._current, self._free,
                           self._b_pinv, *self._dyn)  # fmt: skip
        B += 2.0 * ew[:, None, None] * np.einsum("pay,paz->pyz", df, df)
        a = self._dyn
        lam_e = np.ascontiguousarray(lam[:, :6] / self.ee_tol)
        B[:, :m, :m] += ee_hessians(xi, lam_e, self._free, a.mount_rotation, a.mount_position,
                                    a.dh)  # fmt: skip
        w, v = np.linalg.eigh(B)
        B = np.matmul(v * np.maximum(w, 0.0)[:, None, :], v.transpose(0, 2, 1))
        # y = W x_local with W = [w0 ⊗ I; w1 ⊗ I; w2 ⊗ I]: block (j, k) of WᵀBW is
        # Σ_{o,o'} w_o[j] w_o'[k] B[o, o'] (each B[o, o'] the (m, m) block)
        Wo = np.stack((self._w0, self._w1, self._w2), axis=1)  # (n_p, 3, 4)
        Bb = B.reshape(n_p, 3, m, 3, m)
        blocks = np.einsum("poj,poaqb,pqk->pjakb", Wo, Bb, Wo, optimize=True)
        return self._point_blocks(blocks.reshape(n_p, 4 * m, 4 * m))

    def evaluate(self, x: np.ndarray) -> Evaluation:
        """The problem's values at x (no derivatives)."""
        xi, xd, xdd = self._kinematics(x)
        f, z, zd = point_values(xi, xd, xdd, self._current, self._b_pinv, *self._dyn)
        f = f - self._disturbance_effort
        e, _ = self._ee(xi, False)
        return self._evaluation(x, xi, xd, xdd, f, z, zd, e)

    def _evaluation(self, x, xi, xd, xdd, f, z, zd, e) -> Evaluation:
        s = self.settings
        eta_err = (xi[:, _ETA_S] - self.eta_sd) if self.eta_sd is not None else np.zeros((0, 5))
        energy = s.energy_weight * float(np.sum(f**2, axis=1) @ self.weights)
        coordination = (
            s.coordination_weight * float(np.sum(eta_err**2, axis=1) @ self.weights)
            if self.eta_sd is not None else 0.0
        )  # fmt: skip
        jerk = self._jerk @ x if s.smoothness_weight > 0.0 else np.zeros(0)
        smoothness = s.smoothness_weight * self.spline.h * float(jerk @ jerk)
        rows = self._rows(xi, f, z, zd, e)
        excess = np.maximum(rows - self.upper, 0.0) + np.maximum(self.lower - rows, 0.0)
        eq = np.abs(self._eq_A @ x - self._eq_b)
        viol = float(excess.sum())
        max_viol = float(max(excess.max(initial=0.0), eq.max(initial=0.0)))
        return Evaluation(x, xi, xd, xdd, f, z, zd, e, eta_err, energy, coordination, smoothness,
                          rows, viol, max_viol, self.weights)  # fmt: skip

    def _rows(self, xi, f, z, zd, e) -> np.ndarray:
        per_point = np.concatenate(
            [e / self.ee_tol, f / self.f_scale, z / self.v_max, zd / self.a_max,
             xi[:, 6:], xi[:, _PITCH : _PITCH + 1],
             clearance_rows(self.hull, xi, self.settings.clearance_margin)[0] / CLEARANCE_SCALE],
            axis=1,
        )  # fmt: skip
        return per_point.ravel()

    # ------------------------------------------------------------------ linearization
    def subproblem(
        self,
        x: np.ndarray,
        proximal: float | None = None,
        multipliers: np.ndarray | None = None,
    ) -> tuple[Evaluation, QPSubproblem]:
        """The evaluation at x and the QP of the SQP step from x (module docstring).

        ``proximal`` is ρ (default the settings'); ``multipliers`` (n_rows,),
        the previous QP's λ, weigh the constraint rows' curvature in P
        (:meth:`_lagrangian_hessian` with ``hessian = "exact"``, else the
        end-effector rows' alone, :meth:`_curvature_matrix`).
        """
        s = self.settings
        rho = s.proximal_weight if proximal is None else float(proximal)
        xi, xd, xdd = self._kinematics(x)
        f, z, zd, df, dz, dzd = point_values_and_jacobians(xi, xd, xdd, self._current,
                                                           self._free, self._b_pinv,
                                                           *self._dyn)  # fmt: skip
        f = f - self._disturbance_effort
        e, jee = self._ee(xi, True)
        assert jee is not None
        ev = self._evaluation(x, xi, xd, xdd, f, z, zd, e)
        m = self.size
        zeros = np.zeros((self.n_points, 6, 2 * m))
        d_ee = np.concatenate([jee, zeros], axis=2) / self.ee_tol[None, :, None]
        nonlinear = np.concatenate(
            [d_ee, df / self.f_scale[None, :, None], dz / self.v_max[None, :, None],
             dzd / self.a_max[None, :, None]], axis=1,
        )  # fmt: skip
        local = self._chain(nonlinear)
        lin_local = self._select(np.r_[np.arange(6, m), _PITCH], self._w0, np.ones(m - 6 + 1))
        _, hull_local = clearance_rows(self.hull, xi, s.clearance_margin, self._w0)
        assert hull_local is not None
        L = self._block_matrix(
            np.concatenate([local, lin_local, hull_local / CLEARANCE_SCALE], axis=1)
        )
        # objective: residuals r_E = √(w_E w_i) F_i (nonlinear), the linear residuals
        sq = np.sqrt(s.energy_weight * self.weights)
        r_e = (sq[:, None] * f).ravel()
        j_e = self._block_matrix(self._chain(df) * sq[:, None, None])
        r_q = self._quad_J @ x - self._quadratic_target()
        jac = sp.vstack([j_e, self._quad_J], format="csr")
        r = np.concatenate([r_e, r_q])
        grad = 2.0 * (jac.T @ r)
        if s.hessian == "exact":
            P = (self._lagrangian_hessian(xi, xd, xdd, f, df, multipliers)
                 + 2.0 * (self._quad_J.T @ self._quad_J) + rho * sp.eye(x.size))  # fmt: skip
        else:
            P = 2.0 * (jac.T @ jac) + rho * sp.eye(x.size)
            if multipliers is not None:
                P = P + self._curvature_matrix(xi, multipliers)
        P = P.tocsc()
        A = self._eq_A.tocsc()
        b = self._eq_b - self._eq_A @ x
        qp = QPSubproblem(P, grad, L, self.lower - ev.rows, self.upper - ev.rows, A, b,
                          self.row_labels(), np.ones(L.shape[0], dtype=bool), rho)  # fmt: skip
        return ev, qp

    def always_carried(self) -> np.ndarray:
        """(n_rows,) bool: the rows every QP carries (the end-effector task's)."""
        out = np.zeros((self.n_points, self.rows_per_point), dtype=bool)
        out[:, :6] = True
        return out.ravel()

    def row_labels(self) -> tuple[str, ...]:
        """Names of the inequality rows (per point, the blocks in order)."""
        if not hasattr(self, "_labels"):
            names = [f"{b.kind} {n}" for b in self.blocks for n in b.names]
            self._labels = tuple(f"{name} at t = {t:.2f} s" for t in self.times for name in names)
        return self._labels
