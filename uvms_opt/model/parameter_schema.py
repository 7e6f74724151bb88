"""The schema of a parameter file (the layout of ``uvms_opt/data/paper_uvms.toml``).

:data:`PARAMETER_FILE` names every key, its type, its physical range and the
relations between values (docs/model.md §2, *Validation*): weight against
mass·g, buoyancy against the displaced volume, dissipative drag, size and
centres of the hull, joint limits. :func:`~.parameters.parameters_from_dict`
checks a table against it before it builds anything; the mass matrix at the
initial state is checked on the built model (:func:`check_mass_matrix`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from ..exceptions import ParameterError
from ..schema import Context, Integer, Number, Table, TableArray, Text, Vector
from .parameter_types import AddedMassCoefficients, DragCoefficients, LiftCoefficients

__all__ = [
    "BUOYANCY_FACTOR",
    "MAX_CONDITION",
    "PARAMETER_FILE",
    "WEIGHT_TOLERANCE",
    "check_mass_matrix",
    "check_payload",
]

WEIGHT_TOLERANCE = 0.01
"""|W − m g| ≤ this × m g for the hull and every link: a weight in air is m g; Table 4
rounds the links' (docs/model.md §2; the paper's ratios: docs/reliability.md)."""

BUOYANCY_FACTOR = 5.0
"""B within [1/f, f] × ρ g V of the cylinder of the body's length and diameter: wide
enough for a tapered hull and for the paper's links as printed in Table 4 (their ratios:
docs/reliability.md, *Input files*)."""

MAX_CONDITION = 1e9
"""Largest λ_max/λ_min of the mass matrix M at the initial state (the paper's:
docs/reliability.md)."""

_ANGLE = Number(-360.0, 360.0, unit="deg")
_OFFSET = Number(-10.0, 10.0, unit="m")
_COEFFICIENT = Number(-1e6, 1e6)
_DIRECTIONS = np.linspace(0.0, 2.0 * math.pi, 3600, endpoint=False)


def _coefficients(cls: type) -> Table:
    return Table({f.name: _COEFFICIENT for f in dataclasses.fields(cls)})


# --------------------------------------------------------------------------- relations
def _weight(d: dict[str, Any], path: str, g: float) -> None:
    mg = d["mass"] * g
    if abs(d["weight"] - mg) > WEIGHT_TOLERANCE * mg:
        raise ParameterError(
            f"{path}.weight",
            f"must equal mass·g = {mg:.6g} N within {100 * WEIGHT_TOLERANCE:g} %, "
            f"got {d['weight']:g} N",
        )


def _buoyancy(d: dict[str, Any], path: str, rho: float, g: float) -> None:
    volume = math.pi * d["diameter"] ** 2 / 4.0 * d["length"]
    rho_g_v = rho * g * volume
    low, high = rho_g_v / BUOYANCY_FACTOR, rho_g_v * BUOYANCY_FACTOR
    if not low <= d["buoyancy"] <= high:
        raise ParameterError(
            f"{path}.buoyancy",
            f"must lie within a factor {BUOYANCY_FACTOR:g} of ρgV = {rho_g_v:.4g} N of the "
            f"{d['length']:g} m × {d['diameter']:g} m cylinder, in [{low:.4g}, {high:.4g}] N, "
            f"got {d['buoyancy']:g} N",
        )


def _slender(d: dict[str, Any], path: str, ctx: Context) -> None:
    if d["diameter"] >= d["length"]:
        raise ParameterError(
            f"{path}.diameter",
            f"must be below the length {d['length']:g} m, got {d['diameter']:g} m",
        )


def _bodies(d: dict[str, Any], path: str, ctx: Context) -> None:
    """Weight and buoyancy of the hull and the links, with the file's ρ and g."""
    rho, g = d["environment"]["rho"], d["environment"]["gravity"]
    bodies = [("vehicle", d["vehicle"])]
    bodies += [(f"manipulator.links[{k}]", b) for k, b in enumerate(d["manipulator"]["links"])]
    for name, body in bodies:
        _weight(body, name, g)
        _buoyancy(body, name, rho, g)
    payload = d.get("payload", {})
    check_payload(payload.get("mass", 0.0), payload.get("net_weight", 0.0), g, "payload.net_weight")


def check_payload(mass: float, net_weight: float, gravity: float, name: str) -> None:
    """A payload's net weight in water, its weight less its buoyancy, is at most m g [N]."""
    mg = mass * gravity
    if net_weight > mg * (1.0 + WEIGHT_TOLERANCE):
        raise ParameterError(
            name,
            f"must be at most mass·g = {mg:.6g} N (weight less buoyancy), got {net_weight:g} N",
        )


def _pair_power(d_ii: float, d_ij: float, d_ji: float, d_jj: float) -> float:
    """The largest, over directions, of ν_i F_i + ν_j F_j, |ν| = 1, for F = D'(|ν|∘ν) on a pair."""
    c, s = np.cos(_DIRECTIONS), np.sin(_DIRECTIONS)
    p = c * (d_ii * np.abs(c) * c + d_ij * np.abs(s) * s)
    p += s * (d_ji * np.abs(c) * c + d_jj * np.abs(s) * s)
    return float(p.max())


def _dissipative(d: dict[str, Any], path: str, ctx: Context) -> None:
    """Quadratic drag never adds energy: ν·F_drag(ν) ≤ 0 for every ν (docs/model.md §2)."""
    c = d["drag"]
    for key in ("X_uu", "Y_vv", "Z_ww", "K_pp", "M_qq", "N_rr"):
        if c[key] > 0.0:
            raise ParameterError(
                f"{path}.drag.{key}", f"must be <= 0 (drag opposes the motion), got {c[key]:g}"
            )
    for field, coefficients in (
        ("Y_rr", (c["Y_vv"], c["Y_rr"], c["N_vv"], c["N_rr"])),
        ("M_ww", (c["Z_ww"], c["Z_qq"], c["M_ww"], c["M_qq"])),
    ):
        power = _pair_power(*coefficients)
        if power > 1e-12 * max(abs(x) for x in coefficients):
            raise ParameterError(
                f"{path}.drag.{field}",
                f"the cross terms make the drag add energy (ν·F = {power:.3g} W at |ν| = 1 on "
                "some direction): |cross terms| too large against the diagonal",
            )


def _centres(d: dict[str, Any], path: str, ctx: Context) -> None:
    half = (d["length"] / 2.0, d["diameter"] / 2.0, d["diameter"] / 2.0)
    for key in ("r_g", "r_b"):
        for i, (x, h) in enumerate(zip(d[key], half, strict=True)):
            if abs(x) > h:
                raise ParameterError(
                    f"{path}.{key}[{i}]",
                    f"must lie inside the hull, in [{-h:g}, {h:g}] m, got {x:g}",
                )


def _rigid_body(d: dict[str, Any], path: str, ctx: Context) -> None:
    i_xx, i_yy, i_zz = d["inertia"]
    if i_xx + i_yy < i_zz or i_yy + i_zz < i_xx or i_zz + i_xx < i_yy:
        raise ParameterError(f"{path}.inertia", "violates the triangle inequality of a rigid body")


def _added_mass_psd(d: dict[str, Any], path: str, ctx: Context) -> None:
    from .vehicle import added_mass_matrix  # local: vehicle imports the records

    m_a = added_mass_matrix(AddedMassCoefficients(**d["added_mass"]))
    eig = np.linalg.eigvalsh(0.5 * (m_a + m_a.T))
    if eig.min() < 0.0:
        raise ParameterError(
            f"{path}.added_mass",
            f"M_A must be positive semidefinite, least eigenvalue {eig.min():.3g}",
        )


def _vehicle(d: dict[str, Any], path: str, ctx: Context) -> None:
    for check in (_slender, _centres, _rigid_body, _added_mass_psd, _dissipative):
        check(d, path, ctx)


def _joint_limits(d: dict[str, Any], path: str, ctx: Context) -> None:
    if d["lower_deg"] >= d["upper_deg"]:
        raise ParameterError(
            f"{path}.upper_deg",
            f"must be greater than lower_deg = {d['lower_deg']:g}, got {d['upper_deg']:g}",
        )


def _arm(d: dict[str, Any], path: str, ctx: Context) -> None:
    joints, n = d["joints"], len(d["joints"])
    if len(d["links"]) != n:
        raise ParameterError(f"{path}.links", f"expected {n} links, one per joint")
    seen: dict[str, int] = {}
    for k, j in enumerate(joints):
        name = j.get("name")
        if name is None:
            continue
        if name in seen:
            raise ParameterError(
                f"{path}.joints[{k}].name",
                f"{name!r} is already the name of joints[{seen[name]}]; joint names are unique",
            )
        seen[name] = k
    q0 = d["initial_q_deg"]
    if len(q0) != n:
        raise ParameterError(
            f"{path}.initial_q_deg", f"expected a list of {n} numbers (one per joint), got {q0}"
        )
    for k, (qk, j) in enumerate(zip(q0, joints, strict=True)):
        # the same comparison the records make, in radians
        lower, upper = math.radians(j["lower_deg"]), math.radians(j["upper_deg"])
        if not lower <= math.radians(qk) <= upper:
            raise ParameterError(
                f"{path}.initial_q_deg[{k}]",
                f"must lie in [{j['lower_deg']:g}, {j['upper_deg']:g}] deg, got {qk:g}",
            )


# --------------------------------------------------------------------------- tables
_JOINT = Table(
    {
        "name": Text(64),
        "alpha_deg": _ANGLE,
        "a": Number(0.0, 10.0, unit="m"),
        "d": _OFFSET,
        "lower_deg": _ANGLE,
        "upper_deg": _ANGLE,
    },
    optional=frozenset({"name"}),
    relations=(_joint_limits,),
)

_LINK = Table(
    {
        "name": Text(64),
        "length": Number(0.0, 10.0, low_open=True, unit="m"),
        "diameter": Number(0.0, 1.0, low_open=True, unit="m"),
        "mass": Number(0.0, 1e4, low_open=True, unit="kg"),
        "buoyancy": Number(0.0, 1e5, unit="N"),
        "weight": Number(0.0, 1e5, unit="N"),
    },
    optional=frozenset({"name"}),
    relations=(_slender,),
)

PARAMETER_FILE = Table(
    {
        "environment": Table(
            {
                # liquid water: fresh (1000) to brines (~1200); sea water 1020-1030
                "rho": Number(900.0, 1300.0, unit="kg/m³"),
                # Earth's surface, equator (9.78) to poles (9.83)
                "gravity": Number(9.7, 9.9, unit="m/s²"),
            }
        ),
        "vehicle": Table(
            {
                "length": Number(0.05, 50.0, unit="m"),
                "diameter": Number(0.01, 10.0, unit="m"),
                "mass": Number(0.0, 1e5, low_open=True, unit="kg"),
                "weight": Number(0.0, 1e6, unit="N"),
                "buoyancy": Number(0.0, 1e6, unit="N"),
                "inertia": Vector(Number(0.0, 1e6, low_open=True, unit="kg·m²"), 3),
                "r_g": Vector(_OFFSET, 3),
                "r_b": Vector(_OFFSET, 3),
                "added_mass": _coefficients(AddedMassCoefficients),
                "drag": _coefficients(DragCoefficients),
                "lift": _coefficients(LiftCoefficients),
            },
            relations=(_vehicle,),
        ),
        "thrusters": Table(
            {
                "r": Vector(Number(0.0, 10.0, low_open=True, unit="m"), 5),
                "max_thrust": Number(0.0, 1e5, low_open=True, unit="N"),
                "time_constant": Number(0.0, 10.0, unit="s"),
                "efficiency": Number(0.0, 1.0, low_open=True),
            }
        ),
        "manipulator": Table(
            {
                "base_position": Vector(_OFFSET, 3),
                "base_rpy_deg": Vector(_ANGLE, 3),
                "max_torque": Number(0.0, 1e5, low_open=True, unit="N·m"),
                "max_joint_rate": Number(0.0, 100.0, low_open=True, unit="rad/s"),
                "drag_coefficient": Number(0.0, 10.0),
                "axial_coefficient": Number(0.0, 10.0),
                "strips": Integer(1, 100),
                "initial_q_deg": Vector(_ANGLE, None, max_size=16),
                "joints": TableArray(_JOINT),
                "links": TableArray(_LINK),
                "end_effector": Table(
                    {"alpha_deg": _ANGLE, "a": Number(0.0, 10.0, unit="m"), "d": _OFFSET}
                ),
            },
            relations=(_arm,),
        ),
        "payload": Table(
            {"mass": Number(0.0, 1e4, unit="kg"), "net_weight": Number(-1e5, 1e5, unit="N")},
            optional=frozenset({"mass", "net_weight"}),  # 0: no payload
        ),
    },
    optional=frozenset({"payload"}),
    relations=(_bodies,),
    summary="a parameter file",
)
"""Every table and key of a parameter file, with its type, range and relations."""


def check_mass_matrix(M: np.ndarray, name: str = "parameters") -> None:
    """Reject a mass matrix that is not finite, symmetric positive definite and conditioned.

    Parameters
    ----------
    M
        The mass matrix (6+n, 6+n) at the initial state [kg, kg·m, kg·m²].
    name
        The field the error names.
    """
    if not np.isfinite(M).all():
        raise ParameterError(name, "the mass matrix M at the initial state is not finite")
    eig = np.linalg.eigvalsh(0.5 * (M + M.T))
    if eig[0] <= 0.0 or eig[-1] > MAX_CONDITION * eig[0]:
        raise ParameterError(
            name,
            f"the mass matrix M at the initial state must be positive definite with "
            f"λ_max/λ_min <= {MAX_CONDITION:g}, got eigenvalues [{eig[0]:.3g}, {eig[-1]:.3g}]",
        )
