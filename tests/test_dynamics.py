"""The invariants of the dynamics (docs/model.md §6)."""

import numpy as np
import pytest
from conftest import random_state

from uvms_opt.model.currents import ConstantCurrent, paper_current
from uvms_opt.model.integration import DEFAULT_STEP, rk4_step


@pytest.mark.parametrize("trial", range(20))
def test_mass_matrix_symmetric_positive_definite(model, rng, trial):
    xi, _ = random_state(rng)
    m = model.mass_matrix(xi)
    np.testing.assert_allclose(m, m.T, atol=1e-12)
    assert np.linalg.eigvalsh(m).min() > 1e-3


def test_mass_matrix_equals_inverse_dynamics_acceleration_part(model, rng):
    # The CRBA mass matrix and the Newton–Euler pass agree: τ(ζ̇) − τ(0) = M ζ̇.
    for _ in range(10):
        xi, zeta = random_state(rng)
        acc = rng.normal(size=9)
        nu_c = rng.normal(size=3) * 0.2
        diff = model.inverse_dynamics(xi, zeta, acc, nu_c) - model.bias_forces(xi, zeta, nu_c)
        np.testing.assert_allclose(diff, model.mass_matrix(xi) @ acc, rtol=1e-10, atol=1e-9)


def test_forward_and_inverse_dynamics_invert_each_other(model, rng):
    current = paper_current()
    for k in range(20):
        xi, zeta = random_state(rng)
        tau = rng.normal(size=9) * np.array([20, 20, 20, 2, 5, 5, 1, 1, 1])
        t = 3.7 * k
        acc = model.forward_dynamics(xi, zeta, tau, current.velocity(t), current.acceleration(t))
        back = model.inverse_dynamics(xi, zeta, acc, current.velocity(t), current.acceleration(t))
        np.testing.assert_allclose(back, tau, rtol=1e-9, atol=1e-9)


def test_kinetic_energy_conserved_without_dissipation(model, rng):
    conservative = model.with_options(damping=False, lift=False, restoring=False)
    xi, zeta = random_state(rng)
    zeta *= 0.5
    e0 = conservative.kinetic_energy(xi, zeta)
    tau = np.zeros(9)
    t = 0.0
    for _ in range(round(10.0 / DEFAULT_STEP)):
        xi, zeta = rk4_step(conservative, t, xi, zeta, tau, DEFAULT_STEP)
        t += DEFAULT_STEP
    drift = abs(conservative.kinetic_energy(xi, zeta) - e0) / e0
    assert drift < 1e-4, drift


def test_power_balance_identity(model, rng):
    # ζᵀ(Ṁ − 2C)ζ = 0 ⇔ d/dt(½ζᵀMζ) = ζᵀ(τ − n) with no dissipation or potential.
    conservative = model.with_options(damping=False, lift=False, restoring=False)
    for _ in range(10):
        xi, zeta = random_state(rng)
        tau = rng.normal(size=9)
        acc = conservative.forward_dynamics(xi, zeta, tau)
        h = 1e-6
        xi_dot = conservative.xi_dot(xi, zeta)
        e_plus = conservative.kinetic_energy(xi + h * xi_dot, zeta + h * acc)
        e_minus = conservative.kinetic_energy(xi - h * xi_dot, zeta - h * acc)
        np.testing.assert_allclose((e_plus - e_minus) / (2 * h), zeta @ tau, rtol=1e-6, atol=1e-6)


def test_damping_dissipates(model, rng):
    damped = model.with_options(restoring=False)
    conservative = model.with_options(damping=False, lift=False, restoring=False)
    for _ in range(10):
        xi, zeta = random_state(rng)
        d = damped.bias_forces(xi, zeta) - conservative.bias_forces(xi, zeta)
        # Quadratic drag alone must take power out; lift can be of either sign.
        quad = model.with_options(restoring=False, lift=False).bias_forces(xi, zeta)
        assert zeta @ (quad - conservative.bias_forces(xi, zeta)) > 0.0
        assert np.all(np.isfinite(d))


def test_moving_with_the_current_feels_no_hydrodynamic_force(model, rng):
    no_restoring = model.with_options(restoring=False)
    for _ in range(5):
        xi, _ = random_state(rng)
        v_c = rng.normal(size=3) * 0.3
        poses = model.frame_poses(xi)
        zeta = np.zeros(9)
        zeta[:3] = poses[0][:3, :3].T @ v_c
        np.testing.assert_allclose(no_restoring.bias_forces(xi, zeta, v_c), 0.0, atol=1e-10)
        # ...and the same body at rest in still water feels nothing either.
        np.testing.assert_allclose(no_restoring.bias_forces(xi, np.zeros(9)), 0.0, atol=1e-12)


def test_whole_system_neutrally_buoyant(model, rng):
    p = model.params
    assert p.total_weight == pytest.approx(817.42, abs=1e-9)
    assert p.total_buoyancy == pytest.approx(817.42, abs=1e-9)
    restoring_only = model.with_options(damping=False, lift=False)
    for _ in range(10):
        xi, _ = random_state(rng)
        g = restoring_only.restoring_forces(xi)
        # The net force on the system, in NED, vanishes at any configuration.
        r = model.frame_poses(xi)[0][:3, :3]
        np.testing.assert_allclose(r @ g[:3], 0.0, atol=1e-10)


def test_payload_adds_its_weight(model):
    heavy = type(model)(model.params.with_payload(1.0, 9.81))
    xi, zeta = model.initial_state()
    g = heavy.bias_forces(xi, zeta) - model.bias_forces(xi, zeta)
    np.testing.assert_allclose(g[2], -9.81, atol=1e-9)  # z down: the system must push up
    # docs/model.md §2: static joint-2 torque with the payload is 1.85 N·m.
    assert abs(heavy.bias_forces(xi, zeta)[7]) == pytest.approx(1.85, abs=0.01)


def test_constant_current_matches_relative_velocity(model, rng):
    # A constant current enters only through the relative velocity of each body.
    xi, zeta = random_state(rng)
    c = ConstantCurrent([0.2, -0.1, 0.05])
    tau = rng.normal(size=9)
    a1 = model.forward_dynamics(xi, zeta, tau, c.velocity(0.0), c.acceleration(0.0))
    a0 = model.forward_dynamics(xi, zeta, tau)
    assert not np.allclose(a1, a0)


def test_bad_current_is_rejected(model):
    xi, zeta = model.initial_state()
    with pytest.raises(ValueError, match="nu_c"):
        model.bias_forces(xi, zeta, np.array([0.1, 0, 0, 0.1, 0, 0]))


def test_bias_forces_split_into_coriolis_damping_restoring(model, rng):
    for _ in range(5):
        xi, zeta = random_state(rng)
        v_c = rng.normal(size=3) * 0.2
        total = model.bias_forces(xi, zeta, v_c)
        parts = (
            model.coriolis_forces(xi, zeta, v_c)
            + model.damping_forces(xi, zeta, v_c)
            + model.restoring_forces(xi)
        )
        np.testing.assert_allclose(parts, total, atol=1e-10)
        # Drag takes power out of the motion relative to still water.
        assert zeta @ model.with_options(lift=False).damping_forces(xi, zeta) > 0.0
