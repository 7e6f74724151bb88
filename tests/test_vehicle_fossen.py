"""The vehicle alone reproduces Fossen's 6-DOF equations with the Appendix A matrices."""

import numpy as np
import pytest

import uvms_opt
from uvms_opt.model.rotations import rzyx


def smtrx(a):
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def m2c(m, nu):
    """Fossen's Coriolis-centripetal matrix from a 6×6 inertia (gnc.m2c)."""
    m = 0.5 * (m + m.T)
    nu1, nu2 = nu[:3], nu[3:]
    dt_dnu1 = m[:3, :3] @ nu1 + m[:3, 3:] @ nu2
    dt_dnu2 = m[3:, :3] @ nu1 + m[3:, 3:] @ nu2
    c = np.zeros((6, 6))
    c[:3, 3:] = -smtrx(dt_dnu1)
    c[3:, :3] = -smtrx(dt_dnu1)
    c[3:, 3:] = -smtrx(dt_dnu2)
    return c


def gvect(w, b, theta, phi, r_g, r_b):
    """Fossen's restoring vector (gnc.gvect)."""
    sth, cth, sphi, cphi = np.sin(theta), np.cos(theta), np.sin(phi), np.cos(phi)
    return np.array(
        [
            (w - b) * sth,
            -(w - b) * cth * sphi,
            -(w - b) * cth * cphi,
            -(r_g[1] * w - r_b[1] * b) * cth * cphi + (r_g[2] * w - r_b[2] * b) * cth * sphi,
            (r_g[2] * w - r_b[2] * b) * sth + (r_g[0] * w - r_b[0] * b) * cth * cphi,
            -(r_g[0] * w - r_b[0] * b) * cth * sphi - (r_g[1] * w - r_b[1] * b) * sth,
        ]
    )


# Appendix A / Table A1, typed in again here as the independent reference.
X_ud, Y_vd, Y_rd, Z_wd, Z_qd = -2.33, -90.8, 4.53, -90.8, -4.53
K_pd, M_wd, M_qd, N_vd, N_rd = -0.3, -4.53, -20.3, 4.53, -20.3
M_A = -np.array(
    [
        [X_ud, 0, 0, 0, 0, 0],
        [0, Y_vd, 0, 0, 0, Y_rd],
        [0, 0, Z_wd, 0, Z_qd, 0],
        [0, 0, 0, K_pd, 0, 0],
        [0, 0, M_wd, 0, M_qd, 0],
        [0, N_vd, 0, 0, 0, N_rd],
    ]
)


def hull_damping(nu_r):
    """−D(ν_r) ν_r written out term by term (Prestero's force expressions)."""
    u, v, w, p, q, r = nu_r
    return np.array(
        [
            -2.96 * abs(u) * u,
            -234.6 * abs(v) * v + 0.759 * abs(r) * r - 56.5 * u * v + 11.8 * u * r,
            -242.0 * abs(w) * w - 0.759 * abs(q) * q - 56.5 * u * w - 11.8 * u * q,
            -0.558 * abs(p) * p,
            8.76 * abs(w) * w - 807.0 * abs(q) * q - 24.9 * u * w - 8.9 * u * q,
            -8.76 * abs(v) * v - 404.0 * abs(r) * r + 24.9 * u * v - 8.9 * u * r,
        ]
    )


def fossen_acceleration(eta, nu, tau, v_c, v_c_dot):
    m, r_g, r_b = 78.2, np.array([0, 0, 0.02]), np.zeros(3)
    i_g = np.diag([0.69, 16.82, 16.82])
    m_rb = np.block(
        [[m * np.eye(3), -m * smtrx(r_g)], [m * smtrx(r_g), i_g - m * smtrx(r_g) @ smtrx(r_g)]]
    )
    r = rzyx(*eta[3:])
    nu_c = np.concatenate([r.T @ v_c, np.zeros(3)])
    nu_c_dot = np.concatenate([r.T @ v_c_dot - np.cross(nu[3:], r.T @ v_c), np.zeros(3)])
    nu_r = nu - nu_c
    g = gvect(767.14, 771.59, eta[4], eta[3], r_g, r_b)
    rhs = tau - m2c(m_rb, nu) @ nu - m2c(M_A, nu_r) @ nu_r + hull_damping(nu_r) - g + M_A @ nu_c_dot
    return np.linalg.solve(m_rb + M_A, rhs)


@pytest.fixture(scope="module")
def vehicle():
    return uvms_opt.UVMSModel(uvms_opt.load_parameters().without_arm())


def test_vehicle_alone_matches_fossen(vehicle, rng):
    assert vehicle.n_dof == 6
    for _ in range(20):
        eta = np.concatenate([rng.normal(size=3), rng.uniform(-0.8, 0.8, 3)])
        nu = rng.normal(size=6) * np.array([1, 0.5, 0.5, 0.5, 0.3, 0.3])
        tau = rng.normal(size=6) * 30
        v_c, v_c_dot = rng.normal(size=3) * 0.2, rng.normal(size=3) * 0.05
        ours = vehicle.forward_dynamics(eta, nu, tau, v_c, v_c_dot)
        np.testing.assert_allclose(
            ours, fossen_acceleration(eta, nu, tau, v_c, v_c_dot), rtol=1e-9, atol=1e-9
        )


def test_vehicle_mass_matrix_is_m_rb_plus_m_a(vehicle):
    m = vehicle.mass_matrix(np.zeros(6))
    m_rb = m - M_A
    np.testing.assert_allclose(
        np.diag(m_rb),
        [78.2, 78.2, 78.2, 0.69 + 78.2 * 0.02**2, 16.82 + 78.2 * 0.02**2, 16.82],
        atol=1e-12,
    )
    np.testing.assert_allclose(m_rb[0, 4], 78.2 * 0.02, atol=1e-12)
