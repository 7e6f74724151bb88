"""The compiled plant integration over one control period (docs/model.md §4, §6, §11)."""

import dataclasses
import itertools

import numpy as np
import pytest
from conftest import random_state

from uvms_opt.exceptions import DimensionError, ParameterError
from uvms_opt.model import UVMSModel
from uvms_opt.model.currents import (
    ConstantCurrent,
    CurrentModel,
    NoCurrent,
    SinusoidalCurrent,
    paper_current,
)
from uvms_opt.model.integration import PeriodResult, integrate_period, rk4_step

PERIOD = 0.02


class OpaqueCurrent(CurrentModel):
    """A current that hides its coefficients: forces the Python path."""

    def __init__(self, inner: CurrentModel) -> None:
        self.inner = inner

    def velocity(self, t: float) -> np.ndarray:
        return self.inner.velocity(t)

    def acceleration(self, t: float) -> np.ndarray:
        return self.inner.acceleration(t)


class BadCoefficients(NoCurrent):
    def coefficients(self) -> np.ndarray:
        return np.zeros(3)


def random_inputs(rng, n_inputs=8):
    """Delivered thrust (5,) and a command (5+n,) partly beyond the bounds."""
    thrust = rng.uniform(-40.0, 40.0, 5)
    command = np.concatenate([rng.uniform(-90.0, 90.0, 5), rng.uniform(-4.5, 4.5, n_inputs - 5)])
    return thrust, command


def as_vector(r: PeriodResult) -> np.ndarray:
    return np.concatenate([r.xi, r.zeta, r.thrust])


def model_with_time_constant(model: UVMSModel, time_constant: float) -> UVMSModel:
    p = model.params
    thrusters = dataclasses.replace(p.thrusters, time_constant=time_constant)
    return UVMSModel(dataclasses.replace(p, thrusters=thrusters), model.options)


@pytest.mark.parametrize(
    "current",
    [paper_current(), ConstantCurrent([0.2, -0.1, 0.05]), NoCurrent()],
    ids=["paper", "constant", "still"],
)
def test_coefficients_reproduce_the_current(current):
    mean, amplitude, omega = current.coefficients()
    for t in (0.0, 0.37, 5.0, 41.3):
        np.testing.assert_allclose(
            mean + amplitude * np.cos(omega * t), current.velocity(t), rtol=0, atol=1e-15
        )
        np.testing.assert_allclose(
            -amplitude * omega * np.sin(omega * t), current.acceleration(t), rtol=0, atol=1e-15
        )


def test_user_current_has_no_coefficients():
    assert OpaqueCurrent(paper_current()).coefficients() is None


@pytest.mark.parametrize("substeps", [1, 4])
@pytest.mark.parametrize("trial", range(5))
def test_kernel_equals_python_fallback(model, rng, trial, substeps):
    xi, zeta = random_state(rng)
    thrust, command = random_inputs(rng)
    t = 7.3 * trial
    fast = integrate_period(model, t, xi, zeta, thrust, command, PERIOD, substeps, paper_current())
    slow = integrate_period(
        model, t, xi, zeta, thrust, command, PERIOD, substeps, OpaqueCurrent(paper_current())
    )
    for a, b in zip(fast, slow, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def test_inputs_not_modified(model, rng):
    xi, zeta = random_state(rng)
    thrust, command = random_inputs(rng)
    copies = [a.copy() for a in (xi, zeta, thrust, command)]
    r = integrate_period(model, 0.0, xi, zeta, thrust, command, PERIOD, 4, paper_current())
    for a, b in zip((xi, zeta, thrust, command), copies, strict=True):
        np.testing.assert_array_equal(a, b)
    assert not np.shares_memory(r.xi, xi)
    assert not np.shares_memory(r.thrust, thrust)


def test_lag_follows_the_exact_first_order_response(model):
    th = model.thrusters
    command = np.array([20.0, -10.0, 30.0, -45.0, 100.0, 2.0, -5.0, 0.5])  # T5 saturates
    target = th.efficiency * np.clip(command, th.lower, th.upper)[:5]
    xi, zeta = model.initial_state()
    thrust = np.zeros(5)
    for k in range(1, 11):
        xi, zeta, thrust, f_td = integrate_period(
            model, (k - 1) * PERIOD, xi, zeta, thrust, command, PERIOD, 4
        )
        exact = target * (1.0 - np.exp(-k * PERIOD / th.time_constant))
        np.testing.assert_allclose(thrust, exact, rtol=1e-6)
        np.testing.assert_array_equal(f_td[:5], thrust)
        np.testing.assert_array_equal(f_td[5:], [2.0, -3.0, 0.5])


def test_saturation_of_commands_beyond_the_bounds(model, rng):
    th = model.thrusters
    xi, zeta = random_state(rng)
    thrust, command = random_inputs(rng)
    command[[0, 3]] = [250.0, -80.0]
    command[[5, 7]] = [7.0, -3.5]
    clipped = np.clip(command, th.lower, th.upper)
    beyond = integrate_period(model, 1.0, xi, zeta, thrust, command, PERIOD, 4, paper_current())
    at = integrate_period(model, 1.0, xi, zeta, thrust, clipped, PERIOD, 4, paper_current())
    for a, b in zip(beyond, at, strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(beyond.f_td[5:], clipped[5:])
    # Far beyond the bounds, the thrust settles at η · bound, never beyond.
    far = np.full(8, 1e4)
    thrust = np.zeros(5)
    for _ in range(25):  # 0.5 s = 10 time constants
        xi, zeta, thrust, _ = integrate_period(model, 0.0, xi, zeta, thrust, far, PERIOD, 4)
        assert np.all(thrust <= th.efficiency * th.upper[:5])
    np.testing.assert_allclose(thrust, th.efficiency * th.upper[:5], rtol=1e-4)


def test_no_lag_equals_held_generalized_force(model, rng):
    # T_c = 0: the thrust is η sat(T_cmd) at once, so the period is RK4 of (ξ, ζ)
    # under the held τ = B [η sat(T_cmd); sat(τ_m)], which rk4_step computes.
    instant = model_with_time_constant(model, 0.0)
    th = instant.thrusters
    current = paper_current()
    xi, zeta = random_state(rng)
    thrust, command = random_inputs(rng)
    r = integrate_period(instant, 2.0, xi, zeta, thrust, command, PERIOD, 4, current)
    sat = np.clip(command, th.lower, th.upper)
    delivered = np.concatenate([th.efficiency * sat[:5], sat[5:]])
    np.testing.assert_allclose(r.thrust, delivered[:5], rtol=1e-15)
    np.testing.assert_allclose(r.f_td, delivered, rtol=1e-15)
    tau = th.B @ delivered
    x, z = xi, zeta
    for k in range(4):
        x, z = rk4_step(instant, 2.0 + k * PERIOD / 4, x, z, tau, PERIOD / 4, current)
    np.testing.assert_allclose(r.xi, x, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(r.zeta, z, rtol=1e-12, atol=1e-12)


def test_rk4_converges_at_fourth_order(model, rng):
    # Halving the step divides the change of the end state by 2⁴ (from above: the
    # lag's h/T_c = 0.05..0.2 is not yet fully asymptotic).
    xi, zeta = random_state(rng)
    thrust, command = random_inputs(rng)
    ends = [
        as_vector(
            integrate_period(model, 3.0, xi, zeta, thrust, command, PERIOD, n, paper_current())
        )
        for n in (2, 4, 8, 16)
    ]
    diffs = [np.linalg.norm(b - a) for a, b in itertools.pairwise(ends)]
    ratios = [d0 / d1 for d0, d1 in itertools.pairwise(diffs)]
    assert diffs[-1] > 1e-9  # well above rounding
    for ratio in ratios:
        assert 14.0 < ratio < 18.5, ratios
    assert abs(ratios[-1] - 16.0) < abs(ratios[0] - 16.0), ratios


def test_energy_conserved_without_dissipation(model, rng):
    # docs/model.md §6, through the period integration at 4 substeps per 20 ms.
    conservative = model.with_options(damping=False, lift=False, restoring=False)
    xi, zeta = random_state(rng)
    zeta *= 0.5
    e0 = conservative.kinetic_energy(xi, zeta)
    thrust, command = np.zeros(5), np.zeros(8)
    for k in range(round(10.0 / PERIOD)):
        xi, zeta, thrust, _ = integrate_period(
            conservative, k * PERIOD, xi, zeta, thrust, command, PERIOD, 4
        )
    np.testing.assert_array_equal(thrust, 0.0)
    drift = abs(conservative.kinetic_energy(xi, zeta) - e0) / e0
    assert drift < 1e-4, drift


@pytest.mark.parametrize(
    ("name", "xi", "zeta", "thrust", "command"),
    [
        ("xi", np.zeros(8), np.zeros(9), np.zeros(5), np.zeros(8)),
        ("zeta", np.zeros(9), np.zeros((9, 1)), np.zeros(5), np.zeros(8)),
        ("thrust", np.zeros(9), np.zeros(9), np.zeros(8), np.zeros(8)),
        ("f_command", np.zeros(9), np.zeros(9), np.zeros(5), np.zeros(9)),
    ],
)
def test_bad_shapes_are_named(model, name, xi, zeta, thrust, command):
    with pytest.raises(DimensionError, match=name):
        integrate_period(model, 0.0, xi, zeta, thrust, command, PERIOD, 4)


@pytest.mark.parametrize(
    ("period", "substeps", "field"),
    [
        (0.0, 4, "period"),
        (-0.02, 4, "period"),
        (float("nan"), 4, "period"),
        (float("inf"), 4, "period"),
        ("soon", 4, "period"),
        (PERIOD, 0, "substeps"),
        (PERIOD, 2.5, "substeps"),
        (PERIOD, True, "substeps"),
    ],
)
def test_bad_period_or_substeps(model, period, substeps, field):
    xi, zeta = model.initial_state()
    with pytest.raises(ParameterError, match=field) as err:
        integrate_period(model, 0.0, xi, zeta, np.zeros(5), np.zeros(8), period, substeps)
    assert err.value.field == field


def test_bad_coefficients_rejected(model):
    xi, zeta = model.initial_state()
    with pytest.raises(DimensionError, match="coefficients"):
        integrate_period(
            model, 0.0, xi, zeta, np.zeros(5), np.zeros(8), PERIOD, 4, BadCoefficients()
        )


def test_sinusoidal_current_compiled_and_opaque_agree_over_many_periods(model, rng):
    current = SinusoidalCurrent([0.1, 0.0, -0.05], [0.3, 0.2, 0.1], [1.0, 2.0, 3.0])
    opaque = OpaqueCurrent(current)
    xi, zeta = random_state(rng)
    thrust, command = random_inputs(rng)
    a = b = PeriodResult(xi, zeta, thrust, np.zeros(8))
    for k in range(10):
        a = integrate_period(model, k * PERIOD, a.xi, a.zeta, a.thrust, command, PERIOD, 2, current)
        b = integrate_period(model, k * PERIOD, b.xi, b.zeta, b.thrust, command, PERIOD, 2, opaque)
    np.testing.assert_allclose(as_vector(a), as_vector(b), rtol=1e-11, atol=1e-11)
