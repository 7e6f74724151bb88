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
    assert len(lines) == 1 and "vehicle.mass" in lines[0] and "(0.0, inf]" in lines[0]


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
    assert len(err) == 1 and "planner.variant" in err[0]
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
    ]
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
