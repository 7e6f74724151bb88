"""Per-method settings of a campaign: applied, recorded, repeatable, validated before any run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from uvms_opt.campaign import SerialExecutor, method_of, run_campaign, validate_settings
from uvms_opt.exceptions import ConfigError, ParameterError
from uvms_opt.io import read_json
from uvms_opt.sim import build_method, load, metrics
from uvms_opt.sim.compare import parse_method

SHORT = {"duration": 2.0}
TIMED = {"wall_s", "compute_us_median", "compute_us_max"}
SETTINGS = {
    "proposed_c1@slow": {"controller": {"T": 0.4}, "estimator": {"model_error": 1.0}},
    "hinf_ekf_c1": {"controller": {"hinf": {"gamma": 3.0, "r": 0.5}}},
}
METHODS = ["proposed_c1", "proposed_c1@slow", "hinf_ekf_c1"]


def test_settings_are_applied_recorded_and_repeat_exactly(tmp_path: Path) -> None:
    sc = load("line", SHORT)
    res = run_campaign(sc, METHODS, 2, SerialExecutor(), tmp_path, seed=4, settings=SETTINGS)
    spec = read_json(tmp_path / "campaign.json")
    assert spec["settings"] == SETTINGS and spec["methods"] == METHODS
    by = {(r["index"], r["method"]): r for r in res.rows}
    for i in (0, 1):  # the tag runs the same method under other settings: other numbers
        assert by[(i, "proposed_c1")]["iae_pos"] != by[(i, "proposed_c1@slow")]["iae_pos"]
    for row in res.rows:
        path = tmp_path / "runs" / f"{row['index']:05d}_{row['method']}.json"
        rec = read_json(path)
        table = rec["scenario"]
        if row["method"] == "proposed_c1@slow":
            assert table["controller"]["T"] == 0.4 and table["estimator"]["model_error"] == 1.0
        elif row["method"] == "hinf_ekf_c1":
            assert table["controller"]["hinf"]["gamma"] == 3.0
        else:
            assert table["controller"]["T"] == sc.table["controller"]["T"]
        assert table["seed"] == row["seed"]  # the draw's changes are merged too
        ctrl, planner, alloc = parse_method(method_of(row["method"]))
        assert rec["components"]["controller"] == ctrl
        m = metrics(build_method(load(path), planner, ctrl, alloc).run())
        for k, v in m.items():
            if k not in TIMED:
                assert v == row[k], (row["method"], k)


def test_bad_settings_are_one_line_errors_before_any_run(tmp_path: Path) -> None:
    sc = load("line", SHORT)
    cases = [
        ({"idc_c1": {"controller": {"T": 0.1}}}, r"^settings: 'idc_c1' is not a method"),
        ({"proposed_c1": {"plant": {"payload_mass": 2.0}}}, r"^settings\.proposed_c1: .*'plant'"),
        ({"proposed_c1": {"controller": {"T_idc": 0.1}}}, r"^settings\.proposed_c1\..*T_idc"),
        ({"proposed_c1": {"controller": {"hinf": {"gamma": 0.5}}}}, r"^settings\.proposed_c1"),
        ({"proposed_c1": {"controller": 3}}, r"^settings\.proposed_c1\.controller"),
    ]
    for settings, pattern in cases:
        with pytest.raises(ParameterError, match=pattern) as info:
            out = tmp_path / "c"
            run_campaign(sc, ["proposed_c1"], 2, SerialExecutor(), out, settings=settings)
        assert "\n" not in str(info.value)
        assert not (tmp_path / "c" / "runs").exists() or not list(
            (tmp_path / "c" / "runs").iterdir()
        )
    with pytest.raises(ParameterError, match=r"^method: 'proposed_c1@a b'"):
        validate_settings({}, [method_of("proposed_c1@a b")])


def test_a_folder_run_with_other_settings_is_refused(tmp_path: Path) -> None:
    sc = load("line", SHORT)
    run_campaign(sc, ["proposed_c1@x"], 1, SerialExecutor(), tmp_path,
                 settings={"proposed_c1@x": {"controller": {"T": 0.4}}})  # fmt: skip
    with pytest.raises(ConfigError, match=r"^out: .*other settings of 'proposed_c1@x'"):
        run_campaign(sc, ["proposed_c1@x"], 1, SerialExecutor(), tmp_path,
                     settings={"proposed_c1@x": {"controller": {"T": 0.1}}})  # fmt: skip
    # the same settings again: nothing to run; another label adds to the folder's record
    again = run_campaign(sc, ["proposed_c1@x"], 1, SerialExecutor(), tmp_path,
                         settings={"proposed_c1@x": {"controller": {"T": 0.4}}})  # fmt: skip
    assert again.n_run == 0 and again.n_skipped == 1
    run_campaign(sc, ["idc_c1"], 1, SerialExecutor(), tmp_path, pairs=[], figures=False)
    spec = read_json(tmp_path / "campaign.json")
    assert spec["methods"] == ["proposed_c1@x", "idc_c1"]
    assert spec["settings"] == {"proposed_c1@x": {"controller": {"T": 0.4}}}


def test_cli_settings_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from uvms_opt.cli import main

    good = tmp_path / "s.toml"
    good.write_text('["idc_c1@fast".controller]\nT = 0.1\n')
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"idc_c1": {"sensors": {"dropout": 0.5}}}))
    base = ["campaign", "--scenario", "line", "--runs", "1", "--workers", "1"]
    out = tmp_path / "c"
    assert main([*base, "--methods", "idc_c1", "--settings", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "settings.idc_c1" in err and "'sensors'" in err
    assert main([*base, "--methods", "idc_c1", "--settings", str(tmp_path / "no.json"),
                 "--out", str(out)]) == 2  # fmt: skip
    assert "settings" in capsys.readouterr().err
    assert not out.exists() or not (out / "runs").exists() or not list((out / "runs").iterdir())
    from uvms_opt.campaign.settings import load_settings

    assert load_settings(good) == {"idc_c1@fast": {"controller": {"T": 0.1}}}
