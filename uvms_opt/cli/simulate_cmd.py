"""``uvms-opt simulate``: one method on one scenario; the time series and the metrics."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ..sim import load, metrics, simulate
from ..sim.harness import method_name
from ..sim.storage import save_run

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> None:
    """Register the subcommand."""
    p = sub.add_parser("simulate", help="run one method on a scenario (SPEC §9)")
    p.add_argument(
        "--scenario", default="line",
        help="line, circle, a scenario TOML path, or a saved run's JSON (repeats it exactly)",
    )  # fmt: skip
    p.add_argument("--planner", help="c1, c2 or pinv (default c1, or the saved run's)")
    p.add_argument("--controller", help="proposed, idc, ctc, hinf_ekf (default proposed)")
    p.add_argument("--allocator", help="pinv (default)")
    p.add_argument("--estimator", help="ekf (default) or exact")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.set_defaults(run=run)


def _saved_components(path: str) -> dict[str, str]:
    """The components recorded in a saved run's JSON (empty for a scenario file)."""
    p = Path(path)
    if p.suffix != ".json" or not p.is_file():
        return {}
    try:
        rec = json.loads(p.read_text())
    except (OSError, json.JSONDecodeError):
        return {}
    comp = rec.get("components") if isinstance(rec, dict) else None
    return {k: str(v) for k, v in comp.items()} if isinstance(comp, dict) else {}


def run(args: argparse.Namespace) -> int:
    """Simulate, then write ``<scenario>_<method>.parquet`` and ``.json`` into ``--out``."""
    scenario = load(args.scenario)  # validated before anything is written
    saved = _saved_components(args.scenario)
    planner = args.planner or saved.get("planner", "c1")
    controller = args.controller or saved.get("controller", "proposed")
    allocator = args.allocator or saved.get("allocator", "pinv")
    estimator = args.estimator or saved.get("estimator", "ekf")
    name = method_name(controller, planner, allocator)
    print(f"simulating {scenario.name}: {name} (seed {scenario.seed}) ...", flush=True)

    def tick(frac: float) -> None:
        print(f"  {100 * frac:3.0f} %", flush=True)

    result = simulate(scenario, planner, controller, allocator, estimator, progress=tick)
    pq, js = save_run(result, args.out)
    m = metrics(result)
    print(
        f"{name}: {result.status}{' (' + result.message + ')' if result.message else ''}; "
        f"IAE_pos {m['iae_pos']:.4f} m·s, IAE_ori {m['iae_ori']:.4f} rad·s, "
        f"energy {m['energy']:.4g} N²·s, wall {m['wall_s']:.2f} s for {m['sim_s']:.1f} s"
    )
    print(f"wrote {pq}, {js}")
    return 0 if result.ok else 1
