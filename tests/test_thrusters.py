import numpy as np
import pytest

from uvms_opt.model.thrusters import thruster_matrix


def printed_pinv(r1, r2, r3, r4, r5):
    """B_v^+ as printed in Appendix A."""
    s12, s34 = r1 + r2, r3 + r4
    return np.array(
        [
            [r2 / s12, -r5 / s12, 0, 0, 0, 1 / s12],
            [r1 / s12, r5 / s12, 0, 0, 0, -1 / s12],
            [0, 0, r4 / s34, 0, 1 / s34, 0],
            [0, 0, r3 / s34, 0, -1 / s34, 0],
            [0, 1, 0, 0, 0, 0],
        ]
    )


def test_pinv_equals_printed(model):
    r = model.params.thrusters.r
    np.testing.assert_allclose(np.linalg.pinv(thruster_matrix(r)), printed_pinv(*r), atol=1e-14)
    np.testing.assert_allclose(model.thrusters.B_pinv[:5, :6], printed_pinv(*r), atol=1e-14)


def test_actuation_shapes_and_roll_unactuated(model):
    th = model.thrusters
    assert th.B.shape == (9, 8)
    assert th.B_pinv.shape == (8, 9)
    assert not th.actuated[3]
    assert th.actuated.sum() == 8
    np.testing.assert_allclose(th.B_pinv @ th.B, np.eye(8), atol=1e-14)


def test_saturation_and_lag(model):
    th = model.thrusters
    cmd = np.array([100, -100, 10, 0, 0, 5, -5, 1.0])
    sat = th.saturate(cmd)
    np.testing.assert_allclose(sat, [60, -60, 10, 0, 0, 3, -3, 1])
    delivered = np.zeros(8)
    dt = 0.005
    for _ in range(200):  # 1 s = 20 time constants
        delivered = th.lag_step(delivered, cmd, dt)
    np.testing.assert_allclose(delivered[:5], 0.95 * sat[:5], rtol=1e-8)
    np.testing.assert_allclose(delivered[5:], sat[5:])
    # One time constant reaches 1 − 1/e of the step.
    d = np.zeros(8)
    for _ in range(10):
        d = th.lag_step(d, cmd, dt)
    assert d[0] == pytest.approx(0.95 * 60 * (1 - np.exp(-1)), rel=1e-9)


def test_bad_shape_named(model):
    with pytest.raises(ValueError, match="f_td"):
        model.thrusters.saturate(np.zeros(5))
