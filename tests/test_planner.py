"""The paper's planner (docs/model.md §8): tracking, null-space properties, rejected readings."""

import dataclasses

import numpy as np
import pytest

import uvms_opt
from uvms_opt.planning import (
    ClosedFormResolver,
    Configuration,
    PlannerConfig,
    build_planner,
    load_scenario,
    paper_motion_distribution,
)


def plan(model, scenario, **overrides):
    planner = build_planner(
        model, PlannerConfig.from_scenario(load_scenario(scenario), **overrides)
    )
    return planner, planner.run()


@pytest.fixture(scope="module")
def plans(model):
    return {
        (s, v): plan(model, s, variant=v) for s in ("line", "circle") for v in ("pinv", "c1", "c2")
    }


@pytest.mark.parametrize("scenario", ["line", "circle"])
@pytest.mark.parametrize("variant", ["pinv", "c1", "c2"])
def test_planned_end_effector_follows_reference(plans, scenario, variant):
    _, p = plans[(scenario, variant)]
    assert p.ok, p.message
    assert p.time[-1] == pytest.approx(30.0 if scenario == "line" else 50.0)
    assert p.error_position.max() < 1e-3
    assert np.degrees(p.error_orientation.max()) < 0.1
    # The body roll rate p is not planned; Euler roll φ moves only through tan θ · r.
    assert np.abs(p.xi[:, 3]).max() < 1e-4
    np.testing.assert_allclose(p.zeta[:, 3], 0.0, atol=1e-12)


@pytest.mark.parametrize("variant", ["pinv", "c1", "c2"])
def test_null_space_leaves_end_effector_velocity_unchanged(model, plans, variant):
    planner, p = plans[("circle", variant)]
    resolver = planner.resolver
    idx = np.flatnonzero(resolver.actuated)
    checked = 0
    for k in range(0, len(p.time), 50):
        jac = model.jacobian(p.xi[k])[:, idx]
        n = resolver.null_space_projector(model.jacobian(p.xi[k]))
        # Where q1 ≈ 0 the roll-free J loses a rank and the unreachable rotation
        # about x_B is left out (ill-conditioned nearby); elsewhere N is an exact
        # projector with J N = 0.
        if np.linalg.svd(jac, compute_uv=False)[-1] > 1e-3:
            np.testing.assert_allclose(n @ n, n, atol=1e-10)
            np.testing.assert_allclose(jac @ n, 0.0, atol=1e-10)
            checked += 1
    assert checked > len(p.time) // 100


def test_weighted_pseudoinverse_is_a_generalized_inverse(model, rng):
    from conftest import random_state

    full = ClosedFormResolver("c1", np.ones(9, bool), paper_motion_distribution())
    roll_free = ClosedFormResolver("c1", model.thrusters.actuated, paper_motion_distribution())
    for _ in range(10):
        xi, _ = random_state(rng)
        jac = model.jacobian(xi)
        np.testing.assert_allclose(jac @ full.generalized_inverse(jac), np.eye(6), atol=1e-10)
        # Without roll J keeps full rank wherever q1 ≠ 0 (random states).
        ja = jac[:, model.thrusters.actuated]
        np.testing.assert_allclose(ja @ roll_free.generalized_inverse(jac), np.eye(6), atol=1e-8)


def test_at_q1_zero_the_roll_free_jacobian_loses_one_rank(model):
    xi, _ = model.initial_state()
    ja = model.jacobian(xi)[:, model.thrusters.actuated]
    s = np.linalg.svd(ja, compute_uv=False)
    assert s[-1] < 1e-12 < s[-2]


def test_implicit_self_motion_term_is_needed(model, plans):
    # docs/model.md §8: ζ from the previous step inside (7) is a delayed loop that diverges.
    _, explicit = plan(model, "line", variant="c1_explicit")
    assert explicit.status == "diverged"
    # 5.5 s on the line (1.7 s while (J W^-1 J^T)^+ cut the rank at the start, §8).
    assert explicit.time[-1] < 6.0
    assert plans[("line", "c1")][1].ok


def test_shifted_table5_reading_drives_q3_through_its_singularity(model, plans):
    _, shifted = plan(model, "line", table5_reading="shifted")
    _, aligned = plans[("line", "c1")]
    # q3 = 0 stretches links 2 and 3 into a line: the arm's singularity.
    assert np.sign(shifted.xi[:, 8]).min() < 0 < shifted.xi[:, 8].max()
    assert aligned.xi[:, 8].max() < np.radians(-15.0)
    assert shifted.xi[:, 7].min() < np.radians(-100.0)


def test_identity_mount_makes_the_circle_coordination_inconsistent(model, plans):
    # With R_0^B = I joint 1 turns about +z_B: holding the end-effector yaw needs
    # q̇1 = −r, while (39) asks ψ̇ = α2 ẏ and q̇1 = −α3 ẏ with α2 = −α3 (circle).
    params = model.params
    flat = uvms_opt.UVMSModel(
        dataclasses.replace(
            params, manipulator=dataclasses.replace(params.manipulator, base_rpy=np.zeros(3))
        )
    )

    def yaw_q1_mismatch(m, planner, p):
        errs = [
            planner.secondary.compute_error(Configuration.of(m, x), t)[2:4]
            for t, x in zip(p.time[::25], p.xi[::25], strict=True)
        ]
        return float(np.max(np.abs(errs)))

    planner, p = plans[("circle", "c1")]
    planner_i, p_i = plan(flat, "circle")
    ours, identity = yaw_q1_mismatch(model, planner, p), yaw_q1_mismatch(flat, planner_i, p_i)
    assert identity > 5.0 * ours


def test_w_inverse_reading_stays_selectable(model, plans):
    # A first prototype's plans diverged with W^{-1} (docs/model.md §8); here they do not
    # (docs/model.md, "Motion-distribution matrix"): it makes the arm move more.
    _, inverse = plan(model, "line", w_reading="inverse")
    _, weight = plans[("line", "c1")]
    assert inverse.ok
    assert inverse.error_position.max() < 1e-3
    arm_range = lambda p: np.ptp(p.xi[:, 6:], axis=0).sum()  # noqa: E731
    assert arm_range(inverse) > 1.2 * arm_range(weight)


def test_bad_planner_config_names_the_field():
    sc = load_scenario("line")
    with pytest.raises(uvms_opt.ParameterError, match=r"planner\.variant"):
        PlannerConfig.from_scenario(sc, variant="c3")
    bad = {**sc, "planner": {**sc["planner"], "K_zeta": [1.0] * 8}}
    with pytest.raises(uvms_opt.ParameterError, match=r"planner\.K_zeta"):
        PlannerConfig.from_scenario(bad)


def test_plan_columns_and_integrals(plans):
    _, p = plans[("line", "c1")]
    cols = p.columns()
    assert len({len(v) for v in cols.values()}) == 1
    assert {"t", "xi_d.x", "zeta_d.q3_dot", "zeta_dot_d.r", "e_pos"} <= set(cols)
    i = p.integrals()
    assert i["int_zeta_sq"] > 0 and i["int_zeta_dot_sq"] > 0


def test_static_roll_balances_the_restoring_moment(model: uvms_opt.UVMSModel) -> None:
    from uvms_opt.planning.roll import StaticRoll

    roll = StaticRoll(model)
    xi, _ = model.initial_state()
    assert abs(roll(xi)) < 1e-12  # arm in the plane of symmetry: no roll moment
    xi[6:] = [0.51, -1.18, -0.386]  # the line plan's end: the arm swung out
    phi = roll(xi)
    assert np.degrees(phi) == pytest.approx(-1.10, abs=0.01)
    xi[3] = phi
    assert abs(roll.moment(xi)) < 1e-9


def test_static_roll_plan_is_selectable_and_keeps_the_end_effector(
    model: uvms_opt.UVMSModel,
) -> None:
    cfg = PlannerConfig.from_scenario(load_scenario("line"), roll="static")
    plan = build_planner(model, cfg).run()
    assert plan.ok
    assert np.degrees(plan.xi[-1, 3]) == pytest.approx(-1.11, abs=0.02)
    assert plan.error_position.max() < 1e-3


@pytest.mark.parametrize("scenario", ["line", "circle"])
def test_compiled_task_targets_equal_feedforward_minus_gain_error(model, rng, scenario):
    """The compiled targets (the planners' hot path) are v = feedforward − K e, angles
    wrapped, at both the instantaneous and the secant feedforward."""
    from uvms_opt.planning.tasks import Task

    planner, _ = plan(model, scenario, variant="c1")
    for task in (planner.primary, planner.secondary):
        for _ in range(10):
            xi = model.initial_state()[0] + rng.normal(0.0, 2.0, 9)  # wraps the angles
            conf = Configuration.of(model, xi)
            for t in (0.0, 3.3, 17.2, 60.0):
                for dt in (0.0, 0.02):
                    generic = Task.compute_target(task, conf, t, dt)
                    np.testing.assert_allclose(task.compute_target(conf, t, dt), generic,
                                               rtol=0.0, atol=1e-12)  # fmt: skip
