"""Benchmarks' machinery: recording, the problem-set format, solving, the CLI (smoke tests)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import qpsolvers

from uvms_opt.bench import problems as bp
from uvms_opt.bench import solvers as bs
from uvms_opt.cli import main
from uvms_opt.sim import build_method, load, simulate


@pytest.fixture(scope="module")
def recorded() -> tuple[list[bp.QPRecord], object, object]:
    sc = load("line", {"duration": 2.0})
    plain = simulate(sc, "hqp", "proposed", "qp")
    rec = bp.Recorder()
    method = build_method(sc, "hqp", "proposed", "qp")
    recorded_run = method.run(observers=[rec])
    assert method.source.planner.observer is None  # unhooked after the run
    return rec.records, plain, recorded_run


def test_recording_keeps_the_run(recorded) -> None:
    records, plain, run = recorded
    np.testing.assert_array_equal(plain.xi, run.xi)
    np.testing.assert_array_equal(plain.f_command, run.f_command)
    origins = {r.origin for r in records}
    assert "allocation" in origins and "hqp level 0" in origins
    n_steps = len(plain.time)
    assert sum(r.origin == "allocation" for r in records) == n_steps
    assert all(r.scenario == "line" for r in records)
    assert max(r.step for r in records) == n_steps - 1
    # the allocation QP is the one the allocator solved: its optimum is the command
    alloc = [r for r in records if r.origin == "allocation"]
    for r in alloc[::25]:
        x, _ = bs.reference_solution(r)
        np.testing.assert_allclose(x, run.f_command[r.step], atol=1e-6)
    assert bp.record(load("line", {"duration": 0.1}))[0].origin == "hqp level 0"


def test_problem_set_round_trip(recorded, tmp_path) -> None:
    records = recorded[0][:40]
    bp.save_problems(records, tmp_path, meta={"test": True})
    index = json.loads((tmp_path / "problems.json").read_text())
    assert index["format"] == bp.FORMAT and len(index["problems"]) == len(records)
    back = bp.load_problems(tmp_path)
    assert [r.name for r in back] == [r.name for r in records]
    for a, b in zip(records, back, strict=True):
        assert a.origin == b.origin and a.step == b.step
        assert a.arrays.keys() == b.arrays.keys()
        for k in a.arrays:
            np.testing.assert_array_equal(a.arrays[k], b.arrays[k])
        assert isinstance(b.problem(), qpsolvers.Problem)


def test_solve_two_backends_and_a_failing_one(recorded, monkeypatch) -> None:
    records = recorded[0][:30]
    outcomes, refs = bs.solve_set(records, ["daqp", "quadprog"], cvxpy=False)
    rows = {s.backend: s for s in bs.summarize(outcomes)}
    assert {"daqp", "daqp warm", "quadprog", "daqp-native"} <= rows.keys()
    assert rows["daqp"].success_rate == 1.0
    assert rows["daqp"].error_max < 1e-8
    assert set(refs.values()) <= {"quadprog", "daqp", "clarabel"}
    assert json.dumps([s.as_dict() for s in rows.values()])  # JSON-ready

    real = qpsolvers.solve_problem

    def broken(problem, solver=None, **kw):
        if solver == "quadprog" and kw.get("initvals", 0) is None:  # not the reference call
            raise RuntimeError("boom")
        return real(problem, solver=solver, **kw)

    monkeypatch.setattr(bs.qpsolvers, "solve_problem", broken)
    outcomes, _ = bs.solve_set(records[:5], ["daqp", "quadprog"], cvxpy=False, native=False)
    bad = [o for o in outcomes if o.backend == "quadprog"]
    assert bad and all(not o.found and "boom" in o.message for o in bad)
    assert bs.summarize(outcomes)[-1].success_rate == 0.0


def test_cli_quick(tmp_path) -> None:
    base = tmp_path / "b"
    for bench in ("solvers", "step", "sim"):  # one folder per benchmark: each is one set
        argv = ["bench", bench, "--quick", "--out", str(base / bench)]
        if bench != "step":
            argv += ["--scenario", "line"]
        assert main(argv) == 0
    for name in ("solvers", "step", "sim"):
        out = base / name
        assert json.loads((out / "manifest.json").read_text())["command"].startswith(
            f"uvms-opt bench {name}"
        )
        record = json.loads((out / f"{name}.json").read_text())
        assert record["command"].startswith(f"uvms-opt bench {name}")
        assert record["machine"]["cpu"] and record["versions"]["numpy"]
        md = (out / f"{name}.md").read_text()
        assert md.startswith("# ") and "| " in md
    out = base / "solvers"
    solvers = json.loads((out / "solvers.json").read_text())
    rows = solvers["summaries"]["all"]
    assert {r["backend"] for r in rows} >= {"daqp", "cvxpy-clarabel"}
    assert all(0.0 <= r["success_rate"] <= 1.0 for r in rows)
    assert (out / "solvers.png").read_bytes()[:4] == b"\x89PNG"
    assert len(bp.load_problems(out / "problems")) == solvers["problems"]
    step = json.loads((base / "step" / "step.json").read_text())
    assert all(math.isfinite(t["median_us"]) for t in step["timings"])
    sim = json.loads((base / "sim" / "sim.json").read_text())
    assert all(r["rtf"] > 0 for r in sim["runs"])
