"""Tasks of the redundancy resolution, (6)–(7) and (39), as objects.

A task asks the velocity ζ to satisfy ``J ζ = v`` with a task Jacobian J and a
target velocity ``v = feedforward − K e`` (closed-loop inverse kinematics).
The closed-form resolvers (:mod:`.closed_form`) and the hierarchical QP take
the same task objects.

Every task works on a :class:`Configuration`, the kinematics of one planned
state computed once and shared by all tasks of a step.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit

from ..exceptions import DimensionError
from ..model.kinematics import task_jacobian
from ..model.rotations import attitude_error
from ..model.uvms import UVMSModel
from ..validation import gain_vector
from .schedules import AlphaSchedule
from .trajectories import Trajectory, TrajectoryPoint

__all__ = [
    "Configuration",
    "CoordinationTask",
    "EndEffectorTask",
    "SelfMotionTask",
    "Task",
    "coordination_matrix",
]


@dataclass(frozen=True, eq=False)
class Configuration:
    """Kinematics of one state of the UVMS.

    Attributes
    ----------
    xi
        Generalized position (6+n,).
    rotation
        End-effector rotation R_E (3, 3), end-effector to NED.
    position
        End-effector position p_E in NED (3,) [m].
    jacobian
        J of (1) (6, 6+n).
    """

    xi: np.ndarray
    rotation: np.ndarray
    position: np.ndarray
    jacobian: np.ndarray

    @classmethod
    def of(cls, model: UVMSModel, xi: np.ndarray) -> Configuration:
        """Compute the configuration of ``xi`` with ``model``."""
        rotation, position, jacobian = model.pose_and_jacobian(xi)
        return cls(np.asarray(xi, dtype=float), rotation, position, jacobian)


class Task(ABC):
    """A velocity task ``J(ξ) ζ = feedforward(t) − K e(ξ, t)``.

    Attributes
    ----------
    gain
        Diagonal of the error gain K, shape (k,) [1/s].
    """

    gain: np.ndarray

    @property
    def dim(self) -> int:
        """Task dimension k."""
        return int(self.gain.shape[0])

    @abstractmethod
    def compute_error(self, conf: Configuration, t: float) -> np.ndarray:
        """Task error e (k,) at time t [s]."""

    @abstractmethod
    def compute_jacobian(self, conf: Configuration) -> np.ndarray:
        """Task Jacobian J (k, 6+n) with ė = J ζ − feedforward."""

    @abstractmethod
    def compute_feedforward(self, t: float, dt: float) -> np.ndarray:
        """Desired task velocity (k,) over the step [t, t + dt].

        ``dt = 0`` gives the instantaneous rate; ``dt > 0`` the secant rate
        ``(x_d(t + dt) − x_d(t)) / dt`` of the position-level part, so a
        discrete planner lands on the reference rather than lagging it.
        """

    def compute_target(self, conf: Configuration, t: float, dt: float = 0.0) -> np.ndarray:
        """Target velocity v = feedforward − K e, shape (k,)."""
        return self.compute_feedforward(t, dt) - self.gain * self.compute_error(conf, t)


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
    """

    def __init__(self, trajectory: Trajectory, gain: object = (4, 4, 4, 6, 6, 6)) -> None:
        self.trajectory = trajectory
        self.gain = gain_vector(gain, 6, "K_f")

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
    angles wrapped to (−π, π]; J = J_s (SPEC §6).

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
    """

    def __init__(
        self,
        trajectory: Trajectory,
        matrix: np.ndarray,
        eta_s0: np.ndarray,
        gain: object = 25.0,
    ) -> None:
        self.trajectory = trajectory
        self.matrix = np.asarray(matrix, dtype=float)
        if self.matrix.shape != (5, 3):
            raise DimensionError("coordination matrix", (5, 3), self.matrix.shape)
        self.eta_s0 = np.asarray(eta_s0, dtype=float)
        if self.eta_s0.shape != (5,):
            raise DimensionError("eta_s0", (5,), self.eta_s0.shape)
        self.gain = gain_vector(gain, 5, "K_s")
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


class SelfMotionTask:
    """The self-motion term ``−α(t) K_ζ ζ`` of (7): damps the velocity in the null space.

    It is the gradient of ``−½ α ζᵀ K_ζ ζ``; the closed form resolves it
    implicitly (SPEC §6), a QP uses it as a weighted regularization.

    Parameters
    ----------
    K_zeta
        Diagonal (6+n,) ≥ 0 (Table 5).
    schedule
        α(t) of (8).
    """

    def __init__(self, K_zeta: object, schedule: AlphaSchedule) -> None:
        k = np.asarray(K_zeta, dtype=float)
        if k.ndim != 1:
            raise DimensionError("K_zeta", (9,), k.shape)
        self.K_zeta = gain_vector(k, k.shape[0], "K_zeta")
        self.schedule = schedule

    def damping(self, t: float) -> np.ndarray:
        """α(t) K_ζ, the diagonal (6+n,) of the damping at time t [s]."""
        return float(self.schedule(t)) * self.K_zeta
