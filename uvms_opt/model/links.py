"""The manipulator's links as cylinders: rigid inertia, added mass (docs/model.md §4).

Link k is a uniform solid cylinder of length l and diameter d from the origin
of frame k along +x_k. Inertias are returned as 6×6 spatial inertias at the
frame origin, in frame-k axes, ordering ``[linear; angular]``.
"""

from __future__ import annotations

import math

import numpy as np

from .parameters import LinkParameters
from .spatial import spatial_inertia_at

__all__ = ["link_added_mass", "link_rigid_inertia", "link_volume"]


def link_volume(link: LinkParameters) -> float:
    """Displaced volume π r² l [m³]."""
    return math.pi * (0.5 * link.diameter) ** 2 * link.length


def link_rigid_inertia(link: LinkParameters) -> np.ndarray:
    """Rigid-body spatial inertia (6, 6) at the frame origin.

    About the middle: I_xx = m r²/2, I_yy = I_zz = m (3 r² + l²)/12.
    """
    m, r, l = link.mass, 0.5 * link.diameter, link.length
    m_c = np.diag([m, m, m, 0.5 * m * r * r, m * (3 * r * r + l * l) / 12.0, 0.0])
    m_c[5, 5] = m_c[4, 4]
    return spatial_inertia_at(m_c, np.array([0.5 * l, 0.0, 0.0]))


def link_added_mass(link: LinkParameters, rho: float) -> np.ndarray:
    """Added mass (6, 6) at the frame origin.

    ``diag(0.1ρV, ρV, ρV, 0, ρVl²/12, ρVl²/12)`` about the link's middle, moved
    to the origin; V = π r² l (docs/model.md §4).
    """
    mv = rho * link_volume(link)
    l2 = link.length**2
    m_c = np.diag([0.1 * mv, mv, mv, 0.0, mv * l2 / 12.0, mv * l2 / 12.0])
    return spatial_inertia_at(m_c, np.array([0.5 * link.length, 0.0, 0.0]))
