"""The second breaker review of issue 15: each open defect reproduced and its answer asserted.

Ctrl-C of a campaign with local workers, the campaign's bounds and ``--vary``
gaps, stale campaign figures, the record of the planner that ran, and bad
arguments to ``build_method``, ``Method.run``, the allocators, the fuzzy
compensator's ε and the parameter file's joint names (docs/reliability.md).
"""

import json
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

from uvms_opt.allocation import PseudoInverseAllocator, QPAllocator
from uvms_opt.campaign.draws import MAX_RUNS, draws, parse_vary
from uvms_opt.campaign.executors import LocalExecutor, WorkerError
from uvms_opt.campaign.figures import write_figures
from uvms_opt.campaign.runner import run_campaign
from uvms_opt.campaign.summary import summarize, write_summary
from uvms_opt.exceptions import ParameterError, UvmsError
from uvms_opt.model.parameters import parameters_from_dict
from uvms_opt.sim import build_method, load
from uvms_opt.sim.components import recorded_table
from uvms_opt.sim.method import nominal_model
from uvms_opt.sim.metrics import METRIC_UNITS

PAPER = Path(__file__).resolve().parents[1] / "uvms_opt" / "data" / "paper_uvms.toml"


# ------------------------------------------------------------------ 1. Ctrl-C, 2 workers


def test_ctrl_c_of_a_campaign_with_two_workers_is_one_line_and_exit_130(tmp_path):
    # before: workers printed KeyboardInterrupt tracebacks, the main died with
    # BrokenProcessPool, exit 1
    src = tmp_path / "s.toml"
    src.write_text('base = "line"\nduration = 1\n')
    out = tmp_path / "X"
    cmd = [
        sys.executable,
        "-m",
        "uvms_opt",
        "campaign",
        "--scenario",
        str(src),
        "--methods",
        "proposed_c1,idc_c1",
        "--runs",
        "6",
        "--workers",
        "2",
        "--out",
        str(out),
    ]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, start_new_session=True
    )  # its own process group, as a terminal's
    t0 = time.monotonic()
    try:
        while time.monotonic() - t0 < 20.0 and proc.poll() is None:
            if (out / "runs").is_dir() and any((out / "runs").glob("*.json")):
                break  # a run finished: the interrupt lands with workers mid-run
            time.sleep(0.1)
        assert proc.poll() is None, "the campaign ended before the interrupt"
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the whole group, workers too
        _, err_b = proc.communicate(timeout=max(5.0, 28.0 - (time.monotonic() - t0)))
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    err = err_b.decode()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert "BrokenProcessPool" not in err
    lines = [x for x in err.replace("\r", "\n").splitlines() if x.strip()]
    assert lines[-1] == "uvms-opt: interrupted"
    assert sum("interrupted" in x for x in lines) == 1
    runs = sorted((out / "runs").glob("*.json"))
    assert 1 <= len(runs) < 12  # the finished runs are kept, complete
    for path in runs:
        assert json.loads(path.read_text())["status"] in ("ok", "degraded")


def test_a_worker_that_dies_is_one_uvms_error_not_broken_process_pool():
    ex = LocalExecutor(1)
    try:
        with pytest.raises(WorkerError, match=r"^workers: a worker process ended abruptly"):
            list(ex.imap_unordered(os._exit, [3]))  # the worker process ends under the task
    finally:
        ex.close()
    assert issubclass(WorkerError, UvmsError)


# ------------------------------------------------------------------ 2. the number of draws


def test_draws_and_run_campaign_bound_the_number_of_runs():
    with pytest.raises(ParameterError, match=rf"^runs: expected an integer in \[1, {MAX_RUNS}\]"):
        draws(MAX_RUNS + 1, 0, np.zeros(9), 1.0)
    assert len(draws(3, 0, np.zeros(9), 1.0)) == 3
    with pytest.raises(ParameterError) as info:  # before: built 10**7 draws first
        run_campaign(load("line"), ["proposed_c1"], 10**7)
    assert info.value.field == "runs"


# ------------------------------------------------------------------ 3. --vary gaps


@pytest.mark.parametrize(
    ("text", "field", "words"),
    [
        ("payload_mass=1,payload_mass=2", "vary", "'payload_mass' given twice"),
        ("uncertainty_sign=uniform(-1, 1)", "vary.uncertainty_sign", "only -1 and 1"),
        ("uncertainty_sign=choice(-1, 0.5)", "vary.uncertainty_sign", "only -1 and 1"),
        ("uncertainty_sign=2", "vary.uncertainty_sign", "only -1 and 1"),
        ("fault_at=uniform(0.5, 1.5)", "vary.fault_at", "[0, 1]"),
        ("fault_at=-0.1", "vary.fault_at", "[0, 1]"),
        ("fault_at=normal(0.5, 0.1)", "vary.fault_at", "[0, 1]"),
        ("", "vary", "empty"),
        ("  ", "vary", "empty"),
    ],
)
def test_vary_gaps_are_refused_at_parse_time(text, field, words):
    with pytest.raises(ParameterError) as info:
        parse_vary(text)
    assert info.value.field == field and words in str(info.value)
    assert "\n" not in str(info.value)


def test_valid_signs_and_fractions_still_parse():
    got = parse_vary("uncertainty_sign=choice(-1, 1),fault_at=uniform(0, 1),offset_sign=1")
    assert set(got) == {"uncertainty_sign", "fault_at", "offset_sign"}


def test_the_cli_refuses_an_empty_vary(tmp_path, capsys):
    from uvms_opt.cli import main

    src = tmp_path / "s.toml"
    src.write_text('base = "line"\nduration = 1\n')
    code = main(
        [
            "campaign",
            "--scenario",
            str(src),
            "--methods",
            "proposed_c1",
            "--runs",
            "1",
            "--vary",
            "",
            "--out",
            str(tmp_path / "c"),
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err == ["uvms-opt: error: vary: empty; expected NAME=DIST[,NAME=DIST...]"]
    assert not (tmp_path / "c" / "runs").exists()


# ------------------------------------------------------------------ 4. stale figures


def _rows(methods):
    k = next(iter(METRIC_UNITS))
    return [
        {
            "index": i,
            "method": m,
            "seed": i,
            "status": "ok",
            "message": "",
            "within_bounds": True,
            k: float(i + j),
            "payload_mass": 0.5 * i,
        }
        for i in range(4)
        for j, m in enumerate(methods)
    ], [k]


def test_a_rerun_with_fewer_methods_removes_the_figures_it_does_not_write(tmp_path):
    folder = tmp_path / "figures"
    rows, metrics = _rows(["a", "b"])
    two = {p.name for p in write_figures(folder, rows, ["a", "b"], metrics)}
    assert {"paired_differences.png", "vs_payload_mass.png"} <= two
    (folder / "vs_current_scale.png").write_bytes(b"old")  # an earlier campaign's parameter
    (folder / "notes.png").write_bytes(b"mine")  # not the campaign's: kept
    rows, metrics = _rows(["a"])
    one = {p.name for p in write_figures(folder, rows, ["a"], metrics)}
    assert "paired_differences.png" not in one
    on_disk = {p.name for p in folder.iterdir()}
    assert on_disk == one | {"notes.png"}
    # a summary written without figures leaves none of the campaign's behind
    summary = summarize(rows, ["a"], (1.0, 1.0), metrics=metrics)
    write_summary(tmp_path, summary, rows, ["a"], figures=False)
    assert {p.name for p in folder.iterdir()} == {"notes.png"}


# ------------------------------------------------------------------ 5. the planner recorded


def test_the_record_carries_the_variant_that_ran(tmp_path):
    table = load("line").table
    assert table["planner"]["variant"] == "c1"  # the shipped scenario sets it
    assert recorded_table(table, "c2")["planner"]["variant"] == "c2"
    assert recorded_table(table, "pinv")["planner"]["variant"] == "pinv"
    assert recorded_table(table, "hqp")["planner"]["variant"] == "c1"
    assert recorded_table(table, "trajopt") == table  # not a closed-form variant
    assert table["planner"]["variant"] == "c1"  # the scenario itself is not changed
    sc = load("line", {"duration": 0.2})
    res = build_method(sc, "c2", "idc", warm=False).run()
    assert res.config["components"]["planner"] == "c2"
    assert res.config["scenario"]["planner"]["variant"] == "c2"  # before: "c1"


def test_the_shipped_scenarios_and_tuning_files_do_not_set_a_contradicting_variant():
    root = Path(__file__).resolve().parents[1]
    for path in sorted((root / "uvms_opt" / "data" / "scenarios").glob("*.toml")):
        plan = tomllib.loads(path.read_text()).get("planner", {})
        assert plan.get("variant", "c1") == "c1", path
    for path in sorted((root / "docs" / "data" / "tuning").glob("*.json")):
        assert '"variant"' not in path.read_text(), path


# ------------------------------------------------------------------ 6. build_method, run


@pytest.mark.parametrize("bad", [5, 3.5, "ab", ([0.0] * 9,), (["a"] * 9, [0.0] * 9)])
def test_build_method_refuses_a_bad_initial_state_in_one_line(bad):
    with pytest.raises(ParameterError) as info:
        build_method(load("line"), initial_state=bad, warm=False)
    assert info.value.field.startswith("initial_state") and "\n" not in str(info.value)
    assert "9 finite numbers" in str(info.value)


def test_build_method_refuses_joints_beyond_their_limits():
    xi0 = np.zeros(9)
    xi0[7] = 3.0  # rad: joint 2's limits are [-150, 30] deg
    with pytest.raises(ParameterError) as info:
        build_method(load("line"), initial_state=(xi0, np.zeros(9)), warm=False)
    assert info.value.field == "initial_state xi0[7]"
    assert "joint 2 must lie in [-150, 30] deg" in str(info.value)
    xi0[7] = np.radians(-20.0)  # inside: accepted
    build_method(load("line", {"duration": 0.1}), initial_state=(xi0, np.zeros(9)), warm=False)


def test_run_refuses_observers_that_are_not_observers_and_keeps_the_method():
    m = build_method(load("line", {"duration": 0.1}), warm=False)
    with pytest.raises(ParameterError, match=r"^observers: expected"):
        # before: TypeError: 'int' object is not iterable
        m.run(observers=5)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=r"^observers: "):
        m.run(observers="ab")  # type: ignore[arg-type]
    seen: list[object] = []
    assert m.run(observers=seen.append).status in ("ok", "degraded")  # one callable is fine
    assert seen


# ------------------------------------------------------------------ 7. allocators


def test_allocators_name_a_bad_argument():
    th = nominal_model(load("line")).thrusters
    with pytest.raises(ParameterError, match=r"^thrusters: expected a ThrusterModel"):
        QPAllocator(None)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=r"^thrusters: expected a ThrusterModel"):
        PseudoInverseAllocator(None)  # type: ignore[arg-type]
    for bad in (5, "abc", {"actuator": 1}):
        with pytest.raises(ParameterError, match=r"^fault: expected a FaultMask, a Fault"):
            QPAllocator(th, fault=bad)  # type: ignore[arg-type]
    from uvms_opt.allocation.faults import Fault

    assert len(QPAllocator(th, fault=Fault(1, 0.0)).faults) == 1


# ------------------------------------------------------------------ 8. ε's field


def test_fuzzy_epsilon_names_the_scenario_field(tmp_path, capsys):
    with pytest.raises(ParameterError) as info:
        build_method(
            load("line", {"controller": {"fuzzy": {"epsilon": [0, 0, 0, 1, 0, 0, 0, 0, 0]}}}),
            warm=False,
        )
    assert str(info.value) == "controller.fuzzy.epsilon[3]: must be 0 (roll, not actuated), got 1.0"


# ------------------------------------------------------------------ 9. joint names


def test_duplicate_joint_names_are_refused():
    d = tomllib.loads(PAPER.read_text())
    parameters_from_dict(d)
    d["manipulator"]["joints"][2]["name"] = d["manipulator"]["joints"][0]["name"]
    with pytest.raises(ParameterError) as info:
        parameters_from_dict(d)
    assert info.value.field == "manipulator.joints[2].name"
    assert "already the name of joints[0]" in str(info.value)
