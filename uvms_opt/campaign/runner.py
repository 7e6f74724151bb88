"""Run every method on every draw of a campaign (paired), resumably, on any executor.

:func:`run_campaign` builds each draw's scenario (validated before any run),
runs the (draw, method) pairs not yet finished on the executor, writes each
finished run atomically as ``DIR/runs/<index>_<method>.json`` (a record that
``uvms-opt simulate --scenario`` repeats exactly), then assembles the table
from the run files and summarizes it (docs/robustness.md).

A method may carry its own scenario changes (``settings``: method label →
changes of its ``controller``, ``estimator`` or ``planner`` tables, :mod:`~.settings`),
merged before the draw's; a label ``<method>@<tag>`` runs ``<method>`` under
another name, so that one campaign holds several settings of one method.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..exceptions import ConfigError, ParameterError
from ..io import atomic_write_json, read_json
from ..planning.config import merge_scenario
from ..sim.metrics import METRIC_UNITS
from ..sim.scenario import Scenario
from .draws import Distribution, Draw, draws
from .executors import Executor, LocalExecutor
from .settings import method_of, validate_settings
from .table import arrow_table, make_row, write_table

__all__ = ["CampaignResult", "run_campaign", "run_task"]

try:  # the command line's SIGINT handling (issue 15), where present
    from ..interrupts import check as _interrupt_check
except ImportError:  # pragma: no cover - without it SIGINT raises KeyboardInterrupt at once

    def _interrupt_check() -> None:
        return None


SPEC_FILE = "campaign.json"
RUNS = "runs"
_FORMAT = 1


@dataclass(frozen=True, eq=False)
class CampaignResult:
    """A finished campaign.

    Attributes
    ----------
    rows
        One dict per (draw, method), in draw then method order (the table's rows).
    table
        The same as a :class:`pyarrow.Table` (``DIR/table.parquet`` holds it).
    summary
        The statistics (:func:`~.summary.summarize`; ``DIR/summary.json``).
    out
        The campaign folder, or None (nothing written).
    n_run, n_skipped
        Runs done by this call; runs found finished in ``out`` and skipped.
    """

    rows: list[dict[str, Any]]
    table: Any
    summary: dict[str, Any]
    out: Path | None
    n_run: int
    n_skipped: int

    @property
    def n_failed(self) -> int:
        """Rows whose status is ``failed`` or ``diverged``."""
        return sum(r["status"] in ("failed", "diverged") for r in self.rows)


def _run_name(index: int, method: str) -> str:
    return f"{index:05d}_{method}.json"


def run_task(task: Mapping[str, Any]) -> dict[str, Any]:
    """Run one (draw, method) in this process: its outcome, never an exception.

    ``task`` holds ``table`` (the draw's whole scenario table, the method's
    settings merged in) and ``method`` (``<controller>_<planner>[_<allocator>]``,
    optionally ``@<tag>``). Returns ``status``,
    ``message``, ``metrics`` (NaN for a run that raised, status ``failed``).
    """
    from ..sim import build_method, metrics
    from ..sim.compare import parse_method

    t0 = time.perf_counter()
    try:
        scenario = Scenario.from_table(task["table"])
        controller, planner, allocator = parse_method(method_of(task["method"]))
        result = build_method(scenario, planner, controller, allocator).run()
        values = metrics(result)
        status, message = result.status, result.message
    except (KeyboardInterrupt, SystemExit):
        raise
    except Exception as exc:  # a run that raises is a failed row, not a lost campaign
        values = dict.fromkeys(METRIC_UNITS, float("nan"))
        values["wall_s"] = time.perf_counter() - t0
        status, message = "failed", f"{type(exc).__name__}: {exc}"[:500]
    return {"index": task["index"], "method": task["method"], "status": status,
            "message": message, "metrics": values}  # fmt: skip


def _components(method: str) -> dict[str, str]:
    from ..sim.compare import parse_method

    controller, planner, allocator = parse_method(method_of(method))
    return {"planner": planner, "controller": controller, "allocator": allocator,
            "estimator": "ekf"}  # fmt: skip


def _spec(scenario: Scenario, methods: Sequence[str], seed: int,
          vary: Mapping[str, Distribution],
          settings: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:  # fmt: skip
    return {
        "format": _FORMAT,
        "scenario": dict(scenario.table),
        "methods": list(methods),
        "seed": seed,
        "vary": {k: str(v) for k, v in sorted(vary.items())},
        "settings": {m: settings[m] for m in methods if m in settings},
    }


def _merged_spec(out: Path, spec: dict[str, Any]) -> dict[str, Any]:
    """``spec`` with the methods (and their settings) of earlier calls on ``out`` kept."""
    path = out / SPEC_FILE
    if not path.is_file():
        return spec
    old = read_json(path, "out")
    methods = list(dict.fromkeys([*old.get("methods", []), *spec["methods"]]))
    settings = {**old.get("settings", {}), **spec["settings"]}
    return {**spec, "methods": methods,
            "settings": {m: settings[m] for m in methods if m in settings}}  # fmt: skip


def _check_spec(out: Path, spec: Mapping[str, Any]) -> None:
    """The folder's campaign must be this one (runs may be added)."""
    path = out / SPEC_FILE
    if not path.is_file():
        return
    old = read_json(path, "out")
    same = isinstance(old, dict) and all(
        json.dumps(old.get(k), sort_keys=True) == json.dumps(spec[k], sort_keys=True)
        for k in ("format", "scenario", "seed", "vary")
    )
    if not same:
        raise ConfigError(
            "out", f"{out} holds a campaign of another scenario, seed or --vary; use another folder"
        )


def run_campaign(
    scenario: Scenario,
    methods: Sequence[str],
    draws_or_n: Sequence[Draw] | int,
    executor: Executor | None = None,
    out: str | Path | None = None,
    progress: bool | Callable[[int, int, int], None] = False,
    *,
    seed: int = 0,
    vary: Mapping[str, Distribution] | None = None,
    settings: Mapping[str, Mapping[str, Any]] | None = None,
    pairs: Sequence[tuple[str, str]] | None = None,
    figures: bool = True,
) -> CampaignResult:
    """Run ``methods`` on the same draws of ``scenario``; resumable in ``out``.

    Parameters
    ----------
    scenario
        The base scenario (:func:`uvms_opt.sim.load`).
    methods
        Method labels ``<controller>_<planner>[_<allocator>][@<tag>]`` (at least one).
    draws_or_n
        The draws (:func:`~.draws.draws`), or their number N: draws 0..N−1 of
        ``seed`` with ``vary``.
    executor
        Where the runs execute (:mod:`~.executors`); default local processes,
        one per core.
    out
        The campaign folder: ``campaign.json``, ``runs/``, ``table.parquet``,
        ``summary.json``, ``summary.md``, ``figures/``. A run already in
        ``runs/`` is skipped. None: nothing written.
    progress
        True: a tqdm bar on stderr (runs done, failures, time left); or a
        callable ``(done, total, failed)`` after each run.
    seed, vary
        The campaign's seed and the distributions replacing the defaults
        (recorded in ``campaign.json``; used to draw when ``draws_or_n`` is N).
    settings
        Method label → its own scenario changes (``controller``, ``estimator``,
        ``planner`` tables), merged over ``scenario`` before each draw's changes;
        recorded in ``campaign.json`` and, as the whole scenario table, in each
        run's record. A run file found in ``out`` whose scenario differs from the
        one this call would run is an error (field ``out``), not a skipped run.
    pairs
        The pairs (a, b) summarized; None: every pair of ``methods``.
    figures
        Whether ``DIR/figures/`` is written.

    Raises
    ------
    ParameterError
        An unknown method (field ``method``), an empty method list, settings
        of a method not in ``methods`` or of another table (field ``settings``),
        or a (draw, method) whose scenario is invalid (its field), before any run.
    ConfigError
        Field ``out``: the folder holds another campaign.
    """
    from ..sim.compare import parse_method
    from .summary import summarize, write_summary

    methods = list(dict.fromkeys(methods))
    if not methods:
        raise ParameterError("methods", "expected at least one method")
    for m in methods:
        parse_method(method_of(m))
    settings = validate_settings(settings or {}, methods)
    _check_portable(scenario)
    vary = dict(vary or {})
    duration = _duration(scenario)
    if isinstance(draws_or_n, int):
        the_draws = draws(draws_or_n, seed, scenario.sensors.noise.mean, duration, vary)
    else:
        the_draws = list(draws_or_n)
    current = scenario.plant.current == "paper"
    gravity = scenario.parameters.environment.gravity
    bases = {m: merge_scenario(scenario.table, settings[m]) if m in settings else scenario.table
             for m in methods}  # fmt: skip
    tables: dict[tuple[int, str], dict[str, Any]] = {}
    for d in the_draws:  # every (draw, method)'s scenario validated before any run
        changes = d.changes(current, gravity)
        plain = merge_scenario(scenario.table, changes)
        Scenario.from_table(plain)
        for m in methods:
            if m in settings:
                tables[(d.index, m)] = table = merge_scenario(bases[m], changes)
                _validate(table, m)
            else:
                tables[(d.index, m)] = plain
    root = None if out is None else Path(out)
    finished: dict[tuple[int, str], dict[str, Any]] = {}
    if root is not None:
        spec = _spec(scenario, methods, seed, vary, settings)
        _check_spec(root, spec)
        (root / RUNS).mkdir(parents=True, exist_ok=True)
        atomic_write_json(root / SPEC_FILE, _merged_spec(root, spec))
        for d in the_draws:
            for m in methods:
                path = root / RUNS / _run_name(d.index, m)
                if path.is_file():
                    rec = read_json(path, str(path))
                    if _jsonable(rec.get("scenario")) != _jsonable(tables[(d.index, m)]):
                        raise ConfigError(
                            "out", f"{path} was run with other settings of {m!r}; use another "
                            "folder or another label"
                        )  # fmt: skip
                    finished[(d.index, m)] = rec["row"]
    by_index = {d.index: d for d in the_draws}
    tasks = [
        {"index": d.index, "method": m, "table": tables[(d.index, m)]}
        for d in the_draws for m in methods if (d.index, m) not in finished
    ]  # fmt: skip
    bounds = (scenario.plant.max_thrust, scenario.plant.max_torque)
    total, skipped = len(the_draws) * len(methods), len(finished)
    bar = _bar(progress, total, skipped)
    n_failed = sum(r["status"] in ("failed", "diverged") for r in finished.values())
    own = executor is None
    ex: Executor = LocalExecutor() if executor is None else executor
    try:
        for outcome in ex.imap_unordered(run_task, tasks) if tasks else ():
            d = by_index[outcome["index"]]
            row = make_row(d, outcome, bounds)
            if root is not None:
                record = {
                    "scenario": tables[(d.index, outcome["method"])],
                    "components": _components(outcome["method"]),
                    "seed": d.seed, "method": outcome["method"], "status": row["status"],
                    "message": row["message"], "metrics": outcome["metrics"],
                    "units": METRIC_UNITS, "draw": d.record(), "row": row,
                }  # fmt: skip
                atomic_write_json(root / RUNS / _run_name(d.index, outcome["method"]), record)
            finished[(d.index, outcome["method"])] = row
            n_failed += row["status"] in ("failed", "diverged")
            if bar is not None:
                bar(len(finished), total, n_failed)
            _interrupt_check()  # SIGINT: stop between runs; the finished ones are kept
    finally:
        if own:
            ex.close()
        if hasattr(bar, "close"):
            bar.close()  # type: ignore[union-attr]
    rows = [finished[(d.index, m)] for d in the_draws for m in methods]
    table = arrow_table(rows)
    summary = summarize(rows, methods, bounds, seed=seed, pairs=pairs)
    if root is not None:
        write_table(root / "table.parquet", table)
        write_summary(root, summary, rows, methods, figures=figures)
    return CampaignResult(rows, table, summary, root, len(tasks), skipped)


def _validate(table: Mapping[str, Any], method: str) -> None:
    """A method's scenario: its errors name the method's settings (field ``settings.<m>.…``)."""
    try:
        Scenario.from_table(table)
    except ParameterError as exc:
        raise ParameterError(f"settings.{method}.{exc.field}", exc.message) from None


def _jsonable(x: Any) -> Any:
    """``x`` as it reads back from JSON (tuples as lists), for comparing a record."""
    return json.loads(json.dumps(x))


def _check_portable(scenario: Scenario) -> None:
    """Refuse objects given from Python, which a scenario table cannot hold.

    A campaign's runs are built from their scenario table alone (in other
    processes, and by ``uvms-opt simulate`` of a run file; docs/robustness.md,
    *Running one*).
    """
    given = {
        "model": "its UVMS was given from Python (with_parameters): name a parameter file in "
        "the scenario's model key instead",
        "trajectory": "its trajectory was given from Python (with_trajectory): describe it by "
        "a [trajectory] table of a registered kind instead",
    }
    for key, why in given.items():
        entry = scenario.table.get(key)
        if isinstance(entry, Mapping) and entry.get("kind") == "given":
            raise ParameterError(
                "scenario", f"a campaign runs each draw from its scenario table, and {why}"
            )


def _duration(scenario: Scenario) -> float:
    """The run's duration [s]: the scenario's, else its reference's."""
    if scenario.duration is not None:
        return float(scenario.duration)
    from ..sim.method import nominal_model

    model = nominal_model(scenario)
    rot, pos = model.end_effector_pose(model.initial_state()[0])
    return float(scenario.planner.trajectory.build(pos, rot).duration)


class _Bar:
    """A tqdm bar on stderr: runs done, failures, time left."""

    def __init__(self, total: int, initial: int) -> None:
        from tqdm import tqdm

        self._bar = tqdm(total=total, initial=initial, unit="run", file=sys.stderr,
                         dynamic_ncols=True, desc="campaign")  # fmt: skip

    def __call__(self, done: int, total: int, failed: int) -> None:
        self._bar.n = done
        self._bar.set_postfix(failed=failed, refresh=False)
        self._bar.refresh()

    def close(self) -> None:
        self._bar.close()


def _bar(
    progress: bool | Callable[[int, int, int], None], total: int, initial: int
) -> Callable[[int, int, int], None] | None:
    if progress is True:
        return _Bar(total, initial)
    if callable(progress):
        return progress
    return None
