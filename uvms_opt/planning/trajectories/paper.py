"""The paper's two references of §5.1 (Table 5): the straight line and the circle."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from .paths import CirclePath, LinePath
from .profiles import HalfSineProfile
from .trajectory import Trajectory

__all__ = ["paper_circle", "paper_line"]

#: Line of §5.1 (docs/model.md §8): direction in NED (normalized), length [m], phases [s].
LINE_DIRECTION = (1.0, 0.5, 0.5)
LINE_LENGTH = 7.0
LINE_PHASES = (10.0, 10.0, 10.0)
#: Circle of §5.1 (docs/model.md §8): diameter [m], phases [s]; one turn during the cruise.
CIRCLE_DIAMETER = 2.24
CIRCLE_PHASES = (10.0, 30.0, 10.0)


def paper_line(p0: npt.ArrayLike, R0: npt.ArrayLike) -> Trajectory:
    """The straight-line reference of §5.1 (docs/model.md §8).

    7.0 m along ``normalize(1, 0.5, 0.5)`` in NED from p0, half-sine profile
    10/10/10 s (T = 30 s, v_c = 0.35 m/s), orientation held at R0.

    Parameters
    ----------
    p0
        Initial end-effector position in NED [m], shape (3,).
    R0
        Initial (held) end-effector orientation, shape (3, 3).
    """
    return Trajectory(
        LinePath(p0, LINE_DIRECTION),
        HalfSineProfile.from_length(LINE_LENGTH, *LINE_PHASES),
        np.asarray(R0, dtype=float),
    )


def paper_circle(p0: npt.ArrayLike, R0: npt.ArrayLike) -> Trajectory:
    """The circular reference of §5.1 (docs/model.md §8).

    Diameter 2.24 m (R = 1.12 m) starting at p0 with initial tangent +x_I and
    normal n = (y_I + z_I)/√2, half-sine profile 10/30/10 s (T = 50 s) with
    v_c = π·2.24/30 ≈ 0.2346 m/s: one turn during the cruise, 4/3 turns in all.

    Parameters
    ----------
    p0
        Initial end-effector position in NED [m], shape (3,).
    R0
        Initial (held) end-effector orientation, shape (3, 3).
    """
    t_a, t_c, t_d = CIRCLE_PHASES
    h = math.sqrt(0.5)
    return Trajectory(
        CirclePath(p0, (1.0, 0.0, 0.0), (0.0, h, h), 0.5 * CIRCLE_DIAMETER),
        HalfSineProfile(t_a, t_c, t_d, cruise_speed=math.pi * CIRCLE_DIAMETER / t_c),
        np.asarray(R0, dtype=float),
    )
