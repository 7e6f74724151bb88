"""Tests of uvms_opt.model.coordinates: labels sized by the joint count."""

from __future__ import annotations

import pytest

from uvms_opt.exceptions import ParameterError
from uvms_opt.model import actuator_names, coordinate_names, load_model, velocity_names


def test_the_papers_labels() -> None:
    model = load_model()
    n = model.n_joints
    assert coordinate_names(n) == ("x", "y", "z", "phi", "theta", "psi", "q1", "q2", "q3")
    assert velocity_names(n) == ("u", "v", "w", "p", "q", "r", "q1_dot", "q2_dot", "q3_dot")
    assert actuator_names(model.thrusters.n_thrusters, n) == (
        "T1", "T2", "T3", "T4", "T5", "tau_m1", "tau_m2", "tau_m3",
    )  # fmt: skip
    assert len(coordinate_names(n)) == model.n_dof


@pytest.mark.parametrize("n", [0, 1, 2, 7])
def test_labels_follow_the_joint_count(n: int) -> None:
    coords, vels = coordinate_names(n), velocity_names(n)
    assert len(coords) == len(vels) == 6 + n and len(set(coords)) == 6 + n
    assert coords[6:] == tuple(f"q{k}" for k in range(1, n + 1))
    assert vels[6:] == tuple(f"q{k}_dot" for k in range(1, n + 1))
    assert actuator_names(5, n)[5:] == tuple(f"tau_m{k}" for k in range(1, n + 1))


@pytest.mark.parametrize("bad", [-1, 2.0, True, "3"])
def test_bad_counts_are_named(bad: object) -> None:
    with pytest.raises(ParameterError, match="n_joints"):
        coordinate_names(bad)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="n_thrusters"):
        actuator_names(bad, 3)  # type: ignore[arg-type]
