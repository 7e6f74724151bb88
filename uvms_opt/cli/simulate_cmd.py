"""``uvms-opt simulate``: one method on one scenario; the time series and the metrics."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from .common import (
    EXIT_STATUS_HELP,
    REGISTRIES_HELP,
    HelpFormatter,
    output_folder,
    progress_line,
)

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "simulate",
        help="run one method on a scenario (docs/model.md §11)",
        description="Assemble one method from named parts (planner, controller, estimator,\n"
        "allocator), run it on the scenario's true plant and write its time series\n"
        "(<scenario>_<method>.parquet) and its record (.json).",
        epilog=f"{REGISTRIES_HELP}\n\n{EXIT_STATUS_HELP}",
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
    p.add_argument(
        "--out", required=True, metavar="DIR",
        help="output folder, written as one set (replaced whole when complete)",
    )  # fmt: skip
    p.set_defaults(run=run)


def _saved_components(path: str) -> dict[str, str]:
    """The components recorded in a saved run's JSON (empty for a scenario file)."""
    p = Path(path)
    if p.suffix != ".json" or not p.is_file():
        return {}
    try:
        rec = json.loads(p.read_text())
    except (OSError, ValueError):  # unreadable, not UTF-8, not JSON: load() says why
        return {}
    comp = rec.get("components") if isinstance(rec, dict) else None
    return {k: str(v) for k, v in comp.items()} if isinstance(comp, dict) else {}


def run(args: argparse.Namespace) -> int:
    """Simulate, then write ``<scenario>_<method>.parquet`` and ``.json`` into ``--out``."""
    out = output_folder(args.out, command=args.command_line)  # before anything is computed
    from ..control.config import CONTROLLERS
    from ..exceptions import ParameterError
    from ..sim import ALLOCATORS, ESTIMATORS, PLANNERS, build_method, load, method_name, metrics
    from ..sim.storage import run_files, save_run

    scenario = load(args.scenario)  # validated before anything is written
    saved = _saved_components(args.scenario)
    given = {"planner": args.planner, "controller": args.controller,
             "allocator": args.allocator, "estimator": args.estimator}  # fmt: skip
    defaults = {"planner": "c1", "controller": "proposed", "allocator": "pinv", "estimator": "ekf"}
    registries: dict[str, Any] = {"planner": PLANNERS, "controller": CONTROLLERS,
                                  "allocator": ALLOCATORS, "estimator": ESTIMATORS}  # fmt: skip
    parts = {}
    for kind, registry in registries.items():
        if given[kind] is None and kind in saved and saved[kind] not in registry:
            raise ParameterError(
                kind, f"the recorded run's {kind} {saved[kind]!r} was an object built in "
                f"Python, which a record cannot hold: repeat it from Python with "
                f"simulate(load(record), {kind}=<the object>), or choose a --{kind} of "
                f"{list(registry)}",
            )  # fmt: skip
        chosen = given[kind] if given[kind] is not None else saved.get(kind, defaults[kind])
        parts[kind] = registry.check(chosen)  # an empty --planner '' is refused, not c1
    name = method_name(parts["controller"], parts["planner"], parts["allocator"])
    out.expect(run_files(scenario, name))  # every output name checked before the work
    method = build_method(
        scenario, parts["planner"], parts["controller"], parts["allocator"], parts["estimator"]
    )
    progress_line(f"simulating {scenario.name}: {name} (seed {scenario.seed}) ...")

    def tick(frac: float) -> None:
        print(f"  {100 * frac:3.0f} %", flush=True)

    result = method.run(progress=tick)
    with out:  # staged, then put in place as one set
        pq, js = (out.final(p) for p in save_run(result, out.root))
    m = metrics(result)
    print(
        f"{name}: {result.status}{' (' + result.message + ')' if result.message else ''}; "
        f"IAE_pos {m['iae_pos']:.4f} m·s, IAE_ori {m['iae_ori']:.4f} rad·s, "
        f"energy {m['energy']:.4g} N²·s, wall {m['wall_s']:.2f} s for {m['sim_s']:.1f} s"
    )
    print(f"wrote {pq}, {js} (manifest.json)")
    return 0 if result.ok else 1
