"""The tracking errors (16)–(19): joint-space e, ė and end-effector e_E (docs/model.md §9)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.rotations import attitude_error, rzyx
from ..model.uvms import UVMSModel
from .base import Reference

__all__ = ["TrackingErrors", "tracking_errors"]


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
