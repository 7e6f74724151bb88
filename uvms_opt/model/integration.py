"""Fixed-step integration of the UVMS equations of motion.

The state is ``(ξ, ζ)`` with ``ξ̇ = J_ξ^{-1}(ξ) ζ`` (2) and ``ζ̇`` from the
forward dynamics. :func:`rk4_step` is the classical fourth-order Runge–Kutta
step with the generalized force and the current held or evaluated at the
stage times.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .currents import CurrentModel, NoCurrent
from .uvms import UVMSModel

__all__ = ["DEFAULT_STEP", "rk4_step", "state_derivative"]

DEFAULT_STEP = 0.005
"""Default plant integration step [s]: four steps per 20 ms control period."""


def state_derivative(
    model: UVMSModel,
    t: float,
    xi: np.ndarray,
    zeta: np.ndarray,
    tau: np.ndarray,
    current: CurrentModel,
) -> tuple[np.ndarray, np.ndarray]:
    """(ξ̇, ζ̇) at time t [s] for generalized force τ (6+n,) in ``current``."""
    zeta_dot = model.forward_dynamics(xi, zeta, tau, current.velocity(t), current.acceleration(t))
    return model.xi_dot(xi, zeta), zeta_dot


def rk4_step(
    model: UVMSModel,
    t: float,
    xi: np.ndarray,
    zeta: np.ndarray,
    tau: np.ndarray | Callable[[float], np.ndarray],
    dt: float,
    current: CurrentModel | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """One RK4 step of length ``dt`` [s] from (ξ, ζ) at time t.

    ``tau`` is a held generalized force (6+n,) or a function of time.
    Returns new arrays (the inputs are not modified).
    """
    cur = current if current is not None else NoCurrent()

    def force(s: float) -> np.ndarray:
        return tau(s) if callable(tau) else tau

    k1x, k1z = state_derivative(model, t, xi, zeta, force(t), cur)
    h = 0.5 * dt
    k2x, k2z = state_derivative(model, t + h, xi + h * k1x, zeta + h * k1z, force(t + h), cur)
    k3x, k3z = state_derivative(model, t + h, xi + h * k2x, zeta + h * k2z, force(t + h), cur)
    k4x, k4z = state_derivative(model, t + dt, xi + dt * k3x, zeta + dt * k3z, force(t + dt), cur)
    xi_new = xi + dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
    zeta_new = zeta + dt / 6.0 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z)
    return xi_new, zeta_new
