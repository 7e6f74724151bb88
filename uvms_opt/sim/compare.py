"""The paper's comparison (Table 6): several methods on the line and the circle.

:func:`compare` runs each method of :data:`PAPER_METHODS` on each scenario
and returns the ``comparison.json`` structure; :func:`markdown` renders it
beside the paper's claims (the reductions of its §5, :data:`PAPER_CLAIMS`, and
the actuator bounds, :data:`PAPER_BOUNDS`) for a scenario that is the paper's
study (:func:`paper_study`: equal to a shipped study in everything the paper
fixes, whatever its name), "—" and a note for the others. The metrics are
those of ``docs/model.md`` §12.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import fields, is_dataclass
from functools import cache
from typing import Any

import numpy as np

from .harness import simulate
from .metrics import METRIC_UNITS, metrics
from .result import SimulationResult
from .scenario import Scenario

__all__ = [
    "PAPER_BOUNDS",
    "PAPER_CLAIMS",
    "PAPER_FIXED",
    "PAPER_METHODS",
    "Method",
    "compare",
    "markdown",
    "paper_study",
    "parse_method",
]

Method = tuple[str, str, str]
"""(controller, planner, allocator)."""

PAPER_METHODS: tuple[str, ...] = (
    "proposed_c1", "hinf_ekf_c1", "proposed_c2", "idc_c1", "proposed_c1_qp", "proposed_hqp_qp",
)  # fmt: skip
"""The paper's three methods, the proposed law without its fuzzy term (ablation), and the
optimization recast: QP allocation under the closed-form plan, and the online HQP planner
with QP allocation (``docs/model.md`` §8)."""

PAPER_CLAIMS: dict[str, dict[str, float]] = {
    "line": {"energy_c1_vs_c2": 48.0, "iae_pos_vs_hinf": 57.7, "iae_ori_vs_hinf": 24.4},
    "circle": {"energy_c1_vs_c2": 6.0, "iae_pos_vs_hinf": 65.6, "iae_ori_vs_hinf": 36.5},
}
"""The paper's claimed reductions [%] per scenario it ran: c1 against c2 energy; proposed
c1 against H∞-EKF c1 position and orientation error integrals."""

PAPER_BOUNDS: dict[str, tuple[float, float]] = {"line": (60.0, 3.0), "circle": (60.0, 3.0)}
"""Per scenario the paper ran, the bounds (thrust [N], joint torque [N·m]) within which
it states the proposed c1's actuators stay."""

PAPER_FIXED: tuple[str, ...] = (
    "trajectory", "duration", "model", "plant", "sensors", "planner.dt", "planner.K_f",
    "planner.K_s", "planner.alpha", "planner.lam", "planner.t_s", "planner.K_zeta",
    "planner.table5_reading", "planner.w_reading",
)  # fmt: skip
"""What a scenario must share with a shipped study for the paper's claims to apply
(docs/model.md §12): the reference, the duration, the UVMS, the true plant, the
sensors, and Table 5 with the period. The name, the seed and each method's tuning
(``[controller]``, ``[estimator]``, ``[planner.hqp]``, the planner's roll and
singularity options) may differ."""

_METRICS = (
    "iae_pos", "iae_ori", "energy", "work", "max_thrust", "max_torque",
    "max_thrust_demand", "max_torque_demand", "time_at_bound", "sim_s", "wall_s",
)  # fmt: skip


def parse_method(name: str) -> Method:
    """``<controller>_<planner>[_<allocator>]`` → (controller, planner, allocator)."""
    from ..control.config import CONTROLLERS
    from ..exceptions import ParameterError
    from .harness import ALLOCATORS, PLANNERS

    for ctrl in sorted(CONTROLLERS, key=len, reverse=True):
        if name.startswith(ctrl + "_"):
            rest = name[len(ctrl) + 1 :].split("_")
            planner = rest[0]
            allocator = rest[1] if len(rest) > 1 else "pinv"
            if planner in PLANNERS and allocator in ALLOCATORS and len(rest) <= 2:
                return ctrl, planner, allocator
    raise ParameterError(
        "method",
        f"{name!r} is not <controller>_<planner>[_<allocator>] with controller in "
        f"{list(CONTROLLERS)}, planner in {list(PLANNERS)}, allocator in {list(ALLOCATORS)}",
    )


def _same(a: Any, b: Any) -> bool:
    """Equality through dataclasses, mappings, sequences and arrays."""
    if is_dataclass(a) and is_dataclass(b) and type(a) is type(b):
        return all(_same(getattr(a, f.name), getattr(b, f.name)) for f in fields(a))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray | list | tuple) or isinstance(b, np.ndarray | list | tuple):
        x, y = np.asarray(a), np.asarray(b)
        return x.shape == y.shape and bool(np.array_equal(x, y))
    return bool(a == b)


def _fixed(sc: Scenario) -> dict[str, Any]:
    """The :data:`PAPER_FIXED` values of ``sc``, validated (defaults filled in)."""
    from ..model.parameters import parameters_digest

    out: dict[str, Any] = {
        "trajectory": sc.planner.trajectory.record(),
        "duration": sc.duration,
        "model": parameters_digest(sc.parameters),
        "plant": sc.plant,
        "sensors": sc.sensors,
    }
    for key in PAPER_FIXED:
        if key.startswith("planner."):
            out[key] = getattr(sc.planner, key.split(".", 1)[1])
    return out


@cache
def _shipped_fixed(name: str) -> dict[str, Any]:
    from .scenario import load

    return _fixed(load(name))


def paper_study(sc: Scenario) -> tuple[str | None, list[str]]:
    """Which of the paper's studies ``sc`` is, and else where it differs from the nearest.

    ``sc`` is the study ``s`` of :data:`PAPER_CLAIMS` (``"line"``, ``"circle"``)
    when its :data:`PAPER_FIXED` values equal those of the shipped ``s``,
    whatever its name. Returns ``(s, [])``, or ``(None, keys)`` with the keys
    in which it differs from the shipped study of its name (or the fewest,
    for another name).
    """
    ours = _fixed(sc)
    diffs = {
        study: [k for k in PAPER_FIXED if not _same(ours[k], _shipped_fixed(study)[k])]
        for study in PAPER_CLAIMS
    }
    for study, keys in diffs.items():
        if not keys:
            return study, []
    nearest = sc.name if sc.name in diffs else min(diffs, key=lambda s: len(diffs[s]))
    return None, diffs[nearest]


def _reduction(ours: float, theirs: float) -> float:
    """(theirs − ours)/theirs in % (positive: ours is lower)."""
    return 100.0 * (theirs - ours) / theirs if theirs != 0.0 else float("nan")


def compare(
    scenarios: Sequence[Scenario],
    methods: Sequence[str] = PAPER_METHODS,
    progress: Callable[[str], None] | None = None,
    keep: Callable[[SimulationResult], None] | None = None,
) -> dict[str, Any]:
    """Run ``methods`` on ``scenarios``; the ``comparison.json`` structure.

    ``progress`` receives one line per method start and per 10 % of a run;
    ``keep`` receives every result (to save its time series or plot it).
    Per scenario, ``status`` holds each method's status (``ok``, or
    ``degraded: …`` / ``diverged: …`` with the message) and ``health`` the
    counts behind it (:class:`~.status.RunHealth`).
    """
    if isinstance(methods, str) or not methods:
        from ..exceptions import ParameterError

        raise ParameterError(
            "methods", f"expected a non-empty list of method names, got {methods!r}"
        )
    parsed = {m: parse_method(m) for m in methods}
    out: dict[str, Any] = {"units": {k: METRIC_UNITS[k] for k in _METRICS}, "scenarios": {}}
    for sc in scenarios:
        entry: dict[str, Any] = {"methods": {}, "status": {}, "health": {}}
        for name, (ctrl, planner, alloc) in parsed.items():
            if progress is not None:
                progress(f"{sc.name}: {name} ...")

            def tick(frac: float, label: str = f"{sc.name}: {name}") -> None:
                if progress is not None:
                    progress(f"  {label} {100 * frac:3.0f} %")

            res = simulate(sc, planner, ctrl, alloc, progress=tick)
            m = metrics(res)
            entry["methods"][name] = {k: m[k] for k in _METRICS}
            entry["status"][name] = res.status if res.ok else f"{res.status}: {res.message}"
            if res.health is not None:
                entry["health"][name] = res.health.as_dict()
            if keep is not None:
                keep(res)
        bounds = (sc.plant.max_thrust, sc.plant.max_torque)
        study, differs = paper_study(sc)
        entry["findings"] = _findings(entry["methods"], study, bounds)
        if study is None:
            nearest = sc.name if sc.name in PAPER_CLAIMS else "line/circle"
            entry["findings"]["paper_note"] = (
                f"not the paper's study: differs from the shipped {nearest} in "
                + ", ".join(differs)
            )
        out["scenarios"][sc.name] = entry
    return out


def _findings(
    methods: dict[str, dict[str, float]], study: str | None, bounds: tuple[float, float]
) -> dict[str, Any]:
    """The reductions measured, the paper's claims for ``study`` and the bounds' finding.

    ``study`` is the paper's study the scenario is (:func:`paper_study`), or
    None: no claim applies. ``bounds`` are the scenario's own (thrust [N],
    torque [N·m]); the within-bounds claim applies only at the bounds it ran.
    """
    f: dict[str, Any] = {}
    if "proposed_c1" in methods and "proposed_c2" in methods:
        f["energy_c1_vs_c2"] = _reduction(
            methods["proposed_c1"]["energy"], methods["proposed_c2"]["energy"]
        )
    if "proposed_c1" in methods and "hinf_ekf_c1" in methods:
        for key in ("iae_pos", "iae_ori"):
            f[f"{key}_vs_hinf"] = _reduction(
                methods["proposed_c1"][key], methods["hinf_ekf_c1"][key]
            )
    for qp_method in ("proposed_c1_qp", "proposed_hqp_qp"):
        if qp_method in methods and "proposed_c1" in methods:
            for key in ("iae_pos", "iae_ori"):
                f[f"{key}_{qp_method}_vs_proposed_c1"] = _reduction(
                    methods[qp_method][key], methods["proposed_c1"][key]
                )
    if "proposed_hqp_qp" in methods and "proposed_c2" in methods:
        f["energy_hqp_vs_c2"] = _reduction(
            methods["proposed_hqp_qp"]["energy"], methods["proposed_c2"]["energy"]
        )
    max_thrust, max_torque = bounds
    if "proposed_c1" in methods:
        p = methods["proposed_c1"]
        # delivered forces are clipped by construction: the claim is about the demand B⁺u_c
        f["proposed_c1_within_bounds"] = bool(
            p["max_thrust_demand"] <= max_thrust and p["max_torque_demand"] <= max_torque
        )
    paper_ran = study is not None and PAPER_BOUNDS.get(study) == (max_thrust, max_torque)
    return {
        "measured_reduction_pct": f,
        "paper_claim_pct": PAPER_CLAIMS.get(study, {}) if study is not None else {},
        "bounds": {"max_thrust": max_thrust, "max_torque": max_torque},
        "paper_claim_within_bounds": True if paper_ran else None,
    }


def markdown(comparison: dict[str, Any]) -> str:
    """The comparison as Markdown tables, with the paper's claims beside the measurements."""
    units = comparison["units"]
    lines = ["# Comparison", ""]
    for name, entry in comparison["scenarios"].items():
        lines += [f"## {name}", ""]
        head = "| method | " + " | ".join(f"{k} [{units[k]}]" for k in _METRICS) + " | status |"
        lines += [head, "|" + "---|" * (len(_METRICS) + 2)]
        for method, m in entry["methods"].items():
            vals = " | ".join(f"{m[k]:.4g}" for k in _METRICS)
            lines.append(f"| {method} | {vals} | {entry['status'][method]} |")
        f = entry["findings"]
        lines += ["", "| finding | measured | paper |", "|---|---|---|"]
        claims = f["paper_claim_pct"]
        labels = {
            "energy_c1_vs_c2": "energy, proposed_c1 below proposed_c2 [%]",
            "iae_pos_vs_hinf": "IAE_pos, proposed_c1 below hinf_ekf_c1 [%]",
            "iae_ori_vs_hinf": "IAE_ori, proposed_c1 below hinf_ekf_c1 [%]",
            **{
                f"{k}_{m}_vs_proposed_c1": f"{k.replace('iae', 'IAE')}, {m} below proposed_c1 [%]"
                for m in ("proposed_c1_qp", "proposed_hqp_qp")
                for k in ("iae_pos", "iae_ori")
            },
            "energy_hqp_vs_c2": "energy, proposed_hqp_qp below proposed_c2 [%]",
        }
        for key, label in labels.items():
            if key in f["measured_reduction_pct"]:
                paper = claims.get(key)
                ptxt = f"{paper:.1f}" if paper is not None else "—"
                lines.append(f"| {label} | {f['measured_reduction_pct'][key]:.1f} | {ptxt} |")
        if "proposed_c1_within_bounds" in f["measured_reduction_pct"]:
            ok = f["measured_reduction_pct"]["proposed_c1_within_bounds"]
            b = f["bounds"]
            paper = {True: "yes", False: "no", None: "—"}[f["paper_claim_within_bounds"]]
            lines.append(
                f"| proposed_c1's demand B⁺u_c within ±{b['max_thrust']:g} N / "
                f"±{b['max_torque']:g} N·m | {'yes' if ok else 'no'} | {paper} |"
            )
        if "paper_note" in f:
            lines += ["", f"Paper: — ({f['paper_note']}; docs/model.md §12)."]
        lines.append("")
    return "\n".join(lines)
