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
    it, the paper's system.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..allocation.faults import Fault
from ..control.config import CONTROLLERS, ControllerConfig
from ..estimation.config import EkfConfig
from ..estimation.noise import MeasurementNoise
from ..exceptions import ConfigError, ParameterError
from ..model.parameters import UVMSParameters, load_parameters
from ..planning.config import PlannerConfig, load_scenario, merge_scenario
from ..planning.hqp import HQPSettings, settings_from_table
from ..planning.trajectories import Trajectory, TrajectorySource, as_source
from ..validation import choice, merge_tables, number, table

__all__ = ["PlantConfig", "Scenario", "SensorConfig", "ideal_plant", "load"]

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


_CURRENTS = ("paper", "none")

_ESTIMATOR_KEYS = {
    "prediction": None, "model_error": None, "disturbance_time": None,
    "sigma_floor": None, "zeta_sigma": None, "augment": None, "disturbance_channels": None,
}  # fmt: skip
#: Every key a scenario table may hold (None: a value; a dict: a sub-table). A key not
#: listed is a typo until proven otherwise, and is rejected with the accepted ones.
_LAYOUT: dict[str, Any] = {
    "name": None, "seed": None, "duration": None, "model": None,
    "trajectory": None,  # checked per kind by planning.trajectories.trajectory_source
    "planner": {
        "variant": None, "dt": None, "K_f": None, "K_s": None, "alpha": None, "lam": None,
        "t_s": None, "K_zeta": None, "table5_reading": None, "w_reading": None, "roll": None,
        "singular_threshold": None, "singular_damping": None, "singular_projector": None,
        "hqp": None,  # checked by planning.hqp.settings_from_table
    },
    "controller": {
        "k1": None, "k2": None, "k_E": None, "ee_scaling": None, "ee_law": None,
        "T": None,
        "fuzzy": {"rho_max": None, "scales": None, "epsilon": None},
        "hinf": {"q_e": None, "q_edot": None, "r": None, "gamma": None},
    },
    "estimator": {**_ESTIMATOR_KEYS, **{name: dict(_ESTIMATOR_KEYS) for name in CONTROLLERS}},
    "plant": {
        "uncertainty": None, "uncertainty_mode": None, "payload_mass": None,
        "payload_net_weight": None, "current": None, "time_constant": None,
        "efficiency": None, "max_thrust": None, "max_torque": None, "substeps": None,
        "fault": {"actuator": None, "value": None, "start": None},
    },
    "sensors": {
        "position_mean": None, "position_sigma": None, "attitude_mean_deg": None,
        "attitude_sigma_deg": None, "joint_mean_deg": None, "joint_sigma_deg": None,
        "dropout": None,
    },
}  # fmt: skip


def _check_keys(d: Mapping[str, Any], layout: Mapping[str, Any], path: str = "") -> None:
    """Reject keys the layout does not know, naming the field and the accepted keys."""
    for key, value in d.items():
        name = f"{path}.{key}" if path else str(key)
        if key not in layout:
            raise ParameterError(name, f"unknown key; expected one of {sorted(layout)}")
        sub = layout[key]
        if isinstance(sub, dict) and isinstance(value, Mapping):
            _check_keys(value, sub, name)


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

    @classmethod
    def from_table(cls, d: Mapping[str, Any]) -> PlantConfig:
        """Validated from the ``[plant]`` table."""
        p = "plant"
        substeps = number(d, "substeps", 1, 1000, p)
        if substeps != int(substeps):
            raise ParameterError(
                "plant.substeps", f"must be an integer in [1, 1000], got {substeps}"
            )
        return cls(
            uncertainty=number(d, "uncertainty", 0.0, 0.5, p),
            uncertainty_mode=choice(d, "uncertainty_mode", ("plus", "random"), p),
            payload_mass=number(d, "payload_mass", 0.0, 100.0, p),
            payload_net_weight=number(d, "payload_net_weight", -1e3, 1e3, p),
            current=choice(d, "current", _CURRENTS, p),
            time_constant=number(d, "time_constant", 0.0, 10.0, p),
            efficiency=number(d, "efficiency", 0.01, 1.0, p),
            max_thrust=number(d, "max_thrust", 1e-3, 1e4, p),
            max_torque=number(d, "max_torque", 1e-3, 1e4, p),
            substeps=int(substeps),
            fault=_fault(d),
        )


def _optional_table(d: Mapping[str, Any], key: str, path: str) -> Mapping[str, Any]:
    return table(d, key, path) if key in d else {}


def _fault(d: Mapping[str, Any], n_inputs: int = 8) -> Fault | None:
    if "fault" not in d:
        return None
    f = table(d, "fault", "plant")
    p = "plant.fault"
    actuator = number(f, "actuator", 0, n_inputs - 1, p)
    if actuator != int(actuator):
        raise ParameterError(f"{p}.actuator", f"must be an integer in [0, {n_inputs - 1}]")
    return Fault(int(actuator), number(f, "value", -1e4, 1e4, p), number(f, "start", 0.0, 1e5, p))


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
        """Validated from the ``[sensors]`` table (angles in degrees)."""
        p = "sensors"
        mean = [number(d, "position_mean", -1.0, 1.0, p)] * 3
        mean += [np.radians(number(d, "attitude_mean_deg", -10.0, 10.0, p))] * 3
        mean += [np.radians(number(d, "joint_mean_deg", -10.0, 10.0, p))] * n_joints
        sigma = [number(d, "position_sigma", 0.0, 1.0, p)] * 3
        sigma += [np.radians(number(d, "attitude_sigma_deg", 0.0, 10.0, p))] * 3
        sigma += [np.radians(number(d, "joint_sigma_deg", 0.0, 10.0, p))] * n_joints
        return cls(
            MeasurementNoise(np.array(mean), np.array(sigma)),
            number(d, "dropout", 0.0, 0.9, p),
        )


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
        n_joints: int = 3,
        trajectory: Trajectory | TrajectorySource | None = None,
    ) -> Scenario:
        """Validate a whole scenario table.

        ``trajectory``, if given, is the reference instead of the ``[trajectory]``
        table, which then records it (as :meth:`with_trajectory`).
        """
        n_dof = 6 + n_joints
        _check_keys(d, _LAYOUT)
        seed = d.get("seed")
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
            raise ParameterError("seed", f"expected an integer in [0, 2^63), got {seed!r}")
        name = d.get("name")
        if not isinstance(name, str) or not name:
            raise ParameterError("name", f"expected a non-empty string, got {name!r}")
        est = table(d, "estimator")
        duration = None
        if "duration" in d:
            duration = number(d, "duration", 0.0, 1e5, "scenario")
        planner = PlannerConfig.from_scenario(d, trajectory)
        if trajectory is not None:  # the record describes the object given
            d = {**d, "trajectory": planner.trajectory.record()}
        return cls(
            name=name,
            seed=seed,
            duration=duration,
            planner=planner,
            controller=ControllerConfig.from_scenario(d, n_dof),
            estimator=EkfConfig.from_table(est, n_dof),
            plant=PlantConfig.from_table(table(d, "plant")),
            sensors=SensorConfig.from_table(table(d, "sensors"), n_joints),
            table=d,
            estimators={
                name: EkfConfig.from_table({**est, **table(est, name, "estimator")}, n_dof)
                for name in CONTROLLERS
                if name in est
            },
            hqp=settings_from_table(_optional_table(table(d, "planner"), "hqp", "planner")),
            parameters=_parameters(d),
        )

    def with_parameters(self, parameters: UVMSParameters) -> Scenario:
        """The same scenario on another UVMS (how the Python API brings a model).

        The saved record keeps the scenario's table only: a run on parameters
        that no file holds is repeated by passing them again.
        """
        if not isinstance(parameters, UVMSParameters):
            raise ParameterError(
                "parameters", f"expected UVMSParameters, got {type(parameters).__name__}"
            )
        return replace(self, parameters=parameters)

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


def _parameters(d: Mapping[str, Any]) -> UVMSParameters:
    """The parameters the ``model`` key names (the paper's system without it)."""
    if "model" not in d:
        return load_parameters()
    path = d["model"]
    if not isinstance(path, str) or not path:
        raise ParameterError("model", f"expected the path of a parameter file, got {path!r}")
    if not Path(path).is_file():
        raise ParameterError("model", f"{path!r} is not a file")
    return load_parameters(path)


def load(
    name_or_path: str | Path,
    changes: Mapping[str, Any] | None = None,
    trajectory: Trajectory | TrajectorySource | None = None,
) -> Scenario:
    """A shipped scenario, a TOML file, or a saved run's ``config.json``, with ``changes``.

    ``changes`` is a nested table merged over the file's (e.g.
    ``{"plant": {"current": "none"}}``; a ``trajectory`` table with a ``kind``
    replaces the file's whole, :func:`~uvms_opt.planning.config.merge_scenario`).
    ``trajectory`` replaces the
    ``[trajectory]`` table by an object (:meth:`Scenario.with_trajectory`); a
    saved run on an object needs it again, and it must be the one recorded.
    """
    path = Path(str(name_or_path))
    if path.suffix == ".json" and path.is_file():
        try:
            raw = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise ConfigError("scenario", f"{path}: cannot read: {exc}") from exc
        raw = raw.get("scenario", raw) if isinstance(raw, dict) else raw
        if not isinstance(raw, dict):
            raise ConfigError("scenario", f"{path}: expected a JSON object")
    else:
        raw = load_scenario(name_or_path)
    return Scenario.from_table(merge_scenario(raw, changes or {}), trajectory=trajectory)
