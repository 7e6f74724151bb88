"""A fresh-eyes breaker review of issue 15: each defect it found, reproduced and refused.

Every test runs the input of one attack and asserts the hardened answer: exit 2
with one line naming the field and its accepted range, before any work, and
nothing written (docs/reliability.md).
"""

import os

import pytest

from uvms_opt.analysis.report import MAX_POINTS, MAX_T_VALUES, build_report, check_sizes
from uvms_opt.cli import main
from uvms_opt.cli.campaign_cmd import MAX_RUNS
from uvms_opt.exceptions import ArgumentTypeError, ConfigError, ParameterError
from uvms_opt.outputs import PACKAGE_DIR, OutputFolder, read_manifest
from uvms_opt.sim import load


def _scenario(tmp_path, duration: float = 1.0):
    src = tmp_path / "s.toml"
    src.write_text(f'name = "short"\nbase = "line"\nduration = {duration}\n')
    return src


def _one_error_line(capsys, field: str) -> str:
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"uvms-opt: error: {field}: "), err
    assert "Traceback" not in captured.err
    return err[0]


@pytest.mark.parametrize("option", ["planner", "controller", "allocator", "estimator"])
def test_an_empty_part_name_is_refused_not_taken_as_the_default(tmp_path, capsys, option):
    # before: `simulate --planner ""` ran c1 (the default) and exited 0
    src = _scenario(tmp_path)
    out = tmp_path / "out"
    code = main(["simulate", "--scenario", str(src), f"--{option}", "", "--out", str(out)])
    assert code == 2
    line = _one_error_line(capsys, option)
    assert "expected one of" in line and "got ''" in line
    assert sorted(os.listdir(tmp_path)) == ["s.toml"]


def test_a_campaign_of_a_trillion_runs_is_refused_before_drawing(tmp_path, capsys):
    # before: --runs 1000000000000 drew every draw up front and sat for hours, silent
    src = _scenario(tmp_path)
    out = tmp_path / "camp"
    argv = ["campaign", "--scenario", str(src), "--methods", "proposed_c1", "--workers", "1",
            "--out", str(out)]  # fmt: skip
    for runs in (10**12, MAX_RUNS + 1, 0):
        assert main([*argv, "--runs", str(runs)]) == 2
        line = _one_error_line(capsys, "runs")
        assert f"[1, {MAX_RUNS}]" in line and str(runs) in line
    assert sorted(os.listdir(tmp_path)) == ["s.toml"]


def _a_set(tmp_path):
    """An output set of uvms-opt (one file and its manifest)."""
    folder = OutputFolder(tmp_path / "set")
    folder.expect(["a.txt"])
    with folder:
        folder.path("a.txt").write_text("x")
    return tmp_path / "set"


def test_a_campaign_folder_inside_another_runs_set_is_refused(tmp_path, capsys):
    # before: the campaign wrote set/camp/, and the set's next run was then refused
    src = _scenario(tmp_path)
    done = _a_set(tmp_path)
    before = sorted(os.listdir(done))
    code = main(["campaign", "--scenario", str(src), "--methods", "proposed_c1", "--runs", "1",
                 "--workers", "1", "--out", str(done / "camp")])  # fmt: skip
    assert code == 2
    assert "an output set of uvms-opt" in _one_error_line(capsys, "out")
    assert sorted(os.listdir(done)) == before and read_manifest(done) is not None


@pytest.mark.parametrize("command", ["simulate", "campaign"])
def test_an_out_inside_the_installed_package_is_refused(tmp_path, capsys, command):
    # before: both wrote their files into uvms_opt/data/<out>
    src = _scenario(tmp_path)
    target = PACKAGE_DIR / "data" / f"breaker-review-{os.getpid()}"
    extra = ["--methods", "proposed_c1", "--runs", "1", "--workers", "1"]
    argv = [command, "--scenario", str(src), *(extra if command == "campaign" else []),
            "--out", str(target)]  # fmt: skip
    assert main(argv) == 2
    assert "inside the installed package" in _one_error_line(capsys, "out")
    assert not target.exists()
    assert not [n for n in os.listdir(PACKAGE_DIR / "data") if "staging" in n]


def test_an_out_through_a_link_into_the_package_is_refused(tmp_path):
    link = tmp_path / "pkg"
    link.symlink_to(PACKAGE_DIR, target_is_directory=True)
    with pytest.raises(ConfigError) as info:
        OutputFolder(link / "x")
    assert info.value.field == "out" and "installed package" in str(info.value)
    assert not (PACKAGE_DIR / "x").exists()


@pytest.mark.parametrize(
    ("option", "value", "field", "accepted"),
    [
        ("--points", "100000000", "points", f"[2, {MAX_POINTS}]"),
        (
            "--T-values",
            ",".join(f"{0.1 + 1e-4 * i:.4f}" for i in range(5000)),
            "T_values",
            f"1..{MAX_T_VALUES}",
        ),
    ],
    ids=["points", "T_values"],
)
def test_a_report_of_a_hundred_million_points_is_refused(tmp_path, capsys, option, value,
                                                         field, accepted):  # fmt: skip
    # before: `report all --points 100000000` (or 5000 T values) ran for hours, silent
    src = _scenario(tmp_path)
    code = main(["report", "all", "--scenario", str(src), option, value,
                 "--out", str(tmp_path / "rep")])  # fmt: skip
    assert code == 2
    assert accepted in _one_error_line(capsys, field)
    assert sorted(os.listdir(tmp_path)) == ["s.toml"]


@pytest.mark.parametrize(
    ("t_values", "n_points", "field"),
    [
        ((0.2,), 10**8, "points"),
        ((0.2,), True, "points"),
        ((0.2,), 2.5, "points"),
        ([0.1] * (MAX_T_VALUES + 1), 20, "T_values"),
        ((), 20, "T_values"),
        ("0.2", 20, "T_values"),
        ((float("nan"),), 20, "T_values"),
        ((True,), 20, "T_values"),
    ],
)
def test_build_report_checks_its_sizes_before_any_work(t_values, n_points, field):
    with pytest.raises(ParameterError) as info:
        build_report("all", load("line"), t_values, n_points)
    assert info.value.field == field and "\n" not in str(info.value)


def test_check_sizes_passes_the_defaults():
    assert check_sizes((0.05, 0.1), 20) == ([0.05, 0.1], 20)


@pytest.mark.parametrize("changes", [5, [1], "plant"], ids=["int", "list", "str"])
def test_load_refuses_changes_that_are_not_a_table(changes):
    # before: AttributeError: 'int' object has no attribute 'items'
    with pytest.raises(ArgumentTypeError) as info:
        load("line", changes)
    assert info.value.field == "changes" and type(changes).__name__ in str(info.value)


def test_load_still_takes_no_changes():
    assert load("line", None).name == load("line", {}).name == "line"


@pytest.mark.parametrize(
    ("text", "inner"),
    [
        ('name = "x"\n', "name: unknown key"),  # e.g. the scenario itself named as its model
        ("[vehicle]\nmass = 1.0\n", "environment: missing field"),
        (b"\xff\xfe\x00x", "not UTF-8"),
    ],
    ids=["unknown-key", "missing-table", "utf-16"],
)
def test_a_bad_model_file_of_a_scenario_is_named_in_its_error(tmp_path, text, inner):
    # before: `environment: missing field ...`, as if the scenario lacked [environment]
    params = tmp_path / "my_uvms.toml"
    if isinstance(text, bytes):
        params.write_bytes(text)
    else:
        params.write_text(text)
    with pytest.raises(ParameterError) as info:
        load("line", {"model": str(params)})
    msg = str(info.value)
    assert info.value.field == "model" and str(params) in msg and inner in msg, msg
    assert "\n" not in msg


def test_a_fifo_as_an_input_file_is_refused_not_waited_on(tmp_path):
    # before: `uvms-opt model --params fifo.toml` blocked in open() for ever
    import subprocess
    import sys

    fifo = tmp_path / "p.toml"
    os.mkfifo(fifo)
    code = (
        "import sys\nfrom uvms_opt.exceptions import ConfigError\n"
        "from uvms_opt.io import read_toml\n"
        f"try:\n    read_toml({str(fifo)!r})\nexcept ConfigError as exc:\n    print(exc)\n"
        "    sys.exit(2)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    assert (
        done.stdout.strip()
        == f"{fifo}: not a regular file (a FIFO, socket or device): not an input file"
    )


def test_a_device_as_an_input_file_is_refused():
    from uvms_opt.io import read_text

    with pytest.raises(ConfigError) as info:
        read_text("/dev/null")
    assert "not a regular file" in str(info.value)
