"""Allocation (32): pseudo-inverse, then saturation (docs/model.md §9, "Allocation (32)")."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..model.thrusters import ThrusterModel
from ..qp.checks import INVALID_INPUT, dtype_status, entry_status
from .base import AllocationResult, Allocator

__all__ = ["PseudoInverseAllocator"]


@njit(cache=True)
def _clip(x: float, low: float, high: float) -> float:
    """``np.clip`` of one float: NaN stays NaN, the bounds compared as numpy does."""
    y = x if (math.isnan(x) or x > low) else low
    return y if (math.isnan(y) or y < high) else high


@njit(cache=True)
def _allocate(
    u: np.ndarray,
    B_pinv: np.ndarray,
    B: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    actuated: np.ndarray,
    ones: np.ndarray,
) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """(ok, F_td, τ, residual, saturated, changed) of :meth:`PseudoInverseAllocator.allocate`.

    ok is False when the clipped B⁺u_c is not finite (the Python steps report it).
    """
    raw = B_pinv @ u
    f_td = np.empty(raw.shape[0])
    changed = False
    for i in range(raw.shape[0]):
        f_td[i] = _clip(raw[i], lower[i], upper[i])
        changed = changed or f_td[i] != raw[i]
    if changed and not math.isfinite(raw @ ones):
        return False, f_td, f_td, f_td, np.zeros(0, dtype=np.bool_), changed
    tau = B @ f_td
    residual = (u - tau) * actuated
    saturated = (f_td >= upper) | (f_td <= lower)
    return True, f_td, tau, residual, saturated, changed


class PseudoInverseAllocator(Allocator):
    r"""``F_td = sat(B^+ u_c)`` with ``B^+ = blockdiag(B_v^+, I_n)``.

    :math:`B_v^+` is the Moore–Penrose inverse, so the roll component of u_c
    (not realizable: B_v has a zero roll row) is dropped, and among the thrust
    vectors that realize the other five components the one of least 2-norm is
    taken. Saturation afterwards clips each actuator independently, which
    changes the realized force's direction: that is what the QP allocator
    (:class:`~uvms_opt.allocation.QPAllocator`, docs/model.md §13) avoids.

    A u_c with a NaN or an infinite component (or whose B⁺u_c overflows: a
    component beyond :data:`~uvms_opt.qp.MAX_ENTRY`), or not of real numbers
    (bool, complex, object, str), is not allocated:
    ``status`` ``"invalid input: u_c: …"`` (``ok`` False), and F_td is zero
    (clipped to the bounds), as the QP allocator does.
    """

    def __init__(self, thrusters: ThrusterModel) -> None:
        super().__init__(thrusters)
        self._ones = np.ones(thrusters.n_inputs)
        self._shape = (thrusters.B.shape[0],)

    def allocate(self, u_c: np.ndarray, t: float | None = None) -> AllocationResult:  # noqa: D102
        if (
            type(u_c) is np.ndarray and u_c.dtype == np.float64 and u_c.shape == self._shape
            and (t is None or (type(t) is float and t - t == 0.0))
        ):  # the loop's case: one kernel, the same numbers as the steps below
            th = self.thrusters
            ok, f_td, tau, residual, saturated, changed = _allocate(
                u_c, th.B_pinv, th.B, th.lower, th.upper, th.actuated, self._ones
            )
            if ok:
                return AllocationResult(f_td, tau, residual, saturated,
                                        "saturated" if changed else "ok")  # fmt: skip
        wrong = dtype_status("u_c", u_c)  # bool, complex, object, str: refused
        if wrong is not None:
            return self._invalid(self._check(np.full(np.shape(u_c), math.nan), t), wrong)
        u = self._check(u_c, t)
        th = self.thrusters
        raw = th.B_pinv @ u
        f_td = np.clip(raw, th.lower, th.upper)
        changed = bool(np.any(f_td != raw))
        # Unchanged: every entry equals a bounded value, so no NaN or inf got through.
        # Else their sum tells (NaN, ±inf, or beyond 1e307: all from a u_c out of range).
        if changed and not math.isfinite(float(raw @ self._ones)):
            return self._invalid(u)
        return self._result(u, f_td, changed)

    def _invalid(self, u: np.ndarray, status: str | None = None) -> AllocationResult:
        th = self.thrusters
        status = status or entry_status("u_c", u) or f"{INVALID_INPUT}: u_c: B⁺u_c is not finite"
        f_td = np.clip(np.zeros(th.n_inputs), th.lower, th.upper)
        tau = th.B @ f_td
        residual = (u - tau) * th.actuated  # NaN where u_c is
        saturated = (f_td >= th.upper) | (f_td <= th.lower)
        return AllocationResult(f_td, tau, residual, saturated, status)
