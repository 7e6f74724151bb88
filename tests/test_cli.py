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
