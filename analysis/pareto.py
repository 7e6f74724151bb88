"""Pareto recipe: energy against IAE_pos over every planner and setting (issue 17).

Run (docs/pareto.md)::

    python analysis/pareto.py --scenario line [--draws 200] [--chunk 10] [--workers 2] \
        [--campaigns out/campaigns] [--data docs/data] [--figures docs/figures] \
        [--tuning docs/data/tuning/line_eval.json] [--only LABEL,LABEL]
    python analysis/pareto.py --table docs/data/pareto_line.json    # the Markdown table
    python analysis/pareto.py --peaks DIR/pareto_line/runs [--only LABELS] [--no-noise] \
        [--no-current]    # each run's joint-torque peak and its parts (torque_peaks)

docs/pareto.md's tables are generated blocks (``<!-- generated: pareto_table
data=docs/data/pareto_line.json -->``, :mod:`uvms_opt.doc_tables.pareto`):
``python analysis/doc_tables.py`` rewrites them, ``--check`` finds a stale one.

Every setting runs the proposed controller (IDC with the fuzzy term, the EKF)
under one controller setting — the ``proposed_c1`` entry of the evaluation
campaigns' settings file (``--tuning``, written by analysis/tune_methods.py):
read from it, never written here — on the same evaluation draws (seed 1 for
line, 2 for circle: :data:`EVALUATION_SEEDS`, the draws of docs/robustness.md),
through :func:`uvms_opt.campaign.run_campaign` (paired draws, one label per
setting with its ``[planner]`` changes, resumable in
``<campaigns>/pareto_<scenario>``). The settings (:func:`default_settings`):

* the closed forms ``pinv``, ``c1`` (7), ``c2`` (41), pseudo-inverse allocation;
* ``hqp`` with QP allocation, each shipped stack of analysis/energy_tasks.py
  (``[planner.hqp]``: none, the one-step effort, the static-effort gradient,
  the weighted mode, the holding task);
* ``trajopt`` at its defaults and one axis at a time away from them:
  ``coordination_weight``, ``pitch_limit_deg``, ``smoothness_weight``
  (:data:`TRAJOPT_SWEEP`);
* ``trajopt`` at the setting chosen on training draws (``pitch_limit_deg`` 45,
  :data:`TORQUE_BASE`) with the plan at rest at its end (``final_rest``), the
  joint-torque margin (``joint_torque_margin``) and the current declared
  (``declared_current``) (:data:`TORQUE_SWEEP`);
* ``rhc`` at its defaults and with the [planner] changes of :data:`RHC_SWEEP`
  when a planner of that name is registered (skipped with a note in the data
  otherwise).

``--chunk`` runs the draws in steps (0..c−1, 0..2c−1, …) and writes the data
and the figure after each: an interrupted sweep leaves the data of the last
whole step, on paired draws. Writes ``<data>/pareto_<scenario>.json``
(:func:`build_record`: per setting the median energy and IAE_pos with
bootstrap 95 % CIs, the paired median differences against proposed_c2, the
bounds-held fraction, failures, statuses, its settings; the Pareto front; the
issue's target region) and ``<figures>/pareto_<scenario>.png``.

The target (issue 17): median energy ≤ 0.7 × proposed_c2's at a median IAE_pos
≤ proposed_c2's, with the bounds held in ≥ 95 % of the runs.
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uvms_opt.exceptions import ParameterError, UvmsError

ROOT = Path(__file__).resolve().parents[1]
EVALUATION_SEEDS = {"line": 1, "circle": 2}  # the evaluation campaigns' (analysis/tune_methods.py)
REFERENCE = "proposed_c2"  # the reference method
ENERGY_FACTOR = 0.7  # the target: energy <= 0.7 x the reference's ...
BOUNDS_HELD = 0.95  # ... with the bounds held in >= 95 % of the runs
CONTROLLER_ENTRY = "proposed_c1"  # the tuning file's entry every setting runs under
BOOT_RESAMPLES = 2000
TRAJOPT_SWEEP: tuple[tuple[str, str, tuple[float, ...]], ...] = (  # key, tag prefix, values
    ("coordination_weight", "cw", (1.0, 10.0, 30.0, 1000.0)),  # default 100 [N²·s per rad²·s]
    ("actuator_margin", "am", (0.2, 0.3)),  # default 0.1 [fraction of each bound]
    ("pitch_limit_deg", "pitch", (10.0, 20.0, 45.0)),  # default 30 [deg]
    ("smoothness_weight", "smooth", (0.1, 10.0)),  # default 1
)
TORQUE_BASE: dict[str, Any] = {"pitch_limit_deg": 45.0}  # the setting chosen on training draws
# on TORQUE_BASE: the plan at rest at its end, then the joint-torque margin [N·m] (docs/pareto.md,
# "The joint-torque bound in closed loop"); tag, [planner.trajopt] changes
TORQUE_SWEEP: tuple[tuple[str, dict[str, Any]], ...] = (
    ("pitch45-rest", {"final_rest": True}),
    *(
        (f"pitch45-rest-jtm{v:g}", {"final_rest": True, "joint_torque_margin": v})
        for v in (0.5, 0.8, 1.0, 1.1)
    ),
    ("pitch45-jtm1", {"joint_torque_margin": 1.0}),
    # the chosen one with the current of (38) declared to the plan (the circle's remaining peaks)
    (
        "pitch45-rest-jtm1.1-current",
        {"final_rest": True, "joint_torque_margin": 1.1, "declared_current": "paper"},
    ),
)
# rhc with [planner] changes (docs/pareto.md, "The receding-horizon variant"): the trajopt
# settings that held the offline plan's torque bound, applied to its windows; tag, changes
RHC_SWEEP: tuple[tuple[str, dict[str, dict[str, Any]]], ...] = (
    ("pitch45", {"trajopt": {"pitch_limit_deg": 45.0}}),
    ("pitch45-jtm1.1", {"trajopt": {"pitch_limit_deg": 45.0, "joint_torque_margin": 1.1}}),
    (
        "pitch45-rest-jtm1.1",
        {"trajopt": {"pitch_limit_deg": 45.0, "final_rest": True, "joint_torque_margin": 1.1}},
    ),
    # and δ̂ read as a force at the end-effector (docs/receding.md, "The disturbance")
    (
        "pitch45-rest-jtm1.1-ee",
        {
            "trajopt": {"pitch_limit_deg": 45.0, "final_rest": True, "joint_torque_margin": 1.1},
            "rhc": {"disturbance": "end_effector"},
        },
    ),
    # and an update whose QP is infeasible recovered (docs/receding.md, "Statuses")
    (
        "pitch45-rest-jtm1.1-relax",
        {
            "trajopt": {"pitch_limit_deg": 45.0, "final_rest": True, "joint_torque_margin": 1.1},
            "rhc": {"recovery": "relax"},
        },
    ),
    (
        "pitch45-rest-jtm1.1-ee-relax",
        {
            "trajopt": {"pitch_limit_deg": 45.0, "final_rest": True, "joint_torque_margin": 1.1},
            "rhc": {"disturbance": "end_effector", "recovery": "relax"},
        },
    ),
    (
        "pitch45-rest-jtm1.3-ee-relax",
        {
            "trajopt": {"pitch_limit_deg": 45.0, "final_rest": True, "joint_torque_margin": 1.3},
            "rhc": {"disturbance": "end_effector", "recovery": "relax"},
        },
    ),
)
HQP_TAGS = (  # tag of each stack of analysis/energy_tasks.SETTINGS, in its order
    None,
    "effort1",
    "grad0.3",
    "grad0.5",
    "grad1",
    "grad3",
    "weighted1",
    "hold0.17",
    "hold0.17-T2",
    "hold0.1",
    "hold0.17-jw5",
)


@dataclass(frozen=True)
class Setting:
    """One point of the sweep.

    Attributes
    ----------
    label
        The campaign label ``proposed_<planner>[_<allocator>][@<tag>]``.
    planner
        The planner's registered name.
    description
        One line: what differs from the planner's defaults.
    planner_changes
        The ``[planner]`` changes of this setting (merged over the scenario's).
    """

    label: str
    planner: str
    description: str
    planner_changes: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Ci:
    """A median and its bootstrap 95 % CI (BCa, percentile where BCa degenerates)."""

    median: float | None
    low: float | None
    high: float | None


def default_settings(rhc: bool) -> tuple[list[Setting], list[str]]:
    """Every planner and setting of the sweep, and the notes on what was skipped.

    ``rhc``: whether a planner ``rhc`` is registered.
    """
    sys.path.insert(0, str(ROOT / "analysis"))
    from energy_tasks import SETTINGS as HQP_STACKS  # one list of the shipped stacks

    if len(HQP_STACKS) != len(HQP_TAGS):
        raise ParameterError(
            "HQP_TAGS",
            f"{len(HQP_TAGS)} tags for the {len(HQP_STACKS)} stacks of "
            "analysis/energy_tasks.SETTINGS",
        )
    out = [
        Setting("proposed_pinv", "pinv", "closed form, end-effector task alone"),
        Setting("proposed_c1", "c1", "closed form (7)"),
        Setting(REFERENCE, "c2", "closed form (41)"),
    ]
    for tag, (text, hqp) in zip(HQP_TAGS, HQP_STACKS, strict=True):
        label = "proposed_hqp_qp" + ("" if tag is None else f"@{tag}")
        out.append(Setting(label, "hqp", f"HQP: {text}", {"hqp": dict(hqp)} if hqp else {}))
    out.append(Setting("proposed_trajopt", "trajopt", "trajopt, defaults"))
    for key, prefix, values in TRAJOPT_SWEEP:
        for v in values:
            out.append(
                Setting(
                    f"proposed_trajopt@{prefix}{v:g}",
                    "trajopt",
                    f"trajopt, {key} = {v:g}",
                    {"trajopt": {key: v}},
                )
            )
    for tag, extra in TORQUE_SWEEP:
        changes = {**TORQUE_BASE, **extra}
        text = ", ".join(
            f"{k} = {'true' if v is True else v if isinstance(v, str) else format(v, 'g')}"
            for k, v in changes.items()
        )
        out.append(
            Setting(f"proposed_trajopt@{tag}", "trajopt", f"trajopt, {text}", {"trajopt": changes})
        )
    notes = []
    if rhc:
        out.append(Setting("proposed_rhc", "rhc", "receding horizon, defaults"))
        for tag, changes in RHC_SWEEP:
            text = ", ".join(
                f"{table}.{k} = {'true' if v is True else v if isinstance(v, str) else f'{v:g}'}"
                for table, kv in changes.items()
                for k, v in kv.items()
            )
            out.append(Setting(f"proposed_rhc@{tag}", "rhc", f"receding horizon, {text}",
                               {k: dict(v) for k, v in changes.items()}))  # fmt: skip
    else:
        notes.append("rhc: no planner 'rhc' is registered in this revision; not run")
    return out, notes


def select(settings: Sequence[Setting], only: str | None) -> list[Setting]:
    """The settings named in ``only`` (comma-separated labels; None: all), the reference kept."""
    if only is None:
        return list(settings)
    names = [s.strip() for s in only.split(",") if s.strip()]
    known = {s.label: s for s in settings}
    for n in names:
        if n not in known:
            raise ParameterError("only", f"{n!r} is not a setting; expected some of {list(known)}")
    keep = {REFERENCE, *names}
    return [s for s in settings if s.label in keep]


def controller_setting(path: Path) -> dict[str, Any]:
    """The ``proposed_c1`` entry of a tuning settings file (its controller and estimator)."""
    from uvms_opt.io import read_json

    data = read_json(path, "tuning")
    entry = data.get(CONTROLLER_ENTRY) if isinstance(data, Mapping) else None
    if not isinstance(entry, Mapping):
        raise ParameterError("tuning", f"{path} has no {CONTROLLER_ENTRY!r} entry")
    bad = [k for k in entry if k not in ("controller", "estimator")]
    if bad:
        raise ParameterError(
            "tuning",
            f"{path}'s {CONTROLLER_ENTRY!r} entry changes {bad}; expected only "
            "'controller' and 'estimator' (the planner is the sweep's)",
        )
    return {k: dict(v) for k, v in entry.items()}


def changes_of(setting: Setting, controller: Mapping[str, Any]) -> dict[str, Any]:
    """A setting's campaign changes: the controller setting plus its ``[planner]`` changes."""
    out = {k: dict(v) for k, v in controller.items()}
    if setting.planner_changes:
        out["planner"] = {k: dict(v) for k, v in setting.planner_changes.items()}
    return out


def bootstrap_median(values: Sequence[float], seed: int) -> Ci:
    """The median of the finite ``values`` and its bootstrap 95 % CI.

    :func:`scipy.stats.bootstrap` (BCa, :data:`BOOT_RESAMPLES` resamples,
    ``default_rng(seed)``); percentile where BCa is not finite; with fewer than
    3 values, or all equal, the CI is the median itself (no spread).
    """
    from scipy import stats

    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return Ci(None, None, None)
    med = float(np.median(x))
    if x.size < 3 or np.all(x == x[0]):
        return Ci(med, med, med)
    for method in ("BCa", "percentile"):
        res = stats.bootstrap(
            (x,),
            np.median,
            confidence_level=0.95,
            n_resamples=BOOT_RESAMPLES,
            method=method,
            rng=np.random.default_rng(seed),
        )
        low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
        if math.isfinite(low) and math.isfinite(high):
            break
    return Ci(med, low, high)


def pareto_front(points: Sequence[tuple[float | None, float | None]]) -> list[int]:
    """Indices of the non-dominated points (both coordinates lower is better), in order.

    A point is dominated when another is no worse in both coordinates and
    better in one; a point with a None or non-finite coordinate is on no front;
    equal points are all on it.
    """
    ok = [
        i
        for i, (a, b) in enumerate(points)
        if a is not None and b is not None and math.isfinite(a) and math.isfinite(b)
    ]
    front = []
    for i in ok:
        a, b = points[i]
        if not any(
            points[j][0] <= a
            and points[j][1] <= b  # type: ignore[operator]
            and (points[j][0] < a or points[j][1] < b)
            for j in ok
        ):  # type: ignore[operator]
            front.append(i)
    return front


def summarize_setting(
    rows: Sequence[Mapping[str, Any]], ref: Sequence[Mapping[str, Any]], seed: int
) -> dict[str, Any]:
    """One setting's statistics over its ``rows``; paired against the reference's ``ref``.

    Energy ∫F_tdᵀF_td dt [N²·s] and IAE_pos [m·s] (docs/model.md §12) over the
    runs that reached their end; the bounds-held fraction over every run.
    """
    from uvms_opt.campaign.summary import paired

    failed = ("failed", "diverged")
    done = [r for r in rows if r["status"] not in failed]
    n = len(rows)
    out: dict[str, Any] = {
        "n": n,
        "failures": n - len(done),
        "statuses": {
            s: sum(r["status"] == s for r in rows) for s in sorted({r["status"] for r in rows})
        },
        "bounds_held": sum(bool(r["within_bounds"]) for r in rows) / n if n else None,
    }
    ra = {r["index"]: r for r in done}
    rb = {r["index"]: r for r in ref if r["status"] not in failed}
    common = sorted(ra.keys() & rb.keys())
    for j, k in enumerate(("energy", "iae_pos")):
        c = bootstrap_median([r[k] for r in done], seed + j)
        out[k] = {"median": c.median, "ci_low": c.low, "ci_high": c.high}
        out[f"{k}_minus_{REFERENCE}"] = paired(
            [ra[i][k] for i in common], [rb[i][k] for i in common], seed=seed + 10 + j
        )
    for k in ("max_thrust_demand", "max_torque_demand"):  # which bound a setting leaves
        vals = [r[k] for r in done if r[k] is not None and math.isfinite(r[k])]
        out[f"{k}_median"] = float(np.median(vals)) if vals else None
    messages = sorted({r["message"] for r in rows if r["status"] != "ok" and r["message"]})
    out["messages"] = messages[:3]
    return out


CHOICE_RULE = (
    "among the settings other than the reference whose demand stays within the bounds on "
    f">= {100 * BOUNDS_HELD:.0f} % of the runs: the least median energy of those with a median "
    "IAE_pos no worse than the reference's, else the least median IAE_pos"
)


def choose(entries: Sequence[Mapping[str, Any]]) -> str | None:
    """The setting :data:`CHOICE_RULE` picks (on training draws: the one to evaluate); or None."""
    held = [
        e for e in entries
        if e["label"] != REFERENCE and e["bounds_held"] is not None
        and e["bounds_held"] >= BOUNDS_HELD and e["energy_ratio"] is not None
        and e["iae_pos_ratio"] is not None
    ]  # fmt: skip
    tracking = [e for e in held if e["iae_pos_ratio"] <= 1.0]
    if tracking:
        return str(min(tracking, key=lambda e: e["energy_ratio"])["label"])
    if held:
        return str(min(held, key=lambda e: e["iae_pos_ratio"])["label"])
    return None


def build_record(
    scenario: str,
    seed: int,
    n_draws: int,
    settings: Sequence[Setting],
    changes: Mapping[str, Mapping[str, Any]],
    rows: Sequence[Mapping[str, Any]],
    command: str,
    notes: Sequence[str],
    meta: Mapping[str, Any],
) -> dict[str, Any]:
    """The data file's content: every setting's statistics, the front, the target."""
    by = {s.label: [r for r in rows if r["method"] == s.label] for s in settings}
    if REFERENCE not in by:
        raise ParameterError("settings", f"the reference {REFERENCE!r} must be among them")
    entries = []
    for k, s in enumerate(settings):
        entries.append(
            {
                "label": s.label,
                "planner": s.planner,
                "description": s.description,
                "settings": changes[s.label],
                **summarize_setting(by[s.label], by[REFERENCE], seed=1000 * seed + 20 * k),
            }
        )
    pts = [(e["energy"]["median"], e["iae_pos"]["median"]) for e in entries]
    front = pareto_front(pts)
    ref = entries[[e["label"] for e in entries].index(REFERENCE)]
    e_max = ENERGY_FACTOR * ref["energy"]["median"] if ref["energy"]["median"] is not None else None
    i_max = ref["iae_pos"]["median"]
    for i, e in enumerate(entries):
        e["on_front"] = i in front
        en, ia = pts[i]
        e["energy_ratio"] = (
            None if en is None or not ref["energy"]["median"] else en / ref["energy"]["median"]
        )
        e["iae_pos_ratio"] = None if ia is None or not i_max else ia / i_max
        e["in_target"] = bool(
            en is not None
            and ia is not None
            and e_max is not None
            and en <= e_max
            and ia <= i_max
            and e["bounds_held"] >= BOUNDS_HELD
        )
    ok_iae = [
        e
        for e in entries
        if e["iae_pos_ratio"] is not None
        and e["iae_pos_ratio"] <= 1.0
        and e["energy_ratio"] is not None
    ]
    best = min(ok_iae, key=lambda e: e["energy_ratio"]) if ok_iae else None
    least = min(
        (e for e in entries if e["energy_ratio"] is not None),
        key=lambda e: e["energy_ratio"],
        default=None,
    )
    return {
        "scenario": scenario,
        "command": command,
        "draws": {
            "seed": seed,
            "n": n_draws,
            "indices": f"0..{n_draws - 1}",
            "what": f"draws 0..{n_draws - 1} of "
            + (
                f"the evaluation campaign's seed {seed}"
                if seed in EVALUATION_SEEDS.values()
                else f"the training seed {seed} (not an evaluation seed)"
            )
            + " "
            "(docs/robustness.md), the same for every setting",
        },
        "controller": {"method": "proposed (IDC with the fuzzy term, the EKF)", **meta},
        "metrics": {
            "energy": "median of ∫F_tdᵀF_td dt [N²·s] (docs/model.md §12)",
            "iae_pos": "median IAE of the end-effector position [m·s]",
            "ci": f"bootstrap 95 % (BCa, {BOOT_RESAMPLES} resamples) of the median",
            "bounds_held": "fraction of the runs whose demand stayed within ±60 N / ±3 N·m",
        },
        "target": {
            "reference": REFERENCE,
            "energy_factor": ENERGY_FACTOR,
            "energy_max": e_max,
            "iae_pos_max": i_max,
            "bounds_held_min": BOUNDS_HELD,
            "met_by": [e["label"] for e in entries if e["in_target"]],
            "best_at_no_worse_iae_pos": None if best is None else best["label"],
            "least_energy": None if least is None else least["label"],
        },
        # on training draws, the setting to evaluate; none is chosen on evaluation draws
        "choice": None
        if seed in EVALUATION_SEEDS.values()
        else {"rule": CHOICE_RULE, "chosen": choose(entries)},
        "pareto_front": [entries[i]["label"] for i in front],
        "notes": list(notes),
        "settings": entries,
    }


# ---------------------------------------------------------------------------- the figure
def figure(record: Mapping[str, Any], path: Path) -> Path:
    """Energy against IAE_pos: each setting with its CIs, the front, the target region."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    colors = {
        "pinv": "tab:gray",
        "c1": "tab:blue",
        "c2": "tab:red",
        "hqp": "tab:green",
        "trajopt": "tab:purple",
        "rhc": "tab:orange",
    }
    fig, ax = plt.subplots(figsize=(9, 6.5))
    t = record["target"]
    es = [e for e in record["settings"] if e["energy"]["median"] is not None]
    if t["energy_max"] is not None and t["iae_pos_max"] is not None:
        ax.add_patch(
            Rectangle(
                (0, 0),
                t["iae_pos_max"],
                t["energy_max"],
                color="tab:red",
                alpha=0.08,
                zorder=0,
                label=f"target: energy ≤ {ENERGY_FACTOR:g}×c2, IAE_pos ≤ c2",
            )
        )
    seen: set[str] = set()
    for e in es:
        x, y = e["iae_pos"]["median"], e["energy"]["median"]
        xerr = [[x - e["iae_pos"]["ci_low"]], [e["iae_pos"]["ci_high"] - x]]
        yerr = [[y - e["energy"]["ci_low"]], [e["energy"]["ci_high"] - y]]
        c = colors.get(e["planner"], "black")
        ref = e["label"] == REFERENCE
        ax.errorbar(
            x,
            y,
            xerr=xerr,
            yerr=yerr,
            fmt="*" if ref else "o",
            ms=14 if ref else 6,
            color=c,
            ecolor=c,
            elinewidth=0.8,
            capsize=2,
            zorder=3,
            label=None if e["planner"] in seen else e["planner"],
        )
        seen.add(e["planner"])
        ax.annotate(
            e["label"].replace("proposed_", ""),
            (x, y),
            textcoords="offset points",
            xytext=(4, 3),
            fontsize=6.5,
        )
    front = sorted((e for e in es if e["on_front"]), key=lambda e: e["iae_pos"]["median"])
    if front:
        ax.step(
            [e["iae_pos"]["median"] for e in front],
            [e["energy"]["median"] for e in front],
            where="post",
            color="black",
            lw=1.0,
            ls="--",
            zorder=2,
            label="Pareto front",
        )
    xs = [e["iae_pos"]["median"] for e in es]
    ys = [e["energy"]["median"] for e in es]
    if xs:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(min(xs) / 1.3, max(xs) * 1.3)
        lo = min(min(ys), t["energy_max"] or min(ys))
        ax.set_ylim(lo / 1.3, max(ys) * 1.3)
    d = record["draws"]
    ax.set_xlabel("median IAE_pos [m·s] (bootstrap 95 % CI)")
    ax.set_ylabel("median energy ∫F_tdᵀF_td dt [N²·s] (bootstrap 95 % CI)")
    ax.set_title(
        f"{record['scenario']}: energy vs IAE_pos, proposed controller; "
        f"{d['n']} evaluation draws (seed {d['seed']})",
        fontsize=10,
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    import io

    from uvms_opt.io import atomic_write_bytes

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=130)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path


# ------------------------------------------------------------------------------- running
def _rel(path: Path) -> str:
    """``path`` relative to the repository when inside it (the data must not name this machine)."""
    try:
        return str(Path(path).resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def sweep(
    scenario_name: str,
    seed: int | None,
    n_draws: int,
    chunk: int,
    workers: int,
    campaigns: Path,
    data: Path,
    figures: Path,
    tuning: Path,
    only: str | None,
    command: str,
) -> dict[str, Any]:
    from uvms_opt.campaign import LocalExecutor, run_campaign
    from uvms_opt.io import atomic_write_json
    from uvms_opt.sim import PLANNERS, load

    if seed is None:
        if scenario_name not in EVALUATION_SEEDS:
            raise ParameterError(
                "seed",
                f"needed for a scenario other than {list(EVALUATION_SEEDS)}"
                f" (the evaluation seeds {EVALUATION_SEEDS}), got {scenario_name!r}",
            )
        seed = EVALUATION_SEEDS[scenario_name]
    sc = load(scenario_name)
    controller = controller_setting(tuning)
    settings, notes = default_settings("rhc" in PLANNERS)
    settings = select(settings, only)
    changes = {s.label: changes_of(s, controller) for s in settings}
    labels = [s.label for s in settings]
    name = Path(scenario_name).stem if Path(scenario_name).is_file() else scenario_name
    out = campaigns / f"pareto_{name}"
    meta = {"tuning": _rel(tuning), "entry": CONTROLLER_ENTRY, "changes": controller}
    steps = [*range(chunk, n_draws, chunk), n_draws] if chunk else [n_draws]
    ex = LocalExecutor(workers)
    record: dict[str, Any] = {}
    try:
        for n in steps:
            t0 = time.perf_counter()
            print(
                f"# pareto {name}: {len(labels)} settings × draws 0..{n - 1} (seed {seed})",
                flush=True,
            )
            res = run_campaign(
                sc,
                labels,
                n,
                ex,
                out,
                progress=True,
                seed=seed,
                settings=changes,
                pairs=[],
                figures=False,
            )
            record = build_record(name, seed, n, settings, changes, res.rows, command, notes, meta)
            record["campaign"] = {
                "out": str(out),
                "runs_done_now": res.n_run,
                "runs_found": res.n_skipped,
                "wall_s_now": round(time.perf_counter() - t0, 1),
                "workers": workers,
            }
            atomic_write_json(data / f"pareto_{name}.json", record)
            figure(record, figures / f"pareto_{name}.png")
            print(
                f"# wrote {data}/pareto_{name}.json, {figures}/pareto_{name}.png "
                f"({res.n_run} runs now, {res.n_skipped} found)",
                flush=True,
            )
    finally:
        ex.close()
    return record


# ------------------------------------------------------------- where the torque bound goes
PARTS = ("plan", "feedforward", "feedback", "end_effector", "idc", "fuzzy")
"""The parts of the joint-torque demand :func:`torque_peaks` reports, in N·m (docs/pareto.md)."""


def demand_parts(method: Any, result: Any) -> dict[str, np.ndarray]:
    """The demand ``B⁺ u_c`` of a proposed-controller run split into its parts, (N, 5+n) each.

    ``u_c = M ζ̇_d + n − M (k2 ė + k1 e) − Jᵀ f_E(e_E) − δ̂ − u_fuzzy`` at the estimated
    state (the nominal model without the payload, still water: law (20) with the
    end-effector term, IDC and the fuzzy term): ``feedforward`` the first two terms,
    ``feedback`` the joint-space one, ``end_effector``, ``idc`` (−δ̂), ``fuzzy``
    (−u_fuzzy). ``plan`` is not a part of the sum: it is the plan's predicted
    ``B⁺(M*ζ̇_d + n*)`` on the planned state, what a bound in the plan can hold: a
    trajopt plan's own ``predicted_effort`` (its declared payload and current), else
    the scenario's payload in still water. ``residual``: u_c less the sum of the
    parts (≈ 0).
    """
    from uvms_opt.model.uvms import UVMSModel

    model, ctrl = method.model, method.controller
    gains = ctrl.gains
    plan = method.source.offline_plan()
    b_pinv = model.thrusters.B_pinv
    payload = (method.scenario.plant.payload_mass, method.scenario.plant.payload_net_weight)
    plan_model = getattr(method.source.planner, "plan_model", None) or UVMSModel(
        model.params.with_payload(*payload), model.options
    )
    n = result.time.shape[0]
    out = {k: np.zeros((n, b_pinv.shape[0])) for k in (*PARTS, "residual")}
    for k in range(n):
        xi, zeta = result.xi_hat[k], result.zeta_hat[k]
        M = model.mass_matrix(xi)
        _, _, jac = model.pose_and_jacobian(xi)
        parts = {
            "feedforward": M @ plan.zeta_dot[k] + model.bias_forces(xi, zeta),
            "feedback": -M @ (gains.k2 * (zeta - result.zeta_d[k]) + gains.k1 * result.e[k]),
            "end_effector": -jac.T @ ctrl.end_effector_force(M, jac, result.e_E[k]),
            "idc": -result.delta_hat[k],
            "fuzzy": result.u_c[k] - result.u[k],
        }
        for name, v in parts.items():
            out[name][k] = b_pinv @ v
        out["residual"][k] = b_pinv @ (result.u_c[k] - sum(parts.values()))
    predicted = getattr(plan, "predicted_effort", None)
    if predicted is not None and predicted.shape == out["plan"].shape:
        out["plan"][:] = predicted
        return out
    for k in range(n):
        pk = plan_model.mass_matrix(plan.xi[k]) @ plan.zeta_dot[k]
        out["plan"][k] = b_pinv @ (pk + plan_model.bias_forces(plan.xi[k], plan.zeta[k]))
    return out


def torque_peaks(
    runs: Path, only: str | None, noise: bool = True, current: bool = True
) -> list[dict[str, Any]]:
    """Each run file of a campaign re-simulated: its joint-torque demand's peak and parts there.

    ``runs`` is a campaign's ``runs`` folder (:func:`uvms_opt.campaign.run_campaign`; each
    record repeats exactly); ``only`` keeps those methods (comma-separated labels);
    ``noise`` False re-simulates with the sensors' noise off (their offsets kept),
    ``current`` False with the current off (``plant.current_scale`` 0).
    Per run: the joint, the time [s] and the demand [N·m] of the largest |τ_m| demand,
    the parts of :func:`demand_parts` there, and the largest excess of the demand over the
    plan's predicted torque (``demand − plan`` on that joint after the first second).
    """
    import copy

    from uvms_opt.campaign.settings import method_of
    from uvms_opt.io import read_json
    from uvms_opt.sim import build_method
    from uvms_opt.sim.compare import parse_method
    from uvms_opt.sim.scenario import Scenario

    keep = None if only is None else {s.strip() for s in only.split(",") if s.strip()}
    out = []
    for path in sorted(Path(runs).glob("*.json")):
        record = read_json(path, "run")
        if keep is not None and record["method"] not in keep:
            continue
        table = copy.deepcopy(record["scenario"])
        if not noise:
            sensors = table.setdefault("sensors", {})
            for key in ("position_sigma", "attitude_sigma_deg", "joint_sigma_deg"):
                sensors[key] = 0.0
        if not current:
            table.setdefault("plant", {})["current_scale"] = 0.0
        controller, planner, allocator = parse_method(method_of(record["method"]))
        method = build_method(Scenario.from_table(table), planner, controller, allocator)
        result = method.run()
        parts = demand_parts(method, result)
        n_t = result.f_demand.shape[1] - (result.xi.shape[1] - 6)
        tau = result.f_demand[:, n_t:]
        k, j = np.unravel_index(int(np.abs(tau).argmax()), tau.shape)
        settled = result.time > 1.0
        excess = (tau[:, j] - parts["plan"][:, n_t + j]) * np.sign(tau[k, j])
        out.append({
            "index": record["draw"]["index"], "method": record["method"],
            "joint": f"q{j + 1}", "t": float(result.time[k]), "duration": float(result.time[-1]),
            "demand": float(tau[k, j]),
            **{p: float(parts[p][k, n_t + j]) for p in PARTS},
            "residual": float(np.abs(parts["residual"]).max()),
            "max_excess_over_plan": float(excess[settled].max()),
        })  # fmt: skip
    return out


def peaks_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """:func:`torque_peaks`' rows as a Markdown table, then each method's medians."""
    head = ["draw", "method", "joint", "t [s]", "demand", *PARTS, "max excess over plan"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [str(r["index"]), f"`{r['method']}`", r["joint"], f"{r['t']:.2f}",
                 f"{r['demand']:+.3f}", *(f"{r[p]:+.3f}" for p in PARTS),
                 f"{r['max_excess_over_plan']:.3f}"]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    for m in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == m]
        late = sum(r["t"] >= 0.95 * r["duration"] for r in mine)
        early = sum(r["t"] < 3.0 for r in mine)
        med = {k: float(np.median([r[k] for r in mine]))
               for k in ("demand", "plan", "max_excess_over_plan")}  # fmt: skip
        lines.append(
            f"\n`{m}`: {len(mine)} runs; peak in the first 3 s {early}, in the last 5 % {late}; "
            f"median peak {med['demand']:.3f} N·m, plan there {med['plan']:.3f}, "
            f"largest excess over the plan {med['max_excess_over_plan']:.3f} (median), "
            f"{max(r['max_excess_over_plan'] for r in mine):.3f} (max); "
            f"largest |residual| {max(r['residual'] for r in mine):.1e}"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """The command; exit 0, or 2 (bad input)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="line", help="line, circle or a scenario file")
    ap.add_argument(
        "--seed",
        type=int,
        default=None,
        help=f"the draws' seed (default the evaluation seed: {EVALUATION_SEEDS})",
    )
    ap.add_argument("--draws", type=int, default=200, help="evaluation draws 0..N-1")
    ap.add_argument("--chunk", type=int, default=0, help="draws per step (0: all at once)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--campaigns", type=Path, default=Path("out/campaigns"))
    ap.add_argument("--data", type=Path, default=ROOT / "docs/data")
    ap.add_argument("--figures", type=Path, default=ROOT / "docs/figures")
    ap.add_argument(
        "--tuning",
        type=Path,
        default=ROOT / "docs/data/tuning/line_eval.json",
        help="settings file whose proposed_c1 entry every setting runs under",
    )
    ap.add_argument("--only", help="comma-separated labels (proposed_c2 always kept)")
    ap.add_argument("--table", type=Path, metavar="JSON", help="print the table of a data file")
    ap.add_argument(
        "--peaks",
        type=Path,
        metavar="RUNS",
        help="re-simulate a campaign's runs folder: each run's joint-torque peak and its parts",
    )
    ap.add_argument("--no-noise", action="store_true", help="--peaks with the sensors' noise off")
    ap.add_argument("--no-current", action="store_true", help="--peaks with the current off")
    args = ap.parse_args(argv)
    try:
        if args.peaks:
            rows = torque_peaks(args.peaks, args.only, not args.no_noise, not args.no_current)
            print(peaks_table(rows))
            return 0
        if args.table:
            from uvms_opt.doc_tables.pareto import render_pareto
            from uvms_opt.io import read_json

            print(render_pareto(read_json(args.table, "table")))
            return 0
        if not 1 <= args.draws <= 10_000:
            raise ParameterError("draws", f"must be in [1, 10000], got {args.draws}")
        if not 0 <= args.chunk <= args.draws:
            raise ParameterError("chunk", f"must be in [0, --draws], got {args.chunk}")
        command = "python analysis/pareto.py " + " ".join(
            shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:])
        )
        sweep(
            args.scenario,
            args.seed,
            args.draws,
            args.chunk,
            args.workers,
            args.campaigns,
            args.data,
            args.figures,
            args.tuning,
            args.only,
            command.strip(),
        )
    except UvmsError as exc:
        print(f"pareto: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
