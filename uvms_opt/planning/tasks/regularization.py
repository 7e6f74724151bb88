"""The lowest level of the shipped HQP stacks: the velocity in the motion-distribution metric."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...exceptions import DimensionError, ParameterError
from ..closed_form import paper_motion_distribution
from .self_motion import SelfMotionTask
from .task import Objective, QPTask

if TYPE_CHECKING:
    from .step import StepContext

__all__ = ["MetricFactor", "RegularizationTask", "default_metric"]


def default_metric() -> np.ndarray:
    """diag(W) (9, 9) of the printed (40): the metric of the shipped c1 and c2 HQP stacks.

    The printed W is not symmetric and its symmetric part is indefinite, so its
    diagonal is the metric (docs/model.md §8); :func:`~uvms_opt.planning.hqp.hqp_metric`
    gives it for a planner configuration.
    """
    return np.diag(np.diag(paper_motion_distribution()))


class MetricFactor:
    r"""The factor ``R_Q`` of an SPD metric Q on the planner's variables, ``R_Qᵀ R_Q = Q_vv``.

    ``‖ζ‖²_Q`` over the variables v is ``‖R_Q ζ_v‖²`` with R_Q the upper
    Cholesky factor of ``Q[v, v]`` (not a block of the factor of Q). The factor
    is computed once per set of variables; its rows are over the variables.

    Parameters
    ----------
    metric
        Q (6+n, 6+n), symmetric (to 1e-12) and positive definite.
    """

    def __init__(self, metric: object) -> None:
        q = np.asarray(metric, dtype=float)
        if q.ndim != 2 or q.shape[0] != q.shape[1]:
            raise ParameterError("metric", f"expected a square (6+n, 6+n) matrix, got {q.shape}")
        if not np.allclose(q, q.T, rtol=0.0, atol=1e-12):
            raise ParameterError("metric", "the HQP metric must be symmetric")
        try:
            np.linalg.cholesky(q)
        except np.linalg.LinAlgError as exc:
            raise ParameterError("metric", "the HQP metric must be positive definite") from exc
        self.metric = q
        self._variables: np.ndarray | None = None
        self._r = np.zeros((0, 0))
        self._k_zeta: np.ndarray | None = None
        self._stacked = np.zeros((0, 0))

    def factor(self, variables: np.ndarray) -> np.ndarray:
        """R_Q (n_v, n_v) on the variables."""
        if self._variables is not variables:
            if self._variables is None or not np.array_equal(self._variables, variables):
                if variables.max(initial=-1) >= self.metric.shape[0]:
                    raise DimensionError("metric", (variables.max() + 1,) * 2, self.metric.shape)
                q_a = self.metric[np.ix_(variables, variables)]
                self._r = np.linalg.cholesky(q_a).T  # R_Qᵀ R_Q = Q on the variables
                self._k_zeta = None
            self._variables = variables
        return self._r

    def damped(self, variables: np.ndarray, k_zeta: np.ndarray, sqrt_alpha: float) -> np.ndarray:
        r"""``[R_Q; √α R_Q K_ζ^{1/2}]`` (2 n_v, n_v): ``‖ζ‖²_Q + α ζᵀK½QK½ζ`` on the variables."""
        r = self._r if self._variables is variables else self.factor(variables)
        if self._k_zeta is not k_zeta:
            r_k = r * np.sqrt(k_zeta[variables])[None, :]  # R_Q K^{1/2}
            self._stacked = np.ascontiguousarray(np.concatenate((r, r_k)))
            self._k_zeta = k_zeta
        out = self._stacked * sqrt_alpha  # the lower rows; the upper ones copied back
        n = variables.shape[0]
        out[:n] = self._stacked[:n]
        return out


class RegularizationTask(QPTask):
    r"""``‖ζ‖²_Q + α(t) ‖ζ‖²_{K½QK½} + w_e ‖F(ζ)/F_s‖²``: what is left free, at least velocity.

    Q the SPD motion-distribution metric (:func:`~uvms_opt.planning.hqp.hqp_metric`),
    α(t) K_ζ the self-motion damping of c1 (7), and, with ``effort_weight``
    w_e > 0, the step's actuator forces relative to their bounds
    (:meth:`~.step.StepContext.forces`). Rows ``A = [R_Q; √α R_Q K_ζ^{1/2};
    √w_e E]``, ``b = [0; 0; −√w_e e]``.

    Parameters
    ----------
    metric
        Q (6+n, 6+n), symmetric positive definite; default :func:`default_metric`
        (the metric :func:`~uvms_opt.planning.hqp.build_hqp_planner` uses for c1 and c2).
    self_motion
        The self-motion term of (7) (c1), or None.
    effort_weight
        w_e ≥ 0 (0: no effort rows).
    """

    name = "regularization"

    def __init__(
        self,
        metric: object = None,
        self_motion: SelfMotionTask | None = None,
        effort_weight: float = 0.0,
    ) -> None:
        if not effort_weight >= 0.0:
            raise ParameterError("effort_weight", f"must be >= 0, got {effort_weight}")
        self.metric = MetricFactor(default_metric() if metric is None else metric)
        self.self_motion = self_motion
        self.effort_weight = float(effort_weight)

    def compute_qp_objective(self, step: StepContext) -> Objective:
        """The rows ``[R_Q; √α R_Q K½; √w_e E]`` on the variables and ``[0; 0; −√w_e e]``."""
        v = step.variables
        if self.self_motion is not None:
            sqrt_alpha = np.sqrt(float(self.self_motion.schedule(step.t)))
            a = self.metric.damped(v, self.self_motion.K_zeta, sqrt_alpha)
        else:
            a = self.metric.factor(v)
        b = np.zeros(a.shape[0])
        if self.effort_weight > 0.0:
            w = np.sqrt(self.effort_weight)
            f = step.forces()
            a = np.concatenate((a, w * f.E))
            b = np.concatenate((b, -w * f.e))
        return Objective(a, b, True)
