"""Where a planner's reference comes from: a scenario's ``[trajectory]`` table or an object.

A :class:`TrajectorySource` builds the reference from the end-effector's
initial pose (``build(p0, R0)``) and says what a saved run records
(``record()``). :func:`trajectory_source` reads a ``[trajectory]`` table
through the registry of kinds (:data:`TRAJECTORY_KINDS`); a
:class:`~.trajectory.Trajectory` given from Python is wrapped in
:class:`GivenTrajectory`, which returns itself.
"""

from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ...exceptions import ParameterError
from .kinds import LIBRARY_KINDS, TrajectoryKind
from .trajectory import Trajectory

__all__ = [
    "GIVEN",
    "TRAJECTORY_KINDS",
    "GivenTrajectory",
    "TableTrajectory",
    "TrajectoryKinds",
    "TrajectorySource",
    "as_source",
    "register_trajectory_kind",
    "trajectory_source",
]

GIVEN = "given"
"""The ``kind`` a saved run records for a reference given as an object (not rebuildable)."""

_REGISTRY: dict[str, TrajectoryKind] = {k.name: k for k in LIBRARY_KINDS}


class TrajectoryKinds(Mapping[str, TrajectoryKind]):
    """The registered kinds by name, in registration order (a read-only view)."""

    def __getitem__(self, name: str) -> TrajectoryKind:
        return _REGISTRY[name]

    def __iter__(self) -> Iterator[str]:
        return iter(_REGISTRY)

    def __len__(self) -> int:
        return len(_REGISTRY)

    def __repr__(self) -> str:
        return f"TrajectoryKinds({list(_REGISTRY)})"

    def help(self, indent: str = "  ") -> str:
        """One line per kind, ``name  summary`` (what a help text lists)."""
        width = max((len(n) for n in _REGISTRY), default=0)
        return "\n".join(f"{indent}{k.name:<{width}}  {k.summary}" for k in _REGISTRY.values())


TRAJECTORY_KINDS = TrajectoryKinds()
"""Every ``[trajectory] kind`` a scenario may name → its :class:`~.kinds.TrajectoryKind`;
:func:`register_trajectory_kind` adds one, ``TRAJECTORY_KINDS.help()`` lists them."""

_ORIGIN = np.zeros(3)
_IDENTITY = np.eye(3)
_SAMPLES = 5  # times at which a given reference's position is recorded
_MATCH_TOL = 1e-9  # relative tolerance between a record and a source's record


def register_trajectory_kind(kind: TrajectoryKind) -> None:
    """Make ``kind`` available to scenario files as ``[trajectory] kind = kind.name``.

    Every kind accepts the common keys (:data:`~.kinds.COMMON_KEYS`: the
    half-sine profile's ``accel_time``, ``cruise_time``, ``decel_time``,
    ``cruise_speed`` or ``length``, and ``orientation``). A kind built from
    ``path=`` gets them read by the registry; one built from ``build=`` must
    read them itself, and a reference that ignores a given ``orientation`` or
    ``length`` is refused. A builder's ``ValueError``/``TypeError``/``KeyError``
    becomes a one-line ``ParameterError`` naming ``trajectory.<key>`` where the
    message shows the key or its value (:meth:`~.kinds.TrajectoryKind.make`).

    Raises
    ------
    ParameterError
        If the name is empty, ``"given"``, already registered, or a key
        clashes with a common key's meaning (``kind``).
    """
    if not isinstance(kind, TrajectoryKind):
        raise ParameterError("kind", f"expected a TrajectoryKind, got {type(kind).__name__}")
    if not kind.name or kind.name == GIVEN or kind.name in _REGISTRY:
        raise ParameterError(
            "kind.name",
            f"{kind.name!r} is empty, reserved or taken; registered: {list(_REGISTRY)}",
        )
    if "kind" in kind.keys:
        raise ParameterError("kind.keys", "'kind' is the common key that names the kind")
    _REGISTRY[kind.name] = kind


class TrajectorySource(ABC):
    """Where a planner's end-effector reference comes from.

    Subclass it to build a reference from the initial pose in Python (the
    library's are :class:`TableTrajectory` and :class:`GivenTrajectory`).
    """

    @abstractmethod
    def build(self, p0: npt.ArrayLike, R0: npt.ArrayLike) -> Trajectory:
        """The reference of a run whose end-effector starts at p0 (3,) [m, NED] with R0 (3, 3)."""

    def record(self) -> dict[str, Any]:
        """The ``[trajectory]`` table a saved run holds (JSON-ready).

        The default names the class under ``kind = "given"``: such a record is
        repeated by passing the source again.
        """
        return {"kind": GIVEN, "source": type(self).__name__}


@dataclass(frozen=True, eq=False)
class TableTrajectory(TrajectorySource):
    """A ``[trajectory]`` table, built through its kind (use :func:`trajectory_source`).

    Attributes
    ----------
    kind
        The registered kind.
    table
        The table as written (what a saved run records; the run repeats from it).
    """

    kind: str
    table: Mapping[str, Any]

    def build(self, p0: npt.ArrayLike, R0: npt.ArrayLike) -> Trajectory:
        """The kind's reference from the initial pose; errors name ``trajectory.<key>``."""
        try:
            kind = TRAJECTORY_KINDS[self.kind]
        except KeyError:
            raise ParameterError(
                "trajectory.kind", f"{self.kind!r} is no longer registered"
            ) from None
        try:
            return kind.make(self.table, np.asarray(p0, dtype=float), np.asarray(R0, dtype=float))
        except ParameterError as exc:
            if exc.field.startswith("trajectory"):
                raise
            raise ParameterError(f"trajectory.{exc.field}", exc.message) from None

    def record(self) -> dict[str, Any]:
        """A copy of the table."""
        return copy.deepcopy(dict(self.table))


@dataclass(frozen=True, eq=False)
class GivenTrajectory(TrajectorySource):
    """A reference given as an object; ``build`` returns it whatever the initial pose.

    Its positions are absolute (NED); start it at the end-effector's initial
    position, ``model.forward_kinematics(model.initial_state()[0])[:3, 3]``,
    or the plan begins by closing the gap at the rate of K_f. A saved run
    records a description (:meth:`record`), not the object: it is repeated by
    passing the object again (``load(record, trajectory=obj)``), which is
    checked against the description.
    """

    trajectory: Trajectory

    def __post_init__(self) -> None:
        if not isinstance(self.trajectory, Trajectory):
            raise ParameterError(
                "trajectory", f"expected a Trajectory, got {type(self.trajectory).__name__}"
            )

    def build(self, p0: npt.ArrayLike, R0: npt.ArrayLike) -> Trajectory:
        """The given reference (p0 and R0 are not used)."""
        return self.trajectory

    def record(self) -> dict[str, Any]:
        """``kind = "given"``, the path and profile classes, T, L, R_Ed and p_Ed at 5 times."""
        tr = self.trajectory
        times = np.linspace(0.0, tr.duration, _SAMPLES)
        return {
            "kind": GIVEN,
            "path": type(tr.path).__name__,
            "profile": type(tr.profile).__name__,
            "duration": float(tr.duration),
            "length": float(tr.length),
            "orientation": np.asarray(tr.orientation).tolist(),
            "samples": {
                "time": times.tolist(),
                "position": tr.evaluate_many(times).position.tolist(),
            },
        }


def as_source(obj: Trajectory | TrajectorySource) -> TrajectorySource:
    """``obj`` as a source: a :class:`Trajectory` wrapped in :class:`GivenTrajectory`."""
    if isinstance(obj, TrajectorySource):
        return obj
    if isinstance(obj, Trajectory):
        return GivenTrajectory(obj)
    raise ParameterError(
        "trajectory", f"expected a Trajectory or a TrajectorySource, got {type(obj).__name__}"
    )


def trajectory_source(
    table: Mapping[str, Any], given: Trajectory | TrajectorySource | None = None
) -> TrajectorySource:
    """The source of a scenario's ``[trajectory]`` table, validated now.

    Without ``given``: ``kind`` must be registered (:data:`TRAJECTORY_KINDS`),
    every key one the kind accepts, and the reference is built once at the
    origin to check every value. ``kind = "given"`` (a run on an object) is
    an error that says how to repeat it. With ``given``, that object is the
    source; if the table is a ``"given"`` record it must describe it.

    Raises
    ------
    ParameterError
        Naming ``trajectory.<key>`` and the accepted values.
    """
    if not isinstance(table, Mapping):
        raise ParameterError("trajectory", f"expected a table, got {table!r}")
    kind = table.get("kind")
    if given is not None:
        source = as_source(given)
        if kind == GIVEN:
            diff = _difference(table, source.record())
            if diff:
                raise ParameterError(
                    "trajectory", f"the object given is not the one recorded: {diff}"
                )
        return source
    if kind == GIVEN:
        raise ParameterError(
            "trajectory.kind",
            "'given': this run's reference was an object passed from Python; the record holds "
            "its description only: repeat it with load(record, trajectory=<the object>)",
        )
    if not isinstance(kind, str) or kind not in TRAJECTORY_KINDS:
        raise ParameterError(
            "trajectory.kind", f"expected one of {list(TRAJECTORY_KINDS)}, got {kind!r}"
        )
    accepted = TRAJECTORY_KINDS[kind].accepted
    for key in table:
        if key not in accepted:
            raise ParameterError(
                f"trajectory.{key}",
                f"unknown key for kind {kind!r}; expected one of {list(accepted)}",
            )
    source = TableTrajectory(kind, copy.deepcopy(dict(table)))
    source.build(_ORIGIN, _IDENTITY)  # every value checked before any run
    return source


def _difference(recorded: Any, current: Any, where: str = "") -> str:
    """Where two records differ (numbers to a relative 1e-9), or empty."""
    if isinstance(recorded, Mapping) and isinstance(current, Mapping):
        for key in sorted(set(recorded) | set(current)):
            if key not in recorded or key not in current:
                return f"{where}{key} is in one record only"
            diff = _difference(recorded[key], current[key], f"{where}{key}.")
            if diff:
                return diff
        return ""
    if isinstance(recorded, list | tuple) and isinstance(current, list | tuple):
        if len(recorded) != len(current):
            return f"{where.rstrip('.')} has {len(recorded)} entries, not {len(current)}"
        for a, b in zip(recorded, current, strict=True):
            diff = _difference(a, b, where)
            if diff:
                return diff
        return ""
    numbers = (int, float)
    if isinstance(recorded, numbers) and isinstance(current, numbers):
        if not math.isclose(recorded, current, rel_tol=_MATCH_TOL, abs_tol=_MATCH_TOL):
            return f"{where.rstrip('.')} is {current!r}, recorded {recorded!r}"
        return ""
    if recorded != current:
        return f"{where.rstrip('.')} is {current!r}, recorded {recorded!r}"
    return ""
