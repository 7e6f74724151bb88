"""The scenario keys a campaign's draws set: per-group model error, the varied current, offsets."""

from __future__ import annotations

import numpy as np
import pytest

from uvms_opt.exceptions import ParameterError
from uvms_opt.model.currents import SinusoidalCurrent, paper_current, varied_paper_current
from uvms_opt.model.integration import integrate_period
from uvms_opt.sim import load, nominal_model
from uvms_opt.sim.plant import plant_current, plant_parameters


def test_new_keys_are_validated_with_one_line_errors() -> None:
    cases = [
        ({"plant": {"uncertainty_groups": {"drag": 0.1}}}, "plant.uncertainty_groups"),
        ({"plant": {"uncertainty_mode": "group", "uncertainty_groups": {"hull": 0.1}}},
         "plant.uncertainty_groups.hull"),
        ({"plant": {"uncertainty_mode": "group", "uncertainty_groups": {"drag": 0.7}}},
         "plant.uncertainty_groups.drag"),
        ({"plant": {"current": "none", "current_scale": 2.0}}, "plant.current_scale"),
        ({"plant": {"current_phase_deg": [0.0, 1.0]}}, "plant.current_phase_deg"),
        ({"sensors": {"position_mean": [0.01, 0.01, 2.0]}}, "sensors.position_mean[2]"),
        ({"sensors": {"joint_mean_deg": [0.05, 0.05]}}, "sensors.joint_mean_deg"),
    ]  # fmt: skip
    for changes, field in cases:
        with pytest.raises(ParameterError) as info:
            load("line", changes)
        assert info.value.field.removeprefix("scenario.") == field, str(info.value)
        assert "\n" not in str(info.value)


def test_group_errors_scale_their_group_only() -> None:
    groups = {"drag": -0.2, "link_mass": 0.3}
    sc = load("line", {"plant": {"uncertainty_mode": "group", "uncertainty_groups": groups}})
    nominal = sc.parameters
    p = plant_parameters(nominal, sc.plant, np.random.default_rng(0))
    assert p.vehicle.drag.X_uu == pytest.approx(0.8 * nominal.vehicle.drag.X_uu, rel=1e-15)
    assert p.manipulator.links[0].mass == pytest.approx(1.3 * nominal.manipulator.links[0].mass)
    # a group not named takes +uncertainty (0.1 in the line)
    assert p.vehicle.mass == pytest.approx(1.1 * nominal.vehicle.mass, rel=1e-15)


def test_vector_offsets_and_the_default_current_are_the_shipped_ones() -> None:
    a = load("line")
    b = load("line", {"sensors": {"position_mean": [0.01] * 3, "joint_mean_deg": [0.05] * 3}})
    assert np.array_equal(a.sensors.noise.mean, b.sensors.noise.mean)
    shipped = plant_current(a.plant).coefficients()
    assert shipped.tobytes() == paper_current().coefficients().tobytes()
    c = load("line", {"sensors": {"position_mean": [0.01, -0.01, 0.01]}})
    assert c.sensors.noise.mean[1] == -0.01


def test_the_varied_current_is_integrated_by_the_kernel_as_in_python() -> None:
    cur = varied_paper_current(1.5, (30.0, -60.0, 90.0), 45.0)
    assert cur.coefficients().shape == (4, 3)
    v = cur.velocity(0.0)
    assert v[0] == pytest.approx(1.5 * (0.15 * np.cos(np.pi / 4) + 0.1 * np.cos(np.pi / 6)))
    assert v[1] == pytest.approx(1.5 * (0.15 * np.sin(np.pi / 4) + 0.05 * np.cos(-np.pi / 3)))

    class Opaque(SinusoidalCurrent):  # the same current without coefficients: the Python path
        def coefficients(self) -> None:  # type: ignore[override]
            return None

    slow = Opaque(cur.mean, cur.amplitude, cur.omega, cur.phase)
    m = nominal_model(load("line"))
    xi, zeta = m.initial_state()
    f = np.array([5.0, 5.0, 3.0, 3.0, 1.0, 0.1, 1.0, 0.5])
    fast_r = integrate_period(m, 3.0, xi, zeta, np.zeros(5), f, 0.02, 2, cur)
    slow_r = integrate_period(m, 3.0, xi, zeta, np.zeros(5), f, 0.02, 2, slow)
    np.testing.assert_allclose(fast_r.zeta, slow_r.zeta, rtol=1e-12, atol=1e-14)
