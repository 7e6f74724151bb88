"""The metrics of a recorded run (docs/model.md §12: the paper's Table 6 and Figure 9).

Integrals are trapezoidal over the control-period samples. Tracking uses the
*true* end-effector pose; energy the *delivered* actuator forces.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .result import SimulationResult

__all__ = ["METRIC_UNITS", "metrics"]

METRIC_UNITS = {
    "iae_pos": "m·s",
    "iae_ori": "rad·s",
    "energy": "N²·s",
    "work": "J",
    "max_thrust": "N",
    "max_torque": "N·m",
    "max_thrust_demand": "N",
    "max_torque_demand": "N·m",
    "time_at_bound": "s",
    "max_ee_error_position": "m",
    "final_ee_error_position": "m",
    "compute_us_median": "µs",
    "compute_us_max": "µs",
    "sim_s": "s",
    "wall_s": "s",
}
"""Every metric and its unit."""


def metrics(result: SimulationResult) -> dict[str, Any]:
    """The metrics of ``result`` (docs/model.md §12; JSON-ready, units in :data:`METRIC_UNITS`).

    ``iae_pos = ∫||p_E − p_Ed|| dt``, ``iae_ori = ∫||log(R_Edᵀ R_E)|| dt``,
    ``energy = ∫ F_tdᵀ F_td dt`` (delivered), ``work = ∫ Σ|τ_i ζ_i| dt`` with
    τ the delivered generalized force, maxima of the delivered thrusts and
    torques and of the allocator's demand ``B^+ u_c`` (before saturation),
    the time during which an actuator was commanded at a bound, and the
    compute time per control period.
    """
    t = result.time
    if t.shape[0] == 0:
        raise ValueError("a run needs at least one sample for its metrics")
    # One sample (a run that diverged in its first period): the integrals are 0.
    dt = float(t[1] - t[0]) if t.shape[0] > 1 else 0.0
    f = result.f_delivered
    n_thrusters = f.shape[1] - (result.xi.shape[1] - 6)
    work_rate = np.abs(result.tau_delivered * result.zeta).sum(axis=1)
    comp = result.compute_time * 1e6
    return {
        "iae_pos": float(np.trapezoid(result.ee_error_position, t)),
        "iae_ori": float(np.trapezoid(result.ee_error_orientation, t)),
        "energy": float(np.trapezoid((f**2).sum(axis=1), t)),
        "work": float(np.trapezoid(work_rate, t)),
        "max_thrust": float(np.abs(f[:, :n_thrusters]).max()),
        "max_torque": float(np.abs(f[:, n_thrusters:]).max()),
        "max_thrust_demand": float(np.abs(result.f_demand[:, :n_thrusters]).max()),
        "max_torque_demand": float(np.abs(result.f_demand[:, n_thrusters:]).max()),
        "time_at_bound": float(result.saturated.any(axis=1).sum() * dt),
        "max_ee_error_position": float(result.ee_error_position.max()),
        "final_ee_error_position": float(result.ee_error_position[-1]),
        "compute_us_median": float(np.median(comp)),
        "compute_us_max": float(comp.max()),
        "sim_s": float(t[-1] - t[0]),
        "wall_s": float(result.wall_time),
    }
