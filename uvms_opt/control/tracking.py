r"""The proposed controller: feedback linearization (20) with IDC (24)–(28) and fuzzy (30)–(31).

.. math::

    u = M^*(\dot ζ_d − k_2 \dot e − k_1 e) + n^*(\hat ξ, \hat ζ) − J^T K_E e_E − \hat δ,
    \qquad u_c = u − (ρ \hat δ + ε),

with :math:`n^* = C^*\hat ζ + D^*\hat ζ + g^*` from the nominal model (which
knows neither current nor payload). On the nominal plant the errors obey (23),
:math:`\ddot e + k_2 \dot e + k_1 e + M^{*-1} J^T K_E e_E = M^{*-1} e_δ`.

:math:`K_E` is scaled to the inertia (docs/model.md §9): with ``ee_scaling =
"operational"`` (default), :math:`K_E = Λ_E(\hat ξ)\, \mathrm{diag}(k_E)`
with :math:`Λ_E = (J M^{*-1} J^T)^{-1}` the end-effector's operational-space
inertia, so that :math:`k_E` [1/s²] is the stiffness the end-effector term
adds to the end-effector's own acceleration (:math:`J M^{*-1} J^T K_E e_E =
\mathrm{diag}(k_E) e_E`) whatever the arm's configuration. ``"constant"``
takes :math:`K_E = \mathrm{diag}(k_E)` [N/m, N·m/rad] as printed.

**The end-effector position with priority** (``ee_law = "priority"``;
docs/model.md §9). Roll is not actuated, so the force the law asks on roll is
dropped by the allocator and the roll the plant takes moves the end-effector;
with ``ee_law = "term"`` (default, the reading of (20) as printed) the Jᵀ K_E e_E
term has to take that back against the joint-space tracking of the roll-free
plan, and on the ideal plant it leaves 10.9 mm. The priority law instead commands the
end-effector position's acceleration exactly through the underactuated
dynamics: with the roll row of :math:`M^* \dot ζ + n^* − \hat δ = τ` (τ_φ = 0)
solved for the roll acceleration,

.. math::

    \dot ζ_φ = −M_{φφ}^{-1}(M_{φa} \dot ζ_a + c_φ),\qquad
    \ddot p_E = \bar J \dot ζ_a + b,\qquad
    \bar J = J_{p,a} − J_{p,φ} M_{φφ}^{-1} M_{φa},\qquad
    b = \dot J_p ζ − J_{p,φ} M_{φφ}^{-1} c_φ

(a the eight actuated coordinates, φ the roll, ζ_φ its rate p,
:math:`c = n^* − \hat δ`), the actuated
accelerations are :math:`\dot ζ_a = a_0 + \bar J^{\#}(\ddot p_E^* − b − \bar J a_0)`
with :math:`\bar J^{\#} = \bar M^{-1}\bar J^T(\bar J \bar M^{-1} \bar J^T)^{-1}`
the inverse consistent with the reduced inertia :math:`\bar M` (the Schur
complement of :math:`M_{φφ}`), :math:`\ddot p_E^* = \ddot p_{Ed} − 2\sqrt{k_E}\,
\dot e_p − k_E e_p` and :math:`a_0` the joint-space acceleration of (20) with
the orientation part of the end-effector term. The joint-space tracking then
acts only where it does not move the end-effector position; :math:`\bar J`
has rank 3 in every configuration (the vehicle translates), so the law has no
singularity. The force is :math:`u = M^* [\dot ζ_a; \dot ζ_φ] + c` (u_φ = 0).
On the ideal plant it holds the end-effector within 0.2 mm; on the full plant
(payload, current, model error, noise, lag together) the arm steers the
passive roll and the orientation error grows three to eight times, so the
shipped scenarios keep ``"term"`` (docs/model.md §9,
``analysis/ee_law.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numba import njit

from ..estimation.base import StateEstimate
from ..exceptions import DimensionError, ParameterError
from ..model.uvms import UVMSModel
from ..validation import gain_vector
from .base import Controller, ControlOutput, Reference
from .errors import TrackingErrors, tracking_terms
from .fuzzy import FuzzyCompensator
from .idc import InertialDelayControl
from .law import _float_vectors, _operational_force, _pose_arrays, _proposed_law

__all__ = ["EE_LAWS", "TrackingController", "TrackingGains"]

_JDOT_STEP = 1e-6  # time step of the central difference for J̇ ζ [s]

EeScaling = Literal["operational", "constant"]
EeLaw = Literal["term", "priority"]
EE_LAWS: tuple[str, ...] = ("term", "priority")
"""How the end-effector error enters the law (see the module docstring)."""


@dataclass(frozen=True, eq=False)
class TrackingGains:
    """Gains of the tracking law (20), diagonal.

    Attributes
    ----------
    k1
        Position gains (6+n,) [1/s²] (ω² for a critically damped channel).
    k2
        Velocity gains (6+n,) [1/s] (2ω).
    k_E
        End-effector gains (6,): [1/s²] with ``ee_scaling="operational"``,
        [N/m, N·m/rad] with ``"constant"``.
    ee_scaling
        How K_E is formed (see the module docstring).
    ee_law
        ``"term"`` (Jᵀ K_E e_E added to (20) as printed) or ``"priority"``
        (the end-effector position first, through the underactuated
        dynamics); see the module docstring.
    """

    k1: np.ndarray
    k2: np.ndarray
    k_E: np.ndarray
    ee_scaling: EeScaling = "operational"
    ee_law: EeLaw = "term"

    @classmethod
    def from_bandwidth(
        cls,
        omega: np.ndarray,
        k_E: np.ndarray,
        ee_scaling: EeScaling = "operational",
        ee_law: EeLaw = "term",
    ) -> TrackingGains:
        """Critically damped channels of natural frequency ω [rad/s]: k1 = ω², k2 = 2ω."""
        w = np.asarray(omega, dtype=float)
        return cls.make(w**2, 2.0 * w, k_E, ee_scaling, ee_law=ee_law)

    @classmethod
    def make(
        cls,
        k1: object,
        k2: object,
        k_E: object,
        ee_scaling: str = "operational",
        n_dof: int | None = None,
        ee_law: str = "term",
    ) -> TrackingGains:
        """Validated gains; field names as in the scenario file.

        ``n_dof`` (6 + n) is the size of k1 and k2; None: that of whichever is
        a vector (a scalar is broadcast to it).
        """
        if n_dof is None:
            sizes = [
                len(k)
                for k in (k1, k2)
                if isinstance(k, list | tuple) or (isinstance(k, np.ndarray) and k.ndim > 0)
            ]
            if not sizes:
                raise ParameterError(
                    "controller.k1", "scalar k1 and k2 need n_dof (6 + n_joints) to broadcast"
                )
            n_dof = int(sizes[0])
        for field, value, accepted in (
            ("ee_scaling", ee_scaling, ("operational", "constant")),
            ("ee_law", ee_law, EE_LAWS),
        ):
            if value not in accepted:
                raise ParameterError(
                    f"controller.{field}", f"expected one of {list(accepted)}, got {value!r}"
                )
        if ee_law == "priority" and ee_scaling != "operational":
            raise ParameterError(
                "controller.ee_scaling",
                "ee_law = 'priority' takes k_E as an acceleration gain [1/s²]: "
                "expected 'operational'",
            )
        return cls(
            gain_vector(k1, n_dof, "controller.k1"),
            gain_vector(k2, n_dof, "controller.k2"),
            gain_vector(k_E, 6, "controller.k_E"),
            ee_scaling,  # type: ignore[arg-type]
            ee_law,  # type: ignore[arg-type]
        )


@njit(cache=True)
def _priority_force(
    M: np.ndarray,
    c: np.ndarray,
    J_p: np.ndarray,
    b0: np.ndarray,
    a0: np.ndarray,
    p_ddot: np.ndarray,
    act: np.ndarray,
    un: np.ndarray,
) -> np.ndarray:
    """The force u (6+n,) of the priority law (module docstring).

    M (6+n, 6+n), c = n* − δ̂ (6+n,), J_p the position rows of J (3, 6+n), b0 =
    J̇_p ζ (3,), a0 the joint-space acceleration (6+n,), p_ddot the commanded
    end-effector acceleration (3,) [m/s²], act/un the actuated and unactuated
    coordinates' indices.
    """
    M_au = np.ascontiguousarray(M[act][:, un])
    M_uu = np.ascontiguousarray(M[un][:, un])
    G = np.linalg.solve(M_uu, np.ascontiguousarray(M[un][:, act]))  # M_φφ⁻¹ M_φa
    c_u = np.linalg.solve(M_uu, c[un])
    M_bar = np.ascontiguousarray(M[act][:, act]) - M_au @ G  # reduced inertia
    J_u = np.ascontiguousarray(J_p[:, un])
    J_bar = np.ascontiguousarray(J_p[:, act]) - J_u @ G  # p̈_E = J̄ ζ̇_a + b
    b = b0 - J_u @ c_u
    X = np.linalg.solve(M_bar, np.ascontiguousarray(J_bar.T))  # M̄⁻¹ J̄ᵀ (8, 3)
    x = a0[act]
    x = x + X @ np.linalg.solve(J_bar @ X, p_ddot - b - J_bar @ x)
    acc = np.empty(M.shape[0])
    acc[act] = x
    acc[un] = -(G @ x) - c_u
    return M @ acc + c


class TrackingController(Controller):
    """Feedback linearization (20), with IDC and the fuzzy compensator when given.

    Parameters
    ----------
    model
        The controller's nominal model (M*, n*, J).
    gains
        k1, k2, K_E.
    dt
        Control period [s].
    idc
        The disturbance estimator, or None (δ̂ = 0: plain computed torque).
    fuzzy
        The compensator of (30), or None (u_c = u).
    """

    def __init__(
        self,
        model: UVMSModel,
        gains: TrackingGains,
        dt: float,
        idc: InertialDelayControl | None = None,
        fuzzy: FuzzyCompensator | None = None,
    ) -> None:
        if not dt > 0.0:
            raise ParameterError("dt", f"must be > 0 [s], got {dt}")
        if gains.k1.shape != (model.n_dof,):
            raise DimensionError("controller.k1", (model.n_dof,), gains.k1.shape)
        if idc is not None and idc.n_dof != model.n_dof:
            raise DimensionError("idc", (model.n_dof,), (idc.n_dof,))
        self.model = model
        self.gains = gains
        self.dt = float(dt)
        self.idc = idc
        self.fuzzy = fuzzy
        self._zero = np.zeros(model.n_dof)
        actuated = model.thrusters.actuated
        self._act = np.flatnonzero(actuated)
        self._un = np.flatnonzero(~actuated)
        self._kd_E = 2.0 * np.sqrt(gains.k_E[:3])  # critically damped end-effector position
        self._zero_matrix = np.zeros((model.n_dof, model.n_dof))  # the kernel's unused inputs
        self._no_fuzzy = (np.zeros((2, model.n_dof)), np.zeros((0, 2), dtype=np.int64),
                          np.zeros(model.n_dof))  # fmt: skip

    def reset(self) -> None:  # noqa: D102
        if self.idc is not None:
            self.idc.reset()

    def end_effector_force(self, M: np.ndarray, jac: np.ndarray, e_E: np.ndarray) -> np.ndarray:
        """K_E e_E (6,): the end-effector wrench of the law, before Jᵀ."""
        f = self.gains.k_E * e_E
        if self.gains.ee_scaling == "operational":
            f = _operational_force(M, jac, f)
        return f

    def _priority(
        self,
        xi: np.ndarray,
        zeta: np.ndarray,
        err: TrackingErrors,
        reference: Reference,
        M: np.ndarray,
        c: np.ndarray,
        a0: np.ndarray,
    ) -> np.ndarray:
        """The force u of the priority law: the end-effector position first (module docstring)."""
        if reference.ee_velocity is None or reference.ee_acceleration is None:
            raise ParameterError(
                "reference", "ee_law = 'priority' needs ee_velocity and ee_acceleration"
            )
        jac = err.jacobian
        e_ori = err.e_E.copy()
        e_ori[:3] = 0.0  # the orientation stays a term of the joint-space acceleration
        if (self.gains.k_E[3:] * e_ori[3:]).any():
            a0 = a0 - np.linalg.solve(M, jac.T @ self.end_effector_force(M, jac, e_ori))
        # J̇_p ζ by a central difference along ξ̇ = J_ξ(ξ) ζ
        h = _JDOT_STEP
        xi_dot = self.model.xi_dot(xi, zeta)
        j_p = self.model.jacobian(xi + h * xi_dot)[:3] - self.model.jacobian(xi - h * xi_dot)[:3]
        b0 = j_p @ zeta / (2.0 * h)
        e_v = jac[:3] @ zeta - reference.ee_velocity[:3]
        p_ddot = reference.ee_acceleration[:3] - self._kd_E * e_v - self.gains.k_E[:3] * err.e_E[:3]
        return _priority_force(M, c, jac[:3], b0, a0, p_ddot, self._act, self._un)

    def compute(  # noqa: D102
        self, t: float, estimate: StateEstimate, reference: Reference, tau_prev: np.ndarray
    ) -> ControlOutput:
        out = self._compiled(estimate, reference, tau_prev)
        if out is not None:
            return out
        xi, zeta = estimate.xi, estimate.zeta
        err, M, n = tracking_terms(self.model, xi, zeta, reference)
        g = self.gains
        delta_hat = self._zero
        if self.idc is not None:
            delta_hat = self.idc.update(M, zeta, n, np.asarray(tau_prev, dtype=float))
        a0 = reference.zeta_dot - g.k2 * err.e_dot - g.k1 * err.e
        if g.ee_law == "priority":
            u = self._priority(xi, zeta, err, reference, M, n - delta_hat, a0)
        else:
            u = M @ a0 + n - delta_hat
            if g.k_E.any():
                u -= err.jacobian.T @ self.end_effector_force(M, err.jacobian, err.e_E)
        u_fuzzy = self._zero
        if self.fuzzy is not None:
            u_fuzzy = self.fuzzy.compensation(err.e, delta_hat)
        return ControlOutput(
            u_c=u - u_fuzzy, u=u, delta_hat=delta_hat, u_fuzzy=u_fuzzy,
            e=err.e, e_dot=err.e_dot, e_E=err.e_E,
        )  # fmt: skip

    def _compiled(
        self, estimate: StateEstimate, reference: Reference, tau_prev: np.ndarray
    ) -> ControlOutput | None:
        """:meth:`compute` in one kernel (:mod:`.law`), or None where it does not apply.

        It applies to the end-effector term (``ee_law = "term"``) with the exact
        fuzzy system (or none), on float vectors of the right shapes; the same
        numbers as the Python step, whose checks and errors the rest goes through.
        """
        g, idc, fuzzy = self.gains, self.idc, self.fuzzy
        if g.ee_law != "term" or (fuzzy is not None and fuzzy.discretization is not None):
            return None
        if not _float_vectors(self._zero.shape, estimate.xi, estimate.zeta, reference.xi,
                              reference.zeta, reference.zeta_dot, tau_prev):  # fmt: skip
            return None
        if not _pose_arrays(reference):
            return None
        a = self.model._a
        zero = self._zero
        if idc is not None:
            prev = idc._prev
            beta, dt, d_prev = idc.beta, idc.dt, idc.delta_hat
            M0, zeta0, n0 = prev if prev is not None else (self._zero_matrix, zero, zero)
        else:
            prev, beta, dt, d_prev = None, zero, 1.0, zero
            M0, zeta0, n0 = self._zero_matrix, zero, zero
        if fuzzy is not None:
            f_params, f_pairs, f_eps = fuzzy._params, fuzzy._pairs, fuzzy._epsilon
        else:
            f_params, f_pairs, f_eps = self._no_fuzzy
        ok, rows, e_E, M, n = _proposed_law(
            estimate.xi, estimate.zeta, reference.xi, reference.zeta, reference.zeta_dot,
            reference.ee_position, reference.ee_rotation, tau_prev, g.k1, g.k2, g.k_E,
            g.ee_scaling == "operational", idc is not None, beta, dt, d_prev,
            prev is not None, M0, zeta0, n0, fuzzy is not None, f_params, f_pairs, f_eps,
            a.mount_rotation, a.mount_position, a.dh, a.I_rb, a.I_a, a.I_total, a.restoring,
            a.D_quadratic, a.D_lift, a.link_hydro, a.rho, a.strips,
        )  # fmt: skip
        if not ok:
            return None  # NaN in e with the fuzzy term: the Python step raises it
        u_c, u, d, u_fuzzy, e, e_dot = rows  # views of the kernel's fresh array
        if idc is not None:
            idc.delta_hat = d
            idc._prev = (M, estimate.zeta.copy(), n)
            d = d.copy()
        else:
            d = zero
        if fuzzy is None:
            u_fuzzy = zero
        return ControlOutput(u_c=u_c, u=u, delta_hat=d, u_fuzzy=u_fuzzy, e=e, e_dot=e_dot,
                             e_E=e_E)  # fmt: skip
