r"""The proposed controller: feedback linearization (20) with IDC (24)–(28) and fuzzy (30)–(31).

.. math::

    u = M^*(\dot ζ_d − k_2 \dot e − k_1 e) + n^*(\hat ξ, \hat ζ) − J^T K_E e_E − \hat δ,
    \qquad u_c = u − (ρ \hat δ + ε),

with :math:`n^* = C^*\hat ζ + D^*\hat ζ + g^*` from the nominal model (which
knows neither current nor payload). On the nominal plant the errors obey (23),
:math:`\ddot e + k_2 \dot e + k_1 e + M^{*-1} J^T K_E e_E = M^{*-1} e_δ`.

:math:`K_E` is scaled to the inertia (SPEC §7): with ``ee_scaling =
"operational"`` (default), :math:`K_E = Λ_E(\hat ξ)\, \mathrm{diag}(k_E)`
with :math:`Λ_E = (J M^{*-1} J^T)^{-1}` the end-effector's operational-space
inertia, so that :math:`k_E` [1/s²] is the stiffness the end-effector term
adds to the end-effector's own acceleration (:math:`J M^{*-1} J^T K_E e_E =
\mathrm{diag}(k_E) e_E`) whatever the arm's configuration. ``"constant"``
takes :math:`K_E = \mathrm{diag}(k_E)` [N/m, N·m/rad] as printed.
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
from .errors import tracking_errors
from .fuzzy import FuzzyCompensator
from .idc import InertialDelayControl

__all__ = ["TrackingController", "TrackingGains"]

EeScaling = Literal["operational", "constant"]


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
    """

    k1: np.ndarray
    k2: np.ndarray
    k_E: np.ndarray
    ee_scaling: EeScaling = "operational"

    @classmethod
    def from_bandwidth(
        cls,
        omega: np.ndarray,
        k_E: np.ndarray,
        ee_scaling: EeScaling = "operational",
    ) -> TrackingGains:
        """Critically damped channels of natural frequency ω [rad/s]: k1 = ω², k2 = 2ω."""
        w = np.asarray(omega, dtype=float)
        return cls.make(w**2, 2.0 * w, k_E, ee_scaling)

    @classmethod
    def make(
        cls, k1: object, k2: object, k_E: object, ee_scaling: str = "operational", n_dof: int = 9
    ) -> TrackingGains:
        """Validated gains (scalars broadcast); field names as in the scenario file."""
        if ee_scaling not in ("operational", "constant"):
            raise ParameterError(
                "controller.ee_scaling",
                f"expected one of ['operational', 'constant'], got {ee_scaling!r}",
            )
        return cls(
            gain_vector(k1, n_dof, "controller.k1"),
            gain_vector(k2, n_dof, "controller.k2"),
            gain_vector(k_E, 6, "controller.k_E"),
            ee_scaling,  # type: ignore[arg-type]
        )


@njit(cache=True)
def _operational_force(M: np.ndarray, J: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Λ_E f = (J M^{-1} Jᵀ)^{-1} f (6,), for M (6+n, 6+n) and J (6, 6+n)."""
    lam_inv = J @ np.linalg.solve(M, np.ascontiguousarray(J.T))  # (6, 6)
    return np.linalg.solve(lam_inv, f)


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

    def reset(self) -> None:  # noqa: D102
        if self.idc is not None:
            self.idc.reset()

    def end_effector_force(self, M: np.ndarray, jac: np.ndarray, e_E: np.ndarray) -> np.ndarray:
        """K_E e_E (6,): the end-effector wrench of the law, before Jᵀ."""
        f = self.gains.k_E * e_E
        if self.gains.ee_scaling == "operational":
            f = _operational_force(M, jac, f)
        return f

    def compute(  # noqa: D102
        self, t: float, estimate: StateEstimate, reference: Reference, tau_prev: np.ndarray
    ) -> ControlOutput:
        xi, zeta = estimate.xi, estimate.zeta
        err = tracking_errors(self.model, xi, zeta, reference)
        g = self.gains
        M = self.model.mass_matrix(xi)
        n = self.model.bias_forces(xi, zeta)
        u = M @ (reference.zeta_dot - g.k2 * err.e_dot - g.k1 * err.e) + n
        if g.k_E.any():
            u -= err.jacobian.T @ self.end_effector_force(M, err.jacobian, err.e_E)
        delta_hat = self._zero
        if self.idc is not None:
            delta_hat = self.idc.update(M, zeta, n, np.asarray(tau_prev, dtype=float))
            u -= delta_hat
        u_fuzzy = self._zero
        if self.fuzzy is not None:
            u_fuzzy = self.fuzzy.compensation(err.e, delta_hat)
        return ControlOutput(
            u_c=u - u_fuzzy, u=u, delta_hat=delta_hat, u_fuzzy=u_fuzzy,
            e=err.e, e_dot=err.e_dot, e_E=err.e_E,
        )  # fmt: skip
