"""Generators of the campaign tables: a campaign folder's ``summary.json`` and ``table.parquet``.

``data`` arguments are campaign folders relative to the repository
(docs/data/campaigns/<name>, docs/data/campaign_example). The verdicts are
:func:`uvms_opt.campaign.findings.judge`'s.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..campaign.findings import Claim, judge
from ..exceptions import ParameterError
from .fmt import DASH, METRIC_DECIMALS, METRIC_LABELS, fixed, metric, pct, pvalue, signed, table
from .single_seed import COMPARISON, _list, read_json

__all__ = [
    "PAPER_CLAIMS",
    "campaign_bounds",
    "campaign_claims",
    "campaign_findings",
    "campaign_methods",
    "campaign_overview",
    "campaign_pairs",
]

PAPER_CLAIMS: tuple[tuple[str, str, Claim], ...] = (
    (
        "energy_c1_vs_c2",
        "energy, proposed_c1 below proposed_c2",
        Claim("energy", "proposed_c1", "proposed_c2"),
    ),
    (
        "iae_pos_vs_hinf",
        "IAE_pos, proposed_c1 below hinf_ekf_c1",
        Claim("iae_pos", "proposed_c1", "hinf_ekf_c1"),
    ),
    (
        "iae_ori_vs_hinf",
        "IAE_ori, proposed_c1 below hinf_ekf_c1",
        Claim("iae_ori", "proposed_c1", "hinf_ekf_c1"),
    ),
)
"""The paper's ranking claims (key of ``comparison.json``'s ``paper_claim_pct``, label, claim)."""


def _summary(root: Path, data: str) -> dict[str, Any]:
    return read_json(root, f"{data}/summary.json")


def _rows(root: Path, data: str) -> list[dict[str, Any]]:
    from ..campaign.table import read_table

    path = root / data / "table.parquet"
    if not path.is_file():
        raise ParameterError("data", f"{data}/table.parquet is not a file")
    return read_table(path).to_pylist()


def _methods(summary: dict[str, Any], methods: str) -> list[str]:
    names = _list(methods) or list(summary["methods"])
    for m in names:
        if m not in summary["methods"]:
            raise ParameterError(
                "methods", f"{m!r} not in the campaign ({', '.join(summary['methods'])})"
            )
    return names


def _failures(s: dict[str, Any]) -> str:
    return f"{round(s['failure_rate'] * s['n'])} / {s['n']}"


def campaign_overview(root: Path, data: str, methods: str = "") -> str:
    """Per method: failures, within the bounds, IAE medians [IQR], energy, peak thrust demand."""
    summary = _summary(root, data)
    b = summary["bounds"]
    rows = []
    for m in _methods(summary, methods):
        s = summary["methods"][m]
        d = s["metrics"]
        ia = [
            f"{metric(k, d[k]['median'])} [{metric(k, d[k]['iqr'])}]"
            for k in ("iae_pos", "iae_ori")
        ]
        t = d["max_thrust_demand"]
        peak = f"{fixed(t['median'], 1)} ({fixed(t['p95'], 1)}, {fixed(t['worst'], 1)})"
        rows.append(
            [
                m,
                _failures(s),
                pct(s["within_bounds"]),
                *ia,
                metric("energy", d["energy"]["median"]),
                peak,
            ]
        )
    header = [
        "method",
        "failures",
        f"within ±{b['thrust']:g} N / ±{b['torque']:g} N·m",
        "IAE_pos median [IQR] m·s",
        "IAE_ori median [IQR] rad·s",
        "energy median N²·s",
        "peak thrust demand median (95 %, worst) N",
    ]
    return table(header, rows)


def campaign_pairs(
    root: Path, data: str, pair: str, metrics: str = "iae_pos,iae_ori,energy,max_thrust_demand"
) -> str:
    """One pair's paired differences: median, bootstrap 95 % CI, Wilcoxon p, per metric."""
    summary = _summary(root, data)
    if pair not in summary["pairs"]:
        raise ParameterError(
            "pair", f"{pair!r} not in the campaign ({', '.join(summary['pairs'])})"
        )
    p = summary["pairs"][pair]["metrics"]
    rows = []
    for k in _list(metrics):
        d, n = p[k], METRIC_DECIMALS.get(k, 3)
        rows.append(
            [
                METRIC_LABELS[k],
                signed(d["median"], n),
                f"[{fixed(d['ci_low'], n)}, {fixed(d['ci_high'], n)}]",
                pvalue(d["p_wilcoxon"]),
            ]
        )
    a, b = pair.split(" - ")
    return table([f"{a} − {b} (paired)", "median", "95 % CI", "Wilcoxon p"], rows)


def _statuses(s: dict[str, Any]) -> str:
    """``ok 150, degraded 50``: the run statuses of one method, most frequent first."""
    counts = sorted(s.get("statuses", {}).items(), key=lambda kv: (-kv[1], kv[0]))
    return ", ".join(f"{k} {v}" for k, v in counts) or DASH


def campaign_methods(root: Path, data: str, metrics: str, methods: str = "") -> str:
    """Per method: runs, statuses, and each metric's median [5 %, 95 %] over its finished runs."""
    summary = _summary(root, data)
    keys = _list(metrics)
    rows = []
    for m in _methods(summary, methods):
        s = summary["methods"][m]
        cells = [m, str(s["n"]), _statuses(s)]
        for k in keys:
            d = s["metrics"][k]
            cells.append(f"{metric(k, d['median'])} [{metric(k, d['p5'])}, {metric(k, d['p95'])}]")
        rows.append(cells)
    header = [
        "method",
        "runs",
        "statuses",
        *(f"{METRIC_LABELS[k]}: median [5 %, 95 %]" for k in keys),
    ]
    return table(header, rows)


def _clopper_pearson(k: int, n: int) -> tuple[float, float]:
    from scipy import stats

    ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
    return float(ci.low), float(ci.high)


def campaign_bounds(root: Path, data: str, methods: str = "", decimals: str = "0") -> str:
    """Per method: the fraction of runs whose peak demand stayed within the bounds.

    Both bounds (the summary's ``within_bounds``, with its Clopper–Pearson 95 %
    CI), the thrust bound alone and the torque bound alone (from the table;
    a run that did not reach its end is not within), and the peak demands.
    ``decimals``: of the percentages (``1``: 199 of 200 is 99.5 %, not 100 %).
    """
    try:
        nd = int(decimals)
    except ValueError:
        nd = -1
    if not 0 <= nd <= 3:
        raise ParameterError("decimals", f"expected 0, 1, 2 or 3, got {decimals!r}")
    from ..campaign.table import FAILED

    summary = _summary(root, data)
    bt, bq = summary["bounds"]["thrust"], summary["bounds"]["torque"]
    rows_all = _rows(root, data)
    out = []
    for m in _methods(summary, methods):
        s = summary["methods"][m]
        rs = [r for r in rows_all if r["method"] == m]
        n = len(rs)
        done = [r for r in rs if r["status"] not in FAILED]
        k = sum(bool(r["within_bounds"]) for r in rs)
        low, high = _clopper_pearson(k, n)
        thrust = sum(r["max_thrust_demand"] <= bt for r in done) / n
        torque = sum(r["max_torque_demand"] <= bq for r in done) / n
        t, q = s["metrics"]["max_thrust_demand"], s["metrics"]["max_torque_demand"]
        out.append(
            [
                m,
                str(n),
                f"{pct(k / n, nd)} [{pct(low, nd)}, {pct(high, nd)}]",
                pct(thrust, nd),
                pct(torque, nd),
                f"{fixed(t['median'], 1)} ({fixed(t['p95'], 1)}, {fixed(t['worst'], 1)})",
                f"{fixed(q['median'], 2)} ({fixed(q['p95'], 2)}, {fixed(q['worst'], 2)})",
            ]
        )
    header = [
        "method",
        "runs",
        f"within ±{bt:g} N and ±{bq:g} N·m [95 % CI]",
        f"thrust within ±{bt:g} N",
        f"torque within ±{bq:g} N·m",
        "peak thrust demand median (95 %, worst) N",
        "peak torque demand median (95 %, worst) N·m",
    ]
    return table(header, out)


def _judgement_cells(summary: dict[str, Any], claim: Claim) -> list[str]:
    pairs = summary["pairs"]
    if (
        f"{claim.better} - {claim.than}" not in pairs
        and f"{claim.than} - {claim.better}" not in pairs
    ):
        return [DASH] * 6 + ["not in this campaign"]
    j = judge(summary, claim)
    n = METRIC_DECIMALS.get(claim.metric, 3)
    red = j.reduction_pct
    return [
        str(j.n),
        f"{metric(claim.metric, j.median_better)} / {metric(claim.metric, j.median_than)}",
        signed(j.median, n),
        f"[{fixed(j.ci_low, n)}, {fixed(j.ci_high, n)}]",
        DASH if red is None else fixed(red, 1) + " %",
        pvalue(j.p_wilcoxon),
        f"**{j.verdict}**",
    ]


def campaign_findings(root: Path, campaigns: str, paper: str = COMPARISON) -> str:
    """The paper's ranking claims (:data:`PAPER_CLAIMS`) on each campaign, with the verdicts.

    ``campaigns``: ``scenario=folder`` pairs, comma-separated (the scenario
    names the paper's claimed size in ``paper``'s ``paper_claim_pct``).
    """
    pairs = [c.split("=", 1) for c in _list(campaigns)]
    if any(len(p) != 2 for p in pairs):
        raise ParameterError("campaigns", f"expected scenario=folder,..., got {campaigns!r}")
    scenarios = read_json(root, paper)["scenarios"]
    rows = []
    for key, label, claim in PAPER_CLAIMS:
        for scenario, folder in pairs:
            summary = _summary(root, folder)
            claimed = scenarios.get(scenario, {}).get("findings", {}).get("paper_claim_pct", {})
            cells = _judgement_cells(summary, claim)
            rows.append(
                [
                    label,
                    scenario,
                    *cells[:5],
                    DASH if key not in claimed else fixed(claimed[key], 1) + " %",
                    *cells[5:],
                ]
            )
    header = [
        "finding (paired: better − than)",
        "campaign",
        "pairs",
        "medians better / than",
        "paired median",
        "95 % CI",
        "reduction",
        "paper",
        "Wilcoxon p",
        "verdict",
    ]
    return table(header, rows)


def campaign_claims(root: Path, data: str, claims: str) -> str:
    """Claims ``metric:better<than`` (comma-separated) on one campaign, with the verdicts."""
    summary = _summary(root, data)
    rows = []
    for spec in _list(claims):
        name, _, rest = spec.partition(":")
        better, _, than = rest.partition("<")
        if not (name and better and than):
            raise ParameterError("claims", f"expected metric:better<than, got {spec!r}")
        claim = Claim(name, better, than)
        rows.append(
            [
                f"{METRIC_LABELS.get(name, name)}: {better} below {than}",
                *_judgement_cells(summary, claim),
            ]
        )
    header = [
        "claim (paired: better − than)",
        "pairs",
        "medians better / than",
        "paired median",
        "95 % CI",
        "reduction",
        "Wilcoxon p",
        "verdict",
    ]
    return table(header, rows)
