r"""The error dynamics (23) of the tracking law (20), linearized at a configuration.

On the nominal plant, with the whole command applied, the law (20) leaves

.. math::

    \ddot e + K_2 \dot e + K_1 e + M^{*-1} J^T K_E e_E = M^{*-1} e_δ

(docs/model.md §9, §10). Around a configuration ξ the end-effector error is linear in e:
``e = [R_Bᵀ Δη1; body-frame rotation vector; Δq]`` has the units and frames
of ζ (body-frame velocities integrated over a small step), and J maps ζ to
``[ṗ_E; ω_E]`` in NED, so :math:`e_E = J(ξ) e + O(|e|²)` (the attitude part
of e_E is twice the quaternion-error vector part, the rotation vector to
first order; ``tests/test_analysis.py`` checks it against
:func:`~uvms_opt.control.tracking_errors`). With the state x = [e; ė],

.. math::

    \dot x = \begin{bmatrix} 0 & I \\ −K_{\mathrm{eff}} & −K_2 \end{bmatrix} x
           + \begin{bmatrix} 0 \\ M^{*-1} \end{bmatrix} e_δ,
    \qquad K_{\mathrm{eff}}(ξ) = K_1 + M^{*-1} J^T K_E J,

and with the operational scaling :math:`K_E = Λ_E \mathrm{diag}(k_E)`,
:math:`Λ_E = (J M^{*-1} J^T)^{-1}`, the coupling :math:`M^{*-1}J^TΛ_E J` is
the M*-orthogonal projector on the end-effector directions: there the
stiffness is k1 + k_E at the damping k2, elsewhere k1 at k2. The roll row is
kept as (23) writes it; on the real vehicle roll is not actuated
(:mod:`uvms_opt.analysis.loop` linearizes the real, sampled loop).

**Loops per channel.** :func:`channel_loops` breaks each actuated channel i
at the plant input of the decoupled (diagonal) channel of (23):

.. math::

    L_i(s) = \frac{k_{2,i} s + K_{\mathrm{eff},ii}}{s^2}\; A_i(s)\; D(s),
    \qquad A_i = \frac{H_i}{1 + G_f (H_i − 1)},\quad
    H_i = \frac{η}{1 + T_c s},

the double integrator that feedback linearization leaves, the PD law, the
actuator as IDC sees it (thruster lag T_c and efficiency η on the vehicle's
channels; IDC compares the commanded with the effect and feeds the
difference back through G_f, so A_i(0) = 1; A_i = 1 on the joints, whose
torques are delivered at once) and the sample-and-hold's delay Δt/2 as a
second-order Padé approximant D(s). The EKF is not in L_i (its poles are
reported apart, and the sampled whole loop includes it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import control as ct
import numpy as np

from ..control.tracking import TrackingController, TrackingGains
from ..exceptions import DimensionError
from ..model.coordinates import coordinate_names
from ..model.uvms import UVMSModel

__all__ = [
    "ChannelLoop",
    "ErrorDynamics",
    "ErrorDynamicsPath",
    "channel_loops",
    "end_effector_stiffness",
    "error_dynamics",
    "error_dynamics_along",
]


def end_effector_stiffness(model: UVMSModel, gains: TrackingGains, xi: np.ndarray) -> np.ndarray:
    """K_E (6, 6) of the law at ξ: the end-effector wrench is ``K_E e_E``.

    Formed by the controller itself (:meth:`TrackingController.end_effector_force`
    on unit errors), so it is the matrix the implementation applies:
    ``Λ_E(ξ) diag(k_E)`` [N/m, N·m/rad] with the operational scaling,
    ``diag(k_E)`` with the constant one.
    """
    xi = np.asarray(xi, dtype=float)
    ctrl = TrackingController(model, gains, 1.0)
    M = model.mass_matrix(xi)
    jac = model.jacobian(xi)
    return np.column_stack([ctrl.end_effector_force(M, jac, e) for e in np.eye(6)])


@dataclass(frozen=True, eq=False)
class ErrorDynamics:
    """(23) linearized at one configuration.

    Attributes
    ----------
    xi
        The configuration (6+n,) [m, rad].
    stiffness
        K_eff = K1 + M*⁻¹ Jᵀ K_E J (6+n, 6+n) [1/s²].
    system
        ``control.StateSpace`` of x = [e; ė] (2(6+n) states), input e_δ
        (6+n) [N, N·m], output e (6+n) [m, rad].
    poles
        Eigenvalues of A (2(6+n),) [1/s], sorted by damping.
    natural_frequency
        |p| per pole [rad/s] (``control.damp``).
    damping
        Damping ratio −Re p/|p| per pole [-].
    """

    xi: np.ndarray
    stiffness: np.ndarray
    system: ct.StateSpace
    poles: np.ndarray
    natural_frequency: np.ndarray
    damping: np.ndarray

    @property
    def least_damping(self) -> float:
        """The smallest damping ratio of the poles [-]."""
        return float(self.damping.min())

    @property
    def slowest_pole(self) -> float:
        """The largest real part of the poles [1/s] (negative: stable)."""
        return float(self.poles.real.max())


def error_dynamics(model: UVMSModel, gains: TrackingGains, xi: np.ndarray) -> ErrorDynamics:
    """(23) linearized at ξ (6+n,) with the nominal model's M*, J and the law's K_E."""
    xi = np.asarray(xi, dtype=float)
    m = model.n_dof
    if xi.shape != (m,):
        raise DimensionError("xi", (m,), xi.shape)
    M = model.mass_matrix(xi)
    jac = model.jacobian(xi)
    K_E = end_effector_stiffness(model, gains, xi)
    M_inv = np.linalg.inv(M)
    K_eff = np.diag(gains.k1) + M_inv @ jac.T @ K_E @ jac  # (m, m)
    A = np.zeros((2 * m, 2 * m))
    A[:m, m:] = np.eye(m)
    A[m:, :m] = -K_eff
    A[m:, m:] = -np.diag(gains.k2)
    B = np.zeros((2 * m, m))
    B[m:] = M_inv
    C = np.hstack([np.eye(m), np.zeros((m, m))])
    names = coordinate_names(model.n_joints)
    sys = ct.ss(
        A, B, C, np.zeros((m, m)),
        inputs=[f"e_delta_{c}" for c in names], outputs=[f"e_{c}" for c in names],
        states=[f"e_{c}" for c in names] + [f"e_dot_{c}" for c in names],
        name="error_dynamics_23",
    )  # fmt: skip
    wn, zeta, poles = ct.damp(sys, doprint=False)
    order = np.lexsort((wn, zeta))
    return ErrorDynamics(xi.copy(), K_eff, sys, poles[order], wn[order], zeta[order])


@dataclass(frozen=True, eq=False)
class ErrorDynamicsPath:
    """(23) at configurations along a trajectory.

    Attributes
    ----------
    time
        Times of the configurations (p,) [s].
    points
        :class:`ErrorDynamics` per configuration.
    """

    time: np.ndarray
    points: tuple[ErrorDynamics, ...]

    @property
    def least_damping(self) -> np.ndarray:
        """Least damping ratio per configuration (p,) [-]."""
        return np.array([p.least_damping for p in self.points])

    @property
    def slowest_pole(self) -> np.ndarray:
        """Largest real part of the poles per configuration (p,) [1/s]."""
        return np.array([p.slowest_pole for p in self.points])

    @property
    def poles(self) -> np.ndarray:
        """Poles (p, 2(6+n)) [1/s]."""
        return np.array([p.poles for p in self.points])


def error_dynamics_along(
    model: UVMSModel, gains: TrackingGains, time: Sequence[float], xi: np.ndarray
) -> ErrorDynamicsPath:
    """(23) at each configuration ``xi`` (p, 6+n) of a trajectory at ``time`` (p,) [s]."""
    xi = np.atleast_2d(np.asarray(xi, dtype=float))
    t = np.asarray(time, dtype=float)
    if t.shape != (xi.shape[0],):
        raise DimensionError("time", (xi.shape[0],), t.shape)
    return ErrorDynamicsPath(t, tuple(error_dynamics(model, gains, x) for x in xi))


@dataclass(frozen=True, eq=False)
class ChannelLoop:
    """The loop transfer of one decoupled channel of (23) and its margins.

    Attributes
    ----------
    channel
        Coordinate name (``"x"``, …, ``"q3"``).
    loop
        L_i(s), a ``control.TransferFunction`` (module docstring).
    gain_margin
        Gain margin [-] (inf when the phase never crosses −180°).
    phase_margin
        Phase margin [deg].
    gain_crossover
        Frequency where |L| = 1 [rad/s].
    phase_crossover
        Frequency where the phase is −180° [rad/s] (nan if none).
    stability_margin
        Least distance of the Nyquist curve to −1 [-].
    """

    channel: str
    loop: ct.TransferFunction
    gain_margin: float
    phase_margin: float
    gain_crossover: float
    phase_crossover: float
    stability_margin: float


def channel_loops(
    model: UVMSModel,
    gains: TrackingGains,
    xi: np.ndarray,
    T: float | None,
    dt: float,
    pade_order: int = 2,
) -> list[ChannelLoop]:
    """L_i(s) and margins of each actuated channel at ξ (module docstring).

    Parameters
    ----------
    model
        The nominal model; its thrusters give T_c and η (docs/model.md §11).
    gains
        k1, k2, K_E.
    xi
        Configuration (6+n,) [m, rad].
    T
        IDC time constant [s], or None (no IDC: the actuator is H_i itself).
    dt
        Control period [s]; the hold's delay is dt/2.
    pade_order
        Order of the Padé approximant of the delay.
    """
    ed = error_dynamics(model, gains, xi)
    th = model.thrusters
    s = ct.tf("s")
    num, den = ct.pade(0.5 * dt, pade_order)
    delay = ct.tf(num, den)
    lag = ct.tf([float(th.efficiency)], [float(th.time_constant), 1.0])
    thruster_actuator = lag
    if T is not None:
        g_f = ct.tf([1.0], [float(T), 1.0])
        thruster_actuator = ct.minreal(lag / (1 + g_f * (lag - 1)), verbose=False)
    names = coordinate_names(model.n_joints)
    out = []
    for i in np.flatnonzero(th.actuated):
        act = thruster_actuator if i < 6 else ct.tf([1.0], [1.0])
        L = (gains.k2[i] * s + ed.stiffness[i, i]) / s**2 * act * delay
        gm, pm, sm, wpc, wgc, _wms = ct.stability_margins(L, returnall=False)
        out.append(
            ChannelLoop(
                channel=names[i], loop=L, gain_margin=float(gm), phase_margin=float(pm),
                gain_crossover=float(wgc), phase_crossover=float(wpc),
                stability_margin=float(sm),
            )
        )  # fmt: skip
    return out
