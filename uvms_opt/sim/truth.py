"""What the true plant did at the recorded samples, computed once after the loop.

The loop (:meth:`uvms_opt.sim.Method.run`) records the true state ξ_k, ζ_k
and the delivered forces at every sample; the quantities derived from them
alone — the plant's acceleration, the lumped disturbance the controller faced,
the end-effector's pose and its errors against the reference — do not feed
back into the loop, so :func:`record_truth` computes them for all samples in
one compiled pass instead of one Python call per period. Each is the same
operation on the same numbers as a per-period evaluation: the results are
bit-identical to it (docs/model.md §11, "One control period and the seed").
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..model.currents import CurrentModel
from ..model.dynamics import _newton_euler_into, dynamics_workspace, forward_dynamics_into
from ..model.kinematics import relative_poses_into
from ..model.rotations import rotation_log, rzyx
from ..model.spatial import mm3, mv3
from ..model.uvms import UVMSModel
from .components import ReferenceSamples
from .result import SimulationResult

__all__ = ["record_truth"]


@njit(cache=True)
def _truth_kernel(
    xi: np.ndarray,
    zeta: np.ndarray,
    tau_delivered: np.ndarray,
    tau_prev: np.ndarray,
    v_c: np.ndarray,
    v_c_dot: np.ndarray,
    p_rot: np.ndarray,
    p_pos: np.ndarray,
    p_dh: np.ndarray,
    p_I_rb: np.ndarray,
    p_I_a: np.ndarray,
    p_I_total: np.ndarray,
    p_restoring: np.ndarray,
    p_D_quadratic: np.ndarray,
    p_D_lift: np.ndarray,
    p_link_hydro: np.ndarray,
    p_rho: float,
    p_strips: int,
    n_rot: np.ndarray,
    n_pos: np.ndarray,
    n_dh: np.ndarray,
    n_I_rb: np.ndarray,
    n_I_a: np.ndarray,
    n_restoring: np.ndarray,
    n_D_quadratic: np.ndarray,
    n_D_lift: np.ndarray,
    n_link_hydro: np.ndarray,
    n_rho: float,
    n_strips: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per sample k: δ_k (N, 6+n), R_E (N, 3, 3) and p_E (N, 3) of the plant (``p_*``).

    ζ̇_k is the plant's forward dynamics with the delivered τ_k and the current
    (v_c, v̇_c)_k; δ_k = ID*(ξ_k, ζ_k, ζ̇_k) − τ_{k−1} with the nominal (``n_*``)
    inverse dynamics in still water.
    """
    n, m = xi.shape
    delta = np.empty((n, m))
    rot_e = np.empty((n, 3, 3))
    pos_e = np.empty((n, 3))
    still = np.zeros(3)
    # forward_dynamics, inverse_dynamics and frame_poses on one scratch: the same operations
    ws = dynamics_workspace(m)
    p_rel_r, p_rel_p, wrench, work, rot = ws[0], ws[1], ws[2], ws[3], ws[4]
    n_rel_r, n_rel_p = np.empty_like(p_rel_r), np.empty_like(p_rel_p)
    zeta_dot = np.empty(m)
    force = np.empty(m)
    for k in range(n):
        x = xi[k]
        z = zeta[k]
        forward_dynamics_into(
            x, z, tau_delivered[k], v_c[k], v_c_dot[k], p_rot, p_pos, p_dh, p_I_rb, p_I_a,
            p_I_total, p_restoring, p_D_quadratic, p_D_lift, p_link_hydro, p_rho, p_strips,
            ws, zeta_dot,
        )  # fmt: skip
        relative_poses_into(x[6:], n_rot, n_pos, n_dh, n_rel_r, n_rel_p)
        _newton_euler_into(
            x, z, zeta_dot, still, still, n_rel_r, n_rel_p, n_I_rb, n_I_a, n_restoring,
            n_D_quadratic, n_D_lift, n_link_hydro, n_rho, n_strips, force, wrench, work, rot,
        )  # fmt: skip
        for i in range(m):
            delta[k, i] = force[i] - tau_prev[k, i]
        # {E}'s pose in {I}: frame_poses' products on the plant's relative poses at ξ_k
        # (forward_dynamics_into left them in the scratch)
        r_e = rzyx(x[3], x[4], x[5])
        p_e = x[:3].copy()
        for j in range(p_rel_r.shape[0]):
            p_e = p_e + mv3(r_e, p_rel_p[j])
            r_e = mm3(r_e, p_rel_r[j])
        rot_e[k] = r_e
        pos_e[k] = p_e
    return delta, rot_e, pos_e


@njit(cache=True)
def _logs(r: np.ndarray) -> np.ndarray:
    """rotation_log of each rotation (N, 3, 3): (N, 3)."""
    out = np.empty((r.shape[0], 3))
    for k in range(r.shape[0]):
        out[k] = rotation_log(r[k])
    return out


def record_truth(
    res: SimulationResult,
    plant_model: UVMSModel,
    current: CurrentModel,
    nominal: UVMSModel,
    samples: ReferenceSamples,
    n: int,
) -> None:
    """Fill ``delta_true``, ``ee_position``, ``ee_reference`` and the ee errors of samples < n.

    Reads ``res.time``, ``xi``, ``zeta``, ``tau_delivered`` and ``tau_applied``
    (τ_{k−1}: zeros at k = 0) of the first ``n`` samples, each finite (the
    loop stops before a runaway state). ``plant_model`` and ``current`` are
    the true plant's, ``nominal`` the controller's model, ``samples`` the
    end-effector reference.
    """
    if n == 0:
        return
    m = nominal.n_dof
    tau_prev = np.zeros((n, m))
    tau_prev[1:] = res.tau_applied[: n - 1]
    v_c, v_c_dot = current.samples(res.time[:n])
    p, q = plant_model._a, nominal._a
    delta, rot_e, pos_e = _truth_kernel(
        np.ascontiguousarray(res.xi[:n]), np.ascontiguousarray(res.zeta[:n]),
        np.ascontiguousarray(res.tau_delivered[:n]), tau_prev,
        np.ascontiguousarray(v_c, dtype=float), np.ascontiguousarray(v_c_dot, dtype=float),
        p.mount_rotation, p.mount_position, p.dh, p.I_rb, p.I_a, p.I_total, p.restoring,
        p.D_quadratic, p.D_lift, p.link_hydro, p.rho, p.strips,
        q.mount_rotation, q.mount_position, q.dh, q.I_rb, q.I_a, q.restoring,
        q.D_quadratic, q.D_lift, q.link_hydro, q.rho, q.strips,
    )  # fmt: skip
    position = samples.position[:n]
    res.delta_true[:n] = delta
    res.ee_position[:n] = pos_e
    res.ee_reference[:n] = position
    res.ee_error_position[:n] = [
        math.dist(a, b) for a, b in zip(pos_e.tolist(), position.tolist(), strict=True)
    ]
    # R_Edᵀ R_E per sample: numpy's matmul of each 3×3 slice, as one call
    relative = np.matmul(samples.rotation[:n].transpose(0, 2, 1), rot_e)
    res.ee_error_orientation[:n] = [math.hypot(*v) for v in _logs(relative).tolist()]
