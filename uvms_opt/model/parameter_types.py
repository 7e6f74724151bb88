"""The typed records of a UVMS's parameters: environment, vehicle, thrusters, arm, payload.

Frozen dataclasses with SI units (angles in radians), built and checked by
:func:`~uvms_opt.model.parameters.load_parameters` (``docs/model.md`` §2);
:class:`UVMSParameters` derives the variants a run needs (payload, the plant's
uncertainty, the vehicle alone).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from ..exceptions import ParameterError
from .parameter_fields import _number

__all__ = [
    "UNCERTAINTY_GROUPS",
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
]


UNCERTAINTY_GROUPS: tuple[str, ...] = (
    "vehicle_inertia", "added_mass", "drag", "lift", "link_mass", "link_drag", "water_density",
)  # fmt: skip
"""The parameter groups of :meth:`UVMSParameters.perturbed` (docs/model.md §5): the vehicle's
mass and moments of inertia; its added mass; its drag; its lift; the links' masses; the
links' drag coefficients (cross-flow and axial); the water density of the links' added mass."""


def _check_groups(groups: Mapping[str, float] | None) -> dict[str, float] | None:
    """``groups`` checked: known names, each error a finite number in (-1, 1)."""
    if groups is None:
        return None
    out: dict[str, float] = {}
    for name, value in groups.items():
        if name not in UNCERTAINTY_GROUPS:
            raise ParameterError(
                f"groups.{name}", f"unknown group; expected one of {list(UNCERTAINTY_GROUPS)}"
            )
        out[name] = _number(value, f"groups.{name}", low=-0.999, high=0.999)
    return out


def _scale_fields(obj: Any, factors: Mapping[str, float]) -> Any:
    return replace(obj, **{k: getattr(obj, k) * v for k, v in factors.items()})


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
    """Quadratic-drag derivatives of the hull (Table A1, Y_v|v| as read in docs/model.md §2)."""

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
    """Thruster geometry of Figure 5 and the actuator model (docs/model.md §4, §11).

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
    """The arm (Tables 3 and 4, docs/model.md §2): n revolute joints and their links.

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
    """A point payload at the end-effector origin (docs/model.md §4, §11).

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
        self,
        relative: float = 0.1,
        rng: np.random.Generator | None = None,
        groups: Mapping[str, float] | None = None,
    ) -> UVMSParameters:
        """Return the plant's parameters: inertia and hydrodynamics off by ``relative``.

        Every inertia (masses, moments), added-mass, drag and lift parameter is
        multiplied by ``1 + relative`` (``rng`` is None) or by ``1 ± relative``
        with a sign drawn per parameter from ``rng``. Weight, buoyancy and
        geometry are kept (docs/model.md §5).

        Parameters
        ----------
        relative
            Relative error, in [0, 1).
        rng
            Seeded generator for the random-sign mode, or None for all ``+``.
        groups
            Signed relative error per parameter group of
            :data:`UNCERTAINTY_GROUPS`, each in (-1, 1) (a group not named
            takes ``+relative``); ``rng`` is then not used.

        Raises
        ------
        ParameterError
            Field ``groups``: an unknown group or an error outside (-1, 1).
        """
        relative = _number(relative, "relative", low=0.0, high=0.999)
        by_group = _check_groups(groups)

        def factor(group: str) -> float:
            if by_group is not None:
                return 1.0 + by_group.get(group, relative)
            if rng is None:
                return 1.0 + relative
            return 1.0 + relative * (1.0 if rng.random() < 0.5 else -1.0)

        def scaled(obj: Any, group: str) -> Any:
            return _scale_fields(obj, {f.name: factor(group) for f in fields(obj)})

        v = self.vehicle
        # the draws' order (random mode) is the keyword order: inertia, then mass
        inertia = v.inertia * np.array([factor("vehicle_inertia") for _ in range(3)])
        inertia.setflags(write=False)
        vehicle = replace(
            v,
            mass=v.mass * factor("vehicle_inertia"),
            inertia=inertia,
            added_mass=scaled(v.added_mass, "added_mass"),
            drag=scaled(v.drag, "drag"),
            lift=scaled(v.lift, "lift"),
        )
        m = self.manipulator
        links = tuple(replace(link, mass=link.mass * factor("link_mass")) for link in m.links)
        manipulator = replace(
            m,
            links=links,
            drag_coefficient=m.drag_coefficient * factor("link_drag"),
            axial_coefficient=m.axial_coefficient * factor("link_drag"),
        )
        # The links' added mass scales with rho (docs/model.md §4); rho sets nothing else.
        environment = replace(self.environment, rho=self.environment.rho * factor("water_density"))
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
