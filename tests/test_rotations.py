import numpy as np

from uvms_opt.model import rotations as rot


def test_rzyx_is_a_rotation_and_euler_round_trip(rng):
    for _ in range(50):
        e = rng.uniform([-3, -1.5, -3], [3, 1.5, 3])
        r = rot.rzyx(*e)
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
        assert np.isclose(np.linalg.det(r), 1.0)
        np.testing.assert_allclose(rot.euler_from_rotation(r), e, atol=1e-9)


def test_quaternion_round_trip_and_product(rng):
    for _ in range(50):
        a, b = rot.rzyx(*rng.uniform(-3, 3, 3)), rot.rzyx(*rng.uniform(-3, 3, 3))
        qa, qb = rot.quaternion_from_rotation(a), rot.quaternion_from_rotation(b)
        np.testing.assert_allclose(rot.rotation_from_quaternion(qa), a, atol=1e-12)
        np.testing.assert_allclose(
            rot.rotation_from_quaternion(rot.quaternion_multiply(qa, qb)), a @ b, atol=1e-12
        )


def test_rotation_log_is_axis_angle(rng):
    for _ in range(50):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = rng.uniform(0, np.pi - 1e-6)
        k = rot.skew(axis)
        r = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
        np.testing.assert_allclose(rot.rotation_log(r), angle * axis, atol=1e-9)


def test_attitude_error_is_twice_the_quaternion_vector(rng):
    r_d = rot.rzyx(0.1, -0.2, 0.3)
    small = rot.rzyx(0.01, 0.0, 0.0)
    e = rot.attitude_error(small @ r_d, r_d)
    np.testing.assert_allclose(e, [0.01, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(rot.attitude_error(r_d, r_d), 0.0, atol=1e-14)


def test_euler_rate_transform_inverse():
    for phi, theta in [(0.1, 0.2), (-1.0, 1.2), (2.0, -0.7)]:
        np.testing.assert_allclose(
            rot.tzyx(phi, theta) @ rot.tzyx_inverse(phi, theta), np.eye(3), atol=1e-12
        )


def test_skew_is_cross_product(rng):
    a, b = rng.normal(size=3), rng.normal(size=3)
    np.testing.assert_allclose(rot.skew(a) @ b, np.cross(a, b), atol=1e-14)
