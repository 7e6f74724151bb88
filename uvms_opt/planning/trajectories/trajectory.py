"""A reference x_Ed(t): a speed profile along a path, the orientation held.

The composition is the chain rule p_Ed = p(s(t)), ṗ_Ed = p'(s) ṡ,
p̈_Ed = p''(s) ṡ² + p'(s) s̈, with ω_Ed = ω̇_Ed = 0 (docs/model.md §8).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from ...exceptions import ParameterError
from . import _validate as _v
from .path import Path
from .profiles import SpeedProfile

__all__ = ["Trajectory", "TrajectoryPoint", "TrajectorySamples"]


class TrajectoryPoint(NamedTuple):
    """The reference x_Ed at one time."""

    position: np.ndarray
    """p_Ed in NED [m], shape (3,)."""
    rotation: np.ndarray
    """R_Ed, end-effector-to-NED rotation, shape (3, 3) (read-only, shared)."""
    velocity: np.ndarray
    """ẋ_Ed = [ṗ_Ed (3) [m/s]; ω_Ed (3) [rad/s]] in NED, shape (6,)."""
    acceleration: np.ndarray
    """ẍ_Ed = [p̈_Ed (3) [m/s²]; ω̇_Ed (3) [rad/s²]] in NED, shape (6,)."""


@dataclass(frozen=True, eq=False)
class TrajectorySamples:
    """The reference at N times (or any array shape ``(…)`` of times).

    Attributes
    ----------
    time
        Times [s], shape (…).
    arc_length
        s(t) [m], shape (…).
    position
        p_Ed in NED [m], shape (…, 3).
    rotation
        R_Ed, shape (…, 3, 3) (a read-only broadcast view of the held rotation).
    velocity
        [ṗ_Ed; ω_Ed] [m/s, rad/s], shape (…, 6).
    acceleration
        [p̈_Ed; ω̇_Ed] [m/s², rad/s²], shape (…, 6).
    """

    time: np.ndarray
    arc_length: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


@dataclass(frozen=True, eq=False)
class Trajectory:
    """An end-effector reference: a speed profile along a path, orientation held.

    Parameters
    ----------
    path
        The geometric path, parameterized by arc length.
    profile
        The arc-length profile s(t); its length must not exceed the path's.
    orientation
        Held R_Ed (end-effector to NED), shape (3, 3), a proper rotation.

    Raises
    ------
    ParameterError
        If ``path`` or ``profile`` has the wrong type, the orientation is not a
        rotation, the profile is longer than the path, or the path breaks the
        :class:`~.path.Path` contract on the arc lengths travelled
        (:meth:`~.path.Path.check`).
    DimensionError
        If ``orientation`` is not (3, 3).

    Examples
    --------
    7.0 m along +x in 10/10/10 s (cruise 0.35 m/s), orientation held at I:

    >>> import numpy as np
    >>> from uvms_opt.planning.trajectories import HalfSineProfile, LinePath
    >>> ref = Trajectory(
    ...     LinePath(np.zeros(3), [1.0, 0.0, 0.0]),
    ...     HalfSineProfile.from_length(7.0, 10.0, 10.0, 10.0),
    ...     np.eye(3),
    ... )
    >>> x = ref.evaluate(15.0)
    >>> round(float(np.linalg.norm(x.velocity[:3])), 6)
    0.35
    """

    path: Path
    profile: SpeedProfile
    orientation: np.ndarray

    def __post_init__(self) -> None:
        if not isinstance(self.path, Path):
            raise ParameterError("path", f"expected a Path, got {type(self.path).__name__}")
        if not isinstance(self.profile, SpeedProfile):
            raise ParameterError(
                "profile", f"expected a SpeedProfile, got {type(self.profile).__name__}"
            )
        object.__setattr__(self, "orientation", _v.rotation(self.orientation, "orientation"))
        if self.profile.length > self.path.length * (1.0 + 1e-12):
            raise ParameterError(
                "profile",
                f"length {self.profile.length:.6g} m exceeds the path's {self.path.length:.6g} m",
            )
        self.path.check(self.profile.length)

    @property
    def duration(self) -> float:
        """T [s]."""
        return self.profile.duration

    @property
    def length(self) -> float:
        """Arc length travelled [m]."""
        return self.profile.length

    @property
    def start_position(self) -> np.ndarray:
        """p_Ed(0) in NED [m], shape (3,)."""
        return self.path.point(0.0)

    @property
    def end_position(self) -> np.ndarray:
        """p_Ed(T) in NED [m], shape (3,)."""
        return self.path.point(self.profile.length)

    def evaluate(self, t: float) -> TrajectoryPoint:
        """Pose, velocity and acceleration of the reference at time t [s] (clamped to [0, T])."""
        s, sd, sdd = self.profile.evaluate(t)
        px, py, pz, tx, ty, tz, kx, ky, kz = self.path.components(s)
        sd2 = sd * sd
        return TrajectoryPoint(
            np.array((px, py, pz)),
            self.orientation,
            np.array((tx * sd, ty * sd, tz * sd, 0.0, 0.0, 0.0)),
            np.array(
                (kx * sd2 + tx * sdd, ky * sd2 + ty * sdd, kz * sd2 + tz * sdd, 0.0, 0.0, 0.0)
            ),
        )

    def pose(self, t: float) -> np.ndarray:
        """The reference pose as a 4×4 homogeneous matrix in NED (as ``forward_kinematics``)."""
        s = self.profile.evaluate(t).s
        out = np.eye(4)
        out[:3, :3] = self.orientation
        out[:3, 3] = self.path.components(s)[0:3]
        return out

    def evaluate_many(self, times: npt.ArrayLike) -> TrajectorySamples:
        """The reference at an array of times [s] (any shape ``(…)``), vectorized.

        Raises
        ------
        ParameterError
            If a time is NaN.
        """
        t = _v.times(times)
        prof = self.profile.evaluate_many(t)
        pp = self.path.evaluate_many(prof.s)
        sd = prof.s_dot[..., None]
        sdd = prof.s_ddot[..., None]
        vel = np.zeros((*t.shape, 6))
        acc = np.zeros((*t.shape, 6))
        vel[..., :3] = pp.tangent * sd
        acc[..., :3] = pp.curvature * (sd * sd) + pp.tangent * sdd
        rot = np.broadcast_to(self.orientation, (*t.shape, 3, 3))
        out = (t.copy(), prof.s, pp.point, vel, acc)
        _v.readonly(*out)
        return TrajectorySamples(out[0], out[1], out[2], rot, out[3], out[4])
