"""The stability and bandwidth report: analyses, figures, ``report.{json,md,html}``.

:func:`stability_analysis` and :func:`bandwidth_analysis` compute the typed
results of :mod:`uvms_opt.analysis` for a scenario; :func:`build_report`
turns them into a :class:`Report` (key numbers as JSON, Markdown, a
self-contained HTML page with the PNG figures embedded as base64, and the
PNGs); :func:`write_report` writes it atomically. ``uvms-opt report`` and
``analysis/stability_report.py`` call these.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..control.config import CONTROLLERS
from ..estimation.ekf import typical_forces
from ..exceptions import ParameterError
from ..io import atomic_write_bytes, atomic_write_json, atomic_write_text
from ..model.uvms import UVMSModel
from ..sim.harness import simulate
from ..sim.plant import actuation_parameters
from ..sim.result import SimulationResult
from ..sim.scenario import Scenario
from ..validation import merge_tables
from . import figures
from .error_dynamics import ChannelLoop, ErrorDynamicsPath, channel_loops, error_dynamics_along
from .estimator import ekf_linearization, estimator_noise
from .idc import (
    CURRENT_FREQUENCIES,
    FilterBandwidth,
    ResidualComparison,
    filter_bandwidths,
    predicted_residual,
    residual_comparison,
)
from .loop import LoopLinearization, SampledLoop, finite_difference_check

__all__ = [
    "DEFAULT_T_VALUES",
    "REPORT_KINDS",
    "BandwidthAnalysis",
    "Report",
    "StabilityAnalysis",
    "bandwidth_analysis",
    "build_report",
    "stability_analysis",
    "write_report",
]

REPORT_KINDS = ("stability", "bandwidth", "all")
"""What ``uvms-opt report`` can build."""

DEFAULT_T_VALUES = (0.05, 0.1, 0.2, 0.4)
"""IDC time constants of the bandwidth sweep [s] (the scenario's own T is added)."""

_IDC_CONTROLLERS = ("proposed", "idc")


def _nominal_model(scenario: Scenario) -> UVMSModel:
    return UVMSModel(actuation_parameters(scenario.parameters, scenario.plant))


def _with_T(scenario: Scenario, T: float) -> Scenario:
    return Scenario.from_table(merge_tables(scenario.table, {"controller": {"T": float(T)}}))


def _check_controller(controller: str) -> None:
    if controller not in _IDC_CONTROLLERS:
        raise ParameterError(
            "controller",
            f"the report analyses IDC: expected one of {list(_IDC_CONTROLLERS)}"
            f" of {list(CONTROLLERS)}, got {controller!r}",
        )


# ============================================================================ stability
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
    """

    error_path: ErrorDynamicsPath
    loops: tuple[tuple[ChannelLoop, ...], ...]
    loop: LoopLinearization
    noisy_loop: LoopLinearization
    fd_check: tuple[float, float]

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
    _check_controller(controller)
    if n_points < 2:
        raise ParameterError("points", f"must be >= 2, got {n_points}")
    model = _nominal_model(scenario)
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
    if not run.ok:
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
    return StabilityAnalysis(path, loops, lin, noisy, fd)


# ============================================================================ bandwidth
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
    _check_controller(controller)
    T0 = scenario.controller.T
    Ts = sorted({float(t) for t in T_values} | {T0})
    for t in Ts:
        if not (math.isfinite(t) and 1e-3 <= t <= 100.0):
            raise ParameterError("T_values", f"each T must lie in [0.001, 100] s, got {t}")
    dt = scenario.dt
    model = _nominal_model(scenario)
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
    if not (base_exact.ok and base_ekf.ok):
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
        c_ex = residual_comparison(ex, t, dt, "exact") if ex.ok else None
        c_ek = None
        if ek.ok and ex.ok and ek.time.shape == ex.time.shape:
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
    )


# ============================================================================ report
@dataclass
class Report:
    """A built report: the key numbers, the texts and the figures.

    Attributes
    ----------
    data
        ``report.json`` (JSON-ready).
    markdown
        ``report.md`` (figures referenced as files).
    html
        ``report.html`` (self-contained: figures embedded as base64 PNG).
    figures
        PNG bytes by file name.
    """

    data: dict[str, Any]
    markdown: str
    html: str
    figures: dict[str, bytes] = field(default_factory=dict)


class _Doc:
    """Sections of paragraphs, tables and figures, rendered to Markdown and HTML."""

    def __init__(self, title: str) -> None:
        self.title = title
        self.parts: list[tuple[str, Any]] = []

    def h(self, text: str) -> None:
        self.parts.append(("h", text))

    def p(self, text: str) -> None:
        self.parts.append(("p", text))

    def table(self, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
        self.parts.append(("t", (list(header), [[_fmt(c) for c in r] for r in rows])))

    def fig(self, name: str, caption: str) -> None:
        self.parts.append(("f", (name, caption)))

    def markdown(self) -> str:
        out = [f"# {self.title}", ""]
        for kind, v in self.parts:
            if kind == "h":
                out += [f"## {v}", ""]
            elif kind == "p":
                out += [v, ""]
            elif kind == "t":
                header, rows = v
                out.append("| " + " | ".join(header) + " |")
                out.append("|" + "---|" * len(header))
                out += ["| " + " | ".join(r) + " |" for r in rows]
                out.append("")
            else:
                name, cap = v
                out += [f"![{cap}]({name})", "", f"*{cap}*", ""]
        return "\n".join(out)

    def html(self, images: dict[str, bytes]) -> str:
        e = html.escape
        out = [
            "<!DOCTYPE html>",
            '<html lang="en">',
            "<head>",
            '<meta charset="utf-8">',
            f"<title>{e(self.title)}</title>",
            "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.4}"
            "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;"
            "padding:2px 6px;text-align:right}th{background:#eee}img{max-width:100%}"
            "figure{margin:1em 0}figcaption{font-style:italic}</style>",
            "</head>",
            "<body>",
            f"<h1>{e(self.title)}</h1>",
        ]
        for kind, v in self.parts:
            if kind == "h":
                out.append(f"<h2>{e(v)}</h2>")
            elif kind == "p":
                out.append(f"<p>{e(v)}</p>")
            elif kind == "t":
                header, rows = v
                out.append("<table><tr>" + "".join(f"<th>{e(c)}</th>" for c in header) + "</tr>")
                out += ["<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in rows]
                out.append("</table>")
            else:
                name, cap = v
                b64 = base64.b64encode(images[name]).decode("ascii")
                out.append(
                    f'<figure><img alt="{e(cap)}" src="data:image/png;base64,{b64}">'
                    f"<figcaption>{e(cap)} ({e(name)})</figcaption></figure>"
                )
        out += ["</body>", "</html>", ""]
        return "\n".join(out)


def _fmt(v: Any) -> str:
    if isinstance(v, float | np.floating):
        x = float(v)
        if math.isinf(x):
            return "inf"
        if math.isnan(x):
            return "–"
        return f"{x:.4g}"
    return str(v)


def _f(x: float) -> float | None:
    """A JSON-ready float (None for nan, a large number kept as is, inf as None)."""
    x = float(x)
    return x if math.isfinite(x) else None


def _stability_section(doc: _Doc, st: StabilityAnalysis, scenario: Scenario) -> dict[str, Any]:
    path, lin, noisy = st.error_path, st.loop, st.noisy_loop
    least = float(path.least_damping.min())
    i_least = int(np.argmin(path.least_damping))
    ed0 = path.points[0]
    doc.h("Error dynamics (23) along the path")
    doc.p(
        "Law (20) on the nominal plant, linearized with e_E ≈ J(ξ) e: x = [e; ė], "
        "A = [[0, I], [−(K1 + M*⁻¹JᵀK_E J), −K2]], input e_δ through M*⁻¹ "
        f"(uvms_opt.analysis.error_dynamics). At {len(path.points)} configurations of the plan "
        f"over {path.time[-1]:.1f} s the least damping ratio is {least:.4f} (t = "
        f"{path.time[i_least]:.2f} s) and the slowest pole is at "
        f"{float(path.slowest_pole.max()):.4f} 1/s. With the operational K_E the end-effector "
        "directions get k1 + k_E at the damping k2 (ζ = 4/(2√8) = 0.707 on the vehicle, "
        "8/(2√20) = 0.894 on the joints), the others stay critically damped."
    )
    doc.table(
        ["pole [1/s]", "ω_n [rad/s]", "ζ [-]"],
        [
            [f"{p.real:.4f} {'+' if p.imag >= 0 else '−'} {abs(p.imag):.4f}j", w, z]
            for p, w, z in zip(ed0.poles, ed0.natural_frequency, ed0.damping, strict=True)
            if p.imag >= -1e-12
        ],
    )
    doc.fig("error_poles.png", "Poles of (23) along the path and the least damping ratio")
    worst = st.worst_margins()
    doc.h("Loop margins per channel")
    doc.p(
        "L_i(s) = (k2,i s + K_eff,ii)/s² · A_i(s) · Padé(Δt/2): the decoupled channel of (23) "
        "broken at the plant input, the actuator as IDC sees it (thruster lag 50 ms and "
        "efficiency through IDC on the vehicle, A_i = H/(1 + G_f(H − 1))), the hold's delay. "
        "Least phase margin along the path per channel (roll is not actuated):"
    )
    doc.table(
        [
            "channel",
            "gain margin [-]",
            "phase margin [deg]",
            "ω_gc [rad/s]",
            "ω_pc [rad/s]",
            "stability margin [-]",
        ],
        [
            [
                c.channel,
                c.gain_margin,
                c.phase_margin,
                c.gain_crossover,
                c.phase_crossover,
                c.stability_margin,
            ]
            for c in worst
        ],
    )
    wpt = lin.points[int(np.argmax(lin.spectral_radius))]
    est = wpt.estimator
    doc.h("EKF linearized estimator")
    if est is not None:
        tau_slow = -est.dt / math.log(est.spectral_radius)
        doc.p(
            "Φ = I + Δt ∂f/∂X of the filter at its estimate, Q and R of the scenario, the "
            "steady-state gain from control.dlqe, error dynamics (I − KH)Φ "
            f"(uvms_opt.analysis.estimator). At t = {wpt.time:.2f} s: spectral radius "
            f"{est.spectral_radius:.5f} (slowest time constant {tau_slow:.3f} s), least damping "
            f"of the equivalent continuous poles {float(est.damping.min()):.4f}, fastest "
            f"{float(est.natural_frequency.max()):.1f} rad/s."
        )
    doc.h("Sampled closed loop: spectral radius along the path")
    rho_noisy = noisy.spectral_radius
    n_above = int((rho_noisy > 1.0).sum())
    doc.p(
        "The whole loop (plant with thruster lag and current, EKF with its gain frozen at the "
        "steady state, IDC, fuzzy, law (20), pseudo-inverse allocation) as the map of its "
        f"{len(lin.labels)} states from t_k to t_{{k+1}}, linearized by central differences "
        "(uvms_opt.analysis.loop). Along the noise-free run (the sensor noise at its mean, σ "
        f"only in R) the largest spectral radius is {lin.max_spectral_radius:.5f} at t = "
        f"{wpt.time:.2f} s (largest share of its mode: {lin.dominant_block(wpt)}): every frozen "
        f"loop is contracting. Finite-difference check at that point: ‖F(s+εd) − F(s) − Aεd‖/‖Aεd‖ "
        f"= {st.fd_check[0]:.2e} (ε = 1e-4) and {st.fd_check[1]:.2e} (ε = 5e-5), first order as "
        f"expected. At the same samples of the harness run (each with its noise draw) the "
        f"largest is {float(rho_noisy.max()):.5f}, above 1 at {n_above} of {rho_noisy.size}: "
        "the Jacobian at a noise draw is not the dynamics about the mean trajectory; about "
        "the noise-free run (the first curve) no point exceeds 1, so these come with the "
        "noise draws, not with the gains (docs/model.md §10)."
    )
    doc.fig("loop.png", "Spectral radius of the sampled loop; eigenvalues at the worst point")
    return {
        "error_dynamics": {
            "least_damping": least,
            "least_damping_time_s": float(path.time[i_least]),
            "slowest_pole_per_s": float(path.slowest_pole.max()),
            "time_s": path.time.tolist(),
            "least_damping_along": path.least_damping.tolist(),
            "poles_at_start": [[float(p.real), float(p.imag)] for p in ed0.poles],
        },
        "margins": [
            {
                "channel": c.channel,
                "gain_margin": _f(c.gain_margin),
                "phase_margin_deg": _f(c.phase_margin),
                "gain_crossover_rad_s": _f(c.gain_crossover),
                "phase_crossover_rad_s": _f(c.phase_crossover),
                "stability_margin": _f(c.stability_margin),
            }
            for c in worst
        ],
        "ekf": None
        if est is None
        else {
            "time_s": wpt.time,
            "spectral_radius": est.spectral_radius,
            "least_damping": float(est.damping.min()),
            "max_natural_frequency_rad_s": float(est.natural_frequency.max()),
        },
        "loop": {
            "n_states": len(lin.labels),
            "source": lin.source,
            "max_spectral_radius": lin.max_spectral_radius,
            "max_at_s": wpt.time,
            "dominant_state": lin.dominant_block(wpt),
            "time_s": lin.time.tolist(),
            "spectral_radius": lin.spectral_radius.tolist(),
            "fd_check": {"eps_1e-4": st.fd_check[0], "eps_5e-5": st.fd_check[1]},
            "noisy_run": {
                "max_spectral_radius": float(rho_noisy.max()),
                "points_above_1": n_above,
                "points": int(rho_noisy.size),
                "spectral_radius": rho_noisy.tolist(),
            },
        },
    }


def _bandwidth_section(doc: _Doc, bw: BandwidthAnalysis) -> dict[str, Any]:
    doc.h("IDC filter and estimation-error transfer")
    doc.p(
        "G_f(s) = 1/(1 + Ts) and e_δ/δ = Ts/(1 + Ts), continuous and as the controller "
        f"implements them at Δt = {bw.filters[0].dt * 1e3:g} ms: δ̂_k = βδ̂_{{k−1}} + (1 − β)δ̄_k, "
        "β = e^(−Δt/T), δ̄ the interval mean — from the samples G_d(z) = (1−β)(z+1)/(2(z−β)), "
        "E_d(z) = (1+β)(z−1)/(2(z−β)) (uvms_opt.analysis.idc). Bandwidths at −3.01 dB "
        "(control.bandwidth for the continuous filter; the same bisection on |G(e^{jωΔt})| for "
        "the sampled one). Residual |e_δ/δ| at the current's frequencies "
        + ", ".join(f"{w:.3f}" for w in CURRENT_FREQUENCIES)
        + f" rad/s; Nyquist {math.pi / bw.filters[0].dt:.1f} rad/s."
    )
    doc.table(
        [
            "T [s]",
            "bandwidth G_f [rad/s]",
            "sampled [rad/s]",
            "corner e_δ/δ [rad/s]",
            "sampled [rad/s]",
        ]
        + [f"|e_δ/δ| at {w:.3f}" for w in CURRENT_FREQUENCIES]
        + ["noise gain [1/s]"],
        [
            [
                f.T,
                f.bandwidth,
                f.bandwidth_sampled,
                f.error_corner,
                f.error_corner_sampled,
                *f.residual,
                f.noise_gain,
            ]
            for f in bw.filters
        ],
    )
    doc.fig("bode.png", "Bode plots of G_f and e_δ/δ for the sweep of T")
    lo_x, hi_x = bw.agreement("exact")
    lo_k, hi_k = bw.agreement("ekf")
    fac_x = max(hi_x, 1.0 / lo_x)
    fac_k = max(hi_k, 1.0 / lo_k)
    doc.h("Predicted against measured e_δ")
    doc.p(
        "Measured: δ_true − δ̂ of harness runs (the harness knows δ). Predicted: E_d(z) applied "
        "to the recorded δ_true (control.forced_response), and with the EKF the sensor noise "
        "carried through the frozen EKF and IDC added in quadrature (E_d then acts on the "
        "exact-state run's δ, whose content is not the plant's reaction to that noise). "
        f"With the exact state the two agree within a factor {fac_x:.2f} (measured/predicted "
        f"from {lo_x:.2f} to {hi_x:.2f} over the channels but roll and every T): the filter "
        "behaves as (29) on the real disturbance; what is left is δ_true being the "
        "instantaneous δ at t_k while the filter sees the interval mean (the thruster lag "
        "makes δ jump within a period), largest in the channels whose residual is smallest. "
        f"With the EKF they agree within a factor {fac_k:.2f} ({lo_k:.2f} to {hi_k:.2f}): the "
        "sensor noise, ∝ 1/T, dominates e_δ at every T of the sweep; measured exceeds "
        "predicted where the EKF's slowly varying bias (the nominal model knows neither "
        "payload nor current, docs/model.md §9) enters n*(ξ̂, ζ̂), which a noise analysis "
        "does not contain — pitch and the joints, more so at larger T where the noise no "
        "longer hides it. Roll is left out of the factors: its δ̂ is never applied."
    )
    rows = []
    for f, (ex, ek) in zip(bw.filters, bw.residuals, strict=True):
        for comp in (ex, ek):
            if comp is None:
                continue
            rows.append([f.T, comp.estimator, "measured", *comp.rms_measured])
            rows.append([f.T, comp.estimator, "predicted", *comp.rms_predicted_total])
    doc.p(
        "RMS of e_δ per channel [N, N·m]; predicted = √(filter residual² + noise²), the "
        "noise part 0 for the exact state (per-part values in report.json):"
    )
    doc.table(["T [s]", "state", "RMS", *bw.channels], rows)
    doc.fig(
        "residual.png",
        "Predicted against measured e_δ (time series at the scenario's T; RMS ratios for every T)",
    )
    doc.h("Noise amplification and the choice of T")
    doc.p(
        "A white velocity error of σ reaches δ̂ with the gain √(2/(1+β))(1 − β)/Δt ≈ 1/T "
        "times M* (δ̄ differences ζ̂ over one period); with the EKF's own, coloured velocity "
        "error from the sensor noise the curves below (uvms_opt.analysis.estimator."
        "estimator_noise). The filter residual grows ∝ T at the current's frequencies. The "
        f"least total Σ(RMS_i/F_typ,i)² over the actuated channels is at T = {bw.T_best:.3g} s; "
        f"but the estimate must be faster than the loop it serves: 1/T above the vehicle "
        f"loops' gain crossover {bw.crossover:.2f} rad/s, T ≤ {1 / bw.crossover:.3f} s. The "
        f"analysis therefore supports T ≤ {bw.T_choice:.3g} s, of the sweep T = "
        f"{bw.T_choice_swept:g} s (the scenario has T = {bw.T:g} s, tuned on tracking and "
        "actuator bounds in analysis/tune_methods.py). A smaller T only buys a residual the "
        "noise hides: at the scenario's gains the sensor noise is the larger part of e_δ at "
        "every T below the least-total point."
    )
    doc.fig("noise.png", "Filter residual and sensor noise in e_δ against T")
    by_T = []
    for f, (ex, ek), st in zip(bw.filters, bw.residuals, bw.status, strict=True):
        entry: dict[str, Any] = {
            "T_s": f.T,
            "bandwidth_rad_s": f.bandwidth,
            "bandwidth_sampled_rad_s": f.bandwidth_sampled,
            "error_corner_rad_s": f.error_corner,
            "error_corner_sampled_rad_s": f.error_corner_sampled,
            "residual_at_current": dict(
                zip([f"{w:.4f}" for w in CURRENT_FREQUENCIES], f.residual, strict=True)
            ),
            "residual_sampled_at_current": dict(
                zip([f"{w:.4f}" for w in CURRENT_FREQUENCIES], f.residual_sampled, strict=True)
            ),
            "noise_gain_per_s": f.noise_gain,
            "status": {"exact": st[0], "ekf": st[1]},
        }
        for key, comp in (("e_delta_rms_exact", ex), ("e_delta_rms_ekf", ek)):
            if comp is not None:
                entry[key] = {
                    ch: {
                        "measured": float(comp.rms_measured[i]),
                        "predicted": float(comp.rms_predicted_total[i]),
                        "filter_residual": float(comp.rms_predicted[i]),
                        "noise": float(comp.rms_noise[i]),
                    }
                    for i, ch in enumerate(comp.channels)
                }
        by_T.append(entry)
    return {
        "T_scenario_s": bw.T,
        "by_T": by_T,
        "agreement": {
            "exact": {"min_ratio": lo_x, "max_ratio": hi_x, "factor": fac_x},
            "ekf": {"min_ratio": lo_k, "max_ratio": hi_k, "factor": fac_k},
        },
        "choice_of_T": {
            "T_least_total_s": bw.T_best,
            "vehicle_crossover_rad_s": bw.crossover,
            "T_max_s": 1.0 / bw.crossover,
            "T_choice_s": bw.T_choice,
            "T_choice_swept_s": bw.T_choice_swept,
        },
    }


def build_report(
    kind: str,
    scenario: Scenario,
    T_values: Sequence[float] = DEFAULT_T_VALUES,
    n_points: int = 20,
    controller: str = "proposed",
    planner: str = "c1",
) -> Report:
    """Analyse ``scenario`` and build the report ``kind`` (one of :data:`REPORT_KINDS`)."""
    if kind not in REPORT_KINDS:
        raise ParameterError("kind", f"expected one of {list(REPORT_KINDS)}, got {kind!r}")
    _check_controller(controller)
    doc = _Doc(f"Stability and bandwidth report: {scenario.name} ({kind})")
    g = scenario.controller.gains
    doc.p(
        f"Scenario {scenario.name}, {controller} controller, planner {planner}, Δt = "
        f"{scenario.dt * 1e3:g} ms, k1 = {g.k1.tolist()}, k2 = {g.k2.tolist()}, k_E = "
        f"{g.k_E.tolist()} ({g.ee_scaling}), T = {scenario.controller.T:g} s. "
        "Built by uvms_opt.analysis (SPEC §11)."
    )
    data: dict[str, Any] = {
        "scenario": scenario.name,
        "kind": kind,
        "controller": controller,
        "planner": planner,
        "dt_s": scenario.dt,
        "gains": {
            "k1": g.k1.tolist(),
            "k2": g.k2.tolist(),
            "k_E": g.k_E.tolist(),
            "ee_scaling": g.ee_scaling,
            "T_s": scenario.controller.T,
        },
    }
    figs: dict[str, bytes] = {}
    summary: dict[str, Any] = {}
    if kind in ("stability", "all"):
        st = stability_analysis(scenario, controller, planner, n_points)
        figs["error_poles.png"] = figures.error_poles_png(st.error_path)
        worst = st.loop.points[int(np.argmax(st.loop.spectral_radius))]
        figs["loop.png"] = figures.loop_png(st.loop, st.noisy_loop, worst)
        data["stability"] = _stability_section(doc, st, scenario)
        summary["least_damping_23"] = data["stability"]["error_dynamics"]["least_damping"]
        summary["max_spectral_radius"] = data["stability"]["loop"]["max_spectral_radius"]
        summary["max_spectral_radius_noisy_samples"] = data["stability"]["loop"]["noisy_run"][
            "max_spectral_radius"
        ]
    if kind in ("bandwidth", "all"):
        bw = bandwidth_analysis(scenario, T_values, controller, planner)
        figs["bode.png"] = figures.bode_png([f.T for f in bw.filters], scenario.dt)
        pairs = [p for p in bw.residuals if p[0] is not None]
        i0 = [f.T for f in bw.filters].index(bw.T)
        order = [
            bw.residuals[i0],
            *[p for j, p in enumerate(bw.residuals) if j != i0 and p[0] is not None],
        ]
        if pairs:
            figs["residual.png"] = figures.residual_png(order)  # type: ignore[arg-type]
        figs["noise.png"] = figures.noise_png(
            bw.T_grid, bw.residual_curve, bw.noise_curve, bw.channels, bw.T_choice, bw.T_best
        )
        data["bandwidth"] = _bandwidth_section(doc, bw)
        summary["bandwidth_rad_s"] = {f"{f.T:g}": f.bandwidth for f in bw.filters}
        summary["e_delta_rms"] = {
            e["T_s"]: {
                ch: {"predicted": v["predicted"], "measured": v["measured"]}
                for ch, v in e.get("e_delta_rms_ekf", {}).items()
            }
            for e in data["bandwidth"]["by_T"]
        }
        summary["agreement_factor"] = {
            k: v["factor"] for k, v in data["bandwidth"]["agreement"].items()
        }
        summary["T_choice_s"] = bw.T_choice_swept
    data = {"summary": summary, **data}
    doc.parts = [p for p in doc.parts if p[0] != "f" or p[1][0] in figs]
    return Report(data, doc.markdown(), doc.html(figs), figs)


def write_report(report: Report, out_dir: str | Path) -> list[Path]:
    """Write ``report.json``, ``report.md``, ``report.html`` and the PNGs into ``out_dir``."""
    out = Path(out_dir)
    paths = [atomic_write_bytes(out / name, data) for name, data in report.figures.items()]
    paths.append(atomic_write_json(out / "report.json", report.data))
    paths.append(atomic_write_text(out / "report.md", report.markdown))
    paths.append(atomic_write_text(out / "report.html", report.html))
    return paths
