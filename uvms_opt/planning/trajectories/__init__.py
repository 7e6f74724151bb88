"""End-effector references: a speed profile along a path, the orientation held.

* :mod:`.profiles` — the arc length s(t) and its rates (:class:`HalfSineProfile`);
* :mod:`.path` — :class:`Path`, the base class of every path (and of a user's own);
* :mod:`.paths`, :mod:`.polyline` — line, circle, helix, waypoints;
* :mod:`.trajectory` — :class:`Trajectory`, the reference x_Ed(t) the planners follow;
* :mod:`.paper` — the paper's two references of §5.1;
* :mod:`.kinds`, :mod:`.sources` — the ``[trajectory]`` table of a scenario, its
  registry of kinds, and the source a planner configuration carries.

docs/model.md §8 (References) gives the equations, the table and every key.
"""

from .kinds import COMMON_KEYS, TrajectoryKind
from .paper import paper_circle, paper_line
from .path import PATH_TOLERANCES, Path, PathComponents, PathPoint
from .paths import CirclePath, HelixPath, LinePath
from .polyline import PolylinePath
from .profiles import HalfSineProfile, ProfileSamples, ProfileState, SpeedProfile
from .sources import (
    GIVEN,
    TRAJECTORY_KINDS,
    GivenTrajectory,
    TableTrajectory,
    TrajectoryKinds,
    TrajectorySource,
    as_source,
    register_trajectory_kind,
    trajectory_source,
)
from .trajectory import Trajectory, TrajectoryPoint, TrajectorySamples

__all__ = [
    "COMMON_KEYS",
    "GIVEN",
    "PATH_TOLERANCES",
    "TRAJECTORY_KINDS",
    "CirclePath",
    "GivenTrajectory",
    "HalfSineProfile",
    "HelixPath",
    "LinePath",
    "Path",
    "PathComponents",
    "PathPoint",
    "PolylinePath",
    "ProfileSamples",
    "ProfileState",
    "SpeedProfile",
    "TableTrajectory",
    "Trajectory",
    "TrajectoryKind",
    "TrajectoryKinds",
    "TrajectoryPoint",
    "TrajectorySamples",
    "TrajectorySource",
    "as_source",
    "paper_circle",
    "paper_line",
    "register_trajectory_kind",
    "trajectory_source",
]
