"""Fixed-step integration of the UVMS equations of motion.

The state is ``(ξ, ζ)`` with ``ξ̇ = J_ξ^{-1}(ξ) ζ`` (2) and ``ζ̇`` from the
forward dynamics. :func:`rk4_step` is the classical fourth-order Runge–Kutta
step with the generalized force and the current held or evaluated at the
stage times.

:func:`integrate_period` integrates the true plant over one control period
(docs/model.md §11) in one compiled kernel: the state ``(ξ, ζ, T)`` adds the delivered
thruster forces T (5,) and their first-order lag, the command F_td,cmd is held
(zero-order hold) and saturated, and the current is evaluated at every stage
time from its :meth:`~uvms_opt.model.currents.CurrentModel.coefficients`.
A current without coefficients (None) is integrated by a Python RK4 of the
same equations, with the same result to rounding but slower (every stage
goes through Python; docs/model.md §7).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numba import njit

from ..exceptions import DimensionError, ParameterError
from .currents import CurrentModel, NoCurrent
from .dynamics import dynamics_workspace, forward_dynamics_into
from .rotations import rzyx_into, tzyx_into
from .uvms import UVMSModel

__all__ = ["DEFAULT_STEP", "PeriodResult", "integrate_period", "rk4_step", "state_derivative"]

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


# ---------------------------------------------------------------- one control period
class PeriodResult(NamedTuple):
    """The plant at the end of one control period (:func:`integrate_period`).

    Attributes
    ----------
    xi
        Configuration ξ (6+n,) [m, rad].
    zeta
        Velocity ζ (6+n,) [m/s, rad/s].
    thrust
        Delivered thruster forces T (5,) [N], the lag state to pass to the
        next period.
    f_td
        Delivered ``F_td = [T; sat(τ_m,cmd)]`` (5+n,) [N, N·m] at the end of
        the period, for logging (``f_td[:5]`` is ``thrust``).
    """

    xi: np.ndarray
    zeta: np.ndarray
    thrust: np.ndarray
    f_td: np.ndarray


@njit(cache=True)
def _plant_derivative(
    s: float,
    xi: np.ndarray,
    zeta: np.ndarray,
    thrust: np.ndarray,
    thrust_target: np.ndarray,
    torque: np.ndarray,
    lag_rate: float,
    current: np.ndarray,
    B: np.ndarray,
    mount_rotation: np.ndarray,
    mount_position: np.ndarray,
    dh: np.ndarray,
    I_rb: np.ndarray,
    I_a: np.ndarray,
    I_total: np.ndarray,
    restoring: np.ndarray,
    D_quadratic: np.ndarray,
    D_lift: np.ndarray,
    link_hydro: np.ndarray,
    rho: float,
    strips: int,
    ws: tuple[np.ndarray, ...],
    scratch: np.ndarray,
    rot: np.ndarray,
    xi_dot: np.ndarray,
    zeta_dot: np.ndarray,
    thrust_dot: np.ndarray,
) -> None:
    """(ξ̇, ζ̇, Ṫ) at stage time s [s] into xi_dot, zeta_dot, thrust_dot (:func:`integrate_period`).

    ``ws`` is :func:`~.dynamics.dynamics_workspace`'s, ``scratch`` (4, max(6+n, 5+n))
    and ``rot`` (2, 3, 3) hold F_td, τ, v_c, v̇_c and R_B^I, T(η2); ``rot[1]``'s
    zero entries must be zero. No allocation.
    """
    m = xi.shape[0]
    n_in = B.shape[1]
    f_td, tau, v_c, v_c_dot = scratch[0], scratch[1], scratch[2], scratch[3]
    for i in range(5):
        f_td[i] = thrust[i]
    for i in range(5, n_in):
        f_td[i] = torque[i - 5]
    for i in range(m):  # τ = B F_td, loops keep numba off BLAS
        acc = 0.0
        for j in range(n_in):
            acc += B[i, j] * f_td[j]
        tau[i] = acc
    phased = current.shape[0] > 3  # a fourth row: the phases (currents.py)
    for i in range(3):
        mean, amplitude, omega = current[0, i], current[1, i], current[2, i]
        angle = omega * s + current[3, i] if phased else omega * s
        v_c[i] = mean + amplitude * math.cos(angle)
        v_c_dot[i] = -amplitude * omega * math.sin(angle)
    forward_dynamics_into(
        xi, zeta, tau[:m], v_c[:3], v_c_dot[:3], mount_rotation, mount_position, dh, I_rb,
        I_a, I_total, restoring, D_quadratic, D_lift, link_hydro, rho, strips, ws, zeta_dot,
    )  # fmt: skip
    # ξ̇ = J_ξ^{-1} ζ = [R_B^I ν1; T(η2) ν2; q̇]
    r, t_inv = rot[0], rot[1]
    rzyx_into(xi[3], xi[4], xi[5], r)
    tzyx_into(xi[3], xi[4], t_inv)
    for i in range(m):
        xi_dot[i] = zeta[i]
    for i in range(3):
        xi_dot[i] = r[i, 0] * zeta[0] + r[i, 1] * zeta[1] + r[i, 2] * zeta[2]
        xi_dot[3 + i] = t_inv[i, 0] * zeta[3] + t_inv[i, 1] * zeta[4] + t_inv[i, 2] * zeta[5]
    for i in range(thrust.shape[0]):
        thrust_dot[i] = (thrust_target[i] - thrust[i]) * lag_rate


@njit(cache=True)
def _integrate_period_kernel(
    t: float,
    xi: np.ndarray,
    zeta: np.ndarray,
    thrust: np.ndarray,
    f_command: np.ndarray,
    period: float,
    substeps: int,
    current: np.ndarray,
    B: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    time_constant: float,
    efficiency: float,
    mount_rotation: np.ndarray,
    mount_position: np.ndarray,
    dh: np.ndarray,
    I_rb: np.ndarray,
    I_a: np.ndarray,
    I_total: np.ndarray,
    restoring: np.ndarray,
    D_quadratic: np.ndarray,
    D_lift: np.ndarray,
    link_hydro: np.ndarray,
    rho: float,
    strips: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """RK4 of (ξ, ζ, T) over one period; returns new (ξ, ζ, T, F_td).

    The state and the stages live in preallocated arrays, updated entry by entry
    with the operations of ``x + h k`` and ``x + h/6 (k1 + 2 k2 + 2 k3 + k4)``.
    """
    m = xi.shape[0]
    n_in = f_command.shape[0]
    n_t = thrust.shape[0]
    sat = np.minimum(np.maximum(f_command, lower), upper)
    target = efficiency * sat[:5]
    torque = sat[5:].copy()
    x_xi = xi.copy()
    x_z = zeta.copy()
    if time_constant > 0.0:
        lag_rate = 1.0 / time_constant
        x_t = thrust.copy()
    else:  # no lag: T = η sat(T_cmd) at once, and stays there
        lag_rate = 0.0
        x_t = target.copy()
    h = period / substeps
    half = 0.5 * h
    sixth = h / 6.0
    ws = dynamics_workspace(m)
    scratch = np.empty((4, max(m, n_in)))
    rot = np.zeros((2, 3, 3))
    kx = np.empty((4, m))  # the stages k1..k4 of ξ, ζ, T
    kz = np.empty((4, m))
    kt = np.empty((4, n_t))
    s_xi = np.empty(m)  # the state a stage is evaluated at
    s_z = np.empty(m)
    s_t = np.empty(n_t)
    args = (
        B, mount_rotation, mount_position, dh, I_rb, I_a, I_total, restoring,
        D_quadratic, D_lift, link_hydro, rho, strips, ws, scratch, rot,
    )  # fmt: skip
    for k in range(substeps):
        s = t + k * h
        _plant_derivative(
            s, x_xi, x_z, x_t, target, torque, lag_rate, current, *args, kx[0], kz[0], kt[0]
        )
        for stage in range(1, 4):
            step = h if stage == 3 else half
            prev = stage - 1
            for i in range(m):
                s_xi[i] = x_xi[i] + step * kx[prev, i]
                s_z[i] = x_z[i] + step * kz[prev, i]
            for i in range(n_t):
                s_t[i] = x_t[i] + step * kt[prev, i]
            _plant_derivative(
                s + step, s_xi, s_z, s_t, target, torque, lag_rate, current, *args,
                kx[stage], kz[stage], kt[stage],
            )  # fmt: skip
        for i in range(m):
            x_xi[i] = x_xi[i] + sixth * (kx[0, i] + 2.0 * kx[1, i] + 2.0 * kx[2, i] + kx[3, i])
            x_z[i] = x_z[i] + sixth * (kz[0, i] + 2.0 * kz[1, i] + 2.0 * kz[2, i] + kz[3, i])
        for i in range(n_t):
            x_t[i] = x_t[i] + sixth * (kt[0, i] + 2.0 * kt[1, i] + 2.0 * kt[2, i] + kt[3, i])
    f_td = np.empty(sat.shape[0])
    f_td[:5] = x_t
    f_td[5:] = torque
    return x_xi, x_z, x_t, f_td


def _integrate_period_python(
    model: UVMSModel,
    t: float,
    xi: np.ndarray,
    zeta: np.ndarray,
    thrust: np.ndarray,
    f_command: np.ndarray,
    period: float,
    substeps: int,
    current: CurrentModel,
) -> PeriodResult:
    """The equations of :func:`_integrate_period_kernel` for any current, in Python."""
    th = model.thrusters
    sat = np.minimum(np.maximum(f_command, th.lower), th.upper)
    target = th.efficiency * sat[:5]
    torque = sat[5:].copy()
    if th.time_constant > 0.0:
        lag_rate = 1.0 / th.time_constant
        x_t = thrust.copy()
    else:
        lag_rate = 0.0
        x_t = target.copy()

    def derivative(
        s: float, x: np.ndarray, z: np.ndarray, f: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        tau = th.B @ np.concatenate([f, torque])
        z_dot = model.forward_dynamics(x, z, tau, current.velocity(s), current.acceleration(s))
        return model.xi_dot(x, z), z_dot, (target - f) * lag_rate

    x_xi, x_z = xi.copy(), zeta.copy()
    h = period / substeps
    half = 0.5 * h
    sixth = h / 6.0
    for k in range(substeps):
        s = t + k * h
        k1x, k1z, k1t = derivative(s, x_xi, x_z, x_t)
        k2x, k2z, k2t = derivative(s + half, x_xi + half * k1x, x_z + half * k1z, x_t + half * k1t)
        k3x, k3z, k3t = derivative(s + half, x_xi + half * k2x, x_z + half * k2z, x_t + half * k2t)
        k4x, k4z, k4t = derivative(s + h, x_xi + h * k3x, x_z + h * k3z, x_t + h * k3t)
        x_xi = x_xi + sixth * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
        x_z = x_z + sixth * (k1z + 2.0 * k2z + 2.0 * k3z + k4z)
        x_t = x_t + sixth * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
    return PeriodResult(x_xi, x_z, x_t, np.concatenate([x_t, torque]))


def _array(x: object, name: str, size: int) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=float)
    if a.shape != (size,):
        raise DimensionError(name, (size,), a.shape)
    return a


def integrate_period(
    model: UVMSModel,
    t: float,
    xi: np.ndarray,
    zeta: np.ndarray,
    thrust: np.ndarray,
    f_command: np.ndarray,
    period: float,
    substeps: int,
    current: CurrentModel | None = None,
) -> PeriodResult:
    r"""Integrate the plant over one control period ``[t, t + period]`` with the command held.

    The state ``(ξ, ζ, T)`` is advanced by ``substeps`` equal classical RK4
    steps of ``period / substeps`` [s], with

    .. math::

        \dot ξ = J_ξ^{-1}(ξ) ζ, \quad
        M(ξ) \dot ζ + n(ξ, ζ, ν_c(s), \dot ν_c(s)) = B [T; \mathrm{sat}(τ_{m,cmd})], \quad
        \dot T = (η\, \mathrm{sat}(T_{cmd}) − T) / T_c,

    ``sat`` the clip of F_td,cmd to the actuator bounds, η the thruster
    efficiency and T_c the lag time constant of ``model.thrusters``; with
    T_c = 0 the thrust is ``η sat(T_cmd)`` throughout the period. Joint
    torques are delivered saturated at once. The current is evaluated at the
    stage times s.

    Compiled in one kernel when ``current`` is None (still water) or gives
    :meth:`~uvms_opt.model.currents.CurrentModel.coefficients`; otherwise a
    Python RK4 of the same equations (same result to rounding, slower).

    Parameters
    ----------
    model
        The plant (the true model, e.g. perturbed parameters and payload).
    t
        Start of the period [s].
    xi, zeta
        State at t, shapes (6+n,) [m, rad] and [m/s, rad/s].
    thrust
        Delivered thruster forces T at t (5,) [N]; zeros at the start of a run.
    f_command
        Commanded F_td,cmd = [T_cmd (5); τ_m,cmd (n)] (5+n,) [N, N·m], held.
    period
        Length of the period [s], > 0 (the control period, 0.02).
    substeps
        Number of RK4 steps, ≥ 1 (4 gives the default step of 5 ms).
    current
        The ocean current; None for still water.

    Returns
    -------
    PeriodResult
        ``(xi, zeta, thrust, f_td)`` at ``t + period``, new arrays.

    Raises
    ------
    DimensionError
        An array (or the current's coefficients) has the wrong shape.
    ParameterError
        ``period`` is not positive and finite, or ``substeps`` is not an
        integer ≥ 1.
    """
    m, n_in = model.n_dof, model.thrusters.n_inputs
    xi = _array(xi, "xi", m)
    zeta = _array(zeta, "zeta", m)
    thrust = _array(thrust, "thrust", 5)
    f_command = _array(f_command, "f_command", n_in)
    try:
        period = float(period)
    except (TypeError, ValueError):
        raise ParameterError("period", f"must be a time [s], got {period!r}") from None
    if not (period > 0.0 and math.isfinite(period)):
        raise ParameterError("period", f"must be a finite time > 0 [s], got {period}")
    if isinstance(substeps, bool) or not isinstance(substeps, int | np.integer) or substeps < 1:
        raise ParameterError("substeps", f"must be an integer >= 1, got {substeps!r}")
    cur = current if current is not None else NoCurrent()
    coefficients = cur.coefficients()
    if coefficients is None:
        return _integrate_period_python(
            model, float(t), xi, zeta, thrust, f_command, period, int(substeps), cur
        )
    coefficients = np.ascontiguousarray(coefficients, dtype=float)
    if coefficients.shape not in ((3, 3), (4, 3)):
        raise DimensionError("current.coefficients()", (3, 3), coefficients.shape)
    th = model.thrusters
    a = model._a
    xi, zeta, thrust, f_td = _integrate_period_kernel(
        float(t), xi, zeta, thrust, f_command, period, int(substeps), coefficients,
        th.B, th.lower, th.upper, float(th.time_constant), float(th.efficiency),
        a.mount_rotation, a.mount_position, a.dh, a.I_rb, a.I_a, a.I_total, a.restoring,
        a.D_quadratic, a.D_lift, a.link_hydro, a.rho, a.strips,
    )  # fmt: skip
    return PeriodResult(xi, zeta, thrust, f_td)
