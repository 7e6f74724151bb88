"""The inputs of an HQP step checked before any work, and the result of a refused step.

ξ, ζ_prev, δ̂ of :meth:`~.planner.HierarchicalPlanner.step` (and ``solve``)
must be finite, each entry within ±:data:`~uvms_opt.qp.MAX_ENTRY`, and t a
finite time; one compiled pass accepts them. Otherwise nothing is built (the
kernels' SVD would raise on NaN, a NaN in δ̂ would drop the actuator rows):
every level's status is ``"invalid input: <argument>: <value> at [i]
(<range>)"`` (``xi_hat`` or ``conf.xi``, ``zeta_prev``, ``delta_hat``, ``t``)
and ζ_d is the fallback: ζ_prev on the planned coordinates (zero on the
others) when it is valid, else zero — hold the velocity, or stop, rather
than follow numbers that are not numbers. Valid inputs that still make the
stack non-finite (an overflow) end ``"failed: …"`` (:mod:`.solve`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from numbers import Real

import numpy as np

from ...exceptions import DimensionError
from ...qp.checks import (
    check_time,
    dtype_status,
    entry_status,
    first_out_of_range,
    time_status,
)
from .solve import _EMPTY, HQPResult, _Outcome
from .stack import Level, TaskStack

__all__ = ["as_real", "refused", "refused_step", "screen"]

_REAL = "fiu"  # the dtype kinds of real numbers: float, int, unsigned int


def as_real(value: object) -> np.ndarray:
    """``value`` as a float array when it holds real numbers, else as it is (for :func:`screen`).

    Casting complex, bool or string data to float would drop an imaginary
    part or read ``"1"`` as 1: they are left for :func:`screen` to refuse.
    """
    a = np.asarray(value)
    return a.astype(float) if a.dtype.kind in _REAL and a.dtype != np.float64 else a


def screen(
    size: int,
    xi: np.ndarray,
    xi_name: str,
    t: float,
    zeta_prev: np.ndarray | None,
    delta_hat: np.ndarray | None,
) -> str | None:
    """None if the step's inputs are numbers, else the ``"invalid input: …"`` status.

    ξ, ζ_prev, δ̂ (size,) must lie within ±:data:`~uvms_opt.qp.MAX_ENTRY`
    (None: zero) and hold real numbers (not bool, complex, object, str), t be
    a finite time (not a bool). One compiled pass answers for valid inputs;
    the first offending argument (``xi_name`` for ξ) and entry are named
    otherwise.

    Raises
    ------
    DimensionError
        ``zeta_prev`` or ``delta_hat`` not of shape (size,).
    ArgumentTypeError
        ``t`` is not a real number (a str, an array, None):
        :class:`~uvms_opt.qp.checks.InvalidInputTypeError`, one line
        ``invalid input: t: '0' (a finite time [s], a real number, got str)``.
    """
    zp = _ZERO if zeta_prev is None else zeta_prev
    dh = _ZERO if delta_hat is None else delta_hat
    try:  # the usual case: 1-D float arrays of numbers
        if (xi.dtype.kind in _REAL and zp.dtype.kind in _REAL and dh.dtype.kind in _REAL
                and (type(t) is float or (isinstance(t, Real) and not isinstance(t, bool)))
                and first_out_of_range(xi, zp, dh) == 0 and math.isfinite(t)
                and (zeta_prev is None or zp.shape[0] == size)
                and (delta_hat is None or dh.shape[0] == size)):  # fmt: skip
            return None
    except Exception:  # not what the compiled pass takes: checked and named below
        pass
    for name, value in ((xi_name, xi), ("zeta_prev", zeta_prev), ("delta_hat", delta_hat)):
        wrong = None if value is None else dtype_status(name, value)
        if wrong is not None:
            return wrong
    zp, dh = _rates(size, zeta_prev, delta_hat)
    if not isinstance(t, bool | np.bool_ | Real):
        check_time(t)  # raises "invalid input: t: …" (not a real number)
    t_status = time_status(t)  # NaN, ±inf, a bool: the step's status
    if t_status is not None:
        return t_status
    for name, values in ((xi_name, xi), ("zeta_prev", zp), ("delta_hat", dh)):
        found = entry_status(name, np.asarray(values, dtype=float))
        if found is not None:
            return found
    return None


_ZERO = np.zeros(1)


def _rates(
    size: int, zeta_prev: np.ndarray | None, delta_hat: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """ζ_prev and δ̂ as float arrays (size,) (zero for None); DimensionError otherwise."""
    zp = np.zeros(size) if zeta_prev is None else np.asarray(zeta_prev, dtype=float)
    dh = np.zeros(size) if delta_hat is None else np.asarray(delta_hat, dtype=float)
    if zp.shape != (size,):
        raise DimensionError("zeta_prev", (size,), zp.shape)
    if dh.shape != (size,):
        raise DimensionError("delta_hat", (size,), dh.shape)
    return zp, dh


def refused_step(
    names: Sequence[str],
    coordinates: np.ndarray,
    size: int,
    status: str,
    zeta_prev: np.ndarray | None,
) -> HQPResult:
    """A refused step: ζ_d = ζ_prev on ``coordinates`` when it is given and valid, else zero.

    Holding the velocity, or stopping, rather than following numbers that
    are not numbers (the fallback documented in
    :meth:`~.planner.HierarchicalPlanner.step`).
    """
    real = zeta_prev is not None and dtype_status("zeta_prev", zeta_prev) is None
    zp = np.asarray(zeta_prev, dtype=float) if real else None
    keep = zp is not None and zp.shape == (size,) and entry_status("zeta_prev", zp) is None
    x = zp[coordinates] if keep and zp is not None else np.zeros(coordinates.shape[0])
    return refused(names, coordinates, size, x, status)


def refused(
    names: Sequence[str], coordinates: np.ndarray, size: int, x: np.ndarray, status: str
) -> HQPResult:
    """The result of a step refused before any work (its inputs invalid).

    Parameters
    ----------
    names
        The level names, highest first.
    coordinates
        The coordinates of ζ that are variables (n,).
    size
        6 + n_joints.
    x
        The variables returned (n,), finite (the caller's fallback).
    status
        ``"invalid input: <argument>: …"``, every level's status.

    Returns
    -------
    HQPResult
        ζ from x (zero on the other coordinates), every level ``status``
        with a NaN residual (not computed), no relaxation, no time spent.
    """
    n = coordinates.shape[0]
    unknown = (np.zeros((1, n)), np.full(1, math.nan))  # ‖0 ζ − NaN‖: NaN
    stack = TaskStack(
        levels=tuple(Level(name, *unknown) for name in names),
        lb=np.full(n, -math.inf), ub=np.full(n, math.inf), G=np.zeros((0, n)), h=_EMPTY,
        coordinates=coordinates, size=size,
    )  # fmt: skip
    L = len(names)
    return HQPResult(
        zeta=stack.expand(x), status=status, relaxation=0.0, relaxed=(), solve_time=0.0,
        wall_time=0.0,
        outcome=_Outcome(stack, x, (status,) * L, (0,) * L, (0,) * L, (0.0,) * L),
    )  # fmt: skip
