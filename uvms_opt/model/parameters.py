"""Loading a UVMS's parameters from TOML: :func:`load_parameters`, :func:`parameters_from_dict`.

The paper's system (Appendix A, Tables 3, 4 and A1, read as in ``docs/model.md``
§2) is shipped as ``uvms_opt/data/paper_uvms.toml``. Every value is checked
against the file's schema (:data:`~.parameter_schema.PARAMETER_FILE`: every
key, type, physical range and relation) before anything is built: a failure
raises :class:`~uvms_opt.exceptions.ParameterError` naming the field. Units
are SI; angles are radians in the records (:mod:`.parameter_types`,
re-exported here), degrees in the TOML fields whose name ends in ``_deg``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..io import parse_toml, read_text
from .parameter_schema import PARAMETER_FILE, check_mass_matrix
from .parameter_types import (
    AddedMassCoefficients,
    DragCoefficients,
    Environment,
    JointParameters,
    LiftCoefficients,
    LinkParameters,
    ManipulatorParameters,
    PayloadParameters,
    ThrusterParameters,
    UVMSParameters,
    VehicleParameters,
)

__all__ = [
    "AddedMassCoefficients",
    "DragCoefficients",
    "Environment",
    "JointParameters",
    "LiftCoefficients",
    "LinkParameters",
    "ManipulatorParameters",
    "PayloadParameters",
    "ThrusterParameters",
    "UVMSParameters",
    "VehicleParameters",
    "load_parameters",
    "parameters_digest",
    "parameters_from_dict",
]


def _readonly(values: list[float]) -> np.ndarray:
    out = np.array(values, dtype=float)
    out.setflags(write=False)
    return out


def _vehicle(c: Mapping[str, Any]) -> VehicleParameters:
    return VehicleParameters(
        length=c["length"],
        diameter=c["diameter"],
        mass=c["mass"],
        weight=c["weight"],
        buoyancy=c["buoyancy"],
        inertia=_readonly(c["inertia"]),
        r_g=_readonly(c["r_g"]),
        r_b=_readonly(c["r_b"]),
        added_mass=AddedMassCoefficients(**c["added_mass"]),
        drag=DragCoefficients(**c["drag"]),
        lift=LiftCoefficients(**c["lift"]),
    )


def _thrusters(c: Mapping[str, Any]) -> ThrusterParameters:
    return ThrusterParameters(
        r=_readonly(c["r"]),
        max_thrust=c["max_thrust"],
        time_constant=c["time_constant"],
        efficiency=c["efficiency"],
    )


def _manipulator(c: Mapping[str, Any]) -> ManipulatorParameters:
    joints = tuple(
        JointParameters(
            name=j.get("name", f"joint{k + 1}"),
            alpha=math.radians(j["alpha_deg"]),
            a=j["a"],
            d=j["d"],
            lower=math.radians(j["lower_deg"]),
            upper=math.radians(j["upper_deg"]),
        )
        for k, j in enumerate(c["joints"])
    )
    links = tuple(
        LinkParameters(
            name=link.get("name", f"link{k + 1}"),
            length=link["length"],
            diameter=link["diameter"],
            mass=link["mass"],
            buoyancy=link["buoyancy"],
            weight=link["weight"],
        )
        for k, link in enumerate(c["links"])
    )
    ee = c["end_effector"]
    initial_q = np.radians(_readonly(c["initial_q_deg"]))
    initial_q.setflags(write=False)
    base_rpy = np.radians(_readonly(c["base_rpy_deg"]))
    base_rpy.setflags(write=False)
    return ManipulatorParameters(
        base_position=_readonly(c["base_position"]),
        base_rpy=base_rpy,
        joints=joints,
        end_effector=(math.radians(ee["alpha_deg"]), ee["a"], ee["d"]),
        links=links,
        max_torque=c["max_torque"],
        max_joint_rate=c["max_joint_rate"],
        drag_coefficient=c["drag_coefficient"],
        axial_coefficient=c["axial_coefficient"],
        strips=c["strips"],
        initial_q=initial_q,
    )


def parameters_from_dict(d: Mapping[str, Any]) -> UVMSParameters:
    """Build validated :class:`UVMSParameters` from a nested mapping (the TOML layout).

    Every key, type, range and relation of :data:`~.parameter_schema.PARAMETER_FILE`
    is checked first, then the mass matrix M at the initial state
    (:func:`~.parameter_schema.check_mass_matrix`).

    Raises
    ------
    ParameterError
        Naming the first field that is missing, unknown, of the wrong type, out
        of its range or against a relation, with what is accepted.
    """
    c = PARAMETER_FILE.check(d, "")
    env = c["environment"]
    params = UVMSParameters(
        environment=Environment(rho=env["rho"], gravity=env["gravity"]),
        vehicle=_vehicle(c["vehicle"]),
        thrusters=_thrusters(c["thrusters"]),
        manipulator=_manipulator(c["manipulator"]),
    )
    payload = c.get("payload", {})
    params = params.with_payload(payload.get("mass", 0.0), payload.get("net_weight", 0.0))
    from .uvms import UVMSModel  # local: the model is built on these records

    model = UVMSModel(params)
    check_mass_matrix(model.mass_matrix(model.initial_state()[0]))
    return params


def load_parameters(path: str | Path | None = None) -> UVMSParameters:
    """Load UVMS parameters from a TOML file (default: the paper's system).

    Parameters
    ----------
    path
        A TOML file in the layout of ``uvms_opt/data/paper_uvms.toml``, or
        None for that file.

    Raises
    ------
    ConfigError
        The file cannot be read, is not UTF-8 text, is not valid TOML or is
        nested too deep (:func:`uvms_opt.io.read_toml`).
    ParameterError
        A field is missing, unknown, out of range or against a relation
        (:func:`parameters_from_dict`; the message names it).
    """
    if path is None:
        text = resources.files("uvms_opt").joinpath("data/paper_uvms.toml").read_text("utf-8")
        source = "paper_uvms.toml"
    else:
        source = str(path)
        text = read_text(path, source)
    return parameters_from_dict(parse_toml(text, source))


def _canonical(value: Any) -> Any:
    """``value`` as JSON-ready data: dataclasses by field name, arrays as lists of floats."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _canonical(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, np.ndarray):
        return [_canonical(x) for x in value.tolist()]
    if isinstance(value, list | tuple):
        return [_canonical(x) for x in value]
    if isinstance(value, bool | str) or value is None:
        return value
    if isinstance(value, int | float | np.integer | np.floating):
        return float(value).hex()  # exact, and 1 and 1.0 alike
    raise TypeError(f"no canonical form for {type(value).__name__}")


def parameters_digest(params: UVMSParameters) -> str:
    """The sha256 (64 hex digits) of the parameters' canonical form.

    Every field of the records, numbers exact (``float.hex``): two parameter
    sets have the same digest exactly when every value is equal, however they
    were built (a file, :meth:`~UVMSParameters.with_changes`, …). A saved run
    on parameters given from Python records it, to check them when repeated.
    """
    text = json.dumps(_canonical(params), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()
