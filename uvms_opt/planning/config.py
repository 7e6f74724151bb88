"""Planner configuration from the scenario files (``[trajectory]`` and ``[planner]``).

The shipped scenarios ``line`` and ``circle`` hold Table 5 as decoded in
docs/model.md §8; a user passes the path of their own TOML file in the same
layout. The ``[trajectory]`` table becomes a trajectory source
(:mod:`.trajectories.sources`), which builds the reference from the
end-effector's initial pose.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ArgumentTypeError, ConfigError, ParameterError
from ..io import parse_toml, read_text
from ..schema import Choice, Deferred, Flag, Integer, Number, Spec, Table, Text, Vector
from ..validation import choice, merge_tables, number, table, vector
from .closed_form import PROJECTORS, paper_motion_distribution
from .trajectories import Trajectory, TrajectorySource, as_source, trajectory_source

__all__ = ["PAPER_SCENARIOS", "SCENARIOS", "PlannerConfig", "load_scenario", "merge_scenario"]

SCENARIOS = ("line", "circle", "tight", "fault")
"""Scenarios shipped with the package: the paper's two (its §5.1) and two constraint-aware
ones built on the line (``base = "line"``): tightened actuator bounds, a thruster failure."""

PAPER_SCENARIOS = ("line", "circle")
"""The scenarios of the paper's study."""

_MAX_BASE_DEPTH = 8

_VARIANTS = ("pinv", "c1", "c2", "c1_explicit")

_GAIN = Number(0.0, 1e3)


def _hqp_table() -> Table:
    """The ``[planner.hqp]`` keys, typed from :class:`~.hqp.HQPSettings`' fields.

    Types here (booleans are booleans, numbers finite, ``v_max`` one positive
    bound per coordinate); the ranges are the settings' own checks.
    """
    from .hqp import HQPSettings  # local: planning.hqp imports this module

    by_type: dict[str, Spec] = {
        "bool": Flag(),
        "str": Text(64),
        "float": Number(),
        "float | None": Number(),
        "int | None": Integer(0, 64),
        "np.ndarray": Vector(Number(0.0, 1e4, low_open=True, unit="m/s, rad/s"), "n_dof"),
    }
    specs = {f.name: by_type.get(str(f.type), Number()) for f in fields(HQPSettings)}
    return Table(specs, optional=frozenset(specs), summary="[planner.hqp]")


def _trajopt_spec() -> Spec:
    """The ``[planner.trajopt]`` keys: checked by :class:`~.trajopt.TrajoptSettings`."""
    from .trajopt.settings import TrajoptSettings  # local: planning.trajopt imports this module
    from .trajopt.table import TableSpec

    return TableSpec(TrajoptSettings, "docs/trajopt.md")


def _rhc_spec() -> Spec:
    """The ``[planner.rhc]`` keys: checked by :class:`~.trajopt.RecedingSettings`."""
    from .trajopt.receding import RecedingSettings  # local: planning.trajopt imports this module
    from .trajopt.table import TableSpec

    return TableSpec(RecedingSettings, "docs/receding.md")


PLANNER_TABLE = Table(
    {
        "variant": Choice(_VARIANTS),
        "dt": Number(1e-4, 1.0, unit="s"),
        "K_f": Vector(_GAIN, 6, broadcast=True),
        "K_s": _GAIN,
        "alpha": Vector(Number(-1.0, 1.0), 4, broadcast=True),
        "lam": Number(1e-6, 1e3, unit="1/s"),
        "t_s": Number(0.0, 1e5, unit="s"),
        "K_zeta": Vector(_GAIN, "n_dof", broadcast=True),
        "motion_distribution": Vector(Vector(Number(-1e6, 1e6), "n_dof"), "n_dof"),
        "table5_reading": Choice(("aligned", "shifted")),
        "w_reading": Choice(("weight", "inverse")),
        "roll": Choice(("zero", "static")),
        "singular_threshold": Number(0.0, 1.0),
        "singular_damping": Number(0.0, 1.0),
        "singular_projector": Text(64),
        "hqp": Deferred(_hqp_table, "the [planner.hqp] table"),
        "trajopt": Deferred(_trajopt_spec, "the [planner.trajopt] table"),
        "rhc": Deferred(_rhc_spec, "the [planner.rhc] table"),
    },
    optional=frozenset(
        {
            "roll",
            "singular_threshold",
            "singular_damping",
            "singular_projector",
            "hqp",
            "trajopt",
            "rhc",
            "motion_distribution",
        }
    ),
    summary="[planner]",
)
"""The ``[planner]`` table: every key, its type and range (the closed form's; ``hqp``:
:func:`_hqp_table`). :meth:`PlannerConfig.from_scenario` checks it first."""


def load_scenario(name_or_path: str | Path, _depth: int = 0) -> dict[str, Any]:
    """The raw scenario table of a shipped scenario name or a TOML file path.

    A file with ``base = "<scenario>"`` starts from that scenario's table (a
    shipped name or a path) and overrides it table by table. Relative paths
    in a file (``base`` and ``model``) are taken from that file's folder,
    whatever the working folder.
    """
    raw = _read_scenario(name_or_path)
    base = raw.pop("base", None)
    if base is None:
        return raw
    if not isinstance(base, str) or _depth >= _MAX_BASE_DEPTH:
        raise ConfigError("base", f"expected a scenario name or path (no cycles), got {base!r}")
    if base not in SCENARIOS and not Path(base).is_file():
        raise ConfigError(
            "base", f"{base!r} is neither one of {list(SCENARIOS)} nor a file (a relative "
            f"path is taken from the folder of {str(name_or_path)!r})",
        )  # fmt: skip
    return merge_scenario(load_scenario(base, _depth + 1), raw)


def merge_scenario(base: Mapping[str, Any], changes: Mapping[str, Any]) -> dict[str, Any]:
    """``changes`` merged over a scenario table (:func:`~uvms_opt.validation.merge_tables`).

    A ``[trajectory]`` table that names its ``kind`` is another path: it replaces
    the base's table whole (no key of the base's path is carried over); one
    without ``kind`` changes keys of the base's path.
    """
    out = merge_tables(base, changes)
    traj = changes.get("trajectory")
    if isinstance(traj, Mapping) and "kind" in traj:
        out["trajectory"] = dict(traj)
    return out


def _read_scenario(name_or_path: str | Path) -> dict[str, Any]:
    name = str(name_or_path)
    if name in SCENARIOS:
        shipped = resources.files("uvms_opt").joinpath(f"data/scenarios/{name}.toml")
        return parse_toml(shipped.read_text("utf-8"), "scenario")
    path = Path(name)
    if not path.is_file():
        raise ConfigError("scenario", f"{name!r} is neither one of {list(SCENARIOS)} nor a file")
    try:
        raw = parse_toml(read_text(path), "scenario")
    except ConfigError as exc:  # the field stays "scenario"; the message names the file
        raise ConfigError("scenario", f"{name}: {exc.message}") from None
    for key in ("model", "base"):
        value = raw.get(key)
        if key == "base" and value in SCENARIOS:
            continue  # a shipped scenario's name
        if isinstance(value, str) and value and not Path(value).is_absolute():
            # a file named relative to the scenario file; recorded absolute
            raw[key] = str((path.parent / value).resolve())
    return raw


@dataclass(frozen=True)
class PlannerConfig:
    """Settings of the closed-form planner (Table 5, docs/model.md §8).

    Attributes
    ----------
    trajectory
        Where the end-effector reference comes from: ``build(p0, R0)`` gives the
        :class:`~.trajectories.Trajectory` from the initial pose (a
        ``[trajectory]`` table: :class:`~.trajectories.TableTrajectory`; an
        object: :class:`~.trajectories.GivenTrajectory`).
    variant
        ``"pinv"``, ``"c1"``, ``"c2"`` (or the rejected ``"c1_explicit"``).
    dt
        Planning period [s].
    K_f
        Primary gain diagonal (6,) [1/s].
    K_s
        Secondary gain [1/s].
    alpha
        α1..α4 of (39) as used (after ``table5_reading``), shape (4,).
    lam, t_s
        λ [1/s] and t_s [s] of (8).
    K_zeta
        Self-motion gain diagonal (9,).
    table5_reading
        ``"aligned"`` (the default) or ``"shifted"`` for the line row (docs/model.md §8).
    w_reading
        ``"weight"`` (default) or ``"inverse"`` for the (40) matrix.
    roll
        ``"zero"`` (the planned roll stays at its initial value) or
        ``"static"`` (the roll the restoring moment imposes, :mod:`.roll`).
    singular_threshold, singular_damping
        ε and λ_max of the closed form's singularity-robust damping, in [0, 1],
        both 0 (default: none) or both > 0 (:class:`~.closed_form.ClosedFormResolver`,
        docs/model.md §8, "Through the q1 = 0 rank loss").
    singular_projector
        ``"exact"`` (default) or ``"damped"``: the closed form's null-space projector.
    motion_distribution
        The (6+n, 6+n) matrix printed in (40) for this arm (``planner.motion_distribution``,
        read by ``w_reading``), or None for the paper's 9×9 one (3 joints only):
        :meth:`motion_distribution_for`.
    """

    trajectory: TrajectorySource
    variant: str
    dt: float
    K_f: np.ndarray
    K_s: float
    alpha: np.ndarray
    lam: float
    t_s: float
    K_zeta: np.ndarray
    table5_reading: str = "aligned"
    w_reading: str = "weight"
    roll: str = "zero"
    singular_threshold: float = 0.0
    singular_damping: float = 0.0
    singular_projector: str = "exact"
    motion_distribution: np.ndarray | None = None

    @property
    def n_dof(self) -> int:
        """The size 6+n of ζ these settings are for (K_ζ's length)."""
        return int(self.K_zeta.shape[0])

    def motion_distribution_for(self, n_dof: int) -> np.ndarray:
        """The matrix of (40) for a model of ``n_dof`` = 6+n coordinates, (n_dof, n_dof).

        ``planner.motion_distribution`` if the scenario gives it, else the
        paper's (:func:`~.closed_form.paper_motion_distribution`), which is
        9×9: another arm needs its own for c1, c2 and the HQP on their tasks.
        """
        if self.motion_distribution is not None:
            if self.motion_distribution.shape != (n_dof, n_dof):
                raise ParameterError(
                    "planner.motion_distribution",
                    f"expected {n_dof}×{n_dof} (6 + the model's {n_dof - 6} joints), "
                    f"got {self.motion_distribution.shape}",
                )
            return self.motion_distribution
        if n_dof != 9:
            raise ParameterError(
                "planner.motion_distribution",
                f"missing: the paper's W of (40) is 9×9 (3 joints); the model has {n_dof - 6} "
                f"joints, so {self.variant} needs a {n_dof}×{n_dof} matrix "
                "(docs/model.md §11, Another arm)",
            )
        return paper_motion_distribution()

    @classmethod
    def from_scenario(
        cls,
        scenario: Any,
        trajectory: Trajectory | TrajectorySource | None = None,
        n_joints: int | None = None,
        **overrides: Any,
    ) -> PlannerConfig:
        """Validated settings from a scenario; ``overrides`` replace planner fields.

        ``scenario`` is a scenario table (a mapping, as :func:`load_scenario`
        returns) or a loaded :class:`~uvms_opt.sim.Scenario` (its ``table``,
        and by default its trajectory and its model's number of joints).
        ``trajectory``, if given, is the reference instead of the ``[trajectory]``
        table (:func:`~.trajectories.trajectory_source`: a table that records a
        given object must describe this one). ``n_joints`` is the model's
        (default 3, or the Scenario's): ``K_zeta`` and ``motion_distribution``
        have 6 + n entries (rows).

        Raises
        ------
        ArgumentTypeError
            Field ``scenario``: neither a mapping nor a Scenario.
        ParameterError
            A planner field out of range (naming it).
        """
        if not isinstance(scenario, Mapping):
            loaded = getattr(scenario, "table", None)
            planner = getattr(scenario, "planner", None)
            if not isinstance(loaded, Mapping) or not isinstance(planner, PlannerConfig):
                raise ArgumentTypeError(
                    "scenario", "expected a scenario table (a mapping, load_scenario) or a "
                    f"Scenario (uvms_opt.sim.load), got {type(scenario).__name__}",
                )
            if trajectory is None:
                trajectory = planner.trajectory
            if n_joints is None:
                n_joints = int(planner.K_zeta.shape[0]) - 6
            scenario = loaded
        n_joints = 3 if n_joints is None else n_joints
        n_dof = 6 + n_joints
        source = trajectory_source(table(scenario, "trajectory"), trajectory)
        plan = table(scenario, "planner")
        plan = {**plan, **{k: v for k, v in overrides.items() if v is not None}}
        p = "planner"
        PLANNER_TABLE.check(plan, p, {"n_dof": n_dof, "n_joints": n_joints})
        alpha = vector(plan, "alpha", 4, -1.0, 1.0, p)
        reading = choice(plan, "table5_reading", ("aligned", "shifted"), p)
        if reading == "shifted":
            # The line row's "0.05 0.3" read as α3, α4 (rejected: docs/model.md §8).
            lam = number(plan, "lam", 1e-6, 1e3, p)
            alpha = np.array([alpha[0], alpha[1], alpha[3], lam], dtype=float)
        return cls(
            trajectory=source,
            variant=choice(plan, "variant", _VARIANTS, p),
            dt=number(plan, "dt", 1e-4, 1.0, p),
            K_f=vector(plan, "K_f", 6, 0.0, 1e3, p),
            K_s=number(plan, "K_s", 0.0, 1e3, p),
            alpha=alpha,
            lam=number(plan, "lam", 1e-6, 1e3, p),
            t_s=number(plan, "t_s", 0.0, 1e5, p),
            K_zeta=vector(plan, "K_zeta", n_dof, 0.0, 1e3, p),
            table5_reading=reading,
            w_reading=choice(plan, "w_reading", ("weight", "inverse"), p),
            roll=choice({"roll": plan.get("roll", "zero")}, "roll", ("zero", "static"), p),
            **_singular_settings(plan, p),
            motion_distribution=_matrix(plan, "motion_distribution", n_dof, p),
        )

    def with_trajectory(self, trajectory: Trajectory | TrajectorySource) -> PlannerConfig:
        """The same settings on another reference.

        A :class:`~.trajectories.Trajectory` is used as given; a
        :class:`~.trajectories.TrajectorySource` builds it from the initial pose.
        """
        return replace(self, trajectory=as_source(trajectory))

    def to_record(self) -> dict[str, Any]:
        """The settings as JSON-ready values (the trajectory as its recorded table)."""
        return {
            k: (v.tolist() if isinstance(v, np.ndarray) else v)
            for k, v in self.__dict__.items()
            if not (k == "motion_distribution" and v is None)  # the paper's: not recorded
        } | {"trajectory": self.trajectory.record()}


def _matrix(plan: Mapping[str, Any], key: str, n: int, p: str) -> np.ndarray | None:
    """``plan[key]`` as a read-only (n, n) array of finite numbers, or None if absent."""
    if key not in plan:
        return None
    rows = plan[key]
    if not isinstance(rows, list) or len(rows) != n:
        raise ParameterError(f"{p}.{key}", f"expected {n} rows of {n} numbers, got {rows!r}")
    out = np.array([vector({key: r}, key, n, -1e6, 1e6, p) for r in rows])
    out.setflags(write=False)
    return out


def _singular_settings(plan: Mapping[str, Any], p: str) -> dict[str, Any]:
    """The closed form's singularity-robust settings of a ``[planner]`` table, validated."""
    values = {key: plan.get(key, 0.0) for key in ("singular_threshold", "singular_damping")}
    eps, lam = (number(values, key, 0.0, 1.0, p) for key in values)
    if (eps > 0.0) != (lam > 0.0):
        raise ParameterError(
            f"{p}.singular_damping",
            f"0 with {p}.singular_threshold = 0 (no damping), or both > 0; got {lam} and {eps}",
        )
    projector = {"singular_projector": plan.get("singular_projector", "exact")}
    return {
        "singular_threshold": eps,
        "singular_damping": lam,
        "singular_projector": choice(projector, "singular_projector", PROJECTORS, p),
    }
