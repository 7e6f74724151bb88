"""The IDC filter of a scenario: bandwidths, predicted against measured e_δ, noise against T.

:func:`bandwidth_analysis` sweeps the IDC time constant T around the
scenario's, runs the harness with the exact state and with the EKF at each T,
and weighs the filter residual against the sensor noise it passes
(``docs/model.md`` §10); :mod:`.report` turns the result into text and figures.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..estimation.ekf import typical_forces
from ..exceptions import ParameterError
from ..sim.harness import simulate
from ..sim.result import SimulationResult
from ..sim.scenario import Scenario
from ..validation import merge_tables
from .error_dynamics import channel_loops
from .estimator import ekf_linearization, estimator_noise
from .idc import (
    FilterBandwidth,
    ResidualComparison,
    filter_bandwidths,
    predicted_residual,
    residual_comparison,
)
from .nominal import check_controller, nominal_model

__all__ = ["DEFAULT_T_VALUES", "BandwidthAnalysis", "bandwidth_analysis"]

DEFAULT_T_VALUES = (0.05, 0.1, 0.2, 0.4)
"""IDC time constants of the bandwidth sweep [s] (the scenario's own T is added)."""


def _with_T(scenario: Scenario, T: float) -> Scenario:
    table = merge_tables(scenario.table, {"controller": {"T": float(T)}})
    return Scenario.from_table(table, parameters=scenario.parameters)  # a given model too


@dataclass(frozen=True, eq=False)
class BandwidthAnalysis:
    """The IDC filter, its residual and its noise for a sweep of T.

    Attributes
    ----------
    T
        The scenario's T [s].
    filters
        :class:`FilterBandwidth` per swept T.
    residuals
        Per swept T: (exact-state comparison, EKF comparison); None where the
        run diverged.
    status
        Per swept T: the harness status of the (exact, EKF) runs.
    T_grid
        T values of the noise curves (g,) [s].
    residual_curve
        Predicted RMS filter residual per T of the grid and channel (g, 6+n).
    noise_curve
        Predicted RMS of the sensor noise in δ̂ (g, 6+n).
    T_best
        The grid's T of least Σ_i (total_i / F_typ,i)² over the actuated channels [s].
    crossover
        Largest gain crossover of the vehicle's channel loops [rad/s] (1/T must exceed it).
    T_choice
        min(T_best, 1/crossover) [s]: the largest T the analysis supports.
    T_choice_swept
        The largest swept T not above ``T_choice`` [s].
    channels
        Coordinate names.
    residual_cost, noise_cost
        Σ_i (residual_i / F_typ,i)² and Σ_i (noise_i / F_typ,i)² over the
        actuated channels, per T of the grid (g,) [-]: which part of e_δ is
        the larger at each T.
    """

    T: float
    filters: tuple[FilterBandwidth, ...]
    residuals: tuple[tuple[ResidualComparison | None, ResidualComparison | None], ...]
    status: tuple[tuple[str, str], ...]
    T_grid: np.ndarray
    residual_curve: np.ndarray
    noise_curve: np.ndarray
    T_best: float
    crossover: float
    T_choice: float
    T_choice_swept: float
    channels: tuple[str, ...]
    residual_cost: np.ndarray
    noise_cost: np.ndarray

    def agreement(self, estimator: str) -> tuple[float, float]:
        """(min, max) of measured/predicted RMS over channels (roll excluded) and T."""
        j = 0 if estimator == "exact" else 1
        ratios = [
            pair[j].ratio[i]  # type: ignore[union-attr]
            for pair in self.residuals
            if pair[j] is not None
            for i in range(len(self.channels))
            if self.channels[i] != "phi"
        ]
        return (float(min(ratios)), float(max(ratios))) if ratios else (math.nan, math.nan)


def _noise_points(run: SimulationResult, n: int = 8) -> list[int]:
    return np.unique(
        np.linspace(run.time.shape[0] // 5, run.time.shape[0] - 1, n).astype(int)
    ).tolist()


def bandwidth_analysis(
    scenario: Scenario,
    T_values: Sequence[float] = DEFAULT_T_VALUES,
    controller: str = "proposed",
    planner: str = "c1",
) -> BandwidthAnalysis:
    """Bandwidths, predicted against measured e_δ, noise against T for ``scenario``."""
    check_controller(controller)
    T0 = scenario.controller.T
    Ts = sorted({float(t) for t in T_values} | {T0})
    for t in Ts:
        if not (math.isfinite(t) and 1e-3 <= t <= 100.0):
            raise ParameterError("T_values", f"each T must lie in [0.001, 100] s, got {t}")
    dt = scenario.dt
    model = nominal_model(scenario)
    m = model.n_dof
    filters = tuple(filter_bandwidths(Ts, dt))
    # the EKF, linearized at points of the run at the scenario's T (it does not depend on T)
    cfg = scenario.estimator_for(controller)
    r = np.maximum(scenario.sensors.noise.sigma, cfg.sigma_floor) ** 2
    ekf = cfg.build(model, dt, r, cfg.augment, model.initial_state()[0])
    runs: dict[float, tuple[SimulationResult, SimulationResult]] = {}
    for t in Ts:
        sc = _with_T(scenario, t)
        runs[t] = (
            simulate(sc, planner, controller, estimator="exact"),
            simulate(sc, planner, controller),
        )
    base_exact, base_ekf = runs[T0]
    if not (base_exact.completed and base_ekf.completed):
        raise ParameterError("scenario", "the runs at the scenario's T diverged")
    lins = []
    for k in _noise_points(base_ekf):
        x = np.concatenate([base_ekf.xi_hat[k], base_ekf.zeta_hat[k]])
        if ekf.n_states > x.shape[0]:
            x = np.concatenate([x, base_ekf.delta_hat[k][ekf.disturbance_channels]])
        lins.append(
            (
                ekf_linearization(ekf, x, base_ekf.tau_applied[k]),
                model.mass_matrix(base_ekf.xi_hat[k]),
            )
        )

    def noise(T: float) -> np.ndarray:
        sig2 = np.mean([estimator_noise(lin, T, M) ** 2 for lin, M in lins], axis=0)
        return np.asarray(np.sqrt(sig2))

    residuals = []
    status = []
    for t in Ts:
        ex, ek = runs[t]
        status.append((ex.status, ek.status))
        c_ex = residual_comparison(ex, t, dt, "exact") if ex.completed else None
        c_ek = None
        if ek.completed and ex.completed and ek.time.shape == ex.time.shape:
            c_ek = residual_comparison(ek, t, dt, "ekf", noise(t), delta_signal=ex.delta_true)
        residuals.append((c_ex, c_ek))
    grid = np.unique(np.concatenate([np.geomspace(0.02, 2.0, 31), Ts]))
    res_curve = np.array(
        [
            np.sqrt(
                np.mean(
                    predicted_residual(t, dt, base_exact.time, base_exact.delta_true) ** 2, axis=0
                )
            )
            for t in grid
        ]
    )
    noise_curve = np.array([noise(t) for t in grid])
    actuated = model.thrusters.actuated
    f_typ = typical_forces(model.n_joints)
    cost = (((res_curve**2 + noise_curve**2) / f_typ**2)[:, actuated]).sum(axis=1)
    residual_cost = ((res_curve**2 / f_typ**2)[:, actuated]).sum(axis=1)
    noise_cost = ((noise_curve**2 / f_typ**2)[:, actuated]).sum(axis=1)
    T_best = float(grid[int(np.argmin(cost))])
    xi0 = model.initial_state()[0]
    loops = channel_loops(model, scenario.controller.gains, xi0, T0, dt)
    crossover = max(c.gain_crossover for c in loops if c.channel in ("x", "y", "z", "theta", "psi"))
    T_choice = min(T_best, 1.0 / crossover)
    within = [t for t in Ts if t <= T_choice * (1 + 1e-9)]
    T_swept = max(within) if within else min(Ts)
    names = (
        tuple(residuals[0][0].channels)
        if residuals[0][0] is not None
        else tuple(str(i) for i in range(m))
    )
    return BandwidthAnalysis(
        T=T0,
        filters=filters,
        residuals=tuple(residuals),
        status=tuple(status),
        T_grid=grid,
        residual_curve=res_curve,
        noise_curve=noise_curve,
        T_best=T_best,
        crossover=crossover,
        T_choice=T_choice,
        T_choice_swept=T_swept,
        channels=names,
        residual_cost=residual_cost,
        noise_cost=noise_cost,
    )
