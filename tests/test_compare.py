"""Tests of uvms_opt.sim.compare: findings against each scenario's own bounds and claims."""

from __future__ import annotations

from uvms_opt import load_model
from uvms_opt.planning import HalfSineProfile, HelixPath, Trajectory
from uvms_opt.sim import Scenario, load
from uvms_opt.sim.compare import (
    _METRICS,
    PAPER_BOUNDS,
    PAPER_CLAIMS,
    _findings,
    compare,
    markdown,
    paper_study,
)


def _methods(thrust: float, torque: float) -> dict[str, dict[str, float]]:
    """Metrics of proposed_c1 only, with the given largest demands [N], [N·m]."""
    return {"proposed_c1": {"max_thrust_demand": thrust, "max_torque_demand": torque}}


def _bounds_row(comparison: dict, scenario: str) -> str:
    md = markdown(comparison).split(f"## {scenario}", 1)[1]
    (row,) = [r for r in md.splitlines() if "within" in r]
    return row


def test_the_papers_scenarios_at_the_papers_bounds_carry_its_claim() -> None:
    for name in ("line", "circle"):
        f = _findings(_methods(59.0, 2.9), name, PAPER_BOUNDS[name])
        assert f["measured_reduction_pct"]["proposed_c1_within_bounds"] is True
        assert f["paper_claim_within_bounds"] is True
        assert f["bounds"] == {"max_thrust": 60.0, "max_torque": 3.0}
        assert f["paper_claim_pct"] == PAPER_CLAIMS[name]
    f = _findings(_methods(61.0, 2.9), "line", (60.0, 3.0))
    assert f["measured_reduction_pct"]["proposed_c1_within_bounds"] is False


def test_other_bounds_are_measured_against_and_the_paper_never_ran_them() -> None:
    # 30 N is within the paper's 60 N but not within a tightened 22 N
    f = _findings(_methods(30.0, 1.0), "tight", (22.0, 2.0))
    assert f["measured_reduction_pct"]["proposed_c1_within_bounds"] is False
    assert f["bounds"] == {"max_thrust": 22.0, "max_torque": 2.0}
    assert f["paper_claim_within_bounds"] is None
    assert f["paper_claim_pct"] == {}
    # the line's name with bounds of its own is not the paper's run either
    assert _findings(_methods(30.0, 1.0), "line", (40.0, 3.0))["paper_claim_within_bounds"] is None
    # a scenario named like none of the paper's, at the paper's bounds
    assert _findings(_methods(30.0, 1.0), "fault", (60.0, 3.0))["paper_claim_within_bounds"] is None


def test_compare_on_the_tight_scenario_states_its_own_bounds() -> None:
    tight = load("tight")
    assert (tight.plant.max_thrust, tight.plant.max_torque) == (22.0, 2.0)
    result = compare([tight], ["proposed_c1"])
    entry = result["scenarios"]["tight"]
    assert entry["findings"]["bounds"] == {"max_thrust": 22.0, "max_torque": 2.0}
    demand = entry["methods"]["proposed_c1"]["max_thrust_demand"]
    within = entry["findings"]["measured_reduction_pct"]["proposed_c1_within_bounds"]
    assert within is (
        demand <= 22.0 and entry["methods"]["proposed_c1"]["max_torque_demand"] <= 2.0
    )
    row = _bounds_row(result, "tight")
    assert "±22 N / ±2 N·m" in row and "±60 N" not in row
    assert row.endswith(f"| {'yes' if within else 'no'} | — |")
    assert "SPEC" not in markdown(result)


def test_markdown_of_a_papers_scenario_says_paper_yes() -> None:
    f = _findings(_methods(50.0, 2.0), "line", PAPER_BOUNDS["line"])
    units = {k: "" for k in _METRICS}
    comparison = {
        "units": units,
        "scenarios": {"line": {"methods": {}, "status": {}, "findings": f}},
    }
    assert _bounds_row(comparison, "line") == (
        "| proposed_c1's demand B⁺u_c within ±60 N / ±3 N·m | yes | yes |"
    )


def test_paper_study_is_the_content_not_the_name() -> None:
    assert paper_study(load("line")) == ("line", [])
    assert paper_study(load("circle")) == ("circle", [])
    # seed, name and method tuning may differ
    tuned = load("line", {"seed": 3, "name": "mine", "controller": {"T": 0.3}})
    assert paper_study(tuned) == ("line", [])
    assert paper_study(load("line", {"plant": {"current": "none"}})) == (None, ["plant"])
    assert paper_study(load("line", {"planner": {"lam": 0.2}})) == (None, ["planner.lam"])
    assert paper_study(load("tight"))[0] is None


def _helix_line() -> Scenario:
    """The README's example: the line's file on a 3 s helix, keeping the name ``line``."""
    model = load_model()
    pose = model.forward_kinematics(model.initial_state()[0])
    helix = Trajectory(
        HelixPath(pose[:3, 3], [1, 0, 0], [0, 1, 0], 0.3, 0.2),
        HalfSineProfile(1.0, 1.0, 1.0, 0.2),
        pose[:3, :3],
    )
    return load("line", {"duration": 1.0}).with_trajectory(helix)


def test_a_scenario_named_line_on_another_path_gets_no_paper_claims() -> None:
    sc = _helix_line()
    assert sc.name == "line"
    assert paper_study(sc) == (None, ["trajectory", "duration"])
    result = compare([sc], ["proposed_c1", "proposed_c2"])
    f = result["scenarios"]["line"]["findings"]
    assert f["paper_claim_pct"] == {}
    assert f["paper_claim_within_bounds"] is None
    assert "trajectory, duration" in f["paper_note"]
    md = markdown(result)
    (energy,) = [r for r in md.splitlines() if r.startswith("| energy, proposed_c1")]
    assert energy.endswith("| — |") and "48.0" not in md
    assert _bounds_row(result, "line").endswith("| — |")
    assert "Paper: — (not the paper's study" in md


def test_compare_is_exported_and_simulate_says_it_takes_objects() -> None:
    import inspect

    import uvms_opt.sim as sim

    assert "compare" in sim.__all__ and sim.compare is compare
    params = inspect.signature(sim.simulate).parameters
    assert "KinematicPlanner" in str(params["planner"].annotation)
    assert "Controller" in str(params["controller"].annotation)
    doc = " ".join((sim.simulate.__doc__ or "").split())
    assert "hand-built object" in doc and "initial_state=(xi0, zeta0)" in doc
