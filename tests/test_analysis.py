import json
import math
from pathlib import Path

import control as ct
import numpy as np
import pytest
from analysis_scripts import analysis_module

from uvms_opt.analysis import (
    CURRENT_FREQUENCIES,
    SampledLoop,
    bandwidth,
    channel_loops,
    discrete_residual_gain,
    error_corner,
    error_dynamics,
    estimator_noise,
    finite_difference_check,
    idc_error_transfer,
    idc_filter,
    idc_noise_gain,
    residual_comparison,
    residual_gain,
)
from uvms_opt.cli import main
from uvms_opt.control import InertialDelayControl, Reference, TrackingGains, tracking_errors
from uvms_opt.model.parameters import load_parameters
from uvms_opt.model.uvms import UVMSModel
from uvms_opt.sim import load, simulate
from uvms_opt.sim.plant import actuation_parameters

DT = 0.02
ROOT = Path(__file__).resolve().parents[1]


def _checker():
    return analysis_module("check_report_html")


@pytest.fixture(scope="module")
def short():
    """The line scenario cut to 5 s, its nominal model, and its harness runs."""
    sc = load("line", {"duration": 5.0})
    model = UVMSModel(actuation_parameters(load_parameters(), sc.plant))
    return sc, model


@pytest.fixture(scope="module")
def exact_run(short):
    sc, _ = short
    return simulate(sc, "c1", "proposed", estimator="exact")


# ------------------------------------------------------------------ IDC filter


@pytest.mark.parametrize("T", [0.05, 0.1, 0.2, 0.4, 1.0])
def test_bandwidth_of_G_f_is_one_over_T(T):
    assert bandwidth(idc_filter(T)) * T == pytest.approx(1.0, rel=1e-6)
    assert error_corner(idc_error_transfer(T)) * T == pytest.approx(1.0, rel=1e-6)
    # sampled: 1/T to O((Δt/T)²) (the trapezoid's zero at Nyquist pulls it down)
    wb = bandwidth(idc_filter(T, DT, from_samples=True))
    assert wb * T == pytest.approx(1.0, rel=0.2 * (DT / T) ** 2 + 1e-4)


def test_sampled_filter_is_the_implementation():
    T = 0.2
    beta = math.exp(-DT / T)
    g = idc_filter(T, DT)
    zoh = ct.c2d(idc_filter(T), DT, "zoh")
    z = np.exp(1j * 0.7 * DT)
    assert g(z) == pytest.approx(z * zoh(z), rel=1e-12)
    # InertialDelayControl with M = I, n = 0, τ = 0: δ̄_k = (ζ_k − ζ_{k−1})/Δt = u_k
    rng = np.random.default_rng(3)
    u = rng.standard_normal(200)
    idc = InertialDelayControl(T, DT, 1)
    zeta, out = 0.0, []
    for k in range(200):
        zeta += DT * u[k] if k > 0 else 0.0
        out.append(idc.update(np.eye(1), np.array([zeta]), np.zeros(1), np.zeros(1))[0])
    u[0] = 0.0
    ref = ct.forced_response(g, DT * np.arange(200), u).outputs
    np.testing.assert_allclose(out, ref, atol=1e-12)
    assert idc.beta[0] == pytest.approx(beta)


@pytest.mark.parametrize("T", [0.1, 0.2, 0.4])
def test_error_transfer_gain_at_current_frequencies_matches_closed_form(T):
    w = np.array(CURRENT_FREQUENCIES)
    closed = T * w / np.sqrt(1.0 + (T * w) ** 2)
    e = idc_error_transfer(T)
    fr = ct.frequency_response(e, w)
    np.testing.assert_allclose(np.abs(np.asarray(fr.complex).ravel()), closed, rtol=1e-12)
    np.testing.assert_allclose(residual_gain(T, w), closed, rtol=1e-12)
    ed = idc_error_transfer(T, DT)
    sampled = np.abs([ed(np.exp(1j * x * DT)) for x in w])
    np.testing.assert_allclose(sampled, discrete_residual_gain(T, DT, w), rtol=1e-12)
    # sampled = closed form with T_eff = (Δt/2) coth(Δt/2T) = T(1 + (Δt/T)²/12 + …)
    np.testing.assert_allclose(sampled, closed, rtol=(DT / T) ** 2 / 10 + 5 * (w.max() * DT) ** 2)
    # the controller's own closed form
    np.testing.assert_allclose(
        InertialDelayControl(T, DT, 1).residual_gain(w)[:, 0], closed, rtol=1e-12
    )


def test_idc_noise_gain_matches_white_noise_through_the_implementation():
    T, sigma, n = 0.1, 0.01, 40000
    rng = np.random.default_rng(7)
    idc = InertialDelayControl(T, DT, 1)
    out = np.empty(n)
    for k in range(n):
        out[k] = idc.update(np.eye(1), rng.normal(0, sigma, 1), np.zeros(1), np.zeros(1))[0]
    measured = out[2000:].std()
    assert measured == pytest.approx(idc_noise_gain(T, DT) * sigma, rel=0.03)
    assert idc_noise_gain(T, DT) == pytest.approx(1.0 / T, rel=0.3 * DT / T)


# ------------------------------------------------------------------ error dynamics (23)


def test_poles_of_23_equal_those_of_the_second_order_channels(model):
    k1 = np.array([4.0] * 6 + [16.0] * 3)
    k2 = np.array([4.0] * 6 + [8.0] * 3) * 0.9  # slightly underdamped: distinct poles
    xi = model.initial_state()[0]
    ed = error_dynamics(model, TrackingGains.make(k1, k2, np.zeros(6)), xi)
    expected = np.concatenate([np.roots([1.0, b, a]) for a, b in zip(k1, k2, strict=True)])
    got = np.sort_complex(np.round(ed.poles, 9))
    np.testing.assert_allclose(got, np.sort_complex(np.round(expected, 9)), atol=1e-8)
    assert ed.least_damping == pytest.approx(0.9, rel=1e-9)  # ζ = k2/(2√k1)


def test_poles_of_23_with_end_effector_term_solve_the_quadratic_eigenproblem(short):
    sc, model = short
    g = sc.controller.gains
    xi = model.initial_state()[0]
    ed = error_dynamics(model, g, xi)
    K2 = np.diag(g.k2)
    for s in ed.poles:
        Q = s**2 * np.eye(9) + s * K2 + ed.stiffness
        sv = np.linalg.svd(Q, compute_uv=False)
        assert sv[-1] / sv[0] < 1e-9
    # operational K_E: stiffness k1 + k_E along the end-effector, damping ζ = 0.707 there
    assert ed.least_damping == pytest.approx(4.0 / (2.0 * math.sqrt(8.0)), rel=1e-6)
    assert ed.slowest_pole < 0.0


def test_end_effector_error_is_J_times_e(model, rng):
    xi_d = model.initial_state()[0] + np.array([0.1, 0.2, 0.3, 0.02, -0.05, 0.3, 0.2, -0.9, -0.4])
    rot_e, pos_e = model.end_effector_pose(xi_d)
    ref = Reference(xi_d, np.zeros(9), np.zeros(9), pos_e, rot_e)
    J = model.jacobian(xi_d)
    for eps in (1e-4, 1e-5):
        d = rng.standard_normal(9) * eps
        err = tracking_errors(model, xi_d + d, np.zeros(9), ref)
        rel = np.linalg.norm(err.e_E - J @ err.e) / np.linalg.norm(J @ err.e)
        assert rel < 50 * eps


def test_channel_loops_have_margins(short):
    sc, model = short
    loops = channel_loops(model, sc.controller.gains, model.initial_state()[0], 0.2, DT)
    assert [c.channel for c in loops] == ["x", "y", "z", "theta", "psi", "q1", "q2", "q3"]
    for c in loops:
        assert c.phase_margin > 45.0 and c.gain_margin > 5.0
        assert isinstance(c.loop, ct.TransferFunction)
    # without delay, lag and coupling, PD on 1/s² has PM = atan(k2 ω_c / k1) at |L| = 1
    s = ct.tf("s")
    pm = ct.stability_margins((4 * s + 4) / s**2)[1]
    assert pm == pytest.approx(math.degrees(math.atan(4.116342 * 4 / 4)), abs=1e-3)


# ------------------------------------------------------------------ EKF and the whole loop


def test_ekf_linearization_is_the_steady_state_kalman_filter(short):
    sc, model = short
    loop = SampledLoop(sc)
    pts = loop.mean_run(2.0)
    s = pts.states[-1]
    lin = loop.frozen_estimator(s)
    P, H, R = lin.P_prior, lin.H, lin.R
    # P solves the Riccati equation P = Φ(P − PHᵀ(HPHᵀ+R)⁻¹HP)Φᵀ + Q
    Pc = P - P @ H.T @ np.linalg.solve(H @ P @ H.T + R, H @ P)
    np.testing.assert_allclose(lin.Phi @ Pc @ lin.Phi.T + lin.Q, P, atol=1e-10 * np.abs(P).max())
    assert lin.spectral_radius < 1.0
    np.testing.assert_allclose(
        np.sort(np.abs(lin.poles)),
        np.sort(np.abs(np.linalg.eigvals(lin.Phi - lin.Phi @ lin.gain @ H))),
        atol=1e-9,
    )
    sigma = estimator_noise(lin, 0.2, model.mass_matrix(s[:9]))
    assert sigma.shape == (9,) and (sigma > 0).all()
    assert (estimator_noise(lin, 0.1, model.mass_matrix(s[:9])) > sigma).all()


def test_loop_step_reproduces_the_harness(short, exact_run):
    sc, _ = short
    loop = SampledLoop(sc, estimator="exact")
    pts = loop.operating_points(exact_run)
    for i in (10, 120, 200):
        s_next = loop.step(int(pts.k[i]), pts.states[i], pts.noise[i])
        np.testing.assert_allclose(s_next, pts.states[i + 1], atol=1e-9)


def test_loop_linearization_matches_finite_differences(short):
    sc, _ = short
    loop = SampledLoop(sc)
    pts = loop.mean_run()
    point = loop.linearize(pts, 150)
    e1 = finite_difference_check(loop, point, 1e-4)
    e2 = finite_difference_check(loop, point, 5e-5)
    assert e1 < 2e-3
    assert e2 == pytest.approx(e1 / 2, rel=0.2)  # the remainder is second order


def test_spectral_radius_below_one_for_the_documented_gains(short):
    sc, _ = short
    loop = SampledLoop(sc)
    lin = loop.linearize_along(loop.mean_run(), n_points=4)
    rho = lin.spectral_radius
    assert rho.shape == (4,)
    assert (rho < 1.0).all(), rho
    assert rho.max() > 0.95  # the slow modes are there: not a trivially damped map


# ------------------------------------------------------------------ residual: predicted vs measured


def test_predicted_residual_agrees_with_the_measured_one(exact_run):
    comp = residual_comparison(exact_run, 0.2, DT)
    actuated = [i for i, c in enumerate(comp.channels) if c != "phi"]
    ratio = comp.ratio[actuated]
    assert ((ratio > 1 / 1.4) & (ratio < 1.4)).all(), ratio


def test_residual_of_a_pure_sinusoid_is_the_closed_form():
    T, w = 0.2, 0.3
    t = DT * np.arange(int(200 / DT))
    delta = np.sin(w * t)[:, None]
    from uvms_opt.analysis import predicted_residual

    e = predicted_residual(T, DT, t, delta)[len(t) // 2 :, 0]
    amp = np.abs(e).max()  # the samples hit the peak to cos(ωΔt/2) = 1 − 5e-6
    assert amp == pytest.approx(float(discrete_residual_gain(T, DT, w)), rel=1e-5)
    assert amp == pytest.approx(float(residual_gain(T, w)), rel=0.02)


# ------------------------------------------------------------------ report and CLI


def test_report_cli_writes_a_self_contained_html(tmp_path, capsys):
    out = tmp_path / "rep"
    argv = ["report", "all", "--scenario", "line", "--duration", "5", "--T-values", "0.2"]
    assert main([*argv, "--points", "3", "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"report.html", "report.md", "report.json"} <= names
    pngs = sorted(n for n in names if n.endswith(".png"))
    assert pngs == ["bode.png", "error_poles.png", "loop.png", "noise.png", "residual.png"]
    data = json.loads((out / "report.json").read_text())
    s = data["summary"]
    assert s["bandwidth_rad_s"]["0.2"] == pytest.approx(5.0, rel=1e-6)
    assert s["least_damping_23"] == pytest.approx(0.70710678, rel=1e-6)
    assert s["max_spectral_radius"] < 1.0
    rms = data["bandwidth"]["by_T"][0]["e_delta_rms_ekf"]["x"]
    assert rms["measured"] > 0 and rms["predicted"] > 0
    html = (out / "report.html").read_text()
    sizes = _checker().static_check(html)
    assert len(sizes) == len(pngs) and all(h > 100 and w > 100 for h, w in sizes)
    md = (out / "report.md").read_text()
    for n in pngs:
        assert f"({n})" in md


def test_damping_ratios_of_the_text_come_from_the_gains():
    from uvms_opt.analysis.sections import damping_ratios

    paper = load("line").controller.gains
    z = damping_ratios(paper)
    assert "4/(2√8) = 0.707 on the vehicle" in z["text"]
    assert "8/(2√20) = 0.894 on the joints" in z["text"]
    assert "the others stay critically damped" in z["text"]
    k1 = np.r_[np.full(6, 9.0), np.full(3, 25.0)]
    k2 = np.r_[np.full(6, 5.0), np.full(3, 10.0)]
    other = TrackingGains.make(k1, k2, np.full(6, 2.0))
    z = damping_ratios(other)
    assert z["vehicle"] == pytest.approx((5 / (2 * math.sqrt(11)),) * 2)
    assert "5/(2√11) = 0.754 on the vehicle, 10/(2√27) = 0.962 on the joints" in z["text"]
    assert "ζ = k2/(2√k1) = 0.833–1.000" in z["text"]
    assert "0.707" not in z["text"] and "0.894" not in z["text"]
    mixed = TrackingGains.make(paper.k1, paper.k2, np.r_[1.0, 2.0, 4.0, 4.0, 4.0, 4.0])
    text = damping_ratios(mixed)["text"]
    assert f"{4 / (2 * math.sqrt(8)):.3f}–{4 / (2 * math.sqrt(5)):.3f} on the vehicle" in text
    constant = TrackingGains.make(paper.k1, paper.k2, paper.k_E, "constant")
    assert "not a projector" in damping_ratios(constant)["text"]


def test_stability_report_states_the_scenarios_own_gains_and_lag():
    # ζ and the thruster lag of the text follow the scenario (they were fixed at 0.707,
    # 0.894 and 50 ms whatever the scenario)
    changes = {
        "duration": 3.0,
        "controller": {"k1": [9.0] * 6 + [25.0] * 3, "k2": [5.0] * 6 + [10.0] * 3,
                       "k_E": [2.0] * 6},
        "plant": {"time_constant": 0.08, "efficiency": 0.9},
    }  # fmt: skip
    from uvms_opt.analysis import build_report

    report = build_report("stability", load("line", changes), n_points=3)
    md = report.markdown
    assert "5/(2√11) = 0.754 on the vehicle, 10/(2√27) = 0.962 on the joints" in md
    assert "thruster lag 80 ms and efficiency 0.9 through IDC" in md
    for stale in ("0.707", "0.894", "50 ms", "SPEC"):
        assert stale not in md
    st = report.data["stability"]
    assert st["actuator"] == {"time_constant_s": 0.08, "efficiency": 0.9}
    assert st["error_dynamics"]["gain_damping_ratios"]["vehicle"] == pytest.approx(
        [5 / (2 * math.sqrt(11))] * 2
    )
    # the least damping of (23) along the path is at most the gains' end-effector ratio
    assert st["error_dynamics"]["least_damping"] <= 5 / (2 * math.sqrt(11)) + 1e-6
    loop = st["loop"]
    contracting = "every frozen loop is contracting" in md
    assert contracting == (max(loop["spectral_radius"]) < 1.0)
    above = loop["noisy_run"]["points_above_1"]
    assert (f"above 1 at {above} of {loop['noisy_run']['points']}." in md) == (above == 0)


def test_bandwidth_texts_follow_the_analysis():
    from dataclasses import replace

    from uvms_opt.analysis import bandwidth_analysis
    from uvms_opt.analysis.sections import _agreement_text, _choice_text

    bw = bandwidth_analysis(load("line", {"duration": 3.0}), [0.1])
    assert bw.residual_cost.shape == bw.noise_cost.shape == bw.T_grid.shape
    # the least total is the least sum of the two parts
    i = int(np.argmin(bw.residual_cost + bw.noise_cost))
    assert bw.T_grid[i] == pytest.approx(bw.T_best)
    quiet = replace(bw, noise_cost=np.zeros_like(bw.noise_cost))
    loud = replace(bw, noise_cost=bw.residual_cost + 1.0)
    assert "filter residual is the larger part of e_δ at every T" in _agreement_text(quiet)
    assert "sensor noise, ∝ 1/T, is the larger part of e_δ at every T" in _agreement_text(loud)
    assert "the noise hides: at the scenario's gains" in _choice_text(loud)
    if (bw.T_grid < bw.T_best).any():
        assert "filter residual is still the larger part" in _choice_text(quiet)
    assert f"the scenario has T = {bw.T:g} s" in _choice_text(bw)


def test_report_opens_in_a_headless_browser(tmp_path):
    checker = _checker()
    exe = checker.find_browser()
    if exe is None:
        pytest.skip("no Chromium installed (apt-get install chromium)")
    from uvms_opt.analysis import build_report, write_report

    report = build_report("bandwidth", load("line", {"duration": 3.0}), [0.2])
    write_report(report, tmp_path)
    images = checker.browser_check(tmp_path / "report.html", exe)
    assert len(images) == len(report.figures)
    assert all(im["complete"] and im["w"] > 100 and im["h"] > 100 for im in images)


@pytest.mark.parametrize(
    "extra, field",
    [
        (["--T-values", "0.1,abc"], "T_values"),
        (["--T-values", "-1"], "T_values"),
        (["--points", "1"], "points"),
        (["--duration", "0"], "duration"),
        (["--scenario", "nowhere"], "scenario"),
        (["--controller", "hinf_ekf"], "controller"),
    ],
)
def test_report_bad_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, extra, field):
    out = tmp_path / "never"
    assert main(["report", "stability", "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0]
    assert not out.exists()
