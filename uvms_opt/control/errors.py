"""The tracking errors (16)–(19): joint-space e, ė and end-effector e_E (docs/model.md §9).

:func:`tracking_errors` gives the errors alone; :func:`tracking_terms` also
M*(ξ̂) and n*(ξ̂, ζ̂), everything of the nominal model a law needs at the
estimate, from one compiled call (:mod:`.law`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import DimensionError
from ..model.rotations import attitude_error, rzyx
from ..model.uvms import UVMSModel
from .base import Reference
from .law import _errors_and_model

__all__ = ["TrackingErrors", "tracking_errors", "tracking_terms"]


@dataclass(frozen=True, eq=False)
class TrackingErrors:
    """The errors of one state against the reference, and the kinematics behind them.

    Attributes
    ----------
    e
        ``[R_Bᵀ(η1 − η1d); 2 vec q(R_dᵀ R); q − q_d]`` (6+n,) [m, rad]: position
        in the body frame and attitude as twice the quaternion-error vector part
        (≈ the rotation vector, so a gain means the same on both), both
        consistent with the body-frame velocities of ζ.
    e_dot
        ``ζ − ζ_d`` (6+n,).
    e_E
        ``[p_E − p_Ed; 2 vec q(R_E R_Edᵀ)]`` (6,) [m, rad], in NED like J.
    jacobian
        J(ξ) of (1) (6, 6+n) at the state.
    """

    e: np.ndarray
    e_dot: np.ndarray
    e_E: np.ndarray
    jacobian: np.ndarray


def tracking_errors(
    model: UVMSModel, xi: np.ndarray, zeta: np.ndarray, reference: Reference
) -> TrackingErrors:
    """Errors of the state (ξ, ζ) against ``reference``, as (16)–(18) read in docs/model.md §9."""
    r_b = rzyx(xi[3], xi[4], xi[5])
    r_bd = rzyx(reference.xi[3], reference.xi[4], reference.xi[5])
    e = np.empty(model.n_dof)
    e[:3] = r_b.T @ (xi[:3] - reference.xi[:3])
    # 2 vec q(R_dᵀ R) = R_dᵀ · 2 vec q(R R_dᵀ): the NED error seen in the (desired) body frame
    e[3:6] = r_bd.T @ attitude_error(r_b, r_bd)
    e[6:] = xi[6:] - reference.xi[6:]
    rot_e, pos_e, jac = model.pose_and_jacobian(xi)
    e_E = np.empty(6)
    e_E[:3] = pos_e - reference.ee_position
    e_E[3:] = attitude_error(rot_e, reference.ee_rotation)
    return TrackingErrors(e, zeta - reference.zeta, e_E, jac)


def tracking_terms(
    model: UVMSModel, xi: np.ndarray, zeta: np.ndarray, reference: Reference
) -> tuple[TrackingErrors, np.ndarray, np.ndarray]:
    """:func:`tracking_errors`, M*(ξ) (6+n, 6+n) and n*(ξ, ζ) (6+n,) in still water.

    The same numbers as ``tracking_errors(model, xi, zeta, reference)``,
    ``model.mass_matrix(xi)`` and ``model.bias_forces(xi, zeta)``.

    Raises
    ------
    DimensionError
        ``xi`` or ``zeta`` not of shape (6+n,).
    """
    m = model.n_dof
    xi = np.ascontiguousarray(xi, dtype=float)
    zeta = np.ascontiguousarray(zeta, dtype=float)
    for name, v in (("xi", xi), ("zeta", zeta)):
        if v.shape != (m,):
            raise DimensionError(name, (m,), v.shape)
    a = model._a
    e, e_dot, e_E, jac, mass, bias = _errors_and_model(
        xi, zeta, np.ascontiguousarray(reference.xi, dtype=float),
        np.ascontiguousarray(reference.zeta, dtype=float),
        np.ascontiguousarray(reference.ee_position, dtype=float),
        np.ascontiguousarray(reference.ee_rotation, dtype=float),
        a.mount_rotation, a.mount_position, a.dh, a.I_rb, a.I_a, a.I_total, a.restoring,
        a.D_quadratic, a.D_lift, a.link_hydro, a.rho, a.strips,
    )  # fmt: skip
    return TrackingErrors(e, e_dot, e_E, jac), mass, bias
