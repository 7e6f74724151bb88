"""Saturation is not health: a run saturated in most periods is ``degraded`` (issue 15).

A period is saturated when its allocation is ``saturated`` and leaves more than
1 % of the command unrealized (``uvms_opt/sim/status.py``); a run is
``degraded`` when more than ``max_saturated_fraction`` (default 0.75) of its
periods are.
"""

import json
import math

import numpy as np
import pytest

from uvms_opt.cli import main
from uvms_opt.exceptions import ParameterError
from uvms_opt.sim import load, simulate
from uvms_opt.sim.status import (
    MAX_SATURATED_FRACTION,
    SATURATION_TOLERANCE,
    assess,
    saturated_periods,
)
from uvms_opt.sim.storage import run_record

# The line with actuators too weak for it: every allocation saturates, the error stays
# within ee_error_limit (0.34 m with QP allocation), no planner step fails.
WEAK = {"duration": 5.0, "plant": {"max_thrust": 5.0, "max_torque": 3.0}}
WEAK_TOML = """name = "weak"
base = "line"
duration = 5.0
[plant]
max_thrust = 5.0
max_torque = 3.0
"""


def test_a_period_is_saturated_when_a_bound_leaves_the_command_unrealized():
    u_c = np.array([[10.0, 0.0], [10.0, 0.0], [10.0, 0.0], [10.0, 0.0], [math.nan, 0.0]])
    tau = np.array([[10.0, 0.0], [9.95, 0.0], [5.0, 0.0], [5.0, 0.0], [0.0, 0.0]])
    status = np.array(["ok", "saturated", "saturated", "infeasible", "saturated"])
    mask = saturated_periods(status, u_c, tau, np.array([True, False]))
    # a bound active at 0.5 % of the command: the allocator doing its job; 50 %: saturated;
    # a failed allocation is counted as failed, not here; a NaN residual is not realized
    assert mask.tolist() == [False, False, True, False, True]
    assert 0.005 < SATURATION_TOLERANCE < 0.5
    # the unactuated row (roll) is no residual: u_c there is never realized by design
    roll = saturated_periods(np.array(["saturated"]), np.array([[10.0, 3.0]]),
                             np.array([[10.0, 0.0]]), np.array([True, False]))  # fmt: skip
    assert roll.tolist() == [False]


def test_assess_degrades_beyond_the_fraction_and_says_so():
    n = 8
    planner, alloc, err = np.array(["ok"] * n), np.array(["saturated"] * n), np.zeros(n)
    for k, degraded in ((6, False), (7, True), (8, True)):
        mask = np.arange(n) < k  # 6/8 = 0.75 is not above the default
        h = assess(planner, alloc, err, saturated=mask)
        assert h.n_allocation_saturated == k and h.degraded is degraded
        assert h.max_saturated_fraction == MAX_SATURATED_FRACTION
    assert h.message == "8 of 8 periods saturated (1 > max_saturated_fraction 0.75)"
    assert not assess(planner, alloc, err, saturated=mask, saturated_limit=1.0).degraded
    assert not assess(planner, alloc, err).degraded  # no mask: nothing counted


def test_every_allocation_saturated_is_degraded_not_ok():
    r = simulate(load("line", WEAK), planner="c1", allocator="qp")
    h = r.health
    assert h.n_steps == 251 and h.n_allocation_saturated == 251
    # nothing else is wrong: it is the saturation alone that degrades the run
    assert h.n_allocation_failed == h.n_planner_failed == 0
    assert h.max_ee_error_position < h.ee_error_limit
    assert r.status == "degraded" and not r.ok and r.completed
    assert r.message == "251 of 251 periods saturated (1 > max_saturated_fraction 0.75)"
    rec = run_record(r)
    assert rec["status"] == "degraded"
    assert rec["health"]["n_allocation_saturated"] == 251
    assert rec["health"]["max_saturated_fraction"] == MAX_SATURATED_FRACTION


def test_the_pseudo_inverse_saturated_throughout_is_degraded_too():
    r = simulate(load("line", WEAK), planner="c1", allocator="pinv")
    assert r.health.n_allocation_saturated == 251 and r.status == "degraded"


def test_max_saturated_fraction_is_a_checked_scenario_key():
    r = simulate(load("line", {**WEAK, "max_saturated_fraction": 1.0}), planner="c1",
                 allocator="qp")  # fmt: skip
    assert r.status == "ok" and r.health.n_allocation_saturated == 251
    for bad in (-0.1, 1.5, "0.5", float("nan"), True):
        with pytest.raises(ParameterError) as info:
            load("line", {"max_saturated_fraction": bad})
        assert str(info.value).startswith("max_saturated_fraction: ")


def test_a_healthy_run_has_no_saturated_period():
    r = simulate(load("line", {"duration": 2.0}))
    assert r.status == "ok" and r.health.n_allocation_saturated == 0


def test_the_cli_exits_1_for_a_saturated_run(tmp_path, capsys):
    src = tmp_path / "weak.toml"
    src.write_text(WEAK_TOML)
    out = tmp_path / "sim"
    args = ["simulate", "--scenario", str(src), "--allocator", "qp", "--out", str(out)]
    assert main(args) == 1
    rec = json.loads((out / "weak_proposed_c1_qp.json").read_text())
    assert rec["status"] == "degraded" and rec["health"]["n_allocation_saturated"] == 251
    assert "251 of 251 periods saturated" in capsys.readouterr().out
