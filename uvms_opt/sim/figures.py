"""Figures of a comparison like the paper's Figures 6–9 and 12–13 (PNG bytes).

Each function takes the runs of one scenario (method name → result) and
returns a PNG; matplotlib runs headless (Agg).
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from typing import Any

import numpy as np

from .result import SimulationResult

__all__ = ["actuators_png", "effort_png", "errors_png", "paths_png"]


def _figure(rows: int, cols: int, size: tuple[float, float], **kw: Any) -> tuple[Any, Any, Any]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(rows, cols, figsize=size, squeeze=False, **kw)
    return plt, fig, axes


def _png(plt: object, fig: object) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")  # type: ignore[attr-defined]
    plt.close(fig)  # type: ignore[attr-defined]
    return buf.getvalue()


def paths_png(runs: Mapping[str, SimulationResult], title: str) -> bytes:
    """3-D end-effector paths against the reference (Figures 6 and 12), NED with z down."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    first = next(iter(runs.values()))
    ref = first.ee_reference
    ax.plot(ref[:, 0], ref[:, 1], -ref[:, 2], "k--", lw=1.5, label="reference")
    for name, r in runs.items():
        p = r.ee_position
        ax.plot(p[:, 0], p[:, 1], -p[:, 2], lw=1, label=name)
    span = np.ptp(ref, axis=0)
    ax.set_box_aspect(np.maximum(span, 0.1 * span.max()))  # true proportions
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("−z [m] (up)")
    ax.set_title(title)
    ax.legend(fontsize=8)
    return _png(plt, fig)


def errors_png(runs: Mapping[str, SimulationResult], title: str) -> bytes:
    """True end-effector position and orientation errors (Figures 7–8, 13)."""
    plt, fig, axes = _figure(2, 1, (8, 5.5), sharex=True)
    for name, r in runs.items():
        axes[0, 0].plot(r.time, 1e3 * r.ee_error_position, lw=1, label=name)
        axes[1, 0].plot(r.time, np.degrees(r.ee_error_orientation), lw=1, label=name)
    axes[0, 0].set_ylabel("||p_E − p_Ed|| [mm]")
    axes[1, 0].set_ylabel("||log(R_Edᵀ R_E)|| [deg]")
    axes[1, 0].set_xlabel("t [s]")
    axes[0, 0].set_title(title)
    axes[0, 0].legend(fontsize=8)
    return _png(plt, fig)


def effort_png(runs: Mapping[str, SimulationResult], title: str) -> bytes:
    """||F_td|| and the cumulative energy ∫F_tdᵀF_td dt (Figure 9)."""
    plt, fig, axes = _figure(2, 1, (8, 5.5), sharex=True)
    for name, r in runs.items():
        sq = (r.f_delivered**2).sum(axis=1)
        axes[0, 0].plot(r.time, np.sqrt(sq), lw=1, label=name)
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (sq[1:] + sq[:-1]) * np.diff(r.time))])
        axes[1, 0].plot(r.time, cum, lw=1, label=name)
    axes[0, 0].set_ylabel("||F_td|| [N, N·m]")
    axes[1, 0].set_ylabel("∫ F_tdᵀF_td dt [N²·s]")
    axes[1, 0].set_xlabel("t [s]")
    axes[0, 0].set_title(title)
    axes[0, 0].legend(fontsize=8)
    return _png(plt, fig)


def actuators_png(runs: Mapping[str, SimulationResult], title: str) -> bytes:
    """Delivered thruster forces and joint torques per method, with the bounds."""
    names = list(runs)
    plt, fig, axes = _figure(len(names), 2, (11, 2.6 * len(names)), sharex=True)
    for row, name in enumerate(names):
        r = runs[name]
        n_thr = r.f_delivered.shape[1] - (r.xi.shape[1] - 6)
        for i in range(n_thr):
            axes[row, 0].plot(r.time, r.f_delivered[:, i], lw=0.8, label=f"T{i + 1}")
        for i in range(n_thr, r.f_delivered.shape[1]):
            axes[row, 1].plot(r.time, r.f_delivered[:, i], lw=0.8, label=f"τ_m{i - n_thr + 1}")
        axes[row, 0].set_ylabel(f"{name}\nthrust [N]")
        axes[row, 1].set_ylabel("torque [N·m]")
        axes[row, 0].legend(fontsize=7, ncol=5)
        axes[row, 1].legend(fontsize=7, ncol=3)
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("t [s]")
    axes[0, 0].set_title(title)
    return _png(plt, fig)
