"""A user's ``[trajectory]`` kind: the registry reads the common keys, wraps a builder's errors.

Also the one-line errors of the library's kinds that blamed the wrong thing
(a flat waypoint list) and of ``[planner.hqp] backend``.
"""

import math

import numpy as np
import pytest

from uvms_opt.exceptions import ParameterError, SolverNotAvailable
from uvms_opt.planning.trajectories import (
    HalfSineProfile,
    LinePath,
    Path,
    TrajectoryKind,
    register_trajectory_kind,
    sources,
    trajectory_source,
)
from uvms_opt.planning.trajectories.trajectory import Trajectory
from uvms_opt.sim import load, simulate

P0 = np.array([1.0, 2.0, 3.0])
R0 = np.eye(3)
PHASES = {"accel_time": 0.5, "cruise_time": 1.0, "decel_time": 0.5}


class VerticalCircle(Path):
    def __init__(self, start, radius):
        self.start, self.radius = np.asarray(start, float), float(radius)

    def components(self, s):
        r, phi = self.radius, s / self.radius
        sn, cs = math.sin(phi), math.cos(phi)
        x0, y0, z0 = self.start
        return (x0 + r * sn, y0, z0 + r * (1 - cs), cs, 0.0, sn, -sn / r, 0.0, cs / r)


@pytest.fixture
def registered():
    """Register kinds for one test; remove them after."""
    names = []

    def add(kind):
        register_trajectory_kind(kind)
        names.append(kind.name)
        return kind

    yield add
    for name in names:
        del sources._REGISTRY[name]


def test_a_path_builder_gets_the_common_keys_parsed(registered):
    registered(
        TrajectoryKind(
            "vcircle_path",
            "a vertical circle",
            {"radius": "R [m]"},
            path=lambda t, p0, R0: VerticalCircle(p0, t["radius"]),
        )
    )
    flip = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]
    table = {"kind": "vcircle_path", "radius": 0.4, "length": 0.5, "orientation": flip, **PHASES}
    traj = trajectory_source(table).build(P0, R0)
    assert traj.length == pytest.approx(0.5, rel=1e-12)
    np.testing.assert_array_equal(traj.orientation, np.array(flip))
    np.testing.assert_allclose(traj.evaluate(0.0).position, P0, atol=1e-15)
    # the profile's keys are the registry's: a missing phase names it
    with pytest.raises(ParameterError, match=r"^trajectory\.cruise_time: missing"):
        trajectory_source({"kind": "vcircle_path", "radius": 0.4, "accel_time": 1, "decel_time": 1,
                           "length": 0.5})  # fmt: skip
    # and a run on it through a scenario
    sc = load("line", {"duration": 2.0, "trajectory": {**table, "orientation": "initial"}})
    assert simulate(sc, planner="c2").ok


def test_a_full_builder_that_ignores_a_common_key_is_refused(registered):
    def build(table, p0, R0):  # the reviewer's: phases and speed only
        profile = HalfSineProfile(table["accel_time"], table["cruise_time"], table["decel_time"],
                                  table.get("cruise_speed", 0.2))  # fmt: skip
        return Trajectory(VerticalCircle(p0, table.get("radius", 0.5)), profile, R0)

    registered(TrajectoryKind("vcircle_full", "a vertical circle", {"radius": "R [m]"}, build))
    ok = trajectory_source({"kind": "vcircle_full", **PHASES}).build(P0, R0)
    assert ok.length == pytest.approx(0.2 * (0.25 + 1.0 + 0.25))
    flip = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]
    for key, value in (("orientation", flip), ("length", 0.1)):
        with pytest.raises(ParameterError) as info:
            trajectory_source({"kind": "vcircle_full", key: value, **PHASES})
        msg = str(info.value)
        assert info.value.field == f"trajectory.{key}", msg
        assert ("ignored" if key == "orientation" else "covers 0.3 m, not 0.1") in msg
        assert "must handle the common keys" in msg and "\n" not in msg


def test_a_builder_s_own_errors_become_one_line_parameter_errors(registered):
    def build(table, p0, R0):
        radius = float(table["radius"])  # ValueError on "x", KeyError when missing
        return Trajectory(VerticalCircle(p0, radius), HalfSineProfile(0.5, 1.0, 0.5, 0.2), R0)

    registered(TrajectoryKind("vcircle_raw", "a vertical circle", {"radius": "R [m]"}, build))
    with pytest.raises(ParameterError) as info:
        trajectory_source({"kind": "vcircle_raw", "radius": "x"})
    assert info.value.field == "trajectory.radius" and "ValueError" in str(info.value)
    with pytest.raises(ParameterError, match=r"^trajectory\.radius: missing: kind 'vcircle_raw'"):
        trajectory_source({"kind": "vcircle_raw"})
    with pytest.raises(ParameterError, match=r"^kind: 'both': give build .* or path"):
        TrajectoryKind("both", "", {}, build, path=lambda t, p0, R0: LinePath(p0, [1, 0, 0]))
    with pytest.raises(ParameterError, match=r"^kind: 'none'"):
        TrajectoryKind("none", "", {})


def test_a_flat_waypoint_list_says_what_is_expected():
    table = {"kind": "polyline", "waypoints": [0.3, 0, 0], **PHASES}
    with pytest.raises(ParameterError) as info:
        trajectory_source(table)
    msg = str(info.value)
    assert info.value.field == "trajectory.waypoints" and "list of [dx, dy, dz] points" in msg
    assert "coincide" not in msg


def test_an_unknown_hqp_backend_names_the_scenario_key():
    with pytest.raises(SolverNotAvailable) as info:
        load("line", {"planner": {"hqp": {"backend": "nosuch"}}})
    assert info.value.field == "planner.hqp.backend" and "'nosuch' is not installed" in str(
        info.value
    )
