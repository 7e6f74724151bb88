"""Typed, validated parameters of a UVMS, loaded from TOML.

The paper's system (Appendix A, Tables 3, 4 and A1, read as in SPEC §2–3) is
shipped as ``uvms_opt/data/paper_uvms.toml`` and loaded by
:func:`load_parameters`. Every value is checked when it is read: a missing
field, a non-finite number, a non-positive mass or a non-positive-definite
inertia raises :class:`~uvms_opt.exceptions.ParameterError` naming the field.

Units are SI; angles are radians in these objects (the TOML file holds
degrees in fields whose name ends in ``_deg``).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ConfigError, ParameterError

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
]


# --------------------------------------------------------------------------- helpers
def _get(d: Mapping[str, Any], key: str, path: str) -> Any:
    if not isinstance(d, Mapping):
        raise ParameterError(path, f"expected a table, got {type(d).__name__}")
    if key not in d:
        raise ParameterError(f"{path}.{key}" if path else key, "missing field")
    return d[key]


def _number(
    value: Any,
    name: str,
    *,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(name, f"expected a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ParameterError(name, f"must be finite, got {x}")
    below = x <= low if low_open else x < low
    if below or x > high:
        lo = "(" if low_open else "["
        raise ParameterError(name, f"must lie in {lo}{low}, {high}], got {x}")
    return x


def _vector(value: Any, name: str, size: int) -> np.ndarray:
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != size:
        raise ParameterError(name, f"expected a list of {size} numbers, got {value!r}")
    out = np.array([_number(v, f"{name}[{i}]") for i, v in enumerate(value)], dtype=float)
    out.setflags(write=False)
    return out


def _coefficients(cls: type, d: Mapping[str, Any], path: str) -> Any:
    kwargs = {f.name: _number(_get(d, f.name, path), f"{path}.{f.name}") for f in fields(cls)}
    return cls(**kwargs)


def _scale_fields(obj: Any, factors: Mapping[str, float]) -> Any:
    return replace(obj, **{k: getattr(obj, k) * v for k, v in factors.items()})


# --------------------------------------------------------------------------- records
@dataclass(frozen=True)
class Environment:
    """Fluid and gravity.

    Attributes
    ----------
    rho
        Water density [kg/m³].
    gravity
        Gravitational acceleration [m/s²].
    """

    rho: float = 1030.0
    gravity: float = 9.81


@dataclass(frozen=True)
class AddedMassCoefficients:
    """Added-mass derivatives of the hull (SNAME notation, Table A1) [kg, kg·m, kg·m²]."""

    X_udot: float
    Y_vdot: float
    Y_rdot: float
    Z_wdot: float
    Z_qdot: float
    K_pdot: float
    M_wdot: float
    M_qdot: float
    N_vdot: float
    N_rdot: float


@dataclass(frozen=True)
class DragCoefficients:
    """Quadratic-drag derivatives of the hull (Table A1, Y_v|v| as read in SPEC §2)."""

    X_uu: float
    Y_vv: float
    Y_rr: float
    Z_ww: float
    Z_qq: float
    K_pp: float
    M_ww: float
    M_qq: float
    N_vv: float
    N_rr: float


@dataclass(frozen=True)
class LiftCoefficients:
    """Lift derivatives of the hull (Table A1); forces scale with the surge speed u_r."""

    Y_uv: float
    Y_ur: float
    Z_uw: float
    Z_uq: float
    M_uw: float
    M_uq: float
    N_uv: float
    N_ur: float


@dataclass(frozen=True)
class VehicleParameters:
    """The torpedo AUV (Table 4, Appendix A).

    Attributes
    ----------
    length, diameter
        Hull size [m].
    mass
        Rigid-body mass [kg].
    weight, buoyancy
        Weight W and buoyancy B [N].
    inertia
        Principal moments (I_xx, I_yy, I_zz) about the CG [kg·m²], shape (3,).
    r_g, r_b
        Centres of gravity and buoyancy in {B} [m], shape (3,).
    added_mass, drag, lift
        Hydrodynamic derivatives of Table A1.
    """

    length: float
    diameter: float
    mass: float
    weight: float
    buoyancy: float
    inertia: np.ndarray
    r_g: np.ndarray
    r_b: np.ndarray
    added_mass: AddedMassCoefficients
    drag: DragCoefficients
    lift: LiftCoefficients


@dataclass(frozen=True)
class ThrusterParameters:
    """Thruster geometry of Figure 5 and the actuator model of SPEC §9.

    Attributes
    ----------
    r
        Lever arms r1..r5 of B_v [m], shape (5,).
    max_thrust
        Bound |T_i| [N].
    time_constant
        First-order lag of the delivered thrust [s].
    efficiency
        Delivered fraction of the commanded thrust, in (0, 1].
    """

    r: np.ndarray
    max_thrust: float
    time_constant: float
    efficiency: float


@dataclass(frozen=True)
class JointParameters:
    """One revolute joint: the modified D-H row (α_{k−1}, a_{k−1}, d_k) and limits.

    Attributes
    ----------
    name
        Joint name.
    alpha
        Link twist α_{k−1} [rad].
    a
        Link length a_{k−1} [m].
    d
        Link offset d_k [m].
    lower, upper
        Joint-position limits [rad].
    """

    name: str
    alpha: float
    a: float
    d: float
    lower: float
    upper: float


@dataclass(frozen=True)
class LinkParameters:
    """One link: a uniform solid cylinder from the origin of its frame along +x (Table 4).

    Attributes
    ----------
    name
        Link name.
    length, diameter
        Cylinder size [m].
    mass
        Rigid mass [kg].
    buoyancy, weight
        [N], acting at the link's middle.
    """

    name: str
    length: float
    diameter: float
    mass: float
    buoyancy: float
    weight: float


@dataclass(frozen=True)
class ManipulatorParameters:
    """The 3-DOF arm (Tables 3 and 4, SPEC §3).

    Attributes
    ----------
    base_position
        p_0^B, origin of frame {0} in {B} [m], shape (3,).
    base_rpy
        Roll, pitch, yaw (ZYX) of {0} in {B} [rad], shape (3,).
    joints
        The n joints, base to tip.
    end_effector
        (α, a, d) of the fixed end-effector frame after the last joint [rad, m, m].
    links
        The n links.
    max_torque
        Bound |τ_m,i| [N·m].
    max_joint_rate
        Bound |q̇_i| [rad/s].
    drag_coefficient
        Cross-flow drag coefficient C_d of the links.
    axial_coefficient
        Axial drag coefficient C_x on the end area.
    strips
        Number of strips per link for the drag integral.
    initial_q
        Default initial joint angles [rad], shape (n,).
    """

    base_position: np.ndarray
    base_rpy: np.ndarray
    joints: tuple[JointParameters, ...]
    end_effector: tuple[float, float, float]
    links: tuple[LinkParameters, ...]
    max_torque: float
    max_joint_rate: float
    drag_coefficient: float
    axial_coefficient: float
    strips: int
    initial_q: np.ndarray

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return len(self.joints)


@dataclass(frozen=True)
class PayloadParameters:
    """A point payload at the end-effector origin (SPEC §5).

    Attributes
    ----------
    mass
        Rigid mass [kg] (0: no payload).
    net_weight
        Net downward force in water [N].
    """

    mass: float = 0.0
    net_weight: float = 0.0


@dataclass(frozen=True)
class UVMSParameters:
    """Every parameter of the vehicle-manipulator system.

    Build one with :func:`load_parameters`; derive variants with
    :meth:`with_payload`, :meth:`perturbed` and :meth:`with_changes`.
    """

    environment: Environment
    vehicle: VehicleParameters
    thrusters: ThrusterParameters
    manipulator: ManipulatorParameters
    payload: PayloadParameters = field(default_factory=PayloadParameters)

    # ------------------------------------------------------------------ variants
    def with_payload(self, mass: float, net_weight: float) -> UVMSParameters:
        """Return a copy with a payload of ``mass`` [kg] and ``net_weight`` [N]."""
        payload = PayloadParameters(
            mass=_number(mass, "payload.mass", low=0.0),
            net_weight=_number(net_weight, "payload.net_weight"),
        )
        return replace(self, payload=payload)

    def with_changes(self, **vehicle_changes: Any) -> UVMSParameters:
        """Return a copy whose vehicle fields are replaced, e.g. ``drag=...``."""
        return replace(self, vehicle=replace(self.vehicle, **vehicle_changes))

    def perturbed(
        self, relative: float = 0.1, rng: np.random.Generator | None = None
    ) -> UVMSParameters:
        """Return the plant's parameters: inertia and hydrodynamics off by ``relative``.

        Every inertia (masses, moments), added-mass, drag and lift parameter is
        multiplied by ``1 + relative`` (``rng`` is None) or by ``1 ± relative``
        with a sign drawn per parameter from ``rng``. Weight, buoyancy and
        geometry are kept (SPEC §9).

        Parameters
        ----------
        relative
            Relative error, in [0, 1).
        rng
            Seeded generator for the random-sign mode, or None for all ``+``.
        """
        relative = _number(relative, "relative", low=0.0, high=0.999)

        def factor() -> float:
            if rng is None:
                return 1.0 + relative
            return 1.0 + relative * (1.0 if rng.random() < 0.5 else -1.0)

        def scaled(obj: Any) -> Any:
            return _scale_fields(obj, {f.name: factor() for f in fields(obj)})

        v = self.vehicle
        inertia = v.inertia * np.array([factor() for _ in range(3)])
        inertia.setflags(write=False)
        vehicle = replace(
            v,
            mass=v.mass * factor(),
            inertia=inertia,
            added_mass=scaled(v.added_mass),
            drag=scaled(v.drag),
            lift=scaled(v.lift),
        )
        m = self.manipulator
        links = tuple(replace(link, mass=link.mass * factor()) for link in m.links)
        manipulator = replace(
            m,
            links=links,
            drag_coefficient=m.drag_coefficient * factor(),
            axial_coefficient=m.axial_coefficient * factor(),
        )
        # The links' added mass scales with rho (SPEC §3); rho also sets nothing else.
        environment = replace(self.environment, rho=self.environment.rho * factor())
        return replace(self, vehicle=vehicle, manipulator=manipulator, environment=environment)

    def without_arm(self) -> UVMSParameters:
        """The vehicle alone: a copy with no joints, links or payload."""
        m = replace(self.manipulator, joints=(), links=(), initial_q=np.zeros(0))
        return replace(self, manipulator=m, payload=PayloadParameters())

    # ------------------------------------------------------------------ summary
    @property
    def total_weight(self) -> float:
        """Weight of vehicle, links and payload [N]."""
        links = sum(link.weight for link in self.manipulator.links)
        return self.vehicle.weight + links + self.payload.net_weight

    @property
    def total_buoyancy(self) -> float:
        """Buoyancy of vehicle and links [N] (the payload's is inside its net weight)."""
        return self.vehicle.buoyancy + sum(link.buoyancy for link in self.manipulator.links)


# --------------------------------------------------------------------------- parsing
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
