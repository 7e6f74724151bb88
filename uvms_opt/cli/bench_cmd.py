"""``uvms-opt bench``: QP backends on the recorded problems, control-step latency, sim speed.

Subcommands (each with ``--out DIR`` and ``--quick``, a CI smoke test of a few
seconds whose numbers mean nothing):

* ``solvers`` — record every QP of closed-loop runs (online HQP planner with QP
  allocation), save the problem set (``DIR/problems/``, format in
  :mod:`uvms_opt.bench.problems`), solve it with every installed backend cold and
  warm, and with cvxpy; ``DIR/solvers.json``, ``solvers.md``, ``solvers.png``;
* ``step`` — one control step by component; ``DIR/step.json``, ``step.md``;
* ``sim`` — the real-time factor of each method; ``DIR/sim.json``, ``sim.md``.

Every output records the machine, the library versions and the command.
"""

from __future__ import annotations

import argparse
import io
import math
from typing import Any

from ..io import atomic_write_bytes, atomic_write_json, atomic_write_text
from ..outputs import OutputFolder
from .common import EXIT_STATUS_HELP, SIM_METHODS_HELP, HelpFormatter, output_folder, progress_line

__all__ = ["STEP_TARGETS_US", "add_parser", "run"]

#: Targets of the issue [µs median]: name prefix of a step timing → bound.
STEP_TARGETS_US: dict[str, float] = {
    "model: forward_dynamics": 40.0,
    "controller: fuzzy compensation": 20.0,
    "planner: closed form pinv": 50.0,
    "planner: closed form c2": 50.0,
    "planner: closed form c1": 50.0,
    "planner: HQP strict": 100.0,
    "allocation: QP (daqp native)": 25.0,
}
#: Real-time factor targets: method → bound.
SIM_TARGETS: dict[str, float] = {"proposed_c1": 50.0, "proposed_hqp_qp": 20.0}


def add_parser(sub: Any) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "bench", help="benchmarks: QP solvers, control-step latency, sim speed",
        epilog=EXIT_STATUS_HELP,
    )  # fmt: skip
    bsub = p.add_subparsers(dest="bench", metavar="BENCH", required=True)
    for name, text, description in (
        ("solvers", "record the library's QPs in closed loop and solve them with every backend",
         "Record the QPs the online HQP planner and the QP allocator build in closed-loop\n"
         "runs, solve each with every installed backend, and write solvers.json, .md, .png."),
        ("step", "latency of one control step by component",
         "Time one control step of each component (model, planners, controllers, EKF,\n"
         "allocators) against its target; write step.json and step.md."),
        ("sim", "real-time factor of each method of `uvms-opt compare`",
         "The real-time factor (simulated over wall-clock time) of whole runs of\n"
         f"{SIM_METHODS_HELP}\n"
         "(--quick: proposed_c1, proposed_hqp_qp, one run each); write sim.json, sim.md."),
    ):  # fmt: skip
        b = bsub.add_parser(name, help=text, description=description, epilog=EXIT_STATUS_HELP,
                            formatter_class=HelpFormatter)  # fmt: skip
        b.add_argument(
            "--out", required=True, metavar="DIR",
            help="output folder, written as one set (replaced whole when complete): "
            "one folder per benchmark",
        )  # fmt: skip
        b.add_argument("--quick", action="store_true", help="smoke test (seconds, not minutes)")
        if name in ("solvers", "sim"):
            b.add_argument(
                "--scenario", default="all",
                help="line, circle, tight, fault, a scenario TOML path, or all (the four)",
            )  # fmt: skip
        b.set_defaults(run=run)


def _command(args: argparse.Namespace) -> str:
    parts = ["uvms-opt", "bench", args.bench]
    if getattr(args, "scenario", None) is not None:
        parts += ["--scenario", args.scenario]
    parts += ["--out", str(args.out)]
    if args.quick:
        parts.append("--quick")
    return " ".join(parts)


def _header(args: argparse.Namespace) -> dict[str, Any]:
    from ..bench import machine_info, pin_to_one_core
    from ..sim.storage import package_versions

    pinned = False if args.quick else pin_to_one_core()  # quick: leave the caller's process be
    return {
        "command": _command(args),
        "quick": bool(args.quick),
        "pinned_to_one_core": pinned,
        "machine": machine_info(),
        "versions": package_versions(),
    }


def _header_md(title: str, head: dict[str, Any]) -> list[str]:
    m = head["machine"]
    v = m["versions"]
    quick = " (quick: smoke test, not a measurement)" if head["quick"] else ""
    vers = ", ".join(f"{k} {val}" for k, val in v.items() if val)
    return [
        f"# {title}",
        "",
        f"Command: `{head['command']}`{quick}  ",
        f"Machine: {m['cpu']}, {m['cores']} cores (pinned to one: {head['pinned_to_one_core']}), "
        f"Python {m['python']}  ",
        f"Versions: {vers}",
        "",
    ]


def _scenarios(name: str, quick: bool) -> list[Any]:
    from ..planning.config import SCENARIOS
    from ..sim import load

    names = list(SCENARIOS) if name == "all" else [name]
    over = {"duration": 1.0} if quick else None
    return [load(n, over) if over else load(n) for n in names]


def _fmt(x: Any, spec: str = ".1f") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return format(x, spec)


_FILES = {
    "solvers": ("solvers.json", "solvers.md", "solvers.png"),
    "step": ("step.json", "step.md"),
    "sim": ("sim.json", "sim.md"),
}


def run(args: argparse.Namespace) -> int:
    """Run the chosen benchmark and write its files (staged, then put in place as one set)."""
    out = output_folder(args.out, _FILES[args.bench], args.command_line)  # before computing
    bench = {"solvers": _solvers, "step": _step, "sim": _sim}[args.bench]
    with out:
        code = bench(args, out)
    names = ", ".join(str(out.target / n) for n in _FILES[args.bench])
    print(f"wrote {names} (manifest.json)")
    return code


# ----------------------------------------------------------------------------- solvers
def _solvers(args: argparse.Namespace, out: OutputFolder) -> int:
    from ..bench.problems import record, save_problems
    from ..bench.solvers import fastest_accurate, solve_set, summarize
    from ..qp.solve import DEFAULT_BACKEND

    scenarios = _scenarios(args.scenario, args.quick)
    head = _header(args)
    records: list[Any] = []
    for sc in scenarios:
        recs = record(sc, progress=progress_line)
        for r in recs:
            r.name = f"p{len(records):06d}"
            records.append(r)
    save_problems(records, out.path("problems"), meta={"command": head["command"]})
    print(f"recorded {len(records)} problems -> {out.target / 'problems'}", flush=True)
    outcomes, refs = solve_set(records, progress=progress_line)
    binding = {r.name for r in records if not r.unconstrained_feasible}
    groups: dict[str, Any] = {"all": summarize(outcomes)}
    active = [o for o in outcomes if o.problem in binding]
    if active:
        groups["a constraint binds"] = summarize(active)
    origins = sorted({r.origin for r in records})
    by_origin = {r.name: r.origin for r in records}
    for origin in origins:
        groups[origin] = summarize([o for o in outcomes if by_origin[o.problem] == origin])
    best = fastest_accurate(groups["all"])
    best_binding = fastest_accurate(groups["a constraint binds"]) if active else None
    failures = [
        {"problem": o.problem, "backend": o.backend, "found": o.found, "message": o.message,
         "error": None if not math.isfinite(o.error) else o.error}
        for o in outcomes if not o.success
    ]  # fmt: skip
    record_json = {
        **head,
        "problems": len(records),
        "binding": len(binding),
        "origins": {o: sum(r.origin == o for r in records) for o in origins},
        "reference": {k: sum(v == k for v in refs.values()) for k in set(refs.values())},
        "summaries": {g: [s.as_dict() for s in rows] for g, rows in groups.items()},
        "fastest_accurate": best,
        "fastest_accurate_binding": best_binding,
        "default_backend": DEFAULT_BACKEND,
        "failures": failures,
    }
    lines = _header_md("QP backends on the library's own problems", head)
    lines += [
        f"{len(records)} problems from closed-loop runs ({', '.join(s.name for s in scenarios)}; "
        f"online HQP planner + QP allocation), {len(binding)} with a binding constraint; "
        f"origins: {record_json['origins']}. Reference: {record_json['reference']}.",
        "",
    ]
    for g, rows in groups.items():
        lines += [f"## {g}", "", _TABLE_HEAD, "|---|---|---|---|---|---|---|---|---|---|"]
        lines += [_row(s) for s in rows]
        lines.append("")
    binds = (
        f"on the {len(binding)} problems where a constraint binds: {_best(best_binding)}"
        if active
        else "no problem had a binding constraint"
    )
    lines += [
        f"Fastest backend with every problem solved to 1e-6·(1+‖x_ref‖∞): {_best(best)} "
        f"({binds}). "
        f"The library's default: `{DEFAULT_BACKEND}` (HQP planner: `daqp-native`; "
        f"allocator: a reused `daqp.Model`).",
        "",
        f"Failures (not success, per problem) are listed in solvers.json ({len(failures)}).",
    ]
    atomic_write_json(out.path("solvers.json"), record_json)
    atomic_write_text(out.path("solvers.md"), "\n".join(lines) + "\n")
    atomic_write_bytes(out.path("solvers.png"), _solvers_png(groups["all"]))
    print("\n".join(lines[-20:]))
    return 0


def _best(backend: str | None) -> str:
    """The fastest accurate backend in bold, or why there is none."""
    return f"**{backend}**" if backend is not None else "none (no backend solved every one)"


_TABLE_HEAD = (
    "| backend | success | wall median µs | wall p99 µs | own median µs | own p99 µs | "
    "max primal residual | max duality gap | median ‖x−x_ref‖∞ | max ‖x−x_ref‖∞ |"
)


def _row(s: Any) -> str:
    return (
        f"| {s.backend} | {100 * s.success_rate:.1f} % | {_fmt(s.wall_median_us)} | "
        f"{_fmt(s.wall_p99_us)} | {_fmt(s.own_median_us)} | {_fmt(s.own_p99_us)} | "
        f"{_fmt(s.primal_max, '.1e')} | {_fmt(s.gap_max, '.1e')} | "
        f"{_fmt(s.error_median, '.1e')} | {_fmt(s.error_max, '.1e')} |"
    )


def _solvers_png(rows: list[Any]) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 0.4 * len(rows) + 1.5))
    names = [s.backend for s in rows]
    med = [s.wall_median_us if math.isfinite(s.wall_median_us) else 0.0 for s in rows]
    p99 = [s.wall_p99_us if math.isfinite(s.wall_p99_us) else 0.0 for s in rows]
    colors = ["tab:green" if s.success_rate == 1.0 else "tab:orange" for s in rows]
    y = range(len(rows))
    ax.barh(list(y), p99, color="lightgray", label="p99")
    ax.barh(list(y), med, color=colors, label="median (green: every problem solved)")
    ax.set_yticks(list(y), names)
    ax.set_xscale("log")
    ax.set_xlabel("wall time per solve [µs]")
    ax.invert_yaxis()
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()


# ----------------------------------------------------------------------------- step
def _step(args: argparse.Namespace, out: OutputFolder) -> int:
    from ..bench.components import step_timings

    head = _header(args)
    timings = step_timings(calls=50 if args.quick else 3000,
                           progress=progress_line)  # fmt: skip
    targets = []
    for t in timings:
        bound = STEP_TARGETS_US.get(t.name)
        if bound is not None:
            targets.append({"name": t.name, "target_us": bound, "median_us": t.median_us,
                            "met": t.median_us <= bound})  # fmt: skip
    record_json = {**head, "timings": [t.as_dict() for t in timings], "targets": targets}
    lines = _header_md("One control step by component", head)
    lines += ["| component | median µs | p99 µs | calls | target µs | met |",
              "|---|---|---|---|---|---|"]  # fmt: skip
    for t in timings:
        bound = STEP_TARGETS_US.get(t.name)
        met = "" if bound is None else ("yes" if t.median_us <= bound else "**no**")
        lines.append(f"| {t.name} | {t.median_us:.2f} | {t.p99_us:.2f} | {t.calls} | "
                     f"{'' if bound is None else f'{bound:.0f}'} | {met} |")  # fmt: skip
    atomic_write_json(out.path("step.json"), record_json)
    atomic_write_text(out.path("step.md"), "\n".join(lines) + "\n")
    return 0


# ----------------------------------------------------------------------------- sim
def _sim(args: argparse.Namespace, out: OutputFolder) -> int:
    from ..bench.components import SIM_METHODS, sim_speed

    scenarios = _scenarios(args.scenario, args.quick)
    head = _header(args)
    methods = ("proposed_c1", "proposed_hqp_qp") if args.quick else SIM_METHODS
    rows = sim_speed(scenarios, methods, runs=1 if args.quick else 3,
                     progress=progress_line)  # fmt: skip
    targets = [
        {"scenario": r["scenario"], "method": r["method"], "target": SIM_TARGETS[r["method"]],
         "rtf": r["rtf"], "met": r["rtf"] >= SIM_TARGETS[r["method"]]}
        for r in rows if r["method"] in SIM_TARGETS
    ]  # fmt: skip
    record_json = {**head, "runs": rows, "targets": targets}
    lines = _header_md("Closed-loop simulation speed (real-time factor)", head)
    lines += [
        "| scenario | method | simulated s | wall s (fastest) | × real time (fastest) | "
        "× real time (median run) | compute µs / period (median) | target | met |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        bound = SIM_TARGETS.get(r["method"])
        met = "" if bound is None else ("yes" if r["rtf"] >= bound else "**no**")
        lines.append(
            f"| {r['scenario']} | {r['method']} | {r['sim_s']:.1f} | {r['wall_min_s']:.3f} | "
            f"{r['rtf']:.1f} | {r['rtf_median']:.1f} | {r['compute_us_median']:.0f} | "
            f"{'' if bound is None else f'≥ {bound:.0f}×'} | {met} |"
        )
    atomic_write_json(out.path("sim.json"), record_json)
    atomic_write_text(out.path("sim.md"), "\n".join(lines) + "\n")
    return 0
