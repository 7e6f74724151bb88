r"""The roll a configuration will take: the unactuated roll's static equilibrium.

Roll is not actuated (B_v has a zero roll row), so the plan cannot ask for roll
motion; the closed-form resolvers plan with the roll held at 0 (docs/model.md
§8). But when the arm swings out of the vehicle's plane of symmetry (q1 ≠ 0),
the arm's weight in water puts a roll moment on the vehicle that only the
restoring moment balances: the vehicle rolls, and the end-effector moves with
it. :class:`StaticRoll` gives the planner that roll, so the other eight
coordinates place the end-effector on its path *at the roll the vehicle will actually take*:

.. math::

    g_φ(ξ_d \text{ with } φ) = 0,

the roll row of the restoring forces g(ξ) of the planner's (nominal) model,
solved for φ by Newton's method from the current roll. The motion is slow, so
the static balance is what the plant settles to (docs/model.md §8).
"""

from __future__ import annotations

import numpy as np

from ..model.uvms import UVMSModel

__all__ = ["StaticRoll"]

_STEP = 1e-6  # finite-difference step of ∂g_φ/∂φ [rad]
_LIMIT = np.radians(30.0)  # an equilibrium further out is not the near one


class StaticRoll:
    """φ_eq(ξ): the roll at which the restoring roll moment vanishes.

    Parameters
    ----------
    model
        The planner's model (its restoring forces are used).
    iterations
        Newton steps from the configuration's current roll (the equilibrium
        moves little between planning steps: two or three are plenty).
    """

    def __init__(self, model: UVMSModel, iterations: int = 3) -> None:
        self.model = model.with_options(damping=False, lift=False)
        self.iterations = int(iterations)
        self._zero = np.zeros(model.n_dof)

    def moment(self, xi: np.ndarray) -> float:
        """g_φ(ξ) [N·m]: the roll moment that would hold ξ at rest (0 at equilibrium)."""
        return float(self.model.inverse_dynamics(xi, self._zero, self._zero)[3])

    def __call__(self, xi: np.ndarray) -> float:
        """φ_eq [rad] for the other coordinates of ξ (6+n,)."""
        x = np.array(xi, dtype=float)
        for _ in range(self.iterations):
            g = self.moment(x)
            x[3] += _STEP
            dg = (self.moment(x) - g) / _STEP
            x[3] -= _STEP
            if not dg > 0.0:  # g is the moment that holds the vehicle: it grows with φ
                break
            x[3] = float(np.clip(x[3] - g / dg, -_LIMIT, _LIMIT))
        return float(x[3])
