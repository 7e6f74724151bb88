"""The controller contract: one generalized-force command per control period.

A controller maps the state estimate and the planned reference at time t to
a generalized-force command u_c (6+n,); an allocator (:mod:`uvms_opt.allocation`)
turns it into actuator commands. The generalized force actually applied over
the previous period (after allocation and saturation) is passed back in, since
a disturbance estimator must know what was applied, not what was asked for
(docs/model.md §9).

What a loop must respect (:meth:`uvms_opt.sim.Method.run` does):

* one :meth:`Controller.compute` per control period, in time order, at
  t_k = k·dt (IDC keeps the previous sample);
* ``tau_prev``: the allocator's ``tau`` of the period before, zeros at k = 0;
* the :class:`Reference` of sample k: the planner's ξ_d, ζ_d, ζ̇_d with
  the end-effector reference p_Ed, R_Ed, ẋ_Ed, ẍ_Ed of the trajectory at t_k
  (:class:`uvms_opt.sim.ReferenceSamples`);
* a controller whose :attr:`Controller.needs` holds ``"disturbance
  estimate"`` reads ``estimate.disturbance``: its estimator must carry one.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from ..estimation.base import StateEstimate

__all__ = ["ControlOutput", "Controller", "Reference"]


@dataclass(frozen=True, eq=False)
class Reference:
    """The planned motion at one instant.

    Attributes
    ----------
    xi, zeta, zeta_dot
        ξ_d, ζ_d, ζ̇_d (6+n,) from the planner.
    ee_position
        End-effector reference p_Ed in NED (3,) [m].
    ee_rotation
        End-effector reference R_Ed (3, 3), end-effector to NED.
    ee_velocity, ee_acceleration
        ẋ_Ed = [ṗ_Ed; ω_Ed] and ẍ_Ed (6,) in NED [m/s, rad/s; m/s², rad/s²],
        needed by laws that command the end-effector's acceleration (None:
        not given).
    """

    xi: np.ndarray
    zeta: np.ndarray
    zeta_dot: np.ndarray
    ee_position: np.ndarray
    ee_rotation: np.ndarray
    ee_velocity: np.ndarray | None = None
    ee_acceleration: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class ControlOutput:
    """What a controller computed in one period.

    Attributes
    ----------
    u_c
        The command to allocate (6+n,) [N, N·m].
    u
        The tracking law before compensation (6+n,) [N, N·m].
    delta_hat
        Lumped-disturbance estimate (6+n,) [N, N·m] (IDC or EKF).
    u_fuzzy
        Fuzzy compensation ``ρ δ̂ + ε`` (6+n,), zero without it.
    e, e_dot
        Joint-space error e and ė (6+n,) [m, rad; m/s, rad/s] of (16)–(17).
    e_E
        End-effector error (6,) [m, rad] of (18)–(19).
    """

    u_c: np.ndarray
    u: np.ndarray
    delta_hat: np.ndarray
    u_fuzzy: np.ndarray
    e: np.ndarray
    e_dot: np.ndarray
    e_E: np.ndarray


class Controller(ABC):
    """A tracking controller sampled at the period ``dt`` [s].

    Attributes
    ----------
    dt
        Control period [s].
    needs
        What it needs from the rest of the loop (``("disturbance estimate",)``:
        an estimator with a lumped-disturbance state); empty by default.
    """

    dt: float
    needs: tuple[str, ...] = ()

    @abstractmethod
    def reset(self) -> None:
        """Forget the internal state (filters, previous samples)."""

    @abstractmethod
    def compute(
        self, t: float, estimate: StateEstimate, reference: Reference, tau_prev: np.ndarray
    ) -> ControlOutput:
        """The command for [t, t + dt].

        Parameters
        ----------
        t
            Time [s].
        estimate
            State estimate at t.
        reference
            Planned motion at t.
        tau_prev
            Generalized force applied over [t − dt, t] (6+n,) [N, N·m]: the
            allocator's ``tau`` of the previous period (zeros at the start).
        """
