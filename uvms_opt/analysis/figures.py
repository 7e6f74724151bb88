"""Figures of the stability and bandwidth report (PNG bytes, matplotlib Agg).

Each function takes the typed results of :mod:`uvms_opt.analysis` and
returns one PNG.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from typing import Any

import control as ct
import numpy as np

from .error_dynamics import ErrorDynamicsPath
from .idc import CURRENT_FREQUENCIES, ResidualComparison, idc_error_transfer, idc_filter
from .loop import LoopLinearization, LoopPoint

__all__ = [
    "bode_png",
    "error_poles_png",
    "loop_png",
    "noise_png",
    "residual_png",
]


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _png(plt: Any, fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def _currents(ax: Any) -> None:
    for w in CURRENT_FREQUENCIES:
        ax.axvline(w, color="0.6", lw=0.8, ls=":")


def bode_png(T_values: Sequence[float], dt: float) -> bytes:
    """Bode plots of G_f and e_δ/δ for each T, continuous (solid) and sampled at dt (dashed)."""
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True)
    nyquist = math.pi / dt
    w = np.geomspace(0.01, nyquist * 0.999, 600)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, T in enumerate(T_values):
        c = colors[j % len(colors)]
        pairs = (
            (0, idc_filter(T), idc_filter(T, dt, from_samples=True)),
            (1, idc_error_transfer(T), idc_error_transfer(T, dt)),
        )
        for col, cont, samp in pairs:
            for sys, ls, lab in ((cont, "-", f"T = {T:g} s"), (samp, "--", None)):
                fr = ct.frequency_response(sys, w)
                mag = np.abs(np.asarray(fr.complex).ravel())
                ph = np.degrees(np.unwrap(np.angle(np.asarray(fr.complex).ravel())))
                axes[0, col].semilogx(w, 20 * np.log10(mag), ls, color=c, lw=1.2, label=lab)
                axes[1, col].semilogx(w, ph, ls, color=c, lw=1.2)
            axes[0, col].axvline(1.0 / T, color=c, lw=0.6, alpha=0.5)
    for col, title in enumerate(("G_f = 1/(1+Ts)", "e_δ/δ = Ts/(1+Ts)")):
        axes[0, col].set_title(title)
        axes[0, col].set_ylabel("gain [dB]")
        axes[1, col].set_ylabel("phase [deg]")
        axes[1, col].set_xlabel("ω [rad/s]")
        axes[0, col].axhline(-3.0103, color="0.5", lw=0.6)
        axes[0, col].set_ylim(-60, 5)
        for ax in axes[:, col]:
            _currents(ax)
            ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(
        f"solid: continuous, dashed: sampled at {dt * 1e3:g} ms; dotted: the current's "
        "frequencies; right edge: Nyquist",
        fontsize=9,
    )
    return _png(plt, fig)


def error_poles_png(path: ErrorDynamicsPath) -> bytes:
    """Poles of (23) along the trajectory (s-plane) and the least damping ratio over time."""
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    poles = path.poles
    t = np.repeat(path.time[:, None], poles.shape[1], axis=1)
    sc = ax.scatter(poles.real.ravel(), poles.imag.ravel(), c=t.ravel(), s=14, cmap="viridis")
    fig.colorbar(sc, ax=ax, label="t [s]")
    for z in (0.707, 1.0):
        r = np.linspace(0, 6, 2)
        ang = math.acos(z)
        for sgn in (1, -1):
            ax.plot(-r * math.cos(ang), sgn * r * math.sin(ang), color="0.7", lw=0.7, ls="--")
    ax.axvline(0, color="k", lw=0.6)
    ax.set_xlabel("Re s [1/s]")
    ax.set_ylabel("Im s [rad/s]")
    ax.set_title("poles of (23) along the path (dashed: ζ = 0.707)")
    ax.grid(True, alpha=0.3)
    ax2.plot(path.time, path.least_damping, "o-", ms=3)
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("least damping ratio [-]")
    ax2.set_ylim(0.0, 1.05)
    ax2.set_title("least damping of (23)")
    ax2.grid(True, alpha=0.3)
    return _png(plt, fig)


def loop_png(
    lin: LoopLinearization, noisy: LoopLinearization | None, estimator: LoopPoint | None
) -> bytes:
    """Spectral radius of the sampled loop along the path; its eigenvalues at the worst point."""
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.4))
    ax.plot(lin.time, lin.spectral_radius, "o-", ms=3, label=lin.source)
    if noisy is not None:
        ax.plot(noisy.time, noisy.spectral_radius, "x", ms=4, label=noisy.source)
    ax.axhline(1.0, color="r", lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("ρ(A_k) [-]")
    ax.set_title("spectral radius of the sampled closed loop")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    worst = lin.points[int(np.argmax(lin.spectral_radius))]
    th = np.linspace(0, 2 * np.pi, 400)
    ax2.plot(np.cos(th), np.sin(th), "k", lw=0.7)
    w = worst.eigenvalues
    ax2.plot(w.real, w.imag, "o", ms=4, label=f"whole loop at t = {worst.time:.2f} s")
    if estimator is not None and estimator.estimator is not None:
        e = estimator.estimator.poles
        ax2.plot(e.real, e.imag, "x", ms=5, label="EKF error (I − KH)Φ")
    ax2.set_aspect("equal")
    ax2.set_xlim(-0.2, 1.1)
    ax2.set_ylim(-0.5, 0.5)
    ax2.set_xlabel("Re z")
    ax2.set_ylabel("Im z")
    ax2.set_title("eigenvalues (z-plane, unit circle)")
    ax2.legend(fontsize=8, loc="lower left")
    ax2.grid(True, alpha=0.3)
    return _png(plt, fig)


def residual_png(
    by_T: Sequence[tuple[ResidualComparison, ResidualComparison | None]],
    channels: Sequence[int] = (0, 2, 4, 7),
) -> bytes:
    """Predicted against measured e_δ: time series at the scenario's T, RMS bars for every T."""
    plt = _plt()
    exact, ekf = by_T[0]
    n_ch = len(channels)
    fig = plt.figure(figsize=(12, 2.2 * n_ch + 3.5))
    gs = fig.add_gridspec(n_ch + 1, 2, height_ratios=[1.0] * n_ch + [1.5])
    for r_i, i in enumerate(channels):
        for c_j, comp in enumerate((exact, ekf)):
            if comp is None:
                continue
            ax = fig.add_subplot(gs[r_i, c_j])
            ax.plot(comp.time, comp.measured[:, i], lw=0.7, label="measured δ − δ̂")
            ax.plot(comp.time, comp.predicted[:, i], lw=0.9, label="predicted E_d δ")
            ax.set_ylabel(f"e_δ {comp.channels[i]}")
            ax.grid(True, alpha=0.3)
            if r_i == 0:
                ax.set_title(f"T = {comp.T:g} s, state: {comp.estimator}")
                ax.legend(fontsize=7, loc="upper right")
    ax = fig.add_subplot(gs[n_ch, :])
    names = exact.channels
    x = np.arange(len(names))
    width = 0.8 / (2 * len(by_T))
    for j, (ex, ek) in enumerate(by_T):
        off = (2 * j - len(by_T)) * width
        ax.bar(x + off, ex.rms_measured / ex.rms_predicted_total, width, label=f"exact, T={ex.T:g}")
        if ek is not None:
            ax.bar(x + off + width, ek.ratio, width, hatch="//", label=f"EKF, T={ek.T:g}")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(x, names)
    ax.set_yscale("log")
    ax.set_ylabel("RMS measured / predicted")
    ax.legend(fontsize=7, ncol=4)
    ax.grid(True, alpha=0.3, which="both")
    fig.tight_layout()
    return _png(plt, fig)


def noise_png(
    T_grid: np.ndarray,
    residual: np.ndarray,
    noise: np.ndarray,
    channels: Sequence[str],
    T_choice: float,
    T_best: float,
) -> bytes:
    """Filter residual (∝ T) and estimator noise (∝ 1/T) of e_δ against T, per channel."""
    plt = _plt()
    idx = [i for i in range(len(channels)) if channels[i] != "phi"]
    cols = 4
    rows = math.ceil(len(idx) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(12, 2.8 * rows), squeeze=False, sharex=True)
    for a, i in zip(axes.ravel(), idx, strict=False):
        a.loglog(T_grid, residual[:, i], label="filter residual E_d δ")
        a.loglog(T_grid, noise[:, i], label="sensor noise via EKF + IDC")
        a.loglog(T_grid, np.hypot(residual[:, i], noise[:, i]), "k", lw=1.5, label="total")
        a.axvline(T_choice, color="g", lw=1.0)
        a.axvline(T_best, color="m", lw=1.0, ls="--")
        a.set_title(channels[i], fontsize=9)
        a.grid(True, which="both", alpha=0.3)
    for a in axes.ravel()[len(idx) :]:
        a.set_visible(False)
    axes[0, 0].legend(fontsize=7)
    for a in axes[-1]:
        a.set_xlabel("T [s]")
    fig.suptitle(
        "predicted RMS of e_δ against T [N, N·m] (green: the choice, magenta: least total)"
    )
    return _png(plt, fig)
