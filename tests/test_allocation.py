"""The pseudo-inverse allocation (32) behind the allocator contract."""

import numpy as np
import pytest

import uvms_opt
from uvms_opt.allocation import Allocator, PseudoInverseAllocator
from uvms_opt.exceptions import DimensionError


@pytest.fixture()
def allocator(model: uvms_opt.UVMSModel) -> Allocator:
    return PseudoInverseAllocator(model.thrusters)


def test_reproduces_b_pinv_when_no_bound_is_active(
    allocator: Allocator, rng: np.random.Generator
) -> None:
    th = allocator.thrusters
    for _ in range(20):
        u_c = rng.uniform(-5.0, 5.0, 9) * np.array([4, 4, 4, 1, 1, 1, 0.2, 0.2, 0.2])
        res = allocator.allocate(u_c)
        np.testing.assert_allclose(res.f_td, th.B_pinv @ u_c, atol=1e-12)
        assert res.status == "ok" and res.ok and not res.saturated.any()
        # every realizable component is realized; roll is dropped
        realized = u_c.copy()
        realized[3] = 0.0
        np.testing.assert_allclose(res.tau, realized, atol=1e-10)
        np.testing.assert_allclose(res.residual, 0.0, atol=1e-10)


def test_never_commands_outside_the_bounds(allocator: Allocator, rng: np.random.Generator) -> None:
    th = allocator.thrusters
    hit = 0
    for _ in range(200):
        u_c = rng.normal(0.0, 1.0, 9) * np.array([150, 150, 150, 5, 30, 30, 6, 6, 6])
        res = allocator.allocate(u_c)
        assert np.all(res.f_td <= th.upper) and np.all(res.f_td >= th.lower)
        np.testing.assert_allclose(res.tau, th.B @ res.f_td)
        if res.status == "saturated":
            hit += 1
            assert res.saturated.any()
            assert np.abs(res.residual).max() > 0.0
    assert hit > 50


def test_roll_only_command_allocates_nothing(allocator: Allocator) -> None:
    u_c = np.zeros(9)
    u_c[3] = 10.0
    res = allocator.allocate(u_c)
    np.testing.assert_allclose(res.f_td, 0.0, atol=1e-12)
    assert res.residual[3] == 0.0


def test_bad_shape_names_the_argument(allocator: Allocator) -> None:
    with pytest.raises(DimensionError, match="u_c"):
        allocator.allocate(np.zeros(8))
