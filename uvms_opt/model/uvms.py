"""The UVMS model: the public face of kinematics and dynamics.

>>> import uvms_opt
>>> model = uvms_opt.load_model()
>>> xi, zeta = model.initial_state()
>>> model.mass_matrix(xi).shape
(9, 9)
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..exceptions import DimensionError, ParameterError
from . import dynamics, kinematics
from .links import link_added_mass, link_rigid_inertia
from .parameters import UVMSParameters, load_parameters
from .rotations import rzyx
from .spatial import spatial_inertia_at
from .thrusters import ThrusterModel
from .vehicle import added_mass_matrix, lift_matrix, quadratic_drag_matrix, rigid_body_mass_matrix

__all__ = ["ModelOptions", "UVMSModel", "load_model"]


@dataclass(frozen=True)
class ModelOptions:
    """Which physical effects the model includes (all on by default).

    Attributes
    ----------
    added_mass
        Hull and link added mass and the added-mass Coriolis terms.
    damping
        Quadratic drag of the hull and of the links.
    lift
        Hull lift (Table A1).
    restoring
        Weight and buoyancy of every body, and the payload's net weight.
    """

    added_mass: bool = True
    damping: bool = True
    lift: bool = True
    restoring: bool = True


class _Arrays(NamedTuple):
    """Everything the compiled kernels need, built once per model."""

    mount_rotation: np.ndarray  # (3, 3)
    mount_position: np.ndarray  # (3,)
    dh: np.ndarray  # (n + 1, 3)
    I_rb: np.ndarray  # (n + 1, 6, 6)
    I_a: np.ndarray  # (n + 1, 6, 6)
    I_total: np.ndarray  # (n + 1, 6, 6)
    restoring: np.ndarray  # (m, 5)
    D_quadratic: np.ndarray  # (6, 6)
    D_lift: np.ndarray  # (6, 6)
    link_hydro: np.ndarray  # (n, 4)
    rho: float
    strips: int


def _pack(params: UVMSParameters, options: ModelOptions) -> _Arrays:
    v, m, env = params.vehicle, params.manipulator, params.environment
    n = m.n_joints
    dh = np.array([[j.alpha, j.a, j.d] for j in m.joints] + [list(m.end_effector)], dtype=float)
    dh = dh.reshape(n + 1, 3)
    mount_rotation = rzyx(float(m.base_rpy[0]), float(m.base_rpy[1]), float(m.base_rpy[2]))
    mount_position = np.array(m.base_position, dtype=float)
    # Pose of {E} in the last body; constant because {E} has no joint.
    _, rel_p = kinematics.relative_poses(np.zeros(n), mount_rotation, mount_position, dh)
    p_ee = rel_p[n]

    I_rb = np.zeros((n + 1, 6, 6))
    I_a = np.zeros((n + 1, 6, 6))
    I_rb[0] = rigid_body_mass_matrix(v.mass, v.inertia, v.r_g)
    I_a[0] = added_mass_matrix(v.added_mass)
    for k, link in enumerate(m.links, start=1):
        I_rb[k] = link_rigid_inertia(link)
        I_a[k] = link_added_mass(link, env.rho)
    if params.payload.mass > 0.0:
        point = np.zeros((6, 6))
        point[:3, :3] = params.payload.mass * np.eye(3)
        I_rb[n] += spatial_inertia_at(point, p_ee)
    if not options.added_mass:
        I_a[:] = 0.0

    rows: list[list[float]] = []
    if options.restoring:
        rows.append([0.0, v.weight, *v.r_g])
        rows.append([0.0, -v.buoyancy, *v.r_b])
        for k, link in enumerate(m.links, start=1):
            rows.append([float(k), link.weight - link.buoyancy, 0.5 * link.length, 0.0, 0.0])
        if params.payload.net_weight != 0.0:
            rows.append([float(n), params.payload.net_weight, *p_ee])
    restoring = np.array(rows, dtype=float).reshape(-1, 5)

    c_d = m.drag_coefficient if options.damping else 0.0
    c_x = m.axial_coefficient if options.damping else 0.0
    link_hydro = np.array(
        [[link.length, link.diameter, c_d, c_x] for link in m.links], dtype=float
    ).reshape(n, 4)
    D_quadratic = quadratic_drag_matrix(v.drag) if options.damping else np.zeros((6, 6))
    D_lift = lift_matrix(v.lift) if options.lift else np.zeros((6, 6))
    return _Arrays(
        mount_rotation=mount_rotation,
        mount_position=mount_position,
        dh=dh,
        I_rb=I_rb,
        I_a=I_a,
        I_total=I_rb + I_a,
        restoring=restoring,
        D_quadratic=D_quadratic,
        D_lift=D_lift,
        link_hydro=link_hydro,
        rho=float(env.rho),
        strips=int(m.strips),
    )


def _vector(x: object, name: str, size: int) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.shape != (size,):
        raise DimensionError(name, (size,), a.shape)
    return a


_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)


def _current(nu_c: object | None, name: str) -> np.ndarray:
    """The linear part (3,) of a current velocity/acceleration given as (3,) or (6,) in NED."""
    if nu_c is None:
        return _ZERO3
    a = np.asarray(nu_c, dtype=float)
    if a.shape == (3,):
        return a
    if a.shape == (6,):
        if np.any(a[3:] != 0.0):
            raise ParameterError(name, "the current is irrotational: components 3..5 must be 0")
        return a[:3]
    raise DimensionError(name, (6,), a.shape)


class UVMSModel:
    """Kinematics and dynamics of a vehicle-manipulator system (docs/model.md §1–4).

    State ``xi = [η1 (3), η2 (3, ZYX Euler), q (n)]`` and velocity
    ``zeta = [ν1, ν2 (body frame), q̇]``, both of size 6 + n. Currents are
    given as their velocity ``nu_c`` in NED [m/s] (shape (3,) or (6,) with zero
    angular part) and optionally its acceleration ``nu_c_dot`` [m/s²];
    None means still water.

    Parameters
    ----------
    params
        The system; see :func:`uvms_opt.model.parameters.load_parameters`.
    options
        Effects to include (switch damping, lift, restoring forces or added
        mass off for analysis).
    """

    def __init__(self, params: UVMSParameters, options: ModelOptions | None = None) -> None:
        self.params = params
        self.options = options if options is not None else ModelOptions()
        self._a = _pack(params, self.options)
        self.thrusters = ThrusterModel(params)
        self._variants: dict[ModelOptions, UVMSModel] = {self.options: self}

    # ---------------------------------------------------------------- basics
    @property
    def n_joints(self) -> int:
        """Number of manipulator joints n."""
        return self.params.manipulator.n_joints

    @property
    def n_dof(self) -> int:
        """Size 6 + n of ξ and ζ."""
        return 6 + self.n_joints

    def with_options(self, **changes: bool) -> UVMSModel:
        """A model of the same system with some effects switched (see :class:`ModelOptions`)."""
        options = replace(self.options, **changes)
        if options not in self._variants:
            self._variants[options] = UVMSModel(self.params, options)
        return self._variants[options]

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Default initial state: η = 0, q from the parameters, at rest. Shapes (6+n,)."""
        xi = np.zeros(self.n_dof)
        xi[6:] = self.params.manipulator.initial_q
        return xi, np.zeros(self.n_dof)

    # ---------------------------------------------------------------- kinematics
    def _frames(self, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rotations (n + 2, 3, 3) and positions (n + 2, 3) in NED of {B}, links 1..n, {E}."""
        a = self._a
        return kinematics.frame_poses(
            _vector(xi, "xi", self.n_dof), a.mount_rotation, a.mount_position, a.dh
        )

    def frame_poses(self, xi: np.ndarray) -> np.ndarray:
        """Homogeneous poses in NED of {B}, link frames 1..n and {E}, shape (n + 2, 4, 4)."""
        rot, pos = self._frames(xi)
        out = np.zeros((rot.shape[0], 4, 4))
        out[:, :3, :3] = rot
        out[:, :3, 3] = pos
        out[:, 3, 3] = 1.0
        return out

    def end_effector_pose(self, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """End-effector rotation R_E (3, 3) and position p_E (3,) in NED."""
        rot, pos = self._frames(xi)
        return rot[-1], pos[-1]

    def forward_kinematics(self, xi: np.ndarray) -> np.ndarray:
        """End-effector pose in NED as a 4×4 homogeneous matrix."""
        return self.frame_poses(xi)[-1]

    def jacobian(self, xi: np.ndarray) -> np.ndarray:
        """J(R_B^I, q) of (1): ``[ṗ_E; ω_E] (NED) = J ζ``, shape (6, 6 + n)."""
        rot, pos = self._frames(xi)
        return kinematics.end_effector_jacobian(rot, pos)

    def pose_and_jacobian(self, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """End-effector rotation (3, 3), position (3,) in NED and J (6, 6 + n) in one pass."""
        rot, pos = self._frames(xi)
        return rot[-1], pos[-1], kinematics.end_effector_jacobian(rot, pos)

    def state_transform(self, xi: np.ndarray) -> np.ndarray:
        """J_ξ(η2) of (2), ``ζ = J_ξ ξ̇``, shape (6+n, 6+n)."""
        return kinematics.state_transform(_vector(xi, "xi", self.n_dof))

    def xi_dot(self, xi: np.ndarray, zeta: np.ndarray) -> np.ndarray:
        """ξ̇ = J_ξ^{-1} ζ (singular at pitch ±90°), shape (6+n,)."""
        xi = _vector(xi, "xi", self.n_dof)
        return kinematics.state_transform_inverse(xi) @ _vector(zeta, "zeta", self.n_dof)

    def task_jacobian(self, xi: np.ndarray, n_task_joints: int = 2) -> np.ndarray:
        """J_s of (39) for η_s = [φ, θ, ψ, q_1..q_m], shape (3 + m, 6 + n)."""
        if not 0 <= n_task_joints <= self.n_joints:
            raise ParameterError("n_task_joints", f"must lie in [0, {self.n_joints}]")
        return kinematics.task_jacobian(_vector(xi, "xi", self.n_dof), n_task_joints)

    # ---------------------------------------------------------------- dynamics
    def mass_matrix(self, xi: np.ndarray) -> np.ndarray:
        """M(ξ) of (3), rigid and added mass, symmetric positive definite, (6+n, 6+n)."""
        a = self._a
        return dynamics.mass_matrix(
            _vector(xi, "xi", self.n_dof), a.mount_rotation, a.mount_position, a.dh, a.I_total
        )

    def inverse_dynamics(
        self,
        xi: np.ndarray,
        zeta: np.ndarray,
        zeta_dot: np.ndarray,
        nu_c: np.ndarray | None = None,
        nu_c_dot: np.ndarray | None = None,
    ) -> np.ndarray:
        """τ = M ζ̇ + C ζ + D ζ + g, shape (6+n,) [N, N·m]."""
        m = self.n_dof
        a = self._a
        return dynamics.inverse_dynamics(
            _vector(xi, "xi", m), _vector(zeta, "zeta", m), _vector(zeta_dot, "zeta_dot", m),
            _current(nu_c, "nu_c"), _current(nu_c_dot, "nu_c_dot"),
            a.mount_rotation, a.mount_position, a.dh, a.I_rb, a.I_a, a.restoring,
            a.D_quadratic, a.D_lift, a.link_hydro, a.rho, a.strips,
        )  # fmt: skip

    def bias_forces(
        self,
        xi: np.ndarray,
        zeta: np.ndarray,
        nu_c: np.ndarray | None = None,
        nu_c_dot: np.ndarray | None = None,
    ) -> np.ndarray:
        """n(ξ, ζ) = C ζ + D ζ + g (and the current's added-mass inertia), (6+n,)."""
        return self.inverse_dynamics(xi, zeta, np.zeros(self.n_dof), nu_c, nu_c_dot)

    def restoring_forces(self, xi: np.ndarray) -> np.ndarray:
        """g(ξ), weight and buoyancy of every body, (6+n,)."""
        z = np.zeros(self.n_dof)
        return self.with_options(damping=False, lift=False).inverse_dynamics(xi, z, z)

    def coriolis_forces(
        self, xi: np.ndarray, zeta: np.ndarray, nu_c: np.ndarray | None = None
    ) -> np.ndarray:
        """C(ξ, ζ) ζ: rigid-body and added-mass (on the relative velocity) velocity terms."""
        still = self.with_options(damping=False, lift=False, restoring=False)
        return still.bias_forces(xi, zeta, nu_c)

    def damping_forces(
        self, xi: np.ndarray, zeta: np.ndarray, nu_c: np.ndarray | None = None
    ) -> np.ndarray:
        """D(ξ, ζ) ζ: hull drag and lift, link drag, on the velocity relative to the current."""
        no_restoring = self.with_options(restoring=False)
        return no_restoring.bias_forces(xi, zeta, nu_c) - self.coriolis_forces(xi, zeta, nu_c)

    def forward_dynamics(
        self,
        xi: np.ndarray,
        zeta: np.ndarray,
        tau: np.ndarray,
        nu_c: np.ndarray | None = None,
        nu_c_dot: np.ndarray | None = None,
    ) -> np.ndarray:
        """ζ̇ = M^{-1}(τ − n(ξ, ζ)), shape (6+n,) [m/s², rad/s²]."""
        m = self.n_dof
        a = self._a
        return dynamics.forward_dynamics(
            _vector(xi, "xi", m), _vector(zeta, "zeta", m), _vector(tau, "tau", m),
            _current(nu_c, "nu_c"), _current(nu_c_dot, "nu_c_dot"),
            a.mount_rotation, a.mount_position, a.dh, a.I_rb, a.I_a, a.I_total, a.restoring,
            a.D_quadratic, a.D_lift, a.link_hydro, a.rho, a.strips,
        )  # fmt: skip

    def kinetic_energy(self, xi: np.ndarray, zeta: np.ndarray) -> float:
        """½ ζᵀ M(ξ) ζ [J] (added mass included)."""
        zeta = _vector(zeta, "zeta", self.n_dof)
        return 0.5 * float(zeta @ self.mass_matrix(xi) @ zeta)

    def __repr__(self) -> str:
        return f"UVMSModel(n_dof={self.n_dof}, options={self.options})"


def load_model(path: str | Path | None = None, options: ModelOptions | None = None) -> UVMSModel:
    """The paper's UVMS (or the system of a parameter file in the same layout)."""
    return UVMSModel(load_parameters(path), options)
