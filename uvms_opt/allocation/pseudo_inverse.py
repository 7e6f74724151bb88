"""Allocation (32): pseudo-inverse, then saturation (docs/model.md §9, "Allocation (32)")."""

from __future__ import annotations

import numpy as np

from .base import AllocationResult, Allocator

__all__ = ["PseudoInverseAllocator"]


class PseudoInverseAllocator(Allocator):
    r"""``F_td = sat(B^+ u_c)`` with ``B^+ = blockdiag(B_v^+, I_n)``.

    :math:`B_v^+` is the Moore–Penrose inverse, so the roll component of u_c
    (not realizable: B_v has a zero roll row) is dropped, and among the thrust
    vectors that realize the other five components the one of least 2-norm is
    taken. Saturation afterwards clips each actuator independently, which
    changes the realized force's direction: that is what the QP allocator
    (:class:`~uvms_opt.allocation.QPAllocator`, docs/model.md §13) avoids.
    """

    def allocate(self, u_c: np.ndarray, t: float | None = None) -> AllocationResult:  # noqa: D102
        u = self._check(u_c)
        th = self.thrusters
        raw = th.B_pinv @ u
        f_td = np.clip(raw, th.lower, th.upper)
        return self._result(u, f_td, bool(np.any(f_td != raw)))
