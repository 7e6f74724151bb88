"""Properties of the end-effector references (docs/model.md §11)."""

import dataclasses
import math

import numpy as np
import pytest

from uvms_opt.exceptions import DimensionError, ParameterError
from uvms_opt.planning.trajectories import (
    CirclePath,
    HalfSineProfile,
    HelixPath,
    LinePath,
    Path,
    PolylinePath,
    Trajectory,
    paper_circle,
    paper_line,
)

P0 = np.array([0.85, 0.0, 0.76])  # the model's initial end-effector position (docs/model.md §2)
R0 = np.array(
    [
        [0.0, -1.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
    ]
)  # a non-trivial held orientation
H = math.sqrt(0.5)
V_LINE = 0.35
V_CIRCLE = math.pi * 2.24 / 30.0


@pytest.fixture()
def line() -> Trajectory:
    return paper_line(P0, R0)


@pytest.fixture()
def circle() -> Trajectory:
    return paper_circle(P0, R0)


def _both():
    return [paper_line(P0, R0), paper_circle(P0, R0)]


def _grid(traj: Trajectory, n: int = 20001) -> np.ndarray:
    return np.linspace(0.0, traj.duration, n)


# --------------------------------------------------------------------------- the paper's references
def test_paper_line_geometry(line):
    assert line.duration == pytest.approx(30.0)
    assert line.length == pytest.approx(7.0, abs=1e-12)
    np.testing.assert_allclose(line.start_position, P0, atol=1e-15)
    travel = line.end_position - line.start_position
    assert np.linalg.norm(travel) == pytest.approx(7.0, abs=1e-12)
    direction = np.array([1.0, 0.5, 0.5]) / np.linalg.norm([1.0, 0.5, 0.5])
    np.testing.assert_allclose(travel / 7.0, direction, atol=1e-12)
    # Every point lies on the line through p0.
    pos = line.evaluate_many(_grid(line, 301)).position - P0
    np.testing.assert_allclose(np.cross(pos, direction), 0.0, atol=1e-12)
    # Symmetric profile: half way at mid-time.
    np.testing.assert_allclose(line.evaluate(15.0).position, P0 + 3.5 * direction, atol=1e-12)


def test_paper_line_profile(line):
    prof = line.profile
    assert isinstance(prof, HalfSineProfile)
    assert prof.cruise_speed == pytest.approx(V_LINE, rel=1e-12)
    assert (prof.accel_time, prof.cruise_time, prof.decel_time) == (10.0, 10.0, 10.0)


def test_paper_circle_geometry(circle):
    path = circle.path
    assert isinstance(path, CirclePath)
    assert circle.duration == pytest.approx(50.0)
    assert path.radius == pytest.approx(1.12)
    centre = P0 + 1.12 * np.array([0.0, H, H])
    np.testing.assert_allclose(path.center, centre, atol=1e-15)
    pos = circle.evaluate_many(_grid(circle)).position
    np.testing.assert_allclose(np.linalg.norm(pos - centre, axis=1), 1.12, atol=1e-12)
    # Diameter: the farthest point from p0 is 2.24 m away.
    assert np.max(np.linalg.norm(pos - P0, axis=1)) == pytest.approx(2.24, abs=1e-6)
    # The circle lies in the plane spanned by x_I and n.
    normal_to_plane = np.cross([1.0, 0.0, 0.0], [0.0, H, H])
    np.testing.assert_allclose((pos - P0) @ normal_to_plane, 0.0, atol=1e-12)


def test_paper_circle_starts_at_p0_along_x(circle):
    np.testing.assert_allclose(circle.evaluate(0.0).position, P0, atol=1e-15)
    np.testing.assert_allclose(circle.path.tangent(0.0), [1.0, 0.0, 0.0], atol=1e-15)
    v = circle.evaluate(0.5).velocity[:3]
    np.testing.assert_allclose(v / np.linalg.norm(v), [1.0, 0.0, 0.0], atol=1e-3)
    # Starting off along +x: the first displacement is (to first order) along +x.
    d = circle.evaluate(1.0).position - P0
    assert d[0] > 0 and d[0] > 100 * abs(d[1])


def test_paper_circle_one_turn_during_cruise(circle):
    prof = circle.profile
    assert prof.cruise_speed == pytest.approx(V_CIRCLE, rel=1e-12)
    assert prof.cruise_speed == pytest.approx(0.2346, abs=1e-4)
    assert circle.length == pytest.approx(4.0 / 3.0 * math.pi * 2.24, rel=1e-12)
    # Cruise start (10 s) and cruise end (40 s) are one full turn apart: the same point.
    np.testing.assert_allclose(
        circle.evaluate(10.0).position, circle.evaluate(40.0).position, atol=1e-12
    )


@pytest.mark.parametrize("traj", _both(), ids=["line", "circle"])
def test_starts_and_ends_at_rest(traj):
    for t in (0.0, traj.duration):
        x = traj.evaluate(t)
        np.testing.assert_allclose(x.velocity, 0.0, atol=1e-15)
        np.testing.assert_allclose(x.acceleration, 0.0, atol=1e-15)
    # Clamped outside [0, T]: at rest at the start and end points.
    before, after = traj.evaluate(-3.0), traj.evaluate(traj.duration + 7.0)
    np.testing.assert_allclose(before.position, traj.start_position, atol=1e-15)
    np.testing.assert_allclose(after.position, traj.end_position, atol=1e-12)
    for x in (before, after):
        assert not np.any(x.velocity) and not np.any(x.acceleration)
    # Near the ends the speed vanishes quadratically (half-sine acceleration starts at 0).
    eps = 1e-3
    assert np.linalg.norm(traj.evaluate(eps).velocity) < 1e-5
    assert np.linalg.norm(traj.evaluate(traj.duration - eps).velocity) < 1e-5


@pytest.mark.parametrize(
    ("traj", "v_c"), list(zip(_both(), (V_LINE, V_CIRCLE), strict=True)), ids=["line", "circle"]
)
def test_peak_and_average_speed(traj, v_c):
    t = _grid(traj)
    samples = traj.evaluate_many(t)
    speed = np.linalg.norm(samples.velocity[:, :3], axis=1)
    assert speed.max() == pytest.approx(v_c, rel=1e-12)
    assert np.all(speed <= v_c * (1 + 1e-12))
    # Cruise at v_c exactly.
    prof = traj.profile
    cruise = (t >= prof.accel_time) & (t <= prof.accel_time + prof.cruise_time)
    np.testing.assert_allclose(speed[cruise], v_c, rtol=1e-12)
    # Average speed = length / T, and the integral of the speed is the length.
    avg = np.trapezoid(speed, t) / traj.duration
    assert avg == pytest.approx(traj.length / traj.duration, rel=1e-7)
    # The orientation is held: ω = ω̇ = 0 and R_Ed = R0.
    assert not np.any(samples.velocity[:, 3:]) and not np.any(samples.acceleration[:, 3:])
    np.testing.assert_array_equal(samples.rotation[123], R0)
    np.testing.assert_array_equal(traj.evaluate(7.7).rotation, R0)


@pytest.mark.parametrize("traj", _both(), ids=["line", "circle"])
def test_derivatives_match_finite_differences(traj, rng):
    h = 1e-5
    for t in rng.uniform(h, traj.duration - h, 50):
        x, xp, xm = traj.evaluate(t), traj.evaluate(t + h), traj.evaluate(t - h)
        v_fd = (xp.position - xm.position) / (2 * h)
        a_fd = (xp.velocity - xm.velocity) / (2 * h)
        np.testing.assert_allclose(x.velocity[:3], v_fd, atol=1e-8)
        np.testing.assert_allclose(x.acceleration, a_fd, atol=1e-7)
        # Position continuity: a small step moves at most speed·step.
        step = np.linalg.norm(xp.position - x.position)
        assert step <= h * (np.linalg.norm(x.velocity) + 1e-3)


@pytest.mark.parametrize("traj", _both(), ids=["line", "circle"])
def test_continuity_across_phase_boundaries(traj):
    prof = traj.profile
    for tb in (prof.accel_time, prof.accel_time + prof.cruise_time):
        lo, hi = traj.evaluate(tb - 1e-9), traj.evaluate(tb + 1e-9)
        np.testing.assert_allclose(lo.position, hi.position, atol=1e-9)
        np.testing.assert_allclose(lo.velocity, hi.velocity, atol=1e-9)
        np.testing.assert_allclose(lo.acceleration, hi.acceleration, atol=1e-8)


@pytest.mark.parametrize("traj", _both(), ids=["line", "circle"])
def test_vectorized_matches_scalar(traj, rng):
    t = np.concatenate(
        [[-1.0, 0.0, 10.0, traj.duration, traj.duration + 1], rng.uniform(0, 60, 40)]
    )
    many = traj.evaluate_many(t)
    for i, ti in enumerate(t):
        x = traj.evaluate(float(ti))
        np.testing.assert_allclose(many.position[i], x.position, atol=1e-13)
        np.testing.assert_allclose(many.velocity[i], x.velocity, atol=1e-13)
        np.testing.assert_allclose(many.acceleration[i], x.acceleration, atol=1e-13)
    grid = traj.evaluate_many(t.reshape(5, 9))
    assert grid.position.shape == (5, 9, 3)
    assert grid.velocity.shape == (5, 9, 6)
    assert grid.rotation.shape == (5, 9, 3, 3)


def test_pose_is_homogeneous(circle):
    pose = circle.pose(12.0)
    np.testing.assert_allclose(pose[:3, :3], R0)
    np.testing.assert_allclose(pose[:3, 3], circle.evaluate(12.0).position)
    np.testing.assert_allclose(pose[3], [0, 0, 0, 1])


def test_returned_rotation_is_read_only(line):
    with pytest.raises(ValueError):
        line.evaluate(1.0).rotation[0, 0] = 2.0


def test_nan_time_raises(line):
    with pytest.raises(ParameterError, match="t"):
        line.evaluate(float("nan"))
    with pytest.raises(ParameterError, match="times"):
        line.evaluate_many([0.0, float("nan")])


# --------------------------------------------------------------------------- speed profile
def test_from_length_solves_cruise_speed():
    prof = HalfSineProfile.from_length(7.0, 10.0, 10.0, 10.0)
    assert prof.cruise_speed == pytest.approx(0.35, rel=1e-14)
    asym = HalfSineProfile.from_length(5.0, 2.0, 0.0, 6.0)  # no cruise phase
    assert asym.cruise_speed == pytest.approx(5.0 / 4.0)
    assert asym.length == pytest.approx(5.0)
    assert asym.duration == pytest.approx(8.0)


@pytest.mark.parametrize("phases", [(10.0, 10.0, 10.0), (2.0, 0.0, 6.0), (3.0, 20.0, 0.5)])
def test_profile_properties(phases):
    prof = HalfSineProfile.from_length(4.2, *phases)
    t = np.linspace(-1.0, prof.duration + 1.0, 40001)
    s, v, a = prof.evaluate_many(t)
    assert s[0] == 0.0 and s[-1] == pytest.approx(4.2, abs=1e-12)
    assert np.all(np.diff(s) >= -1e-15)  # monotone
    assert np.all(v >= 0) and v.max() == pytest.approx(prof.cruise_speed, rel=1e-9)
    assert a.max() == pytest.approx(prof.peak_acceleration, rel=1e-6)
    assert -a.min() == pytest.approx(prof.peak_deceleration, rel=1e-6)
    assert prof.peak_acceleration == pytest.approx(math.pi * prof.cruise_speed / (2 * phases[0]))
    # ṡ = ds/dt and s̈ = dṡ/dt by finite differences.
    np.testing.assert_allclose(np.gradient(s, t), v, atol=1e-5 * max(1.0, prof.peak_acceleration))
    np.testing.assert_allclose(np.gradient(v, t), a, atol=2e-2 * prof.peak_acceleration)


def test_profile_is_frozen():
    prof = HalfSineProfile(1.0, 1.0, 1.0, 1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        prof.cruise_speed = 2.0  # type: ignore[misc]


# --------------------------------------------------------------------------- paths
def _paths():
    return {
        "line": LinePath([1.0, -2.0, 3.0], [0.0, 3.0, 4.0]),
        "circle": CirclePath([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], 0.7),
        "helix": HelixPath([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, H, H], 1.12, 0.4),
        "helix_neg": HelixPath([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0], 0.5, -1.5),
        "polyline_blend": PolylinePath(
            np.array([[0, 0, 0], [2, 0, 0], [2, 1.5, 0], [0.5, 1.5, 1.0], [0.5, 3.0, 1.0]]),
            blend_radius=0.3,
        ),
    }


@pytest.mark.parametrize("name", list(_paths()))
def test_path_is_arc_length_parameterized(name, rng):
    path = _paths()[name]
    top = path.length if math.isfinite(path.length) else 20.0
    h = 1e-6
    for s in rng.uniform(0.0, top, 40):
        _, t, k = path.evaluate(s)
        assert np.linalg.norm(t) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose((path.point(s + h) - path.point(s - h)) / (2 * h), t, atol=1e-8)
        # Curvature vector ⟂ tangent.
        assert abs(k @ t) < 1e-12


@pytest.mark.parametrize("name", ["line", "circle", "helix", "helix_neg"])
def test_curvature_matches_finite_differences(name, rng):
    path = _paths()[name]
    h = 1e-6
    for s in rng.uniform(-5.0, 20.0, 40):
        fd = (path.tangent(s + h) - path.tangent(s - h)) / (2 * h)
        np.testing.assert_allclose(path.curvature(s), fd, atol=1e-7)


@pytest.mark.parametrize("name", list(_paths()))
def test_path_vectorized_matches_scalar(name, rng):
    path = _paths()[name]
    s = rng.uniform(-2.0, 15.0, 60)
    many = path.evaluate_many(s)
    for i, si in enumerate(s):
        one = path.evaluate(float(si))
        for a, b in zip(many, one, strict=True):
            np.testing.assert_allclose(a[i], b, atol=1e-13)


def test_circle_formula_of_spec():
    p0, t, n, r = np.array([1.0, 2.0, 3.0]), np.array([1.0, 0, 0]), np.array([0, H, H]), 1.12
    path = CirclePath(p0, t, n, r)
    for s in (0.0, 0.3, 2.0, 7.0):
        expected = p0 + r * math.sin(s / r) * t + r * (1 - math.cos(s / r)) * n
        np.testing.assert_allclose(path.point(s), expected, atol=1e-14)
    # Curvature 1/R towards the centre.
    np.testing.assert_allclose(path.curvature(0.0), n / r, atol=1e-14)


def test_helix_pitch_and_circle_limit():
    helix = HelixPath([0, 0, 0], [1, 0, 0], [0, 1, 0], 1.0, 0.5)
    np.testing.assert_allclose(helix.axis, [0, 0, 1])
    advance = helix.point(helix.turn_length) - helix.point(0.0)
    np.testing.assert_allclose(advance, [0.0, 0.0, 0.5], atol=1e-12)
    assert helix.turn_length == pytest.approx(2 * math.pi * math.hypot(1.0, 0.5 / (2 * math.pi)))
    flat = HelixPath([0, 0, 0], [1, 0, 0], [0, 1, 0], 1.0, 0.0)
    circle = CirclePath([0, 0, 0], [1, 0, 0], [0, 1, 0], 1.0)
    for s in (0.1, 1.0, 4.0):
        for a, b in zip(flat.evaluate(s), circle.evaluate(s), strict=True):
            np.testing.assert_allclose(a, b, atol=1e-15)


def test_sharp_polyline_passes_through_waypoints():
    w = np.array([[0, 0, 0], [3, 0, 0], [3, 4, 0], [3, 4, 2.0]])
    path = PolylinePath(w)
    assert path.length == pytest.approx(9.0)
    for s, p in zip((0.0, 3.0, 7.0, 9.0), w, strict=True):
        np.testing.assert_allclose(path.point(s), p, atol=1e-14)
    # Direction jumps at the corner, speed does not.
    np.testing.assert_allclose(path.tangent(3.0 - 1e-9), [1, 0, 0])
    np.testing.assert_allclose(path.tangent(3.0 + 1e-9), [0, 1, 0])
    traj = Trajectory(path, HalfSineProfile.from_length(9.0, 3.0, 3.0, 3.0), np.eye(3))
    t_corner = _time_at(traj, 3.0)
    v_lo, v_hi = traj.evaluate(t_corner - 1e-9).velocity, traj.evaluate(t_corner + 1e-9).velocity
    assert np.linalg.norm(v_lo) == pytest.approx(np.linalg.norm(v_hi), rel=1e-6)
    assert np.linalg.norm(v_lo - v_hi) > 0.1
    # Beyond the ends the path continues along its end tangents.
    np.testing.assert_allclose(path.point(-1.0), [-1, 0, 0])
    np.testing.assert_allclose(path.point(10.0), [3, 4, 3])


def _time_at(traj: Trajectory, s_target: float) -> float:
    lo, hi = 0.0, traj.duration
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if traj.profile.evaluate(mid).s < s_target else (lo, mid)
    return 0.5 * (lo + hi)


def test_blended_polyline_is_tangent_continuous():
    w = np.array([[0, 0, 0], [2, 0, 0], [2, 2, 0]])
    r = 0.5
    path = PolylinePath(w, blend_radius=r)
    # Length: 4 − 2r (the cut of a 90° corner is r tan 45° = r each side) + arc πr/2.
    assert path.length == pytest.approx(4.0 - 2 * r + math.pi * r / 2)
    np.testing.assert_allclose(path.point(0.0), w[0])
    np.testing.assert_allclose(path.point(path.length), w[2], atol=1e-14)
    s_in, s_out = 2.0 - r, 2.0 - r + math.pi * r / 2
    for s in (s_in, s_out):
        np.testing.assert_allclose(path.tangent(s - 1e-9), path.tangent(s + 1e-9), atol=1e-8)
        np.testing.assert_allclose(path.point(s - 1e-9), path.point(s + 1e-9), atol=1e-8)
    # On the arc: curvature 1/r towards the arc centre (2 − r, r, 0).
    mid = 0.5 * (s_in + s_out)
    k = path.curvature(mid)
    assert np.linalg.norm(k) == pytest.approx(1 / r)
    np.testing.assert_allclose(path.point(mid) + r * r * k, [2 - r, r, 0], atol=1e-12)
    # Along the trajectory, the velocity is continuous everywhere.
    traj = Trajectory(path, HalfSineProfile.from_length(path.length, 2.0, 2.0, 2.0), np.eye(3))
    t = np.linspace(0, traj.duration, 60001)
    v = traj.evaluate_many(t).velocity
    assert np.max(np.linalg.norm(np.diff(v, axis=0), axis=1)) < 1e-3


def test_collinear_waypoints_need_no_blend():
    path = PolylinePath([[0, 0, 0], [1, 0, 0], [2, 0, 0]], blend_radius=0.4)
    assert path.length == pytest.approx(2.0)
    np.testing.assert_allclose(path.point(1.5), [1.5, 0, 0])


def test_trajectory_on_helix_and_polyline(rng):
    helix = HelixPath([0, 0, 0], [1, 0, 0], [0, 1, 0], 1.0, 0.3)
    poly = _paths()["polyline_blend"]
    for path in (helix, poly):
        prof = HalfSineProfile.from_length(min(path.length, 8.0), 3.0, 4.0, 3.0)
        traj = Trajectory(path, prof, np.eye(3))
        h = 1e-5
        for t in rng.uniform(h, traj.duration - h, 30):
            v_fd = (traj.evaluate(t + h).position - traj.evaluate(t - h).position) / (2 * h)
            np.testing.assert_allclose(traj.evaluate(t).velocity[:3], v_fd, atol=1e-8)


# --------------------------------------------------------------------------- validation
R_BAD = np.diag([1.0, 1.0, 1.1])
R_REFLECT = np.diag([1.0, 1.0, -1.0])
PROF = HalfSineProfile(1.0, 1.0, 1.0, 1.0)


@pytest.mark.parametrize(
    ("build", "field"),
    [
        (lambda: HalfSineProfile(0.0, 10.0, 10.0, 1.0), "accel_time"),
        (lambda: HalfSineProfile(-1.0, 10.0, 10.0, 1.0), "accel_time"),
        (lambda: HalfSineProfile(float("nan"), 10.0, 10.0, 1.0), "accel_time"),
        (lambda: HalfSineProfile(10.0, -0.1, 10.0, 1.0), "cruise_time"),
        (lambda: HalfSineProfile(10.0, 10.0, 0.0, 1.0), "decel_time"),
        (lambda: HalfSineProfile(10.0, 10.0, 10.0, 0.0), "cruise_speed"),
        (lambda: HalfSineProfile(10.0, 10.0, 10.0, "fast"), "cruise_speed"),  # type: ignore[arg-type]
        (lambda: HalfSineProfile.from_length(0.0, 10.0, 10.0, 10.0), "length"),
        (lambda: HalfSineProfile.from_length(7.0, 10.0, 10.0, -10.0), "decel_time"),
        (lambda: LinePath([0, 0, 0], [0, 0, 0]), "direction"),
        (lambda: LinePath([0, 0, float("inf")], [1, 0, 0]), "start"),
        (lambda: CirclePath([0, 0, 0], [2, 0, 0], [0, 1, 0], 1.0), "tangent"),
        (lambda: CirclePath([0, 0, 0], [1, 0, 0], [0, 1, 1], 1.0), "normal"),
        (lambda: CirclePath([0, 0, 0], [1, 0, 0], [H, H, 0], 1.0), "normal"),
        (lambda: CirclePath([0, 0, 0], [1, 0, 0], [0, 1, 0], 0.0), "radius"),
        (lambda: CirclePath([0, 0, 0], [1, 0, 0], [0, 1, 0], -2.0), "radius"),
        (lambda: HelixPath([0, 0, 0], [1, 0, 0], [0, 1, 0], 1.0, float("inf")), "pitch"),
        (lambda: HelixPath([0, 0, 0], [1, 0, 0], [1, 0, 0], 1.0, 0.1), "normal"),
        (lambda: PolylinePath([[0, 0, 0]]), "waypoints"),
        (lambda: PolylinePath([[0, 0, 0], [0, 0, 0], [1, 0, 0]]), "waypoints"),
        (lambda: PolylinePath([[0, 0, 0], [1, 0, 0]], blend_radius=-0.1), "blend_radius"),
        (lambda: PolylinePath([[0, 0, 0], [1, 0, 0], [1, 1, 0]], blend_radius=2.0), "blend_radius"),
        (lambda: PolylinePath([[0, 0, 0], [1, 0, 0], [0, 0, 0]], blend_radius=0.1), "waypoints"),
        (lambda: Trajectory(LinePath([0, 0, 0], [1, 0, 0]), PROF, R_BAD), "orientation"),
        (lambda: Trajectory(LinePath([0, 0, 0], [1, 0, 0]), PROF, R_REFLECT), "orientation"),
        (lambda: Trajectory(PolylinePath([[0, 0, 0], [1, 0, 0]]), PROF, np.eye(3)), "profile"),
        (lambda: Trajectory("line", PROF, np.eye(3)), "path"),  # type: ignore[arg-type]
        (lambda: Trajectory(LinePath([0, 0, 0], [1, 0, 0]), None, np.eye(3)), "profile"),  # type: ignore[arg-type]
    ],
)
def test_bad_inputs_raise_parameter_error(build, field):
    with pytest.raises(ParameterError) as info:
        build()
    assert info.value.field == field
    assert field in str(info.value)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize(
    "build",
    [
        lambda: LinePath([0, 0], [1, 0, 0]),
        lambda: CirclePath([0, 0, 0], [1, 0, 0, 0], [0, 1, 0], 1.0),
        lambda: PolylinePath([0, 0, 0, 1, 0, 0]),
        lambda: Trajectory(LinePath([0, 0, 0], [1, 0, 0]), PROF, np.eye(4)),
        lambda: paper_line([0, 0], np.eye(3)),
    ],
)
def test_bad_shapes_raise_dimension_error(build):
    with pytest.raises(DimensionError):
        build()


def test_line_direction_is_normalized():
    path = LinePath([0, 0, 0], [0, 3, 4])
    np.testing.assert_allclose(path.direction, [0, 0.6, 0.8])
    np.testing.assert_allclose(path.point(5.0), [0, 3, 4])


# --------------------------------------------------------------------------- the package's names
_OLD_NAMES = (
    "CirclePath", "HalfSineProfile", "HelixPath", "LinePath", "Path", "PathComponents",
    "PathPoint", "PolylinePath", "ProfileSamples", "ProfileState", "SpeedProfile",
    "Trajectory", "TrajectoryPoint", "TrajectorySamples", "paper_circle", "paper_line",
)  # fmt: skip


def test_every_former_name_is_still_importable():
    import uvms_opt.planning as planning
    import uvms_opt.planning.trajectories as traj

    for name in _OLD_NAMES:
        assert name in traj.__all__ and getattr(traj, name) is not None, name
    for name in ("CirclePath", "HalfSineProfile", "HelixPath", "LinePath", "PolylinePath",
                 "Trajectory", "paper_circle", "paper_line", "TRAJECTORY_KINDS",
                 "TrajectorySource", "Path"):  # fmt: skip
        assert getattr(planning, name) is getattr(traj, name), name


def test_package_modules_stay_small():
    from pathlib import Path as FilePath

    import uvms_opt.planning.trajectories as traj

    for module in FilePath(traj.__file__).parent.glob("*.py"):
        assert len(module.read_text().splitlines()) <= 500, module.name


# --------------------------------------------------------------------------- the [trajectory] table
def _arrays(traj: Trajectory, times: np.ndarray) -> list[np.ndarray]:
    s = traj.evaluate_many(times)
    return [s.time, s.arc_length, s.position, np.asarray(s.rotation), s.velocity, s.acceleration]


@pytest.mark.parametrize("kind,paper", [("line", paper_line), ("circle", paper_circle)])
def test_paper_kinds_from_a_table_are_the_paper_references_bit_for_bit(kind, paper):
    from uvms_opt.planning.trajectories import trajectory_source

    built = trajectory_source({"kind": kind}).build(P0, R0)
    ref = paper(P0, R0)
    times = np.arange(0.0, ref.duration + 2.0, 0.02)
    for a, b in zip(_arrays(built, times), _arrays(ref, times), strict=True):
        np.testing.assert_array_equal(a, b)
    for t in (0.0, 3.3, 17.0, ref.duration):
        x, y = built.evaluate(t), ref.evaluate(t)
        for a, b in zip(x, y, strict=True):
            np.testing.assert_array_equal(a, b)


def test_the_paper_kinds_take_their_keys():
    from uvms_opt.planning.trajectories import trajectory_source

    line = trajectory_source(
        {
            "kind": "line",
            "direction": [0, 3, 4],
            "length": 2.0,
            "accel_time": 1.0,
            "cruise_time": 2.0,
            "decel_time": 1.0,
        }
    ).build(P0, R0)
    np.testing.assert_allclose(line.end_position - P0, [0.0, 1.2, 1.6], atol=1e-12)
    assert line.duration == pytest.approx(4.0) and line.profile.cruise_speed == pytest.approx(2 / 3)
    circle = trajectory_source(
        {"kind": "circle", "radius": 0.5, "tangent": [0, 1, 0], "normal": [0, 0, 2]}
    ).build(P0, R0)
    assert isinstance(circle.path, CirclePath)
    np.testing.assert_allclose(circle.path.center, P0 + np.array([0, 0, 0.5]), atol=1e-15)
    # default speed: one turn during the paper's 30 s cruise
    assert circle.profile.cruise_speed == pytest.approx(math.pi * 1.0 / 30.0, rel=1e-15)


def test_helix_from_a_table():
    from uvms_opt.planning.trajectories import trajectory_source

    table = {"kind": "helix", "radius": 0.4, "pitch": -0.3, "accel_time": 2.0,
             "cruise_time": 4.0, "decel_time": 2.0, "cruise_speed": 0.25}  # fmt: skip
    traj = trajectory_source(table).build(P0, R0)
    path = traj.path
    assert isinstance(path, HelixPath)
    assert path.radius == 0.4 and path.pitch == -0.3
    np.testing.assert_array_equal(path.start, P0)
    np.testing.assert_array_equal(path.initial_tangent, [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(path.normal, [0.0, 1.0, 0.0])
    np.testing.assert_array_equal(traj.orientation, R0)  # held at the initial orientation
    assert traj.length == pytest.approx(0.25 * (1.0 + 4.0 + 1.0))


def test_polyline_offsets_start_at_the_end_effector():
    from uvms_opt.planning.trajectories import trajectory_source

    offsets = [[0.3, 0.0, 0.0], [0.3, 0.2, 0.0], [0.3, 0.2, 0.1]]
    table = {"kind": "polyline", "waypoints": offsets, "accel_time": 1.0, "cruise_time": 1.0,
             "decel_time": 1.0}  # fmt: skip
    traj = trajectory_source(table).build(P0, R0)
    np.testing.assert_array_equal(traj.path.waypoints, P0 + np.vstack([np.zeros(3), offsets]))
    assert traj.length == pytest.approx(0.6, abs=1e-12)  # default: to the last waypoint
    np.testing.assert_allclose(traj.end_position, P0 + offsets[-1], atol=1e-12)
    # the start written out is the same path
    again = trajectory_source({**table, "waypoints": [[0, 0, 0], *offsets]}).build(P0, R0)
    np.testing.assert_array_equal(again.path.waypoints, traj.path.waypoints)
    blended = trajectory_source({**table, "blend_radius": 0.05}).build(P0, R0)
    assert blended.length == pytest.approx(0.6 - 2 * 0.05 * (2 - math.pi / 2), abs=1e-12)


def test_orientation_key_holds_a_given_rotation():
    from uvms_opt.planning.trajectories import trajectory_source

    r = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    traj = trajectory_source({"kind": "line", "orientation": r}).build(P0, np.eye(3))
    np.testing.assert_array_equal(traj.orientation, r)
    same = trajectory_source({"kind": "line", "orientation": "initial"}).build(P0, R0)
    np.testing.assert_array_equal(same.orientation, R0)


_HELIX = {"kind": "helix", "radius": 0.4, "pitch": 0.3, "accel_time": 2.0, "cruise_time": 4.0,
          "decel_time": 2.0, "cruise_speed": 0.25}  # fmt: skip
_POLY = {"kind": "polyline", "waypoints": [[1.0, 0.0, 0.0], [1.0, 1.0, 0.0]], "accel_time": 1.0,
         "cruise_time": 1.0, "decel_time": 1.0}  # fmt: skip


@pytest.mark.parametrize(
    "table,field,words",
    [
        ({"kind": "spiral"}, "trajectory.kind", "['line', 'circle', 'helix', 'polyline']"),
        ({"kind": 3}, "trajectory.kind", "expected one of"),
        ({"kind": "line", "radius": 1.0}, "trajectory.radius", "unknown key for kind 'line'"),
        ({**_HELIX, "waypoints": [[1, 0, 0]]}, "trajectory.waypoints", "'pitch'"),
        ({**_HELIX, "radius": "big"}, "trajectory.radius", "expected a number"),
        ({**_HELIX, "radius": float("nan")}, "trajectory.radius", "expected a number"),
        ({**_HELIX, "radius": 0.0}, "trajectory.radius", "[0.001, 1000.0]"),
        ({**_HELIX, "pitch": float("inf")}, "trajectory.pitch", "expected a number"),
        ({k: v for k, v in _HELIX.items() if k != "pitch"}, "trajectory.pitch", "missing"),
        (
            {k: v for k, v in _HELIX.items() if k != "accel_time"},
            "trajectory.accel_time",
            "missing",
        ),
        (
            {k: v for k, v in _HELIX.items() if k != "cruise_speed"},
            "trajectory.cruise_speed",
            "missing",
        ),
        ({**_HELIX, "length": 1.0}, "trajectory.length", "not both"),
        ({**_HELIX, "cruise_speed": 20.0}, "trajectory.cruise_speed", "[0.0001, 10.0]"),
        ({**_HELIX, "decel_time": 0.0}, "trajectory.decel_time", "[0.01, 100000.0]"),
        ({**_HELIX, "cruise_time": True}, "trajectory.cruise_time", "expected a number"),
        ({**_HELIX, "tangent": [1, 0]}, "trajectory.tangent", "list of 3 numbers"),
        ({**_HELIX, "tangent": [0, 0, 0]}, "trajectory.tangent", "non-zero direction"),
        ({**_HELIX, "normal": [1, 1, 0]}, "trajectory.normal", "orthogonal"),
        ({**_HELIX, "orientation": "north"}, "trajectory.orientation", '"initial"'),
        ({**_HELIX, "orientation": [[1, 0, 0], [0, 1, 0]]}, "trajectory.orientation", "3 rows"),
        (
            {**_HELIX, "orientation": [[1, 0, 0], [0, 1, 0], [0, 0, -1]]},
            "trajectory.orientation",
            "det",
        ),
        ({"kind": "circle", "cruise_time": 0.0}, "trajectory.cruise_speed", "cruise_time = 0"),
        ({**_POLY, "waypoints": []}, "trajectory.waypoints", "offsets"),
        ({**_POLY, "waypoints": [[0, 0, 0]]}, "trajectory.waypoints", "besides the start"),
        ({**_POLY, "waypoints": [[1, 0, 0], [1, 0, 0]]}, "trajectory.waypoints", "coincide"),
        ({**_POLY, "waypoints": [[1, 0, "x"]]}, "trajectory.waypoints", "expected a number"),
        ({**_POLY, "blend_radius": 2.0}, "trajectory.blend_radius", "too large"),
        ({**_POLY, "blend_radius": -1.0}, "trajectory.blend_radius", "[0.0, 1000.0]"),
        ({**_POLY, "length": 5.0}, "trajectory.length", "beyond the polyline's 2 m"),
        ({**_POLY, "cruise_speed": 5.0}, "trajectory.cruise_speed", "beyond the polyline's"),
        ({"kind": "given"}, "trajectory.kind", "load(record, trajectory="),
    ],
)
def test_bad_trajectory_tables_are_one_line_errors_naming_the_key(table, field, words):
    from uvms_opt.planning.trajectories import trajectory_source

    with pytest.raises(ParameterError) as info:
        trajectory_source(table)
    msg = str(info.value)
    assert info.value.field == field and msg.startswith(field + ":"), msg
    assert words in msg and "\n" not in msg, msg


def test_unknown_key_lists_the_accepted_ones():
    from uvms_opt.planning.trajectories import TRAJECTORY_KINDS, trajectory_source

    with pytest.raises(ParameterError) as info:
        trajectory_source({**_POLY, "pitch": 0.1})
    for key in TRAJECTORY_KINDS["polyline"].accepted:
        assert f"'{key}'" in str(info.value)
    assert "waypoints" in TRAJECTORY_KINDS["polyline"].accepted
    assert "orientation" in TRAJECTORY_KINDS["polyline"].accepted


def test_registry_lists_the_kinds_and_takes_a_users():
    from uvms_opt.planning.trajectories import (
        TRAJECTORY_KINDS,
        TrajectoryKind,
        register_trajectory_kind,
        sources,
        trajectory_source,
    )

    assert tuple(TRAJECTORY_KINDS) == ("line", "circle", "helix", "polyline")
    assert all(k.summary and k.keys for k in TRAJECTORY_KINDS.values())
    lines = TRAJECTORY_KINDS.help().splitlines()
    assert [line.split()[0] for line in lines] == list(TRAJECTORY_KINDS)
    assert "waypoints" in lines[3] and lines[0].startswith("  line      a straight line")
    with pytest.raises(TypeError):
        TRAJECTORY_KINDS["x"] = TRAJECTORY_KINDS["line"]  # type: ignore[index]

    def build(table, p0, R0):
        return Trajectory(LinePath(p0, [0, 0, 1]), PROF_SHORT, R0)

    kind = TrajectoryKind("dive", "straight down", {}, build)
    register_trajectory_kind(kind)
    try:
        traj = trajectory_source({"kind": "dive"}).build(P0, R0)
        np.testing.assert_allclose(traj.end_position, P0 + np.array([0, 0, PROF_SHORT.length]))
        taken, reserved = kind, TrajectoryKind("given", "", {}, build)
        for bad in (taken, reserved, TrajectoryKind("", "", {}, build)):
            with pytest.raises(ParameterError, match=r"kind\.name"):
                register_trajectory_kind(bad)
    finally:
        del sources._REGISTRY["dive"]
    assert "dive" not in TRAJECTORY_KINDS


PROF_SHORT = HalfSineProfile(1.0, 1.0, 1.0, 0.2)


def test_a_given_record_names_the_object_and_needs_it_again():
    from uvms_opt.planning.trajectories import GivenTrajectory, trajectory_source

    traj = Trajectory(HelixPath(P0, [1, 0, 0], [0, 1, 0], 0.4, 0.3), PROF_SHORT, R0)
    record = GivenTrajectory(traj).record()
    assert record["kind"] == "given" and record["path"] == "HelixPath"
    assert record["duration"] == 3.0 and len(record["samples"]["position"]) == 5
    import json

    record = json.loads(json.dumps(record))  # as a saved run holds it
    with pytest.raises(ParameterError, match=r"trajectory\.kind: 'given'"):
        trajectory_source(record)
    assert trajectory_source(record, traj).build(np.zeros(3), np.eye(3)) is traj
    other = Trajectory(HelixPath(P0, [1, 0, 0], [0, 1, 0], 0.4, 0.31), PROF_SHORT, R0)
    with pytest.raises(ParameterError, match=r"not the one recorded: samples\.position"):
        trajectory_source(record, other)


# --------------------------------------------------------------------------- a user's own path
class VerticalCircle(Path):
    """A user path: a circle in the x–z plane through ``start``, by its arc length."""

    def __init__(self, start, radius):
        self.start = np.asarray(start, dtype=float)
        self.radius = float(radius)

    def components(self, s):
        r, phi = self.radius, s / self.radius
        sn, cs = math.sin(phi), math.cos(phi)
        x0, y0, z0 = self.start
        return (x0 + r * sn, y0, z0 + r * (1.0 - cs), cs, 0.0, sn, -sn / r, 0.0, cs / r)


def test_a_user_path_needs_only_components():
    path = VerticalCircle(P0, 0.5)
    path.check(5.0)
    many = path.evaluate_many(np.array([[0.0, 0.3], [1.0, 2.0]]))
    assert many.point.shape == (2, 2, 3)
    np.testing.assert_array_equal(many.tangent[1, 0], path.tangent(1.0))
    traj = Trajectory(path, PROF_SHORT, R0)
    x = traj.evaluate(1.5)  # mid-cruise: speed 0.2 m/s, centripetal 0.2² / 0.5
    assert np.linalg.norm(x.velocity[:3]) == pytest.approx(0.2, rel=1e-12)
    assert np.linalg.norm(x.acceleration[:3]) == pytest.approx(0.08, rel=1e-12)


class _AngleCircle(VerticalCircle):
    """Wrong: parameterized by the angle, not the arc length (|dp/ds| = R)."""

    def components(self, s):
        c = super().components(s * self.radius)
        return (*c[:6], *(self.radius * np.array(c[6:9])))


class _LongTangent(VerticalCircle):
    def components(self, s):
        c = super().components(s)
        return (*c[:3], *(1.01 * np.array(c[3:6])), *c[6:])


class _NoCurvature(VerticalCircle):
    def components(self, s):
        return (*super().components(s)[:6], 0.0, 0.0, 0.0)


class _SwappedTangent(VerticalCircle):  # a unit tangent, but not dp/ds
    def components(self, s):
        c = list(super().components(s))
        c[3], c[5] = c[5], c[3]
        return tuple(c)


class _Disagrees(VerticalCircle):
    def evaluate_many(self, s):
        out = super().evaluate_many(s)
        return out._replace(point=out.point + 1e-6)


class _NotFinite(VerticalCircle):
    def components(self, s):
        return (math.nan, *super().components(s)[1:])


@pytest.mark.parametrize(
    "cls,words",
    [
        (_AngleCircle, "p' is not dp/ds"),
        (_SwappedTangent, "the tangent is not the derivative of the point"),
        (_LongTangent, "|p'| = 1.01"),
        (_NoCurvature, "p'' is not dp'/ds"),
        (_Disagrees, "evaluate_many differs from components"),
        (_NotFinite, "nine finite floats"),
    ],
)
def test_a_path_breaking_the_contract_is_rejected_by_the_trajectory(cls, words):
    with pytest.raises(ParameterError) as info:
        Trajectory(cls(P0, 0.5), PROF_SHORT, R0)
    assert info.value.field == "path" and words in str(info.value), str(info.value)
    assert cls.__name__ in str(info.value)


def test_the_library_paths_pass_their_own_check():
    for path in _paths().values():
        path.check(min(path.length, 6.0), samples=101)
    # samples right at sharp corners, just after one and just before one
    square = PolylinePath([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    square.check(3.0, samples=7)
    square.check(1.0 + 5e-7)
    square.check(2.0 - 5e-7)
    with pytest.raises(ParameterError, match=r"s_max: 3\.5 m exceeds the path's length 3 m"):
        square.check(3.5)


def test_docstring_examples_run():
    import doctest

    from uvms_opt.planning.trajectories import path, trajectory

    for module in (path, trajectory):
        failed, tried = doctest.testmod(module, raise_on_error=False, verbose=False)
        assert tried > 0 and failed == 0, module.__name__
