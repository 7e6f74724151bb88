"""How far the arm and the payload stay from the hull along a plan (a check, not a constraint).

The hull is the cylinder of the vehicle's ``length`` and ``diameter`` from the
parameter file, centred on {B}'s origin along x_B. Each link is its segment
between consecutive frame origins (link k from the origin of joint k's frame
to the next one's, the last to {E}), sampled at 11 points and thickened by
half its diameter; the payload is the end-effector origin. The clearance of
a point is its signed distance to the hull's surface (negative inside),
less the link's radius.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...model.uvms import UVMSModel

__all__ = ["HullClearance", "hull_clearance"]

_SAMPLES = 11


@dataclass(frozen=True, eq=False)
class HullClearance:
    """The clearance of each body over a plan.

    Attributes
    ----------
    bodies
        Names: ``link1`` … ``linkn``, ``payload``.
    distance
        (N, n + 1) [m]: the least clearance of each body at each sample
        (negative: inside the hull).
    """

    bodies: tuple[str, ...]
    distance: np.ndarray

    @property
    def minimum(self) -> float:
        """The least clearance over the plan and the bodies [m]."""
        return float(self.distance.min())

    def summary(self) -> dict[str, float]:
        """The least clearance of each body [m] (JSON-ready)."""
        return {b: float(self.distance[:, i].min()) for i, b in enumerate(self.bodies)}


def _signed_distance(p: np.ndarray, half_length: float, radius: float) -> np.ndarray:
    """Signed distance (…,) of points p (…, 3) in {B} to the finite cylinder's surface."""
    radial = np.hypot(p[..., 1], p[..., 2]) - radius
    axial = np.abs(p[..., 0]) - half_length
    outside = np.hypot(np.maximum(radial, 0.0), np.maximum(axial, 0.0))
    inside = np.minimum(np.maximum(radial, axial), 0.0)
    return outside + inside


def hull_clearance(model: UVMSModel, xi: np.ndarray) -> HullClearance:
    """The clearance of the links and the payload at each configuration of ``xi`` (N, 6+n)."""
    xi = np.atleast_2d(np.asarray(xi, dtype=float))
    v = model.params.vehicle
    links = model.params.manipulator.links
    n = model.n_joints
    half, radius = 0.5 * v.length, 0.5 * v.diameter
    out = np.empty((xi.shape[0], n + 1))
    s = np.linspace(0.0, 1.0, _SAMPLES)[:, None]
    for k, x in enumerate(xi):
        poses = model.frame_poses(x)  # {B}, link frames 1..n, {E}
        rot_b, origin = poses[0, :3, :3], poses[0, :3, 3]
        pts = (poses[1:, :3, 3] - origin) @ rot_b  # in {B}, (n + 1, 3)
        for j in range(n):
            seg = pts[j] + s * (pts[j + 1] - pts[j])
            d = _signed_distance(seg, half, radius) - 0.5 * links[j].diameter
            out[k, j] = d.min()
        out[k, n] = _signed_distance(pts[n], half, radius)
    bodies = (*(f"link{j + 1}" for j in range(n)), "payload")
    return HullClearance(bodies, out)
