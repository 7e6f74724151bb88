"""Every input file checked before any work: one test per reported case, and a fuzz test.

Each case reproduces an input of issue 15 ("Tracebacks from the loaders",
"Nonsense accepted", the scenario half of "Checks after the work") and asserts
a one-line :class:`~uvms_opt.exceptions.ParameterError` naming the field.
"""

from __future__ import annotations

import copy
import gzip
import json
import math
import subprocess
import sys
import tomllib
from importlib import resources

import numpy as np
import pytest
from analysis_scripts import analysis_module
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uvms_opt.cli import main
from uvms_opt.exceptions import ConfigError, ParameterError, UvmsError
from uvms_opt.model.parameter_schema import BUOYANCY_FACTOR, check_mass_matrix
from uvms_opt.model.parameters import load_parameters, parameters_from_dict
from uvms_opt.planning.config import load_scenario
from uvms_opt.sim import load
from uvms_opt.sim.scenario import Scenario
from uvms_opt.sim.scenario_schema import MAX_DURATION, MAX_PERIODS

fuzz = analysis_module("fuzz_files")

PARAMS_TEXT = resources.files("uvms_opt").joinpath("data/paper_uvms.toml").read_text("utf-8")
LINE_TEXT = resources.files("uvms_opt").joinpath("data/scenarios/line.toml").read_text("utf-8")


@pytest.fixture(scope="module")
def raw_params() -> dict:
    return tomllib.loads(PARAMS_TEXT)


def _params_error(raw: dict, edit) -> ParameterError:
    d = copy.deepcopy(raw)
    edit(d)
    with pytest.raises(ParameterError) as info:
        parameters_from_dict(d)
    assert "\n" not in str(info.value)
    return info.value


def _scenario_error(changes: dict) -> ParameterError:
    with pytest.raises(ParameterError) as info:
        load("line", changes)
    assert "\n" not in str(info.value)
    return info.value


def _one_line(exc: BaseException, field: str) -> None:
    assert isinstance(exc, ParameterError)
    assert exc.field == field, str(exc)
    assert str(exc).startswith(f"{field}: ") and "\n" not in str(exc)


# --------------------------------------------------------------------------- files as bytes
ENCODINGS = {
    "binary": lambda text: bytes(range(256)) * 4,
    "utf-16": lambda text: text.encode("utf-16"),
    "latin-1": lambda text: ("# Thé UVMS\n" + text).encode("latin-1", errors="replace"),
    "gzip": lambda text: gzip.compress(text.encode()),
}


@pytest.mark.parametrize("encoding", list(ENCODINGS))
def test_a_parameter_file_that_is_not_utf8_is_one_line(tmp_path, encoding):
    path = tmp_path / "uvms.toml"
    path.write_bytes(ENCODINGS[encoding](PARAMS_TEXT))
    with pytest.raises(ConfigError) as info:
        load_parameters(path)
    _one_line(info.value, str(path))
    assert "not UTF-8 text" in info.value.message


@pytest.mark.parametrize("encoding", list(ENCODINGS))
def test_a_scenario_file_that_is_not_utf8_is_one_line(tmp_path, encoding):
    path = tmp_path / "scenario.toml"
    path.write_bytes(ENCODINGS[encoding](LINE_TEXT))
    with pytest.raises(ConfigError) as info:
        load(path)
    _one_line(info.value, "scenario")
    assert str(path) in info.value.message and "not UTF-8 text" in info.value.message


@pytest.mark.parametrize("depth", [20, 400, 5000])
def test_deep_nesting_is_one_line_not_a_recursion_error(tmp_path, depth):
    deep = "[" * depth + "]" * depth
    params = tmp_path / "uvms.toml"
    params.write_text(f"x = {deep}\n{PARAMS_TEXT}")
    with pytest.raises(ConfigError, match="nested deeper than 16 levels"):
        load_parameters(params)
    toml = tmp_path / "scenario.toml"
    toml.write_text(f"x = {deep}\n{LINE_TEXT}")
    with pytest.raises(ConfigError, match="nested deeper than 16 levels"):
        load(toml)
    record = tmp_path / "record.json"
    record.write_text('{"scenario": ' + deep + "}")
    with pytest.raises(ConfigError, match="nested deeper than 16 levels"):
        load(record)


# --------------------------------------------------------------------------- parameter files
def test_a_link_table_replaced_by_a_number(raw_params):
    exc = _params_error(raw_params, lambda d: d["manipulator"]["links"].__setitem__(1, 3.0))
    _one_line(exc, "manipulator.links[1]")


def test_a_huge_link_length_is_out_of_range(raw_params):
    exc = _params_error(raw_params, lambda d: d["manipulator"]["links"][2].update(length=1e300))
    _one_line(exc, "manipulator.links[2].length")
    assert "(0, 10] m" in exc.message
    exc = _params_error(raw_params, lambda d: d["manipulator"]["links"][2].update(length=10**400))
    _one_line(exc, "manipulator.links[2].length")


def test_an_unknown_key_names_the_accepted_ones(raw_params):
    exc = _params_error(raw_params, lambda d: d["vehicle"].update(masss=78.2))
    _one_line(exc, "vehicle.masss")
    assert "unknown key; expected one of" in exc.message and "'mass'" in exc.message
    exc = _params_error(raw_params, lambda d: d.update(enviroment={}))
    _one_line(exc, "enviroment")


def test_drag_that_adds_energy_is_rejected(raw_params):
    exc = _params_error(raw_params, lambda d: d["vehicle"]["drag"].update(X_uu=2.96))
    _one_line(exc, "vehicle.drag.X_uu")
    # diagonal terms dissipative, a cross term large enough to pump energy on some direction
    exc = _params_error(raw_params, lambda d: d["vehicle"]["drag"].update(Y_rr=2000.0))
    _one_line(exc, "vehicle.drag.Y_rr")


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda d: d["vehicle"].update(weight=0.0), "vehicle.weight"),  # zero vehicle weight
        (lambda d: d["vehicle"].update(mass=1.0), "vehicle.weight"),  # 1 kg with 767 N
        (lambda d: d["manipulator"]["links"][0].update(mass=0.0), "manipulator.links[0].mass"),
        (lambda d: d["manipulator"]["links"][0].update(mass=1e-9), "manipulator.links[0].weight"),
        (lambda d: d["environment"].update(rho=1e300), "environment.rho"),
        (lambda d: d["vehicle"].update(buoyancy=1e5), "vehicle.buoyancy"),
        (
            lambda d: d["manipulator"]["links"][1].update(buoyancy=0.5),
            "manipulator.links[1].buoyancy",
        ),
        (
            lambda d: d["manipulator"]["links"][0].update(diameter=0.2),
            "manipulator.links[0].diameter",
        ),
        (lambda d: d["vehicle"].update(r_g=[0.0, 0.0, 0.5]), "vehicle.r_g[2]"),
        (lambda d: d["payload"].update(mass=1.0, net_weight=50.0), "payload.net_weight"),
        (lambda d: d["manipulator"].update(strips=5.0), "manipulator.strips"),
    ],
)
def test_nonsense_parameters_are_rejected(raw_params, edit, field):
    _one_line(_params_error(raw_params, edit), field)


def test_the_paper_passes_every_relation_with_its_margins():
    p = load_parameters()
    rho_g = p.environment.rho * p.environment.gravity
    for body in (p.vehicle, *p.manipulator.links):
        ratio = body.buoyancy / (rho_g * math.pi * body.diameter**2 / 4.0 * body.length)
        assert 1.0 / BUOYANCY_FACTOR < ratio < BUOYANCY_FACTOR
        assert abs(body.weight - body.mass * p.environment.gravity) < 0.002 * body.weight


def test_the_mass_matrix_must_be_positive_definite():
    import uvms_opt

    model = uvms_opt.load_model()
    M = model.mass_matrix(model.initial_state()[0])
    check_mass_matrix(M)  # the paper's: λ_max/λ_min 9.5e3
    with pytest.raises(ParameterError, match="positive definite"):
        check_mass_matrix(M - 2.0 * np.linalg.eigvalsh(M)[0] * np.eye(9))
    with pytest.raises(ParameterError, match="not finite"):
        check_mass_matrix(np.full((9, 9), np.inf))


# --------------------------------------------------------------------------- scenario files
def test_a_shifted_reading_with_a_text_lambda():
    exc = _scenario_error({"planner": {"table5_reading": "shifted", "lam": "abc"}})
    _one_line(exc, "planner.lam")


def test_hqp_flags_are_booleans():
    _one_line(_scenario_error({"planner": {"hqp": {"relax": "false"}}}), "planner.hqp.relax")
    assert load("line", {"planner": {"hqp": {"relax": False}}}).hqp.relax is False


def test_an_infinite_joint_margin_is_rejected(tmp_path):
    path = tmp_path / "scenario.toml"
    path.write_text('name = "margin"\nbase = "line"\n[planner.hqp]\njoint_margin = inf\n')
    with pytest.raises(ParameterError) as info:
        load(path)
    _one_line(info.value, "planner.hqp.joint_margin")


def test_v_max_of_the_wrong_length_fails_at_load_time():
    exc = _scenario_error({"planner": {"hqp": {"v_max": [1.0, 1.0, 1.0]}}})
    _one_line(exc, "planner.hqp.v_max")
    assert "9 entries" in exc.message


@pytest.mark.parametrize(
    ("duration", "dt"), [(0.0, 0.02), (0.01, 0.02), (1e5, 0.02), (MAX_DURATION, 1e-4)]
)
def test_duration_between_one_period_and_the_stated_maximum(duration, dt):
    exc = _scenario_error({"duration": duration, "planner": {"dt": dt}})
    _one_line(exc, "duration")
    assert load("line", {"duration": 0.02}).duration == 0.02  # one period is a run
    assert MAX_DURATION / 0.02 <= MAX_PERIODS  # an hour at the shipped 50 Hz is allowed


def test_a_payload_cannot_weigh_more_than_its_mass():
    exc = _scenario_error({"plant": {"payload_mass": 0.0, "payload_net_weight": 9.81}})
    _one_line(exc, "plant.payload_net_weight")


def test_a_run_record_is_checked_as_a_record(tmp_path):
    record = {"method": "proposed_c1", "scenario": load_scenario("line"), "metrics": {}}
    record["scenario"]["plant"]["uncertainty"] = "high"
    path = tmp_path / "run.json"
    path.write_text(json.dumps(record))
    with pytest.raises(ParameterError) as info:
        load(path)
    _one_line(info.value, "scenario.plant.uncertainty")
    record["scenario"] = load_scenario("line")
    record["components"] = 3
    path.write_text(json.dumps(record))
    with pytest.raises(ParameterError) as info:
        load(path)
    _one_line(info.value, "components")


def test_compare_with_a_bad_hqp_setting_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "scenario.toml"
    bad.write_text('name = "bad"\nbase = "line"\n[planner.hqp]\nv_max = [1.0, 2.0]\n')
    out = tmp_path / "out"
    assert main(["compare", "--scenario", str(bad), "--out", str(out)]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "planner.hqp.v_max" in err[0], err
    assert not out.exists() or not any(out.iterdir())


def test_the_cli_prints_one_line_for_a_gzip_scenario(tmp_path):
    bad = tmp_path / "scenario.toml"
    bad.write_bytes(gzip.compress(LINE_TEXT.encode()))
    proc = subprocess.run(
        [sys.executable, "-m", "uvms_opt.cli", "simulate", "--scenario", str(bad),
         "--out", str(tmp_path / "out")],
        capture_output=True, text=True, check=False, timeout=300,
    )  # fmt: skip
    assert proc.returncode != 0 and "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "scenario:" in lines[0] and "gzip" in lines[0], proc.stderr


def test_the_shipped_files_load_unchanged():
    p = load_parameters()
    assert (p.vehicle.mass, p.vehicle.weight, p.manipulator.strips) == (78.2, 767.14, 5)
    for name in ("line", "circle", "tight", "fault"):
        sc = load(name)
        assert sc.name == name and sc.plant.substeps == 2 and isinstance(sc.plant.substeps, int)
    assert load("fault").plant.fault is not None and load("tight").hqp.actuator_margin == 0.0


# --------------------------------------------------------------------------- fuzz
def _check_outcome(call) -> None:
    try:
        call()
    except UvmsError as exc:
        assert isinstance(exc, ParameterError) and exc.field, repr(exc)
        assert "\n" not in str(exc), str(exc)
    # any other exception type propagates and fails the test


_SHIPPED_PARAMS = fuzz.shipped_parameters()
_SHIPPED_SCENARIOS = fuzz.shipped_scenarios()
_FUZZ = settings(
    max_examples=200, deadline=None, derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)  # fmt: skip


@_FUZZ
@given(seed=st.integers(0, 2**32 - 1), scenario=st.sampled_from(sorted(_SHIPPED_SCENARIOS)))
def test_fuzzed_tables_load_or_fail_in_one_named_line(seed, scenario):
    rng = np.random.default_rng(seed)
    params, _ = fuzz.mutate(_SHIPPED_PARAMS, rng)
    _check_outcome(lambda: parameters_from_dict(params))
    table, _ = fuzz.mutate(_SHIPPED_SCENARIOS[scenario], rng)
    _check_outcome(lambda: Scenario.from_table(table))


@_FUZZ
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(["parameters", "scenario"]))
def test_fuzzed_files_load_or_fail_in_one_named_line(tmp_path, seed, kind):
    rng = np.random.default_rng(seed)
    base = _SHIPPED_PARAMS if kind == "parameters" else _SHIPPED_SCENARIOS["line"]
    table, _ = fuzz.mutate(base, rng)
    data, _ = fuzz.encode(fuzz.dump_toml(table), rng)
    path = tmp_path / f"{kind}.toml"
    path.write_bytes(data)
    _check_outcome(lambda: load_parameters(path) if kind == "parameters" else load(path))


def test_the_toml_writer_round_trips_the_shipped_files():
    assert tomllib.loads(fuzz.dump_toml(_SHIPPED_PARAMS)) == _SHIPPED_PARAMS
    for table in _SHIPPED_SCENARIOS.values():
        assert tomllib.loads(fuzz.dump_toml(table)) == table
