"""The context of one planning step, shared by the tasks and limits that build its QPs.

The planner makes one :class:`StepContext` per step; what several tasks and
limits need (M*, n*, the actuator forces as an affine map of ζ, a task's
Jacobian and target) is computed on first use and kept for the step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from ...exceptions import DimensionError
from ...model.uvms import UVMSModel
from .task import Configuration, Task

__all__ = ["ActuatorScaling", "ForceMap", "StepContext", "actuator_scaling"]


class ActuatorScaling(NamedTuple):
    """The actuator forces ``F = B⁺ τ`` relative to their bounds.

    Attributes
    ----------
    B_scaled
        ``diag(1/F_s) B⁺`` (5+n, 6+n), F_s the half range of each input [N, N·m].
    half
        F_s (5+n,) [N, N·m].
    mid
        The middle of each range over F_s (5+n,) (0 for symmetric bounds).
    """

    B_scaled: np.ndarray
    half: np.ndarray
    mid: np.ndarray


def actuator_scaling(model: UVMSModel) -> ActuatorScaling:
    """:class:`ActuatorScaling` of ``model``'s thrusters and joint motors."""
    th = model.thrusters
    half = 0.5 * (th.upper - th.lower)
    return ActuatorScaling(
        np.ascontiguousarray(th.B_pinv / half[:, None]), half, 0.5 * (th.upper + th.lower) / half
    )


class ForceMap(NamedTuple):
    """The actuator forces of the step, affine in ζ: ``F(ζ)/F_s = E ζ + e``.

    ``τ(ζ) = M*(ζ − ζ_prev)/Δt + n*(ξ, ζ_prev) − δ̂`` mapped by ``diag(1/F_s) B⁺``.

    Attributes
    ----------
    E
        (5+n, n_v) [per m/s, rad/s]: the columns of the step's variables.
    e
        (5+n,): the scaled force at ζ = 0.
    hold
        (5+n,): the scaled force at ζ = ζ_prev, ``diag(1/F_s) B⁺ (n* − δ̂)``.
    """

    E: np.ndarray
    e: np.ndarray
    hold: np.ndarray


@njit(cache=True)
def _force_map(
    index: np.ndarray,
    M: np.ndarray,
    bias: np.ndarray,
    zeta_prev: np.ndarray,
    delta: np.ndarray,
    b_scaled: np.ndarray,
    dt: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """E = B_s M[:, index]/Δt (m, n_v), e = B_s (n − δ̂ − M ζ_prev/Δt), hold = B_s (n − δ̂)."""
    c_vec = bias - delta - M @ zeta_prev / dt
    n = index.shape[0]
    m_sel = np.empty((M.shape[0], n))
    for i in range(n):
        m_sel[:, i] = M[:, index[i]] / dt
    return b_scaled @ m_sel, b_scaled @ c_vec, b_scaled @ (bias - delta)


class StepContext:
    """What the tasks and limits of one planning step [t, t + Δt] are built from.

    Parameters
    ----------
    model
        The nominal UVMS (kinematics, M*, n*, B⁺, bounds).
    conf
        The configuration planned from.
    t
        Time [s].
    dt
        Planning period Δt [s].
    zeta_prev
        Velocity at the start of the step (6+n,) [m/s, rad/s].
    delta_hat
        Disturbance estimate δ̂ (6+n,) [N, N·m] (zero offline).
    variables
        The coordinates of ζ that are decision variables (n_v,), ascending;
        the others are held at zero over the step.
    scaling
        The model's :class:`ActuatorScaling` (computed on first use if None).
    """

    __slots__ = (
        "_M",
        "_cache",
        "_forces",
        "_n",
        "_scaling",
        "conf",
        "delta_hat",
        "dt",
        "model",
        "t",
        "variables",
        "zeta_prev",
    )  # fmt: skip

    def __init__(
        self,
        model: UVMSModel,
        conf: Configuration,
        t: float,
        dt: float,
        zeta_prev: np.ndarray,
        delta_hat: np.ndarray,
        variables: np.ndarray,
        scaling: ActuatorScaling | None = None,
    ) -> None:
        self.model = model
        self.conf = conf
        self.t = t
        self.dt = dt
        self.zeta_prev = zeta_prev
        self.delta_hat = delta_hat
        self.variables = variables
        self._scaling = scaling
        self._M: np.ndarray | None = None
        self._n: np.ndarray | None = None
        self._forces: ForceMap | None = None
        self._cache: dict[Any, Any] = {}

    @classmethod
    def of(
        cls,
        model: UVMSModel,
        xi: np.ndarray,
        t: float,
        dt: float,
        zeta_prev: np.ndarray | None = None,
        delta_hat: np.ndarray | None = None,
        variables: np.ndarray | None = None,
    ) -> StepContext:
        """A context at ξ (6+n,): ζ_prev and δ̂ default to zero, the variables to the actuated."""
        size = model.n_dof
        xi = np.asarray(xi, dtype=float)
        if xi.shape != (size,):
            raise DimensionError("xi", (size,), xi.shape)
        zp = np.zeros(size) if zeta_prev is None else np.asarray(zeta_prev, dtype=float)
        dh = np.zeros(size) if delta_hat is None else np.asarray(delta_hat, dtype=float)
        for name, v in (("zeta_prev", zp), ("delta_hat", dh)):
            if v.shape != (size,):
                raise DimensionError(name, (size,), v.shape)
        var = np.flatnonzero(model.thrusters.actuated) if variables is None else variables
        return cls(model, Configuration.of(model, xi), float(t), float(dt), zp, dh, var)

    @property
    def xi(self) -> np.ndarray:
        """ξ (6+n,) of the configuration."""
        return self.conf.xi

    @property
    def size(self) -> int:
        """6+n, the size of ζ."""
        return int(self.conf.xi.shape[0])

    @property
    def mass_matrix(self) -> np.ndarray:
        """M*(ξ) (6+n, 6+n), computed once per step."""
        if self._M is None:
            self._M = self.model.mass_matrix(self.conf.xi)
        return self._M

    @property
    def bias_forces(self) -> np.ndarray:
        """n*(ξ, ζ_prev) (6+n,) [N, N·m]: Coriolis, damping and restoring forces."""
        if self._n is None:
            self._n = self.model.bias_forces(self.conf.xi, self.zeta_prev)
        return self._n

    @property
    def scaling(self) -> ActuatorScaling:
        """The model's actuator bounds as :class:`ActuatorScaling`."""
        if self._scaling is None:
            self._scaling = actuator_scaling(self.model)
        return self._scaling

    @property
    def has_forces(self) -> bool:
        """Whether :meth:`forces` has been computed (or kept) for this step."""
        return self._forces is not None

    def keep_forces(self, forces: ForceMap) -> None:
        """Keep ``forces`` as this step's :meth:`forces`.

        For a limit that computes the force map together with its rows in one
        compiled call (:class:`~uvms_opt.planning.limits.ActuatorLimit`); it
        must equal what :meth:`forces` computes.
        """
        self._forces = forces

    def forces(self) -> ForceMap:
        """The step's actuator forces as the affine map :class:`ForceMap` of ζ (computed once)."""
        if self._forces is None:
            E, e, hold = _force_map(self.variables, self.mass_matrix, self.bias_forces,
                                    self.zeta_prev, self.delta_hat, self.scaling.B_scaled,
                                    self.dt)  # fmt: skip
            self._forces = ForceMap(E, e, hold)
        return self._forces

    def jacobian(self, task: Task) -> np.ndarray:
        """``task.compute_jacobian(conf)`` (k, 6+n), computed once per step."""
        key = ("jacobian", id(task))
        value = self._cache.get(key)
        if value is None:
            value = self._cache[key] = task.compute_jacobian(self.conf)
        return value

    def target(self, task: Task) -> np.ndarray:
        """``task.compute_target(conf, t, Δt)`` (k,), computed once per step."""
        key = ("target", id(task))
        value = self._cache.get(key)
        if value is None:
            value = self._cache[key] = task.compute_target(self.conf, self.t, self.dt)
        return value

    def cached(self, key: Any, compute: Callable[[], Any]) -> Any:
        """``compute()`` on the first call with ``key`` in this step, the kept value after.

        For what a task and a limit share (the holding task's force rate and
        the actuator rows that carry it).
        """
        if key not in self._cache:
            self._cache[key] = compute()
        return self._cache[key]
