"""The HQP step's fast paths give the numbers of the general ones, bit for bit.

The shipped limits fused into one compiled call (``planning/limits/fused.py``)
against the limits evaluated one by one; the coordination task's lean
pseudo-inverse against ``np.linalg.pinv``; the weighted mode's shortcut and
the shortcut cascade's own box check against the paths without them.
"""

import numpy as np
import pytest

from uvms_opt.planning import Configuration, PlannerConfig, load_scenario
from uvms_opt.planning.closed_form import RCOND
from uvms_opt.planning.hqp import HQPSettings, build_hqp_planner, solve_stack
from uvms_opt.planning.hqp.stack import build_task_stack
from uvms_opt.planning.limits import DepthLimit, JointLimit, VelocityLimit
from uvms_opt.planning.limits.fused import FusedLimits, fuse_limits
from uvms_opt.planning.tasks.coordination import pinv

SETTINGS = {
    "shipped": {},
    "pitch limit": {"pitch_limit": 0.05},
    "no actuator rows": {"actuator": False},
    "closed-form secondary, effort": {"secondary": "closed_form", "effort_weight": 0.1},
}


def _planner(model, scenario="circle", **settings):
    cfg = PlannerConfig.from_scenario(load_scenario(scenario), variant="c1")
    return build_hqp_planner(model, cfg, HQPSettings(**settings))


def _same_stack(a, b):
    for field in ("lb", "ub", "G", "h", "anchor"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    assert a.row_labels == b.row_labels and a.widened == b.widened
    for la, lb in zip(a.levels, b.levels, strict=True):
        assert la.name == lb.name
        assert np.array_equal(la.A, lb.A) and np.array_equal(la.b, lb.b)


@pytest.mark.parametrize("name", sorted(SETTINGS))
def test_fused_limits_build_the_stack_of_the_limits_one_by_one(model, rng, name):
    planner = _planner(model, **SETTINGS[name])
    assert isinstance(planner._fused, FusedLimits)
    widened = 0
    for k in range(25):
        xi, _ = model.initial_state()
        xi = xi + rng.normal(0.0, 0.3, model.n_dof)
        zp = rng.normal(0.0, 0.2, model.n_dof)
        dh = rng.normal(0.0, 40.0, model.n_dof) if k % 2 else None  # rows widened to holding
        conf = Configuration.of(model, xi)
        fused = build_task_stack(planner.step_context(conf, 1.0, zp, dh), planner._stack,
                                 planner._fused, planner._box_labels)  # fmt: skip
        general = build_task_stack(planner.step_context(conf, 1.0, zp, dh), planner._stack,
                                   planner.limits, planner._box_labels)  # fmt: skip
        _same_stack(fused, general)
        widened += bool(general.widened)
    if name != "no actuator rows":
        assert widened > 0  # the widened rows' path was taken


def test_only_the_shipped_limits_are_fused(model):
    size = model.n_dof

    class MyJoints(JointLimit):
        pass

    assert fuse_limits([VelocityLimit(), JointLimit(model)], size) is not None
    assert fuse_limits([], size) is not None
    assert fuse_limits([MyJoints(model)], size) is None  # a subclass may change its rows
    assert fuse_limits([DepthLimit(-1.0, 5.0)], size) is None
    assert fuse_limits([VelocityLimit(), VelocityLimit()], size) is None
    assert fuse_limits([VelocityLimit(np.ones(size + 1))], size) is None  # its error, unfused
    holding = _planner(model, holding_level=2)
    assert holding._fused is None  # the actuator rows carry the holding force's change


def test_a_planner_whose_limits_were_replaced_uses_them(model, rng):
    planner = _planner(model)
    xi, _ = model.initial_state()
    conf = Configuration.of(model, xi)
    planner.limits = (VelocityLimit(np.full(model.n_dof, 0.01)),)
    stack = planner.build_stack(conf, 0.0)
    assert np.all(stack.ub <= 0.01) and stack.G.shape[0] == 0


def test_pinv_is_numpys_bit_for_bit(rng):
    for k in range(400):
        m, n = int(rng.integers(1, 9)), int(rng.integers(1, 10))
        a = rng.normal(size=(m, n)) * 10.0 ** float(rng.integers(-4, 4))
        if k % 3 == 0:
            a[:, int(rng.integers(n))] = 0.0  # rank loss
        if k % 5 == 0 and m > 1:
            a[0] = 2.0 * a[-1]
        if k % 7 == 0:
            a = a[:, ::-1]  # not contiguous
        assert np.array_equal(pinv(a), np.linalg.pinv(a, rcond=RCOND))
    assert np.array_equal(pinv(np.zeros((5, 8))), np.zeros((8, 5)))
    with pytest.raises(np.linalg.LinAlgError):
        pinv(np.full((5, 8), np.nan))


@pytest.mark.parametrize("mode", ["strict", "weighted"])
def test_the_shortcut_paths_answer_as_the_problems_they_skip(model, rng, mode):
    planner = _planner(model, "line", mode=mode)
    observed = []
    watched = _planner(model, "line", mode=mode)
    watched.observer = lambda problem, origin: observed.append(origin)  # no shortcut kernel
    plan = planner.run(duration=6.0)
    for k in range(1, plan.time.shape[0], 9):
        zp = plan.zeta[k - 1] + rng.normal(0.0, 0.05, model.n_dof)
        conf = Configuration.of(model, plan.xi[k])
        fast = planner.solve(conf, plan.time[k], zp)
        slow = watched.solve(conf, plan.time[k], zp)
        assert fast.status == slow.status
        np.testing.assert_allclose(fast.zeta, slow.zeta, rtol=0.0, atol=1e-12)
    assert observed


def test_contradictory_bounds_in_the_shortcut_cascade_are_relaxed(model):
    planner = _planner(model, "line")
    xi, _ = model.initial_state()
    xi[7] = JointLimit(model).q_upper[1] + 0.01  # beyond the margin: lb > ub for q2_dot
    stack = planner.build_stack(Configuration.of(model, xi), 0.0)
    assert (stack.lb > stack.ub).any()
    fast = solve_stack(stack, planner.solver)
    slow = solve_stack(stack, planner.solver.replace(shortcut=False))
    assert fast.status == slow.status == "relaxed"
    assert fast.relaxed == slow.relaxed
    np.testing.assert_allclose(fast.zeta, slow.zeta, rtol=0.0, atol=1e-9)
    strict = solve_stack(stack, planner.solver.replace(relax=False))
    assert strict.status == "infeasible"
