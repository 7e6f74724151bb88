"""Names are names: a scenario's or a method's name never becomes a path (issue 15)."""

import os

import pytest

from uvms_opt.cli import main
from uvms_opt.exceptions import ParameterError
from uvms_opt.names import MAX_NAME_LENGTH, check_name
from uvms_opt.sim import build_method, load
from uvms_opt.sim.result import allocate_result
from uvms_opt.sim.storage import save_run


@pytest.mark.parametrize("good", ["line", "Line2", "a.b-c_d+e", "9", "x" * MAX_NAME_LENGTH])
def test_names_that_pass(good):
    assert check_name("name", good) == good


@pytest.mark.parametrize(
    ("bad", "why"),
    [
        ("../../escape", "it starts with '.'"),
        ("/abs/escape", "it starts with '/'"),
        ("a/b", "'/' is not allowed"),
        ("a\\b", "'\\\\\\\\' is not allowed"),
        ("a\x00b", "'\\\\x00' is not allowed"),
        ("x" * 300, f"at most {MAX_NAME_LENGTH} characters, got 300"),
        ("", "expected a non-empty name"),
        ("é", "it starts with 'é'"),
        (5, "expected a non-empty name"),
    ],
)
def test_names_that_fail_say_why(bad, why):
    with pytest.raises(ParameterError, match=why) as info:
        check_name("name", bad)
    assert info.value.field == "name"


def _toml_string(name: str) -> str:
    return '"' + name.replace("\\", "\\\\").replace("\x00", "\\u0000") + '"'


@pytest.mark.parametrize(
    "name", ["../../escape", "ABSOLUTE", "a/b", "x" * 300, "a\x00b"], ids=lambda n: n[:12]
)
def test_a_path_as_scenario_name_is_refused_before_the_run(tmp_path, capsys, monkeypatch, name):
    from uvms_opt.sim.method import Method

    def no_run(*args, **kwargs):
        raise AssertionError("the run began before the name was checked")

    monkeypatch.setattr(Method, "run", no_run)
    if name == "ABSOLUTE":
        name = str(tmp_path / "escape")
    src = tmp_path / "s.toml"
    src.write_text(f'name = {_toml_string(name)}\nbase = "line"\nduration = 3\n')
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", str(src), "--out", str(out)]) == 2  # at load
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("uvms-opt: error: name: "), err
    assert "simulating" not in captured.out
    assert sorted(os.listdir(tmp_path)) == ["s.toml"]  # nothing written anywhere


def test_a_saved_record_with_a_bad_name_is_refused(tmp_path):
    import json

    run = allocate_result("proposed_c1", "line", 1, 9, 8)
    good = tmp_path / "rec.json"
    save_run(run, tmp_path)
    rec = json.loads((tmp_path / "line_proposed_c1.json").read_text())
    rec["scenario"] = {**load("line").table, "name": "../x"}
    good.write_text(json.dumps(rec))
    with pytest.raises(ParameterError, match=r"^name: '\.\./x' is not a name"):
        load(good)


def test_save_run_refuses_a_result_whose_names_are_paths(tmp_path):
    for scenario, method in (("../up", "proposed_c1"), ("line", "a/b")):
        with pytest.raises(ParameterError):
            save_run(allocate_result(method, scenario, 1, 9, 8), tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_a_hand_built_part_named_like_a_path_is_refused(tmp_path):
    from uvms_opt.allocation import PseudoInverseAllocator
    from uvms_opt.sim import nominal_model

    sc = load("line", {"duration": 0.1})
    alloc = PseudoInverseAllocator(nominal_model(sc).thrusters)
    alloc.name = "../../x"
    with pytest.raises(ParameterError, match=r"^method: 'proposed_c1_\.\./\.\./x' is not a name"):
        build_method(sc, allocator=alloc, warm=False)
