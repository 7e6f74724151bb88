"""``uvms-opt plan``: run the paper's planner and write the plan and its figure."""

from __future__ import annotations

import argparse
import io
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..io import atomic_write_bytes, atomic_write_json, atomic_write_text
from ..model import load_model
from ..planning import PlannerConfig, build_planner, load_scenario
from ..planning.figures import plan_figure_png

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> None:
    """Register the subcommand."""
    p = sub.add_parser("plan", help="plan the end-effector trajectory (closed form, SPEC §6)")
    p.add_argument("--scenario", default="line", help="line, circle or a scenario TOML path")
    p.add_argument("--planner", default="c1", help="c1 (proposed), c2 (comparative) or pinv")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.set_defaults(run=run)


def _csv(columns: dict[str, np.ndarray]) -> str:
    buf = io.StringIO()
    np.savetxt(buf, np.column_stack(list(columns.values())), delimiter=",", fmt="%.9g",
               header=",".join(columns), comments="")  # fmt: skip
    return buf.getvalue()


def run(args: argparse.Namespace) -> int:
    """Plan, then write ``plan.csv``, ``plan.json`` and ``plan.png`` into ``--out``."""
    scenario = load_scenario(args.scenario)
    config = PlannerConfig.from_scenario(scenario, variant=args.planner)
    model = load_model(scenario.get("model"))  # the scenario's parameter file, if it names one
    plans = {}
    for variant in dict.fromkeys((config.variant, "c1", "c2")):
        cfg = PlannerConfig.from_scenario(scenario, variant=variant)
        print(f"planning {scenario.get('name', args.scenario)} with {variant} ...", flush=True)
        plans[variant] = build_planner(model, cfg).run()
    plan = plans[config.variant]
    name = str(scenario.get("name", Path(str(args.scenario)).stem))
    summary: dict[str, Any] = {
        "uvms_opt": __version__,
        "scenario": name,
        "planner": config.variant,
        "plan": plan.summary(),
        "c1_vs_c2": {
            key: (plans["c1"].integrals()[key] - plans["c2"].integrals()[key])
            / plans["c2"].integrals()[key]
            for key in ("int_zeta_sq", "int_zeta_dot_sq")
        },
        "config": config.to_record(),
    }  # fmt: skip
    png = plan_figure_png(plans, f"{name}: planned vehicle and joint motion")
    out = Path(args.out)
    atomic_write_text(out / "plan.csv", _csv(plan.columns()))
    atomic_write_json(out / "plan.json", summary)
    atomic_write_bytes(out / "plan.png", png)
    s = plan.summary()
    print(
        f"{config.variant}: {plan.status}; max |e_pos| {s['max_error_position_m'] * 1e3:.3f} mm, "
        f"int ||zeta||^2 {s['int_zeta_sq']:.4f}, int ||zeta_dot||^2 {s['int_zeta_dot_sq']:.4f}"
    )
    print(f"wrote {out / 'plan.csv'}, {out / 'plan.json'}, {out / 'plan.png'}")
    return 0 if plan.ok else 1
