"""Properties of α(t) of (8) as read in docs/model.md §8."""

import dataclasses
import math

import numpy as np
import pytest

from uvms_opt.exceptions import ParameterError
from uvms_opt.planning.schedules import AlphaSchedule, alpha_printed

LINE = AlphaSchedule(lam=0.3, t_s=15.0)  # Table 5, line
CIRCLE = AlphaSchedule(lam=0.3, t_s=45.0)  # Table 5, circle
SCHEDULES = {"line": LINE, "circle": CIRCLE, "steep": AlphaSchedule(2.0, 5.0)}


def test_smooth_step_reading():
    for t in (0.0, 3.0, 14.9):
        assert LINE(t) == pytest.approx(1 - 0.5 * math.exp(0.3 * (t - 15.0)), abs=1e-15)
    for t in (15.1, 20.0, 60.0):
        assert LINE(t) == pytest.approx(0.5 * math.exp(-0.3 * (t - 15.0)), abs=1e-15)


@pytest.mark.parametrize("name", list(SCHEDULES))
def test_half_at_ts_and_continuous(name):
    alpha = SCHEDULES[name]
    assert alpha(alpha.t_s) == 0.5
    assert alpha(np.array([alpha.t_s]))[0] == 0.5
    eps = 1e-9
    assert alpha(alpha.t_s - eps) == pytest.approx(0.5, abs=1e-8)
    assert alpha(alpha.t_s + eps) == pytest.approx(0.5, abs=1e-8)
    # C¹: the one-sided slopes agree, −λ/2.
    h = 1e-6
    left = (alpha(alpha.t_s) - alpha(alpha.t_s - h)) / h
    right = (alpha(alpha.t_s + h) - alpha(alpha.t_s)) / h
    assert left == pytest.approx(-0.5 * alpha.lam, rel=1e-4)
    assert right == pytest.approx(-0.5 * alpha.lam, rel=1e-4)


@pytest.mark.parametrize("name", list(SCHEDULES))
def test_in_unit_interval_and_decreasing(name):
    alpha = SCHEDULES[name]
    t = np.linspace(-10.0, 120.0, 13001)
    a = alpha(t)
    assert np.all(a >= 0.0) and np.all(a <= 1.0)
    assert np.all(np.diff(a) <= 0.0)
    # Strictly decreasing where the values are distinguishable in float64.
    core = (t > alpha.t_s - 30) & (t < alpha.t_s + 30)
    assert np.all(np.diff(a[core]) < 0.0)


def test_near_one_at_start():
    assert LINE(0.0) > 0.98
    assert LINE(0.0) == pytest.approx(1 - 0.5 * math.exp(-4.5))
    assert CIRCLE(0.0) > 0.999
    # ... and near zero at the end of each run.
    assert LINE(30.0) < 0.01
    assert CIRCLE(50.0) < 0.12


def test_steeper_for_larger_lambda():
    soft, steep = AlphaSchedule(0.1, 15.0), AlphaSchedule(0.6, 15.0)
    before, after = np.linspace(0.0, 14.5, 30), np.linspace(15.5, 40.0, 30)
    assert np.all(steep(before) > soft(before))
    assert np.all(steep(after) < soft(after))
    assert abs(steep.derivative(15.0)) > abs(soft.derivative(15.0))


@pytest.mark.parametrize("name", list(SCHEDULES))
def test_derivative_matches_finite_differences(name, rng):
    alpha = SCHEDULES[name]
    h = 1e-6
    for t in rng.uniform(0.0, 60.0, 50):
        fd = (alpha(t + h) - alpha(t - h)) / (2 * h)
        assert alpha.derivative(t) == pytest.approx(fd, abs=1e-8)
    t = rng.uniform(0.0, 60.0, 20)
    np.testing.assert_allclose(
        alpha.derivative(t), [alpha.derivative(float(x)) for x in t], atol=1e-15
    )


def test_array_matches_scalar(rng):
    t = rng.uniform(-5.0, 80.0, 100)
    np.testing.assert_allclose(LINE(t), [LINE(float(x)) for x in t], atol=1e-15)
    assert LINE([0.0, 15.0]).shape == (2,)
    assert LINE(t.reshape(10, 10)).shape == (10, 10)
    assert isinstance(LINE(3), float)


def test_no_overflow_far_from_ts():
    with np.errstate(over="raise"):
        a = LINE(np.array([-1e4, 1e4]))
    np.testing.assert_allclose(a, [1.0, 0.0])


def test_schedule_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        LINE.lam = 1.0  # type: ignore[misc]


# --------------------------------------------------------------------------- the misprint
def test_printed_formula_leaves_unit_interval():
    a0 = alpha_printed(0.0, 0.3, 15.0)
    assert a0 == pytest.approx(1 - 0.5 * math.exp(4.5))
    assert a0 == pytest.approx(-44.0, abs=0.05)
    assert not 0.0 <= a0 <= 1.0
    assert np.any(alpha_printed(np.linspace(0, 15, 50), 0.3, 15.0) < 0.0)


def test_printed_formula_agrees_after_ts():
    t = np.linspace(15.01, 40.0, 50)
    np.testing.assert_allclose(alpha_printed(t, 0.3, 15.0), LINE(t), atol=1e-15)
    assert alpha_printed(15.0, 0.3, 15.0) == 0.5
    assert alpha_printed(20.0, 0.3, 15.0) == pytest.approx(LINE(20.0), abs=1e-15)


# --------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("lam", "t_s", "field"),
    [
        (0.0, 15.0, "lam"),
        (-0.3, 15.0, "lam"),
        (float("nan"), 15.0, "lam"),
        (float("inf"), 15.0, "lam"),
        ("0.3", 15.0, "lam"),
        (0.3, -1.0, "t_s"),
        (0.3, float("inf"), "t_s"),
        (0.3, None, "t_s"),
    ],
)
def test_bad_inputs_raise_parameter_error(lam, t_s, field):
    for build in (lambda: AlphaSchedule(lam, t_s), lambda: alpha_printed(1.0, lam, t_s)):
        with pytest.raises(ParameterError) as info:
            build()
        assert info.value.field == field
        assert field in str(info.value)


def test_ts_zero_is_accepted():
    alpha = AlphaSchedule(1.0, 0.0)
    assert alpha(0.0) == 0.5
    assert alpha(5.0) == pytest.approx(0.5 * math.exp(-5.0))
