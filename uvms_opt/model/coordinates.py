"""Names of a UVMS's generalized coordinates, velocities and actuators, for n joints.

Labels of arrays (time-series columns, state names of linearized systems,
scenario fields such as ``estimator.disturbance_channels``) come from here,
sized by the model's joint count (``docs/model.md`` §1 for the conventions).
"""

from __future__ import annotations

from ..exceptions import ParameterError

__all__ = [
    "VEHICLE_COORDINATES",
    "VEHICLE_VELOCITIES",
    "actuator_names",
    "coordinate_names",
    "velocity_names",
]

VEHICLE_COORDINATES: tuple[str, ...] = ("x", "y", "z", "phi", "theta", "psi")
"""η = [η1; η2]: NED position [m] and ZYX Euler angles [rad]."""

VEHICLE_VELOCITIES: tuple[str, ...] = ("u", "v", "w", "p", "q", "r")
"""ν = [ν1; ν2]: body-frame linear [m/s] and angular [rad/s] velocity."""


def _count(value: int, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ParameterError(name, f"expected an integer >= 0, got {value!r}")
    return value


def coordinate_names(n_joints: int) -> tuple[str, ...]:
    """ξ = [η; q]: ``("x", …, "psi", "q1", …, "q<n>")``, 6 + n names."""
    n = _count(n_joints, "n_joints")
    return VEHICLE_COORDINATES + tuple(f"q{k + 1}" for k in range(n))


def velocity_names(n_joints: int) -> tuple[str, ...]:
    """ζ = [ν; q̇]: ``("u", …, "r", "q1_dot", …, "q<n>_dot")``, 6 + n names."""
    n = _count(n_joints, "n_joints")
    return VEHICLE_VELOCITIES + tuple(f"q{k + 1}_dot" for k in range(n))


def actuator_names(n_thrusters: int, n_joints: int) -> tuple[str, ...]:
    """F_td = [T; τ_m]: ``("T1", …, "T<m>", "tau_m1", …, "tau_m<n>")``."""
    m = _count(n_thrusters, "n_thrusters")
    n = _count(n_joints, "n_joints")
    return tuple(f"T{k + 1}" for k in range(m)) + tuple(f"tau_m{k + 1}" for k in range(n))
