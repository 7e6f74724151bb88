"""The tracking law (20), IDC (24)–(29) and the H∞ baseline (42) on the nominal plant."""

from collections.abc import Callable

import numpy as np
import pytest

import uvms_opt
from uvms_opt.allocation import PseudoInverseAllocator
from uvms_opt.control import (
    Controller,
    ControlOutput,
    HInfinityController,
    HInfinityDesign,
    InertialDelayControl,
    Reference,
    TrackingController,
    TrackingGains,
    hinf_riccati,
    riccati_residual,
    tracking_errors,
)
from uvms_opt.estimation import StateEstimate
from uvms_opt.exceptions import DimensionError, ParameterError
from uvms_opt.model.integration import rk4_step
from uvms_opt.model.rotations import rzyx, tzyx

DT = 0.02
OMEGA = np.array([2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 4.0, 4.0, 4.0])
K_P, K_V = OMEGA**2, 2.0 * OMEGA
# A disturbance in every actuated channel (roll, index 3, is not actuated).
DELTA = np.array([5.0, -3.0, 8.0, 0.0, 1.0, -2.0, 0.5, -0.8, 0.3])


def hold_reference(model: uvms_opt.UVMSModel) -> Reference:
    xi, zeta = model.initial_state()
    pose = model.forward_kinematics(xi)
    return Reference(xi, zeta, zeta, pose[:3, 3], pose[:3, :3])


def run(
    model: uvms_opt.UVMSModel,
    controller: Controller,
    reference: Reference,
    xi: np.ndarray,
    steps: int,
    disturbance: Callable[[float], np.ndarray] | None = None,
    disturbance_estimate: bool = False,
) -> tuple[list[ControlOutput], np.ndarray]:
    """Closed loop on the nominal plant with exact state; an external force is added to τ."""
    alloc = PseudoInverseAllocator(model.thrusters)
    zeta = np.zeros(model.n_dof)
    tau = np.zeros(model.n_dof)
    outs = []
    ext = disturbance if disturbance is not None else (lambda s: np.zeros(model.n_dof))
    for k in range(steps):
        t = k * DT
        d_hat = ext(t) if disturbance_estimate else None
        out = controller.compute(t, StateEstimate(xi, zeta, disturbance=d_hat), reference, tau)
        tau = alloc.allocate(out.u_c).tau
        for i in range(4):
            s = t + i * DT / 4
            applied = tau.copy()
            xi, zeta = rk4_step(model, s, xi, zeta, lambda r, a=applied: a + ext(r), DT / 4)
        outs.append(out)
    return outs, xi


def proposed(model: uvms_opt.UVMSModel, k_E: float = 4.0, T: float = 0.1) -> TrackingController:
    gains = TrackingGains.from_bandwidth(OMEGA, np.full(6, k_E))
    return TrackingController(model, gains, DT, InertialDelayControl(T, DT, model.n_dof))


# Offsets in the vehicle's vertical plane of symmetry: no roll moment arises, so
# every coordinate is controllable (lateral motion excites the unactuated roll,
# which only the restoring moment and drag bring back, slowly).
OFFSET = np.array([0.1, 0.0, 0.05, 0.0, 0.05, 0.0, 0.0, 0.05, -0.05])


def test_errors_vanish_at_the_reference(model: uvms_opt.UVMSModel) -> None:
    ref = hold_reference(model)
    err = tracking_errors(model, ref.xi, ref.zeta, ref)
    assert np.abs(err.e).max() < 1e-12
    assert np.abs(err.e_dot).max() == 0.0
    assert np.abs(err.e_E).max() < 1e-12


def test_errors_small_offsets_are_the_offsets(model: uvms_opt.UVMSModel) -> None:
    # e of a small pure offset is the offset in the body frame (position: rotated;
    # attitude: T(η2)⁻¹ δη2, the body rotation that the Euler-angle change makes).
    base = hold_reference(model)
    xi_d = base.xi + np.array([0.0, 0.0, 0.0, 0.1, -0.2, 0.3, 0.0, 0.0, 0.0])
    pose = model.forward_kinematics(xi_d)
    ref = Reference(xi_d, base.zeta, base.zeta, pose[:3, 3], pose[:3, :3])
    d = np.array([0.01, -0.02, 0.03, 1e-4, -2e-4, 3e-4, 1e-3, -1e-3, 2e-3])
    xi = ref.xi + d
    err = tracking_errors(model, xi, ref.zeta, ref)
    np.testing.assert_allclose(err.e[:3], rzyx(*xi[3:6]).T @ d[:3], atol=1e-14)
    np.testing.assert_allclose(err.e[6:], d[6:], atol=1e-14)
    np.testing.assert_allclose(
        err.e[3:6], np.linalg.solve(tzyx(*xi_d[3:5]), d[3:6]), rtol=2e-3, atol=1e-9
    )
    # e_E is the end-effector displacement J δζ to first order
    J = model.jacobian(xi_d)
    zeta_equiv = model.state_transform(xi_d) @ d
    np.testing.assert_allclose(err.e_E, J @ zeta_equiv, rtol=0.0, atol=2e-4)


def test_closed_loop_nominal_drives_errors_to_zero(model: uvms_opt.UVMSModel) -> None:
    ref = hold_reference(model)
    outs, _ = run(model, proposed(model), ref, ref.xi + OFFSET, steps=500)
    first, last = outs[0], outs[-1]
    assert np.abs(first.e).max() > 0.04
    assert np.abs(last.e).max() < 1e-6
    assert np.abs(last.e_dot).max() < 1e-6
    assert np.abs(last.e_E).max() < 1e-6


def test_closed_loop_without_idc_or_ee_term_also_converges(model: uvms_opt.UVMSModel) -> None:
    gains = TrackingGains.from_bandwidth(OMEGA, np.zeros(6))
    ref = hold_reference(model)
    outs, _ = run(model, TrackingController(model, gains, DT), ref, ref.xi + OFFSET, steps=500)
    assert np.abs(outs[-1].e).max() < 1e-5
    assert np.abs(outs[-1].delta_hat).max() == 0.0


def test_idc_recovers_constant_disturbance_in_five_time_constants(
    model: uvms_opt.UVMSModel,
) -> None:
    T = 0.1
    ref = hold_reference(model)
    steps = round(5 * T / DT) + 1  # the sample at t = 5 T
    outs, _ = run(model, proposed(model, T=T), ref, ref.xi.copy(), steps, lambda s: DELTA)
    d_hat = outs[-1].delta_hat
    act = DELTA != 0.0
    rel = np.abs(d_hat[act] - DELTA[act]) / np.abs(DELTA[act])
    assert rel.max() < 0.01
    assert rel.max() > 0.001  # a first-order filter is not done yet: 1 − e^-5 ≈ 0.9933
    # and at one T the estimate has reached ≈ 1 − 1/e of δ (G_f's step response)
    one_t = outs[round(T / DT)].delta_hat
    np.testing.assert_allclose(one_t[act] / DELTA[act], 1.0 - np.exp(-1.0), atol=0.02)


@pytest.mark.parametrize("omega", [0.3, 1.0])
def test_idc_follows_slow_sinusoid_with_the_residual_of_29(
    model: uvms_opt.UVMSModel, omega: float
) -> None:
    T = 0.1
    idc = InertialDelayControl(T, DT, model.n_dof)
    ref = hold_reference(model)
    steps = round((4.0 * np.pi / omega + 2.0) / DT)  # two periods after the transient
    outs, _ = run(
        model, proposed(model, T=T), ref, ref.xi.copy(), steps, lambda s: DELTA * np.sin(omega * s)
    )
    last = round(2.0 * np.pi / omega / DT)
    time = np.arange(steps)[-last:] * DT
    residual = np.array([DELTA * np.sin(omega * t) for t in time]) - np.array(
        [o.delta_hat for o in outs[-last:]]
    )
    act = DELTA != 0.0
    measured = np.abs(residual[:, act]).max(axis=0) / np.abs(DELTA[act])
    predicted = idc.residual_gain(omega)[act]
    np.testing.assert_allclose(measured, predicted, rtol=0.05)


def test_idc_filter_is_exact_for_a_linear_plant() -> None:
    # m ζ̇ = τ + δ with constant m: the filter sees δ exactly at every period.
    m, dt, T = 2.0, DT, 0.1
    idc = InertialDelayControl(T, dt, 1)
    M = np.array([[m]])
    zeta = np.zeros(1)
    tau = np.array([0.7])
    delta = 1.5
    history = []
    for _ in range(40):
        history.append(idc.update(M, zeta, np.zeros(1), tau)[0])
        zeta = zeta + dt * (tau + delta) / m
    k = np.arange(40)
    np.testing.assert_allclose(history, delta * (1.0 - np.exp(-k * dt / T)), atol=1e-12)


def test_idc_validation() -> None:
    with pytest.raises(ParameterError, match=r"controller\.T"):
        InertialDelayControl(0.0, DT, 9)
    with pytest.raises(ParameterError, match="dt"):
        InertialDelayControl(0.1, -1.0, 9)
    idc = InertialDelayControl(0.1, DT, 9)
    with pytest.raises(DimensionError, match="tau_prev"):
        idc.update(np.eye(9), np.zeros(9), np.zeros(9), np.zeros(8))


def test_operational_scaling_gives_the_stated_end_effector_stiffness(
    model: uvms_opt.UVMSModel, rng: np.random.Generator
) -> None:
    k_E = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    ctrl = TrackingController(model, TrackingGains.from_bandwidth(OMEGA, k_E), DT)
    xi, _ = model.initial_state()
    M = model.mass_matrix(xi)
    J = model.jacobian(xi)
    e_E = rng.normal(size=6)
    f = ctrl.end_effector_force(M, J, e_E)
    # J M^{-1} Jᵀ K_E e_E = diag(k_E) e_E
    np.testing.assert_allclose(J @ np.linalg.solve(M, J.T @ f), k_E * e_E, atol=1e-9)
    const = TrackingController(model, TrackingGains.make(K_P, K_V, k_E, "constant"), DT)
    np.testing.assert_allclose(const.end_effector_force(M, J, e_E), k_E * e_E)


def test_tracking_law_is_computed_torque_at_zero_error(model: uvms_opt.UVMSModel) -> None:
    # With zero errors and no estimator, u = M ζ̇_d + n: the inverse dynamics.
    ref = hold_reference(model)
    zdd = np.linspace(-0.2, 0.3, model.n_dof)
    ref = Reference(ref.xi, ref.zeta, zdd, ref.ee_position, ref.ee_rotation)
    ctrl = TrackingController(model, TrackingGains.from_bandwidth(OMEGA, np.ones(6)), DT)
    out = ctrl.compute(0.0, StateEstimate(ref.xi, ref.zeta), ref, np.zeros(9))
    np.testing.assert_allclose(out.u, model.inverse_dynamics(ref.xi, ref.zeta, zdd), atol=1e-9)
    np.testing.assert_array_equal(out.u_c, out.u)


def test_gains_validation() -> None:
    with pytest.raises(ParameterError, match=r"controller\.k1"):
        TrackingGains.make(-1.0, K_V, np.ones(6))
    with pytest.raises(DimensionError, match=r"controller\.k_E"):
        TrackingGains.make(K_P, K_V, np.ones(5))
    with pytest.raises(ParameterError, match=r"controller\.ee_scaling"):
        TrackingGains.make(K_P, K_V, np.ones(6), "diagonal")
    with pytest.raises(ParameterError, match=r"controller\.k2"):
        TrackingGains.make(K_P, "fast", np.ones(6))
    with pytest.raises(ParameterError, match=r"controller\.ee_law: expected one of"):
        TrackingGains.make(K_P, K_V, np.ones(6), ee_law="first")
    with pytest.raises(ParameterError, match=r"controller\.ee_scaling.*'operational'"):
        TrackingGains.make(K_P, K_V, np.ones(6), "constant", ee_law="priority")


def test_gains_take_their_size_from_the_vectors() -> None:
    # 6 + 2 joints: no size assumed; a scalar broadcasts to the vector's size or to n_dof
    g = TrackingGains.make(np.full(8, 4.0), 4.0, np.ones(6))
    assert g.k1.shape == g.k2.shape == (8,)
    np.testing.assert_array_equal(g.k2, np.full(8, 4.0))
    assert TrackingGains.from_bandwidth(np.full(10, 2.0), np.ones(6)).k1.shape == (10,)
    assert TrackingGains.make(4.0, 4.0, np.ones(6), n_dof=12).k2.shape == (12,)
    assert TrackingGains.make([4.0] * 7, np.array(4.0), np.ones(6)).k2.shape == (7,)
    with pytest.raises(ParameterError, match=r"controller\.k1: scalar k1 and k2 need n_dof"):
        TrackingGains.make(4.0, 4.0, np.ones(6))
    with pytest.raises(DimensionError, match=r"controller\.k2"):
        TrackingGains.make(np.ones(8), np.ones(9), np.ones(6))


# ------------------------------------------------------- the end-effector position with priority


def test_priority_law_realizes_the_commanded_end_effector_acceleration(
    model: uvms_opt.UVMSModel, rng: np.random.Generator
) -> None:
    """On the nominal model, u_φ = 0 and the forward dynamics of u give p̈_E = p̈*.

    The roll moves with the arm (M couples them), so the end-effector's
    acceleration holds only if the law accounts for the roll acceleration its
    own force causes; the joint-space law (20) misses it by the roll's share.
    """
    xi, _ = model.initial_state()
    xi = xi + rng.normal(0.0, 0.05, model.n_dof)
    xi[6] = 0.4  # the arm swung out of the vehicle's plane of symmetry
    zeta = rng.normal(0.0, 0.1, model.n_dof)
    pose = model.forward_kinematics(xi)
    ref = Reference(
        xi + 0.01, zeta * 0.5, rng.normal(0.0, 0.2, model.n_dof),
        pose[:3, 3] - [0.02, -0.01, 0.03], pose[:3, :3],
        rng.normal(0.0, 0.1, 6), rng.normal(0.0, 0.3, 6),
    )  # fmt: skip
    k_E = np.array([4.0, 9.0, 16.0, 4.0, 4.0, 4.0])
    gains = TrackingGains.from_bandwidth(OMEGA, k_E, ee_law="priority")
    out = TrackingController(model, gains, DT).compute(
        0.0, StateEstimate(xi, zeta), ref, np.zeros(9)
    )
    assert abs(out.u[3]) < 1e-9
    zeta_dot = model.forward_dynamics(xi, zeta, out.u)
    h = 1e-6
    xi_dot = model.xi_dot(xi, zeta)
    j_dot = (model.jacobian(xi + h * xi_dot) - model.jacobian(xi - h * xi_dot)) / (2 * h)
    p_ddot = model.jacobian(xi)[:3] @ zeta_dot + j_dot[:3] @ zeta
    e_p = pose[:3, 3] - ref.ee_position
    e_v = model.jacobian(xi)[:3] @ zeta - ref.ee_velocity[:3]
    wanted = ref.ee_acceleration[:3] - 2.0 * np.sqrt(k_E[:3]) * e_v - k_E[:3] * e_p
    np.testing.assert_allclose(p_ddot, wanted, atol=1e-6)
    # the law as printed, with its roll force dropped, does not realize it
    term = TrackingController(model, TrackingGains.from_bandwidth(OMEGA, k_E), DT)
    u = term.compute(0.0, StateEstimate(xi, zeta), ref, np.zeros(9)).u
    u[3] = 0.0
    assert np.linalg.norm(model.jacobian(xi)[:3] @ model.forward_dynamics(xi, zeta, u)
                          + j_dot[:3] @ zeta - wanted) > 0.1  # fmt: skip


def test_priority_law_needs_the_end_effector_velocity(model: uvms_opt.UVMSModel) -> None:
    gains = TrackingGains.from_bandwidth(OMEGA, np.ones(6), ee_law="priority")
    ref = hold_reference(model)
    with pytest.raises(ParameterError, match=r"reference: .*ee_velocity"):
        TrackingController(model, gains, DT).compute(
            0.0, StateEstimate(ref.xi, ref.zeta), ref, np.zeros(9)
        )


# ----------------------------------------------------------------------------- H∞ baseline

DESIGN = HInfinityDesign(q_e=4.0, q_edot=1.0, r=1.0, gamma=2.0)


def test_riccati_solution_satisfies_its_equation() -> None:
    Q, R = DESIGN.matrices(9)
    X = hinf_riccati(K_P, K_V, Q, R, DESIGN.gamma)
    assert riccati_residual(X, K_P, K_V, Q, R, DESIGN.gamma) < 1e-8
    np.testing.assert_allclose(X, X.T, atol=0.0)
    assert np.linalg.eigvalsh(X).min() > 0.0
    # stabilizing: A − B_h (R^{-1} − γ^{-2} I) B_hᵀ X is Hurwitz
    m = 9
    A = np.block([[np.zeros((m, m)), np.eye(m)], [-np.diag(K_P), -np.diag(K_V)]])
    B = np.vstack([np.zeros((m, m)), np.eye(m)])
    mid = np.linalg.inv(R) - np.eye(m) / DESIGN.gamma**2
    assert np.linalg.eigvals(A - B @ mid @ B.T @ X).real.max() < 0.0


def test_riccati_rejects_too_small_gamma() -> None:
    Q, R = DESIGN.matrices(9)
    with pytest.raises(ParameterError, match=r"hinf\.gamma.*sqrt"):
        hinf_riccati(K_P, K_V, Q, 4.0 * R, 1.5)


def test_riccati_residual_detects_a_wrong_solution() -> None:
    Q, R = DESIGN.matrices(9)
    X = hinf_riccati(K_P, K_V, Q, R, DESIGN.gamma)
    assert riccati_residual(1.01 * X, K_P, K_V, Q, R, DESIGN.gamma) > 1e-3


def test_hinf_closed_loop_with_known_disturbance(model: uvms_opt.UVMSModel) -> None:
    ctrl = HInfinityController(model, K_P, K_V, DESIGN, DT)
    ref = hold_reference(model)
    outs, _ = run(
        model, ctrl, ref, ref.xi + OFFSET, 500, lambda s: DELTA, disturbance_estimate=True
    )
    assert np.abs(outs[-1].e).max() < 1e-6
    np.testing.assert_array_equal(outs[-1].delta_hat, DELTA)


def test_hinf_needs_a_disturbance_estimate(model: uvms_opt.UVMSModel) -> None:
    ctrl = HInfinityController(model, K_P, K_V, DESIGN, DT)
    ref = hold_reference(model)
    with pytest.raises(ParameterError, match=r"estimate\.disturbance"):
        ctrl.compute(0.0, StateEstimate(ref.xi, ref.zeta), ref, np.zeros(9))


# ----------------------------------------------------------------------------- configuration


def test_shipped_scenarios_configure_every_controller(model: uvms_opt.UVMSModel) -> None:
    from uvms_opt.control import CONTROLLERS, ControllerConfig, build_controller
    from uvms_opt.planning import SCENARIOS, load_scenario

    for name in SCENARIOS:
        cfg = ControllerConfig.from_scenario(load_scenario(name))
        np.testing.assert_allclose(cfg.gains.k1, cfg.gains.k2**2 / 4.0)  # critically damped
        kinds = {type(build_controller(c, model, cfg, DT)).__name__ for c in CONTROLLERS}
        assert kinds == {"TrackingController", "HInfinityController"}


@pytest.mark.parametrize(
    ("path", "value", "field"),
    [
        (("k1",), [1.0] * 8, "controller.k1"),
        (("T",), 0.0, "controller.T"),
        (("ee_scaling",), "joint", "controller.ee_scaling"),
        (("ee_law",), "first", "controller.ee_law"),
        (("fuzzy", "scales"), [0.0] * 9, "controller.fuzzy.scales"),
        (("hinf", "gamma"), 0.5, "controller.hinf.gamma"),
    ],
)
def test_bad_controller_settings_name_the_field(
    path: tuple[str, ...], value: object, field: str
) -> None:
    import copy

    from uvms_opt.control import ControllerConfig
    from uvms_opt.planning import load_scenario

    sc = copy.deepcopy(load_scenario("line"))
    d = sc["controller"]
    for key in path[:-1]:
        d = d[key]
    d[path[-1]] = value
    with pytest.raises(ParameterError, match=field.replace(".", r"\.")):
        ControllerConfig.from_scenario(sc)


def test_unknown_controller_name(model: uvms_opt.UVMSModel) -> None:
    from uvms_opt.control import ControllerConfig, build_controller
    from uvms_opt.planning import load_scenario

    cfg = ControllerConfig.from_scenario(load_scenario("line"))
    with pytest.raises(ParameterError, match="controller: expected one of"):
        build_controller("pid", model, cfg, DT)
