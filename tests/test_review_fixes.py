"""Rough edges from a new-user review: allocation times, save_run folders, report wording."""

from __future__ import annotations

import numpy as np
import pytest

from uvms_opt.allocation.base import check_time
from uvms_opt.analysis.sections import damping_ratios
from uvms_opt.exceptions import ArgumentTypeError, ConfigError, ParameterError
from uvms_opt.sim import load, simulate
from uvms_opt.sim.method import build_method
from uvms_opt.sim.storage import save_run


@pytest.mark.parametrize("allocator", ["pinv", "qp"])
def test_allocate_refuses_a_time_that_is_not_a_finite_number(allocator):
    alloc = build_method(load("fault"), "c1", "proposed", allocator, warm=False).allocator
    u_c = np.zeros(9)
    with pytest.raises(ParameterError, match=r"^invalid input: t: nan \(a finite time \[s\]\)$"):
        alloc.allocate(u_c, float("nan"))
    with pytest.raises(ArgumentTypeError, match=r"^invalid input: t: 'x' \(a finite time") as info:
        alloc.allocate(u_c, "x")  # type: ignore[arg-type]
    assert isinstance(info.value, TypeError)
    assert alloc.allocate(u_c, 13.0).f_td.shape == (8,)


def test_a_timed_fault_applies_from_its_start_and_not_before():
    alloc = build_method(load("fault"), "c1", "proposed", "qp", warm=False).allocator
    u_c = np.zeros(9)
    u_c[0] = 40.0  # surge: thrusters 1-2 share it
    before, after = alloc.allocate(u_c, 11.98).f_td, alloc.allocate(u_c, 12.0).f_td
    fault = load("fault").plant.fault
    assert fault is not None and fault.start == 12.0
    assert after[fault.actuator] == pytest.approx(fault.value)
    assert before[fault.actuator] != pytest.approx(fault.value)
    assert check_time(np.inf, finite=False) == np.inf  # "ever": allowed where it means that
    with pytest.raises(ParameterError):
        check_time(np.inf)


def test_save_run_into_a_file_is_a_one_line_error(tmp_path):
    result = simulate(load("line", {"duration": 0.06}), "c1")
    afile = tmp_path / "afile"
    afile.write_text("keep")
    for target in (afile, afile / "inside"):
        with pytest.raises(ConfigError, match=r"^out: .*afile is a file, not a folder"):
            save_run(result, target)
    assert afile.read_text() == "keep"


def test_the_damping_sentence_prints_one_value_when_both_ends_agree():
    sc = load("line", {"controller": {"k1": [4.0] * 6 + [16.0] * 3, "k2": [2.0] * 6 + [4.0] * 3}})
    text = damping_ratios(sc.controller.gains)["text"]
    assert "(ζ = k2/(2√k1) = 0.500)" in text and "0.500–0.500" not in text
    mixed = load("line", {"controller": {"k2": [2.0] * 6 + [8.0] * 3}})
    assert "= 0.500–1.000)" in damping_ratios(mixed.controller.gains)["text"]
