"""Loading a UVMS's parameters from TOML: :func:`load_parameters`, :func:`parameters_from_dict`.

The paper's system (Appendix A, Tables 3, 4 and A1, read as in ``docs/model.md``
§2) is shipped as ``uvms_opt/data/paper_uvms.toml``. Every value is checked
when it is read: a missing field, a non-finite number, a non-positive mass or a
non-positive-definite inertia raises :class:`~uvms_opt.exceptions.ParameterError`
naming the field. Units are SI; angles are radians in the records
(:mod:`.parameter_types`, re-exported here), degrees in the TOML fields whose
name ends in ``_deg``.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ConfigError, ParameterError
from .parameter_fields import _coefficients, _get, _number, _vector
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
    "parameters_from_dict",
]


def _parse_vehicle(d: Mapping[str, Any]) -> VehicleParameters:
    p = "vehicle"
    inertia = _vector(_get(d, "inertia", p), f"{p}.inertia", 3)
    if np.any(inertia <= 0.0):
        raise ParameterError(f"{p}.inertia", f"moments must be > 0, got {inertia.tolist()}")
    i_xx, i_yy, i_zz = inertia
    if i_xx + i_yy < i_zz or i_yy + i_zz < i_xx or i_zz + i_xx < i_yy:
        raise ParameterError(f"{p}.inertia", "violates the triangle inequality of a rigid body")
    added = _coefficients(AddedMassCoefficients, _get(d, "added_mass", p), f"{p}.added_mass")
    vehicle = VehicleParameters(
        length=_number(_get(d, "length", p), f"{p}.length", low=0.0, low_open=True),
        diameter=_number(_get(d, "diameter", p), f"{p}.diameter", low=0.0, low_open=True),
        mass=_number(_get(d, "mass", p), f"{p}.mass", low=0.0, low_open=True),
        weight=_number(_get(d, "weight", p), f"{p}.weight", low=0.0),
        buoyancy=_number(_get(d, "buoyancy", p), f"{p}.buoyancy", low=0.0),
        inertia=inertia,
        r_g=_vector(_get(d, "r_g", p), f"{p}.r_g", 3),
        r_b=_vector(_get(d, "r_b", p), f"{p}.r_b", 3),
        added_mass=added,
        drag=_coefficients(DragCoefficients, _get(d, "drag", p), f"{p}.drag"),
        lift=_coefficients(LiftCoefficients, _get(d, "lift", p), f"{p}.lift"),
    )
    from .vehicle import added_mass_matrix  # local: vehicle imports this module

    eig = np.linalg.eigvalsh(0.5 * (added_mass_matrix(added) + added_mass_matrix(added).T))
    if eig.min() < 0.0:
        raise ParameterError(
            f"{p}.added_mass",
            f"M_A must be positive semidefinite, least eigenvalue {eig.min():.3g}",
        )
    return vehicle


def _parse_thrusters(d: Mapping[str, Any]) -> ThrusterParameters:
    p = "thrusters"
    r = _vector(_get(d, "r", p), f"{p}.r", 5)
    if np.any(r <= 0.0):
        raise ParameterError(f"{p}.r", f"lever arms must be > 0, got {r.tolist()}")
    return ThrusterParameters(
        r=r,
        max_thrust=_number(_get(d, "max_thrust", p), f"{p}.max_thrust", low=0.0, low_open=True),
        time_constant=_number(_get(d, "time_constant", p), f"{p}.time_constant", low=0.0),
        efficiency=_number(
            _get(d, "efficiency", p), f"{p}.efficiency", low=0.0, high=1.0, low_open=True
        ),
    )


def _parse_manipulator(d: Mapping[str, Any]) -> ManipulatorParameters:
    p = "manipulator"
    raw_joints = _get(d, "joints", p)
    raw_links = _get(d, "links", p)
    if not isinstance(raw_joints, list) or not raw_joints:
        raise ParameterError(f"{p}.joints", "expected a non-empty array of tables")
    if not isinstance(raw_links, list) or len(raw_links) != len(raw_joints):
        raise ParameterError(f"{p}.links", f"expected {len(raw_joints)} links, one per joint")
    joints = []
    for k, j in enumerate(raw_joints):
        jp = f"{p}.joints[{k}]"
        lower = math.radians(_number(_get(j, "lower_deg", jp), f"{jp}.lower_deg", low=-360.0))
        upper = math.radians(_number(_get(j, "upper_deg", jp), f"{jp}.upper_deg", high=360.0))
        if lower >= upper:
            raise ParameterError(f"{jp}.upper_deg", "must be greater than lower_deg")
        joints.append(
            JointParameters(
                name=str(j.get("name", f"joint{k + 1}")),
                alpha=math.radians(_number(_get(j, "alpha_deg", jp), f"{jp}.alpha_deg")),
                a=_number(_get(j, "a", jp), f"{jp}.a", low=0.0),
                d=_number(_get(j, "d", jp), f"{jp}.d"),
                lower=lower,
                upper=upper,
            )
        )
    links = []
    for k, link in enumerate(raw_links):
        lp = f"{p}.links[{k}]"
        links.append(
            LinkParameters(
                name=str(link.get("name", f"link{k + 1}")),
                length=_number(_get(link, "length", lp), f"{lp}.length", low=0.0, low_open=True),
                diameter=_number(
                    _get(link, "diameter", lp), f"{lp}.diameter", low=0.0, low_open=True
                ),
                mass=_number(_get(link, "mass", lp), f"{lp}.mass", low=0.0, low_open=True),
                buoyancy=_number(_get(link, "buoyancy", lp), f"{lp}.buoyancy", low=0.0),
                weight=_number(_get(link, "weight", lp), f"{lp}.weight", low=0.0),
            )
        )
    ee = _get(d, "end_effector", p)
    ep = f"{p}.end_effector"
    end_effector = (
        math.radians(_number(_get(ee, "alpha_deg", ep), f"{ep}.alpha_deg")),
        _number(_get(ee, "a", ep), f"{ep}.a", low=0.0),
        _number(_get(ee, "d", ep), f"{ep}.d"),
    )
    n = len(joints)
    initial_q = np.radians(_vector(_get(d, "initial_q_deg", p), f"{p}.initial_q_deg", n))
    for k, (qk, j) in enumerate(zip(initial_q, joints, strict=True)):
        if not j.lower <= qk <= j.upper:
            raise ParameterError(
                f"{p}.initial_q_deg[{k}]",
                f"must lie in [{math.degrees(j.lower):g}, {math.degrees(j.upper):g}] deg",
            )
    initial_q.setflags(write=False)
    base_rpy = np.radians(_vector(_get(d, "base_rpy_deg", p), f"{p}.base_rpy_deg", 3))
    base_rpy.setflags(write=False)
    strips = _get(d, "strips", p)
    if isinstance(strips, bool) or not isinstance(strips, int) or not 1 <= strips <= 100:
        raise ParameterError(f"{p}.strips", f"expected an integer in [1, 100], got {strips!r}")
    return ManipulatorParameters(
        base_position=_vector(_get(d, "base_position", p), f"{p}.base_position", 3),
        base_rpy=base_rpy,
        joints=tuple(joints),
        end_effector=end_effector,
        links=tuple(links),
        max_torque=_number(_get(d, "max_torque", p), f"{p}.max_torque", low=0.0, low_open=True),
        max_joint_rate=_number(
            _get(d, "max_joint_rate", p), f"{p}.max_joint_rate", low=0.0, low_open=True
        ),
        drag_coefficient=_number(_get(d, "drag_coefficient", p), f"{p}.drag_coefficient", low=0.0),
        axial_coefficient=_number(
            _get(d, "axial_coefficient", p), f"{p}.axial_coefficient", low=0.0
        ),
        strips=strips,
        initial_q=initial_q,
    )


def parameters_from_dict(d: Mapping[str, Any]) -> UVMSParameters:
    """Build validated :class:`UVMSParameters` from a nested mapping (the TOML layout)."""
    env = _get(d, "environment", "")
    environment = Environment(
        rho=_number(_get(env, "rho", "environment"), "environment.rho", low=0.0, low_open=True),
        gravity=_number(
            _get(env, "gravity", "environment"), "environment.gravity", low=0.0, low_open=True
        ),
    )
    payload_d = d.get("payload", {})
    params = UVMSParameters(
        environment=environment,
        vehicle=_parse_vehicle(_get(d, "vehicle", "")),
        thrusters=_parse_thrusters(_get(d, "thrusters", "")),
        manipulator=_parse_manipulator(_get(d, "manipulator", "")),
    )
    return params.with_payload(
        _get(payload_d, "mass", "payload") if payload_d else 0.0,
        _get(payload_d, "net_weight", "payload") if payload_d else 0.0,
    )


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
        The file cannot be read or is not valid TOML.
    ParameterError
        A field is missing or out of range (the message names it).
    """
    try:
        if path is None:
            text = resources.files("uvms_opt").joinpath("data/paper_uvms.toml").read_text()
            source = "paper_uvms.toml"
        else:
            source = str(path)
            text = Path(path).read_text()
        data = tomllib.loads(text)
    except OSError as exc:
        raise ConfigError(str(path), f"cannot read: {exc.strerror or exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(source, f"invalid TOML: {exc}") from exc
    return parameters_from_dict(data)
