import copy
import math
import tomllib
from importlib import resources

import numpy as np
import pytest

import uvms_opt
from uvms_opt.exceptions import ConfigError, ParameterError
from uvms_opt.model.parameters import parameters_from_dict


@pytest.fixture(scope="module")
def raw():
    text = resources.files("uvms_opt").joinpath("data/paper_uvms.toml").read_text()
    return tomllib.loads(text)


def test_paper_values_loaded():
    p = uvms_opt.load_parameters()
    assert p.vehicle.mass == 78.2
    assert p.vehicle.drag.Y_vv == -234.6  # docs/model.md §2: the printed -2346 read
    np.testing.assert_allclose(p.vehicle.r_g, [0, 0, 0.02])
    assert p.manipulator.n_joints == 3
    assert p.manipulator.joints[1].alpha == pytest.approx(math.pi / 2)
    np.testing.assert_allclose(np.degrees(p.manipulator.initial_q), [0, -60, -30])
    assert p.payload.mass == 0.0


@pytest.mark.parametrize(
    ("path", "value", "field"),
    [
        (("vehicle", "mass"), -1.0, "vehicle.mass"),
        (("vehicle", "mass"), float("nan"), "vehicle.mass"),
        (("vehicle", "inertia"), [0.69, -1.0, 16.82], "vehicle.inertia"),
        (("vehicle", "inertia"), [0.1, 16.82, 0.1], "vehicle.inertia"),  # not a rigid body
        (("vehicle", "added_mass", "Y_vdot"), 90.8, "vehicle.added_mass"),  # M_A not PSD
        (("thrusters", "efficiency"), 1.5, "thrusters.efficiency"),
        (("environment", "rho"), 0.0, "environment.rho"),
        (("manipulator", "strips"), 0, "manipulator.strips"),
        (("manipulator", "initial_q_deg"), [0.0, -60.0], "manipulator.initial_q_deg"),
        (("manipulator", "initial_q_deg"), [0.0, 60.0, 0.0], "manipulator.initial_q_deg[1]"),
        (("vehicle", "drag", "X_uu"), "a lot", "vehicle.drag.X_uu"),
    ],
)
def test_bad_value_names_the_field(raw, path, value, field):
    d = copy.deepcopy(raw)
    node = d
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    with pytest.raises(ParameterError) as info:
        parameters_from_dict(d)
    assert info.value.field.startswith(field)
    assert str(info.value).startswith(field)


def test_missing_field_is_named(raw):
    d = copy.deepcopy(raw)
    del d["vehicle"]["lift"]["N_ur"]
    with pytest.raises(ParameterError, match=r"vehicle\.lift\.N_ur: missing field"):
        parameters_from_dict(d)


def test_bad_link_mass_is_named(raw):
    d = copy.deepcopy(raw)
    d["manipulator"]["links"][2]["mass"] = 0.0
    with pytest.raises(ParameterError, match=r"manipulator\.links\[2\]\.mass"):
        parameters_from_dict(d)


def test_unreadable_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError):
        uvms_opt.load_parameters(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[vehicle\nmass = 1")
    with pytest.raises(ConfigError, match="invalid TOML"):
        uvms_opt.load_parameters(bad)


def test_perturbed_changes_inertia_and_hydrodynamics_only():
    p = uvms_opt.load_parameters()
    q = p.perturbed(0.1)
    assert q.vehicle.mass == pytest.approx(1.1 * p.vehicle.mass)
    assert q.vehicle.drag.Y_vv == pytest.approx(1.1 * p.vehicle.drag.Y_vv)
    assert q.vehicle.lift.M_uq == pytest.approx(1.1 * p.vehicle.lift.M_uq)
    assert q.vehicle.added_mass.M_qdot == pytest.approx(1.1 * p.vehicle.added_mass.M_qdot)
    assert q.manipulator.links[0].mass == pytest.approx(1.1 * p.manipulator.links[0].mass)
    assert q.vehicle.weight == p.vehicle.weight
    assert q.vehicle.buoyancy == p.vehicle.buoyancy
    assert q.total_weight == p.total_weight


def test_perturbed_random_mode_is_seeded():
    p = uvms_opt.load_parameters()
    a = p.perturbed(0.1, np.random.default_rng(7))
    b = p.perturbed(0.1, np.random.default_rng(7))
    assert a.vehicle.drag == b.vehicle.drag
    ratios = np.array(
        [
            a.vehicle.drag.X_uu / p.vehicle.drag.X_uu,
            a.vehicle.drag.Y_vv / p.vehicle.drag.Y_vv,
            a.vehicle.drag.Z_ww / p.vehicle.drag.Z_ww,
            a.vehicle.drag.M_qq / p.vehicle.drag.M_qq,
            a.vehicle.drag.N_rr / p.vehicle.drag.N_rr,
        ]
    )
    np.testing.assert_allclose(np.abs(ratios - 1.0), 0.1)


def test_payload_validation():
    p = uvms_opt.load_parameters()
    with pytest.raises(ParameterError, match=r"payload\.mass"):
        p.with_payload(-1.0, 9.81)
    assert p.with_payload(1.0, 9.81).total_weight == pytest.approx(p.total_weight + 9.81)
