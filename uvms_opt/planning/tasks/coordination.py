"""The secondary task of (39): attitude and q1, q2 coordinated with the path.

Also its closed-form-equivalent form for the hierarchical QP,
``‖ζ − J_s^+ v_s‖²_Q``, which reproduces (41) and (7) (docs/model.md §8).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numba import njit

from ...exceptions import DimensionError
from ...model.kinematics import task_jacobian
from ...validation import gain_vector
from ..closed_form import RCOND
from ..trajectories import Trajectory
from .end_effector import _reference
from .regularization import MetricFactor, default_metric
from .self_motion import SelfMotionTask
from .task import Configuration, Objective, QPTask, Task

if TYPE_CHECKING:
    from .step import StepContext

__all__ = ["ClosedFormCoordinationTask", "CoordinationTask", "coordination_matrix"]


def coordination_matrix(alpha1: float, alpha2: float, alpha3: float, alpha4: float) -> np.ndarray:
    """The (5, 3) matrix of (39): η̇_sd = A ṗ_Ed for η_s = [φ, θ, ψ, q1, q2].

    ``A = [[0, 0, 0], [0, 0, −α1], [0, α2, 0], [0, −α3, 0], [0, 0, −α4]]``.
    """
    return np.array(
        [
            [0.0, 0.0, 0.0],
            [0.0, 0.0, -alpha1],
            [0.0, alpha2, 0.0],
            [0.0, -alpha3, 0.0],
            [0.0, 0.0, -alpha4],
        ]
    )


class CoordinationTask(Task):
    """The secondary task of (39): attitude and q1, q2 coordinated with the path.

    ``η_s = [φ, θ, ψ, q1, q2]``, ``η_sd(t) = η_s(0) + A (p_Ed(t) − p_Ed(0))``
    (the integral of (39) from the initial values), ``e_s = η_s − η_sd`` with
    angles wrapped to (−π, π]; J = J_s (docs/model.md §8).

    Parameters
    ----------
    trajectory
        The end-effector reference whose linear rate drives the task.
    matrix
        A (5, 3), see :func:`coordination_matrix`.
    eta_s0
        Initial η_s (5,) [rad].
    gain
        K_s diagonal (5,) or a scalar [1/s]; the paper: 25.
    weight
        Row weights in the QP objective (:class:`~.task.QPTask`), default none.
    """

    name = "coordination"

    def __init__(
        self,
        trajectory: Trajectory,
        matrix: np.ndarray,
        eta_s0: np.ndarray,
        gain: object = 25.0,
        weight: object = None,
    ) -> None:
        self.trajectory = trajectory
        self.matrix = np.asarray(matrix, dtype=float)
        if self.matrix.shape != (5, 3):
            raise DimensionError("coordination matrix", (5, 3), self.matrix.shape)
        self.eta_s0 = np.asarray(eta_s0, dtype=float)
        if self.eta_s0.shape != (5,):
            raise DimensionError("eta_s0", (5,), self.eta_s0.shape)
        self.gain = gain_vector(gain, 5, "K_s")
        self.set_weight(weight)
        self._p0 = trajectory.evaluate(0.0).position.copy()

    def desired(self, t: float) -> np.ndarray:
        """η_sd(t) (5,) [rad]."""
        return self.eta_s0 + self.matrix @ (_reference(self.trajectory, t).position - self._p0)

    def compute_error(self, conf: Configuration, t: float) -> np.ndarray:  # noqa: D102
        eta_s = np.concatenate([conf.xi[3:6], conf.xi[6:8]])
        e = eta_s - self.desired(t)
        return np.mod(e + np.pi, 2.0 * np.pi) - np.pi

    def compute_jacobian(self, conf: Configuration) -> np.ndarray:  # noqa: D102
        return task_jacobian(conf.xi, 2)

    def compute_target(self, conf: Configuration, t: float, dt: float = 0.0) -> np.ndarray:
        """``compute_feedforward(t, dt) − K e_s`` in one compiled call (the planners' hot path).

        It does not call :meth:`compute_error` or :meth:`compute_feedforward`: a
        subclass that changes either must override this too.
        """
        ref = _reference(self.trajectory, t)
        nxt = _reference(self.trajectory, t + dt).position if dt > 0.0 else ref.position
        return _coordination_target(conf.xi, self.eta_s0, self.matrix, self._p0, ref.position,
                                    ref.velocity, nxt, self.gain, dt)  # fmt: skip

    def compute_feedforward(self, t: float, dt: float) -> np.ndarray:  # noqa: D102
        if dt <= 0.0:
            return self.matrix @ _reference(self.trajectory, t).velocity[:3]
        return (
            self.matrix
            @ (
                _reference(self.trajectory, t + dt).position
                - _reference(self.trajectory, t).position
            )
            / dt
        )


@njit(cache=True)
def _coordination_target(
    xi: np.ndarray,
    eta_s0: np.ndarray,
    matrix: np.ndarray,
    p0: np.ndarray,
    p_d: np.ndarray,
    v_d: np.ndarray,
    p_next: np.ndarray,
    gain: np.ndarray,
    dt: float,
) -> np.ndarray:
    """A ṗ_Ed (or A times the secant) − K_s wrap(η_s − η_s0 − A(p_d − p0)) (5,)."""
    out = np.empty(5)
    for r in range(5):
        ff = 0.0
        shift = 0.0
        for c in range(3):
            rate = (p_next[c] - p_d[c]) / dt if dt > 0.0 else v_d[c]
            ff += matrix[r, c] * rate
            shift += matrix[r, c] * (p_d[c] - p0[c])
        eta = xi[3 + r]  # η_s = [φ, θ, ψ, q1, q2] = ξ[3:8]
        e = np.mod(eta - eta_s0[r] - shift + np.pi, 2.0 * np.pi) - np.pi
        out[r] = ff - gain[r] * e
    return out


try:  # the gufunc behind np.linalg.svd, without its per-call error-state context
    from numpy.linalg import _umath_linalg

    _SVD: Any = _umath_linalg.svd_s
except (ImportError, AttributeError):  # pragma: no cover - another numpy
    _SVD = None


def pinv(a: np.ndarray) -> np.ndarray:
    """``np.linalg.pinv(a, rcond=RCOND)`` for a real (k, m) ``a``, bit for bit, at half its cost.

    The same thin SVD (LAPACK gesdd), cut and products as numpy's pinv,
    without its generic preparation and error-state context (most of its
    time at these sizes). Entries that are not numbers (or an SVD that does
    not converge) go to numpy's pinv, which raises its ``LinAlgError``.
    """
    if (_SVD is None or a.dtype != np.float64 or a.ndim != 2 or a.size == 0
            or not math.isfinite(np.add.reduce(a, axis=None))):  # fmt: skip
        return np.linalg.pinv(a, rcond=RCOND)
    u, s, vt = _SVD(a, signature="d->ddd")
    if not math.isfinite(s[0]):
        return np.linalg.pinv(a, rcond=RCOND)
    large = s > RCOND * s[0]  # s descending: s[0] is amax(s)
    s = np.divide(1.0, s, where=large, out=s)
    s[~large] = 0.0
    return np.matmul(vt.T, np.multiply(s[:, None], u.T))


class ClosedFormCoordinationTask(QPTask):
    r"""The coordination task in the form that reproduces the closed form: ``‖ζ − J_s^+ v_s‖²_Q``.

    (41) is ``argmin_{J ζ = v_E} ‖ζ − J_s^+ v_s‖²_Q`` for a symmetric positive
    definite Q = W, and (7) adds ``α ζᵀ K½QK½ ζ`` (exact for diagonal Q);
    docs/model.md §8. J_s^+ is the pseudo-inverse of J_s on the planner's
    variables (relative cut :data:`~uvms_opt.planning.closed_form.RCOND`).
    Rows ``A = [R_Q; √α R_Q K_ζ^{1/2}]``, ``b = [R_Q J_s^+ v_s; 0]``.

    Parameters
    ----------
    coordination
        The coordination task of (39).
    metric
        Q (6+n, 6+n), symmetric positive definite; default
        :func:`~.regularization.default_metric`.
    self_motion
        The self-motion term of (7) (c1), or None (c2).
    """

    name = "coordination"

    def __init__(
        self,
        coordination: CoordinationTask,
        metric: object = None,
        self_motion: SelfMotionTask | None = None,
    ) -> None:
        self.coordination = coordination
        self.metric = MetricFactor(default_metric() if metric is None else metric)
        self.self_motion = self_motion

    def compute_qp_objective(self, step: StepContext) -> Objective:
        """``[R_Q; √α R_Q K½] ζ ≈ [R_Q J_s^+ v_s; 0]`` on the variables."""
        v = step.variables
        j_s = step.jacobian(self.coordination).T.take(v, 0).T  # [:, v], the same copy
        v_s = step.target(self.coordination)
        zeta_s = pinv(j_s) @ v_s
        r_q = self.metric.factor(v)
        b = r_q @ zeta_s
        if self.self_motion is None:
            return Objective(r_q, b, True)
        sqrt_alpha = np.sqrt(float(self.self_motion.schedule(step.t)))
        a = self.metric.damped(v, self.self_motion.K_zeta, sqrt_alpha)
        return Objective(a, np.concatenate((b, np.zeros(v.shape[0]))), True)
