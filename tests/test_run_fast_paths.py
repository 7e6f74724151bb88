"""The loop's compiled paths give the numbers of the Python steps they replace, bit for bit.

Each part keeps its Python step for inputs the compiled path does not take
(lists, numpy scalars for t, ...): those calls are the reference here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uvms_opt.control.base import Reference
from uvms_opt.estimation.base import StateEstimate
from uvms_opt.model.rotations import rotation_log
from uvms_opt.sim import build_method, components, load


@pytest.fixture(scope="module")
def line_run():
    method = build_method(load("line"), "c1", "proposed", "pinv")
    return method, method.run()


def _reference(method, k, listed=False):
    plan, s = method.source.plan, method.samples
    position = s.position[k].tolist() if listed else s.position[k]
    return Reference(plan.xi[k], plan.zeta[k], plan.zeta_dot[k], position, s.rotation[k],
                     s.velocity[k], s.acceleration[k])  # fmt: skip


def test_truth_after_the_loop_equals_the_per_period_evaluation(line_run):
    method, res = line_run
    plant_model, current, nominal = method.plant.model, method.plant.current, method.model
    for k in (0, 1, 250, 777, len(res.time) - 1):
        t = float(res.time[k])
        xi, zeta = res.xi[k], res.zeta[k]
        zeta_dot = plant_model.forward_dynamics(
            xi, zeta, plant_model.thrusters.B @ res.f_delivered[k], current.velocity(t),
            current.acceleration(t),
        )  # fmt: skip
        tau_prev = res.tau_applied[k - 1] if k > 0 else np.zeros(nominal.n_dof)
        delta = nominal.inverse_dynamics(xi, zeta, zeta_dot) - tau_prev
        rot_e, pos_e = plant_model.end_effector_pose(xi)
        ref_rot = method.samples.rotation[k]
        assert np.array_equal(res.delta_true[k], delta)
        assert np.array_equal(res.ee_position[k], pos_e)
        assert res.ee_error_position[k] == math.dist(pos_e, method.samples.position[k])
        assert res.ee_error_orientation[k] == math.hypot(*rotation_log(ref_rot.T @ rot_e))


def test_current_samples_equal_velocity_and_acceleration(line_run):
    method, res = line_run
    current = method.plant.current
    v, a = current.samples(res.time)
    for k in (0, 3, 1000):
        t = float(res.time[k])
        assert np.array_equal(v[k], current.velocity(t))
        assert np.array_equal(a[k], current.acceleration(t))


def test_ekf_step_in_one_kernel_equals_predict_then_correct(line_run):
    _, res = line_run
    fresh = build_method(load("line"), "c1", "proposed", "pinv")
    a, b = fresh.estimator, build_method(load("line"), "c1", "proposed", "pinv").estimator
    for k in range(1, 40):
        z = res.measurement[k] if k % 7 and np.isfinite(res.measurement[k]).all() else None
        tau = res.tau_applied[k - 1]
        fast = a.step(z, tau)  # compiled: float arrays
        slow = b.step(None if z is None else z.tolist(), tau.tolist())  # predict, correct
        assert np.array_equal(fast.xi, slow.xi) and np.array_equal(fast.zeta, slow.zeta)
        assert np.array_equal(fast.covariance, slow.covariance)
        assert np.array_equal(fast.disturbance, slow.disturbance)
        assert fast.corrected == slow.corrected == (z is not None)


@pytest.mark.parametrize("controller", ["proposed", "idc", "hinf_ekf"])
def test_compiled_law_equals_the_python_step(line_run, controller):
    method, res = line_run
    fast = build_method(load("line"), "c1", controller, "pinv").controller
    slow = build_method(load("line"), "c1", controller, "pinv").controller
    tau_prev = np.zeros(method.model.n_dof)
    for k in range(0, 30):
        d = res.delta_hat[k] if controller == "hinf_ekf" else None
        est = StateEstimate(res.xi_hat[k], res.zeta_hat[k], disturbance=d)
        a = fast.compute(0.02 * k, est, _reference(method, k), tau_prev)
        b = slow.compute(0.02 * k, est, _reference(method, k, listed=True), tau_prev)
        for name in ("u_c", "u", "delta_hat", "u_fuzzy", "e", "e_dot", "e_E"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), (k, name)
        tau_prev = res.tau_applied[k]


def test_compiled_allocation_equals_the_python_step(line_run):
    _, res = line_run
    alloc = build_method(load("line"), "c1", "proposed", "pinv").allocator
    u_c = np.vstack([res.u_c[::50], 1e3 * res.u_c[1:3]])  # some saturate
    for u in u_c:
        a = alloc.allocate(u, 1.0)  # compiled
        b = alloc.allocate(u, np.float64(1.0))  # the Python steps
        for name in ("f_td", "tau", "residual", "saturated"):
            assert np.array_equal(getattr(a, name), getattr(b, name))
        assert a.status == b.status
    assert alloc.allocate(np.full(9, np.nan), 1.0).status.startswith("invalid input")


def test_plant_step_in_one_kernel_equals_integrate_period(line_run):
    method, res = line_run
    a, b = method.new_plant(), method.new_plant()
    for k in range(20):
        a.step(0.02 * k, res.f_command[k])  # compiled
        b.step(0.02 * k, res.f_command[k].tolist())  # integrate_period
        assert np.array_equal(a.xi, b.xi) and np.array_equal(a.zeta, b.zeta)
        assert np.array_equal(a.f_td, b.f_td)


def test_kept_plans_give_the_same_run_and_change_with_the_planner():
    build_method(load("line", {"seed": 5}), "c1", "proposed", "pinv")  # the warm-up, if any
    components._PLANS.clear()
    cold = build_method(load("line", {"seed": 5}), "c1", "proposed", "pinv").run()
    assert len(components._PLANS) == 1
    warm = build_method(load("line", {"seed": 5}), "c1", "proposed", "pinv").run()
    for name in ("xi", "xi_d", "u_c", "f_delivered", "ee_error_position"):
        assert np.array_equal(getattr(cold, name), getattr(warm, name))
    assert len(components._PLANS) == 1  # another draw of the sensors: the same plan
    build_method(load("line", {"seed": 6}), "c1", "proposed", "pinv")
    assert len(components._PLANS) == 1
    other = load("line", {"planner": {"K_f": 2.0}})
    build_method(other, "c1", "proposed", "pinv")
    assert len(components._PLANS) == 2  # other planner settings: planned again


def test_kept_trajopt_plans_key_on_its_settings_and_declared_payload():
    path = "docs/data/trajopt_line4s.toml"
    components._PLANS.clear()
    cold = build_method(load(path, {"seed": 5}), "trajopt", "proposed", "pinv")
    kept = len(components._PLANS)  # the trajopt plan (and the method's warm-up's, if any)
    warm = build_method(load(path, {"seed": 6}), "trajopt", "proposed", "pinv")
    assert len(components._PLANS) == kept  # another draw of the sensors: the same plan
    a, b = cold.source.plan, warm.source.plan
    assert a is not b and type(a) is type(b)
    for name in ("xi", "zeta", "zeta_dot"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert a.status == b.status
    declared = {"planner": {"trajopt": {"payload_mass": 0.5, "payload_net_weight": 4.9}}}
    build_method(load(path, declared), "trajopt", "proposed", "pinv")
    assert len(components._PLANS) == kept + 1  # another declared payload: planned again
