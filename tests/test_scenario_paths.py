"""Trajectories and models of one's own through plan, simulate, compare and report.

A helix and a waypoint path from TOML (``[trajectory] kind``) and from Python
(``Scenario.with_trajectory``), a user's own ``Path`` and ``TrajectorySource``,
and a scenario naming its own parameter file (``model = "..."``). Runs are
3 s long (150 control periods) and use one method each.
"""

import hashlib
import json
from importlib import resources
from pathlib import Path as FilePath

import numpy as np
import pytest

from uvms_opt.cli import main
from uvms_opt.exceptions import ParameterError
from uvms_opt.model import UVMSModel, load_model
from uvms_opt.model.parameters import load_parameters
from uvms_opt.planning import build_hqp_planner, build_planner
from uvms_opt.planning.trajectories import (
    HalfSineProfile,
    HelixPath,
    Path,
    PolylinePath,
    Trajectory,
    TrajectorySource,
)
from uvms_opt.sim import load, metrics, simulate
from uvms_opt.sim.compare import compare
from uvms_opt.sim.storage import read_parquet, save_run

DURATION = 3.0
_TIMING = ("wall_s", "compute_us_median", "compute_us_max")

HELIX = {
    "kind": "helix", "radius": 0.3, "pitch": 0.2, "tangent": [1.0, 0.0, 0.0],
    "normal": [0.0, 1.0, 0.0], "accel_time": 1.0, "cruise_time": 1.0, "decel_time": 1.0,
    "cruise_speed": 0.2,
}  # fmt: skip
POLYLINE = {
    "kind": "polyline", "waypoints": [[0.3, 0.0, 0.0], [0.3, 0.2, 0.0], [0.3, 0.2, 0.1]],
    "blend_radius": 0.05, "accel_time": 1.0, "cruise_time": 1.0, "decel_time": 1.0,
}  # fmt: skip
TABLES = {"helix": HELIX, "polyline": POLYLINE}


def _toml_value(v) -> str:
    return json.dumps(v)  # numbers, strings and nested lists read the same in TOML


def _scenario_text(name: str, trajectory: dict | None = None, model: str | None = None) -> str:
    lines = [f'name = "{name}"', 'base = "line"', f"duration = {DURATION}"]
    if model is not None:
        lines.append(f'model = "{model}"')
    if trajectory is not None:
        lines.append("\n[trajectory]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in trajectory.items()]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, FilePath]:
    """helix.toml, polyline.toml, long_arm.toml (scenario) + long_arm_uvms.toml (parameters)."""
    d = tmp_path_factory.mktemp("scenarios")
    out = {}
    for name, table in TABLES.items():
        out[name] = d / f"{name}.toml"
        out[name].write_text(_scenario_text(name, table))
    # the shipped parameters with a longer last link (0.3 -> 0.4 m)
    text = resources.files("uvms_opt").joinpath("data/paper_uvms.toml").read_text()
    i = text.index("[manipulator.end_effector]")
    text = text[:i] + text[i:].replace("a = 0.3", "a = 0.4", 1)
    j = text.index('name = "link3"')
    text = text[:j] + text[j:].replace("length = 0.3", "length = 0.4", 1)
    (d / "params").mkdir()
    (d / "params" / "long_arm_uvms.toml").write_text(text)
    out["params"] = d / "params" / "long_arm_uvms.toml"
    out["long_arm"] = d / "long_arm.toml"  # the parameter file named relative to it
    out["long_arm"].write_text(_scenario_text("long_arm", model="params/long_arm_uvms.toml"))
    out["short_line"] = d / "short_line.toml"
    out["short_line"].write_text(_scenario_text("short_line"))
    return out


def _initial_pose(model: UVMSModel | None = None) -> tuple[np.ndarray, np.ndarray]:
    m = model or load_model()
    pose = m.forward_kinematics(m.initial_state()[0])
    return pose[:3, 3].copy(), pose[:3, :3].copy()


def _reference(name: str) -> Trajectory:
    """The reference the TOML table means, built here from the library's objects."""
    p0, r0 = _initial_pose()
    if name == "helix":
        path = HelixPath(p0, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 0.3, 0.2)
        return Trajectory(path, HalfSineProfile(1.0, 1.0, 1.0, 0.2), r0)
    offsets = np.array([[0.0, 0.0, 0.0], *POLYLINE["waypoints"]])
    path = PolylinePath(p0 + offsets, blend_radius=0.05)
    return Trajectory(path, HalfSineProfile.from_length(path.length, 1.0, 1.0, 1.0), r0)


def _same_metrics(a: dict, b: dict) -> None:
    assert {k: v for k, v in a.items() if k not in _TIMING} == {
        k: v for k, v in b.items() if k not in _TIMING
    }


# --------------------------------------------------------------------------- from TOML, the CLI
@pytest.mark.parametrize("name", list(TABLES))
def test_plan_cli_follows_the_path_of_the_file(files, tmp_path, name):
    out = tmp_path / "plan"
    assert main(["plan", "--scenario", str(files[name]), "--planner", "c1", "--out", str(out)]) == 0
    summary = json.loads((out / "plan.json").read_text())
    assert summary["scenario"] == name and summary["plan"]["status"] == "ok"
    assert summary["config"]["trajectory"] == TABLES[name]  # the table, as written
    assert summary["plan"]["max_error_position_m"] < 1e-3
    rows = np.genfromtxt(out / "plan.csv", delimiter=",", names=True)
    ref = _reference(name).evaluate_many(rows["t"]).position
    got = np.column_stack([rows[f"p_Ed{a}"] for a in "xyz"])
    np.testing.assert_allclose(got, ref, atol=2e-9)  # plan.csv holds 9 significant digits
    assert rows["t"][-1] == pytest.approx(DURATION)


@pytest.mark.parametrize("name", list(TABLES))
def test_simulate_cli_runs_the_path_and_repeats_from_its_record(files, tmp_path, name):
    first, again = tmp_path / "first", tmp_path / "again"
    assert main(["simulate", "--scenario", str(files[name]), "--out", str(first)]) == 0
    saved = first / f"{name}_proposed_c1.json"
    rec = json.loads(saved.read_text())
    assert rec["status"] == "ok" and rec["scenario"]["trajectory"] == TABLES[name]
    cols = read_parquet(first / f"{name}_proposed_c1.parquet")
    ref = _reference(name).evaluate_many(cols["t"]).position
    got = np.column_stack([cols[f"ee_reference.{a}"] for a in "xyz"])
    np.testing.assert_array_equal(got, ref)
    assert np.max(cols["ee_error_position"]) < 0.25
    assert main(["simulate", "--scenario", str(saved), "--out", str(again)]) == 0
    _same_metrics(rec["metrics"], json.loads((again / saved.name).read_text())["metrics"])


def test_compare_cli_on_both_paths(files, tmp_path):
    for name in TABLES:
        out = tmp_path / name
        args = ["compare", "--scenario", str(files[name]), "--methods", "proposed_c1"]
        assert main([*args, "--out", str(out), "--no-series"]) == 0
        c = json.loads((out / "comparison.json").read_text())
        entry = c["scenarios"][name]
        assert entry["status"] == {"proposed_c1": "ok"}
        m = entry["methods"]["proposed_c1"]
        assert m["sim_s"] == pytest.approx(DURATION) and 0.0 < m["iae_pos"] < 1.0
        assert (out / f"{name}_paths.png").read_bytes()[:4] == b"\x89PNG"


def test_report_cli_on_the_helix(files, tmp_path):
    out = tmp_path / "report"
    args = ["report", "stability", "--scenario", str(files["helix"]), "--out", str(out)]
    assert main([*args, "--duration", str(DURATION), "--points", "2"]) == 0
    data = json.loads((out / "report.json").read_text())
    assert data["scenario"] == "helix"
    assert 0.0 < data["summary"]["max_spectral_radius"] < 1.0


def test_a_bad_trajectory_key_is_one_line_and_writes_nothing(files, tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(_scenario_text("bad", {**HELIX, "radus": 0.3}))
    out = tmp_path / "out"
    for command in ("simulate", "compare", "plan"):
        assert main([command, "--scenario", str(bad), "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("uvms-opt: error: trajectory.radus:"), err
        assert "'pitch'" in err[0] and "'radius'" in err[0]
    assert not out.exists()


# --------------------------------------------------------------------------- from Python
@pytest.mark.parametrize("name", list(TABLES))
def test_a_trajectory_object_runs_exactly_as_its_table(files, name):
    traj = _reference(name)
    from_file = simulate(load(files[name]))
    from_object = simulate(load(files["short_line"]).with_trajectory(traj))
    _same_metrics(metrics(from_file), metrics(from_object))
    np.testing.assert_array_equal(from_object.ee_reference, from_file.ee_reference)


def test_planners_take_the_object(model):
    traj = _reference("helix")
    sc = load("line", {"duration": DURATION}).with_trajectory(traj)
    assert build_planner(model, sc.planner).trajectory is traj
    assert build_hqp_planner(model, sc.planner).trajectory is traj
    plan = build_planner(model, sc.planner).run()
    np.testing.assert_allclose(
        plan.ee_reference, traj.evaluate_many(plan.time).position, atol=1e-12
    )
    res = simulate(sc, planner="hqp", allocator="qp")
    assert res.ok and res.time[-1] == pytest.approx(DURATION)
    np.testing.assert_array_equal(res.ee_reference, traj.evaluate_many(res.time).position)


def test_a_run_on_an_object_records_it_and_needs_it_again(tmp_path):
    traj = _reference("polyline")
    first = simulate(load("line", {"duration": DURATION}).with_trajectory(traj), controller="idc")
    _, js = save_run(first, tmp_path)
    rec = json.loads(js.read_text())
    table = rec["scenario"]["trajectory"]
    assert table["kind"] == "given" and table["path"] == "PolylinePath"
    assert table["duration"] == DURATION and table["length"] == traj.length
    with pytest.raises(ParameterError) as info:
        load(js)
    assert info.value.field == "trajectory.kind" and "trajectory=" in str(info.value)
    again = simulate(load(js, trajectory=traj), controller="idc")
    _same_metrics(metrics(first), metrics(again))
    other = Trajectory(traj.path, HalfSineProfile(1.0, 1.0, 1.0, 0.15), traj.orientation)
    with pytest.raises(ParameterError, match="not the one recorded"):
        load(js, trajectory=other)


def test_the_cli_says_how_to_repeat_a_run_on_an_object(tmp_path, capsys):
    traj = _reference("helix")
    res = simulate(load("line", {"duration": 0.5}).with_trajectory(traj))
    _, js = save_run(res, tmp_path / "run")
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", str(js), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "trajectory.kind: 'given'" in err[0] and "trajectory=" in err[0]
    assert not out.exists()


def test_compare_and_report_from_python_on_an_object():
    from uvms_opt.analysis.report import build_report

    sc = load("line", {"duration": DURATION}).with_trajectory(_reference("helix"))
    c = compare([sc], ["proposed_c1"])
    assert c["scenarios"]["line"]["status"] == {"proposed_c1": "ok"}
    report = build_report("stability", sc, n_points=2)
    ref = build_report("stability", load("line", {"duration": DURATION}), n_points=2)
    assert report.data["summary"] != ref.data["summary"]  # linearized along the helix


class Corkscrew(Path):
    """A user path: the helix of ``HELIX`` written by hand, by its arc length s [m]."""

    def __init__(self, start, radius: float, rise: float) -> None:
        self.start = np.asarray(start, dtype=float)
        self.r, self.c = radius, rise
        self.k = float(np.hypot(radius, rise))

    def components(self, s: float):
        import math

        r, c, k = self.r, self.c, self.k
        phi = s / k
        sn, cs = math.sin(phi), math.cos(phi)
        x0, y0, z0 = self.start
        g = r / (k * k)
        return (
            x0 + r * sn, y0 + r * (1.0 - cs), z0 + c * phi,
            r * cs / k, r * sn / k, c / k,
            -g * sn, g * cs, 0.0,
        )  # fmt: skip


def test_a_user_path_end_to_end(model):
    p0, r0 = _initial_pose()
    user = Trajectory(Corkscrew(p0, 0.3, 0.2 / (2 * np.pi)), HalfSineProfile(1, 1, 1, 0.2), r0)
    library = _reference("helix")
    t = np.linspace(0.0, DURATION, 301)
    np.testing.assert_allclose(
        user.evaluate_many(t).position, library.evaluate_many(t).position, atol=1e-12
    )
    sc = load("line", {"duration": DURATION}).with_trajectory(user)
    res = simulate(sc)
    assert res.ok
    np.testing.assert_array_equal(res.ee_reference, user.evaluate_many(res.time).position)
    ref = simulate(load("line", {"duration": DURATION}).with_trajectory(library))
    np.testing.assert_allclose(metrics(res)["iae_pos"], metrics(ref)["iae_pos"], rtol=1e-6)


class StartBelow(TrajectorySource):
    """A user source: a polyline 0.2 m straight down from wherever the end-effector starts."""

    def build(self, p0, R0):
        p0 = np.asarray(p0, dtype=float)
        path = PolylinePath([p0, p0 + np.array([0.0, 0.0, 0.2])])
        return Trajectory(path, HalfSineProfile.from_length(0.2, 1.0, 1.0, 1.0), R0)


def test_a_user_source_builds_from_the_initial_pose(files):
    sc = load(files["long_arm"]).with_trajectory(StartBelow())
    p0, _ = _initial_pose(UVMSModel(sc.parameters))
    res = simulate(sc)
    assert res.ok and sc.table["trajectory"] == {"kind": "given", "source": "StartBelow"}
    np.testing.assert_allclose(res.ee_reference[0], p0, atol=1e-15)
    np.testing.assert_allclose(res.ee_reference[-1], p0 + np.array([0.0, 0.0, 0.2]), atol=1e-12)


# --------------------------------------------------------------------------- a model of one's own
def test_a_scenario_names_its_parameter_file(files, tmp_path):
    sc = load(files["long_arm"])
    recorded = sc.table["model"]  # recorded absolute, with the file's sha256
    assert recorded["kind"] == "file" and recorded["path"] == str(files["params"].resolve())
    assert recorded["sha256"] == hashlib.sha256(files["params"].read_bytes()).hexdigest()
    own = UVMSModel(sc.parameters)
    p0, _ = _initial_pose(own)
    np.testing.assert_allclose(p0 - _initial_pose()[0], [0.0, 0.0, 0.1], atol=1e-12)
    res = simulate(sc)
    base = simulate(load(files["short_line"]))
    assert res.ok and base.ok
    np.testing.assert_array_equal(res.ee_reference[0], p0)  # the line starts at its end-effector
    assert metrics(res)["energy"] != metrics(base)["energy"]
    # the same parameters brought from Python run the same
    same = simulate(load(files["short_line"]).with_parameters(load_parameters(files["params"])))
    _same_metrics(metrics(res), metrics(same))
    # and the saved record repeats it (the file named absolute)
    _, js = save_run(res, tmp_path)
    _same_metrics(metrics(res), metrics(simulate(load(js))))


def test_compare_plan_and_report_cli_use_the_parameter_file(files, tmp_path):
    results = {}
    for name in ("long_arm", "short_line"):
        out = tmp_path / name
        args = ["compare", "--scenario", str(files[name]), "--methods", "proposed_c1"]
        assert main([*args, "--out", str(out), "--no-series"]) == 0
        results[name] = json.loads((out / "comparison.json").read_text())["scenarios"][name]
    own, paper = (results[n]["methods"]["proposed_c1"] for n in ("long_arm", "short_line"))
    assert results["long_arm"]["status"] == {"proposed_c1": "ok"}
    assert own["energy"] != paper["energy"] and own["iae_pos"] != paper["iae_pos"]

    out = tmp_path / "plan"
    assert main(["plan", "--scenario", str(files["long_arm"]), "--out", str(out)]) == 0
    rows = np.genfromtxt(out / "plan.csv", delimiter=",", names=True)
    p0, _ = _initial_pose(UVMSModel(load_parameters(files["params"])))
    np.testing.assert_allclose([rows[f"p_Ed{a}"][0] for a in "xyz"], p0, atol=2e-9)

    summaries = {}
    for name in ("long_arm", "short_line"):
        out = tmp_path / f"report_{name}"
        args = ["report", "stability", "--scenario", str(files[name]), "--out", str(out)]
        assert main([*args, "--duration", str(DURATION), "--points", "2"]) == 0
        summaries[name] = json.loads((out / "report.json").read_text())["summary"]
    assert summaries["long_arm"] != summaries["short_line"]


def test_a_missing_parameter_file_is_one_line(tmp_path, capsys):
    sc = tmp_path / "nofile.toml"
    sc.write_text(_scenario_text("nofile", model="nowhere/uvms.toml"))
    with pytest.raises(ParameterError) as info:
        load(sc)
    assert info.value.field == "model" and "is not a file" in str(info.value)
    out = tmp_path / "out"
    for command in (["simulate"], ["compare"], ["report", "stability"], ["plan"]):
        assert main([*command, "--scenario", str(sc), "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "nowhere/uvms.toml" in err[0], (command, err)
        assert "Traceback" not in err[0]
    assert not out.exists()


# ------------------------------------------------------------------------ the documented examples
def _code_block(text: str, after: str, lang: str) -> str:
    start = text.index(f"```{lang}\n", text.index(after)) + len(lang) + 4
    return text[start : text.index("```\n", start)]


def test_the_documented_user_path_runs():
    docs = FilePath(__file__).parent.parent / "docs" / "model.md"
    code = _code_block(docs.read_text(), "**A path of one's own.**", "python")
    code = code.replace('{"duration": 3.0}', '{"duration": 1.0}')
    env: dict = {}
    exec(compile(code, "docs/model.md", "exec"), env)
    assert env["result"].ok
    np.testing.assert_array_equal(
        env["result"].ee_reference, env["traj"].evaluate_many(env["result"].time).position
    )


def test_the_readme_scenario_file_loads(tmp_path):
    readme = FilePath(__file__).parent.parent / "README.md"
    text = _code_block(readme.read_text(), "Your own reference", "toml")
    (tmp_path / "helix.toml").write_text(text)
    sc = load(tmp_path / "helix.toml")
    traj = sc.planner.trajectory.build(*_initial_pose())
    assert isinstance(traj.path, HelixPath) and traj.duration == 6.0
    assert traj.length == pytest.approx(0.2 * 5.0)


def test_a_trajectory_table_naming_its_kind_replaces_the_base_s(files, tmp_path):
    child = tmp_path / "child.toml"
    child.write_text(f'name = "child"\nbase = "{files["helix"]}"\n\n[trajectory]\nkind = "line"\n')
    sc = load(child)  # the helix's radius, pitch, ... are not carried over to the line
    assert sc.table["trajectory"] == {"kind": "line"} and sc.duration == DURATION
    tweak = tmp_path / "tweak.toml"
    tweak.write_text(f'name = "tweak"\nbase = "{files["helix"]}"\n\n[trajectory]\npitch = 0.5\n')
    assert load(tweak).table["trajectory"] == {**HELIX, "pitch": 0.5}  # no kind: a change
    again = load(files["helix"], {"trajectory": {"kind": "circle", "radius": 0.5}})
    assert again.table["trajectory"] == {"kind": "circle", "radius": 0.5}
