"""Campaigns: draws, paired runs, executors, resumption, failed rows, the summary's statistics."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from uvms_opt.campaign import (
    DaskExecutor,
    SerialExecutor,
    describe,
    draws,
    paired,
    parse_vary,
    run_campaign,
)
from uvms_opt.exceptions import ParameterError
from uvms_opt.io import read_json
from uvms_opt.sim import build_method, load, metrics
from uvms_opt.sim.compare import parse_method

SHORT = {"duration": 2.0}
METHODS = ["proposed_c1", "idc_c1"]
TIMED = {"wall_s", "compute_us_median", "compute_us_max"}


def _same_rows(a: list[dict], b: list[dict]) -> None:
    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        assert ra.keys() == rb.keys()
        for k in ra:
            if k not in TIMED:
                assert ra[k] == rb[k] or (ra[k] != ra[k] and rb[k] != rb[k]), (k, ra[k], rb[k])


def test_unknown_vary_name_is_one_line_error() -> None:
    with pytest.raises(ParameterError) as info:
        parse_vary("payload_mass=uniform(0,2),wind=normal(1,0.2)")
    msg = str(info.value)
    assert "\n" not in msg and "wind" in msg and "payload_mass" in msg and "current_scale" in msg
    with pytest.raises(ParameterError, match=r"vary\.current_scale"):
        parse_vary(["current_scale=uniform(2,1)"])


def test_draws_are_seeded_per_index_and_per_variable() -> None:
    offsets = load("line").sensors.noise.mean
    a = draws(4, 5, offsets, 30.0)
    b = draws(2, 5, offsets, 30.0, start=2)
    assert a[2] == b[0] and a[3] == b[1]  # a draw depends on (seed, index) only
    c = draws(4, 5, offsets, 30.0, parse_vary("payload_mass=uniform(0,2)"))
    for x, y in zip(a, c, strict=True):  # varying one variable keeps the others' values
        assert x.seed == y.seed
        assert {k: v for k, v in x.values.items() if k != "payload_mass"} == {
            k: v for k, v in y.values.items() if k != "payload_mass"
        }
        assert 0.0 <= y.values["payload_mass"] <= 2.0
    # the defaults: the paper's magnitudes, the signs drawn
    assert {abs(d.values["uncertainty_drag"]) for d in a} == {0.1}
    assert {abs(d.values["offset_x"]) for d in a} == {0.01}
    assert len({d.seed for d in a}) == 4


def test_each_row_is_bit_identical_to_simulate_of_its_saved_record(tmp_path: Path) -> None:
    sc = load("line", SHORT)
    vary = parse_vary("current_phase_deg=uniform(0,360),current_heading_deg=uniform(-180,180)")
    res = run_campaign(sc, METHODS, 2, SerialExecutor(), tmp_path, seed=3, vary=vary)
    assert res.n_run == 4 and res.n_skipped == 0
    for row in res.rows:
        path = tmp_path / "runs" / f"{row['index']:05d}_{row['method']}.json"
        again = load(path)
        ctrl, planner, alloc = parse_method(row["method"])
        m = metrics(build_method(again, planner, ctrl, alloc).run())
        for k, v in m.items():
            if k not in TIMED:
                assert v == row[k], k
        rec = read_json(path)
        assert rec["components"]["controller"] == ctrl and rec["draw"]["index"] == row["index"]
    import pyarrow.parquet as pq

    assert pq.read_table(tmp_path / "table.parquet").equals(res.table)
    assert (tmp_path / "summary.json").is_file() and (tmp_path / "summary.md").is_file()
    assert (tmp_path / "figures" / "distributions.png").is_file()


def test_dask_local_cluster_gives_the_local_table(tmp_path: Path) -> None:
    sc = load("line", SHORT)
    local = run_campaign(sc, METHODS, 2, SerialExecutor(), seed=11)
    ex = DaskExecutor("local:2")
    try:
        dask = run_campaign(sc, METHODS, 2, ex, seed=11)
        pids = ex.warm_up(lambda _: __import__("os").getpid(), None)  # pinned: one per worker
    finally:
        ex.close()
    _same_rows(local.rows, dask.rows)
    assert len(pids) == 2 and len(set(pids)) == 2


def test_a_diverging_run_is_a_failed_row() -> None:
    diverging = {
        "duration": 5.0,
        "controller": {"k1": [1e4] * 9, "k2": [1e3] * 9},
        "plant": {"max_thrust": 1e4, "max_torque": 1e4},
    }
    res = run_campaign(load("line", diverging), ["proposed_c1"], 1, SerialExecutor(), seed=1)
    (row,) = res.rows
    assert row["status"] in ("failed", "diverged") and row["message"]
    assert not row["within_bounds"]
    assert res.summary["methods"]["proposed_c1"]["failure_rate"] == 1.0


def test_a_killed_campaign_resumes_with_no_run_missing_or_repeated(tmp_path: Path) -> None:
    out = tmp_path / "camp"
    script = textwrap.dedent(f"""
        from uvms_opt.sim import load
        from uvms_opt.campaign import run_campaign, SerialExecutor
        run_campaign(load("line", {{"duration": 2.0}}), {METHODS!r}, 4, SerialExecutor(),
                     {str(out)!r}, seed=2)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script])
    runs = out / "runs"
    deadline = time.time() + 240
    while time.time() < deadline and len(list(runs.glob("*.json")) if runs.is_dir() else []) < 3:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {p.name: p.stat().st_mtime_ns for p in runs.glob("*.json")}
    assert 3 <= len(before) < 8, "the campaign ended before it was killed"
    res = run_campaign(load("line", SHORT), METHODS, 4, SerialExecutor(), out, seed=2)
    after = {p.name: p.stat().st_mtime_ns for p in runs.glob("*.json")}
    assert len(after) == 8 and len(res.rows) == 8
    assert res.n_skipped == len(before) and res.n_run == 8 - len(before)
    assert all(after[n] == t for n, t in before.items())  # none done twice
    assert {(r["index"], r["method"]) for r in res.rows} == {
        (i, m) for i in range(4) for m in METHODS
    }


def test_summary_statistics_on_known_data() -> None:
    d = describe([1.0, 2.0, 3.0, 4.0, 5.0, float("nan")])
    assert d["n"] == 5 and d["median"] == 3.0 and d["iqr"] == 2.0 and d["worst"] == 5.0
    assert d["p5"] == pytest.approx(1.2) and d["p95"] == pytest.approx(4.8)
    rng = np.random.default_rng(0)
    b = rng.normal(10.0, 1.0, 200)
    a = b + 2.0 + rng.normal(0.0, 0.3, 200)  # a true paired shift of 2
    p = paired(a, b, seed=1)
    assert p["ci_low"] < 2.0 < p["ci_high"] and p["ci_high"] - p["ci_low"] < 0.3
    assert p["p_wilcoxon"] < 1e-10
    # all five differences positive: the exact two-sided p is 2 / 2^5
    q = paired([2.0, 4.0, 6.0, 8.0, 10.0], [1.0, 2.0, 3.0, 4.0, 5.0])
    assert q["p_wilcoxon"] == pytest.approx(2 / 32) and q["median"] == 3.0


def test_cli_checks_vary_and_out_first(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from uvms_opt.cli import main

    args = ["campaign", "--methods", "proposed_c1", "--runs", "2", "--out", str(tmp_path / "c")]
    assert main([*args, "--vary", "wind=1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown name 'wind'" in err and "payload_mass" in err
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    assert main([*args[:-1], str(tmp_path / "other")]) == 2
    assert "no campaign.json" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()
