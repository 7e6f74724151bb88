"""The simulation harness, results, metrics and saved runs (issue 5, docs/model.md §11–12).

Runs are shared through module-scoped fixtures; wherever the full 30 s line is
not needed, a 5 s run (``duration`` override) stands in for it.
"""

import json

import numpy as np
import pytest
from scipy.optimize import brentq

from uvms_opt.exceptions import ParameterError
from uvms_opt.model.parameters import load_parameters
from uvms_opt.model.uvms import UVMSModel
from uvms_opt.sim import ideal_plant, load, metrics, plant_parameters, simulate
from uvms_opt.sim.result import SimulationResult, allocate_result
from uvms_opt.sim.storage import read_parquet, run_record, save_run

SHORT = {"duration": 5.0}
N_SHORT = 251  # 5 s at 20 ms, both ends included
IDEAL = ideal_plant()
# Absurd gains with the bounds lifted: k2·Δt = 20 makes the sampled loop unstable.
DIVERGING = {
    "duration": 5.0,
    "controller": {"k1": [1e4] * 9, "k2": [1e3] * 9},
    "plant": {"max_thrust": 1e4, "max_torque": 1e4},
}
TRACKING = ("iae_pos", "iae_ori", "energy", "work", "max_thrust", "max_torque")
WALL_CLOCK = ("wall_s", "compute_us_median", "compute_us_max")


def reproducible(m: dict) -> dict:
    """The metrics that do not depend on the wall clock."""
    return {k: v for k, v in m.items() if k not in WALL_CLOCK}


@pytest.fixture(scope="module")
def short_run() -> SimulationResult:
    return simulate(load("line", SHORT))


@pytest.fixture(scope="module")
def line_run() -> SimulationResult:
    return simulate(load("line"))


@pytest.fixture(scope="module")
def ideal_run() -> SimulationResult:
    return simulate(load("line", IDEAL))


# --- reproducibility ------------------------------------------------------------------


def test_same_seed_same_run(short_run):
    again = simulate(load("line", SHORT))
    assert again.ok and short_run.ok
    assert reproducible(metrics(again)) == reproducible(metrics(short_run))
    np.testing.assert_array_equal(again.measurement, short_run.measurement)
    np.testing.assert_array_equal(again.xi, short_run.xi)


def test_other_seed_changes_the_noise_driven_metrics(short_run):
    sc = load("line", {**SHORT, "seed": load("line").seed + 1})
    other = simulate(sc)
    assert other.ok
    # the plan does not see the measurements; the noise, and all that follows it, differ
    np.testing.assert_array_equal(other.xi_d, short_run.xi_d)
    assert not np.array_equal(other.measurement, short_run.measurement)
    a, b = metrics(short_run), metrics(other)
    for key in ("iae_pos", "iae_ori", "energy", "work"):
        assert a[key] != b[key], key


def test_random_uncertainty_draws_from_the_seed():
    nominal = load_parameters()
    cfg = load("line", {"plant": {"uncertainty_mode": "random"}}).plant
    xi0, _ = UVMSModel(nominal).initial_state()

    def mass_matrix(seed: int) -> np.ndarray:
        return UVMSModel(plant_parameters(nominal, cfg, np.random.default_rng(seed))).mass_matrix(
            xi0
        )

    np.testing.assert_array_equal(mass_matrix(7), mass_matrix(7))
    assert not np.array_equal(mass_matrix(7), mass_matrix(8))
    p = plant_parameters(nominal, cfg, np.random.default_rng(7))
    assert p.vehicle.mass / nominal.vehicle.mass == pytest.approx(1.0 + 0.1 * np.sign(
        p.vehicle.mass - nominal.vehicle.mass
    ))  # fmt: skip
    # the "plus" mode draws nothing from the run's generator
    rng = np.random.default_rng(7)
    plant_parameters(nominal, load("line").plant, rng)
    assert rng.random() == np.random.default_rng(7).random()


def test_random_uncertainty_run_is_reproducible(short_run):
    sc = load("line", {**SHORT, "plant": {"uncertainty_mode": "random"}})
    a, b = simulate(sc), simulate(sc)
    assert a.ok and b.ok
    assert reproducible(metrics(a)) == reproducible(metrics(b))
    assert metrics(a)["iae_pos"] != metrics(short_run)["iae_pos"]  # not the "plus" plant


# --- the plant's step (docs/model.md §11) ----------------------------------------------


def test_halving_the_plant_step_changes_no_metric_by_1_percent(line_run):
    substeps = line_run.config["scenario"]["plant"]["substeps"]
    fine = simulate(load("line", {"plant": {"substeps": 2 * substeps}}))
    assert line_run.ok and fine.ok
    a, b = metrics(line_run), metrics(fine)
    for key in (*TRACKING, "max_thrust_demand", "max_torque_demand"):
        assert b[key] == pytest.approx(a[key], rel=0.01), key
    # time_at_bound counts control periods with an actuator at a bound: a discrete
    # quantity (a multiple of Δt), so a relative tolerance is meaningless near a few
    # periods; allow one period either way.
    assert abs(b["time_at_bound"] - a["time_at_bound"]) <= 0.02 + 1e-12


# --- the ideal plant ------------------------------------------------------------------


def test_ideal_plant_error_comes_from_the_unactuated_roll(ideal_run, model):
    """With the plant equal to the nominal model and exact measurements, the estimator,
    the IDC and the fuzzy term have nothing to do; what is left is the roll the
    plant must take, which the roll-free plan (docs/model.md §8) does not know about."""
    r = ideal_run
    assert r.ok
    assert np.abs(r.delta_true).max() < 1e-9  # true plant == nominal model
    assert np.abs(r.xi_hat - r.xi).max() < 1e-9  # EKF exact with exact measurements
    assert np.abs(r.delta_hat).max() < 1e-3 and np.abs(r.u_c - r.u).max() < 1e-4
    assert not r.saturated.any()
    # the plan itself reaches the reference and keeps roll at 0
    p_plan = model.forward_kinematics(r.xi_d[-1])[:3, 3]
    assert np.linalg.norm(p_plan - r.ee_reference[-1]) < 1e-4
    assert np.abs(r.xi_d[:, 3]).max() < 1e-5
    # at rest, the plant's roll is the static equilibrium of the planned configuration:
    # the arm's weight moment (arm swung sideways by q1) against the restoring moment
    xd = r.xi_d[-1]

    def roll_moment(phi: float) -> float:
        return model.restoring_forces(np.r_[xd[:3], phi, xd[4:]])[3]

    phi_eq = brentq(roll_moment, -0.3, 0.3)
    assert abs(phi_eq) > np.radians(0.5)
    assert r.xi[-1, 3] == pytest.approx(phi_eq, abs=np.radians(0.1))
    # that roll alone, with the plan's other coordinates, moves the end-effector more
    # than the closed loop's error
    xr = xd.copy()
    xr[3] = r.xi[-1, 3]
    shift = np.linalg.norm(model.forward_kinematics(xr)[:3, 3] - r.ee_reference[-1])
    assert metrics(r)["max_ee_error_position"] < shift < 0.02


@pytest.mark.parametrize("scenario", ["line", "circle"])
def test_ideal_plant_tracks_within_1mm(scenario):
    """With the end-effector position given priority through the underactuated
    dynamics (``controller.ee_law = "priority"``), proposed_c1 keeps the
    end-effector within 1 mm of its path although the plant rolls as the test
    above says (the law as printed leaves that roll's 10.9 mm; docs/model.md §9)."""
    r = simulate(load(scenario, ideal_plant({"controller": {"ee_law": "priority"}})))
    assert r.ok and r.method == "proposed_c1"
    assert metrics(r)["max_ee_error_position"] < 1e-3
    assert np.abs(r.xi[:, 3]).max() > np.radians(0.5)  # the roll is there all the same
    assert np.abs(r.u[:, 3]).max() < 1e-6  # and the law asks nothing of it


def test_sensor_offsets_move_the_true_end_effector_by_their_kinematic_bias(model):
    """The sensors' constant offsets (docs/model.md §11's means) cannot be observed: the EKF's
    estimate is the true state plus the offsets, the controller puts the *estimated*
    end-effector on the path, and the true one sits at minus the offsets' bias through
    the forward kinematics, ``p_E(ξ + mean) − p_E(ξ)`` — 20–22 mm along the whole line,
    whatever the configuration (docs/results.md, "Energy", the bound)."""
    offsets = {"position_mean": 0.01, "attitude_mean_deg": 0.5, "joint_mean_deg": 0.05}
    scenario = load("line", ideal_plant({"controller": {"ee_law": "priority"},
                                         "sensors": offsets}))  # fmt: skip
    r = simulate(scenario)
    assert r.ok
    mean = scenario.sensors.noise.mean
    np.testing.assert_allclose(r.xi_hat - r.xi, np.broadcast_to(mean, r.xi.shape), atol=1e-4)
    bias = np.array([model.end_effector_pose(x + mean)[1] - model.end_effector_pose(x)[1]
                     for x in r.xi])  # fmt: skip
    size = np.linalg.norm(bias, axis=1)
    assert size.min() > 0.02 and size.max() < 0.023
    late = r.time > 2.0
    miss = np.linalg.norm(r.ee_position - r.ee_reference + bias, axis=1)[late]
    assert miss.max() < 3e-3  # against ≥ 20 mm of error, and 0.18 mm without the offsets


def test_priority_law_with_the_online_hqp_planner():
    r = simulate(
        load("line", ideal_plant({"duration": 5.0, "controller": {"ee_law": "priority"}})),
        planner="hqp", allocator="qp",
    )  # fmt: skip
    assert r.ok and r.method == "proposed_hqp_qp"
    assert metrics(r)["max_ee_error_position"] < 1e-3


# --- divergence -----------------------------------------------------------------------


def test_divergence_truncates_and_says_why():
    r = simulate(load("line", DIVERGING))
    assert r.status == "diverged" and not r.ok
    assert r.message.startswith("at t = ") and "||zeta||" in r.message
    n = r.time.shape[0]
    assert 1 <= n < N_SHORT
    for name, v in vars(r).items():
        if isinstance(v, np.ndarray):
            assert v.shape[0] == n, name
    assert np.isfinite(r.time).all() and np.isfinite(r.xi).all()
    rec = run_record(r)
    assert rec["status"] == "diverged" and rec["message"] == r.message
    assert rec["metrics"]["sim_s"] == pytest.approx(r.time[-1])


def test_divergence_in_the_first_period_still_has_metrics(tmp_path):
    """A run cut after one sample (the first period ran away) must still be saved."""
    sc = load("line", {**DIVERGING, "sensors": {"joint_mean_deg": 10.0}})
    r = simulate(sc)
    assert r.status == "diverged" and r.time.shape == (1,)
    m = metrics(r)
    assert m["iae_pos"] == m["energy"] == m["sim_s"] == 0.0
    pq, js = save_run(r, tmp_path)
    assert json.loads(js.read_text())["status"] == "diverged"
    assert read_parquet(pq)["t"].shape == (1,)


def test_unknown_components_are_named():
    sc = load("line", SHORT)
    for kw, field in (
        ({"planner": "c3"}, "planner"),
        ({"controller": "lqr"}, "controller"),
        ({"estimator": "ukf"}, "estimator"),
        ({"allocator": "qp9"}, "allocator"),
    ):
        with pytest.raises(ParameterError) as info:
            simulate(sc, **kw)
        assert info.value.field == field


# --- scenario -------------------------------------------------------------------------


def test_scenario_duration_and_validation():
    assert load("line").duration is None
    assert load("line", SHORT).duration == 5.0
    for changes, field in (
        ({"plant": {"uncertainty": 5}}, "plant.uncertainty"),
        ({"plant": {"substeps": 2.5}}, "plant.substeps"),
        ({"plant": {"current": "gulf"}}, "plant.current"),
        ({"sensors": {"dropout": 1.0}}, "sensors.dropout"),
        ({"seed": -1}, "seed"),
        ({"duration": -1.0}, "duration"),
    ):
        with pytest.raises(ParameterError) as info:
            load("line", changes)
        assert info.value.field == field


# --- the result -----------------------------------------------------------------------


def test_result_is_preallocated():
    r = allocate_result("m", "s", 7, 9, 8)
    assert r.time.shape == (7,) and r.xi.shape == (7, 9) and r.e_E.shape == (7, 6)
    assert r.f_delivered.shape == (7, 8) and r.saturated.shape == (7, 8)
    assert r.saturated.dtype == bool and not r.saturated.any()
    assert np.isnan(r.xi).all() and np.isnan(r.compute_time).all()
    assert r.allocation_status.dtype == object


def test_run_fills_every_sample(short_run):
    r = short_run
    assert r.method == "proposed_c1" and r.scenario == "line" and r.ok and r.message == ""
    np.testing.assert_allclose(r.time, 0.02 * np.arange(N_SHORT), atol=1e-9)
    for name, v in vars(r).items():
        if isinstance(v, np.ndarray):
            assert v.shape[0] == N_SHORT, name
            if v.dtype == float:
                assert np.isfinite(v).all(), name  # no dropout: nothing left NaN
            elif v.dtype == object:
                assert all(isinstance(s, str) and s for s in v), name
    assert set(r.allocation_status) <= {"ok", "saturated"}
    assert r.wall_time > 0.0
    assert r.config["components"] == {
        "planner": "c1", "controller": "proposed", "allocator": "pinv", "estimator": "ekf",
    }  # fmt: skip


def test_dropout_leaves_the_lost_measurements_nan():
    r = simulate(load("line", {"duration": 2.0, "sensors": {"dropout": 0.5}}))
    assert r.ok
    lost = np.isnan(r.measurement).all(axis=1)
    assert not lost[0] and 0.2 < lost.mean() < 0.8
    assert not np.isnan(r.measurement[~lost]).any()
    assert np.isfinite(r.xi_hat).all()


def test_columns_are_named(short_run):
    cols = short_run.columns()
    assert len(cols) == 176
    names = list(cols)
    assert names[0] == "t"
    for name in (
        "xi.x", "xi.phi", "xi.q3", "zeta.u", "zeta.q3_dot", "xi_hat.psi", "measurement.q1",
        "xi_d.z", "zeta_d.r", "e.theta", "u.q2", "u_c.x", "delta_hat.z", "delta_true.q3",
        "tau_applied.psi", "tau_delivered.x", "f_command.T1", "f_demand.T5",
        "f_delivered.tau_m3", "saturated.tau_m1", "e_E.rz", "ee_position.z",
        "ee_reference.x", "ee_error_position", "ee_error_orientation",
        "allocation_status", "planner_status", "compute_time",
    ):  # fmt: skip
        assert name in cols, name
    for name, v in cols.items():
        assert v.shape == (N_SHORT,), name
    np.testing.assert_array_equal(cols["xi.q2"], short_run.xi[:, 7])
    np.testing.assert_array_equal(cols["f_delivered.tau_m1"], short_run.f_delivered[:, 5])


# --- saved runs -----------------------------------------------------------------------


def test_parquet_round_trip(short_run, tmp_path):
    pq, js = save_run(short_run, tmp_path / "out")
    assert pq.name == "line_proposed_c1.parquet" and js.name == "line_proposed_c1.json"
    back = read_parquet(pq)
    cols = short_run.columns()
    assert list(back) == list(cols)
    for name, v in cols.items():
        if v.dtype == object:
            assert back[name].astype(str).tolist() == v.astype(str).tolist(), name
        else:
            np.testing.assert_array_equal(back[name], v, err_msg=name)


def test_json_record(short_run, tmp_path):
    _, js = save_run(short_run, tmp_path)
    rec = json.loads(js.read_text())
    assert rec["method"] == "proposed_c1" and rec["status"] == "ok"
    assert rec["metrics"] == metrics(short_run) | {"wall_s": rec["metrics"]["wall_s"]}
    assert set(rec["units"]) == set(rec["metrics"])
    assert rec["seed"] == load("line").seed
    table = rec["scenario"]
    assert table["name"] == "line" and table["duration"] == 5.0 and table["seed"] == rec["seed"]
    assert table == json.loads(json.dumps(short_run.config["scenario"]))
    for key in ("trajectory", "planner", "controller", "estimator", "plant", "sensors"):
        assert isinstance(table[key], dict), key
    assert rec["components"] == short_run.config["components"]
    for pkg in ("python", "uvms-opt", "numpy", "numba", "pyarrow"):
        assert rec["versions"][pkg] and rec["versions"][pkg] != "not installed", pkg
    assert sum(rec["allocation_status"].values()) == N_SHORT


def test_repeat_from_the_saved_json(tmp_path):
    sc = load("line", {**SHORT, "seed": 11, "plant": {"uncertainty_mode": "random"}})
    first = simulate(sc, controller="idc")
    _, js = save_run(first, tmp_path)
    rec = json.loads(js.read_text())
    again = simulate(load(js), **rec["components"])
    assert again.method == "idc_c1"
    assert reproducible(metrics(again)) == reproducible(rec["metrics"])


# --- metrics (docs/model.md §12) on a hand-made result --------------------------------


def _hand_made(n: int = 101, dt: float = 0.01) -> SimulationResult:
    r = allocate_result("m", "s", n, 9, 8)
    r.time = dt * np.arange(n)
    r.ee_error_position[:] = 0.02
    r.ee_error_orientation[:] = 0.1
    r.f_delivered[:] = [1.0, -2.0, 3.0, -4.0, 5.0, 0.5, -1.5, 2.0]
    r.f_demand[:] = [10.0, -70.0, 3.0, -4.0, 5.0, 0.5, -3.5, 2.0]
    r.tau_delivered[:] = [1.0, -2.0, 0.0, 0.0, 3.0, -1.0, 0.5, -1.5, 2.0]
    r.zeta[:] = [0.5, 0.5, -1.0, 2.0, -1.0, 1.0, -2.0, 1.0, 0.25]
    r.saturated[10:20, 1] = True
    r.saturated[15:25, 6] = True  # overlapping: counted once
    r.compute_time[:] = 1e-4
    r.wall_time = 3.0
    return r


def test_metrics_formulas():
    r = _hand_made()
    duration = 1.0
    m = metrics(r)
    assert m["iae_pos"] == pytest.approx(0.02 * duration)
    assert m["iae_ori"] == pytest.approx(0.1 * duration)
    assert m["energy"] == pytest.approx((1 + 4 + 9 + 16 + 25 + 0.25 + 2.25 + 4) * duration)
    assert m["work"] == pytest.approx((0.5 + 1 + 0 + 0 + 3 + 1 + 1 + 1.5 + 0.5) * duration)
    assert m["max_thrust"] == 5.0 and m["max_torque"] == 2.0
    assert m["max_thrust_demand"] == 70.0 and m["max_torque_demand"] == 3.5
    assert m["time_at_bound"] == pytest.approx(15 * 0.01)
    assert m["max_ee_error_position"] == m["final_ee_error_position"] == 0.02
    assert m["compute_us_median"] == pytest.approx(100.0)
    assert m["compute_us_max"] == pytest.approx(100.0)
    assert m["sim_s"] == pytest.approx(duration) and m["wall_s"] == 3.0


def test_metrics_integrate_trapezoidally():
    r = _hand_made()
    r.ee_error_position = r.time.copy()  # e(t) = t: the trapezoid is exact, T²/2
    r.ee_error_orientation = 2.0 * r.time
    r.f_delivered[:] = 0.0
    r.f_delivered[:, 0] = np.sqrt(r.time)  # F² = t
    m = metrics(r)
    assert m["iae_pos"] == pytest.approx(0.5)
    assert m["iae_ori"] == pytest.approx(1.0)
    assert m["energy"] == pytest.approx(0.5)
    assert m["max_ee_error_position"] == pytest.approx(1.0)
    assert m["final_ee_error_position"] == pytest.approx(1.0)


def test_metrics_of_one_or_no_sample():
    r = _hand_made(n=1)
    m = metrics(r)
    assert m["iae_pos"] == m["energy"] == m["work"] == m["time_at_bound"] == m["sim_s"] == 0.0
    assert m["max_thrust"] == 5.0
    with pytest.raises(ValueError):
        metrics(_hand_made(n=0))


# --- the constraint-aware scenarios (issue 6) ------------------------------------------


@pytest.mark.parametrize("name", ["tight", "fault"])
def test_qp_allocation_never_commands_outside_the_bounds(name):
    sc = load(name, {"duration": 15.0})
    res = simulate(sc, "c1", "proposed", "qp")
    assert res.ok
    upper = np.array([sc.plant.max_thrust] * 5 + [sc.plant.max_torque] * 3)
    assert np.all(np.abs(res.f_command) <= upper)
    if sc.plant.fault is not None:  # the failed actuator is commanded at its stuck value
        f = sc.plant.fault
        after = res.time >= f.start
        assert after.any()
        np.testing.assert_array_equal(res.f_command[after, f.actuator], f.value)
    assert set(res.allocation_status) <= {"ok", "saturated"}


def test_fault_aware_allocation_tracks_better_after_the_fault():
    sc = load("fault", {"duration": 20.0})
    pinv = metrics(simulate(sc, "c1", "proposed", "pinv"))
    qp = metrics(simulate(sc, "c1", "proposed", "qp"))
    assert qp["iae_pos"] < 0.5 * pinv["iae_pos"]


def test_an_unknown_scenario_key_is_named():
    from uvms_opt.exceptions import ParameterError

    with pytest.raises(ParameterError, match=r"plant\.max_thurst: unknown key; expected one of"):
        load("line", {"plant": {"max_thurst": 5.0}})
    with pytest.raises(ParameterError, match=r"estimator\.hinf_ekf\.T_d: unknown key"):
        load("line", {"estimator": {"hinf_ekf": {"T_d": 5.0}}})
