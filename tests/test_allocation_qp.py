"""The QP thruster allocation of docs/model.md §13 (uvms_opt/allocation/qp.py, faults.py)."""

import math

import numpy as np
import pytest

import uvms_opt
from uvms_opt.allocation import Fault, FaultMask, PseudoInverseAllocator, QPAllocator
from uvms_opt.allocation import qp as qp_module
from uvms_opt.exceptions import DimensionError, ParameterError, SolverNotAvailable
from uvms_opt.model.thrusters import ThrusterModel
from uvms_opt.qp import QPResult, available_backends, solve

# Scales of a generalized-force command [N, N·m]: x, y, z, roll, pitch, yaw, joints.
SCALE = np.array([150.0, 150.0, 150.0, 5.0, 30.0, 30.0, 6.0, 6.0, 6.0])


@pytest.fixture()
def th(model: uvms_opt.UVMSModel) -> ThrusterModel:
    return model.thrusters


def _b_a(th: ThrusterModel) -> np.ndarray:
    return th.B[th.actuated]


def _residual(th: ThrusterModel, f: np.ndarray, u: np.ndarray) -> float:
    return float(np.linalg.norm(_b_a(th) @ f - u[th.actuated]))


def _cost(th: ThrusterModel, f: np.ndarray, u: np.ndarray, w: float, W: np.ndarray) -> float:
    return float(f @ (W * f) + w * _residual(th, f, u) ** 2)


def _attainable(th: ThrusterModel, rng: np.random.Generator, fill: float = 0.5) -> np.ndarray:
    """A u_c whose B⁺u_c lies within ``fill`` of the range (plus a roll component)."""
    f = rng.uniform(-fill, fill, th.n_inputs) * th.upper
    u = th.B @ f
    u[3] = rng.normal(0.0, 5.0)  # roll: not realizable, dropped
    return u


def _saturating(th: ThrusterModel, rng: np.random.Generator) -> np.ndarray:
    while True:
        u = rng.normal(0.0, 1.0, 9) * SCALE
        raw = th.B_pinv @ u
        if np.any((raw > th.upper) | (raw < th.lower)):
            return u


# --- (1) no bound active: B⁺u_c, up to the O(1/w) of the finite slack weight


def test_reproduces_b_pinv_without_active_bounds(
    th: ThrusterModel, rng: np.random.Generator
) -> None:
    w = 1e4
    alloc = QPAllocator(th, slack_weight=w)
    B_a = _b_a(th)
    sigma_min = np.linalg.svd(B_a, compute_uv=False).min()
    for _ in range(50):
        u = _attainable(th, rng)
        res = alloc.allocate(u)
        assert res.status == "ok" and res.ok and not res.saturated.any()
        # the closed form of the slack-weighted problem (W = I): (I + w BᵀB) F = w Bᵀ u
        closed = np.linalg.solve(np.eye(th.n_inputs) + w * B_a.T @ B_a, w * B_a.T @ u[th.actuated])
        np.testing.assert_allclose(res.f_td, closed, atol=1e-9)
        # F* − B⁺u = −(I + w BᵀB)⁻¹ B⁺u (B_a is invertible): ‖·‖ ≤ ‖B⁺u‖ / (1 + w σ_min²)
        pinv = th.B_pinv @ u
        bound = np.linalg.norm(pinv) / (1.0 + w * sigma_min**2)
        assert np.linalg.norm(res.f_td - pinv) <= bound * (1 + 1e-9) + 1e-12
        np.testing.assert_allclose(res.tau, th.B @ res.f_td)
        assert res.residual[3] == 0.0  # roll is not part of the residual


def test_weighted_elimination_matches_the_closed_form(
    th: ThrusterModel, rng: np.random.Generator
) -> None:
    W = rng.uniform(0.5, 2.0, th.n_inputs)
    S = rng.uniform(1e3, 1e5, int(th.actuated.sum()))
    alloc = QPAllocator(th, weights=W, slack_weight=S)
    B_a = _b_a(th)
    for _ in range(20):
        u = _attainable(th, rng, 0.3)
        res = alloc.allocate(u)
        assert res.status == "ok"
        closed = np.linalg.solve(
            np.diag(W) + B_a.T @ (S[:, None] * B_a), B_a.T @ (S * u[th.actuated])
        )
        np.testing.assert_allclose(res.f_td, closed, atol=1e-9)


def test_very_large_slack_weight_is_b_pinv(th: ThrusterModel, rng: np.random.Generator) -> None:
    alloc = QPAllocator(th, slack_weight=1e9)
    for _ in range(20):
        u = _attainable(th, rng)
        np.testing.assert_allclose(alloc.allocate(u).f_td, th.B_pinv @ u, atol=1e-6)


def test_build_problem_is_the_problem_solved(th: ThrusterModel, rng: np.random.Generator) -> None:
    alloc = QPAllocator(th, margin=2.0 * th.upper / 60.0)
    for _ in range(10):
        u = rng.normal(0.0, 1.0, 9) * SCALE
        problem = alloc.build_problem(u)
        assert problem.P.shape == (8, 8) and problem.G is None and problem.A is None
        np.testing.assert_allclose(problem.q, -2e4 * _b_a(th).T @ u[th.actuated])
        np.testing.assert_array_equal(problem.lb, alloc.lower)
        r = solve(problem, "daqp")
        assert r.found and r.x is not None
        np.testing.assert_allclose(alloc.allocate(u).f_td, r.x, atol=1e-9)
    # the roll component is not part of the problem
    u[3] += 100.0
    np.testing.assert_array_equal(alloc.build_problem(u).q, problem.q)


# --- (2) never outside the bounds


@pytest.mark.parametrize("fast_path", [True, False])
@pytest.mark.parametrize("margin", [0.0, 0.1])
def test_never_commands_outside_the_bounds(
    th: ThrusterModel, rng: np.random.Generator, fast_path: bool, margin: float
) -> None:
    mg = margin * th.upper
    alloc = QPAllocator(th, margin=mg, fast_path=fast_path)
    lo, hi = th.lower + mg, th.upper - mg
    saturated = 0
    for k in range(200):
        u = rng.normal(0.0, 1.0, 9) * SCALE * (10.0 if k % 4 == 0 else 1.0)
        res = alloc.allocate(u)
        assert res.ok
        assert np.all(res.f_td >= lo) and np.all(res.f_td <= hi)  # exactly, no tolerance
        np.testing.assert_allclose(res.tau, th.B @ res.f_td)
        saturated += res.status == "saturated"
        assert (res.status == "saturated") == bool(res.saturated.any())
    assert saturated > 100


# --- (3) a smaller residual than clip(B⁺u_c) when (32) saturates


def test_smaller_residual_than_clipped_pinv_when_saturating(
    th: ThrusterModel, rng: np.random.Generator
) -> None:
    w = 1e4
    alloc = QPAllocator(th, slack_weight=w)
    W = np.ones(th.n_inputs)
    better = 0
    n = 200
    for _ in range(n):
        u = _saturating(th, rng)
        f_qp = alloc.allocate(u).f_td
        f_clip = np.clip(th.B_pinv @ u, th.lower, th.upper)
        r_qp, r_clip = _residual(th, f_qp, u), _residual(th, f_clip, u)
        # Optimality: cost(F_qp) ≤ cost(F_clip), so r_qp² ≤ r_clip² + (‖F_clip‖² − ‖F_qp‖²)/w:
        # the QP may give up at most that (≤ 1.8 N² here) in residual for less effort.
        assert _cost(th, f_qp, u, w, W) <= _cost(th, f_clip, u, w, W) * (1 + 1e-12)
        slack = (f_clip @ f_clip - f_qp @ f_qp) / w
        assert r_qp**2 <= r_clip**2 + max(slack, 0.0) + 1e-9
        assert r_qp <= r_clip + 1e-3  # measured: worse in ~3 % of cases, by <= 1.2e-4
        better += r_qp < r_clip - 1e-6
    assert better >= 0.9 * n


# --- (4) every backend, its own tolerance (qpsolvers' test style)

TOLERANCES = {
    "daqp": 1e-9,
    "quadprog": 1e-8,
    "proxqp": 1e-6,
    "highs": 1e-6,
    "piqp": 1e-3,
    "osqp": 2e-3,
    "clarabel": 5e-3,
}
FAILURES_ALLOWED = {"osqp": 0.03}  # reported in status, never silent


@pytest.mark.parametrize("backend", sorted(TOLERANCES))
def test_backends_agree(th: ThrusterModel, rng: np.random.Generator, backend: str) -> None:
    if backend not in available_backends():
        pytest.skip(f"{backend} not installed")
    tol = TOLERANCES[backend]
    settings = [
        {},
        {"fault": [Fault(0, 10.0)], "margin": 1.0},
        {"rate_limit": True, "weights": np.linspace(0.5, 2.0, 8)},
    ]
    failures = total = 0
    for kw in settings:
        alloc = QPAllocator(th, backend, fast_path=False, **kw)
        ref = QPAllocator(th, "daqp", **kw)
        for k in range(60):
            u = _saturating(th, rng) if k % 2 else _attainable(th, rng)
            f_prev = rng.uniform(-0.8, 0.8, 8) * th.upper
            alloc.reset(f_prev)
            ref.reset(f_prev)
            res, expected = alloc.allocate(u), ref.allocate(u)
            total += 1
            assert np.all(res.f_td >= th.lower) and np.all(res.f_td <= th.upper)
            if not res.ok:
                assert res.status.startswith(("infeasible", "failed"))
                failures += 1
                continue
            np.testing.assert_allclose(res.f_td, expected.f_td, atol=tol, err_msg=str(kw))
    assert failures <= FAILURES_ALLOWED.get(backend, 0.0) * total


def test_fast_path_and_qpsolvers_path_agree(th: ThrusterModel, rng: np.random.Generator) -> None:
    kw = {"rate_limit": True, "margin": 0.5}
    fast, generic = QPAllocator(th, **kw), QPAllocator(th, fast_path=False, **kw)
    assert fast.fast_path and not generic.fast_path
    faults = FaultMask((Fault(2, -5.0, start=1.0), Fault(6, 1.0, start=2.0)))
    for a in (fast, generic):
        a.set_faults(faults)
        a.reset(np.zeros(8))
    for k in range(300):
        u = _saturating(th, rng) if k % 3 == 0 else _attainable(th, rng)
        if k == 150:
            for a in (fast, generic):
                a.set_faults(None)
        t = 0.02 * k
        r1, r2 = fast.allocate(u, t), generic.allocate(u, t)
        assert r1.status == r2.status
        np.testing.assert_allclose(r1.f_td, r2.f_td, atol=1e-9)
        np.testing.assert_array_equal(r1.saturated, r2.saturated)


# --- (5) cvxpy: the problem as stated, slack and all


def test_cvxpy_formulation_agrees(th: ThrusterModel, rng: np.random.Generator) -> None:
    cp = pytest.importorskip("cvxpy")
    if "CLARABEL" not in cp.installed_solvers():
        pytest.skip("cvxpy has no CLARABEL")
    w = 1e4
    W = np.linspace(0.5, 2.0, 8)
    margin = 0.05 * th.upper
    B_a = _b_a(th)
    F = cp.Variable(8)
    s = cp.Variable(B_a.shape[0])
    u_a = cp.Parameter(B_a.shape[0])
    lb, ub = cp.Parameter(8), cp.Parameter(8)
    problem = cp.Problem(
        cp.Minimize(cp.sum(cp.multiply(W, cp.square(F))) + w * cp.sum_squares(s)),
        [B_a @ F + s == u_a, F >= lb, F <= ub],
    )
    for faults in ([], [Fault(4, -12.0)]):
        alloc = QPAllocator(th, weights=W, slack_weight=w, margin=margin, fault=faults)
        lo, hi = th.lower + margin, th.upper - margin
        for f in faults:
            lo[f.actuator] = hi[f.actuator] = f.value
        for k in range(15):
            u = _saturating(th, rng) if k % 2 else _attainable(th, rng)
            u_a.value, lb.value, ub.value = u[th.actuated], lo, hi
            problem.solve(solver="CLARABEL", tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11)
            assert problem.status == "optimal"
            np.testing.assert_allclose(alloc.allocate(u).f_td, F.value, atol=1e-5)


# --- (6) faults


def test_fault_holds_the_stuck_value_and_redistributes(
    th: ThrusterModel, rng: np.random.Generator
) -> None:
    w = 1e4
    stuck, value = 0, 10.0
    alloc = QPAllocator(th, slack_weight=w, fault=FaultMask((Fault(stuck, value),)))
    free = np.arange(8) != stuck
    B_a = _b_a(th)
    for _ in range(30):
        u = _attainable(th, rng, 0.3)
        res = alloc.allocate(u)
        assert res.f_td[stuck] == value
        assert res.status == "saturated" and res.saturated[stuck]
        # the others: least squares with the stuck thrust's share moved to the right side
        B_f = B_a[:, free]
        rhs = u[th.actuated] - B_a[:, stuck] * value
        closed = np.linalg.solve(np.eye(7) + w * B_f.T @ B_f, w * B_f.T @ rhs)
        np.testing.assert_allclose(res.f_td[free], closed, atol=1e-9)
        # better than replacing the stuck component of B⁺u_c
        naive = th.B_pinv @ u
        naive[stuck] = value
        assert _residual(th, res.f_td, u) <= _residual(th, naive, u) + 1e-9
        assert not np.allclose(res.f_td[free], (th.B_pinv @ u)[free], atol=1e-3)


def test_fault_starts_at_its_time(th: ThrusterModel, rng: np.random.Generator) -> None:
    healthy = QPAllocator(th)
    alloc = QPAllocator(th, fault=[Fault(3, 7.5, start=5.0)])
    u = _attainable(th, rng, 0.3)
    np.testing.assert_allclose(alloc.allocate(u, t=4.9).f_td, healthy.allocate(u).f_td)
    assert alloc.allocate(u, t=5.0).f_td[3] == 7.5
    with pytest.raises(ParameterError, match=r"^t: "):  # a timed fault needs the time
        alloc.allocate(u)


def test_fault_mask() -> None:
    mask = FaultMask((Fault(1, 3.0, start=0.0), Fault(1, -4.0, start=2.0), Fault(6, 0.5)))
    on, values = mask.stuck(8, t=1.0)
    np.testing.assert_array_equal(np.flatnonzero(on), [1, 6])
    assert values[1] == 3.0 and values[6] == 0.5
    on, values = mask.stuck(8, t=2.0)
    assert values[1] == -4.0  # the later fault holds
    assert not FaultMask().stuck(8)[0].any()
    with pytest.raises(ParameterError, match="out of range"):
        mask.stuck(6)
    with pytest.raises(ParameterError, match=r"fault\.actuator"):
        Fault(-1, 0.0)
    with pytest.raises(ParameterError, match=r"fault\.value"):
        Fault(0, math.nan)


def test_joint_motor_fault(th: ThrusterModel, rng: np.random.Generator) -> None:
    alloc = QPAllocator(th, fault=[Fault(6, -1.5)])
    u = _attainable(th, rng, 0.3)
    res = alloc.allocate(u)
    assert res.f_td[6] == -1.5
    np.testing.assert_allclose(res.f_td[:5], QPAllocator(th).allocate(u).f_td[:5], atol=1e-9)


# --- (7) rate bounds


def test_rate_bound_from_the_thruster_lag(th: ThrusterModel, rng: np.random.Generator) -> None:
    dt, gap = 0.02, 20.0
    alloc = QPAllocator(th, rate_limit=True, dt=dt, lag_gap=gap)
    a = 1.0 - math.exp(-dt / th.time_constant)
    np.testing.assert_allclose(alloc.rate_bound[:5], a * gap / th.efficiency)
    assert alloc.rate_bound[:5] == pytest.approx(6.94, abs=0.01)
    assert np.all(np.isinf(alloc.rate_bound[5:]))  # joint motors: no lag
    alloc.reset(np.zeros(8))
    prev = np.zeros(8)
    delivered = np.zeros(8)
    limited = 0
    for k in range(300):
        u = rng.normal(0.0, 1.0, 9) * SCALE * (3.0 if k % 10 == 0 else 0.5)
        res = alloc.allocate(u)
        step = np.abs(res.f_td - prev)
        assert np.all(step[:5] <= alloc.rate_bound[:5] + 1e-9)
        limited += bool(np.any(step[:5] >= alloc.rate_bound[:5] - 1e-6))
        # the invariant the bound is derived from: |η F_k − T_k| ≤ lag_gap
        lag = np.abs(th.efficiency * res.f_td[:5] - delivered[:5])
        assert np.all(lag <= gap + 1e-9)
        delivered = th.lag_step(delivered, res.f_td, dt)
        prev = res.f_td
    assert limited > 100


def test_explicit_rate_and_first_call(th: ThrusterModel, rng: np.random.Generator) -> None:
    alloc = QPAllocator(th, rate_limit=True, dt=0.02, rate=100.0)
    np.testing.assert_allclose(alloc.rate_bound, 2.0)
    u = _saturating(th, rng)
    first = alloc.allocate(u)  # no previous command: no rate bound
    np.testing.assert_allclose(first.f_td, QPAllocator(th).allocate(u).f_td, atol=1e-9)
    second = alloc.allocate(-u)
    assert np.all(np.abs(second.f_td - first.f_td) <= 2.0 + 1e-9)
    assert second.status == "saturated"


def test_rate_bound_never_overrides_the_box(th: ThrusterModel) -> None:
    alloc = QPAllocator(th, rate_limit=True, margin=10.0 * th.upper / 60.0)
    alloc.reset(th.upper)  # previous command beyond the shrunk box
    res = alloc.allocate(np.zeros(9))
    assert np.all(res.f_td <= alloc.upper) and np.all(res.f_td >= alloc.lower)


# --- (8) errors and failures


def test_unknown_backend_names_the_installed_ones(th: ThrusterModel) -> None:
    with pytest.raises(SolverNotAvailable, match=r"installed: .*daqp"):
        QPAllocator(th, backend="no_such_solver")


def test_stuck_value_outside_the_range_is_reported(
    th: ThrusterModel, rng: np.random.Generator
) -> None:
    for fast_path in (True, False):
        alloc = QPAllocator(th, fault=[Fault(1, 100.0)], fast_path=fast_path)
        u = _attainable(th, rng)
        res = alloc.allocate(u)
        assert res.status.startswith("infeasible") and "[1]" in res.status and not res.ok
        np.testing.assert_allclose(res.f_td, np.clip(th.B_pinv @ u, th.lower, th.upper))
        # the problem built is infeasible for a backend too
        assert solve(alloc.build_problem(u), "daqp").status == "infeasible"


def test_solver_failure_falls_back_and_says_so(
    th: ThrusterModel, rng: np.random.Generator, monkeypatch: pytest.MonkeyPatch
) -> None:
    def failing(*args: object, **kwargs: object) -> QPResult:
        return QPResult(None, "failed: forced", "daqp", 0.0)

    monkeypatch.setattr(qp_module, "solve", failing)
    alloc = QPAllocator(th, fast_path=False)
    u = _saturating(th, rng)
    res = alloc.allocate(u)
    assert res.status == "failed: forced" and not res.ok
    expected = PseudoInverseAllocator(th).allocate(u)
    np.testing.assert_allclose(res.f_td, expected.f_td)
    np.testing.assert_allclose(res.tau, th.B @ res.f_td)


def test_native_daqp_failure_is_reported(th: ThrusterModel, rng: np.random.Generator) -> None:
    alloc = QPAllocator(th)
    alloc._daqp.model.settings = {"iter_limit": 0}
    u = _saturating(th, rng)
    res = alloc.allocate(u)
    assert res.status == "failed: daqp: iteration limit"
    np.testing.assert_allclose(res.f_td, np.clip(th.B_pinv @ u, th.lower, th.upper))
    # the model is set up again after a failure: the next call solves
    assert alloc.allocate(u).ok


def test_non_finite_command_is_reported(th: ThrusterModel) -> None:
    alloc = QPAllocator(th)
    u = np.zeros(9)
    u[0] = np.nan
    res = alloc.allocate(u)
    assert res.status == "invalid input: u_c: nan at [0] (|entry| <= 1e+150)" and not res.ok
    np.testing.assert_array_equal(res.f_td, np.zeros(th.n_inputs))  # zero: within the bounds
    assert alloc.allocate(np.ones(9)).ok


def test_bad_arguments(th: ThrusterModel) -> None:
    with pytest.raises(DimensionError, match="u_c"):
        QPAllocator(th).allocate(np.zeros(8))
    with pytest.raises(DimensionError, match="weights"):
        QPAllocator(th, weights=np.ones(3))
    with pytest.raises(ParameterError, match="weights"):
        QPAllocator(th, weights=0.0)
    with pytest.raises(ParameterError, match="slack_weight"):
        QPAllocator(th, slack_weight=-1.0)
    with pytest.raises(ParameterError, match="margin"):
        QPAllocator(th, margin=5.0)  # more than half the ±3 N·m joint range
    with pytest.raises(ParameterError, match="dt"):
        QPAllocator(th, dt=0.0)
    with pytest.raises(ParameterError, match=r"fault\.actuator"):
        QPAllocator(th, fault=[Fault(8, 0.0)])
    with pytest.raises(DimensionError, match="f_prev"):
        QPAllocator(th).reset(np.zeros(3))


def test_harness_knows_the_qp_allocator(model: uvms_opt.UVMSModel) -> None:
    from uvms_opt.sim import ALLOCATORS, load
    from uvms_opt.sim.components import build_allocator

    assert tuple(ALLOCATORS) == ("pinv", "qp")
    assert isinstance(build_allocator("qp", model, load("line")), QPAllocator)
    # the scenario's fault (T2 dead from 12 s) reaches the QP allocator, not the pseudo-inverse
    alloc = build_allocator("qp", model, load("fault"))
    u_c = np.array([20.0, 5.0, 3.0, 0.0, 1.0, 2.0, 0.1, 0.2, 0.1])
    assert alloc.allocate(u_c, 11.0).f_td[1] != 0.0
    assert alloc.allocate(u_c, 12.5).f_td[1] == 0.0
