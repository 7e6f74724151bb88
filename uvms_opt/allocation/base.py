"""The allocator contract: a generalized-force command u_c onto actuator commands F_td.

``τ = B F_td`` (5) with ``F_td = [T (5 thrusters); τ_m (n joints)]``. An
allocator returns the command F_td within the actuator bounds together with
the generalized force τ it realizes, which is what a disturbance estimator
must be told was applied (docs/model.md §9).

What a loop must respect (:meth:`uvms_opt.sim.Method.run` does):

* call :meth:`Allocator.allocate` once per control period, in time order,
  with the period's start time ``t`` [s]: an allocator may keep state
  between calls (a rate bound on the previous command, a warm start) and
  its faults switch on at their start times; ``t`` may be omitted only when
  nothing depends on it — with a timed fault, ``allocate(u_c)`` raises
  :class:`~uvms_opt.exceptions.ParameterError` (field ``t``) rather than
  guess;
* send ``F_td`` to the plant and hand ``tau`` (not u_c) back to the
  controller and the estimator as the force applied over the period.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from ..exceptions import DimensionError, ParameterError
from ..model.thrusters import ThrusterModel
from ..qp.checks import check_time as _check_time

__all__ = ["AllocationResult", "Allocator", "check_time"]


def check_time(t: object, finite: bool = True) -> float | None:
    """``t`` [s] as a float (None stays None), checked before an allocator uses it.

    ``finite=False`` admits ±∞ (``t = ∞``: every fault that ever starts).

    Raises
    ------
    ArgumentTypeError
        ``invalid input: t: …`` (:class:`~uvms_opt.qp.checks.InvalidInputTypeError`):
        not a real number, or a bool (a ``TypeError`` too).
    ParameterError
        ``invalid input: t: …`` (:class:`~uvms_opt.qp.checks.InvalidInputError`):
        NaN (a fault's start cannot be compared with it) or, with ``finite``,
        infinite — the line the HQP step gives a bad t (:func:`~uvms_opt.qp.checks.time_status`).
    """
    if t is None:
        return None
    if type(t) is float and t - t == 0.0:  # the loop's case: finite, no ABC check
        return t
    return _check_time(t, finite)


@dataclass(frozen=True, eq=False)
class AllocationResult:
    """One allocation.

    Attributes
    ----------
    f_td
        Actuator command F_td (5+n,) [N, N·m], within the bounds.
    tau
        Generalized force ``B F_td`` it realizes (6+n,) [N, N·m].
    residual
        ``u_c − τ`` on the actuated rows, 0 on the others (6+n,) [N, N·m]; the
        unrealizable roll component of u_c is not part of it.
    saturated
        Mask (5+n,) of the actuators at a bound.
    status
        ``"ok"``, ``"saturated"`` (a bound changed the command), or a solver's
        failure status (then F_td is the allocator's fallback, documented per class).
    """

    f_td: np.ndarray
    tau: np.ndarray
    residual: np.ndarray
    saturated: np.ndarray
    status: str = "ok"

    @property
    def ok(self) -> bool:
        """True unless the allocation failed (saturation is not a failure)."""
        return self.status in ("ok", "saturated")


class Allocator(ABC):
    """Maps a generalized-force command u_c (6+n,) to actuator commands F_td (5+n,).

    Parameters
    ----------
    thrusters
        The actuation (B, bounds) of the UVMS.
    """

    def __init__(self, thrusters: ThrusterModel) -> None:
        if not isinstance(thrusters, ThrusterModel):
            raise ParameterError(
                "thrusters", f"expected a ThrusterModel (UVMSModel.thrusters), got {thrusters!r}"
            )
        self.thrusters = thrusters

    @abstractmethod
    def allocate(self, u_c: np.ndarray, t: float | None = None) -> AllocationResult:
        """F_td for the command u_c (6+n,) [N, N·m] over the period starting at ``t`` [s].

        ``t`` is needed by an allocator whose result depends on time (faults
        with a start time: :class:`~uvms_opt.exceptions.ParameterError`
        without it); a loop always passes it (module docstring). A ``t`` that
        is not a finite number raises (field ``t``, :func:`check_time`).
        """

    def reset(self) -> None:  # noqa: B027 - optional hook
        """Forget any state kept between calls (warm starts, previous command)."""

    def _check(self, u_c: np.ndarray, t: object = None) -> np.ndarray:
        check_time(t)
        a = np.asarray(u_c, dtype=float)
        m = self.thrusters.B.shape[0]
        if a.shape != (m,):
            raise DimensionError("u_c", (m,), a.shape)
        return a

    def _result(self, u_c: np.ndarray, f_td: np.ndarray, changed: bool) -> AllocationResult:
        th = self.thrusters
        tau = th.B @ f_td
        residual = (u_c - tau) * th.actuated
        saturated = (f_td >= th.upper) | (f_td <= th.lower)
        return AllocationResult(f_td, tau, residual, saturated, "saturated" if changed else "ok")
