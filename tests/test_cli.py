import json
import subprocess
import sys

import pytest

from uvms_opt import __version__
from uvms_opt.cli import main


def test_version(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert __version__ in capsys.readouterr().out


def test_model_summary_json(capsys):
    assert main(["model", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["dofs"]["generalized"] == 9
    assert s["dofs"]["unactuated"] == [3]
    assert s["balance_N"]["net_downward"] == pytest.approx(0.0, abs=1e-9)
    assert s["initial_state"]["end_effector_ned_m"] == pytest.approx([0.85, 0.0, 0.7598], abs=1e-4)


def test_model_summary_text(capsys):
    assert main(["model"]) == 0
    out = capsys.readouterr().out
    assert "pinv(B_v)" in out and "817.42" in out


def test_bad_parameter_file_is_one_line_no_traceback(tmp_path):
    bad = tmp_path / "uvms.toml"
    from importlib import resources

    text = resources.files("uvms_opt").joinpath("data/paper_uvms.toml").read_text()
    bad.write_text(text.replace("mass = 78.2", "mass = -78.2"))
    proc = subprocess.run(
        [sys.executable, "-m", "uvms_opt.cli", "model", "--params", str(bad)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "vehicle.mass" in lines[0] and "(0, 100000] kg" in lines[0]


def test_plan_writes_table_summary_and_figure(tmp_path, capsys):
    assert main(["plan", "--scenario", "line", "--planner", "c2", "--out", str(tmp_path)]) == 0
    s = json.loads((tmp_path / "plan.json").read_text())
    assert s["planner"] == "c2" and s["plan"]["status"] == "ok"
    assert s["plan"]["max_error_position_m"] < 1e-3
    header = (tmp_path / "plan.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t" and "xi_d.q3" in header and "zeta_d.u" in header
    rows = (tmp_path / "plan.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 1501
    assert (tmp_path / "plan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plan_bad_planner_writes_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["plan", "--scenario", "line", "--planner", "c3", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("uvms-opt: error: planner: expected one of")
    assert "'hqp'" in err[0] and "'c3'" in err[0]
    assert not out.exists()


def test_plan_unknown_scenario(tmp_path, capsys):
    assert main(["plan", "--scenario", "helix", "--out", str(tmp_path / "o")]) == 2
    assert "scenario" in capsys.readouterr().err


# --- simulate and compare (issue 5) ---------------------------------------------------


def _line_toml() -> str:
    from importlib import resources

    return resources.files("uvms_opt").joinpath("data/scenarios/line.toml").read_text()


def _scenario_file(tmp_path, text: str, name: str = "scenario.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _set(text: str, key: str, value: str) -> str:
    """``text`` with the first ``key = ...`` line set to ``key = value``."""
    import re

    new, n = re.subn(rf"(?m)^{re.escape(key)} = .*$", f"{key} = {value}", text, count=1)
    assert n == 1, key
    return new


def _short(text: str, seconds: float = 5.0) -> str:
    """A top-level ``duration`` (before the first table)."""
    return _set(text, "seed", f"20261213\nduration = {seconds}")


def test_simulate_writes_parquet_and_json(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", "line", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "line_proposed_c1.json",
        "line_proposed_c1.parquet",
        "manifest.json",
    ]
    manifest = json.loads((out / "manifest.json").read_text())
    assert [f["path"] for f in manifest["files"]] == [
        "line_proposed_c1.json",
        "line_proposed_c1.parquet",
    ]
    assert manifest["command"] == f"uvms-opt simulate --scenario line --out {out}"
    rec = json.loads((out / "line_proposed_c1.json").read_text())
    assert rec["status"] == "ok" and rec["metrics"]["sim_s"] == pytest.approx(30.0)
    assert rec["components"]["controller"] == "proposed"
    assert (out / "line_proposed_c1.parquet").read_bytes()[:4] == b"PAR1"
    assert "wrote" in capsys.readouterr().out


def test_simulate_repeats_a_saved_run(tmp_path):
    src = _scenario_file(tmp_path, _short(_line_toml()))
    first, again = tmp_path / "first", tmp_path / "again"
    args = ["simulate", "--scenario", str(src), "--controller", "idc", "--out", str(first)]
    assert main(args) == 0
    saved = first / "line_idc_c1.json"
    # the components come from the record: no --controller needed
    assert main(["simulate", "--scenario", str(saved), "--out", str(again)]) == 0
    a = json.loads(saved.read_text())["metrics"]
    b = json.loads((again / "line_idc_c1.json").read_text())["metrics"]
    wall = ("wall_s", "compute_us_median", "compute_us_max")
    assert {k: v for k, v in a.items() if k not in wall} == {
        k: v for k, v in b.items() if k not in wall
    }


_MALFORMED = {
    "bad value": (lambda t: _set(t, "uncertainty", "5"), "plant.uncertainty"),
    "bad type": (lambda t: _set(t, "current", "3"), "plant.current"),
    "missing table": (lambda t: t[: t.index("# Measurement of")], "sensors"),
    "invalid toml": (lambda t: t + "\nk1 = [4.0,\n", "scenario"),
}


@pytest.mark.parametrize("command", ["simulate", "compare"])
@pytest.mark.parametrize("case", list(_MALFORMED))
def test_malformed_scenario_is_one_line_and_writes_nothing(tmp_path, capsys, command, case):
    edit, field = _MALFORMED[case]
    bad = _scenario_file(tmp_path, edit(_line_toml()))
    out = tmp_path / "out"
    assert main([command, "--scenario", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f"uvms-opt: error: {field}:"), err[0]
    assert "Traceback" not in err[0]
    assert not out.exists()


def test_malformed_scenario_in_a_fresh_process(tmp_path):
    bad = _scenario_file(tmp_path, _set(_line_toml(), "uncertainty", "5"))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "uvms_opt.cli", "simulate", "--scenario", str(bad)]
    proc = subprocess.run(
        [*cmd, "--out", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "plant.uncertainty" in lines[0] and "Traceback" not in proc.stderr
    assert not out.exists()


def test_simulate_diverged_run_exits_nonzero(tmp_path, capsys):
    text = _short(_line_toml())
    text = _set(text, "k1", "1e4")
    text = _set(text, "k2", "1e3")
    text = _set(text, "max_thrust", "1e4")
    text = _set(text, "max_torque", "1e4")
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", str(_scenario_file(tmp_path, text)), "--out", str(out)])
    rec = json.loads((out / "line_proposed_c1.json").read_text())
    assert rec["status"] == "diverged" and rec["message"].startswith("at t = ")
    assert rec["metrics"]["sim_s"] < 5.0
    assert "diverged" in capsys.readouterr().out


def test_compare_writes_json_markdown_and_figures(tmp_path, capsys):
    out = tmp_path / "out"
    methods = "proposed_c1,hinf_ekf_c1"
    args = ["compare", "--scenario", "line", "--methods", methods, "--out", str(out)]
    assert main([*args, "--no-series"]) == 0
    c = json.loads((out / "comparison.json").read_text())
    assert list(c["scenarios"]) == ["line"]
    line = c["scenarios"]["line"]
    assert list(line["methods"]) == ["proposed_c1", "hinf_ekf_c1"]
    keys = {"iae_pos", "iae_ori", "energy", "work", "max_thrust", "max_torque"}
    keys |= {"time_at_bound", "sim_s", "wall_s"}
    for name, m in line["methods"].items():
        assert keys <= set(m), name
        assert all(isinstance(v, float) for v in m.values()), name
        assert m["sim_s"] == pytest.approx(30.0) and m["iae_pos"] > 0.0
        assert line["status"][name] == "ok"
    assert keys <= set(c["units"])
    found = line["findings"]["measured_reduction_pct"]
    assert {"iae_pos_vs_hinf", "iae_ori_vs_hinf"} <= set(found)
    assert line["findings"]["paper_claim_pct"]["iae_pos_vs_hinf"] == 57.7
    md = (out / "comparison.md").read_text()
    assert "proposed_c1" in md and "hinf_ekf_c1" in md and "57.7" in md
    for kind in ("paths", "errors", "effort", "actuators"):
        assert (out / f"line_{kind}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", kind
    assert not (out / "runs").exists()  # --no-series


def test_compare_unknown_method_is_named(tmp_path, capsys):
    out = tmp_path / "out"
    args = ["compare", "--scenario", "line", "--methods", "proposed_c1,fuzzy_c9"]
    assert main([*args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("uvms-opt: error: method:") and "fuzzy_c9" in err[0]
    assert not out.exists()


# --- issue 14: help from the registries, plan with the HQP, outputs checked first ---------


def test_simulate_help_lists_every_registered_part(capsys):
    from uvms_opt.control import CONTROLLERS
    from uvms_opt.planning.trajectories import TRAJECTORY_KINDS
    from uvms_opt.sim import ALLOCATORS, ESTIMATORS, PLANNERS

    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    text = capsys.readouterr().out
    for reg in (PLANNERS, CONTROLLERS, ESTIMATORS, ALLOCATORS):
        for entry in reg.values():
            assert f"{entry.name}  " in text and entry.summary in text, entry.name
    assert "[needs: disturbance estimate]" in text
    assert "trajectory kinds ([trajectory] kind = ...):" in text
    for line in TRAJECTORY_KINDS.help().splitlines():
        assert line in text, line


@pytest.mark.parametrize(
    "command", [[], ["plan"], ["simulate"], ["compare"], ["report"], ["bench", "step"]]
)
def test_every_help_states_the_exit_statuses(capsys, command):
    with pytest.raises(SystemExit):
        main([*command, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "exit status: 0 done, every run ok; 1 done, but a run" in text
    assert "2 bad input" in text and "130 interrupted" in text


def test_plan_with_the_hqp(tmp_path, capsys):
    src = _scenario_file(tmp_path, _short(_line_toml(), 2.0))
    out = tmp_path / "out"
    assert main(["plan", "--scenario", str(src), "--planner", "hqp", "--out", str(out)]) == 0
    s = json.loads((out / "plan.json").read_text())
    assert s["planner"] == "hqp" and s["plan"]["status"] == "ok"
    assert s["config"]["variant"] == "c1" and "hqp" in s
    rows = (out / "plan.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 101  # the scenario's 2 s


_BAD_OUT = {
    "plan": ["plan"],
    "simulate": ["simulate"],
    "compare": ["compare", "--scenario", "line"],
    "report": ["report", "all"],
    "bench solvers": ["bench", "solvers"],
    "bench step": ["bench", "step"],
    "bench sim": ["bench", "sim"],
}


@pytest.mark.parametrize("command", list(_BAD_OUT))
@pytest.mark.parametrize("where", ["a file", "inside a file"])
def test_a_bad_out_fails_at_once_and_writes_nothing(
    tmp_path, capsys, monkeypatch, command, where
):
    import uvms_opt.cli.common as common
    from uvms_opt.planning.planner import KinematicPlanner
    from uvms_opt.sim.method import Method

    refused = []
    real = common.OutputFolder

    def checked(*args, **kwargs):  # the out check, recorded when it refuses
        try:
            return real(*args, **kwargs)
        except Exception as exc:
            refused.append(exc)
            raise

    def no_work(*args, **kwargs):
        raise AssertionError("work began before --out was checked")

    monkeypatch.setattr(common, "OutputFolder", checked)
    monkeypatch.setattr(Method, "run", no_work)
    monkeypatch.setattr(KinematicPlanner, "run", no_work)
    afile = tmp_path / "taken"
    afile.write_text("keep")
    out = afile if where == "a file" else afile / "sub"
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main([*_BAD_OUT[command], "--out", str(out)]) == 2
    assert len(refused) == 1  # refused by the out check itself, before any run or plan
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("uvms-opt: error: out: "), err
    assert "Traceback" not in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert afile.read_text() == "keep"


def test_an_out_holding_what_no_run_wrote_is_refused_at_once(tmp_path, capsys):
    (tmp_path / "plan.json").mkdir()
    (tmp_path / "notes.txt").write_text("mine")
    assert main(["plan", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'notes.txt', 'plan.json/'" in err[0] and "holds 2 entries" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "plan.json"]
    assert sorted(p.name for p in tmp_path.parent.iterdir() if tmp_path.name in p.name) == [
        tmp_path.name
    ]  # no staging folder beside it


def test_a_rerun_replaces_the_earlier_set_whole(tmp_path, capsys):
    src = _scenario_file(tmp_path, _short(_line_toml(), 2.0))
    out = tmp_path / "out"
    args = ["compare", "--scenario", str(src), "--out", str(out)]
    assert main([*args, "--methods", "proposed_c1,idc_c1,hinf_ekf_c1"]) == 0
    assert len(list((out / "runs").iterdir())) == 6
    assert main([*args, "--methods", "proposed_c1"]) == 0  # fewer methods: no stale file
    assert sorted(p.name for p in (out / "runs").iterdir()) == [
        "line_proposed_c1.json",
        "line_proposed_c1.parquet",
    ]
    from uvms_opt.outputs import verify

    assert verify(out) == []
    c = json.loads((out / "comparison.json").read_text())
    assert list(c["scenarios"]["line"]["methods"]) == ["proposed_c1"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "scenario.toml"]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc is Linux's")
def test_an_unwritable_out_in_a_fresh_process(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "uvms_opt.cli", "simulate", "--out", "/proc/uvms-opt-out"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("uvms-opt: error: out: "), lines
    assert "cannot be written" in lines[0] and not proc.stdout


@pytest.mark.parametrize("methods", ["", ",", " , "])
def test_compare_with_no_methods_is_a_one_line_error(tmp_path, capsys, methods):
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "uvms_opt.cli", "compare", "--scenario", "line",
         "--methods", methods, "--out", str(out)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 2 and not out.exists()
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "methods: expected one or more" in lines[0]


def test_simulate_a_record_of_a_hand_built_planner_says_it_was_an_object(tmp_path, capsys):
    from uvms_opt.planning import build_hqp_planner
    from uvms_opt.sim import load, nominal_model, simulate
    from uvms_opt.sim.storage import save_run

    sc = load("line", {"duration": 0.1})
    result = simulate(sc, build_hqp_planner(nominal_model(sc), sc.planner, sc.hqp))
    _, record = save_run(result, tmp_path / "runs")
    out = tmp_path / "again"
    assert main(["simulate", "--scenario", str(record), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "planner: the recorded run's planner 'HierarchicalPlanner'" in err[0]
    assert "an object built in Python" in err[0] and "simulate(load(record)" in err[0]
    assert not out.exists()
    # naming a planner repeats the rest of the record with it
    assert main(["simulate", "--scenario", str(record), "--planner", "c1", "--out", str(out)]) == 0


@pytest.mark.parametrize(
    ("command", "words"),
    [
        (["model"], "thruster matrix B_v"),
        (["bench", "solvers"], "solve each with every installed backend"),
        (["bench", "step"], "Time one control step of each component"),
        (["bench", "sim"], "proposed_c1, hinf_ekf_c1, proposed_c2, idc_c1, proposed_pinv"),
    ],
)
def test_every_subcommand_help_has_a_description(capsys, command, words):
    with pytest.raises(SystemExit):
        main([*command, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert words in text and text.index(words) < text.index("options:")  # the description


def test_plan_help_says_what_hqp_plans_from_in_both_commands(capsys):
    with pytest.raises(SystemExit):
        main(["plan", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "plans offline" not in text and "planned online" not in text
    assert "hqp plans a step per period from its own planned state" in text
    assert "a step per period, from its own plan" in text  # the registry's line


def test_report_prints_the_absolute_folder(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = ["report", "stability", "--scenario", "line", "--points", "2", "--duration", "1",
            "--out", "rel"]  # fmt: skip
    assert main(args) == 0
    assert f"wrote 5 files into {tmp_path.resolve() / 'rel'} (" in capsys.readouterr().out


@pytest.mark.parametrize("command", ["plan", "simulate", "compare", "report", "bench"])
def test_a_bad_out_fails_in_a_fresh_process_before_numba_is_imported(tmp_path, command):
    """The console script checks --out before it imports numpy and numba (issue 14).

    The time it takes is measured, not asserted (docs/reliability.md); what is
    asserted is why it is short: the process ends before numba is imported.
    """
    a_file = tmp_path / "a_file"
    a_file.write_text("keep me")
    argv = [command, *(["solvers"] if command == "bench" else []), "--out", str(a_file)]
    code = (
        "import os, sys\n"
        "sys.argv = ['uvms-opt', *sys.argv[1:]]\n"
        "_exit = os._exit\n"
        "def _report(code):\n"
        "    sys.stdout.write('numba imported' if 'numba' in sys.modules else 'no numba')\n"
        "    sys.stdout.flush()\n"
        "    _exit(code)\n"
        "os._exit = _report\n"
        "import uvms_opt_entry\n"
        "uvms_opt_entry.main()\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code, *argv], capture_output=True, text=True, check=False
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines == [f"uvms-opt: error: out: {str(a_file)!r} exists and is not a folder"]
    assert proc.stdout == "no numba"
    assert a_file.read_text() == "keep me" and sorted(tmp_path.iterdir()) == [a_file]
