"""The report's sections: the text, tables and JSON of a stability and a bandwidth analysis.

Every number a sentence states comes from the analysis at hand (the
scenario's gains, thrusters, period and results), and every claim that
depends on the results is chosen by them; :mod:`.report` assembles the
sections into a :class:`~.document.Document`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..control.tracking import TrackingGains
from ..sim.scenario import Scenario
from .document import Document, json_float
from .idc import CURRENT_FREQUENCIES, HALF_POWER_DB
from .idc_sweep import BandwidthAnalysis
from .stability import StabilityAnalysis

__all__ = ["bandwidth_section", "damping_ratios", "stability_section"]

_N_VEHICLE = 6
_FIRST_ORDER = (0.35, 0.65)  # the fd check's ratio for half the step, first order: 1/2
_AGREES = 1.5  # a factor within which predicted and measured e_δ are said to agree
_EXCEEDS = 1.25  # measured/predicted above which a channel is named


def _ratio_text(k2: np.ndarray, stiffness: np.ndarray) -> str:
    """``k2/(2√K) = ζ`` if one value, else the range of ζ = k2/(2√K) over the entries."""
    zeta = k2 / (2.0 * np.sqrt(stiffness))
    if np.ptp(k2) == 0.0 and np.ptp(stiffness) == 0.0:
        return f"{k2.flat[0]:g}/(2√{stiffness.flat[0]:g}) = {zeta.flat[0]:.3f}"
    return _span(zeta)


def _span(values: np.ndarray) -> str:
    """``"a–b"`` of the least and largest value (3 decimals), one value if they print alike."""
    low, high = f"{values.min():.3f}", f"{values.max():.3f}"
    return low if low == high else f"{low}–{high}"


def damping_ratios(gains: TrackingGains) -> dict[str, Any]:
    """The damping ratios the gains give the channels of (23), and the sentence stating them.

    With the operational K_E the end-effector directions get the stiffness
    k1 + k_E at the damping k2, the other directions k1 at k2 (module
    docstring of :mod:`.error_dynamics`); evaluated per group of channels
    (vehicle, joints) over every k_E entry.

    Returns
    -------
    dict
        ``"vehicle"``, ``"joints"``: (least, largest) ζ of the end-effector
        directions; ``"others"``: (least, largest) ζ = k2/(2√k1); ``"text"``.
    """
    k1, k2, k_E = gains.k1, gains.k2, gains.k_E
    out: dict[str, Any] = {}
    parts = []
    for group, sl in (("vehicle", slice(0, _N_VEHICLE)), ("joints", slice(_N_VEHICLE, None))):
        if k1[sl].size == 0:
            continue
        stiff = k1[sl][:, None] + k_E[None, :]  # (channels, 6)
        k2g = np.broadcast_to(k2[sl][:, None], stiff.shape)
        z = k2g / (2.0 * np.sqrt(stiff))
        out[group] = (float(z.min()), float(z.max()))
        parts.append(f"{_ratio_text(k2g, stiff)} on the {group}")
    z0 = k2 / (2.0 * np.sqrt(k1))
    out["others"] = (float(z0.min()), float(z0.max()))
    if np.allclose(z0, 1.0, rtol=1e-12, atol=0.0):
        others = "the others stay critically damped"
    else:
        others = f"the others keep k1 at k2 (ζ = k2/(2√k1) = {_span(z0)})"
    if gains.ee_scaling == "operational":
        out["text"] = (
            "With the operational K_E the end-effector directions get k1 + k_E at the damping "
            f"k2 (ζ = {', '.join(parts)}), {others}."
        )
    else:
        out["text"] = (
            "With the constant K_E the coupling M*⁻¹JᵀK_E J is not a projector, so the "
            f"end-effector directions have no stiffness of their own; {others} without it."
        )
    return out


def _loop_text(st: StabilityAnalysis, scenario: Scenario) -> tuple[str, int]:
    """The sampled-loop paragraph and the number of noisy samples above 1."""
    lin, noisy = st.loop, st.noisy_loop
    wpt = lin.points[int(np.argmax(lin.spectral_radius))]
    rho_noisy = noisy.spectral_radius
    n_above = int((rho_noisy > 1.0).sum())
    n_clean_above = int((lin.spectral_radius >= 1.0).sum())
    current = "current" if scenario.plant.current != "none" else "still water"
    fd0, fd1 = st.fd_check
    order = fd1 / fd0 if fd0 > 0.0 else math.nan
    first = _FIRST_ORDER[0] <= order <= _FIRST_ORDER[1]
    text = (
        f"The whole loop (plant with thruster lag and {current}, EKF with its gain frozen at the "
        "steady state, IDC, fuzzy, law (20), pseudo-inverse allocation) as the map of its "
        f"{len(lin.labels)} states from t_k to t_{{k+1}}, linearized by central differences "
        "(uvms_opt.analysis.loop). Along the noise-free run (the sensor noise at its mean, σ "
        f"only in R) the largest spectral radius is {lin.max_spectral_radius:.5f} at t = "
        f"{wpt.time:.2f} s (largest share of its mode: {lin.dominant_block(wpt)}): "
    )
    if n_clean_above == 0:
        text += "every frozen loop is contracting. "
    else:
        text += (
            f"the frozen loop is not contracting at {n_clean_above} of "
            f"{lin.spectral_radius.size} points. "
        )
    text += (
        f"Finite-difference check at that point: ‖F(s+εd) − F(s) − Aεd‖/‖Aεd‖ = {fd0:.2e} "
        f"(ε = 1e-4) and {fd1:.2e} (ε = 5e-5), a ratio of {order:.2f} for half the step"
        f"{': first order, as expected' if first else ', not the first order (0.5) expected'}. "
        "At the same samples of the harness run (each with its noise draw) the largest is "
        f"{float(rho_noisy.max()):.5f}, above 1 at {n_above} of {rho_noisy.size}"
    )
    if n_above == 0:
        text += "."
    elif n_clean_above == 0:
        text += (
            ": the Jacobian at a noise draw is not the dynamics about the mean trajectory; "
            "about the noise-free run (the first curve) no point exceeds 1, so these come with "
            "the noise draws, not with the gains (docs/model.md §10)."
        )
    else:
        text += ": the noise-free run exceeds 1 too, so the gains' frozen loop itself does."
    return text, n_above


def stability_section(doc: Document, st: StabilityAnalysis, scenario: Scenario) -> dict[str, Any]:
    """Write the stability sections of ``st`` into ``doc``; their ``report.json`` part."""
    path, lin, noisy = st.error_path, st.loop, st.noisy_loop
    least = float(path.least_damping.min())
    i_least = int(np.argmin(path.least_damping))
    ed0 = path.points[0]
    zetas = damping_ratios(st.gains)
    doc.h("Error dynamics (23) along the path")
    doc.p(
        "Law (20) on the nominal plant, linearized with e_E ≈ J(ξ) e: x = [e; ė], "
        "A = [[0, I], [−(K1 + M*⁻¹JᵀK_E J), −K2]], input e_δ through M*⁻¹ "
        f"(uvms_opt.analysis.error_dynamics). At {len(path.points)} configurations of the plan "
        f"over {path.time[-1]:.1f} s the least damping ratio is {least:.4f} (t = "
        f"{path.time[i_least]:.2f} s) and the slowest pole is at "
        f"{float(path.slowest_pole.max()):.4f} 1/s. " + zetas["text"]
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
    th = st.model.thrusters
    doc.h("Loop margins per channel")
    doc.p(
        "L_i(s) = (k2,i s + K_eff,ii)/s² · A_i(s) · Padé(Δt/2): the decoupled channel of (23) "
        "broken at the plant input, the actuator as IDC sees it (thruster lag "
        f"{th.time_constant * 1e3:g} ms and efficiency {th.efficiency:g} through IDC on the "
        "vehicle, A_i = H/(1 + G_f(H − 1))), the hold's delay. Least phase margin along the "
        "path per channel (roll is not actuated):"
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
    text, n_above = _loop_text(st, scenario)
    doc.p(text)
    doc.fig("loop.png", "Spectral radius of the sampled loop; eigenvalues at the worst point")
    rho_noisy = noisy.spectral_radius
    return {
        "error_dynamics": {
            "least_damping": least,
            "least_damping_time_s": float(path.time[i_least]),
            "slowest_pole_per_s": float(path.slowest_pole.max()),
            "time_s": path.time.tolist(),
            "least_damping_along": path.least_damping.tolist(),
            "poles_at_start": [[float(p.real), float(p.imag)] for p in ed0.poles],
            "gain_damping_ratios": {k: list(v) for k, v in zetas.items() if k != "text"},
        },
        "margins": [
            {
                "channel": c.channel,
                "gain_margin": json_float(c.gain_margin),
                "phase_margin_deg": json_float(c.phase_margin),
                "gain_crossover_rad_s": json_float(c.gain_crossover),
                "phase_crossover_rad_s": json_float(c.phase_crossover),
                "stability_margin": json_float(c.stability_margin),
            }
            for c in worst
        ],
        "actuator": {"time_constant_s": th.time_constant, "efficiency": th.efficiency},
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


def _list_T(values: Sequence[float]) -> str:
    return ", ".join(f"{t:g}" for t in values) + " s"


def _noise_larger(bw: BandwidthAnalysis) -> np.ndarray:
    """Per T of the grid, True where the sensor noise is the larger part of e_δ."""
    return np.asarray(bw.noise_cost > bw.residual_cost)


def _agreement_text(bw: BandwidthAnalysis) -> str:
    lo_x, hi_x = bw.agreement("exact")
    lo_k, hi_k = bw.agreement("ekf")
    fac_x = max(hi_x, 1.0 / lo_x)
    fac_k = max(hi_k, 1.0 / lo_k)
    swept = [f.T for f in bw.filters]
    larger = _noise_larger(bw)
    noisy_T = [t for t in swept if larger[int(np.argmin(np.abs(bw.T_grid - t)))]]
    text = (
        "Measured: δ_true − δ̂ of harness runs (the harness knows δ). Predicted: E_d(z) applied "
        "to the recorded δ_true (control.forced_response), and with the EKF the sensor noise "
        "carried through the frozen EKF and IDC added in quadrature (E_d then acts on the "
        "exact-state run's δ, whose content is not the plant's reaction to that noise). "
        f"With the exact state the two agree within a factor {fac_x:.2f} (measured/predicted "
        f"from {lo_x:.2f} to {hi_x:.2f} over the channels but roll and every T)"
    )
    if fac_x <= _AGREES:
        text += (
            ": the filter behaves as (29) on the real disturbance; what is left is δ_true being "
            "the instantaneous δ at t_k while the filter sees the interval mean (the thruster "
            "lag makes δ jump within a period), largest in the channels whose residual is "
            "smallest. "
        )
    else:
        text += f": beyond {_AGREES:g}, the filter departs from (29) on this disturbance. "
    text += f"With the EKF they agree within a factor {fac_k:.2f} ({lo_k:.2f} to {hi_k:.2f}): "
    if len(noisy_T) == len(swept):
        text += "the sensor noise, ∝ 1/T, is the larger part of e_δ at every T of the sweep"
    elif not noisy_T:
        text += "the filter residual is the larger part of e_δ at every T of the sweep"
    else:
        residual_T = [t for t in swept if t not in noisy_T]
        text += (
            f"the sensor noise, ∝ 1/T, is the larger part of e_δ at T = {_list_T(noisy_T)}, "
            f"the filter residual at T = {_list_T(residual_T)}"
        )
    high = []
    for i, ch in enumerate(bw.channels):
        if ch == "phi":
            continue
        ratios = [(pair[1].ratio[i], f.T) for f, pair in zip(bw.filters, bw.residuals, strict=True)
                  if pair[1] is not None]  # fmt: skip
        if ratios and max(ratios)[0] > _EXCEEDS:
            high.append((ch, *max(ratios)))
    if high:
        worst = max(high, key=lambda h: h[1])
        text += (
            f"; measured exceeds predicted by more than {_EXCEEDS:g}× in "
            f"{', '.join(h[0] for h in high)} (up to {worst[1]:.2f}× in {worst[0]} at T = "
            f"{worst[2]:g} s), where a slowly varying bias of the EKF's estimate (what the "
            "nominal model does not know, docs/model.md §9) enters n*(ξ̂, ζ̂), which a noise "
            "analysis does not contain."
        )
    else:
        text += f"; measured is within {_EXCEEDS:g}× of predicted in every channel."
    return text + " Roll is left out of the factors: its δ̂ is never applied."


def _choice_text(bw: BandwidthAnalysis) -> str:
    larger = _noise_larger(bw)
    below = bw.T_grid < bw.T_best * (1 - 1e-9)
    text = (
        "A white velocity error of σ reaches δ̂ with the gain √(2/(1+β))(1 − β)/Δt ≈ 1/T "
        "times M* (δ̄ differences ζ̂ over one period); with the EKF's own, coloured velocity "
        "error from the sensor noise the curves below (uvms_opt.analysis.estimator."
        "estimator_noise). The filter residual grows ∝ T at the current's frequencies. The "
        f"least total Σ(RMS_i/F_typ,i)² over the actuated channels is at T = {bw.T_best:.3g} s; "
        f"but the estimate must be faster than the loop it serves: 1/T above the vehicle "
        f"loops' gain crossover {bw.crossover:.2f} rad/s, T ≤ {1 / bw.crossover:.3f} s. The "
        f"analysis therefore supports T ≤ {bw.T_choice:.3g} s, of the sweep T = "
        f"{bw.T_choice_swept:g} s; the scenario has T = {bw.T:g} s"
    )
    if bw.T <= bw.T_choice * (1 + 1e-9):
        text += ", within it."
    else:
        text += f", {bw.T / bw.T_choice:.2f} times that."
    if below.any() and larger[below].all():
        text += (
            " A smaller T only buys a residual the noise hides: at the scenario's gains the "
            "sensor noise is the larger part of e_δ at every T below the least-total point."
        )
    elif below.any():
        t_res = bw.T_grid[below & ~larger]
        where = (
            f"at T = {t_res[0]:.3g} s"
            if t_res.size == 1
            else f"for T from {t_res.min():.3g} to {t_res.max():.3g} s"
        )
        text += (
            " Below the least-total point the filter residual is still the larger part of e_δ "
            f"{where}: a smaller T buys a residual the noise does not yet hide."
        )
    return text


def bandwidth_section(doc: Document, bw: BandwidthAnalysis) -> dict[str, Any]:
    """Write the bandwidth sections of ``bw`` into ``doc``; their ``report.json`` part."""
    doc.h("IDC filter and estimation-error transfer")
    doc.p(
        "G_f(s) = 1/(1 + Ts) and e_δ/δ = Ts/(1 + Ts), continuous and as the controller "
        f"implements them at Δt = {bw.filters[0].dt * 1e3:g} ms: δ̂_k = βδ̂_{{k−1}} + (1 − β)δ̄_k, "
        "β = e^(−Δt/T), δ̄ the interval mean — from the samples G_d(z) = (1−β)(z+1)/(2(z−β)), "
        "E_d(z) = (1+β)(z−1)/(2(z−β)) (uvms_opt.analysis.idc). Bandwidths at "
        f"−{abs(HALF_POWER_DB):.2f} dB (control.bandwidth for the continuous filter; the same "
        "bisection on |G(e^{jωΔt})| for the sampled one). Residual |e_δ/δ| at the current's "
        "frequencies "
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
    doc.p(_agreement_text(bw))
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
    doc.p(_choice_text(bw))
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
    larger = _noise_larger(bw)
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
            "T_noise_larger_s": bw.T_grid[larger].tolist(),
        },
    }
