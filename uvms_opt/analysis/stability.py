"""Stability of a scenario's gains: (23) along the plan, channel margins, EKF, sampled loop.

:func:`stability_analysis` gathers the typed results of
:mod:`.error_dynamics`, :mod:`.estimator` and :mod:`.loop` for one scenario
(``docs/model.md`` §10); :mod:`.report` turns them into text and figures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..control.tracking import TrackingGains
from ..exceptions import ParameterError
from ..model.uvms import UVMSModel
from ..sim.harness import simulate
from ..sim.scenario import Scenario
from .error_dynamics import ChannelLoop, ErrorDynamicsPath, channel_loops, error_dynamics_along
from .loop import LoopLinearization, SampledLoop, finite_difference_check
from .nominal import check_controller, nominal_model

__all__ = ["StabilityAnalysis", "stability_analysis"]


@dataclass(frozen=True, eq=False)
class StabilityAnalysis:
    """(23), the loops' margins, the EKF and the sampled whole loop of one scenario.

    Attributes
    ----------
    error_path
        (23) at configurations of the plan.
    loops
        Per configuration of ``error_path``, the channel loops (:func:`channel_loops`).
    loop
        The sampled loop linearized along the noise-free run.
    noisy_loop
        The same at the same samples of the harness run (with the noise draws).
    fd_check
        :func:`finite_difference_check` at the worst point for ε = 1e-4, 5e-5.
    model
        The nominal model analysed (its thrusters: the lag and efficiency in
        the loops).
    gains
        The tracking law's gains analysed.
    """

    error_path: ErrorDynamicsPath
    loops: tuple[tuple[ChannelLoop, ...], ...]
    loop: LoopLinearization
    noisy_loop: LoopLinearization
    fd_check: tuple[float, float]
    model: UVMSModel
    gains: TrackingGains

    def worst_margins(self) -> list[ChannelLoop]:
        """Per channel, the loop of least phase margin along the path."""
        out = []
        for j in range(len(self.loops[0])):
            out.append(min((ls[j] for ls in self.loops), key=lambda c: c.phase_margin))
        return out


def stability_analysis(
    scenario: Scenario, controller: str = "proposed", planner: str = "c1", n_points: int = 20
) -> StabilityAnalysis:
    """Stability of ``scenario``'s gains: (23) along the plan, margins, EKF, whole loop."""
    check_controller(controller)
    if n_points < 2:
        raise ParameterError("points", f"must be >= 2, got {n_points}")
    model = nominal_model(scenario)
    gains = scenario.controller.gains
    sloop = SampledLoop(scenario, planner, controller)
    plan = sloop.plan
    idx = np.unique(np.linspace(0, plan.time.shape[0] - 1, max(n_points, 2)).round().astype(int))
    path = error_dynamics_along(model, gains, plan.time[idx], plan.xi[idx])
    loops = tuple(
        tuple(channel_loops(model, gains, x, scenario.controller.T, scenario.dt))
        for x in plan.xi[idx]
    )
    mean_pts = sloop.mean_run(scenario.duration)
    lin = sloop.linearize_along(mean_pts, n_points)
    run = simulate(scenario, planner, controller)
    if not run.completed:
        raise ParameterError("scenario", f"the harness run diverged: {run.message}")
    noisy_pts = sloop.operating_points(run)
    rows = [int(np.searchsorted(noisy_pts.k, p.k)) for p in lin.points]
    rows = [min(r, noisy_pts.k.size - 1) for r in rows]
    noisy = sloop.linearize_along(noisy_pts, rows=rows)
    worst = lin.points[int(np.argmax(lin.spectral_radius))]
    fd = (
        finite_difference_check(sloop, worst, 1e-4),
        finite_difference_check(sloop, worst, 5e-5),
    )
    return StabilityAnalysis(path, loops, lin, noisy, fd, model, gains)
