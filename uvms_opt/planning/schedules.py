r"""The weight α(t) of (8) that fades the −α K_ζ ζ term of (7) out (docs/model.md §8).

As read in docs/model.md §8, α is a smooth step from ≈ 1 down to 0 centred at t_s:

.. math::

    \alpha(t) = \begin{cases}
        1 - \tfrac12 e^{\lambda (t - t_s)} & t \le t_s \\
        \tfrac12 e^{-\lambda (t - t_s)} & t > t_s
    \end{cases}
    \;=\; \tfrac12 + \operatorname{sign}(t_s - t)\,\tfrac12\left(1 - e^{-\lambda |t - t_s|}\right),

continuous and C¹ at t_s (α = ½, α̇ = −λ/2 there), strictly decreasing, in
(0, 1), steeper for larger λ. :class:`AlphaSchedule` evaluates it.

The branch for t ≤ t_s as printed in the paper, ``0.5(1 − e^{−λ(t − t_s)}) + 0.5``,
leaves [0, 1] (about −44 at t = 0 for the line, λ = 0.3, t_s = 15 s); it is kept as
:func:`alpha_printed` for comparison only and is *not* the default.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, overload

import numpy as np

from ..exceptions import ParameterError

__all__ = ["AlphaSchedule", "alpha_printed"]


def _check(lam: Any, t_s: Any) -> tuple[float, float]:
    out = []
    for name, value, low_open in (("lam", lam, True), ("t_s", t_s, False)):
        if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
            raise ParameterError(name, f"expected a number, got {value!r}")
        x = float(value)
        if not math.isfinite(x) or (x <= 0.0 if low_open else x < 0.0):
            accepted = "(0, inf)" if low_open else "[0, inf)"
            raise ParameterError(name, f"must lie in {accepted}, got {x:g}")
        out.append(x)
    return out[0], out[1]


@dataclass(frozen=True)
class AlphaSchedule:
    """α(t) of (8) as read in docs/model.md §8: a smooth step from ≈ 1 to 0 centred at t_s.

    Parameters
    ----------
    lam
        Steepness λ [1/s], > 0 (Table 5: 0.3 for both references).
    t_s
        Centre of the step [s], ≥ 0 (Table 5: 15 s line, 45 s circle).

    Raises
    ------
    ParameterError
        If λ ≤ 0 or t_s < 0 or either is not finite.

    Examples
    --------
    >>> alpha = AlphaSchedule(lam=0.3, t_s=15.0)
    >>> alpha(15.0)
    0.5
    >>> round(alpha(0.0), 4)
    0.9944
    """

    lam: float
    t_s: float

    def __post_init__(self) -> None:
        lam, t_s = _check(self.lam, self.t_s)
        object.__setattr__(self, "lam", lam)
        object.__setattr__(self, "t_s", t_s)

    @overload
    def __call__(self, t: float) -> float: ...
    @overload
    def __call__(self, t: Sequence[float] | np.ndarray) -> np.ndarray: ...
    def __call__(self, t: float | Sequence[float] | np.ndarray) -> float | np.ndarray:
        """α at time t [s]: a float for a scalar, an array of t's shape otherwise."""
        if isinstance(t, int | float):
            x = float(t) - self.t_s
            if x <= 0.0:
                return 1.0 - 0.5 * math.exp(self.lam * x)
            return 0.5 * math.exp(-self.lam * x)
        dt = np.asarray(t, dtype=float) - self.t_s
        half_e = 0.5 * np.exp(-self.lam * np.abs(dt))
        return np.where(dt <= 0.0, 1.0 - half_e, half_e)

    @overload
    def derivative(self, t: float) -> float: ...
    @overload
    def derivative(self, t: Sequence[float] | np.ndarray) -> np.ndarray: ...
    def derivative(self, t: float | Sequence[float] | np.ndarray) -> float | np.ndarray:
        """α̇(t) = −(λ/2) e^{−λ|t − t_s|} [1/s] (both branches), continuous at t_s."""
        if isinstance(t, int | float):
            return -0.5 * self.lam * math.exp(-self.lam * abs(float(t) - self.t_s))
        ta = np.asarray(t, dtype=float)
        return -0.5 * self.lam * np.exp(-self.lam * np.abs(ta - self.t_s))


@overload
def alpha_printed(t: float, lam: float, t_s: float) -> float: ...
@overload
def alpha_printed(t: Sequence[float] | np.ndarray, lam: float, t_s: float) -> np.ndarray: ...
def alpha_printed(
    t: float | Sequence[float] | np.ndarray, lam: float, t_s: float
) -> float | np.ndarray:
    """α(t) of (8) exactly as printed — NOT the default; see :class:`AlphaSchedule`.

    ``α = −0.5(1 − e^{−λ(t − t_s)}) + 0.5`` for t > t_s (the same as the reading)
    and ``α = 0.5(1 − e^{−λ(t − t_s)}) + 0.5`` for t ≤ t_s, which grows without
    bound below t_s: it leaves [0, 1] (≈ −44 at t = 0 for λ = 0.3, t_s = 15 s).
    Kept only to document and test the misprint.

    Parameters
    ----------
    t
        Time [s], scalar or array.
    lam
        λ [1/s], > 0.
    t_s
        [s], ≥ 0.

    Raises
    ------
    ParameterError
        If λ ≤ 0 or t_s < 0.
    """
    lam_f, t_s_f = _check(lam, t_s)
    if isinstance(t, int | float):
        e = math.exp(-lam_f * (float(t) - t_s_f))
        return 0.5 * e if t > t_s_f else 1.0 - 0.5 * e
    ta = np.asarray(t, dtype=float)
    half_e = 0.5 * np.exp(-lam_f * (ta - t_s_f))
    return np.where(ta > t_s_f, half_e, 1.0 - half_e)
