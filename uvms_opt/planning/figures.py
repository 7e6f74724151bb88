"""Figures of planned motions, like the paper's Figures 10–11."""

from __future__ import annotations

import io
from collections.abc import Mapping

import numpy as np

from .planner import Plan

__all__ = ["plan_figure_png"]


def plan_figure_png(plans: Mapping[str, Plan], title: str = "") -> bytes:
    """PNG of vehicle position, attitude and joint angles over time for several plans.

    Parameters
    ----------
    plans
        Label → plan (e.g. ``{"c1": ..., "c2": ...}``).
    title
        Figure title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 3, figsize=(12, 8), sharex=True)
    labels = (("x [m]", "y [m]", "z [m]"), ("φ [deg]", "θ [deg]", "ψ [deg]"),
              ("q1 [deg]", "q2 [deg]", "q3 [deg]"))  # fmt: skip
    styles = ("-", "--", ":", "-.")
    for k, (name, plan) in enumerate(plans.items()):
        for row in range(3):
            for col in range(3):
                i = 3 * row + col
                y = plan.xi[:, i] if row == 0 else np.degrees(plan.xi[:, i])
                axes[row, col].plot(plan.time, y, styles[k % len(styles)], label=name)
                axes[row, col].set_ylabel(labels[row][col])
                axes[row, col].grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    axes[0, 0].legend()
    fig.suptitle(title)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()
