"""The online HQP's δ̂-free solutions, reused across runs (planning/hqp/reuse.py).

Reuse must not change a run: a step's ζ_d is the δ̂-free solution only when
that solution satisfies this δ̂'s actuator rows (then it solves the whole
stack, by lexicographic optimality), else the whole stack is solved.
"""

import numpy as np
import pytest

from uvms_opt.planning import Configuration, PlannerConfig, load_scenario
from uvms_opt.planning.hqp import HQPSettings, build_hqp_planner
from uvms_opt.planning.hqp.reuse import FreeSolutions, delta_free
from uvms_opt.sim import build_method, components, load, simulate

SHORT = {"duration": 3.0}


def _planner(model, **settings):
    cfg = PlannerConfig.from_scenario(load_scenario("line"), variant="c1")
    return build_hqp_planner(model, cfg, HQPSettings(**settings))


def test_a_run_is_the_same_with_kept_solutions_and_the_next_draw_reuses_them(monkeypatch):
    components.FREE_SOLUTIONS.clear()
    first = simulate(load("line", SHORT), "hqp", "proposed", "qp")
    misses = components.FREE_SOLUTIONS.misses
    assert misses > 100
    other = simulate(load("line", {**SHORT, "seed": 7}), "hqp", "proposed", "qp")
    assert components.FREE_SOLUTIONS.misses == misses  # the same planned states: all kept
    monkeypatch.setattr(type(components.FREE_SOLUTIONS), "step", lambda *a: None)
    for scenario, kept in (
        (load("line", SHORT), first),
        (load("line", {**SHORT, "seed": 7}), other),
    ):
        plain = simulate(scenario, "hqp", "proposed", "qp")  # every step solved whole
        for name in ("xi_d", "xi", "u_c", "f_delivered"):
            assert np.array_equal(getattr(kept, name), getattr(plain, name)), name
        assert kept.status == plain.status


def _start(model):
    """The line's planned start: the arm at its initial joint angles."""
    source = build_method(load("line", SHORT), "hqp", "proposed", "qp").source
    return Configuration.of(model, source.xi0)


def test_a_binding_row_solves_the_whole_stack(model):
    planner = _planner(model)
    assert delta_free(planner)
    free = FreeSolutions()
    conf = _start(model)
    zp = np.zeros(model.n_dof)
    plain = planner._solve(conf, 0.0, zp, zp)
    kept = free.step(planner, b"k", conf, 0.0, zp, zp)
    assert kept is not None and np.array_equal(kept.zeta, plain.zeta)
    # a disturbance beyond what the thrusters can hold: the δ̂-free ζ violates the rows
    huge = np.zeros(model.n_dof)
    huge[2] = 1e4
    assert free.step(planner, b"k", conf, 0.0, zp, huge) is None
    assert (free.hits, free.misses, len(free)) == (1, 1, 1)
    with pytest.raises(ValueError):
        kept.zeta[0] = 1.0  # shared by every run that reuses it: read-only


@pytest.mark.parametrize(
    "settings",
    [{"effort_weight": 0.1}, {"mode": "weighted", "effort_weight": 1.0}, {"holding_level": 1}],
)
def test_a_stack_that_reads_the_disturbance_is_never_reused(model, settings):
    planner = _planner(model, **settings)
    assert not delta_free(planner)
    assert not planner.reuse_free_solutions(FreeSolutions(), b"k")


def test_an_observer_sees_every_qp(model):
    planner = _planner(model)
    free = FreeSolutions()
    planner.observer = lambda problem: None
    conf = _start(model)
    zp = np.zeros(model.n_dof)
    assert free.step(planner, b"k", conf, 0.0, zp, zp) is None and len(free) == 0
