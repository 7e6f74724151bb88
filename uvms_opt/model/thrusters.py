"""Actuation: thruster configuration B_v, B of (5), saturation and thruster lag.

``τ = B F_td`` with ``F_td = [T (5); τ_m (n)]`` and
``B = blockdiag(B_v, I_n)`` ((6+n) × (5+n)); roll is not actuated (row 3 of
B_v is zero, the "5-DOF" vehicle). Delivered thrust follows the saturated
command through a first-order lag with efficiency (docs/model.md §4, §11); joint torques
are delivered as saturated.
"""

from __future__ import annotations

import math

import numpy as np

from ..exceptions import DimensionError, ParameterError
from .parameters import UVMSParameters

__all__ = ["ThrusterModel", "thruster_matrix"]


def thruster_matrix(r: np.ndarray) -> np.ndarray:
    """B_v (6, 5) of Appendix A for lever arms r = (r1, …, r5) [m].

    Thrusters 1, 2 push along x with yaw arms +r1, −r2; 3, 4 along z with
    pitch arms +r3, −r4; 5 along y with yaw arm r5.
    """
    r1, r2, r3, r4, r5 = (float(x) for x in r)
    return np.array(
        [
            [1.0, 1.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 1.0],
            [0.0, 0.0, 1.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, r3, -r4, 0.0],
            [r1, -r2, 0.0, 0.0, r5],
        ]
    )


class ThrusterModel:
    """Thrusters and joint motors of a UVMS.

    Attributes
    ----------
    B_v
        Thruster configuration (6, 5).
    B
        Thruster-actuator configuration (6+n, 5+n).
    B_pinv
        ``blockdiag(pinv(B_v), I_n)`` (5+n, 6+n), the allocation of (32).
    lower, upper
        Bounds of F_td (5+n,) [N, N·m].
    actuated
        Boolean mask (6+n,) of the generalized coordinates B can drive.
    """

    def __init__(self, params: UVMSParameters) -> None:
        t = params.thrusters
        n = params.manipulator.n_joints
        self.n_thrusters = 5
        self.n_joints = n
        self.time_constant = t.time_constant
        self.efficiency = t.efficiency
        self.B_v = thruster_matrix(t.r)
        self.B = np.zeros((6 + n, 5 + n))
        self.B[:6, :5] = self.B_v
        self.B[6:, 5:] = np.eye(n)
        self.B_pinv = np.zeros((5 + n, 6 + n))
        self.B_pinv[:5, :6] = np.linalg.pinv(self.B_v)
        self.B_pinv[5:, 6:] = np.eye(n)
        limit = np.concatenate(
            [np.full(5, t.max_thrust), np.full(n, params.manipulator.max_torque)]
        )
        self.upper = limit
        self.lower = -limit
        self.actuated = np.abs(self.B).sum(axis=1) > 0.0

    @property
    def n_inputs(self) -> int:
        """Size 5 + n of F_td."""
        return self.n_thrusters + self.n_joints

    def generalized_force(self, f_td: np.ndarray) -> np.ndarray:
        """τ = B F_td, shape (6+n,)."""
        return self.B @ self._check(f_td)

    def saturate(self, f_td: np.ndarray) -> np.ndarray:
        """F_td clipped to its bounds, shape (5+n,)."""
        return np.clip(self._check(f_td), self.lower, self.upper)

    def lag_step(self, delivered: np.ndarray, commanded: np.ndarray, dt: float) -> np.ndarray:
        """Delivered F_td after ``dt`` [s] of a held command (exact first-order step).

        Thrusters: ``T' = T + (1 − e^{−dt/T_c}) (η sat(T_cmd) − T)``; joints
        deliver ``sat(τ_cmd)`` at once.
        """
        if not dt > 0.0:
            raise ParameterError("dt", f"must be > 0, got {dt}")
        target = self.saturate(commanded)
        out = target.copy()
        k = 1.0 if self.time_constant == 0.0 else 1.0 - math.exp(-dt / self.time_constant)
        d = self._check(delivered)
        out[:5] = d[:5] + k * (self.efficiency * target[:5] - d[:5])
        return out

    def _check(self, f_td: np.ndarray) -> np.ndarray:
        a = np.asarray(f_td, dtype=float)
        if a.shape != (self.n_inputs,):
            raise DimensionError("f_td", (self.n_inputs,), a.shape)
        return a
