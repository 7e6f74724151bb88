"""A run's status is honest: ``degraded`` with counts in the result, record and CLI (issue 15)."""

import json

import numpy as np
import pytest

from uvms_opt.cli import main
from uvms_opt.exceptions import ParameterError
from uvms_opt.sim import load, metrics, simulate
from uvms_opt.sim.status import EE_ERROR_LIMIT, assess
from uvms_opt.sim.storage import run_record

# The example: a 100 kg payload (981 N in water) and 1 mN of thrust, 5 s of the line.
HOPELESS = {
    "duration": 5.0,
    "plant": {"payload_mass": 100.0, "payload_net_weight": 981.0, "max_thrust": 1e-3},
}
HOPELESS_TOML = """name = "hopeless"
base = "line"
duration = 5.0
[plant]
payload_mass = 100.0
payload_net_weight = 981.0
max_thrust = 1e-3
"""


def test_assess_counts_each_kind_of_trouble():
    planner = np.array(["optimal", "relaxed", "relaxed", "infeasible", "failed: x", "ok"])
    alloc = np.array(["ok", "saturated", "infeasible", "failed: nan", "ok", "invalid input: u_c"])
    h = assess(planner, alloc, np.array([0.0, 0.1, 0.2, 0.3, 0.2, 0.1]), limit=0.25)
    assert (h.n_steps, h.n_planner_relaxed, h.n_planner_infeasible, h.n_planner_failed) == (
        6, 2, 1, 1,
    )  # fmt: skip
    assert h.n_allocation_failed == 3 and h.max_ee_error_position == 0.3 and h.degraded
    assert h.message == (
        "2 of 6 planner steps relaxed; 1 of 6 planner steps infeasible; 1 of 6 planner "
        "steps failed; 3 of 6 allocations failed; max |p_E - p_Ed| 0.3 m > ee_error_limit 0.25 m"
    )
    clean = assess(np.array(["ok"] * 3), np.array(["saturated"] * 3), np.zeros(3))
    assert not clean.degraded and clean.message == "" and clean.ee_error_limit == EE_ERROR_LIMIT
    assert assess(np.array(["ok"]), np.array(["ok"]), np.array([np.nan])).degraded


def test_the_hopeless_payload_is_degraded_not_ok():
    r = simulate(load("line", HOPELESS), planner="hqp")
    assert r.status == "degraded" and not r.ok and r.completed
    assert metrics(r)["iae_pos"] > 40.0  # the 50 m·s
    h = r.health
    assert h.n_steps == 251 and h.n_planner_infeasible > 0 and h.n_planner_relaxed > 0
    assert h.max_ee_error_position > 10.0
    assert f"{h.n_planner_infeasible} of 251 planner steps infeasible" in r.message
    rec = run_record(r)
    assert rec["status"] == "degraded" and rec["message"] == r.message
    assert rec["health"]["n_planner_infeasible"] == h.n_planner_infeasible
    assert rec["health"]["ee_error_limit"] == EE_ERROR_LIMIT


def test_a_clean_run_stays_ok_with_zero_counts():
    r = simulate(load("line", {"duration": 2.0}))
    assert r.status == "ok" and r.ok and r.message == ""
    h = r.health
    assert h.n_planner_relaxed == h.n_planner_infeasible == h.n_allocation_failed == 0
    assert 0.0 < h.max_ee_error_position < EE_ERROR_LIMIT


def test_ee_error_limit_is_a_checked_scenario_key():
    r = simulate(load("line", {"duration": 2.0, "ee_error_limit": 1e-3}))
    assert r.status == "degraded" and "> ee_error_limit 0.001 m" in r.message
    for bad in (0.0, -1.0, "0.1", float("inf"), 1e9):
        with pytest.raises(ParameterError) as info:
            load("line", {"ee_error_limit": bad})
        assert "ee_error_limit" in str(info.value)


def test_the_cli_exit_status_says_degraded(tmp_path, capsys):
    src = tmp_path / "hopeless.toml"
    src.write_text(HOPELESS_TOML)
    out = tmp_path / "sim"
    assert main(["simulate", "--scenario", str(src), "--planner", "hqp", "--out", str(out)]) == 1
    rec = json.loads((out / "hopeless_proposed_hqp.json").read_text())
    assert rec["status"] == "degraded" and rec["health"]["n_planner_infeasible"] > 0
    assert "proposed_hqp: degraded (" in capsys.readouterr().out
    cmp_out = tmp_path / "cmp"
    args = ["compare", "--scenario", str(src), "--methods", "proposed_c1,proposed_hqp"]
    assert main([*args, "--no-series", "--out", str(cmp_out)]) == 1
    c = json.loads((cmp_out / "comparison.json").read_text())["scenarios"]["hopeless"]
    for m in ("proposed_c1", "proposed_hqp"):
        assert c["status"][m].startswith("degraded: "), c["status"][m]
        assert c["health"][m]["max_ee_error_position"] > 10.0
    assert c["health"]["proposed_hqp"]["n_planner_infeasible"] > 0
    md = (cmp_out / "comparison.md").read_text()
    assert "| degraded: " in md
    text = capsys.readouterr().out
    assert "2 run(s) not ok:" in text and "hopeless/proposed_hqp: degraded: " in text
