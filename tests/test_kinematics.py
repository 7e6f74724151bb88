import numpy as np
import pytest
from conftest import random_state

from uvms_opt.model.rotations import rotation_log


def test_initial_end_effector_position(model):
    xi, _ = model.initial_state()
    pose = model.forward_kinematics(xi)
    # docs/model.md §2: link 3 hangs straight down, the end-effector at (0.85, 0, 0.76) m in {B}.
    np.testing.assert_allclose(pose[:3, 3], [0.85, 0.0, 0.76], atol=1e-3)
    np.testing.assert_allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3), atol=1e-12)


def test_joint1_turns_about_minus_z_body(model):
    # docs/model.md §2, mount: R_0^B = Rx(180°), joint 1 turns about −z_B.
    xi, _ = model.initial_state()
    poses = model.frame_poses(xi)
    np.testing.assert_allclose(poses[1][:3, 2], [0.0, 0.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(poses[1][:3, 3], [0.6, 0.0, 0.2], atol=1e-12)


@pytest.mark.parametrize("trial", range(10))
def test_jacobian_matches_finite_differences(model, rng, trial):
    xi, zeta = random_state(rng)
    jac = model.jacobian(xi)
    xi_dot = model.xi_dot(xi, zeta)
    h = 1e-6
    plus = model.forward_kinematics(xi + h * xi_dot)
    minus = model.forward_kinematics(xi - h * xi_dot)
    p_dot = (plus[:3, 3] - minus[:3, 3]) / (2 * h)
    omega = rotation_log(plus[:3, :3] @ minus[:3, :3].T) / (2 * h)
    np.testing.assert_allclose(jac[:3] @ zeta, p_dot, atol=1e-7)
    np.testing.assert_allclose(jac[3:] @ zeta, omega, atol=1e-7)


def test_state_transform_inverts(model, rng):
    for _ in range(10):
        xi, zeta = random_state(rng)
        np.testing.assert_allclose(
            model.state_transform(xi) @ model.xi_dot(xi, zeta), zeta, atol=1e-12
        )


def test_state_transform_inverse_into_rewrites_only_its_blocks(model, rng):
    # the EKF reuses one buffer for J_xi^-1 at successive states: each fill must equal a
    # fresh state_transform_inverse, whatever state the buffer held before
    from uvms_opt.model.kinematics import state_transform_inverse, state_transform_inverse_into

    out = np.eye(model.n_dof)
    for _ in range(5):
        xi, _ = random_state(rng)
        state_transform_inverse_into(xi, out)
        np.testing.assert_array_equal(out, state_transform_inverse(xi))


def test_task_jacobian_maps_to_euler_and_joint_rates(model, rng):
    xi, zeta = random_state(rng)
    js = model.task_jacobian(xi)
    xi_dot = model.xi_dot(xi, zeta)
    np.testing.assert_allclose(js @ zeta, np.concatenate([xi_dot[3:6], xi_dot[6:8]]), atol=1e-12)


def test_bad_shape_is_named(model):
    with pytest.raises(ValueError, match="xi: expected shape"):
        model.jacobian(np.zeros(8))


def test_pitch_leaves_the_null_space_once_the_arm_swings(model):
    """With the arm swung by q1, a vehicle pitch rolls the end-effector, which no
    joint of the 3-DOF arm can undo: the pitch rate drops out of the end-effector
    task's null space over the actuated velocities (roll fixed). At q1 = 0 the
    end-effector roll row is lost instead (rank 5) and pitch is free. This is why
    the line's holding optima, pitched at q1 = 0, cannot be reached online once the
    heading and q1 turn with the path (docs/results.md, "Energy")."""
    actuated = [0, 1, 2, 4, 5, 6, 7, 8]  # ζ without the roll rate p
    for q1_deg, rank in ((0.0, 5), (28.0, 6)):
        xi = np.radians([0.0, 0.0, 0.0, 0.0, -1.0, 27.0, q1_deg, -88.0, -1.0])
        xi[:3] = 0.0
        a = model.jacobian(xi)[:, actuated]
        _, s, vt = np.linalg.svd(a)
        assert int((s > 1e-9 * s[0]).sum()) == rank
        null = vt[rank:].T  # (8, 8 - rank), body velocities
        pitch_rate = (model.state_transform(xi)[:, actuated] @ null)[4]  # θ̇ along each
        if rank == 5:
            assert np.abs(pitch_rate).max() > 0.1
        else:
            assert np.abs(pitch_rate).max() < 1e-9
