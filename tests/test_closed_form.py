"""The closed-form resolvers through the q1 = 0 rank loss (docs/model.md §8)."""

import dataclasses

import numpy as np
import pytest
from conftest import random_state

import uvms_opt
from uvms_opt.planning import (
    ClosedFormResolver,
    ClosedLoopPlanner,
    PlannerConfig,
    build_planner,
    load_scenario,
)
from uvms_opt.planning.closed_form import (
    RCOND,
    Variant,
    _solve_small,
    paper_motion_distribution,
    robust_inverse,
    weighted_pseudoinverse,
)
from uvms_opt.planning.planner import build_tasks
from uvms_opt.planning.trajectories import HalfSineProfile, PolylinePath, Trajectory
from uvms_opt.sim import load

# A path whose heading turns toward +y and back: q1 (−α3 (y − y0)) crosses 0 at 31.4 s
# at 4.7e-3 rad/s (analysis/q1_crossing.py, docs/model.md §8).
CROSSING = ((0.0, 0.0, 0.0), (2.0, 0.5, 0.6), (8.0, -0.1, 1.0))


class NormalEquationsResolver(ClosedFormResolver):
    """(41) and (7) through W^{-1} Jᵀ (J W^{-1} Jᵀ)^+ as printed (the former evaluation)."""

    def resolve(self, jac, v_e, jac_s=None, v_s=None, damping=None, zeta_prev=None):
        idx = np.flatnonzero(self.actuated)
        j = np.ascontiguousarray(jac[:, idx])
        jw = weighted_pseudoinverse(j, self.w_inverse)
        null = np.eye(idx.size) - jw @ j
        rhs = jw @ v_e + null @ (np.linalg.pinv(jac_s[:, idx], RCOND) @ v_s)
        if self.variant is Variant.C1:
            rhs = np.linalg.solve(np.eye(idx.size) + null * damping[idx], rhs)
        out = np.zeros(jac.shape[1])
        out[idx] = rhs
        return out


def closed_loop_planner(model, config, resolver_cls=ClosedFormResolver, **settings):
    resolver = resolver_cls(
        config.variant, model.thrusters.actuated, paper_motion_distribution(), **settings
    )
    t = build_tasks(model, config)
    return ClosedLoopPlanner(
        model, resolver, t.primary, t.secondary, t.self_motion, config.dt, t.roll
    )


def crossing_config(model, variant):
    pose = model.forward_kinematics(model.initial_state()[0])
    path = PolylinePath(pose[:3, 3] + np.array(CROSSING), 1.0)
    traj = Trajectory(
        path, HalfSineProfile.from_length(path.length, 10.0, 20.0, 10.0), pose[:3, :3]
    )
    return PlannerConfig.from_scenario(load_scenario("line"), variant=variant).with_trajectory(traj)


def thrust_demand(model, plan):
    """max |B⁺(M* ζ̇_d + n*)| over the thrusters [N] along a plan (nominal model)."""
    tau = np.array(
        [
            model.inverse_dynamics(x, z, a)
            for x, z, a in zip(plan.xi, plan.zeta, plan.zeta_dot, strict=True)
        ]
    )
    return np.abs(tau @ model.thrusters.B_pinv.T)[:, :5].max()


def actuated_jacobian(model, xi):
    return np.ascontiguousarray(model.jacobian(xi)[:, model.thrusters.actuated])


def q1_state(model, q1):
    xi = model.initial_state()[0].copy()
    xi[6] = q1
    return xi


@pytest.fixture(scope="module")
def w_inv():
    w = paper_motion_distribution()
    act = uvms_opt.load_model().thrusters.actuated
    return np.ascontiguousarray(np.linalg.inv(w[np.ix_(act, act)]))


def test_solve_small_equals_lapack_with_pivoting(rng):
    for n in (1, 2, 6, 8):
        a = rng.normal(size=(n, n))
        if n > 1:
            a[0, 0] = 0.0  # a zero pivot: needs the row exchange
        b = rng.normal(size=(n, 3))
        np.testing.assert_allclose(_solve_small(a, b), np.linalg.solve(a, b), atol=1e-12)


def test_robust_inverse_equals_the_normal_equations_away_from_the_rank_loss(model, rng, w_inv):
    checked = 0
    while checked < 10:
        xi, _ = random_state(rng)
        j = actuated_jacobian(model, xi)
        if np.linalg.svd(j, compute_uv=False)[-1] < 0.1:
            continue
        plain = weighted_pseudoinverse(j, w_inv)
        for settings in ((0.0, 0.0, False), (0.05, 0.05, False), (0.05, 0.05, True)):
            # Damping acts below ε only: here every σ ≥ 0.1 > ε.
            jw, null = robust_inverse(j, w_inv, *settings)
            np.testing.assert_allclose(jw, plain, atol=1e-12)
            np.testing.assert_allclose(null, np.eye(8) - plain @ j, atol=1e-12)
        checked += 1


@pytest.mark.parametrize("q1", [1e-3, 1e-6, 1e-8, -1e-8])
def test_projector_stays_exact_next_to_q1_zero(model, w_inv, q1):
    j = actuated_jacobian(model, q1_state(model, q1))
    s = np.linalg.svd(j, compute_uv=False)
    assert RCOND * s[0] < s[-1] < 1e-2  # full rank, ill-conditioned
    jw, null = robust_inverse(j, w_inv)
    np.testing.assert_allclose(null @ null, null, atol=1e-10)
    np.testing.assert_allclose(j @ null, 0.0, atol=1e-12)
    np.testing.assert_allclose(j @ jw, np.eye(6), atol=1e-6)
    assert np.trace(null) == pytest.approx(2.0, abs=1e-9)  # the 2-D null space of J
    # The normal equations square σ: (J W^{-1} Jᵀ)^+ cuts the weak direction once
    # σ_min ≲ 1e-4, and N jumps to the 3-D null space of the singular J.
    plain = np.eye(8) - weighted_pseudoinverse(j, w_inv) @ j
    assert np.trace(plain) == pytest.approx(2.0 if abs(q1) > 1e-4 else 3.0, abs=1e-6)


def test_projector_is_continuous_through_q1_zero(model, w_inv):
    nulls = [robust_inverse(actuated_jacobian(model, q1_state(model, q)), w_inv)[1]
             for q in (-1e-7, 1e-7)]  # fmt: skip
    np.testing.assert_allclose(nulls[0], nulls[1], atol=1e-5)
    # At q1 = 0 exactly J loses its rank: N is the projector on the 3-D null space.
    j0 = actuated_jacobian(model, q1_state(model, 0.0))
    _, null0 = robust_inverse(j0, w_inv)
    assert np.trace(null0) == pytest.approx(3.0, abs=1e-9)
    np.testing.assert_allclose(j0 @ null0, 0.0, atol=1e-12)


def test_damping_filters_only_the_singular_values_below_the_threshold(rng):
    u, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    v, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    sigma = np.array([2.0, 0.5, 0.02, 0.004])
    j = np.ascontiguousarray(u @ np.diag(sigma) @ v[:, :4].T)
    eps, lam = 0.05, 0.01
    lam2 = np.where(sigma < eps, lam**2 * (1.0 - (sigma / eps) ** 2), 0.0)
    gain = sigma / (sigma**2 + lam2)
    jd, null = robust_inverse(j, np.eye(6), eps, lam, False)
    np.testing.assert_allclose(jd, v[:, :4] @ np.diag(gain) @ u.T, atol=1e-12)
    np.testing.assert_allclose(null, np.eye(6) - v[:, :4] @ v[:, :4].T, atol=1e-12)
    assert np.linalg.norm(jd, 2) <= 1.0 / (2.0 * lam) * (1 + 1e-12)  # σ/(σ²+λ²) ≤ 1/(2λ)
    # The damped projector I − J^# J leaks the secondary into J's weak directions,
    # by λ_i² σ_i/(σ_i² + λ_i²) ≤ λ_max/2; the exact one does not.
    _, leaky = robust_inverse(j, np.eye(6), eps, lam, True)
    leak = np.linalg.svd(j @ leaky, compute_uv=False)
    np.testing.assert_allclose(np.sort(leak)[-2:], np.sort(lam2 * sigma / (sigma**2 + lam2))[-2:])
    assert leak.max() <= lam / 2 and np.abs(j @ null).max() < 1e-12


@pytest.mark.parametrize("variant", ["pinv", "c2", "c1", "c1_explicit"])
@pytest.mark.parametrize("settings", [{}, {"singular_threshold": 0.05, "singular_damping": 0.02},
                                      {"singular_threshold": 0.05, "singular_damping": 0.02,
                                       "singular_projector": "damped"}])  # fmt: skip
def test_resolve_is_the_closed_form_of_robust_inverse(model, rng, variant, settings):
    resolver = ClosedFormResolver(
        variant, model.thrusters.actuated, paper_motion_distribution(), **settings
    )
    idx = np.flatnonzero(model.thrusters.actuated)
    for q1 in (0.3, 0.02, 1e-6):  # away from, inside the damped band, at the rank loss
        xi, zeta_prev = random_state(rng)
        xi[6] = q1
        jac, jac_s = model.jacobian(xi), rng.normal(size=(5, 9))
        v_e, v_s, damping = rng.normal(size=6), rng.normal(size=5), rng.uniform(0, 2, 9)
        zeta = resolver.resolve(jac, v_e, jac_s, v_s, damping, zeta_prev)
        jw, null = resolver.generalized_inverse(jac), resolver.null_space_projector(jac)
        if variant == "pinv":
            expected = jw @ v_e
        else:
            expected = jw @ v_e + null @ (np.linalg.pinv(jac_s[:, idx], RCOND) @ v_s)
        if variant == "c1":
            expected = np.linalg.solve(np.eye(8) + null * damping[idx], expected)
        if variant == "c1_explicit":
            expected = expected - null @ (damping[idx] * zeta_prev[idx])
        np.testing.assert_allclose(zeta[idx], expected, atol=1e-10)
        assert zeta[3] == 0.0


@pytest.mark.parametrize("variant", ["c2", "c1"])
def test_crossing_q1_zero_keeps_the_plan_and_its_demand_bounded(model, variant):
    config = crossing_config(model, variant)
    robust = closed_loop_planner(model, config).run()
    plain = closed_loop_planner(model, config, NormalEquationsResolver).run()
    assert robust.ok and plain.ok
    # q1 crosses 0 once after the start, slowly enough for samples to fall under
    # the normal equations' cut there.
    q1 = robust.xi[robust.time > 1.0, 6]
    assert np.count_nonzero(np.diff(np.sign(q1))) == 1
    peak = lambda p: np.linalg.norm(p.zeta_dot, axis=1).max()  # noqa: E731
    assert peak(plain) > 2.0 and thrust_demand(model, plain) > 120.0
    assert peak(robust) < 0.2 and thrust_demand(model, robust) < 30.0
    # The primary task is met as well as before.
    assert robust.error_position.max() <= plain.error_position.max() + 1e-6
    assert np.degrees(robust.error_orientation.max()) < 1e-6


@pytest.mark.parametrize("scenario", ["line", "circle"])
def test_paper_paths_change_only_where_the_normal_equations_cut(model, scenario):
    config = PlannerConfig.from_scenario(load_scenario(scenario), variant="c2")
    robust = build_planner(model, config).run()
    plain = closed_loop_planner(model, config, NormalEquationsResolver).run()
    change = np.abs(robust.xi - plain.xi).max(axis=0)
    # Where q1 ≈ 0 (the start; the circle at 35 s) the normal equations' N took the
    # 3-D null space: the pitch moved (the vehicle and the arm under the held
    # end-effector with it). Without that, the plans differ by < 1e-5 (line) and
    # < 3e-4 (circle) m or rad, most in the pitch (docs/model.md §8).
    assert change.argmax() == 4
    assert change.max() < (1e-5 if scenario == "line" else 3e-4)


def test_primary_task_met_on_the_paper_line_with_and_without_damping(model):
    base = PlannerConfig.from_scenario(load_scenario("line"))
    plain = closed_loop_planner(model, base, NormalEquationsResolver).run()
    for settings in ({}, {"singular_threshold": 0.01, "singular_damping": 0.01}):
        plan = build_planner(model, dataclasses.replace(base, **settings)).run()
        assert plan.ok
        assert plan.error_position.max() < 1e-3  # as tests/test_planner.py asks
        assert np.degrees(plan.error_orientation.max()) < 0.1
        assert plan.error_position.max() == pytest.approx(plain.error_position.max(), abs=1e-6)


def test_damping_bounds_the_static_roll_plan_at_q1_zero(model):
    # roll = "static" asks the primary for a rotation about x_B while q1 ≈ 0: 1/σ.
    config = PlannerConfig.from_scenario(load_scenario("line"), variant="pinv", roll="static")
    undamped = build_planner(model, config).run()
    damped = build_planner(
        model, dataclasses.replace(config, singular_threshold=0.01, singular_damping=0.01)
    ).run()
    peak = lambda p: np.linalg.norm(p.zeta_dot, axis=1).max()  # noqa: E731
    assert peak(undamped) > 5.0 and thrust_demand(model, undamped) > 600.0
    assert peak(damped) < 0.2 and thrust_demand(model, damped) < 20.0
    assert damped.error_position.max() < 1e-3 and np.degrees(damped.error_orientation.max()) < 0.1


def test_singular_settings_from_a_scenario_and_their_errors():
    changes = {"planner": {"singular_threshold": 0.02, "singular_damping": 0.01,
                           "singular_projector": "damped"}}  # fmt: skip
    scenario = load("line", changes)
    assert (scenario.planner.singular_threshold, scenario.planner.singular_damping) == (0.02, 0.01)
    resolver = build_planner(uvms_opt.load_model(), scenario.planner).resolver
    assert resolver.singular_projector == "damped" and resolver.singular_damping == 0.01
    assert PlannerConfig.from_scenario(load_scenario("line")).singular_threshold == 0.0
    bad = (
        ({"singular_damping": 0.01}, r"planner\.singular_damping: 0 with"),
        ({"singular_threshold": 0.01}, r"planner\.singular_damping: 0 with"),
        ({"singular_threshold": 2.0, "singular_damping": 0.1}, r"planner\.singular_threshold"),
        ({"singular_threshold": 0.1, "singular_damping": -1.0}, r"planner\.singular_damping"),
        ({"singular_projector": "half"}, r"planner\.singular_projector"),
    )
    for table, message in bad:
        with pytest.raises(uvms_opt.ParameterError, match=message):
            load("line", {"planner": table})
    with pytest.raises(uvms_opt.ParameterError, match="singular_projector"):
        ClosedFormResolver("c1", np.ones(9, bool), paper_motion_distribution(),
                           singular_projector="soft")  # fmt: skip
