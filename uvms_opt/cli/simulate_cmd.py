"""``uvms-opt simulate``: one method on one scenario; the time series and the metrics."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from .common import REGISTRIES_HELP, HelpFormatter, output_folder

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "simulate",
        help="run one method on a scenario (docs/model.md §11)",
        description="Assemble one method from named parts (planner, controller, estimator,\n"
        "allocator), run it on the scenario's true plant and write its time series\n"
        "(<scenario>_<method>.parquet) and its record (.json).",
        epilog=REGISTRIES_HELP,
        formatter_class=HelpFormatter,
    )
    p.add_argument(
        "--scenario", default="line",
        help="line, circle, tight, fault, a scenario TOML path, or a saved run's JSON "
        "(repeats it exactly)",
    )  # fmt: skip
    for option, default in (("planner", "c1"), ("controller", "proposed"),
                            ("allocator", "pinv"), ("estimator", "ekf")):  # fmt: skip
        p.add_argument(
            f"--{option}",
            help=f"one of the {option}s below (default {default}, or the saved run's)",
        )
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
    out = output_folder(args.out)  # before anything is computed
    from ..sim import build_method, load, metrics
    from ..sim.storage import save_run

    scenario = load(args.scenario)  # validated before anything is written
    saved = _saved_components(args.scenario)
    method = build_method(
        scenario,
        args.planner or saved.get("planner", "c1"),
        args.controller or saved.get("controller", "proposed"),
        args.allocator or saved.get("allocator", "pinv"),
        args.estimator or saved.get("estimator", "ekf"),
    )
    name = method.name
    output_folder(out, files=(f"{scenario.name}_{name}.parquet", f"{scenario.name}_{name}.json"))
    print(f"simulating {scenario.name}: {name} (seed {scenario.seed}) ...", flush=True)

    def tick(frac: float) -> None:
        print(f"  {100 * frac:3.0f} %", flush=True)

    result = method.run(progress=tick)
    pq, js = save_run(result, out)
    m = metrics(result)
    print(
        f"{name}: {result.status}{' (' + result.message + ')' if result.message else ''}; "
        f"IAE_pos {m['iae_pos']:.4f} m·s, IAE_ori {m['iae_ori']:.4f} rad·s, "
        f"energy {m['energy']:.4g} N²·s, wall {m['wall_s']:.2f} s for {m['sim_s']:.1f} s"
    )
    print(f"wrote {pq}, {js}")
    return 0 if result.ok else 1
