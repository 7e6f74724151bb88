"""Generators of the benchmark tables: the JSON of ``benchmarks/bench_*.py --save``.

``bench_campaign.py`` (campaign speed), ``bench_ab.py`` (hot paths against a former
revision) and ``bench_runs_ab.py`` (whole runs against a former revision).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .fmt import fixed, pct, table
from .single_seed import read_json

__all__ = ["bench_ab", "bench_campaign", "bench_runs_ab", "render_campaign"]


def render_campaign(rec: dict[str, Any]) -> str:
    """The executors' times and speed-ups, then the overhead's parts (one record)."""
    sp = rec["speedup_2_over_1"]
    rows = []
    for r in rec["executors"]:
        kind, w = r["executor"].split(":")
        speed = [fixed(sp[kind]["campaign"], 2) + "×", fixed(sp[kind]["with_startup"], 2) + "×"]
        rows.append(
            [
                r["executor"],
                f"{r['runs']} ({r['failed']} failed)",
                fixed(r["startup_s"], 1),
                fixed(r["campaign_s"], 1),
                *(speed if w == "2" else ["", ""]),
            ]
        )
    m = rec["machine"]
    la = rec["load_average_before"]
    what = f"{rec['draws']} draws × {rec['method']} on {rec['scenario']}" + (
        f" ({rec['duration_s']:g} s runs)" if rec.get("duration_s") else ""
    )
    head = (
        f"{what}, seed {rec['seed']}; {m['cpu']}, {m['cores']} cores, load average "
        f"{la[0]:.2f} before."
    )
    t1 = table(
        [
            "executor",
            "runs",
            "start-up [s]",
            "campaign [s]",
            "2 over 1 workers",
            "2 over 1 with start-up",
        ],
        rows,
    )
    o = rec["overhead"]
    parts = sorted(o["parts_s"].items(), key=lambda kv: -kv[1])
    prow = [[name, fixed(s, 3), pct(s / o["runs_s"], 2)] for name, s in parts]
    prow.append(
        [
            "**overhead (wall − runs)**",
            f"**{fixed(o['overhead_s'], 3)}**",
            f"**{pct(o['overhead_fraction'], 2)}**",
        ]
    )
    t2 = table(
        [
            f"part (in-process campaign: runs {fixed(o['runs_s'], 1)} s, wall "
            f"{fixed(o['wall_s'], 1)} s)",
            "time [s]",
            "of the runs' time",
        ],
        prow,
    )
    out = f"{head}\n\n{t1}\n\n{t2}"
    fixed_parts = rec.get("fixed_parts_of_campaigns") or []
    if fixed_parts:
        frow = [
            [
                f"`{f['campaign']}`",
                str(f["rows"]),
                fixed(f["runs_wall_s_sum"], 0),
                fixed(f["statistics_s"], 1),
                f"{fixed(f['figures_s'], 1)} ({f['figures']})",
                pct(f["fraction"], 2),
            ]
            for f in fixed_parts
        ]
        out += "\n\n" + table(
            [
                "finished campaign",
                "runs",
                "runs' time [s]",
                "statistics [s]",
                "figures [s] (files)",
                "of the runs' time",
            ],
            frow,
        )
    return out


def bench_campaign(root: Path, data: str = "benchmarks/results/campaign.json") -> str:
    """``benchmarks/bench_campaign.py --save``'s result: speed-ups and the overhead's parts."""
    return render_campaign(read_json(root, data))


def bench_ab(root: Path, data: str = "benchmarks/results/ab.json") -> str:
    """``benchmarks/bench_ab.py --save``'s rows: µs before and after, the paired ratio."""
    rec = read_json(root, data)
    rows = [
        [r["name"], fixed(r["before_us"], 1), fixed(r["after_us"], 1),
         fixed(r["paired_ratio"], 3)]
        for r in rec["rows"]
    ]  # fmt: skip
    return table(["row", "before µs (median)", "after µs (median)", "paired ratio"], rows)


def _speedup(r: dict[str, Any]) -> str:
    return (f"{fixed(r['speedup_median'], 2)}× ({fixed(r['speedup_min'], 2)}–"
            f"{fixed(r['speedup_max'], 2)})")  # fmt: skip


def bench_runs_ab(
    root: Path,
    kept: str = "benchmarks/results/runs_ab.json",
    cold: str = "benchmarks/results/runs_ab_cold.json",
) -> str:
    """``bench_runs_ab.py --save`` (plan kept) and ``--cold-plans``: µs per period, speed-ups."""
    a = {(r["scenario"], r["method"]): r for r in read_json(root, kept)["rows"]}
    b = {(r["scenario"], r["method"]): r for r in read_json(root, cold)["rows"]}
    rows = []
    for key, r in a.items():
        c = b.get(key)
        rows.append([
            key[0], key[1],
            f"{fixed(r['before_us_per_period'], 0)} / {fixed(r['after_us_per_period'], 0)}",
            _speedup(r),
            "—" if c is None else
            f"{fixed(c['before_us_per_period'], 0)} / {fixed(c['after_us_per_period'], 0)}",
            "—" if c is None else _speedup(c),
        ])  # fmt: skip
    return table(
        ["scenario", "method", "plan kept: before / after µs per period", "speed-up",
         "planned each run: before / after µs per period", "speed-up"],
        rows,
    )  # fmt: skip
