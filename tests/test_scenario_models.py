"""A scenario on a model of another size, records that repeat a run's model, ``base`` paths.

A 4-joint arm (the paper's with a fourth joint and link) from a scenario's
``model`` file and from ``with_parameters``: sizes follow the model, errors
name the scenario key, pinv, c2 and the HQP run from Python and the CLI.
Saved records on a file (sha256) and on parameters given from Python
(digest). Runs are 1 s long (50 control periods).
"""

import json
import os
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from uvms_opt.cli import main
from uvms_opt.exceptions import ConfigError, ParameterError
from uvms_opt.model import UVMSModel, load_model
from uvms_opt.model.parameters import load_parameters, parameters_digest
from uvms_opt.planning import build_hqp_planner, build_planner, paper_motion_distribution
from uvms_opt.planning.limits import VelocityLimit, default_v_max
from uvms_opt.sim import load, metrics, simulate
from uvms_opt.sim.storage import save_run

DURATION = 1.0
_LINE = (
    '[trajectory]\nkind = "line"\nlength = 0.1\naccel_time = 0.3\ncruise_time = 0.4\n'
    "decel_time = 0.3\n"
)


def _arm4_text() -> str:
    """The paper's parameter file with a fourth joint (a = 0.2 m) and link, q4(0) = 10°."""
    text = resources.files("uvms_opt").joinpath("data/paper_uvms.toml").read_text()
    text = text.replace(
        "initial_q_deg = [0.0, -60.0, -30.0]", "initial_q_deg = [0.0, -60.0, -30.0, 10.0]"
    )
    joint4 = (
        '[[manipulator.joints]]\nname = "joint4"\nalpha_deg = 0.0\na = 0.2\nd = 0.0\n'
        "lower_deg = -150.0\nupper_deg = 150.0\n\n"
    )
    text = text.replace("[manipulator.end_effector]", joint4 + "[manipulator.end_effector]", 1)
    i = text.index("[manipulator.end_effector]")
    text = text[:i] + text[i:].replace("a = 0.3", "a = 0.1", 1)
    link4 = (
        '\n[[manipulator.links]]\nname = "link4"\nlength = 0.2\ndiameter = 0.0425\n'
        "mass = 0.29\nbuoyancy = 2.87\nweight = 2.85\n"
    )
    return text.replace("\n[payload]", link4 + "\n[payload]", 1)


def _w10() -> list[list[float]]:
    w = np.zeros((10, 10))
    w[:9, :9] = paper_motion_distribution()
    w[9, 9] = 0.98
    return w.tolist()


def _arm4_keys() -> str:
    """What a 4-joint scenario based on the line gives of its own."""
    return (
        "[planner]\nK_zeta = [0.0, 2.0, 0.2, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n"
        f"motion_distribution = {json.dumps(_w10())}\n"
        "[controller]\nk1 = [4.0, 4.0, 4.0, 4.0, 4.0, 4.0, 16.0, 16.0, 16.0, 16.0]\n"
        "k2 = [4.0, 4.0, 4.0, 4.0, 4.0, 4.0, 8.0, 8.0, 8.0, 8.0]\n"
        "[controller.fuzzy]\n"
        "rho_max = [0.01, 0.01, 0.01, 0.0, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01]\n"
        "scales = 0.05\nepsilon = 0.0\n"
        "pairs = [[0, 5], [1, 5], [2, 4], [4, 2], [5, 1], [6, 1], [7, 8], [8, 7], [9, 8]]\n"
    )


def _head(name: str, model: str | None = None, base: str = "line") -> str:
    lines = [f'name = "{name}"', f'base = "{base}"', f"duration = {DURATION}"]
    if model is not None:
        lines.append(f'model = "{model}"')
    return "\n".join(lines) + "\n" + _LINE


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    """params/arm4.toml; sc/arm4.toml (the line's 3-joint keys), sc/arm4b.toml (its own)."""
    d = tmp_path_factory.mktemp("arm4")
    (d / "params").mkdir()
    (d / "sc").mkdir()
    out = {"params": d / "params" / "arm4.toml"}
    out["params"].write_text(_arm4_text())
    out["bare"] = d / "sc" / "arm4.toml"
    out["bare"].write_text(_head("arm4", "../params/arm4.toml"))
    out["own"] = d / "sc" / "arm4b.toml"
    out["own"].write_text(_head("arm4b", "../params/arm4.toml") + _arm4_keys())
    return out


# --------------------------------------------------------------------------- sizes from the model
def test_the_line_s_3_joint_vectors_on_a_4_joint_model_name_the_scenario_key(files):
    assert load_model(files["params"]).n_joints == 4
    with pytest.raises(ParameterError) as info:
        load(files["bare"])
    msg = str(info.value)
    assert info.value.field == "planner.K_zeta" and "10 entries, got 9" in msg, msg
    assert "6 + n entries" in msg and "\n" not in msg
    # the fuzzy pairs of Table 2 are the paper's 9 coordinates: said so, under the scenario key
    keys = _arm4_keys().replace(
        "pairs = [[0, 5], [1, 5], [2, 4], [4, 2], [5, 1], [6, 1], [7, 8], [8, 7], [9, 8]]\n", ""
    )
    no_pairs = files["own"].with_name("nopairs.toml")
    no_pairs.write_text(_head("nopairs", "../params/arm4.toml") + keys)
    with pytest.raises(ParameterError, match=r"^controller\.fuzzy\.pairs: Table 2 pairs the 9"):
        load(no_pairs)


def test_a_4_joint_scenario_sizes_its_planner_and_hqp_from_the_model(files):
    sc = load(files["own"])
    assert sc.parameters.manipulator.n_joints == 4 and sc.planner.n_dof == 10
    np.testing.assert_array_equal(sc.hqp.v_max, default_v_max(4))
    assert sc.planner.motion_distribution.shape == (10, 10)
    # a wrong matrix size names the key and the size
    bad = files["own"].with_name("bad_w.toml")
    bad.write_text(
        _head("bad_w", "../params/arm4.toml")
        + _arm4_keys().replace(json.dumps(_w10()), json.dumps(paper_motion_distribution().tolist()))
    )
    with pytest.raises(
        ParameterError, match=r"^planner\.motion_distribution: expected a list of 10"
    ):
        load(bad)
    # the Plan's columns follow the model's joints
    plan = build_planner(UVMSModel(sc.parameters), sc.planner).run(duration=0.1)
    cols = plan.columns()
    assert "xi_d.q4" in cols and "zeta_d.q4_dot" in cols and "xi_d.c9" not in cols


def test_without_its_own_w_a_4_joint_model_runs_pinv_and_refuses_c2(files):
    text = _head("now", "../params/arm4.toml") + _arm4_keys()
    text = text.replace(f"motion_distribution = {json.dumps(_w10())}\n", "")
    path = files["own"].with_name("now.toml")
    path.write_text(text)
    sc = load(path)
    model = UVMSModel(sc.parameters)
    from dataclasses import replace

    assert build_planner(model, replace(sc.planner, variant="pinv")).run(duration=0.1).ok
    for build in (build_planner, build_hqp_planner):
        with pytest.raises(ParameterError) as info:
            build(model, replace(sc.planner, variant="c2"))
        assert info.value.field == "planner.motion_distribution"
        assert "the paper's W of (40) is 9×9 (3 joints)" in str(info.value)


@pytest.mark.parametrize("planner", ["pinv", "c2", "hqp"])
def test_a_4_joint_arm_simulates(files, planner):
    res = simulate(load(files["own"]), planner=planner)
    assert res.ok, res.message
    assert res.xi.shape[1] == 10
    # the arm's end-effector starts where the 4-joint kinematics put it, and follows the line
    p0 = load_model(files["params"]).forward_kinematics(res.xi[0])[:3, 3]
    np.testing.assert_allclose(res.ee_reference[0], p0, atol=1e-9)
    assert metrics(res)["iae_pos"] < 0.05


def test_a_4_joint_arm_through_the_cli(files, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # relative paths are the scenario file's, not the cwd's
    for planner in ("c2", "hqp"):
        out = tmp_path / planner
        args = ["simulate", "--scenario", str(files["own"]), "--planner", planner]
        assert main([*args, "--out", str(out)]) == 0
        record = out / f"arm4b_proposed_{planner}.json"
        rec = json.loads(record.read_text())
        assert rec["scenario"]["model"]["n_joints"] == 4
        assert load(record).parameters.manipulator.n_joints == 4


def test_with_parameters_of_a_4_joint_model_revalidates_the_scenario(files):
    arm4 = load_model(files["params"])
    with pytest.raises(ParameterError, match=r"^planner\.K_zeta: expected a list of 10"):
        load("line").with_parameters(arm4)
    own = load(files["own"])
    sc = own.with_parameters(arm4)  # a UVMSModel: its parameters
    assert sc.parameters is arm4.params and sc.planner.n_dof == 10
    assert sc.table["model"] == {
        "kind": "given", "sha256": parameters_digest(arm4.params), "n_joints": 4
    }  # fmt: skip
    with pytest.raises(ParameterError, match=r"^parameters: expected UVMSParameters or a"):
        own.with_parameters("arm4.toml")


# --------------------------------------------------------------------------- records and the model
def test_a_record_on_given_parameters_needs_them_again(tmp_path):
    params = load_parameters().with_payload(0.5, 2.0)
    sc = load("line", {"duration": DURATION}).with_parameters(params)
    res = simulate(sc, planner="c2")
    _, js = save_run(res, tmp_path)
    with pytest.raises(ParameterError) as info:
        load(js)
    msg = str(info.value)
    assert info.value.field == "model" and "load(record, parameters=" in msg and "\n" not in msg
    again = simulate(load(js, parameters=params), planner="c2")
    np.testing.assert_array_equal(again.xi, res.xi)
    with pytest.raises(ParameterError, match=r"^model: the parameters given are not the ones"):
        load(js, parameters=load_parameters())
    # the paper's parameters given from Python are the paper's system: nothing recorded
    assert "model" not in load("line").with_parameters(load_parameters()).table


def test_a_record_on_a_file_refuses_the_file_once_changed(files, tmp_path):
    params = tmp_path / "arm4.toml"
    params.write_text(files["params"].read_text())
    sc_file = tmp_path / "sc.toml"
    sc_file.write_text(_head("sc", "arm4.toml") + _arm4_keys())
    res = simulate(load(sc_file), planner="pinv")
    _, js = save_run(res, tmp_path / "out")
    rec = json.loads(Path(js).read_text())["scenario"]["model"]
    assert rec["kind"] == "file" and rec["path"] == str(params.resolve())
    np.testing.assert_array_equal(simulate(load(js), planner="pinv").xi, res.xi)
    q0 = "initial_q_deg = [0.0, -60.0, -30.0, "
    params.write_text(params.read_text().replace(q0 + "10.0]", q0 + "20.0]"))
    with pytest.raises(ParameterError) as info:
        load(js)
    msg = str(info.value)
    assert info.value.field == "model" and "changed since the run was recorded" in msg
    assert str(params.resolve()) in msg and "\n" not in msg


def test_base_paths_are_taken_from_the_file_that_names_them(tmp_path, monkeypatch):
    (tmp_path / "a" / "b").mkdir(parents=True)
    (tmp_path / "a" / "base.toml").write_text(_head("base") + '[plant]\ncurrent = "none"\n')
    child = tmp_path / "a" / "b" / "child.toml"
    child.write_text('name = "child"\nbase = "../base.toml"\n[plant]\nmax_thrust = 50.0\n')
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    sc = load(child)
    assert sc.plant.current == "none" and sc.plant.max_thrust == 50.0
    assert sc.duration == DURATION
    monkeypatch.chdir(tmp_path / "a")  # where "../base.toml" is no file, nor from b/
    assert load(os.path.join("b", "child.toml")).plant.current == "none"
    missing = tmp_path / "a" / "b" / "missing.toml"
    missing.write_text('name = "m"\nbase = "nosuch.toml"\n')
    with pytest.raises(
        ConfigError, match=r"^base: '.*/a/b/nosuch.toml' is neither one of .* nor a file"
    ):
        load(missing)


def test_simulate_of_a_name_says_to_load_it():
    with pytest.raises(
        ParameterError, match=r"^scenario: expected a Scenario, got str 'line'.*load"
    ):
        simulate("line")


def test_velocity_limit_default_follows_the_step_size():
    v = VelocityLimit()
    assert v.v_max is None
    np.testing.assert_array_equal(default_v_max(3), (1, 1, 1, 0.5, 0.5, 0.5, 1, 1, 1))
    np.testing.assert_array_equal(default_v_max(4)[-1], 1.0)
    with pytest.raises(ParameterError, match="n_joints"):
        default_v_max(-1)
