"""A campaign's speed: 1 against 2 workers, locally and on dask, and its own overhead.

Run: ``python benchmarks/bench_campaign.py [--draws 16] [--method proposed_c1]
[--scenario line] [--save]``; ``--quick`` is a smoke test (4 draws of 3 s, not
saved). With ``--save`` it writes ``benchmarks/results/campaign.{json,md}``
(docs/benchmarks.md, "Campaign speed", is generated from the JSON).

The same campaign (``--draws`` draws × ``--method``, seed 1, the default
draws) runs on four executors: ``LocalExecutor(1)``, ``LocalExecutor(2)``
(spawned processes), and dask ``local:1``, ``local:2`` (a ``LocalCluster``
of single-threaded workers). The kernels are compiled first (one short run
in this process fills numba's cache); each executor is then started and
warmed — one short run on every worker (``warm_up``: pinned to each dask
worker, so that none is left cold), which imports the package and loads the
kernels — before the campaign is timed, without its figures (a
fixed cost drawn in this process after the runs, timed with the overhead
below). Reported per executor:
the start-up (start + warm-up), the campaign's wall time, and the speed-up
of 2 workers over 1 with and without the start-up. Target (issue 16): ≥ 1.7×.

The overhead: the campaign once more in this process (``SerialExecutor``),
each part of the runner timed by wrapping the functions it calls — drawing,
validating each draw's scenario, the runs (``run_task``), writing the run
files, the rows, the table, the statistics, the summary files, the figures —
and "other" the rest of the wall time. Overhead = wall − runs, as a fraction
of the runs' time. Target (issue 16): < 5 %.

The machine is shared: the load average before and after is recorded.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from uvms_opt.bench import machine_info, save_record

ROOT = Path(__file__).resolve().parents[1]
TARGET_SPEEDUP = 1.7
TARGET_OVERHEAD = 0.05
SEED = 1
EXECUTORS = (("local", 1), ("local", 2), ("dask", 1), ("dask", 2))


def _scenario(name: str, duration: float | None) -> Any:
    from uvms_opt.sim import load

    return load(name, {"duration": duration} if duration else None)


def _warm_tasks(scenario: Any, method: str, n: int) -> list[dict[str, Any]]:
    """``n`` runs of 0.5 s of ``scenario`` (imports, kernels, the method's warm-up)."""
    from uvms_opt.planning.config import merge_scenario

    table = merge_scenario(scenario.table, {"duration": 0.5})
    return [{"index": -1 - i, "method": method, "table": table} for i in range(n)]


def _executor(kind: str, workers: int) -> Any:
    from uvms_opt.campaign import DaskExecutor, LocalExecutor

    return LocalExecutor(workers) if kind == "local" else DaskExecutor(f"local:{workers}")


def time_executor(
    kind: str, workers: int, scenario: Any, method: str, draws: int, out: Path
) -> dict[str, Any]:
    """Start, warm and run the campaign on one executor: its times [s]."""
    from uvms_opt.campaign import run_campaign, run_task

    t0 = time.perf_counter()
    ex = _executor(kind, workers)
    try:
        for outcome in ex.warm_up(run_task, _warm_tasks(scenario, method, 1)[0]):
            if outcome["status"] == "failed":
                raise RuntimeError(f"warm-up run failed: {outcome['message']}")
        t1 = time.perf_counter()
        result = run_campaign(
            scenario, [method], draws, executor=ex, out=out, seed=SEED, figures=False
        )
        t2 = time.perf_counter()
    finally:
        ex.close()
    runs = [r["wall_s"] for r in result.rows]
    return {
        "executor": f"{kind}:{workers}",
        "workers": workers,
        "startup_s": t1 - t0,
        "campaign_s": t2 - t1,
        "total_s": t2 - t0,
        "runs": len(runs),
        "failed": result.n_failed,
        "runs_wall_s_sum": float(sum(runs)),
    }


class _Timers:
    """Accumulated wall time per part; calls inside a run are not counted twice."""

    def __init__(self) -> None:
        self.s: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self.inside_run = False

    def wrap(self, part: str, fn: Callable[..., Any], run: bool = False) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            if self.inside_run:
                return fn(*args, **kwargs)
            t = time.perf_counter()
            self.inside_run = run
            try:
                return fn(*args, **kwargs)
            finally:
                self.inside_run = False
                self.s[part] += time.perf_counter() - t
                self.calls[part] += 1

        return timed


@contextlib.contextmanager
def _patched(timers: _Timers) -> Iterator[None]:
    """The runner's collaborators wrapped by ``timers`` (those this version has)."""
    from uvms_opt.campaign import figures, runner, summary
    from uvms_opt.sim.scenario import Scenario

    patches: list[tuple[Any, str, Any]] = []

    def patch(obj: Any, name: str, part: str, run: bool = False) -> None:
        if hasattr(obj, name):
            old = obj.__dict__[name] if isinstance(obj, type) else getattr(obj, name)
            fn = getattr(obj, name)
            new = timers.wrap(part, fn, run)
            setattr(obj, name, staticmethod(new) if isinstance(obj, type) else new)
            patches.append((obj, name, old))

    patch(runner, "run_task", "runs", run=True)
    patch(runner, "draws", "drawing")
    patch(runner, "merge_scenario", "validating")
    patch(Scenario, "from_table", "validating")
    patch(runner, "atomic_write_json", "writing run files")
    patch(runner, "make_row", "rows")
    patch(runner, "arrow_table", "table")
    patch(runner, "write_table", "table")
    patch(summary, "summarize", "statistics (bootstrap, Wilcoxon)")
    patch(summary, "atomic_write_json", "summary files")
    patch(summary, "atomic_write_text", "summary files")
    patch(figures, "write_figures", "figures")
    try:
        yield
    finally:
        for obj, name, old in reversed(patches):
            setattr(obj, name, old)


def time_overhead(scenario: Any, method: str, draws: int, out: Path) -> dict[str, Any]:
    """The campaign in this process with each part timed: parts [s], runs, overhead."""
    from uvms_opt.campaign import SerialExecutor, run_campaign

    timers = _Timers()
    with _patched(timers):
        t0 = time.perf_counter()
        run_campaign(scenario, [method], draws, executor=SerialExecutor(), out=out, seed=SEED)
        wall = time.perf_counter() - t0
    parts = dict(timers.s)
    runs = parts.pop("runs", 0.0)
    parts["other"] = wall - runs - sum(parts.values())
    return {
        "wall_s": wall,
        "runs_s": runs,
        "parts_s": parts,
        "calls": dict(timers.calls),
        "overhead_s": wall - runs,
        "overhead_fraction": (wall - runs) / runs if runs else None,
    }


def time_fixed_parts(folder: Path) -> dict[str, Any]:
    """The statistics and the figures of a finished campaign ``folder``, against its runs' time.

    The runs' time is the sum of the rows' ``wall_s`` (each run's own wall
    time, measured where it ran).
    """
    from uvms_opt.campaign.figures import write_figures
    from uvms_opt.campaign.summary import summarize
    from uvms_opt.campaign.table import read_table

    rows = read_table(folder / "table.parquet").to_pylist()
    spec = json.loads((folder / "campaign.json").read_text(encoding="utf-8"))
    old = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    methods = list(old["methods"])
    pairs = [(p["a"], p["b"]) for p in old["pairs"].values()]
    bounds = (old["bounds"]["thrust"], old["bounds"]["torque"])
    t0 = time.perf_counter()
    summarize(rows, methods, bounds, seed=spec["seed"], pairs=pairs)
    t1 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="bench_campaign_fig_") as tmp:
        n_fig = len(write_figures(Path(tmp), rows, methods, old["metrics"]))
    t2 = time.perf_counter()
    runs = float(sum(r["wall_s"] for r in rows if r["wall_s"] == r["wall_s"]))
    rel = (
        str(folder.resolve().relative_to(ROOT))
        if folder.resolve().is_relative_to(ROOT)
        else str(folder)
    )
    return {
        "campaign": rel,
        "rows": len(rows),
        "runs_wall_s_sum": runs,
        "statistics_s": t1 - t0,
        "figures_s": t2 - t1,
        "figures": n_fig,
        "fraction": (t2 - t0) / runs if runs else None,
    }


def markdown(rec: dict[str, Any]) -> str:
    """``campaign.md``: the executors' table, the speed-ups, the overhead's parts."""
    from uvms_opt.doc_tables.benchmarks import render_campaign

    return f"# Campaign speed\n\n`{rec['command']}`\n\n" + render_campaign(rec) + "\n"


def main(argv: list[str] | None = None) -> int:
    """The benchmark; exit 0 (targets are reported, not asserted)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=16)
    ap.add_argument("--method", default="proposed_c1")
    ap.add_argument("--scenario", default="line")
    ap.add_argument("--quick", action="store_true", help="4 draws of 3 s, not saved")
    ap.add_argument("--save", action="store_true", help="write benchmarks/results/campaign.*")
    ap.add_argument(
        "--fixed-of",
        type=Path,
        action="append",
        default=[],
        metavar="DIR",
        help="also time the statistics and figures of this finished campaign (repeatable)",
    )
    ap.add_argument(
        "--overhead-only",
        action="store_true",
        help="only the in-process campaign's parts (not saved)",
    )
    args = ap.parse_args(argv)
    draws, duration = (4, 3.0) if args.quick else (args.draws, None)
    scenario = _scenario(args.scenario, duration)
    load_before = os.getloadavg()
    print(f"compiling the kernels ({args.method}, {args.scenario})", flush=True)
    from uvms_opt.campaign import run_task

    t = time.perf_counter()
    run_task(_warm_tasks(scenario, args.method, 1)[0])
    compile_s = time.perf_counter() - t
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_campaign_") as tmp:
        if args.overhead_only:
            over = time_overhead(scenario, args.method, draws, Path(tmp) / "serial")
            print(json.dumps(over, indent=1))
            return 0
        for kind, w in EXECUTORS:
            r = time_executor(kind, w, scenario, args.method, draws, Path(tmp) / f"{kind}{w}")
            print(
                f"{r['executor']}: start-up {r['startup_s']:.1f} s, campaign "
                f"{r['campaign_s']:.1f} s ({r['runs']} runs, {r['failed']} failed)",
                flush=True,
            )
            rows.append(r)
        over = time_overhead(scenario, args.method, draws, Path(tmp) / "serial")
    fixed = []
    for folder in args.fixed_of:
        fixed.append(time_fixed_parts(folder))
        print(
            f"{folder}: statistics {fixed[-1]['statistics_s']:.1f} s, figures "
            f"{fixed[-1]['figures_s']:.1f} s",
            flush=True,
        )
    by = {r["executor"]: r for r in rows}
    speedups = {
        kind: {
            "campaign": by[f"{kind}:1"]["campaign_s"] / by[f"{kind}:2"]["campaign_s"],
            "with_startup": by[f"{kind}:1"]["total_s"] / by[f"{kind}:2"]["total_s"],
        }
        for kind in ("local", "dask")
    }
    cmd = "python benchmarks/bench_campaign.py" + (
        " --quick"
        if args.quick
        else f" --draws {draws} --method {args.method} --scenario {args.scenario} --save"
        + "".join(f" --fixed-of {f}" for f in args.fixed_of)
    )
    rec = {
        "command": cmd,
        "machine": machine_info(),
        "load_average_before": list(load_before),
        "load_average_after": list(os.getloadavg()),
        "scenario": args.scenario,
        "duration_s": duration,
        "method": args.method,
        "draws": draws,
        "seed": SEED,
        "compile_s": compile_s,
        "executors": rows,
        "speedup_2_over_1": speedups,
        "overhead": over,
        "fixed_parts_of_campaigns": fixed,
        "targets": {
            "speedup": TARGET_SPEEDUP,
            "overhead_fraction": TARGET_OVERHEAD,
            "speedup_met": all(s["campaign"] >= TARGET_SPEEDUP for s in speedups.values()),
            "overhead_met": (over["overhead_fraction"] or 0.0) < TARGET_OVERHEAD,
        },
    }
    print(markdown(rec))
    if args.save and not args.quick:
        json_path, md_path = save_record(ROOT / "benchmarks" / "results", "campaign", rec,
                                         markdown(rec))  # fmt: skip
        print(f"wrote {json_path}, {md_path}")
    elif args.save:
        print("--quick: not saved", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
