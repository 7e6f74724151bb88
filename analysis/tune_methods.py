"""Fair tuning of each method family on a training campaign, for the evaluation campaigns.

Run (docs/robustness.md, *Tuning*)::

    python analysis/tune_methods.py --scenario line [--seed 101] [--workers 2] \
        [--campaigns out/campaigns] [--data docs/data/tuning]

Every family gets the same budget and the same rules:

* **Settings.** ``N_SETTINGS`` settings per family, a balanced design over the
  family's axes (each axis's levels appear equally often, the columns shuffled
  with a fixed seed; no two settings alike). proposed: the EKF (no disturbance
  state, one on the payload's channels, one on all), its random walk's
  ``disturbance_time`` and ``model_error``, IDC's T, the fuzzy ρ_max > 0; idc: the
  same without the fuzzy term; hinf_ekf: its own filter (``[estimator.hinf_ekf]``
  ``disturbance_channels``, ``disturbance_time``, ``model_error``) and its own
  weights Q = diag(q_e I, q_edot I), R = r I and γ (``[controller.hinf]``; γ as a
  multiple of √r, the least γ the Riccati equation admits). The shared gains
  k1, k2, K_E are the scenario's for every family.
* **Training draws.** A campaign seeded ``--seed`` (the evaluation campaigns use
  other seeds: :data:`EVALUATION_SEEDS`), the default draws of
  docs/robustness.md. Successive halving (``--stage-draws n1,n2``, default 10,30):
  every setting on draws 0..n1−1, the best third of each family on draws
  n1..n2−1 too.
* **Choice.** A setting qualifies when its demand stays within the bounds
  (±60 N / ±3 N·m) on ≥ 95 % of its training runs; among the qualified the least
  median of IAE_pos + (1 m)·IAE_ori wins. If none qualifies, the highest
  within-bounds fraction wins, then the criterion (reported as a finding).
* **Edges.** While the chosen setting lies at the lowest or highest level of a
  numeric axis (one that has an effect in it), the setting one level further out
  on that axis is run on all n2 draws (counted in the budget), at most
  ``--max-rounds`` rounds. An axis is not extended further when the scenario's
  schema refuses the next level, or when it is on a *plateau*: the setting one
  level inward on that axis (the other levels the same) ran on the n2 draws,
  both qualify, and the step from it to the chosen one changed the criterion by
  less than ``--plateau`` (relative, default 0.1 %; 0 turns it off) — the
  criterion then levels off toward a limit beyond the edge, and further steps
  cannot change it by anything the training resolves. Every edge that remains
  is recorded with its reason (``chosen.<family>.edge_stops``).

Writes ``<data>/<scenario>.json`` (every setting's training summary, the chosen
settings, seeds and budget) and the settings files of the evaluation campaigns
(``uvms-opt campaign --settings``): ``<data>/<scenario>_eval.json`` (proposed_c1,
proposed_c2, proposed_hqp_qp, idc_c1, hinf_ekf_c1) and ``<data>/<scenario>_qp.json``
(proposed_c1, proposed_c1_qp, proposed_hqp_qp). proposed_c2, proposed_c1_qp and
proposed_hqp_qp run the proposed controller: they take the proposed family's setting.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uvms_opt.campaign import LocalExecutor, run_campaign
from uvms_opt.exceptions import ParameterError
from uvms_opt.io import atomic_write_json
from uvms_opt.planning.config import merge_scenario
from uvms_opt.sim import load
from uvms_opt.sim.scenario import Scenario

N_SETTINGS = 27
STAGE_DRAWS = (10, 30)  # default: draws 0..9 for every setting; 0..29 for the best third
KEEP = 1 / 3
QUALIFY = 0.95
MAX_ROUNDS = 3
PLATEAU = 1e-3  # relative change of the criterion below which an edge is not extended
DESIGN_SEED = 16
TRAINING_SEED = 101
EVALUATION_SEEDS = {"line": 1, "circle": 2, "tight": 3, "fault": 4}
PAYLOAD_CHANNELS = ["z", "theta", "q1", "q2", "q3"]  # where a payload at the end-effector acts
FILTERS: dict[str, dict[str, Any]] = {  # the EKF's disturbance state
    "plain": {"augment": False},
    "payload": {"augment": True, "disturbance_channels": PAYLOAD_CHANNELS},
    "all": {"augment": True, "disturbance_channels": "all"},
}


@dataclass(frozen=True)
class Axis:
    """One tuned parameter: categorical ``values``, or geometric levels base·ratio^k."""

    name: str
    values: tuple[Any, ...] = ()
    base: float = 1.0
    ratio: float = 1.0
    levels: tuple[int, ...] = ()

    @property
    def numeric(self) -> bool:
        """Whether the axis is geometric (else categorical)."""
        return not self.values

    def value(self, level: int) -> Any:
        """The parameter's value at ``level`` (6 significant digits)."""
        if not self.numeric:
            return self.values[level]
        return float(f"{self.base * self.ratio**level:.6g}")

    def grid(self) -> tuple[int, ...]:
        """The design's levels (indices into ``values`` for a categorical axis)."""
        return self.levels if self.numeric else tuple(range(len(self.values)))


_TD = Axis("disturbance_time", base=60.0, ratio=3.0, levels=(-2, -1, 0, 1))  # [s]
_ME = Axis("model_error", base=0.3, ratio=3.0, levels=(-1, 0, 1))  # [-]
_T = Axis("T", base=0.2, ratio=2.0, levels=(-1, 0, 1))  # [s]
_RHO = Axis("rho_max", base=0.01, ratio=3.0, levels=(-1, 0, 1))  # [N, N·m]
FAMILIES: dict[str, tuple[str, str, tuple[Axis, ...]]] = {  # family: method, tag prefix, axes
    "proposed": ("proposed_c1", "p", (Axis("filter", tuple(FILTERS)), _TD, _ME, _T, _RHO)),
    "idc": ("idc_c1", "i", (Axis("filter", tuple(FILTERS)), _TD, _ME, _T)),
    "hinf_ekf": (
        "hinf_ekf_c1",
        "h",
        (
            Axis("disturbance_channels", ("payload", "all")),
            _TD,
            _ME,
            Axis("q_e", base=4.0, ratio=4.0, levels=(-1, 0, 1)),
            Axis("q_edot", base=1.0, ratio=4.0, levels=(-1, 0, 1)),
            Axis("r", base=1.0, ratio=4.0, levels=(-1, 0, 1)),
            Axis("gamma_over_sqrt_r", base=2.0, ratio=1.6, levels=(-1, 0, 1)),
        ),
    ),
}


def values_of(axes: tuple[Axis, ...], levels: dict[str, int]) -> dict[str, Any]:
    """A setting's parameter values (axis name → value)."""
    return {a.name: a.value(levels[a.name]) for a in axes}


def changes_of(family: str, v: dict[str, Any]) -> dict[str, Any]:
    """A setting's scenario changes (the ``--settings`` entry of its method)."""
    if family == "hinf_ekf":
        ch = PAYLOAD_CHANNELS if v["disturbance_channels"] == "payload" else "all"
        r = v["r"]
        return {
            "estimator": {
                "hinf_ekf": {
                    "disturbance_channels": ch,
                    "model_error": v["model_error"],
                    "disturbance_time": v["disturbance_time"],
                }
            },
            "controller": {
                "hinf": {
                    "q_e": v["q_e"],
                    "q_edot": v["q_edot"],
                    "r": r,
                    "gamma": float(f"{v['gamma_over_sqrt_r'] * math.sqrt(r):.6g}"),
                }
            },
        }
    est = {**FILTERS[v["filter"]], "model_error": v["model_error"]}
    if v["filter"] != "plain":
        est["disturbance_time"] = v["disturbance_time"]
    ctrl: dict[str, Any] = {"T": v["T"]}
    if family == "proposed":
        r = v["rho_max"]
        ctrl["fuzzy"] = {"rho_max": [r, r, r, 0.0, r, r, r, r, r]}  # roll: none (the scenario's)
    return {"estimator": est, "controller": ctrl}


def has_effect(axis: Axis, v: dict[str, Any]) -> bool:
    """Whether ``axis`` changes anything in a setting of values ``v``."""
    return not (axis.name == "disturbance_time" and v.get("filter") == "plain")


def design(axes: tuple[Axis, ...], n: int, seed: int) -> list[dict[str, int]]:
    """``n`` distinct settings (axis → level), each axis's levels equally often."""
    rng = np.random.default_rng(seed)
    for _ in range(1000):
        cols = {}
        for a in axes:
            g = list(a.grid())
            col = (g * (n // len(g) + 1))[:n]
            rng.shuffle(col)
            cols[a.name] = col
        rows = [{a.name: int(cols[a.name][i]) for a in axes} for i in range(n)]
        if len({tuple(r.values()) for r in rows}) == n:
            return rows
    raise RuntimeError("no design of distinct settings found")  # pragma: no cover


def valid(sc: Scenario, changes: dict[str, Any]) -> str | None:
    """None if the scenario's schema accepts ``changes``, else its one-line reason."""
    try:
        Scenario.from_table(merge_scenario(sc.table, changes))
    except ParameterError as exc:
        return str(exc)
    return None


def key(s: dict[str, Any]) -> tuple[float, ...]:
    """The selection key of a setting's training summary (lower is better)."""
    if s["qualified"]:
        return (0.0, 0.0, s["criterion"])
    return (1.0, -s["within_bounds"], s["criterion"])


def summarize_rows(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """n, within-bounds fraction, qualified, median criterion, medians of its parts."""
    ok = [r for r in rows if r["status"] not in ("failed", "diverged")]
    crit = [r["iae_pos"] + 1.0 * r["iae_ori"] if r in ok else math.inf for r in rows]
    within = sum(bool(r["within_bounds"]) for r in rows) / len(rows)
    med = lambda k: float(np.median([r[k] for r in ok])) if ok else None  # noqa: E731
    return {
        "n": len(rows),
        "failed": len(rows) - len(ok),
        "within_bounds": within,
        "qualified": within >= QUALIFY,
        "criterion": float(np.median(crit)),
        "iae_pos": med("iae_pos"),
        "iae_ori": med("iae_ori"),
        "energy": med("energy"),
        "max_thrust_demand_median": med("max_thrust_demand"),
        "max_thrust_demand_worst": max((r["max_thrust_demand"] for r in ok), default=None),
    }


class Tuner:
    """The training campaign of one scenario: settings, stages, edge extensions."""

    def __init__(
        self,
        scenario: str,
        seed: int,
        out: Path,
        workers: int,
        stage_draws: tuple[int, int] = STAGE_DRAWS,
        max_rounds: int = MAX_ROUNDS,
        plateau: float = PLATEAU,
    ) -> None:
        self.name, self.seed, self.out = scenario, seed, out
        self.stage_draws, self.max_rounds, self.plateau = stage_draws, max_rounds, plateau
        self.sc = load(scenario)
        self.ex = LocalExecutor(workers)
        self.settings: dict[str, dict[str, Any]] = {}  # label → record
        self.refused: list[dict[str, Any]] = []  # extensions the schema refuses
        self.plateaus: dict[str, dict[str, dict[str, Any]]] = {}  # family → axis → evidence
        self.n_runs = 0  # runs done by this call (the others found finished in ``out``)
        self.wall = 0.0

    def add(self, family: str, tag: str, levels: dict[str, int], stage: str) -> str | None:
        """Register a setting; its label, or None when the schema refuses it."""
        method, _, axes = FAMILIES[family]
        label = f"{method}@{tag}"
        v = values_of(axes, levels)
        changes = changes_of(family, v)
        reason = valid(self.sc, changes)
        if reason is not None:
            print(f"# {label} {v}: not run, {reason}", flush=True)
            if not any(r["label"] == label and r["values"] == v for r in self.refused):
                self.refused.append({"label": label, "values": v, "reason": reason})
            return None
        self.settings[label] = {
            "family": family,
            "tag": tag,
            "stage": stage,
            "levels": levels,
            "values": v,
            "changes": changes,
        }
        return label

    def run(self, labels: list[str], n_draws: int, what: str) -> None:
        """Run ``labels`` on draws 0..n_draws−1; summarize each into its record."""
        print(f"# {self.name}: {what}: {len(labels)} settings × {n_draws} draws", flush=True)
        t0 = time.perf_counter()
        res = run_campaign(
            self.sc,
            labels,
            n_draws,
            self.ex,
            self.out,
            progress=True,
            seed=self.seed,
            settings={k: self.settings[k]["changes"] for k in labels},
            pairs=[],
            figures=False,
        )
        self.wall += time.perf_counter() - t0
        self.n_runs += res.n_run
        for label in labels:
            s = summarize_rows([r for r in res.rows if r["method"] == label])
            self.settings[label]["training"] = s
            print(
                f"{label} {self.settings[label]['values']} within={s['within_bounds']:.2f} "
                f"criterion={s['criterion']:.4f}",
                flush=True,
            )

    def plateau_step(
        self, family: str, chosen: dict[str, Any], axis: Axis, step: int
    ) -> dict[str, Any] | None:
        """The evidence that ``axis`` is on a plateau at ``chosen``'s edge, else None.

        The inner neighbour (one level back toward the grid, the other levels
        the same) must have been run on the stage-2 draws, both qualified, and
        the step from it to ``chosen`` must change the criterion by less than
        :attr:`plateau` (relative).
        """
        inner = {**chosen["levels"], axis.name: chosen["levels"][axis.name] - step}
        n2 = self.stage_draws[1]
        for label, s in self.settings.items():
            t = s.get("training", {})
            if s["family"] != family or s["levels"] != inner or t.get("n") != n2:
                continue
            c = chosen["training"]
            if not (t["qualified"] and c["qualified"]) or not math.isfinite(t["criterion"]):
                return None
            change = (c["criterion"] - t["criterion"]) / t["criterion"]
            if abs(change) >= self.plateau:
                return None
            return {"inner": label, "inner_value": s["values"][axis.name],
                    "inner_criterion": t["criterion"], "criterion": c["criterion"],
                    "relative_change": change, "tolerance": self.plateau}  # fmt: skip
        return None

    def best(self, family: str, n_draws: int) -> str:
        """The family's best setting among those run on ``n_draws`` draws."""
        cands = [
            k
            for k, s in self.settings.items()
            if s["family"] == family and s.get("training", {}).get("n") == n_draws
        ]
        return min(cands, key=lambda k: key(self.settings[k]["training"]))

    def tune(self) -> dict[str, Any]:
        """Stage 1, stage 2, the edge rounds; the tuning record."""
        finals: list[str] = []
        for family, (_, prefix, axes) in FAMILIES.items():
            for i, levels in enumerate(design(axes, N_SETTINGS, DESIGN_SEED)):
                self.add(family, f"{prefix}{i:02d}", levels, "design")
        self.run(
            list(self.settings),
            self.stage_draws[0],
            f"stage 1 (draws 0..{self.stage_draws[0] - 1})",
        )
        keep = math.ceil(N_SETTINGS * KEEP)
        for family in FAMILIES:
            fam = [k for k, s in self.settings.items() if s["family"] == family]
            finals += sorted(fam, key=lambda k: key(self.settings[k]["training"]))[:keep]
        self.run(finals, self.stage_draws[1], f"stage 2: the best {keep} of each family")
        rounds = {f: 0 for f in FAMILIES}
        for r in range(self.max_rounds):
            new: list[str] = []
            for family, (_, prefix, axes) in FAMILIES.items():
                chosen = self.settings[self.best(family, self.stage_draws[1])]
                seen = {
                    tuple(s["levels"].items())
                    for s in self.settings.values()
                    if s["family"] == family
                }
                added = False
                for a in axes:
                    if not a.numeric or not has_effect(a, chosen["values"]):
                        continue
                    used = [
                        s["levels"][a.name] for s in self.settings.values() if s["family"] == family
                    ]
                    lv = chosen["levels"][a.name]
                    for step, edge in ((-1, min(used)), (1, max(used))):
                        if lv != edge:
                            continue
                        flat = self.plateau_step(family, chosen, a, step)
                        if flat is not None:
                            self.plateaus.setdefault(family, {})[a.name] = flat
                            print(f"# {family}: {a.name} on a plateau at {chosen['values'][a.name]}"
                                  f" ({100 * flat['relative_change']:+.3f} % from "
                                  f"{flat['inner_value']}): not extended", flush=True)  # fmt: skip
                            continue
                        levels = {**chosen["levels"], a.name: lv + step}
                        if tuple(levels.items()) in seen:
                            continue
                        n_ext = sum(
                            s["stage"] == "edge"
                            for s in self.settings.values()
                            if s["family"] == family
                        )
                        label = self.add(family, f"{prefix}x{n_ext:02d}", levels, "edge")
                        if label is not None:
                            new.append(label)
                            added = True
                rounds[family] += added
            if not new:
                break
            self.run(new, self.stage_draws[1], f"edge round {r + 1}")
        chosen = {f: self.best(f, self.stage_draws[1]) for f in FAMILIES}
        for f, label in chosen.items():
            s = self.settings[label]
            print(f"# chosen {f}: {label} {s['values']} {s['training']}", flush=True)
        return self._record(chosen, rounds)

    def _record(self, chosen: dict[str, str], rounds: dict[str, int]) -> dict[str, Any]:
        budget = {}
        for f in FAMILIES:
            fam = [s for s in self.settings.values() if s["family"] == f]
            budget[f] = {
                "settings": len(fam),
                "design": sum(s["stage"] == "design" for s in fam),
                "edge": sum(s["stage"] == "edge" for s in fam),
                "edge_rounds": rounds[f],
                "runs": sum(s["training"]["n"] for s in fam if "training" in s),
            }
        on_edge: dict[str, list[str]] = {}
        stops: dict[str, list[dict[str, Any]]] = {}
        for f, label in chosen.items():
            s, axes = self.settings[label], FAMILIES[f][2]
            fam = [x for x in self.settings.values() if x["family"] == f]
            on_edge[f] = [
                a.name
                for a in axes
                if a.numeric
                and has_effect(a, s["values"])
                and s["levels"][a.name]
                in (min(x["levels"][a.name] for x in fam), max(x["levels"][a.name] for x in fam))
            ]
            stops[f] = []
            for name in on_edge[f]:
                flat = self.plateaus.get(f, {}).get(name)
                refused = [r for r in self.refused if r["label"].startswith(FAMILIES[f][0] + "@")
                           and all(r["values"][k] == v for k, v in s["values"].items()
                                   if k != name)]  # fmt: skip
                if flat is not None and flat["criterion"] == s["training"]["criterion"]:
                    why = {"reason": "plateau", **flat}
                elif refused:
                    why = {"reason": "refused by the schema", "detail": refused[-1]["reason"]}
                else:
                    why = {"reason": f"--max-rounds {self.max_rounds} reached"}
                stops[f].append({"axis": name, "value": s["values"][name], **why})
        return {
            "scenario": self.name,
            "command": f"python analysis/tune_methods.py --scenario {self.name} --seed {self.seed} "
            f"--stage-draws {self.stage_draws[0]},{self.stage_draws[1]} "
            f"--max-rounds {self.max_rounds} --plateau {self.plateau:g}",
            "training": {
                "seed": self.seed,
                "vary": {},
                "stage_draws": list(self.stage_draws),
                "keep": KEEP,
                "campaign": str(self.out),
            },
            "evaluation_seeds": EVALUATION_SEEDS,
            "rule": {
                "qualify_within_bounds": QUALIFY,
                "criterion": "median of iae_pos + 1 m * iae_ori over the training runs",
                "no_qualified": "the highest within-bounds fraction, then the criterion",
                "edges": f"one level outward on a numeric axis at its edge, <= {self.max_rounds} "
                "rounds, on all stage-2 draws; not past a level the schema refuses, nor past a "
                f"plateau (the last step outward changed the criterion by < {self.plateau:g}, "
                "relative)",
            },
            "n_settings": N_SETTINGS,
            "design_seed": DESIGN_SEED,
            "axes": {
                f: [
                    {"name": a.name, "values": list(a.values)}
                    if not a.numeric
                    else {
                        "name": a.name,
                        "base": a.base,
                        "ratio": a.ratio,
                        "levels": list(a.levels),
                    }
                    for a in axes
                ]
                for f, (_, _, axes) in FAMILIES.items()
            },
            "budget": budget,
            "refused_extensions": self.refused,
            "runs": sum(b["runs"] for b in budget.values()),
            "runs_done_now": self.n_runs,
            "wall_s_now": self.wall,
            "chosen": {
                f: {
                    "label": label,
                    "values": self.settings[label]["values"],
                    "changes": self.settings[label]["changes"],
                    "training": self.settings[label]["training"],
                    "qualified": self.settings[label]["training"]["qualified"],
                    "any_qualified": any(
                        s["training"]["qualified"]
                        for s in self.settings.values()
                        if s["family"] == f and "training" in s
                    ),
                    "on_edge_after_extension": on_edge[f],
                    "edge_stops": stops[f],
                }
                for f, label in chosen.items()
            },
            "settings": self.settings,
        }


def settings_files(record: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The evaluation campaigns' ``--settings`` files of a tuning record."""
    c = {f: v["changes"] for f, v in record["chosen"].items()}
    p = c["proposed"]
    return {
        "eval": {
            "proposed_c1": p,
            "hinf_ekf_c1": c["hinf_ekf"],
            "proposed_c2": p,
            "idc_c1": c["idc"],
            "proposed_hqp_qp": p,
        },
        "qp": {"proposed_c1": p, "proposed_c1_qp": p, "proposed_hqp_qp": p},
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--report", metavar="FILE", help="print the tables of a tuning record")
    parser.add_argument("--scenario", default="line", choices=["line", "circle"])
    parser.add_argument("--seed", type=int, default=TRAINING_SEED, help="training campaign seed")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--campaigns", default="out/campaigns", help="campaign folders' parent")
    parser.add_argument("--data", default="docs/data/tuning", help="where the JSON files go")
    parser.add_argument(
        "--stage-draws",
        default=",".join(map(str, STAGE_DRAWS)),
        help="draws of stage 1 and of stage 2, e.g. 10,30",
    )
    parser.add_argument("--max-rounds", type=int, default=MAX_ROUNDS, help="edge rounds at most")
    parser.add_argument(
        "--plateau",
        type=float,
        default=PLATEAU,
        help="relative change of the criterion under which an edge is not extended (0: never)",
    )
    args = parser.parse_args()
    if args.report:
        from uvms_opt.doc_tables.tuning import render_tuning
        from uvms_opt.io import read_json

        print(render_tuning(read_json(args.report)))
        return 0
    if args.seed in EVALUATION_SEEDS.values():
        parser.error(f"--seed {args.seed} is an evaluation seed {EVALUATION_SEEDS}")
    if not (math.isfinite(args.plateau) and 0.0 <= args.plateau < 1.0):
        parser.error(f"--plateau must be in [0, 1), got {args.plateau}")
    stages = tuple(int(x) for x in args.stage_draws.split(","))
    if len(stages) != 2 or not 1 <= stages[0] <= stages[1]:
        parser.error(f"--stage-draws needs 1 <= n1 <= n2, got {args.stage_draws}")
    out = Path(args.campaigns) / f"tune_{args.scenario}"
    tuner = Tuner(
        args.scenario,
        args.seed,
        out,
        args.workers,
        (stages[0], stages[1]),
        args.max_rounds,
        args.plateau,
    )
    try:
        record = tuner.tune()
    finally:
        tuner.ex.close()
    data = Path(args.data)
    atomic_write_json(data / f"{args.scenario}.json", record)
    for name, s in settings_files(record).items():
        atomic_write_json(data / f"{args.scenario}_{name}.json", s)
    print(
        f"# wrote {data}/{args.scenario}.json, {args.scenario}_eval.json, "
        f"{args.scenario}_qp.json; {record['runs']} training runs, {record['runs_done_now']} "
        f"of them run now in {record['wall_s_now']:.0f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
