"""The schemas of a scenario file and of a saved run's record.

:data:`SCENARIO_FILE` names every key of a scenario table with its type, and
the range of the values this package's scenario reader owns (top level,
``[plant]``, ``[sensors]``); the ranges of ``[planner]``, ``[controller]``,
``[estimator]`` and ``[trajectory]`` are their readers' (run in the same load,
before anything is computed). :data:`RUN_RECORD` is a saved run's JSON: its
``scenario`` table under :data:`SCENARIO_FILE`, the components by name, the
outputs (metrics, statuses, versions) not read back.
"""

from __future__ import annotations

from typing import Any

from ..control.config import CONTROLLERS
from ..exceptions import ParameterError
from ..model.parameter_types import UNCERTAINTY_GROUPS
from ..planning.config import PLANNER_TABLE
from ..schema import (
    AnyOf,
    Choice,
    Context,
    Deferred,
    Flag,
    Integer,
    Number,
    Opaque,
    Spec,
    Table,
    Text,
    Vector,
)

__all__ = [
    "MAX_DURATION",
    "MAX_PERIODS",
    "PLANT_TABLE",
    "RUN_RECORD",
    "SCENARIO_FILE",
    "SENSORS_TABLE",
]

MAX_DURATION = 3600.0
"""Longest run [s]: an hour, 72 times the paper's longest run (50 s); a longer one is a
typo or a campaign to split (its cost: docs/reliability.md, *Input files*)."""

MAX_PERIODS = 180_000
"""Most control periods of a run (duration / dt, an hour at the shipped 50 Hz): the result's
arrays are allocated up front (their size: docs/reliability.md, *Input files*)."""

_FINITE = Number()
_GAINS = Vector(_FINITE, "n_dof", broadcast=True)

_UNCERTAINTY_GROUPS = Table(
    {name: Number(-0.5, 0.5) for name in UNCERTAINTY_GROUPS},
    optional=frozenset(UNCERTAINTY_GROUPS),
    summary="[plant.uncertainty_groups]",
)

_CURRENT_KEYS = ("current_scale", "current_phase_deg", "current_heading_deg")


def _plant_relations(d: dict[str, Any], path: str, ctx: Context) -> None:
    """The group errors only in the group mode; the current's keys only on the paper's current.

    ``uncertainty_groups`` needs ``uncertainty_mode = "group"``, the ``current_*`` keys
    ``current = "paper"``.
    """
    if "uncertainty_groups" in d and d["uncertainty_mode"] != "group":
        raise ParameterError(
            f"{path}.uncertainty_groups",
            f'read only with uncertainty_mode = "group", got {d["uncertainty_mode"]!r}',
        )
    for key in _CURRENT_KEYS:
        if key in d and d["current"] != "paper":
            raise ParameterError(
                f"{path}.{key}", f'varies the paper\'s current: needs current = "paper", '
                f"got {d['current']!r}",
            )  # fmt: skip


PLANT_TABLE = Table(
    {
        "uncertainty": Number(0.0, 0.5),
        "uncertainty_mode": Choice(("plus", "random", "group")),
        "uncertainty_groups": _UNCERTAINTY_GROUPS,
        "payload_mass": Number(0.0, 100.0, unit="kg"),
        "payload_net_weight": Number(-1e3, 1e3, unit="N"),
        "current": Choice(("paper", "none")),
        "current_scale": Number(0.0, 10.0),
        "current_phase_deg": Vector(Number(-360.0, 360.0, unit="deg"), 3, broadcast=True),
        "current_heading_deg": Number(-360.0, 360.0, unit="deg"),
        "time_constant": Number(0.0, 10.0, unit="s"),
        "efficiency": Number(0.01, 1.0),
        "max_thrust": Number(1e-3, 1e4, unit="N"),
        "max_torque": Number(1e-3, 1e4, unit="N·m"),
        "substeps": Integer(1, 1000),
        "fault": Table(
            {
                "actuator": Integer(0, 7),
                "value": Number(-1e4, 1e4, unit="N or N·m"),
                "start": Number(0.0, MAX_DURATION, unit="s"),
            }
        ),
    },
    optional=frozenset({"fault", "uncertainty_groups", *_CURRENT_KEYS}),
    relations=(_plant_relations,),
    summary="[plant]",
)
"""The ``[plant]`` table (:class:`~.scenario.PlantConfig`, docs/model.md §11)."""

SENSORS_TABLE = Table(
    {
        "position_mean": Vector(Number(-1.0, 1.0, unit="m"), 3, broadcast=True),
        "position_sigma": Number(0.0, 1.0, unit="m"),
        "attitude_mean_deg": Vector(Number(-10.0, 10.0, unit="deg"), 3, broadcast=True),
        "attitude_sigma_deg": Number(0.0, 10.0, unit="deg"),
        "joint_mean_deg": AnyOf(  # the number of joints is the model's (checked there)
            (Number(-10.0, 10.0, unit="deg"), Vector(Number(-10.0, 10.0, unit="deg"), None))
        ),
        "joint_sigma_deg": Number(0.0, 10.0, unit="deg"),
        "dropout": Number(0.0, 0.9),
    },
    summary="[sensors]",
)
"""The ``[sensors]`` table (:class:`~.scenario.SensorConfig`)."""

_CONTROLLER_TABLE = Table(
    {
        "k1": _GAINS,
        "k2": _GAINS,
        "k_E": Vector(_FINITE, 6, broadcast=True),
        "ee_scaling": Text(64),
        "ee_law": Text(64),
        "T": _FINITE,
        "fuzzy": Table(
            {
                "rho_max": _GAINS,
                "scales": _GAINS,
                "epsilon": _GAINS,
                "pairs": Vector(Vector(Integer(0, 63), 2), None, max_size=64),
            },
            optional=frozenset({"pairs"}),
        ),
        "hinf": Table({"q_e": _FINITE, "q_edot": _FINITE, "r": _FINITE, "gamma": _FINITE}),
    },
    summary="[controller]",
)

_EKF_FIELDS: dict[str, Spec] = {
    "prediction": Text(64),
    "model_error": _FINITE,
    "disturbance_time": _FINITE,
    "sigma_floor": _FINITE,
    "zeta_sigma": _FINITE,
    "augment": Flag(),
    "disturbance_channels": AnyOf((Choice(("all",)), Vector(Text(16), None, max_size=64))),
}


def _estimator_table() -> Table:
    """``[estimator]``: the EKF keys, and a sub-table of them per registered controller."""
    own = Table(_EKF_FIELDS, optional=frozenset(_EKF_FIELDS), summary="[estimator.<controller>]")
    return Table(
        {**_EKF_FIELDS, **dict.fromkeys(CONTROLLERS, own)},
        optional=frozenset({"disturbance_channels", *CONTROLLERS}),
        summary="[estimator]",
    )


def _duration(d: dict[str, Any], path: str, ctx: Context) -> None:
    """``duration`` at least one control period, at most the stated bounds."""
    if "duration" not in d:
        return
    duration, dt = d["duration"], d["planner"]["dt"]
    if duration < dt:
        raise ParameterError(
            "duration", f"must be at least one control period, planner.dt = {dt:g} s"
        )
    if duration / dt > MAX_PERIODS:
        raise ParameterError(
            "duration",
            f"{duration:g} s at dt = {dt:g} s is {duration / dt:.0f} periods; at most "
            f"{MAX_PERIODS} (the run's arrays are allocated up front)",
        )


_MODEL_RECORD = Table(
    {
        "kind": Choice(("file", "given")),
        "path": Text(4096),
        "sha256": Text(64),
        "n_joints": Integer(0, 64),
    },
    optional=frozenset({"path", "n_joints"}),
    summary="a model record",
)
"""What a scenario records of its ``model`` (:func:`~.scenario.model_record`): a parameter
file's absolute ``path`` and the ``sha256`` of its bytes (``kind = "file"``), or the
digest of parameters given from Python (``kind = "given"``,
:func:`~uvms_opt.model.parameters.parameters_digest`)."""

SCENARIO_FILE = Table(
    {
        "name": Opaque("the scenario's name check (sim/scenario.py)"),
        "seed": Integer(0, 2**63 - 1),
        "duration": Number(0.0, MAX_DURATION, low_open=True, unit="s"),
        "model": AnyOf((Text(4096), _MODEL_RECORD)),
        "trajectory": Opaque("planning.trajectories.trajectory_source, per kind"),
        "planner": PLANNER_TABLE,
        "controller": _CONTROLLER_TABLE,
        "estimator": Deferred(_estimator_table, "the [estimator] table"),
        "plant": PLANT_TABLE,
        "sensors": SENSORS_TABLE,
        "ee_error_limit": Number(1e-6, 1e3, unit="m"),  # sim/status.py
        "max_saturated_fraction": Number(0.0, 1.0),  # sim/status.py
    },
    optional=frozenset({"duration", "model", "ee_error_limit", "max_saturated_fraction"}),
    relations=(_duration,),
    summary="a scenario",
)
"""Every table and key of a scenario (after ``base`` is resolved), with its type."""

RUN_RECORD = Table(
    {
        "scenario": SCENARIO_FILE,
        "components": Table(
            {name: Text(64) for name in ("planner", "controller", "estimator", "allocator")},
            optional=frozenset({"planner", "controller", "estimator", "allocator"}),
        ),
        "seed": Integer(0, 2**63 - 1),
        "method": Text(256),
    },
    optional=frozenset({"components", "seed", "method"}),
    open=True,  # the outputs (metrics, statuses, versions) are not read back
    summary="a saved run's record",
)
"""A saved run's JSON (:func:`~.storage.run_record`): what is read back to repeat it."""
