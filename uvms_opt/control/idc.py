r"""Inertial delay control (24)–(28): the lumped disturbance through a first-order filter.

The plant, seen through the controller's nominal model, is
:math:`M^*(ξ)\dot ζ + n^*(ξ, ζ) = τ + δ`, so the lumped disturbance (model
error, payload, current, thruster lag and efficiency) is
:math:`δ = M^*\dot ζ + n^* − τ`. IDC estimates it as
:math:`\hat δ = G_f(s)\, δ` with :math:`G_f = 1/(1 + T s)` per channel, so
that :math:`e_δ = δ − \hat δ = \frac{T s}{1 + T s} δ` (29): a constant δ is
recovered as :math:`1 − e^{−t/T}` and a sinusoid of frequency ω leaves a
residual of relative amplitude :math:`Tω/\sqrt{1 + T²ω²}`.

The paper's closed form (28), :math:`\hat δ = T^{-1} M^*(\dot e + k_2 e + k_1 ∫e)
+ T^{-1} J^T k_E ∫e_E`, equals this filter only for constant :math:`M^*` and
only if the force the law asked for is the force applied. Here the filter is
realized on the momentum-like signal :math:`M^* ζ` (docs/model.md §9) with
τ = the generalized force actually applied after allocation and saturation:
over each period :math:`[t_{k−1}, t_k]`,

.. math::

    \bar δ_k = \bar M^*_k \frac{ζ_k − ζ_{k−1}}{Δt} + \bar n^*_k − τ_{k−1},
    \qquad \hat δ_k = β \hat δ_{k−1} + (1 − β) \bar δ_k,\quad β = e^{−Δt/T},

with :math:`\bar M^*_k, \bar n^*_k` the means of the end-point values. The
first term is the exact interval mean of :math:`d(M^*ζ)/dt − \dot M^* ζ`
for :math:`M^*` linear over the period, so no estimate is differentiated on
its own; :math:`\bar δ_k` is δ at the period's midpoint to second order, and
the discrete filter adds a low-frequency lag of T − Δt/2, so
:math:`\hat δ_k` lags δ(t_k) by T, as G_f does.
"""

from __future__ import annotations

import math

import numpy as np

from ..exceptions import DimensionError, ParameterError

__all__ = ["InertialDelayControl"]


class InertialDelayControl:
    """IDC estimator of the lumped disturbance, (24)–(29) in filter form.

    Parameters
    ----------
    T
        Filter time constant T > 0 [s] (the "inertial delay"), scalar or per
        channel (6+n,).
    dt
        Control period Δt > 0 [s].
    n_dof
        Size 6 + n of the generalized force.
    """

    def __init__(self, T: float | np.ndarray, dt: float, n_dof: int) -> None:
        t_arr = np.broadcast_to(np.asarray(T, dtype=float), (n_dof,)).copy()
        if not (np.isfinite(t_arr).all() and (t_arr > 0.0).all()):
            raise ParameterError("controller.T", f"must be finite and > 0 [s], got {T}")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ParameterError("dt", f"must be > 0 [s], got {dt}")
        self.T = t_arr
        self.dt = float(dt)
        self.n_dof = n_dof
        self.beta = np.exp(-self.dt / t_arr)
        self.reset()

    def reset(self) -> None:
        """Start again: δ̂ = 0, no previous sample."""
        self.delta_hat = np.zeros(self.n_dof)
        self._prev: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def update(
        self, M: np.ndarray, zeta: np.ndarray, n: np.ndarray, tau_prev: np.ndarray
    ) -> np.ndarray:
        """δ̂ at t_k from the sample at t_k and the force applied over the past period.

        Parameters
        ----------
        M
            Nominal mass matrix M*(ξ̂_k) (6+n, 6+n).
        zeta
            Velocity estimate ζ̂_k (6+n,).
        n
            Nominal bias n*(ξ̂_k, ζ̂_k) = C*ζ̂ + D*ζ̂ + g* (6+n,).
        tau_prev
            Generalized force applied over [t_{k−1}, t_k] (6+n,).

        Returns
        -------
        numpy.ndarray
            δ̂_k (6+n,) [N, N·m] (a new array; also kept as ``delta_hat``).
        """
        if tau_prev.shape != (self.n_dof,):
            raise DimensionError("tau_prev", (self.n_dof,), tau_prev.shape)
        if self._prev is not None:
            M0, zeta0, n0 = self._prev
            delta_bar = 0.5 * (M + M0) @ (zeta - zeta0) / self.dt + 0.5 * (n + n0) - tau_prev
            self.delta_hat = self.beta * self.delta_hat + (1.0 - self.beta) * delta_bar
        self._prev = (M, zeta.copy(), n)
        return self.delta_hat.copy()

    def residual_gain(self, omega: float | np.ndarray) -> np.ndarray:
        """|e_δ/δ|(jω) = Tω/√(1 + T²ω²) of (29) per channel, for ω [rad/s]."""
        w = np.asarray(omega, dtype=float)
        x = np.multiply.outer(w, self.T)
        return x / np.sqrt(1.0 + x**2)
