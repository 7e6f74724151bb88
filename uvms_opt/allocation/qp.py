r"""QP thruster allocation (docs/model.md §13): least weighted effort, penalized residual, bounds.

.. math::

    \min_{F, s}\; F^T W F + s^T S s \quad\text{s.t.}\quad
    B_a F + s = u_{c,a},\qquad \underline F \le F \le \overline F,

with :math:`B_a \in ℝ^{m_a×n}` the actuated rows of B (the zero roll row
dropped: :math:`m_a = n = 5 + n_{joints}`), W = diag(weights) on F_td and
S = w I (``slack_weight``). The slack is eliminated (``s = u_{c,a} − B_a F``):
a box-only QP of n variables (the allocation problems of ``docs/benchmarks.md``),

.. math::

    \min_F\; \tfrac12 F^T P F + q^T F,\qquad
    P = 2 (W + B_a^T S B_a),\quad q = −2 B_a^T S\, u_{c,a},

where P is constant (built once) and only q and the box change per call.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
import numpy.typing as npt
import qpsolvers
from numba import njit
from scipy import sparse

from ..exceptions import DimensionError, ParameterError
from ..model.thrusters import ThrusterModel
from ..qp.checks import dtype_status
from ..qp.daqp_native import DaqpBoxModel
from ..qp.solve import (
    DEFAULT_BACKEND,
    INVALID_INPUT,
    MAX_ENTRY,
    check_backend,
    entry_status,
    solve,
)
from .base import AllocationResult, Allocator
from .faults import Fault, FaultMask

__all__ = ["QPAllocator"]

#: Backends that use ``initvals`` through qpsolvers. proxqp is left out on purpose (its
#: warm starts are not reliable on these problems, docs/benchmarks.md); quadprog,
#: clarabel and piqp ignore a warm start, HiGHS warns about it.
_WARM_STARTED = frozenset({"daqp", "osqp", "scs"})
_MAX_SQUARED = MAX_ENTRY**2  # |u_c|² beyond it: invalid input


def _vector(name: str, value: npt.ArrayLike, size: int) -> np.ndarray:
    """``value`` (scalar or (size,)) as a float array (size,)."""
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        a = np.full(size, float(a))
    if a.shape != (size,):
        raise DimensionError(name, (size,), a.shape)
    return a


@njit(cache=True)
def _finish(
    x: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    tol: float,
    B: np.ndarray,
    u: np.ndarray,
    actuated: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, int]:
    """Clip x (n,) to [lb, ub]; (F_td, τ = B F_td, residual, mask at a bound, violation, count).

    The violation is the largest |x − clip(x)| (inf if x is not finite); an
    actuator is at a bound when within ``tol`` of it.
    """
    n = x.shape[0]
    m = B.shape[0]
    f = np.empty(n)
    sat = np.zeros(n, dtype=np.bool_)
    viol = 0.0
    count = 0
    for j in range(n):
        xj = x[j]
        if not math.isfinite(xj):
            viol = math.inf
            xj = 0.0
        c = min(max(xj, lb[j]), ub[j])
        viol = max(viol, abs(xj - c))
        f[j] = c
        if c <= lb[j] + tol or c >= ub[j] - tol:
            sat[j] = True
            count += 1
    tau = np.empty(m)  # loops keep numba off BLAS
    res = np.zeros(m)
    for i in range(m):
        acc = 0.0
        for j in range(n):
            acc += B[i, j] * f[j]
        tau[i] = acc
        if actuated[i]:
            res[i] = u[i] - acc
    return f, tau, res, sat, viol, count


class QPAllocator(Allocator):
    r"""Thruster and joint-torque allocation by a QP (docs/model.md §13).

    Parameters
    ----------
    thrusters
        The actuation (B, bounds, thruster lag).
    backend
        QP backend by name (:func:`uvms_opt.qp.available_backends`); not
        installed: :class:`~uvms_opt.exceptions.SolverNotAvailable`, naming
        those that are. ``"daqp"`` (default) is solved natively on a reused
        ``daqp.Model`` (``fast_path``); every other backend through
        :func:`uvms_opt.qp.solve`.
    weights
        Diagonal of W (5+n,) or a scalar, > 0 [1/N², 1/(N·m)²]; None: identity.
    slack_weight
        w, the weight of the unrealized force (scalar, or (m_a,) per actuated
        row: x, y, z, pitch, yaw, joints), > 0.
    rate_limit
        Bound the change of the command from one call to the next
        (``rate_bound``).
    dt
        Control period [s], for the rate bound.
    fault
        Stuck actuators (:meth:`set_faults`).
    margin
        Bounds shrunk to ``[lower + margin, upper − margin]`` (scalar or
        (5+n,)) [N, N·m], >= 0. A stuck actuator keeps its value, margin or not.
    rate
        Largest commanded rate [N/s, N·m/s] (scalar or (5+n,)): bound
        ``rate·dt`` per call. None: derived from the thruster lag with
        ``lag_gap`` (thrusters only; joint motors, delivered at once, get none).
    lag_gap
        [N] The derived rate bound keeps the delivered thrust within
        ``lag_gap`` of η × the command (see ``rate_bound``).
    tolerance
        Largest bound violation accepted in a solver's point [N, N·m]; the
        point is then clipped to the bounds.
    fast_path
        With ``backend="daqp"``: the native ``daqp.Model`` (set up once, data
        updated in place; about 4× faster than through qpsolvers, the same
        result to 1e-12). False: through qpsolvers as the other backends.

    Attributes
    ----------
    P
        The constant Hessian 2(W + B_aᵀSB_a) (5+n, 5+n).
    lower, upper
        The range shrunk by ``margin`` (5+n,) [N, N·m].
    rate_bound
        Largest change of the command per call (5+n,) [N, N·m] (inf: none),
        applied when ``rate_limit``.
    fast_path
        True when the native daqp path is used.

    Notes
    -----
    **The QP.** See the module docstring: the slack is eliminated, so the
    backend solves an n = 5+n_joints variable box-constrained QP with a
    constant Hessian. W > 0 makes it strictly convex: one solution, whatever
    the backend.

    **Relation to (32).** B_a is square and invertible for the paper's
    thrusters (five thrusters for the five actuated vehicle DOF, one motor per
    joint), so B⁺u_c is the only exact solution. With no bound active the QP
    gives :math:`F^* = B_a^{-1}u_{c,a} − (W + B_a^TSB_a)^{-1} W B_a^{-1}u_{c,a}`,
    i.e. B⁺u_c up to :math:`‖F^* − B^+u_c‖ ≤ λ_{max}(W)‖B^+u_c‖ /
    (λ_{min}(W) + w σ_{min}^2(B_a))` — O(1/w); σ_min(B_a) = 0.228 on the
    paper's B, so 1/520 of ‖B⁺u_c‖ at W = I, w = 1e4. When a bound is active,
    the QP trades the residual ‖B_aF − u_{c,a}‖ (weighted by w) against the
    effort, instead of clipping each actuator as (32) does, which changes the
    direction of the realized force.

    **Rate bound.** The plant's lag (docs/model.md §11, :meth:`ThrusterModel.lag_step`)
    is :math:`T_{k+1} = T_k + a(ηF_k − T_k)`, :math:`a = 1 − e^{−Δt/T_c}`.
    If the command changes by at most Δ per period, the gap
    :math:`g_k = ηF_k − T_k` right after a change obeys
    :math:`|g_{k+1}| ≤ (1−a)|g_k| + ηΔ`, so once below ηΔ/a it stays there
    (and it converges there from anywhere). The default bound,
    ``Δ = a·lag_gap/η`` per period, thus keeps the delivered thrust within
    ``lag_gap`` of η × the command (from rest: ``reset(np.zeros(5+n))``) — of
    the force the allocator reports as realized (τ = B F_td, which the
    disturbance estimator is told, docs/model.md §9). lag_gap = 20 N (1/6 of
    the ±60 N range) gives Δ = 6.94 N per period (347 N/s) at Δt = 20 ms,
    T_c = 50 ms (what the paper's runs ask per period: docs/model.md §13). The bound is
    relative to the previous *command* of this allocator; the first call
    after construction or :meth:`reset` has none unless ``reset(f_prev)``
    gives one. It never overrides the box: a previous command outside the
    (shrunk) box moves to its nearest edge at once.

    **Faults.** A stuck actuator's bounds are its stuck value intersected
    with its range ``[lower, upper]`` (docs/model.md §13); a value outside the range
    makes the problem infeasible, reported as such.

    **Never outside the bounds.** The solver's point is accepted if it
    violates the bounds by at most ``tolerance`` and then clipped to them
    (a change of at most ``tolerance``, below every backend's own accuracy).

    **Failures.** An infeasible problem, a solver failure or a point
    violating the bounds beyond ``tolerance`` is reported in ``status``
    (``"infeasible…"`` or ``"failed: …"``, ``ok`` False), and the command is
    the fallback ``clip(B⁺u_c)`` to the bounds (a stuck actuator outside its
    range clipped to the shrunk range). The failure is never silent: the
    harness records each status.

    **Invalid input.** A u_c with a NaN or an infinite component, or of
    norm above :data:`~uvms_opt.qp.MAX_ENTRY` (1e150), or not of real numbers
    (bool, complex, object, str), is not solved:
    ``status`` ``"invalid input: u_c: …"`` (naming the first such component,
    ``ok`` False) and the command is zero clipped to the call's box — the thrusters
    wind down, at most by the rate bound per call, stuck actuators at their
    values. It is the previous command for the next call's rate bound.

    **Status and mask.** ``"saturated"`` when any bound of the QP is active at
    the solution (range, margin, rate or stuck value, within ``tolerance``),
    else ``"ok"``; ``saturated`` marks those actuators.
    """

    def __init__(
        self,
        thrusters: ThrusterModel,
        backend: str = DEFAULT_BACKEND,
        weights: npt.ArrayLike | None = None,
        slack_weight: npt.ArrayLike = 1e4,
        rate_limit: bool = False,
        dt: float = 0.02,
        fault: FaultMask | Fault | Iterable[Fault] | None = None,
        margin: npt.ArrayLike = 0.0,
        *,
        rate: npt.ArrayLike | None = None,
        lag_gap: float = 20.0,
        tolerance: float = 1e-6,
        fast_path: bool = True,
    ) -> None:
        super().__init__(thrusters)
        self.backend = check_backend(backend)
        th = thrusters
        n = th.n_inputs
        act = th.actuated
        B_a = th.B[act]  # (m_a, n)
        m_a = B_a.shape[0]
        w_f = np.ones(n) if weights is None else _vector("weights", weights, n)
        if not np.all(np.isfinite(w_f) & (w_f > 0.0)):
            raise ParameterError("weights", f"must be finite and > 0, got {w_f}")
        w_s = _vector("slack_weight", slack_weight, m_a)
        if not np.all(np.isfinite(w_s) & (w_s > 0.0)):
            raise ParameterError("slack_weight", f"must be finite and > 0, got {w_s}")
        mg = _vector("margin", margin, n)
        if not np.all(np.isfinite(mg) & (mg >= 0.0)) or np.any(2.0 * mg > th.upper - th.lower):
            raise ParameterError("margin", f"must be >= 0 and at most half the range, got {mg}")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ParameterError("dt", f"must be > 0, got {dt}")
        if not (math.isfinite(tolerance) and tolerance > 0.0):
            raise ParameterError("tolerance", f"must be > 0, got {tolerance}")

        self.weights = w_f
        self.slack_weight = w_s
        self.margin = mg
        self.lower = th.lower + mg  # (n,) the shrunk box [N, N·m]
        self.upper = th.upper - mg
        self.dt = float(dt)
        self.tolerance = float(tolerance)
        self.rate_limit = bool(rate_limit)
        self.rate_bound = self._rate_bound(rate, lag_gap)
        self.B_a = B_a
        SB = w_s[:, None] * B_a  # (m_a, n)
        self.P = 2.0 * (np.diag(w_f) + B_a.T @ SB)  # (n, n)
        self.P = 0.5 * (self.P + self.P.T)
        # Backends that take sparse matrices only get P in CSC once (qpsolvers
        # would convert it, and warn, on every call).
        self._sparse = self.backend in qpsolvers.sparse_solvers and (
            self.backend not in qpsolvers.dense_solvers
        )
        self._P_backend: Any = sparse.csc_matrix(self.P) if self._sparse else self.P
        self._Q = np.zeros((n, th.B.shape[0]))  # q = _Q u_c, (n, 6+n)
        self._Q[:, act] = -2.0 * SB.T
        self._faults = FaultMask()
        self._stuck: tuple[np.ndarray, np.ndarray] | None = None
        self._prev: np.ndarray | None = None
        self._warm: np.ndarray | None = None
        self.fast_path = bool(fast_path) and self.backend == "daqp"
        self._daqp: DaqpBoxModel | None = None
        if self.fast_path:
            self._daqp = DaqpBoxModel(self.P, self.lower, self.upper)
        self.set_faults(fault)

    # --- configuration

    def _rate_bound(self, rate: npt.ArrayLike | None, lag_gap: float) -> np.ndarray:
        th = self.thrusters
        n = th.n_inputs
        if rate is not None:
            r = _vector("rate", rate, n)
            if not np.all(r > 0.0):
                raise ParameterError("rate", f"must be > 0, got {r}")
            return r * self.dt
        if not (math.isfinite(lag_gap) and lag_gap > 0.0):
            raise ParameterError("lag_gap", f"must be > 0, got {lag_gap}")
        delta = np.full(n, np.inf)
        a = 1.0 if th.time_constant == 0.0 else -math.expm1(-self.dt / th.time_constant)
        delta[: th.n_thrusters] = a * lag_gap / th.efficiency
        return delta

    def set_faults(self, faults: FaultMask | Fault | Iterable[Fault] | None) -> None:
        """Stuck actuators from now on (None or empty: none).

        Parameters
        ----------
        faults
            A :class:`FaultMask` or faults. :meth:`allocate` with ``t`` applies
            those started by ``t``; without ``t`` only if none has a start
            time (else :class:`~uvms_opt.exceptions.ParameterError`, field ``t``).
        """
        mask = FaultMask.of(faults)
        mask.check(self.thrusters.n_inputs)
        self._faults = mask
        self._stuck = mask.stuck(self.thrusters.n_inputs, math.inf) if len(mask) else None

    @property
    def faults(self) -> FaultMask:
        """The faults set."""
        return self._faults

    def reset(self, f_prev: npt.ArrayLike | None = None) -> None:
        """Forget the previous command and the warm start.

        Parameters
        ----------
        f_prev
            The command (5+n,) [N, N·m] taken as the previous one by the rate
            bound (e.g. zeros for thrusters at rest); None: no rate bound at the
            next call.
        """
        if f_prev is None:
            self._prev = None
        else:
            prev = np.array(f_prev, dtype=float)
            if prev.shape != (self.thrusters.n_inputs,):
                raise DimensionError("f_prev", (self.thrusters.n_inputs,), prev.shape)
            self._prev = prev
        self._warm = None
        if self.fast_path:
            self._daqp = DaqpBoxModel(self.P, self.lower, self.upper)

    # --- the problem

    def bounds(self, t: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The box (lb, ub), each (5+n,) [N, N·m], of the next call at time ``t`` [s].

        The shrunk range, intersected with the rate bound around the previous
        command, with stuck actuators at their values. ``lb > ub`` where a stuck
        value lies outside the actuator's range (the problem is then infeasible).
        """
        lb, ub, _ = self._box(t)
        return lb, ub

    def _box(self, t: float | None) -> tuple[np.ndarray, np.ndarray, bool]:
        """(lb, ub, any lb > ub); lb, ub are the constant shrunk range when nothing changes them."""
        th = self.thrusters
        lb, ub = self.lower, self.upper
        if self.rate_limit and self._prev is not None:
            lb = np.minimum(np.maximum(lb, self._prev - self.rate_bound), self.upper)
            ub = np.maximum(np.minimum(ub, self._prev + self.rate_bound), self.lower)
        stuck = self._stuck
        if stuck is None:
            return lb, ub, False
        if t is not None or self._faults.timed:  # timed faults without t: ParameterError
            stuck = self._faults.stuck(th.n_inputs, t)
        mask, values = stuck
        if not mask.any():
            return lb, ub, False
        lb, ub = lb.copy(), ub.copy()
        lb[mask] = np.maximum(th.lower[mask], values[mask])
        ub[mask] = np.minimum(th.upper[mask], values[mask])
        return lb, ub, bool(np.any(lb > ub))

    def build_problem(self, u_c: np.ndarray, t: float | None = None) -> qpsolvers.Problem:
        """The QP of the next call, ``min ½FᵀPF + qᵀF`` s.t. ``lb ≤ F ≤ ub``.

        Parameters
        ----------
        u_c
            Generalized-force command (6+n,) [N, N·m]; the roll component is
            not part of the problem.
        t
            Time [s] for the faults; None only without timed faults.
        """
        u = self._check(u_c)
        lb, ub = self.bounds(t)
        return self._problem(self._Q @ u, lb, ub)

    def _problem(self, q: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> qpsolvers.Problem:
        # A variable with lb = ub (a stuck actuator) becomes an equality, its box
        # the actuator's range: quadprog cannot take two opposite inequalities on
        # one variable ("constraints are inconsistent").
        fixed = lb == ub
        if not fixed.any():
            return qpsolvers.Problem(self._P_backend, q, lb=lb, ub=ub)
        th = self.thrusters
        A = np.eye(th.n_inputs)[fixed]
        b = lb[fixed]
        lb, ub = lb.copy(), ub.copy()
        lb[fixed], ub[fixed] = th.lower[fixed], th.upper[fixed]
        if self._sparse:
            return qpsolvers.Problem(self._P_backend, q, A=sparse.csc_matrix(A), b=b, lb=lb, ub=ub)
        return qpsolvers.Problem(self._P_backend, q, A=A, b=b, lb=lb, ub=ub)

    # --- allocation

    def allocate(self, u_c: np.ndarray, t: float | None = None) -> AllocationResult:
        """F_td for the command u_c (6+n,) [N, N·m] at time ``t`` [s] (for the faults).

        Returns
        -------
        AllocationResult
            ``status`` ``"ok"``, ``"saturated"`` (a bound of the QP active),
            the failure (``"infeasible…"``, ``"failed: …"``) with the fallback
            command ``clip(B⁺u_c)``, or ``"invalid input: u_c: …"`` with the
            command zero clipped to the box (see the class notes).
        """
        wrong = dtype_status("u_c", u_c)  # bool, complex, object, str: refused
        if wrong is not None:
            u = self._check(np.full(np.shape(u_c), math.nan), t)
            lb, ub, _ = self._box(t)
            return self._fallback(u, lb, ub, wrong, zero=True)
        u = self._check(u_c, t)
        lb, ub, bad = self._box(t)
        if not float(u @ u) <= _MAX_SQUARED:  # NaN, inf, or |u_c| > MAX_ENTRY
            return self._fallback(u, lb, ub, _invalid_command(u), zero=True)
        if bad:
            which = [int(i) for i in np.flatnonzero(lb > ub)]
            return self._fallback(
                u, lb, ub, f"infeasible: actuator(s) {which} stuck outside their range"
            )
        if self._daqp is not None:
            # u_c is checked above, the box built here and x checked by _finish.
            np.dot(self._Q, u, out=self._daqp.f)
            if lb is self.lower and ub is self.upper:
                x, status = self._daqp.solve(check=False)
            else:
                x, status = self._daqp.solve(lb, ub, check=False)
        else:
            warm = self._warm if self.backend in _WARM_STARTED else None
            res = solve(
                self._problem(self._Q @ u, lb, ub),
                self.backend,
                initvals=warm,
                tolerance=self.tolerance,
            )
            x, status = (res.x, res.status) if res.found else (None, res.status)
        if x is None:
            return self._fallback(u, lb, ub, status)
        th = self.thrusters
        f_td, tau, residual, saturated, viol, count = _finish(
            x, lb, ub, self.tolerance, th.B, u, th.actuated
        )
        if not viol <= self.tolerance:
            return self._fallback(u, lb, ub, "infeasible")
        self._warm = self._prev = f_td
        return AllocationResult(f_td, tau, residual, saturated, "saturated" if count else "ok")

    def _fallback(
        self, u: np.ndarray, lb: np.ndarray, ub: np.ndarray, status: str, zero: bool = False
    ) -> AllocationResult:
        """The failure's command: ``clip(B⁺u_c)`` (``zero``: ``clip(0)``) to the call's box."""
        th = self.thrusters
        ok = lb <= ub
        lo = np.where(ok, lb, self.lower)
        hi = np.where(ok, ub, self.upper)
        raw = np.zeros(th.n_inputs) if zero else th.B_pinv @ u
        f_td = np.clip(raw, lo, hi)
        self._prev = f_td
        self._warm = None
        if self.fast_path:  # drop the working set of a failed solve
            self._daqp = DaqpBoxModel(self.P, self.lower, self.upper)
        tau = th.B @ f_td
        residual = (u - tau) * th.actuated  # NaN where u_c is
        saturated = (f_td <= lo) | (f_td >= hi)
        return AllocationResult(f_td, tau, residual, saturated, status)


def _invalid_command(u: np.ndarray) -> str:
    """The ``"invalid input: u_c: …"`` status of a u_c out of range (``allocate``)."""
    status = entry_status("u_c", u)
    if status is not None:
        return status
    norm = float(np.linalg.norm(u))
    return f"{INVALID_INPUT}: u_c: |u_c| = {norm:.3g} (|u_c| <= {MAX_ENTRY:.0e})"
