"""The primary task of (6)–(7): the end-effector pose follows a trajectory."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numba import njit

from ...model.rotations import attitude_error
from ...validation import gain_vector
from ..trajectories import Trajectory, TrajectoryPoint
from .task import Configuration, Task

__all__ = ["EndEffectorTask"]


@lru_cache(maxsize=16)
def _reference(trajectory: Trajectory, t: float) -> TrajectoryPoint:
    """x_Ed(t), memoized: the tasks of one planning step ask for the same few times."""
    return trajectory.evaluate(t)


class EndEffectorTask(Task):
    """The primary task of (6)–(7): the end-effector pose follows a trajectory.

    ``e_E = [p_E − p_Ed; 2 vec q(R_E R_Edᵀ)]`` (position [m], attitude ≈ rotation
    vector [rad], both in NED); J is the J of (1); feedforward ẋ_Ed.

    Parameters
    ----------
    trajectory
        The reference x_Ed(t).
    gain
        K_f diagonal (6,) [1/s]; the paper: (4, 4, 4, 6, 6, 6).
    weight
        Row weights in the QP objective (:class:`~.task.QPTask`), default none.
    """

    name = "end_effector"

    def __init__(
        self, trajectory: Trajectory, gain: object = (4, 4, 4, 6, 6, 6), weight: object = None
    ) -> None:
        self.trajectory = trajectory
        self.gain = gain_vector(gain, 6, "K_f")
        self.set_weight(weight)

    def compute_error(self, conf: Configuration, t: float) -> np.ndarray:  # noqa: D102
        ref = _reference(self.trajectory, t)
        e = np.empty(6)
        e[:3] = conf.position - ref.position
        e[3:] = attitude_error(conf.rotation, ref.rotation)
        return e

    def compute_jacobian(self, conf: Configuration) -> np.ndarray:  # noqa: D102
        return conf.jacobian

    def compute_feedforward(self, t: float, dt: float) -> np.ndarray:  # noqa: D102
        ref = _reference(self.trajectory, t)
        if dt <= 0.0:
            return ref.velocity
        ff = ref.velocity.copy()
        ff[:3] = (_reference(self.trajectory, t + dt).position - ref.position) / dt
        return ff

    def compute_target(self, conf: Configuration, t: float, dt: float = 0.0) -> np.ndarray:
        """``compute_feedforward(t, dt) − K e`` in one compiled call (the planners' hot path).

        It does not call :meth:`compute_error` or :meth:`compute_feedforward`: a
        subclass that changes either must override this too.
        """
        ref = _reference(self.trajectory, t)
        nxt = _reference(self.trajectory, t + dt).position if dt > 0.0 else ref.position
        return _ee_target(conf.position, conf.rotation, ref.position, ref.rotation,
                          ref.velocity, nxt, self.gain, dt)  # fmt: skip


@njit(cache=True)
def _ee_target(
    p: np.ndarray,
    rot: np.ndarray,
    p_d: np.ndarray,
    rot_d: np.ndarray,
    v_d: np.ndarray,
    p_next: np.ndarray,
    gain: np.ndarray,
    dt: float,
) -> np.ndarray:
    """[ṗ_Ed or the secant (p_next − p_d)/dt; ω_Ed] − K [p − p_d; 2 vec q(R R_dᵀ)] (6,)."""
    e_rot = attitude_error(rot, rot_d)
    out = np.empty(6)
    for i in range(3):
        ff = (p_next[i] - p_d[i]) / dt if dt > 0.0 else v_d[i]
        out[i] = ff - gain[i] * (p[i] - p_d[i])
        out[3 + i] = v_d[3 + i] - gain[3 + i] * e_rot[i]
    return out
