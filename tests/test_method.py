"""The loop assembled once (uvms_opt/sim/method.py): registries, parts, observers, faults."""

from dataclasses import replace

import numpy as np
import pytest

from uvms_opt.allocation import Fault, FaultMask, PseudoInverseAllocator, QPAllocator
from uvms_opt.control import CONTROLLERS, build_controller
from uvms_opt.exceptions import ConfigError, ParameterError
from uvms_opt.planning import build_hqp_planner, build_planner
from uvms_opt.registry import Registry
from uvms_opt.sim import (
    ALLOCATORS,
    ESTIMATORS,
    PLANNERS,
    Observer,
    OfflinePlan,
    OnlineHQP,
    build_method,
    load,
    nominal_model,
    simulate,
)
from uvms_opt.sim.components import DISTURBANCE

SHORT = {"duration": 2.0}
ARRAYS = ("xi", "zeta", "xi_hat", "xi_d", "zeta_d", "u_c", "f_command", "tau_applied",
          "delta_hat", "measurement", "ee_error_position")  # fmt: skip


@pytest.fixture(scope="module")
def scenario():
    return load("line", SHORT)


@pytest.fixture(scope="module")
def reference_run(scenario):
    return simulate(scenario)


def _same(a, b) -> None:
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert list(a.allocation_status) == list(b.allocation_status)
    assert list(a.planner_status) == list(b.planner_status)


# --- registries -----------------------------------------------------------------------


def test_registries_hold_the_shipped_parts():
    assert tuple(PLANNERS) == ("c1", "c2", "pinv", "hqp", "trajopt", "rhc")
    assert tuple(CONTROLLERS) == ("proposed", "idc", "ctc", "hinf_ekf")
    assert tuple(ESTIMATORS) == ("ekf", "exact")
    assert tuple(ALLOCATORS) == ("pinv", "qp")
    for reg in (PLANNERS, CONTROLLERS, ESTIMATORS, ALLOCATORS):
        for entry in reg.values():
            assert entry.summary and "\n" not in entry.summary, entry.name
    # what each part needs and gives is declared, not tested by name in the loop
    assert CONTROLLERS["hinf_ekf"].needs == (DISTURBANCE,)
    assert ESTIMATORS["ekf"].provides == (DISTURBANCE,)
    assert ESTIMATORS["exact"].provides == ()


@pytest.mark.parametrize(
    ("kind", "registry"),
    [("planner", PLANNERS), ("controller", CONTROLLERS), ("estimator", ESTIMATORS),
     ("allocator", ALLOCATORS)],
)  # fmt: skip
def test_an_unknown_name_is_one_line_listing_the_known_ones(kind, registry, scenario):
    with pytest.raises(ParameterError) as info:
        build_method(scenario, **{kind: "nope"})
    assert info.value.field == kind
    text = str(info.value)
    assert "\n" not in text and "'nope'" in text
    assert all(repr(name) in text for name in registry)


def test_a_registry_of_ones_own():
    reg: Registry = Registry("shape")

    @reg.register("unit", needs=("a ruler",))
    def unit() -> float:
        """A shape of size one.

        More text.
        """
        return 1.0

    assert reg["unit"].factory() == 1.0 and reg["unit"].summary == "A shape of size one."
    assert "unit  A shape of size one. [needs: a ruler]" in reg.help()
    with pytest.raises(ParameterError, match="already registered"):
        reg.register("unit", unit)
    with pytest.raises(ParameterError, match="one-line summary"):
        reg.register("blank", lambda: 0.0)
    reg.register("unit", lambda: 2.0, summary="Two.", replace=True)
    assert reg["unit"].factory() == 2.0


def test_the_h_infinity_law_gets_the_augmented_filter(scenario):
    m = build_method(scenario, controller="hinf_ekf", warm=False)
    assert m.estimator.n_states > 2 * m.model.n_dof  # the disturbance states
    assert m.controller.needs == (DISTURBANCE,)
    with pytest.raises(ParameterError) as info:
        build_method(scenario, controller="hinf_ekf", estimator="exact", warm=False)
    assert info.value.field == "estimator" and "disturbance estimate" in str(info.value)
    assert "['ekf']" in str(info.value)


# --- the assembly ---------------------------------------------------------------------


def test_simulate_is_build_method_then_run(scenario, reference_run):
    m = build_method(scenario)
    assert isinstance(m.source, OfflinePlan) and m.name == "proposed_c1"
    assert m.components == {"planner": "c1", "controller": "proposed", "allocator": "pinv",
                            "estimator": "ekf"}  # fmt: skip
    _same(m.run(), reference_run)


def test_a_method_runs_once(scenario):
    m = build_method(scenario, warm=False)
    m.run()
    with pytest.raises(ConfigError, match="runs once"):
        m.run()


def test_parts_built_by_hand_give_the_same_run(scenario, reference_run):
    model = nominal_model(scenario)
    xi0 = model.initial_state()[0]
    planner = build_planner(model, replace(scenario.planner, variant="c1"), xi0)
    controller = build_controller("proposed", model, scenario.controller, scenario.dt)
    m = build_method(scenario, planner, controller, PseudoInverseAllocator(model.thrusters))
    assert m.components["planner"] == "ClosedLoopPlanner"
    assert m.components["controller"] == "TrackingController"
    _same(m.run(), reference_run)


def test_an_online_planner_object_runs_online():
    sc = load("line", {"duration": 1.0})
    model = nominal_model(sc)
    xi0 = model.initial_state()[0]
    planner = build_hqp_planner(model, replace(sc.planner, variant="c1"), sc.hqp, xi0=xi0)
    m = build_method(sc, planner, allocator="qp")
    assert isinstance(m.source, OnlineHQP)
    _same(m.run(), simulate(sc, "hqp", "proposed", "qp"))


def test_the_initial_state_is_the_plants_and_the_plans(scenario):
    m = build_method(scenario, warm=False)
    xi0 = m.initial_state[0].copy()
    xi0[7] += 0.1  # q2
    r = build_method(scenario, initial_state=(xi0, np.zeros(9)), warm=False).run()
    np.testing.assert_array_equal(r.xi[0], xi0)
    np.testing.assert_array_equal(r.xi_d[0], xi0)
    with pytest.raises(ParameterError, match="initial_state xi"):
        build_method(scenario, initial_state=(np.zeros(3), np.zeros(9)), warm=False)


def test_a_fresh_plant_is_the_assembled_one():
    sc = load("line", {**SHORT, "plant": {"uncertainty_mode": "random"}})
    m = build_method(sc, warm=False)
    other = m.new_plant()
    assert other is not m.plant
    xi0 = m.initial_state[0]
    np.testing.assert_array_equal(other.model.mass_matrix(xi0), m.plant.model.mass_matrix(xi0))


def test_the_wall_time_is_the_run_after_a_warm_up(scenario):
    from uvms_opt.sim import method as method_module

    r = simulate(scenario, "pinv", "ctc")  # first use of these names in this process?
    assert ("pinv", "ctc", "pinv", "ekf") in method_module._WARMED
    m = build_method(scenario, "pinv", "ctc")
    assert 0.0 < m.build_time < r.wall_time + 1.0
    assert r.wall_time > float(np.sum(r.compute_time))


# --- observers ------------------------------------------------------------------------


class _Log(Observer):
    def __init__(self) -> None:
        self.calls: list[str] = []
        self.periods: list = []
        self.commands: list[np.ndarray] = []

    def start(self, method) -> None:
        self.calls.append(f"start {method.name}")

    def before_allocation(self, k, t, u_c) -> None:
        self.commands.append(u_c.copy())

    def period(self, period) -> None:
        self.periods.append(period)

    def finish(self, result) -> None:
        self.calls.append(f"finish {result.status}")


def test_observers_see_every_period_and_change_nothing(scenario, reference_run):
    log = _Log()
    seen: list[int] = []
    r = build_method(scenario, planner="hqp", allocator="qp").run(
        observers=[log, lambda p: seen.append(p.k)]
    )
    _same(r, simulate(scenario, "hqp", "proposed", "qp"))
    n = r.time.shape[0]
    assert log.calls == ["start proposed_hqp_qp", "finish ok"]
    assert seen == list(range(n)) and len(log.commands) == n
    for p in log.periods[:: n // 7]:
        k = p.k
        assert p.t == r.time[k]
        np.testing.assert_array_equal(p.xi, r.xi[k])
        np.testing.assert_array_equal(p.control.u_c, r.u_c[k])
        np.testing.assert_array_equal(log.commands[k], r.u_c[k])
        np.testing.assert_array_equal(p.allocation.f_td, r.f_command[k])
        np.testing.assert_array_equal(p.reference.xi, r.xi_d[k])
        np.testing.assert_array_equal(p.estimate.xi, r.xi_hat[k])
        assert p.planner_status == r.planner_status[k]
        if k > 0:  # what the period was handed: the period before's τ and δ̂
            np.testing.assert_array_equal(p.tau_prev, r.tau_applied[k - 1])
            np.testing.assert_array_equal(p.delta_prev, r.delta_hat[k - 1])
    with pytest.raises(ParameterError, match="observers"):
        build_method(scenario, warm=False).run(observers=[3])


# --- the allocator's time (faults) ----------------------------------------------------


def test_a_timed_fault_needs_the_time(model):
    th = model.thrusters
    u = np.array([20.0, 5.0, 3.0, 0.0, 1.0, 2.0, 0.1, 0.2, 0.1])
    timed = QPAllocator(th, fault=[Fault(1, 0.0, start=12.0)])
    with pytest.raises(ParameterError) as info:
        timed.allocate(u)  # not "every fault" (stuck at once), not "none" (never): an error
    assert info.value.field == "t" and "12.0 s" in str(info.value)
    with pytest.raises(ParameterError, match=r"^t: "):
        timed.build_problem(u)
    assert timed.allocate(u, 11.99).f_td[1] != 0.0
    assert timed.allocate(u, 12.0).f_td[1] == 0.0
    always = QPAllocator(th, fault=[Fault(1, 0.0)])  # start -inf: no time needed
    assert always.allocate(u).f_td[1] == 0.0
    assert QPAllocator(th).allocate(u).ok  # no fault: no time needed
    mask = FaultMask((Fault(1, 3.0), Fault(2, 1.0, start=5.0)))
    assert mask.timed and not FaultMask((Fault(1, 3.0),)).timed
    with pytest.raises(ParameterError, match=r"^t: "):
        mask.stuck(8)
    assert mask.stuck(8, 4.0)[0].tolist() == [False, True] + [False] * 6
    with pytest.raises(ParameterError, match=r"^t: "):
        Fault(0, 1.0, start=2.0).active()
    assert Fault(0, 1.0).active()


def test_the_loop_applies_the_fault_at_its_time():
    sc = load("fault", {"duration": 13.0})
    r = simulate(sc, "c1", "proposed", "qp")
    before, after = r.time < 12.0, r.time >= 12.0
    assert np.abs(r.f_command[before, 1]).max() > 1.0
    np.testing.assert_array_equal(r.f_command[after, 1], 0.0)
