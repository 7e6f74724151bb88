"""A scenario: everything one closed-loop run needs, validated from one TOML table.

The shipped scenarios ``line`` and ``circle`` (``uvms_opt/data/scenarios``)
hold the paper's study (docs/model.md §11); a user passes the path of their own TOML
file in the same layout, or the ``config`` saved with a run (JSON) to repeat
it exactly. Tables:

``[trajectory]``
    The end-effector reference: ``kind`` (one of
    :data:`~uvms_opt.planning.trajectories.TRAJECTORY_KINDS`) and that kind's
    keys, positions as offsets in NED from the end-effector's initial position
    (docs/model.md §8, References). From Python, :meth:`Scenario.with_trajectory`
    takes a :class:`~uvms_opt.planning.trajectories.Trajectory` object instead.
``[planner]``
    The closed-form planner (:class:`~uvms_opt.planning.PlannerConfig`);
    ``planner.dt`` is the control, estimation and planning period.
``[controller]``
    Gains (:class:`~uvms_opt.control.ControllerConfig`).
``[estimator]``
    EKF covariances (:class:`~uvms_opt.estimation.EkfConfig`).
``[plant]``
    The true plant: uncertainty, payload, current, thrusters, integration.
``[sensors]``
    Measurement noise and dropout.
``seed``
    The seed of the one generator every random draw comes from.
``model``
    Optional: the path of a parameter file (the layout of
    ``uvms_opt/data/paper_uvms.toml``) for the nominal UVMS and the plant built
    from it; a relative path is taken from the scenario file's folder. Without
    it, the paper's system. The sizes of the scenario's vectors follow it
    (6 + n entries for n joints; docs/model.md §11, "Another arm").
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..allocation.faults import Fault
from ..control.config import CONTROLLERS, ControllerConfig
from ..estimation.config import EkfConfig
from ..estimation.noise import MeasurementNoise
from ..exceptions import ArgumentTypeError, ConfigError, ParameterError
from ..io import check_depth, read_json
from ..model.parameter_schema import check_payload
from ..model.parameters import UVMSParameters
from ..model.uvms import UVMSModel
from ..names import check_name
from ..planning.config import PlannerConfig, load_scenario, merge_scenario
from ..planning.hqp import HQPSettings, settings_from_table
from ..planning.limits.velocity import default_v_max
from ..planning.trajectories import Trajectory, TrajectorySource, as_source
from ..validation import merge_tables, table
from .scenario_model import model_record, recorded_joints, resolve_parameters
from .scenario_schema import PLANT_TABLE, RUN_RECORD, SCENARIO_FILE, SENSORS_TABLE

__all__ = ["PlantConfig", "Scenario", "SensorConfig", "ideal_plant", "load", "model_record"]

_IDEAL: dict[str, dict[str, Any]] = {
    "plant": {
        "uncertainty": 0.0, "current": "none", "payload_mass": 0.0,
        "payload_net_weight": 0.0, "time_constant": 0.0, "efficiency": 1.0,
    },
    "sensors": {
        "position_mean": 0.0, "position_sigma": 0.0, "attitude_mean_deg": 0.0,
        "attitude_sigma_deg": 0.0, "joint_mean_deg": 0.0, "joint_sigma_deg": 0.0,
    },
}  # fmt: skip


def ideal_plant(changes: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Changes for :func:`load` that make the plant the nominal model (``changes`` over them).

    No parameter uncertainty, current, payload, thruster lag or loss, and exact
    measurements (no noise, no offsets); ``changes`` are merged table by table
    (``ideal_plant({"plant": {"current": "paper"}})`` keeps the rest ideal).
    A new nested dict each call.
    """
    return merge_tables(copy.deepcopy(_IDEAL), changes or {})


@dataclass(frozen=True)
class PlantConfig:
    """The true plant of docs/model.md §11.

    Attributes
    ----------
    uncertainty
        Relative error of every inertia, added-mass, drag and lift parameter [-].
    uncertainty_mode
        ``"plus"`` (all +uncertainty) or ``"random"`` (sign per parameter, seeded).
    payload_mass, payload_net_weight
        The payload at the end-effector [kg], [N] (unknown to the controller).
    current
        ``"paper"`` ((38)) or ``"none"``.
    time_constant, efficiency
        Thruster lag [s] and efficiency [-].
    max_thrust, max_torque
        Actuator bounds [N], [N·m] (the plant's and the allocator's).
    substeps
        RK4 steps per control period.
    uncertainty_groups
        With ``uncertainty_mode = "group"``: the signed relative error per
        parameter group (:data:`~uvms_opt.model.parameter_types.UNCERTAINTY_GROUPS`;
        a group not named takes ``+uncertainty``); else None.
    current_scale, current_phase_deg, current_heading_deg
        The paper's current varied (:func:`~uvms_opt.model.currents.varied_paper_current`):
        a factor on its mean and amplitudes [-], a phase per NED axis [deg],
        the direction of its mean flow from north [deg].
    fault
        From ``fault.start`` [s] the actuator ``fault.actuator`` (index into
        F_td: 0..4 thrusters, then joints) is stuck at the command
        ``fault.value`` [N, N·m]; None for no failure (``[plant.fault]``).
    """

    uncertainty: float
    uncertainty_mode: str
    payload_mass: float
    payload_net_weight: float
    current: str
    time_constant: float
    efficiency: float
    max_thrust: float
    max_torque: float
    substeps: int
    fault: Fault | None = None
    uncertainty_groups: Mapping[str, float] | None = None
    current_scale: float = 1.0
    current_phase_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    current_heading_deg: float = 0.0

    @classmethod
    def from_table(cls, d: Mapping[str, Any]) -> PlantConfig:
        """Validated from the ``[plant]`` table (:data:`~.scenario_schema.PLANT_TABLE`)."""
        c = PLANT_TABLE.check(d, "plant")
        f = c.get("fault")
        return cls(
            uncertainty=c["uncertainty"],
            uncertainty_mode=c["uncertainty_mode"],
            payload_mass=c["payload_mass"],
            payload_net_weight=c["payload_net_weight"],
            current=c["current"],
            time_constant=c["time_constant"],
            efficiency=c["efficiency"],
            max_thrust=c["max_thrust"],
            max_torque=c["max_torque"],
            substeps=c["substeps"],
            fault=None if f is None else Fault(f["actuator"], f["value"], f["start"]),
            uncertainty_groups=c.get("uncertainty_groups"),
            current_scale=c.get("current_scale", 1.0),
            current_phase_deg=tuple(c.get("current_phase_deg", (0.0, 0.0, 0.0))),
            current_heading_deg=c.get("current_heading_deg", 0.0),
        )


def _optional_table(d: Mapping[str, Any], key: str, path: str) -> Mapping[str, Any]:
    return table(d, key, path) if key in d else {}


@dataclass(frozen=True, eq=False)
class SensorConfig:
    """Measurement of ξ: noise and dropout.

    Attributes
    ----------
    noise
        Gaussian noise (mean and σ per coordinate).
    dropout
        Probability that a period's measurement is lost [-].
    """

    noise: MeasurementNoise
    dropout: float

    @classmethod
    def from_table(cls, d: Mapping[str, Any], n_joints: int) -> SensorConfig:
        """Validated from the ``[sensors]`` table (angles in degrees; :data:`SENSORS_TABLE`)."""
        c = SENSORS_TABLE.check(d, "sensors")
        joints = c["joint_mean_deg"]
        if isinstance(joints, list) and len(joints) != n_joints:
            raise ParameterError(
                "sensors.joint_mean_deg",
                f"expected one number or a list of {n_joints} (one per joint), got {len(joints)}",
            )
        mean = list(c["position_mean"])  # a number stands for equal entries
        mean += list(np.radians(c["attitude_mean_deg"]))
        mean += list(np.radians(joints if isinstance(joints, list) else [joints] * n_joints))
        sigma = [c["position_sigma"]] * 3
        sigma += [np.radians(c["attitude_sigma_deg"])] * 3
        sigma += [np.radians(c["joint_sigma_deg"])] * n_joints
        return cls(MeasurementNoise(np.array(mean), np.array(sigma)), c["dropout"])


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated scenario.

    Attributes
    ----------
    name
        The scenario's name.
    seed
        Seed of the run's generator.
    duration
        Length of the run [s] (the trajectory's, unless set).
    planner, controller, estimator, plant, sensors
        The validated tables; ``estimator`` is the EKF of every controller
        without its own ``[estimator.<controller>]`` sub-table.
    hqp
        The hierarchical planner's settings (``[planner.hqp]``).
    parameters
        The UVMS the run is built on (the file named by ``model``, else the
        paper's system), before the ``[plant]`` table's actuation and
        uncertainty are applied.
    estimators
        The EKF settings per controller that has its own sub-table (each
        method's estimator is tuned for its own best result, issue 5).
    table
        The resolved raw table (what a saved run records, to be repeated).
    """

    name: str
    seed: int
    duration: float | None
    planner: PlannerConfig
    controller: ControllerConfig
    estimator: EkfConfig
    plant: PlantConfig
    sensors: SensorConfig
    table: Mapping[str, Any]
    estimators: Mapping[str, EkfConfig]
    hqp: HQPSettings
    parameters: UVMSParameters

    def estimator_for(self, controller: str) -> EkfConfig:
        """The EKF settings of ``controller``."""
        return self.estimators.get(controller, self.estimator)

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return self.planner.dt

    @classmethod
    def from_table(
        cls,
        d: Mapping[str, Any],
        n_joints: int | None = None,
        trajectory: Trajectory | TrajectorySource | None = None,
        parameters: UVMSParameters | UVMSModel | None = None,
    ) -> Scenario:
        """Validate a whole scenario table.

        The UVMS is ``parameters`` if given (as :meth:`with_parameters`), else
        the file the ``model`` key names, else the paper's system; its joint
        count n sizes every per-coordinate vector (6 + n entries).
        ``n_joints``, if given, must be that count. ``trajectory``, if given,
        is the reference instead of the ``[trajectory]`` table, which then
        records it (as :meth:`with_trajectory`).
        """
        check_depth(d, "scenario")
        if not isinstance(d, Mapping):
            raise ParameterError("scenario", f"expected a table, got {type(d).__name__}")
        parameters, record = resolve_parameters(d, parameters)
        n = parameters.manipulator.n_joints
        if n_joints is not None and n_joints != n:
            raise ParameterError("n_joints", f"the scenario's model has {n} joints, got {n_joints}")
        d = {k: v for k, v in d.items() if k != "model"} | record
        n_dof = 6 + n
        checked = _check_sized(d, n)
        seed = d.get("seed")
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
            raise ParameterError("seed", f"expected an integer in [0, 2^63), got {seed!r}")
        name = check_name("name", d.get("name"))  # a file name part: not a path
        est = table(d, "estimator")
        duration = checked.get("duration")
        planner = _sized(lambda: PlannerConfig.from_scenario(d, trajectory, n_joints=n), n)
        if trajectory is not None:  # the record describes the object given
            d = {**d, "trajectory": planner.trajectory.record()}
        plant = checked["plant"]
        check_payload(
            plant["payload_mass"], plant["payload_net_weight"], parameters.environment.gravity,
            "plant.payload_net_weight",
        )  # fmt: skip
        return cls(
            name=name,
            seed=seed,
            duration=duration,
            planner=planner,
            controller=_sized(lambda: ControllerConfig.from_scenario(d, n_dof), n),
            estimator=EkfConfig.from_table(est, n_dof),
            plant=PlantConfig.from_table(table(d, "plant")),
            sensors=SensorConfig.from_table(table(d, "sensors"), n),
            table=d,
            estimators={
                name: EkfConfig.from_table({**est, **table(est, name, "estimator")}, n_dof)
                for name in CONTROLLERS
                if name in est
            },
            hqp=_hqp_settings(d, n),
            parameters=parameters,
        )

    def with_parameters(self, parameters: UVMSParameters | UVMSModel) -> Scenario:
        """The same scenario on another UVMS (how the Python API brings a model).

        ``parameters`` is :class:`~uvms_opt.model.parameters.UVMSParameters`
        or a :class:`~uvms_opt.model.uvms.UVMSModel` (its ``params``; the
        simulation builds its own model of them, with the default options).
        The scenario is validated again on it (vectors of 6 + n entries for
        its n joints). The saved record holds the parameters' digest
        (``model = {kind = "given", sha256 = …}``), not the parameters:
        the run is repeated with ``load(record, parameters=p)``, which checks
        them against the digest; without them, loading the record is an error
        that says so.
        """
        given = self.planner.trajectory if _is_given(self.table) else None
        return Scenario.from_table(self.table, trajectory=given, parameters=parameters)

    def with_trajectory(self, trajectory: Trajectory | TrajectorySource) -> Scenario:
        """The same scenario on another end-effector reference (the Python API's way).

        A :class:`~uvms_opt.planning.trajectories.Trajectory` is followed as
        given (absolute NED; start it at the end-effector's initial position);
        a :class:`~uvms_opt.planning.trajectories.TrajectorySource` builds one
        from the initial pose. :func:`~uvms_opt.sim.simulate`, the planners
        and the reports then run on it unchanged. The ``table`` (what a saved
        run records) holds ``[trajectory] kind = "given"`` with a description
        of the object (classes, T, L, R_Ed, p_Ed at five times), not the object:
        the run is repeated with ``load(record, trajectory=<the object>)``,
        which checks the object against the description; without it, loading
        the record is an error that says so.
        """
        source = as_source(trajectory)
        return replace(
            self,
            planner=self.planner.with_trajectory(source),
            table={**self.table, "trajectory": source.record()},
        )


def _is_given(d: Mapping[str, Any]) -> bool:
    traj = d.get("trajectory")
    return isinstance(traj, Mapping) and traj.get("kind") == "given"


_SIZED_HINT = "the vectors of a scenario have 6 + n entries for the model's n joints"


def _with_size_hint(exc: ParameterError, n_joints: int) -> ParameterError:
    """``exc`` with a note on the model's size if it is a wrong vector length."""
    if f"{6 + n_joints} entries" in exc.message or f"{6 + n_joints} numbers" in exc.message:
        note = f"{_SIZED_HINT} (here {n_joints}; docs/model.md §11, Another arm)"
        return ParameterError(exc.field, f"{exc.message}; {note}")
    return exc


def _check_sized(d: Mapping[str, Any], n_joints: int) -> dict[str, Any]:
    """:data:`SCENARIO_FILE` checked with the sizes of a model of ``n_joints`` joints."""
    ctx = {"n_dof": 6 + n_joints, "n_joints": n_joints}
    try:
        return SCENARIO_FILE.check(d, "", ctx)
    except ParameterError as exc:
        if n_joints == 3:
            raise
        raise _with_size_hint(exc, n_joints) from None


def _sized(build: Any, n_joints: int) -> Any:
    """``build()``, a wrong vector length's error noting the model's size."""
    try:
        return build()
    except ParameterError as exc:
        if n_joints == 3:
            raise
        raise _with_size_hint(exc, n_joints) from None


def _hqp_settings(d: Mapping[str, Any], n_joints: int) -> HQPSettings:
    """``[planner.hqp]``; without ``v_max``, the shipped bounds sized for ``n_joints``."""
    raw = _optional_table(table(d, "planner"), "hqp", "planner")
    settings = settings_from_table(raw)
    if "v_max" not in raw and settings.v_max.shape[0] != 6 + n_joints:
        settings = settings.replace(v_max=default_v_max(n_joints))
    return settings


def load(
    name_or_path: str | Path,
    changes: Mapping[str, Any] | None = None,
    trajectory: Trajectory | TrajectorySource | None = None,
    parameters: UVMSParameters | UVMSModel | None = None,
) -> Scenario:
    """A shipped scenario, a TOML file, or a saved run's ``config.json``, with ``changes``.

    ``changes`` is a nested table merged over the file's (e.g.
    ``{"plant": {"current": "none"}}``; a ``trajectory`` table with a ``kind``
    replaces the file's whole, :func:`~uvms_opt.planning.config.merge_scenario`).
    ``trajectory`` replaces the
    ``[trajectory]`` table by an object (:meth:`Scenario.with_trajectory`); a
    saved run on an object needs it again, and it must be the one recorded.
    ``parameters`` is the UVMS instead of the file's ``model``
    (:meth:`Scenario.with_parameters`); a saved run on parameters given from
    Python needs them again, and they must be the ones recorded (their
    digest). A saved run on a parameter file re-reads the file, and refuses
    it if it changed since (its sha256).
    """
    if changes is not None and not isinstance(changes, Mapping):
        raise ArgumentTypeError(
            "changes", f"expected a table of scenario changes (a mapping, e.g. "
            f"{{'plant': {{'current': 'none'}}}}) or None, got {type(changes).__name__}",
        )  # fmt: skip
    path = Path(str(name_or_path))
    if path.suffix == ".json" and path.is_file():
        try:
            raw = read_json(path, "scenario")
        except ConfigError as exc:  # the field stays "scenario"; the message names the file
            raise ConfigError("scenario", f"{path}: {exc.message}") from None
        if not isinstance(raw, dict):
            raise ConfigError("scenario", f"{path}: expected a JSON object (scenario or record)")
        if isinstance(raw.get("scenario"), Mapping):  # a saved run's record
            n = recorded_joints(raw["scenario"])
            raw = dict(RUN_RECORD.check(raw, "", {"n_dof": 6 + n, "n_joints": n})["scenario"])
    else:
        raw = load_scenario(name_or_path)
    if changes:
        check_depth(changes, "changes")
    return Scenario.from_table(
        merge_scenario(raw, changes or {}), trajectory=trajectory, parameters=parameters
    )
