"""The typed result of one closed-loop run: labelled arrays, allocated up front."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ..model.coordinates import actuator_names, coordinate_names, velocity_names
from .status import RunHealth

__all__ = ["SimulationResult", "allocate_result"]


@dataclass(eq=False)
class SimulationResult:
    """One run of a method on a scenario, sampled at the control period (N samples).

    Sample k holds the state at t_k and what was computed from it for the
    period [t_k, t_{k+1}]. Forces in N and N·m, angles in rad.

    Attributes
    ----------
    method, scenario
        What ran (``<controller>_<planner>[_<allocator>]``) and where.
    time
        t_k [s] (N,).
    xi, zeta
        True state (N, 6+n).
    xi_hat, zeta_hat
        Estimated state (N, 6+n).
    measurement
        The measurement z_k (N, 6+n), NaN where it was lost (dropout).
    xi_d, zeta_d
        Planned state (N, 6+n).
    ee_error_position, ee_error_orientation
        True end-effector errors ||p_E − p_Ed|| [m] and ||log(R_Edᵀ R_E)|| [rad] (N,).
    ee_position, ee_reference
        True and reference end-effector positions (N, 3) [m].
    e, e_E
        The controller's joint-space (N, 6+n) and end-effector (N, 6) errors (estimated state).
    u, u_c
        Tracking law and compensated command (N, 6+n).
    delta_hat, delta_true
        Lumped-disturbance estimate and the true lumped disturbance
        ``M*ζ̇ + n* − τ_applied`` at the true state (N, 6+n).
    f_command
        Allocated command F_td (N, 5+n), within the bounds.
    f_demand
        What the allocator was asked for, ``B^+ u_c`` before saturation (N, 5+n).
    f_delivered
        Delivered F_td at t_k (N, 5+n) (after lag and efficiency).
    tau_applied
        ``B F_td,cmd`` (N, 6+n), what the controller was told was applied.
    tau_delivered
        ``B F_td,delivered`` (N, 6+n).
    saturated
        Actuators at a bound per sample (N, 5+n) bool.
    allocation_status, planner_status
        Per-sample solver status (N,) str (``"ok"``, ``"saturated"``, or failure).
    compute_time
        Wall time of estimator + planner step + controller + allocator per sample [s] (N,).
    status
        ``"ok"``; ``"degraded"``: the run reached its end, but a planner step
        was relaxed, infeasible or failed, an allocation failed, the
        end-effector error exceeded the scenario's ``ee_error_limit``, or
        more periods were saturated than its ``max_saturated_fraction``
        (:mod:`~.status`); ``"diverged"``: the arrays end where it diverged.
    message
        What degraded the run (with counts) or why it diverged; empty if ``ok``.
    wall_time
        Wall time of the assembly (planning included) and the loop [s], after a
        warm-up of the same parts in the process (:func:`~.method.build_method`):
        the numba kernels' compilation is not in it.
    config
        The resolved scenario table and the method (JSON-ready).
    health
        The counts behind the status (:class:`~.status.RunHealth`); None for
        a result not recorded by the loop.
    """

    method: str
    scenario: str
    time: np.ndarray
    xi: np.ndarray
    zeta: np.ndarray
    xi_hat: np.ndarray
    zeta_hat: np.ndarray
    measurement: np.ndarray
    xi_d: np.ndarray
    zeta_d: np.ndarray
    ee_error_position: np.ndarray
    ee_error_orientation: np.ndarray
    ee_position: np.ndarray
    ee_reference: np.ndarray
    e: np.ndarray
    e_E: np.ndarray
    u: np.ndarray
    u_c: np.ndarray
    delta_hat: np.ndarray
    delta_true: np.ndarray
    f_command: np.ndarray
    f_demand: np.ndarray
    f_delivered: np.ndarray
    tau_applied: np.ndarray
    tau_delivered: np.ndarray
    saturated: np.ndarray
    allocation_status: np.ndarray
    planner_status: np.ndarray
    compute_time: np.ndarray
    status: str = "ok"
    message: str = ""
    wall_time: float = 0.0
    config: dict[str, Any] = field(default_factory=dict)
    health: RunHealth | None = None

    @property
    def ok(self) -> bool:
        """True if the run reached its end and nothing degraded it (``status == "ok"``)."""
        return self.status == "ok"

    @property
    def completed(self) -> bool:
        """True if the run reached its end (``ok`` or ``degraded``): its arrays are whole."""
        return self.status in ("ok", "degraded")

    def truncate(self, n: int) -> None:
        """Keep the first n samples of every array (after a divergence)."""
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):
                setattr(self, f.name, v[:n])

    def columns(self) -> dict[str, np.ndarray]:
        """Every time series as a named 1-D column (``xi.x``, ``f_delivered.T1``, …)."""
        n_dof = self.xi.shape[1]
        n_joints = n_dof - 6
        coords, vels = coordinate_names(n_joints), velocity_names(n_joints)
        actuators = actuator_names(self.f_command.shape[1] - n_joints, n_joints)
        cols: dict[str, np.ndarray] = {"t": self.time}
        groups: list[tuple[str, tuple[str, ...]]] = [
            ("xi", coords), ("zeta", vels), ("xi_hat", coords), ("zeta_hat", vels),
            ("measurement", coords), ("xi_d", coords), ("zeta_d", vels), ("e", coords),
            ("u", coords), ("u_c", coords), ("delta_hat", coords), ("delta_true", coords),
            ("tau_applied", coords), ("tau_delivered", coords), ("f_command", actuators),
            ("f_demand", actuators), ("f_delivered", actuators), ("saturated", actuators),
            ("e_E", ("x", "y", "z", "rx", "ry", "rz")),
            ("ee_position", ("x", "y", "z")), ("ee_reference", ("x", "y", "z")),
        ]  # fmt: skip
        for prefix, labels in groups:
            arr = getattr(self, prefix)
            for i in range(arr.shape[1]):
                label = labels[i] if i < len(labels) else str(i)
                cols[f"{prefix}.{label}"] = arr[:, i]
        cols["ee_error_position"] = self.ee_error_position
        cols["ee_error_orientation"] = self.ee_error_orientation
        cols["allocation_status"] = self.allocation_status
        cols["planner_status"] = self.planner_status
        cols["compute_time"] = self.compute_time
        return cols


def allocate_result(
    method: str, scenario: str, n: int, n_dof: int, n_inputs: int
) -> SimulationResult:
    """A result of N = ``n`` samples with every array allocated (NaN-filled)."""

    def a(*shape: int) -> np.ndarray:
        return np.full((n, *shape), np.nan)

    return SimulationResult(
        method=method, scenario=scenario, time=np.full(n, np.nan),
        xi=a(n_dof), zeta=a(n_dof), xi_hat=a(n_dof), zeta_hat=a(n_dof),
        measurement=a(n_dof), xi_d=a(n_dof), zeta_d=a(n_dof),
        ee_error_position=np.full(n, np.nan), ee_error_orientation=np.full(n, np.nan),
        ee_position=a(3), ee_reference=a(3), e=a(n_dof), e_E=a(6), u=a(n_dof),
        u_c=a(n_dof), delta_hat=a(n_dof), delta_true=a(n_dof), f_command=a(n_inputs),
        f_demand=a(n_inputs), f_delivered=a(n_inputs), tau_applied=a(n_dof), tau_delivered=a(n_dof),
        saturated=np.zeros((n, n_inputs), dtype=bool),
        allocation_status=np.full(n, "", dtype=object), planner_status=np.full(n, "", dtype=object),
        compute_time=np.full(n, np.nan),
    )  # fmt: skip
