"""No NaN through the HQP step: bad inputs refused by name, ``optimal`` only finite, feasible.

Issue 15's examples reproduced on the line scenario's own planned states
(the HQP step with NaN in ζ_prev returned a NaN ζ_d called ``optimal``, 32
of 32; with NaN in δ̂ ``optimal`` without the actuator rows, 24 of 32; NaN
in ξ raised numba's ``LinAlgError``), then a bounded hypothesis fuzz of HQP
steps on random states and inputs with NaN, ±inf and huge entries.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import uvms_opt
from uvms_opt.exceptions import ArgumentTypeError, DimensionError, UvmsError
from uvms_opt.planning import Configuration, PlannerConfig, load_scenario
from uvms_opt.planning.hqp import (
    HierarchicalPlanner,
    HQPSettings,
    TaskStack,
    build_hqp_planner,
    solve_stack,
)

MAGNITUDE = "|entry| <= 1e+150"
SPECIALS = (math.nan, math.inf, -math.inf, 1e300, -1e300, 1e149, 1e40)


@pytest.fixture(autouse=True)
def _quiet() -> Iterator[None]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


@pytest.fixture(scope="module")
def line() -> tuple[HierarchicalPlanner, list[tuple[np.ndarray, float, np.ndarray]]]:
    """The line scenario's strict HQP and 32 states of its own plan (ξ, t, ζ_prev)."""
    model = uvms_opt.load_model()
    planner = build_hqp_planner(
        model, PlannerConfig.from_scenario(load_scenario("line"), variant="c1")
    )
    plan = planner.run()
    picks = np.linspace(1, plan.time.shape[0] - 1, 32).astype(int)
    return planner, [(plan.xi[i], float(plan.time[i]), plan.zeta[i - 1]) for i in picks]


def _poked(value: np.ndarray, k: int, special: float) -> np.ndarray:
    out = np.array(value, dtype=float)
    out[k % out.shape[0]] = special
    return out


# ----------------------------------------------------------------------------- the examples
def test_nan_in_zeta_prev_is_invalid_input_and_zeta_d_is_zero(line) -> None:
    planner, states = line
    for k, (xi, t, zp) in enumerate(states):
        zeta, res = planner.step(xi, t, _poked(zp, k, math.nan), np.zeros(9))
        # before: a NaN ζ_d with status "optimal" (32 of 32)
        assert res.status == f"invalid input: zeta_prev: nan at [{k % 9}] ({MAGNITUDE})"
        assert not res.ok
        np.testing.assert_array_equal(zeta, np.zeros(9))  # no valid ζ_prev: stop


def test_nan_in_delta_hat_is_invalid_input_and_zeta_prev_is_kept(line) -> None:
    planner, states = line
    for k, (xi, t, zp) in enumerate(states):
        zeta, res = planner.step(xi, t, zp, _poked(np.zeros(9), k, math.nan))
        # before: "optimal" without the actuator rows (24 of 32)
        assert res.status == f"invalid input: delta_hat: nan at [{k % 9}] ({MAGNITUDE})"
        expected = np.zeros(9)
        expected[planner.index] = zp[planner.index]  # hold ζ_prev on the planned coordinates
        np.testing.assert_array_equal(zeta, expected)


def test_nan_in_xi_is_invalid_input_not_a_linalg_error(line) -> None:
    planner, states = line
    for k, (xi, t, zp) in enumerate(states):
        zeta, res = planner.step(_poked(xi, k, math.nan), t, zp)  # before: LinAlgError
        assert res.status == f"invalid input: xi_hat: nan at [{k % 9}] ({MAGNITUDE})"
        assert np.all(np.isfinite(zeta))
    conf = Configuration.of(planner.model, _poked(states[0][0], 6, math.inf))
    assert planner.solve(conf, 1.0).status == f"invalid input: conf.xi: inf at [6] ({MAGNITUDE})"


def test_every_level_is_refused_with_no_residual(line) -> None:
    planner, states = line
    xi, t, zp = states[3]
    _, res = planner.step(xi, t, _poked(zp, 0, 1e300))
    assert res.status == f"invalid input: zeta_prev: 1e+300 at [0] ({MAGNITUDE})"
    assert [lv.name for lv in res.levels] == list(planner.level_names)
    assert all(lv.status == res.status and math.isnan(lv.residual) for lv in res.levels)
    assert res.relaxation == 0.0 and res.n_active == 0


@pytest.mark.parametrize("t", [math.nan, math.inf, -math.inf])
def test_a_time_that_is_not_finite_is_refused(line, t: float) -> None:
    planner, states = line
    xi, _, zp = states[5]
    zeta, res = planner.step(xi, t, zp)
    assert res.status == f"invalid input: t: {t} (a finite time [s])"
    np.testing.assert_array_equal(zeta[planner.index], zp[planner.index])


def test_wrong_types_and_shapes_raise_naming_the_argument(line) -> None:
    planner, states = line
    xi, t, zp = states[0]
    with pytest.raises(ArgumentTypeError, match=r"^invalid input: t: '1.0' \(a finite time"):
        planner.step(xi, "1.0", zp)  # type: ignore[arg-type]
    with pytest.raises(DimensionError, match=r"^zeta_prev: "):
        planner.step(xi, t, zp[:5])
    with pytest.raises(DimensionError, match=r"^delta_hat: "):
        planner.step(xi, t, zp, np.zeros((9, 1)))


def test_valid_inputs_are_planned_as_before(line) -> None:
    planner, states = line
    xi, t, zp = states[7]
    zeta, res = planner.step(xi, t, zp, np.zeros(9))
    assert res.ok and np.all(np.isfinite(zeta))
    again = planner.solve(Configuration.of(planner.model, xi), t, zp, np.zeros(9))
    np.testing.assert_array_equal(again.zeta, zeta)


def _stack(line) -> tuple[HierarchicalPlanner, TaskStack]:
    planner, states = line
    xi, t, zp = states[10]
    return planner, planner.build_stack(Configuration.of(planner.model, xi), t, zp)


@pytest.mark.parametrize(
    "solver", [HQPSettings(), HQPSettings(shortcut=False), HQPSettings(mode="weighted")]
)
def test_a_stack_that_is_not_numbers_is_a_failure_with_a_finite_zeta(line, solver) -> None:
    _, stack = _stack(line)
    h = stack.h.copy()
    h[0] = math.nan
    res = solve_stack(stack._replace(h=h), solver)
    # a NaN row is never satisfied; the level QP holding it is refused
    assert res.status.startswith(
        "failed: a QP of the step out of range (invalid input: problem.h: nan at [0]"
    ), res.status
    assert np.all(np.isfinite(res.zeta)) and not res.ok and res.relaxation == 0.0
    level = stack.levels[0]
    A = level.A.copy()
    A[0, 0] = math.nan
    res = solve_stack(stack._replace(levels=(level._replace(A=A), *stack.levels[1:])), solver)
    # before: numba's LinAlgError from the SVD of the task rows
    assert res.status.startswith("failed: ") and np.all(np.isfinite(res.zeta))


def test_an_internal_qp_out_of_range_is_a_failure_not_invalid_input(line) -> None:
    _, stack = _stack(line)
    level = stack.levels[0]
    b = level.b.copy()
    b[0] = 1e149  # valid, but its weighted QP's q overflows MAX_ENTRY
    huge = stack._replace(levels=(level._replace(b=b), *stack.levels[1:]))
    res = solve_stack(huge, HQPSettings(mode="weighted"))
    assert res.status.startswith("failed: a QP of the step out of range (invalid input: ")
    assert np.all(np.isfinite(res.zeta))


# ----------------------------------------------------------------------------- fuzz
@pytest.fixture(scope="module")
def planners(line) -> list[HierarchicalPlanner]:
    planner, _ = line
    cfg = PlannerConfig.from_scenario(load_scenario("line"), variant="c1")
    model = planner.model
    return [
        planner,
        build_hqp_planner(model, cfg, HQPSettings(shortcut=False)),
        build_hqp_planner(model, cfg, HQPSettings(mode="weighted")),
        build_hqp_planner(model, cfg, HQPSettings(relax=False)),
    ]


def _violation(stack: TaskStack, x: np.ndarray) -> float:
    r = np.concatenate([np.zeros(1), stack.lb - x, x - stack.ub, stack.G @ x - stack.h])
    return math.inf if np.isnan(r).any() else float(r.max())


@settings(
    max_examples=300,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(
    which=st.integers(0, 3),
    seed=st.integers(0, 2**32 - 1),
    scale=st.sampled_from([0.1, 1.0, 10.0, 100.0]),
    pokes=st.lists(st.tuples(st.integers(0, 3), st.integers(0, 8), st.sampled_from(SPECIALS)),
                   max_size=2),
)  # fmt: skip
def test_fuzz_hqp_steps(planners, which: int, seed: int, scale: float, pokes) -> None:
    planner = planners[which]
    rng = np.random.default_rng(seed)
    xi = np.concatenate([rng.uniform(-5, 5, 3), rng.uniform(-0.6, 0.6, 3) * [1, 1, 5],
                         rng.uniform(-2, 2, 3)])  # fmt: skip
    zp = rng.normal(size=9) * scale * 0.1
    dh = rng.normal(size=9) * scale * 10.0
    t = float(rng.uniform(0.0, 30.0))
    for arg, k, value in pokes:
        if arg == 3:
            t = value
        else:
            (xi, zp, dh)[arg][k] = value
    try:
        zeta, res = planner.step(xi, t, zp, dh)
    except UvmsError:  # the library's own documented errors only
        return
    assert np.all(np.isfinite(zeta)), res.status
    inputs_ok = all(np.all(np.abs(a) <= 1e150) for a in (xi, zp, dh)) and math.isfinite(t)
    assert res.status.startswith("invalid input: ") != inputs_ok, res.status
    if res.status == "optimal":
        stack = planner.build_stack(Configuration.of(planner.model, xi), t, zp, dh)
        assert _violation(stack, zeta[stack.coordinates]) <= 1e-6, res.status


# ----------------------------------------------------------------- data that are not real numbers
def test_inputs_of_no_real_dtype_are_invalid_input(line) -> None:
    planner, states = line
    xi, t, zp = states[3]
    cases = [
        ((xi + 1j, t, zp, None), "xi_hat: expected real numbers, got dtype complex128"),
        ((xi.astype(object), t, zp, None), "xi_hat: expected real numbers, got dtype object"),
        ((np.array(["0"] * 9), t, zp, None), "xi_hat: expected real numbers, got dtype <U1"),
        ((xi, t, zp + 1j, None), "zeta_prev: expected real numbers, got dtype complex128"),
        ((xi, t, zp, np.array(["1"] * 9)), "delta_hat: expected real numbers, got dtype <U1"),
        ((xi, t, zp, np.zeros(9, dtype=bool)), "delta_hat: expected real numbers, got dtype bool"),
    ]
    for args, reason in cases:
        zeta, res = planner.step(*args)  # before: "optimal", the imaginary part dropped
        assert res.status == f"invalid input: {reason}"
        assert np.all(np.isfinite(zeta))
    zeta, res = planner.step(xi, t, zp + 1j)
    np.testing.assert_array_equal(zeta, np.zeros(9))  # a complex ζ_prev is not held


def test_a_bool_time_is_invalid_input(line) -> None:
    planner, states = line
    xi, _, zp = states[3]
    for t in (True, np.True_):
        _, res = planner.step(xi, t, zp)  # before: True taken as t = 1 s
        assert res.status == f"invalid input: t: {t} (a finite time [s], not a bool)"


def test_a_real_dtype_still_plans(line) -> None:
    planner, states = line
    xi, t, zp = states[3]
    zeta, res = planner.step(xi, t, zp)
    zeta32, res32 = planner.step(xi.astype(np.float32).astype(float), t, zp.astype(np.float32))
    assert res.status == res32.status == "optimal"
    np.testing.assert_allclose(zeta32, zeta, atol=1e-4)
