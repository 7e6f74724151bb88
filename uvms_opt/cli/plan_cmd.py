"""``uvms-opt plan``: run a planner on a scenario and write the plan and its figure."""

from __future__ import annotations

import argparse
import io
from dataclasses import replace
from typing import Any

import numpy as np

from .common import (
    EXIT_STATUS_HELP,
    PLANNERS_HELP,
    TRAJECTORIES_HELP,
    HelpFormatter,
    output_folder,
    progress_line,
)

__all__ = ["add_parser", "run"]

_FILES = ("plan.csv", "plan.json", "plan.png")


def add_parser(sub: Any) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "plan",
        help="plan the end-effector trajectory (closed form or HQP, docs/model.md §8)",
        description="Plan on the planned state, before any run. The closed forms plan\n"
        "exactly what `uvms-opt simulate` follows. hqp plans a step per period from its\n"
        "own planned state, as in `simulate`, but with no disturbance estimate (in a run\n"
        "each step takes the controller's latest). A plan is ok, degraded (an hqp step\n"
        "relaxed, widened, infeasible or failed: counts in plan.json) or diverged.",
        epilog=f"{PLANNERS_HELP}\n\n{TRAJECTORIES_HELP}\n\n{EXIT_STATUS_HELP}",
        formatter_class=HelpFormatter,
    )
    p.add_argument(
        "--scenario", default="line",
        help="line, circle, tight, fault, or a scenario TOML path (its duration is the horizon)",
    )  # fmt: skip
    p.add_argument("--planner", default="c1", help="a planner name (listed below; default c1)")
    p.add_argument(
        "--out", required=True, metavar="DIR",
        help="output folder, written as one set (replaced whole when complete)",
    )  # fmt: skip
    p.set_defaults(run=run)


def _csv(columns: dict[str, np.ndarray]) -> str:
    buf = io.StringIO()
    np.savetxt(buf, np.column_stack(list(columns.values())), delimiter=",", fmt="%.9g",
               header=",".join(columns), comments="")  # fmt: skip
    return buf.getvalue()


def run(args: argparse.Namespace) -> int:
    """Plan, then write ``plan.csv``, ``plan.json`` and ``plan.png`` into ``--out``."""
    out = output_folder(args.out, _FILES, args.command_line)  # before anything is computed
    from .. import __version__
    from ..io import atomic_write_bytes, atomic_write_json, atomic_write_text
    from ..planning.figures import plan_figure_png
    from ..sim import load, nominal_model
    from ..sim.components import PLANNERS, build_reference

    PLANNERS.check(args.planner)
    scenario = load(args.scenario)  # validated before anything is written
    model = nominal_model(scenario)  # the scenario's parameter file, if it names one
    xi0 = model.initial_state()[0]
    plans = {}
    for name in dict.fromkeys((args.planner, "c1", "c2")):
        progress_line(f"planning {scenario.name} with {name} ...")
        plans[name] = build_reference(name, model, scenario, xi0).offline_plan()
    plan = plans[args.planner]
    variant = "c1" if args.planner in ("hqp", "trajopt") else args.planner
    config = replace(scenario.planner, variant=variant).to_record()
    summary: dict[str, Any] = {
        "uvms_opt": __version__,
        "scenario": scenario.name,
        "planner": args.planner,
        "plan": plan.summary(),
        "c1_vs_c2": {
            key: (plans["c1"].integrals()[key] - plans["c2"].integrals()[key])
            / plans["c2"].integrals()[key]
            for key in ("int_zeta_sq", "int_zeta_dot_sq")
        },
        "config": config,
    }
    if args.planner == "hqp":
        summary["hqp"] = dict(scenario.table.get("planner", {}).get("hqp", {}))
    png = plan_figure_png(plans, f"{scenario.name}: planned vehicle and joint motion")
    with out:  # staged, then put in place as one set
        atomic_write_text(out.path("plan.csv"), _csv(plan.columns()))
        atomic_write_json(out.path("plan.json"), summary)
        atomic_write_bytes(out.path("plan.png"), png)
    s = plan.summary()
    why = f" ({plan.message})" if plan.message else ""
    print(
        f"{args.planner}: {plan.status}{why}; "
        f"max |e_pos| {s['max_error_position_m'] * 1e3:.3f} mm, "
        f"int ||zeta||^2 {s['int_zeta_sq']:.4f}, int ||zeta_dot||^2 {s['int_zeta_dot_sq']:.4f}"
    )
    t = out.target
    print(f"wrote {t / 'plan.csv'}, {t / 'plan.json'}, {t / 'plan.png'} (manifest.json)")
    return 0 if plan.ok else 1
