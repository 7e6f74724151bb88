"""The vehicle's matrices of Appendix A: M_RB, M_A, quadratic drag and lift.

Force convention: the hydrodynamic force on the right-hand side is
``D_quadratic @ (|ν_r| ∘ ν_r) + u_r · D_lift @ ν_r`` with the raw (mostly
negative) coefficients of Table A1 in the matrix positions of Appendix A, so
the damping term of (3) on the left-hand side is its negative (docs/model.md §4).
"""

from __future__ import annotations

import numpy as np

from .parameters import AddedMassCoefficients, DragCoefficients, LiftCoefficients
from .spatial import spatial_inertia_at

__all__ = [
    "added_mass_matrix",
    "lift_matrix",
    "quadratic_drag_matrix",
    "rigid_body_mass_matrix",
]


def rigid_body_mass_matrix(mass: float, inertia: np.ndarray, r_g: np.ndarray) -> np.ndarray:
    """M_RB (6, 6) at the body origin: ``H(r_g)ᵀ diag(m I₃, I_g) H(r_g)``.

    Parameters
    ----------
    mass
        [kg].
    inertia
        Principal moments about the CG [kg·m²], shape (3,), body-axis aligned.
    r_g
        CG in the body frame [m], shape (3,).
    """
    m_cg = np.zeros((6, 6))
    m_cg[:3, :3] = mass * np.eye(3)
    m_cg[3:, 3:] = np.diag(inertia)
    return spatial_inertia_at(m_cg, r_g)


def added_mass_matrix(c: AddedMassCoefficients) -> np.ndarray:
    """M_A (6, 6) of Appendix A: the negated derivatives in their matrix positions."""
    m_a = np.zeros((6, 6))
    m_a[0, 0] = c.X_udot
    m_a[1, 1] = c.Y_vdot
    m_a[1, 5] = c.Y_rdot
    m_a[2, 2] = c.Z_wdot
    m_a[2, 4] = c.Z_qdot
    m_a[3, 3] = c.K_pdot
    m_a[4, 2] = c.M_wdot
    m_a[4, 4] = c.M_qdot
    m_a[5, 1] = c.N_vdot
    m_a[5, 5] = c.N_rdot
    return -m_a


def quadratic_drag_matrix(c: DragCoefficients) -> np.ndarray:
    """D'_NL (6, 6): force_i = Σ_j D'_NL[i, j] |ν_r,j| ν_r,j (raw coefficients, Table A1)."""
    d = np.zeros((6, 6))
    d[0, 0] = c.X_uu
    d[1, 1] = c.Y_vv
    d[1, 5] = c.Y_rr
    d[2, 2] = c.Z_ww
    d[2, 4] = c.Z_qq
    d[3, 3] = c.K_pp
    d[4, 2] = c.M_ww
    d[4, 4] = c.M_qq
    d[5, 1] = c.N_vv
    d[5, 5] = c.N_rr
    return d


def lift_matrix(c: LiftCoefficients) -> np.ndarray:
    """D'_L (6, 6): force = u_r · D'_L ν_r (raw coefficients, Table A1)."""
    d = np.zeros((6, 6))
    d[1, 1] = c.Y_uv
    d[1, 5] = c.Y_ur
    d[2, 2] = c.Z_uw
    d[2, 4] = c.Z_uq
    d[4, 2] = c.M_uw
    d[4, 4] = c.M_uq
    d[5, 1] = c.N_uv
    d[5, 5] = c.N_ur
    return d
