"""The stability and bandwidth report of a scenario: ``report.{json,md,html}`` and figures.

:func:`build_report` runs :func:`~.stability.stability_analysis` and
:func:`~.idc_sweep.bandwidth_analysis`, writes their sections
(:mod:`.sections`) into a :class:`~.document.Document` and draws the figures
(:mod:`.figures`); :func:`write_report` writes the :class:`Report` atomically.
``uvms-opt report`` and ``analysis/stability_report.py`` call these.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ParameterError
from ..io import atomic_write_bytes, atomic_write_json, atomic_write_text
from ..sim.scenario import Scenario
from . import figures
from .document import Document
from .idc_sweep import DEFAULT_T_VALUES, BandwidthAnalysis, bandwidth_analysis
from .nominal import check_controller
from .sections import bandwidth_section, stability_section
from .stability import StabilityAnalysis, stability_analysis

__all__ = [
    "DEFAULT_T_VALUES",
    "MAX_POINTS",
    "MAX_T_VALUES",
    "REPORT_KINDS",
    "BandwidthAnalysis",
    "Report",
    "StabilityAnalysis",
    "bandwidth_analysis",
    "build_report",
    "check_sizes",
    "stability_analysis",
    "write_report",
]

REPORT_KINDS = ("stability", "bandwidth", "all")
"""What ``uvms-opt report`` can build."""

MAX_POINTS = 500
"""Most linearization points along the path (25 times the default 20): each is a
linearization and an eigen-analysis, so 1e8 of them ran for hours without a word."""

MAX_T_VALUES = 32
"""Most IDC time constants of a sweep (8 times the default 4): each costs two closed-loop runs."""


def check_sizes(T_values: object, n_points: object) -> tuple[list[float], int]:
    """``T_values`` and ``n_points`` checked before any work: the sweep and the points.

    Raises
    ------
    ParameterError
        Field ``T_values``: not 1..:data:`MAX_T_VALUES` finite numbers in [0.001, 100] s;
        field ``points``: not an integer in [2, :data:`MAX_POINTS`].
    """
    if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)):
        raise ParameterError(
            "points", f"expected an integer in [2, {MAX_POINTS}], got {n_points!r}"
        )
    if not 2 <= n_points <= MAX_POINTS:
        raise ParameterError("points", f"must be an integer in [2, {MAX_POINTS}], got {n_points}")
    if isinstance(T_values, (str, bytes)) or not isinstance(T_values, Sequence | np.ndarray):
        raise ParameterError("T_values", f"expected a list of times [s], got {T_values!r}")
    values = list(T_values)
    if not 1 <= len(values) <= MAX_T_VALUES:
        raise ParameterError(
            "T_values", f"expected 1..{MAX_T_VALUES} time constants [s], got {len(values)}"
        )
    for v in values:
        if (
            isinstance(v, bool)
            or not isinstance(v, (int, float, np.integer, np.floating))
            or not (np.isfinite(v) and 1e-3 <= v <= 100.0)
        ):
            raise ParameterError("T_values", f"each T must lie in [0.001, 100] s, got {v!r}")
    return [float(v) for v in values], int(n_points)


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
    T_values, n_points = check_sizes(T_values, n_points)
    check_controller(controller)
    doc = Document(f"Stability and bandwidth report: {scenario.name} ({kind})")
    g = scenario.controller.gains
    doc.p(
        f"Scenario {scenario.name}, {controller} controller, planner {planner}, Δt = "
        f"{scenario.dt * 1e3:g} ms, k1 = {g.k1.tolist()}, k2 = {g.k2.tolist()}, k_E = "
        f"{g.k_E.tolist()} ({g.ee_scaling}), T = {scenario.controller.T:g} s. "
        "Built by uvms_opt.analysis (docs/model.md §10)."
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
        data["stability"] = stability_section(doc, st, scenario)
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
        data["bandwidth"] = bandwidth_section(doc, bw)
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
    doc.keep_figures(list(figs))
    return Report(data, doc.markdown(), doc.html(figs), figs)


def write_report(report: Report, out_dir: str | Path) -> list[Path]:
    """Write ``report.json``, ``report.md``, ``report.html`` and the PNGs into ``out_dir``."""
    out = Path(out_dir)
    paths = [atomic_write_bytes(out / name, data) for name, data in report.figures.items()]
    paths.append(atomic_write_json(out / "report.json", report.data))
    paths.append(atomic_write_text(out / "report.md", report.markdown))
    paths.append(atomic_write_text(out / "report.html", report.html))
    return paths
