"""The EKF of (9)–(15): Jacobian, covariance, accuracy, dropouts, disturbance state, errors."""

import numpy as np
import pytest
from conftest import random_state

from uvms_opt.estimation import (
    ExtendedKalmanFilter,
    MeasurementNoise,
    StateEstimate,
    paper_noise,
    typical_forces,
)
from uvms_opt.exceptions import DimensionError, ParameterError
from uvms_opt.model.integration import rk4_step
from uvms_opt.model.rotations import rzyx

DT = 0.02  # control and estimation period [s] (docs/model.md §11)
SUBSTEPS = 4  # plant RK4 steps per period
STEPS = 400  # 8 s
SETTLE = 50  # steps left out of the RMS (the filter's transient from P0)

# Plant excitation: gravity compensation, a soft PD about the start (keeps the run
# bounded when a constant external force is added) and sinusoids in surge, heave,
# yaw and the joints; roll is left free (not actuated).
KP = np.array([20.0, 20.0, 20.0, 0.0, 10.0, 10.0, 2.0, 2.0, 2.0])
KD = np.array([40.0, 40.0, 40.0, 0.0, 10.0, 10.0, 1.0, 1.0, 1.0])


def excitation(model, t, xi, zeta, xi_ref):
    e = xi - xi_ref
    e[:3] = rzyx(xi[3], xi[4], xi[5]).T @ e[:3]
    tau = model.restoring_forces(xi) - KP * e - KD * zeta
    tau[0] += 20.0 * np.sin(0.5 * t)
    tau[2] += 15.0 * np.sin(0.7 * t + 0.3)
    tau[5] += 3.0 * np.sin(0.4 * t)
    tau[6:] += 0.5 * np.sin(1.1 * t + np.arange(3))
    tau[3] = 0.0
    return tau


def simulate(model, steps, external=None):
    """Plant = the filter's model; τ held over each period (what the filter is told)."""
    ext = np.zeros(9) if external is None else external
    xi, zeta = model.initial_state()
    ref = xi.copy()
    xis = np.empty((steps + 1, 9))
    zetas = np.empty((steps + 1, 9))
    taus = np.empty((steps, 9))
    xis[0], zetas[0] = xi, zeta
    t = 0.0
    h = DT / SUBSTEPS
    for k in range(steps):
        taus[k] = excitation(model, t, xi, zeta, ref)
        for _ in range(SUBSTEPS):
            xi, zeta = rk4_step(model, t, xi, zeta, taus[k] + ext, h)
            t += h
        xis[k + 1], zetas[k + 1] = xi, zeta
    return xis, zetas, taus


@pytest.fixture(scope="module")
def run(model):
    return simulate(model, STEPS)


def rms(a):
    return np.sqrt(np.mean(a[SETTLE:] ** 2, axis=0))


def filter_run(ekf, meas, taus, available=None):
    n = taus.shape[0]
    xi_hat = np.empty((n + 1, 9))
    zeta_hat = np.empty((n + 1, 9))
    covs = []
    est = ekf.estimate
    xi_hat[0], zeta_hat[0] = est.xi, est.zeta
    for k in range(n):
        z = meas[k + 1] if available is None or available[k] else None
        est = ekf.step(z, taus[k])
        xi_hat[k + 1], zeta_hat[k + 1] = est.xi, est.zeta
        covs.append(est.covariance)
    return xi_hat, zeta_hat, covs


# --------------------------------------------------------------------------- Jacobian


def central_jacobian(model, x, tau, augmented):
    """Plain central differences of f, built from the model's own forward dynamics."""

    def f(x):
        xi, zeta = x[:9], x[9:18]
        force = tau + (x[18:] if augmented else 0.0)
        out = np.zeros_like(x)
        out[:9] = model.xi_dot(xi, zeta)
        out[9:18] = model.forward_dynamics(xi, zeta, force)
        return out

    jac = np.empty((x.size, x.size))
    for j in range(x.size):
        h = 1e-6 * max(1.0, abs(x[j]))
        e = np.zeros(x.size)
        e[j] = h
        jac[:, j] = (f(x + e) - f(x - e)) / (2.0 * h)
    return f(x), jac


@pytest.mark.parametrize("augmented", [False, True])
def test_jacobian_matches_central_differences_of_f(model, rng, augmented):
    # The filter's Jacobian uses forward differences (step √ε) of the inverse dynamics
    # and the implicit-function identity; its error is ~√ε |ID| / |∂ID| ≈ 1e-7 of the
    # row scale (measured ≤ 5e-7). The central-difference reference (h = 1e-6) is good
    # to ~1e-9. 1e-5 of the row's largest entry leaves a 20× margin and would still
    # catch any wrong term (a missing M^{-1} ∂(M ζ̇)/∂q is ~1e-1 of the row).
    ekf = ExtendedKalmanFilter(model, DT, augment_disturbance=augmented)
    scale = typical_forces(model.n_joints)
    for _ in range(8):
        xi, zeta = random_state(rng)
        tau = rng.normal(size=9) * scale
        parts = [xi, zeta] + ([rng.normal(size=9) * scale] if augmented else [])
        x = np.concatenate(parts)
        f_ref, jac_ref = central_jacobian(model, x, tau, augmented)
        np.testing.assert_allclose(ekf.state_derivative(x, tau), f_ref, rtol=1e-10, atol=1e-10)
        jac = ekf.state_jacobian(x, tau)
        row_scale = np.abs(jac_ref).max(axis=1, keepdims=True)
        assert np.all(np.abs(jac - jac_ref) <= 1e-5 * row_scale + 1e-9)
        # Exact blocks: ∂ξ̇/∂ζ = J_ξ^{-1}, ∂f/∂η1 = 0, ∂ζ̇/∂d = M^{-1}, ḋ = 0.
        np.testing.assert_allclose(
            jac[:9, 9:18], np.linalg.inv(model.state_transform(xi)), rtol=1e-12, atol=1e-12
        )
        np.testing.assert_array_equal(jac[:, :3], 0.0)
        if augmented:
            np.testing.assert_allclose(
                jac[9:18, 18:], np.linalg.inv(model.mass_matrix(xi)), rtol=1e-9, atol=1e-12
            )
            np.testing.assert_array_equal(jac[18:], 0.0)


# --------------------------------------------------------------------------- covariance


@pytest.mark.parametrize("augmented", [False, True])
def test_covariance_stays_symmetric_positive_semidefinite(model, rng, run, augmented):
    xis, _, taus = run
    meas = np.array([paper_noise().measure(x, rng) for x in xis])
    available = np.ones(STEPS, dtype=bool)
    available[::5] = False  # every fifth measurement lost
    available[200:225] = False  # and a 0.5 s outage
    ekf = ExtendedKalmanFilter(model, DT, xi0=meas[0], augment_disturbance=augmented)
    _, _, covs = filter_run(ekf, meas, taus, available)
    for cov in covs:
        np.testing.assert_array_equal(cov, cov.T)
        eig = np.linalg.eigvalsh(cov)
        assert eig.min() >= -1e-12 * eig.max()
        assert np.isfinite(cov).all()


# --------------------------------------------------------------------------- accuracy


def test_estimate_beats_raw_measurement_on_exact_model(model, rng, run):
    # The plant is the filter's model, so only the zero-mean sensor noise is left.
    xis, zetas, taus = run
    noise = MeasurementNoise(np.zeros(9), paper_noise().sigma)
    meas = np.array([noise.measure(x, rng) for x in xis])
    ekf = ExtendedKalmanFilter(model, DT, R=noise.covariance, xi0=meas[0])
    xi_hat, zeta_hat, _ = filter_run(ekf, meas, taus)
    err, raw = rms(xi_hat - xis), rms(meas - xis)
    # Measured: position 1.4–1.9 mm against 10 mm raw; attitude ~0.1° against 0.5°;
    # joints 0.037–0.044° against 0.05° (light links: the model constrains them less).
    assert np.all(err[:3] < 0.3 * raw[:3]), (err[:3], raw[:3])
    assert np.all(err[3:6] < 0.5 * raw[3:6]), (err[3:6], raw[3:6])
    assert np.all(err[6:] < raw[6:]), (err[6:], raw[6:])
    # Velocity: differencing the measurement would give σ√2/Δt ≈ 0.7 m/s of noise;
    # the filter is within a few mm/s (measured 0.8–1.7 mm/s linear, RMS speed 0.24 m/s).
    verr = rms(zeta_hat - zetas)
    assert np.all(verr[:3] < 0.005), verr
    assert np.all(verr[3:6] < 0.02), verr
    assert np.all(verr[6:] < 0.06), verr


def test_biased_noise_is_no_worse_than_the_measurement(model, rng, run):
    # A constant bias cannot be told from the state; about the bias-shifted truth the
    # filter still removes most of the random part.
    xis, _, taus = run
    noise = paper_noise()
    meas = np.array([noise.measure(x, rng) for x in xis])
    ekf = ExtendedKalmanFilter(model, DT, R=noise.covariance, xi0=meas[0])
    xi_hat, _, _ = filter_run(ekf, meas, taus)
    shifted = xis + noise.mean
    err, raw = rms(xi_hat - shifted), rms(meas - shifted)
    assert np.all(err[:6] < 0.6 * raw[:6]), (err, raw)
    assert np.all(err[6:] <= raw[6:]), (err, raw)


def test_noise_drawn_at_once_is_the_noise_drawn_period_by_period():
    # the loop draws a run's noise in one call; its rows must be the successive draws
    noise = paper_noise()
    a, b = np.random.default_rng(7), np.random.default_rng(7)
    one_by_one = np.array([noise.sample(a) for _ in range(50)])
    at_once = noise.samples(b, 50)
    np.testing.assert_array_equal(at_once, one_by_one)
    assert a.random() == b.random()  # the generators are left in the same state
    assert noise.samples(b, 0).shape == (0, 9)
    for bad in (-1, 2.5, True, "3"):
        with pytest.raises(ParameterError, match="count"):
            noise.samples(b, bad)


# --------------------------------------------------------------------------- dropout


def test_dropout_returns_the_prediction_and_grows_the_covariance(model, rng, run):
    xis, _, taus = run
    meas = np.array([paper_noise().measure(x, rng) for x in xis])
    ekf = ExtendedKalmanFilter(model, DT, xi0=meas[0])
    for k in range(50):
        assert ekf.step(meas[k + 1], taus[k]).corrected
    ekf.predict(taus[50])
    predicted = ekf.estimate
    assert not predicted.corrected
    est = ekf.correct(None)
    assert isinstance(est, StateEstimate)
    assert not est.corrected
    np.testing.assert_array_equal(est.xi, predicted.xi)
    np.testing.assert_array_equal(est.zeta, predicted.zeta)
    np.testing.assert_array_equal(est.covariance, predicted.covariance)
    var = np.diag(est.covariance)[:9]
    for k in range(51, 61):
        est = ekf.step(None, taus[k])
        grown = np.diag(est.covariance)[:9]
        assert np.all(grown > var)
        var = grown
    est = ekf.step(meas[62], taus[61])
    assert est.corrected
    assert np.all(np.diag(est.covariance)[:9] < var)


# --------------------------------------------------------------------------- disturbance


def test_augmented_filter_recovers_a_constant_external_force(model):
    # 5 N surge, −3 N heave, 1 N·m on joint 2, unknown to the filter; noiseless
    # measurements (the filter still assumes the paper's R). With the exact model the
    # only error left is the integration mismatch (one 20 ms RK4 step against four
    # 5 ms ones, ~1e-5 N equivalent) and the transient from P0 (< 0.02 N after 2 s,
    # measured), so the mean over the last second must be within 1 % of the applied
    # 5 N (0.05 N) and 0.01 N·m, the other components as close to 0.
    external = np.array([5.0, 0.0, -3.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0])
    steps = 250
    xis, zetas, taus = simulate(model, steps, external)
    ekf = ExtendedKalmanFilter(model, DT, xi0=xis[0], zeta0=zetas[0], augment_disturbance=True)
    d_hat = np.empty((steps, 9))
    for k in range(steps):
        d_hat[k] = ekf.step(xis[k + 1], taus[k]).disturbance
    err = np.abs(d_hat[-50:].mean(axis=0) - external)
    tol = np.array([0.05, 0.05, 0.05, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01])
    assert np.all(err < tol), err
    assert np.abs(d_hat[0] - external).max() > 1.0  # it did start from d0 = 0


def test_plain_filter_has_no_disturbance(model):
    assert ExtendedKalmanFilter(model, DT).estimate.disturbance is None


# --------------------------------------------------------------------------- angles, reset


def test_innovation_and_estimate_wrap_the_euler_angles(model):
    xi0, zeta0 = model.initial_state()
    xi0[5] = np.pi - 0.01
    ekf = ExtendedKalmanFilter(model, DT, xi0=xi0, zeta0=zeta0)
    z = xi0.copy()
    z[5] = -np.pi + 0.01  # 0.02 rad further on, across the cut
    for _ in range(5):
        est = ekf.correct(z)
    assert -np.pi < est.xi[5] <= np.pi
    gap = np.angle(np.exp(1j * (est.xi[5] - z[5])))
    assert abs(gap) < 0.01  # pulled towards z through the cut, not the long way round
    xi0[5] = 1.5 * np.pi
    ekf.reset(xi0, zeta0)
    assert ekf.estimate.xi[5] == pytest.approx(-0.5 * np.pi)


def test_reset_restarts_with_p0_and_d0(model, run):
    xis, _, taus = run
    d0 = np.arange(9.0)
    ekf = ExtendedKalmanFilter(model, DT, xi0=xis[0], d0=d0, augment_disturbance=True)
    for k in range(10):
        ekf.step(xis[k + 1], taus[k])
    ekf.reset(xis[0], np.zeros(9))
    est = ekf.estimate
    np.testing.assert_array_equal(est.xi, xis[0])
    np.testing.assert_array_equal(est.zeta, 0.0)
    np.testing.assert_array_equal(est.covariance, ekf.P0)
    np.testing.assert_array_equal(est.disturbance, d0)
    est.covariance[0, 0] = 1e9  # a copy
    assert ekf.estimate.covariance[0, 0] == ekf.P0[0, 0]


def test_euler_prediction_is_the_printed_step(model, rng):
    xi, zeta = random_state(rng)
    tau = rng.normal(size=9) * typical_forces(3)
    ekf = ExtendedKalmanFilter(model, DT, xi0=xi, zeta0=zeta, prediction="euler")
    x = ekf.state
    ekf.predict(tau)
    expected = x + DT * ekf.state_derivative(x, tau)
    expected[3:6] = np.angle(np.exp(1j * expected[3:6]))
    np.testing.assert_allclose(ekf.state, expected, rtol=1e-12, atol=1e-12)
    phi = np.eye(18) + DT * ekf.state_jacobian(x, tau)
    np.testing.assert_allclose(
        ekf.estimate.covariance, phi @ ekf.P0 @ phi.T + ekf.Q, rtol=1e-10, atol=1e-15
    )


# --------------------------------------------------------------------------- bad input


def _raises_field(field, fn, *args, **kwargs):
    with pytest.raises(ParameterError) as info:
        fn(*args, **kwargs)
    assert info.value.field == field
    assert "\n" not in str(info.value)


def test_bad_construction_names_the_field(model):
    make = ExtendedKalmanFilter
    asym = np.eye(18)
    asym[0, 1] = 1e-3
    _raises_field("ekf.dt", make, model, 0.0)
    _raises_field("ekf.dt", make, model, float("nan"))
    _raises_field("ekf.Q", make, model, DT, Q=asym)
    _raises_field("ekf.Q", make, model, DT, Q=-np.ones(18))
    _raises_field("ekf.R", make, model, DT, R=np.zeros(9))
    _raises_field("ekf.R", make, model, DT, R=np.full(9, np.nan))
    _raises_field("ekf.P0", make, model, DT, P0=np.diag(np.r_[-1.0, np.ones(17)]))
    _raises_field("ekf.xi0", make, model, DT, xi0=np.full(9, np.inf))
    _raises_field("ekf.d0", make, model, DT, d0=np.zeros(9))
    _raises_field("ekf.prediction", make, model, DT, prediction="trapezoid")
    with pytest.raises(DimensionError) as info:
        make(model, DT, Q=np.eye(27))  # the 27-state Q for the 18-state filter
    assert info.value.name == "ekf.Q"
    with pytest.raises(DimensionError) as info:
        make(model, DT, zeta0=np.zeros(6))
    assert info.value.name == "ekf.zeta0"


def test_non_finite_inputs_name_the_argument(model):
    ekf = ExtendedKalmanFilter(model, DT)
    bad = np.zeros(9)
    bad[2] = np.nan
    _raises_field("tau", ekf.predict, bad)
    _raises_field("z", ekf.correct, bad)
    _raises_field("xi", ekf.reset, bad, np.zeros(9))
    with pytest.raises(DimensionError) as info:
        ekf.correct(np.zeros(6))
    assert info.value.name == "z"


# --------------------------------------------------------------------------- channels


def test_disturbance_channels_estimate_only_their_channels(model):
    """A force on heave and joint 2 only: the filter restricted to the payload's channels
    recovers it, and the channels left out stay exactly 0 (no random walk, known at 0)."""
    from uvms_opt.estimation import paper_noise
    from uvms_opt.estimation.config import EkfConfig

    external = np.array([0.0, 0.0, -3.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0])
    steps = 250
    xis, _, taus = simulate(model, steps, external)
    table = {"prediction": "rk4", "model_error": 0.1, "disturbance_time": 5.0,
             "sigma_floor": 1e-4, "zeta_sigma": 0.1, "augment": True,
             "disturbance_channels": ["z", "theta", "q1", "q2", "q3"]}  # fmt: skip
    cfg = EkfConfig.from_table(table, 9)
    assert cfg.disturbance_channels == (2, 4, 6, 7, 8)
    ekf = cfg.build(model, DT, paper_noise().sigma ** 2, True, xis[0])
    d_hat = np.array([ekf.step(xis[k + 1], taus[k]).disturbance for k in range(steps)])
    np.testing.assert_array_equal(d_hat[:, [0, 1, 3, 5]], 0.0)
    err = np.abs(d_hat[-50:].mean(axis=0) - external)
    assert err[2] < 0.05 and err[7] < 0.01, err
    every = EkfConfig.from_table({**table, "disturbance_channels": "all"}, 9)
    assert every.disturbance_channels is None
    # names follow the model's joint count: a 2-joint arm has q1, q2 and no q3
    two = EkfConfig.from_table({**table, "disturbance_channels": ["z", "q2"]}, 8)
    assert two.disturbance_channels == (2, 7)
    with pytest.raises(ParameterError, match=r"'q1', 'q2'\]"):
        EkfConfig.from_table(table, 8)
    for bad in (["z", "z"], ["yaw"], [], "some"):
        with pytest.raises(ParameterError, match=r"estimator\.disturbance_channels"):
            EkfConfig.from_table({**table, "disturbance_channels": bad}, 9)
    # the filter itself takes indices: 2(6+n) + k states
    assert ekf.n_states == 18 + 5
    for bad_idx in ([2, 2], [9], [], [0.5]):
        with pytest.raises(ParameterError, match="disturbance_channels"):
            ExtendedKalmanFilter(model, DT, augment_disturbance=True, disturbance_channels=bad_idx)
    with pytest.raises(ParameterError, match="without augment_disturbance"):
        ExtendedKalmanFilter(model, DT, disturbance_channels=[2])
