"""Closed-form redundancy resolution: (6), the comparative c2 (41), the proposed c1 (7).

All act on the *actuated* coordinates only: roll is not actuated, so the roll
column of J and J_s and the roll row and column of W and K_ζ are dropped and
the planned roll rate is 0 (SPEC §6). With ``a`` the actuated index set,

* pinv, (6):   ``ζ_a = J_a^+ v_E``, ``J^+ = Jᵀ (J Jᵀ)^{-1}``;
* c2, (41):    ``ζ_a = J_W^+ v_E + N J_s^+ v_s``;
* c1, (7):     ``(I + N α K_ζ) ζ_a = J_W^+ v_E + N J_s^+ v_s`` — the ζ inside the
  bracket of (7) is the velocity being computed, so (7) is solved implicitly;

with ``J_W^+ = W^{-1} Jᵀ (J W^{-1} Jᵀ)^{-1}``, ``N = I − J_W^+ J`` (J N = 0
keeps the primary task), J_s^+ the Moore–Penrose inverse (J_s loses rank: its
three Euler rows depend on the two actuated body rates q, r only), v_E and v_s
the task targets of :mod:`.tasks`.
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np
from numba import njit

from ..exceptions import DimensionError, ParameterError

__all__ = [
    "ClosedFormResolver",
    "Variant",
    "WReading",
    "paper_motion_distribution",
    "weighted_pseudoinverse",
]


class Variant(StrEnum):
    """Which closed form."""

    PINV = "pinv"
    """Plain pseudo-inverse (6)."""
    C1 = "c1"
    """Proposed (7): weighted pseudo-inverse, coordination task, implicit self-motion."""
    C2 = "c2"
    """Comparative (41): (7) without the self-motion term."""
    C1_EXPLICIT = "c1_explicit"
    """(7) with ζ of the previous step in the bracket — the rejected reading (SPEC §6)."""


class WReading(StrEnum):
    """How the matrix printed in (40) is read."""

    WEIGHT = "weight"
    """The printed matrix is W (default, SPEC §6)."""
    INVERSE = "inverse"
    """The printed matrix is W^{-1}, as labelled (diverges, SPEC §6)."""


def paper_motion_distribution() -> np.ndarray:
    """The 9×9 matrix printed in (40) (SPEC §6).

    Rows 1–3 ``[0.02 I, 0, 0]``, rows 4–6 ``[W1, 0.4 I, 0]``, rows 7–9
    ``[W2, 0, 0.98 I]``, W1 = [[0,0,0],[0,0,0.2],[0,0.35,0]],
    W2 = [[0,0.25,0],[0,0,0.5],[0,0,0]].
    """
    w = np.zeros((9, 9))
    w[:3, :3] = 0.02 * np.eye(3)
    w[3:6, :3] = np.array([[0, 0, 0], [0, 0, 0.2], [0, 0.35, 0]])
    w[3:6, 3:6] = 0.4 * np.eye(3)
    w[6:9, :3] = np.array([[0, 0.25, 0], [0, 0, 0.5], [0, 0, 0]])
    w[6:9, 6:9] = 0.98 * np.eye(3)
    return w


RCOND = 1e-10
"""Relative singular-value cut of the pseudo-inverses (exact rank loss only)."""


@njit(cache=True)
def weighted_pseudoinverse(jac: np.ndarray, w_inv: np.ndarray) -> np.ndarray:
    """J_W^+ = W^{-1} Jᵀ (J W^{-1} Jᵀ)^+, shape (m, k) for J (k, m).

    With J of full row rank, (·)^+ is the inverse and J J_W^+ = I. Without
    roll, J loses rank where no actuated coordinate turns the end-effector
    about one axis (q1 = 0: the arm's joint axes and the vehicle's pitch and
    yaw axes span no rotation about x_B); the Moore–Penrose inverse of the
    k×k matrix then leaves that unreachable component out, and
    N = I − J_W^+ J remains a projector with J N = 0.
    """
    a = jac @ w_inv @ jac.T
    return w_inv @ jac.T @ np.linalg.pinv(a, RCOND)


@njit(cache=True)
def _resolve(
    mode: int,
    index: np.ndarray,
    jac_full: np.ndarray,
    w_inv: np.ndarray,
    v_e: np.ndarray,
    jac_s_full: np.ndarray,
    v_s: np.ndarray,
    damping_full: np.ndarray,
    zeta_prev_full: np.ndarray,
) -> np.ndarray:
    """Kernel of :class:`ClosedFormResolver`: ζ (6+n,) resolved on the coordinates ``index``.

    ``mode``: 0 pinv, 1 c1, 2 c2, 3 c1 explicit.
    """
    m = index.shape[0]
    jac = np.empty((jac_full.shape[0], m))
    jac_s = np.empty((jac_s_full.shape[0], m))
    damping = np.empty(m)
    zeta_prev = np.empty(m)
    for j in range(m):
        jac[:, j] = jac_full[:, index[j]]
        jac_s[:, j] = jac_s_full[:, index[j]]
        damping[j] = damping_full[index[j]]
        zeta_prev[j] = zeta_prev_full[index[j]]
    out = np.zeros(jac_full.shape[1])
    out[index] = _resolve_reduced(mode, jac, w_inv, v_e, jac_s, v_s, damping, zeta_prev)
    return out


@njit(cache=True)
def _resolve_reduced(
    mode: int,
    jac: np.ndarray,
    w_inv: np.ndarray,
    v_e: np.ndarray,
    jac_s: np.ndarray,
    v_s: np.ndarray,
    damping: np.ndarray,
    zeta_prev: np.ndarray,
) -> np.ndarray:
    m = jac.shape[1]
    if mode == 0:
        return np.linalg.pinv(jac, RCOND) @ v_e
    jw = weighted_pseudoinverse(jac, w_inv)
    null = np.eye(m) - jw @ jac
    rhs = jw @ v_e + null @ (np.linalg.pinv(jac_s, RCOND) @ v_s)
    if mode == 2:
        return rhs
    if mode == 3:
        return rhs - null @ (damping * zeta_prev)
    lhs = np.eye(m) + null * damping.reshape(1, m)
    return np.linalg.solve(lhs, rhs)


_MODES = {Variant.PINV: 0, Variant.C1: 1, Variant.C2: 2, Variant.C1_EXPLICIT: 3}


class ClosedFormResolver:
    """A closed-form resolver of one :class:`Variant` on the actuated coordinates.

    Parameters
    ----------
    variant
        pinv, c1, c2 (or the rejected c1_explicit).
    actuated
        Boolean mask (6+n,) of the coordinates the plan may move (roll False).
    w_printed
        The (6+n, 6+n) matrix of (40) (:func:`paper_motion_distribution`).
    w_reading
        Whether ``w_printed`` is W (default) or W^{-1}.
    """

    def __init__(
        self,
        variant: Variant | str,
        actuated: np.ndarray,
        w_printed: np.ndarray,
        w_reading: WReading | str = WReading.WEIGHT,
    ) -> None:
        self.variant = Variant(variant)
        self.w_reading = WReading(w_reading)
        self.actuated = np.asarray(actuated, dtype=bool)
        self._index = np.flatnonzero(self.actuated)
        m = self.actuated.shape[0]
        w = np.asarray(w_printed, dtype=float)
        if w.shape != (m, m):
            raise DimensionError("W", (m, m), w.shape)
        w_a = w[np.ix_(self.actuated, self.actuated)]
        if self.w_reading is WReading.WEIGHT:
            try:
                w_a = np.linalg.inv(w_a)
            except np.linalg.LinAlgError as exc:
                raise ParameterError("W", "the motion-distribution matrix is singular") from exc
        self.w_inverse = np.ascontiguousarray(w_a)
        """W^{-1} on the actuated coordinates, shape (m, m)."""
        self._no_task = np.zeros((1, m))
        self._no_target = np.zeros(1)

    def resolve(
        self,
        jac: np.ndarray,
        v_e: np.ndarray,
        jac_s: np.ndarray | None = None,
        v_s: np.ndarray | None = None,
        damping: np.ndarray | None = None,
        zeta_prev: np.ndarray | None = None,
    ) -> np.ndarray:
        """Planned velocity ζ_d (6+n,), zero on the unactuated coordinates.

        Parameters
        ----------
        jac
            Primary-task Jacobian J (6, 6+n).
        v_e
            Primary target ẋ_Ed − K_f e_E (6,).
        jac_s, v_s
            Secondary Jacobian J_s (5, 6+n) and target η̇_sd − K_s e_s (5,);
            needed by c1 and c2.
        damping
            α(t) K_ζ (6+n,), needed by c1.
        zeta_prev
            Previous planned velocity (6+n,), needed by c1_explicit only.
        """
        mode = _MODES[self.variant]
        if mode != 0 and (jac_s is None or v_s is None):
            raise ParameterError("secondary task", f"{self.variant.value} needs J_s and v_s")
        if mode in (1, 3) and damping is None:
            raise ParameterError("damping", f"{self.variant.value} needs alpha(t) K_zeta")
        m = self.actuated.shape[0]
        return _resolve(
            mode,
            self._index,
            jac,
            self.w_inverse,
            v_e,
            jac_s if jac_s is not None else self._no_task,
            v_s if v_s is not None else self._no_target,
            damping if damping is not None else np.zeros(m),
            zeta_prev if zeta_prev is not None else np.zeros(m),
        )

    def generalized_inverse(self, jac: np.ndarray) -> np.ndarray:
        """J^+ (pinv) or J_W^+ (c1, c2) on the actuated columns, shape (m, 6)."""
        j_a = np.ascontiguousarray(jac[:, self._index])
        if self.variant is Variant.PINV:
            return np.linalg.pinv(j_a, rcond=RCOND)
        return weighted_pseudoinverse(j_a, self.w_inverse)

    def null_space_projector(self, jac: np.ndarray) -> np.ndarray:
        """N = I − J^+ J on the actuated coordinates, shape (m, m)."""
        j_a = jac[:, self._index]
        return np.eye(j_a.shape[1]) - self.generalized_inverse(jac) @ j_a
