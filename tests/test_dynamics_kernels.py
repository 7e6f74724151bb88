"""The allocation-free kernels of the dynamics against their allocating forms."""

import numpy as np
import pytest
from conftest import random_state

from uvms_opt.model import dynamics, hydrodynamics, spatial
from uvms_opt.model.rotations import rzyx


def _pose(rng):
    return rzyx(*rng.uniform(-np.pi, np.pi, 3)), rng.normal(size=3)


@pytest.mark.parametrize("trial", range(5))
def test_in_place_spatial_kernels_match_their_allocating_forms(rng, trial):
    r, p = _pose(rng)
    x = spatial.motion_transform(r, p)
    out = np.empty((6, 6))
    spatial.motion_transform_into(r, p, out)
    np.testing.assert_array_equal(out, x)

    v = rng.normal(size=6)
    moved = v.copy()
    spatial.motion_to_child(r, p, moved)
    np.testing.assert_allclose(moved, x @ v, rtol=1e-14, atol=1e-14)

    child, parent = rng.normal(size=6), rng.normal(size=6)
    expected = parent + x.T @ child
    spatial.add_wrench_to_parent(r, p, child, parent)
    np.testing.assert_allclose(parent, expected, rtol=1e-14, atol=1e-14)

    m = rng.normal(size=(6, 6))
    acc = rng.normal(size=(6, 6))
    expected = acc + spatial.congruence6(x, m)
    spatial.add_congruence6(x, m, np.empty((6, 6)), acc)
    np.testing.assert_array_equal(acc, expected)

    out6 = np.empty(6)
    spatial.mtv6_into(m, v, out6)
    np.testing.assert_array_equal(out6, spatial.mtv6(m, v))

    twist, accel = rng.normal(size=6), rng.normal(size=6)
    spatial.inertial_wrench(m, twist, accel, out6)
    expected = spatial.mv6(m, accel) + spatial.cross_force(twist, spatial.mv6(m, twist))
    np.testing.assert_array_equal(out6, expected)


def test_in_place_hydrodynamics_match_their_allocating_forms(model, rng):
    a = model._a
    twist_r = rng.normal(size=6)
    out = np.empty(6)
    hydrodynamics.vehicle_damping_into(twist_r, a.D_quadratic, a.D_lift, out)
    np.testing.assert_array_equal(
        out, hydrodynamics.vehicle_damping(twist_r, a.D_quadratic, a.D_lift)
    )
    h = a.link_hydro[1]
    hydrodynamics.link_drag_into(twist_r, h[0], h[1], h[2], h[3], a.rho, a.strips, out)
    np.testing.assert_array_equal(
        out, hydrodynamics.link_drag(twist_r, h[0], h[1], h[2], h[3], a.rho, a.strips)
    )


def _forward(a, xi, zeta, tau, I_total):
    return dynamics.forward_dynamics(
        xi, zeta, tau, np.zeros(3), np.zeros(3), a.mount_rotation, a.mount_position, a.dh,
        a.I_rb, a.I_a, I_total, a.restoring, a.D_quadratic, a.D_lift, a.link_hydro, a.rho,
        a.strips,
    )  # fmt: skip


def test_forward_dynamics_solve_agrees_with_lapack(model, rng):
    a = model._a
    for _ in range(20):
        xi, zeta = random_state(rng)
        tau = rng.normal(size=9) * 20
        bias = model.bias_forces(xi, zeta)
        expected = np.linalg.solve(model.mass_matrix(xi), tau - bias)
        got = _forward(a, xi, zeta, tau, a.I_total)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * np.abs(expected).max())


def test_forward_dynamics_falls_back_to_lu_off_the_positive_definite_case(model, rng):
    # A negated inertia gives a negative definite M: Cholesky declines, LU solves.
    a = model._a
    xi, zeta = random_state(rng)
    tau = rng.normal(size=9)
    m = -model.mass_matrix(xi)
    expected = np.linalg.solve(m, tau - model.bias_forces(xi, zeta))
    np.testing.assert_allclose(_forward(a, xi, zeta, tau, -a.I_total), expected, rtol=1e-12)


def test_forward_dynamics_rejects_non_finite_input_as_lapack_does(model):
    xi, zeta = model.initial_state()
    tau = np.zeros(9)
    tau[0] = np.inf
    with pytest.raises(np.linalg.LinAlgError):
        model.forward_dynamics(xi, zeta, tau)
    xi[4] = np.nan
    with pytest.raises(np.linalg.LinAlgError):
        model.forward_dynamics(xi, zeta, np.zeros(9))
