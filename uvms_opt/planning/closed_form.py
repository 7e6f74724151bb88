"""Closed-form redundancy resolution: (6), the comparative c2 (41), the proposed c1 (7).

The resolvers act on the *actuated* coordinates only (roll is not actuated: its
column of J and J_s and its row and column of W and K_ζ are dropped, the planned
roll rate is 0). Their inverses are evaluated through the singular value
decomposition of J, which stays accurate through the rank loss of the roll-free
J at q1 = 0, with an optional singularity-robust damping near it
(docs/model.md §8, "Through the q1 = 0 rank loss").
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np
from numba import njit

from ..exceptions import DimensionError, ParameterError

__all__ = [
    "PROJECTORS",
    "RCOND",
    "ClosedFormResolver",
    "Variant",
    "WReading",
    "paper_motion_distribution",
    "robust_inverse",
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
    """(7) with ζ of the previous step in the bracket — the rejected reading (docs/model.md §8)."""


class WReading(StrEnum):
    """How the matrix printed in (40) is read."""

    WEIGHT = "weight"
    """The printed matrix is W (default, docs/model.md §8)."""
    INVERSE = "inverse"
    """The printed matrix is W^{-1}, as labelled (docs/model.md §8)."""


PROJECTORS = ("exact", "damped")
"""Null-space projectors of :class:`ClosedFormResolver`: the exact N (J N = 0), or
``I − J_W^# J`` with the damped inverse (not a projector where the damping acts)."""


def paper_motion_distribution() -> np.ndarray:
    """The 9×9 matrix printed in (40).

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
    """J_W^+ = W^{-1} Jᵀ (J W^{-1} Jᵀ)^+ as printed, shape (m, k) for J (k, m).

    The textbook evaluation through the normal equations: J W^{-1} Jᵀ squares
    the condition number of J, so next to a rank loss its smallest singular
    value falls under the cut ``RCOND`` long before J's does and the result
    switches rank there. The resolvers use :func:`robust_inverse`, equal to
    this one to rounding where J is well conditioned.
    """
    a = jac @ w_inv @ jac.T
    return w_inv @ jac.T @ np.linalg.pinv(a, RCOND)


@njit(cache=True)
def _solve_small(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The solution x (n, p) of ``a x = b``, a (n, n) small and dense, by Gauss with pivoting.

    At these sizes (n ≤ 9) LAPACK's call overhead is several times the work;
    an exactly zero pivot raises ZeroDivisionError.
    """
    n = a.shape[0]
    p = b.shape[1]
    lu = a.copy()
    x = b.copy()
    for c in range(n):
        piv = c
        for r in range(c + 1, n):
            if abs(lu[r, c]) > abs(lu[piv, c]):
                piv = r
        if piv != c:
            for j in range(n):
                lu[c, j], lu[piv, j] = lu[piv, j], lu[c, j]
            for j in range(p):
                x[c, j], x[piv, j] = x[piv, j], x[c, j]
        for r in range(c + 1, n):
            f = lu[r, c] / lu[c, c]
            for j in range(c + 1, n):
                lu[r, j] -= f * lu[c, j]
            for j in range(p):
                x[r, j] -= f * x[c, j]
    for c in range(n - 1, -1, -1):
        for j in range(p):
            acc = x[c, j]
            for k in range(c + 1, n):
                acc -= lu[c, k] * x[k, j]
            x[c, j] = acc / lu[c, c]
    return x


@njit(cache=True)
def _singular_parts(
    jac: np.ndarray, threshold: float, damping: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """U_r (k, r), V_rᵀ (r, m), g (r,) and g σ (r,) of the thin SVD J = U Σ Vᵀ.

    r counts the singular values above ``RCOND`` σ_1; g_i = 1/σ_i, or
    σ_i/(σ_i² + λ_i²) with λ_i² = λ_max²(1 − (σ_i/ε)²) where σ_i < ε.
    """
    u, s, vt = np.linalg.svd(jac, full_matrices=False)
    k = s.shape[0]
    rank = 0
    while rank < k and s[rank] > RCOND * s[0]:
        rank += 1
    gain = np.empty(rank)
    for i in range(rank):
        if damping > 0.0 and s[i] < threshold:
            ratio = s[i] / threshold
            gain[i] = s[i] / (s[i] * s[i] + damping * damping * (1.0 - ratio * ratio))
        else:
            gain[i] = 1.0 / s[i]
    return np.ascontiguousarray(u[:, :rank]), np.ascontiguousarray(vt[:rank]), gain, gain * s[:rank]


@njit(cache=True)
def _weighted_factors(
    jac: np.ndarray, w_inv: np.ndarray, threshold: float, damping: float, damped_projector: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """U_r, g, V_rᵀ, p, B = W^{-1} V_r (m, r) and G = V_rᵀ W^{-1} V_r (r, r) of J (k, m).

    ``J_W^# = B G^{-1} diag(g) U_rᵀ`` and ``N = I − B G^{-1} diag(p) V_rᵀ``, with
    p = 1 (the N of (41)) or p = g σ (``damped_projector``: ``I − J_W^# J``). Σ
    cancels from N, which is as accurate as the row space V_r: no squared
    condition number as in the normal equations J W^{-1} Jᵀ.
    """
    u_r, v_r, gain, gain_sigma = _singular_parts(jac, threshold, damping)
    proj = gain_sigma if damped_projector else np.ones(gain.shape[0])
    b = w_inv @ np.ascontiguousarray(v_r.T)
    return u_r, gain, v_r, proj, b, v_r @ b


@njit(cache=True)
def _null_and_inverse(
    jac: np.ndarray,
    w_inv: np.ndarray,
    targets: np.ndarray,
    threshold: float,
    damping: float,
    damped_projector: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """(N (m, m), J_W^# ``targets`` (m, p)) for J (k, m) and targets (k, p)."""
    m = jac.shape[1]
    u_r, gain, v_r, proj, b, g = _weighted_factors(jac, w_inv, threshold, damping, damped_projector)
    rank = gain.shape[0]
    rhs = np.empty((rank, m + targets.shape[1]))
    rhs[:, :m] = proj.reshape(rank, 1) * v_r
    rhs[:, m:] = gain.reshape(rank, 1) * (u_r.T @ targets)
    sol = b @ _solve_small(g, rhs)  # (m, m + p)
    return np.eye(m) - sol[:, :m], np.ascontiguousarray(sol[:, m:])


@njit(cache=True)
def robust_inverse(
    jac: np.ndarray,
    w_inv: np.ndarray,
    threshold: float = 0.0,
    damping: float = 0.0,
    damped_projector: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """The weighted inverse J_W^# (m, k) and the null-space projector N (m, m) of J (k, m).

    Evaluated from the SVD of J (r singular values above ``RCOND``): N is the
    projector onto the null space of J along ``range(W^{-1} Jᵀ)`` — the
    N = I − J_W^+ J of (41), with J N = 0 — and J_W^# = (I − N) J^#, J^# the
    pseudo-inverse of J damped on the singular values below ``threshold`` (ε)
    with at most ``damping`` (λ_max): g = σ/(σ² + λ²), λ² = λ_max²(1 − (σ/ε)²).
    Without damping J_W^# is the J_W^+ of (7)/(41) (J J_W^+ = I where J has
    full rank). ``damped_projector`` returns ``I − J_W^# J`` instead of N.

    Parameters
    ----------
    jac
        J (k, m), C-contiguous.
    w_inv
        W^{-1} (m, m).
    threshold, damping
        ε and λ_max (≥ 0); both > 0 for the damping to act.
    damped_projector
        Whether N is built from the damped inverse.
    """
    null, jw = _null_and_inverse(
        jac, w_inv, np.eye(jac.shape[0]), threshold, damping, damped_projector
    )
    return jw, null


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
    robust: np.ndarray,
) -> np.ndarray:
    """Kernel of :class:`ClosedFormResolver`: ζ (6+n,) resolved on the coordinates ``index``.

    ``mode``: 0 pinv, 1 c1, 2 c2, 3 c1 explicit; ``robust``: [ε, λ_max, damped projector].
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
    out[index] = _resolve_reduced(
        mode, jac, w_inv, v_e, jac_s, v_s, damping, zeta_prev, robust[0], robust[1],
        robust[2] > 0.0,
    )  # fmt: skip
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
    threshold: float,
    sr_damping: float,
    damped_projector: bool,
) -> np.ndarray:
    m = jac.shape[1]
    if mode == 0:
        u_r, v_r, gain, _ = _singular_parts(jac, threshold, sr_damping)
        return v_r.T @ (gain * (u_r.T @ v_e))
    y = np.linalg.pinv(jac_s, RCOND) @ v_s  # J_s^+ v_s
    if mode == 2:  # J_W^# v_E + N y = y + B G^{-1} (diag(g) U_rᵀ v_E − diag(p) V_rᵀ y)
        u_r, gain, v_r, proj, b, g = _weighted_factors(
            jac, w_inv, threshold, sr_damping, damped_projector
        )
        c = gain * (u_r.T @ v_e) - proj * (v_r @ y)
        return y + b @ _solve_small(g, c.reshape(c.shape[0], 1)).reshape(c.shape[0])
    targets = np.ascontiguousarray(v_e.reshape(v_e.shape[0], 1))
    null, x = _null_and_inverse(jac, w_inv, targets, threshold, sr_damping, damped_projector)
    rhs = x.reshape(m) + null @ y
    if mode == 3:
        return rhs - null @ (damping * zeta_prev)
    lhs = np.eye(m) + null * damping.reshape(1, m)
    return _solve_small(lhs, rhs.reshape(m, 1)).reshape(m)


_MODES = {Variant.PINV: 0, Variant.C1: 1, Variant.C2: 2, Variant.C1_EXPLICIT: 3}


def _unit_interval(value: float, name: str) -> float:
    """A finite float in [0, 1]."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
        raise ParameterError(name, f"expected a number in [0, 1], got {value!r}")
    x = float(value)
    if not 0.0 <= x <= 1.0:
        raise ParameterError(name, f"must lie in [0, 1], got {x}")
    return x


class ClosedFormResolver:
    r"""A closed-form resolver of one :class:`Variant` on the actuated coordinates.

    With ``a`` the actuated index set, J, J_s restricted to its columns,

    * pinv, (6):   ``ζ_a = J^# v_E``;
    * c2, (41):    ``ζ_a = J_W^# v_E + N J_s^+ v_s``;
    * c1, (7):     ``(I + N α K_ζ) ζ_a = J_W^# v_E + N J_s^+ v_s`` — the ζ inside
      the bracket of (7) is the velocity being computed, so (7) is solved
      implicitly;

    with J_W^# and N of :func:`robust_inverse` (J_W^# = W^{-1} Jᵀ (J W^{-1} Jᵀ)^{-1}
    and N = I − J_W^+ J without damping), J_s^+ the Moore–Penrose inverse (J_s
    loses rank: its three Euler rows depend on the two actuated body rates q, r
    only), v_E and v_s the task targets of :mod:`.tasks`.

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
    singular_threshold
        ε in [0, 1]: the damping acts on the singular values of J below it.
    singular_damping
        λ_max in [0, 1]: the damping at a zero singular value,
        λ² = λ_max² (1 − (σ/ε)²) for σ < ε. ε and λ_max are both 0 (default:
        no damping) or both > 0.
    singular_projector
        ``"exact"`` (default, N with J N = 0) or ``"damped"`` (I − J_W^# J).
    """

    def __init__(
        self,
        variant: Variant | str,
        actuated: np.ndarray,
        w_printed: np.ndarray,
        w_reading: WReading | str = WReading.WEIGHT,
        singular_threshold: float = 0.0,
        singular_damping: float = 0.0,
        singular_projector: str = "exact",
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
        self._metric_inverse = (
            self.w_inverse if self.variant is not Variant.PINV else np.eye(w_a.shape[0])
        )
        eps = _unit_interval(singular_threshold, "singular_threshold")
        lam = _unit_interval(singular_damping, "singular_damping")
        if (eps > 0.0) != (lam > 0.0):
            raise ParameterError(
                "singular_damping",
                f"0 with singular_threshold = 0 (no damping), or both > 0; got {lam} and {eps}",
            )
        if singular_projector not in PROJECTORS:
            raise ParameterError(
                "singular_projector",
                f"expected one of {list(PROJECTORS)}, got {singular_projector!r}",
            )
        self.singular_threshold = eps
        """ε of the damping (0: none)."""
        self.singular_damping = lam
        """λ_max of the damping (0: none)."""
        self.singular_projector = singular_projector
        """``"exact"`` or ``"damped"``."""
        self._robust = np.array([eps, lam, 1.0 if singular_projector == "damped" else 0.0])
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
            self._robust,
        )

    def generalized_inverse(self, jac: np.ndarray) -> np.ndarray:
        """J^# (pinv) or J_W^# (c1, c2) on the actuated columns, shape (m, 6)."""
        j_a = np.ascontiguousarray(jac[:, self._index])
        return robust_inverse(j_a, self._metric_inverse, *self._settings())[0]

    def null_space_projector(self, jac: np.ndarray) -> np.ndarray:
        """N on the actuated coordinates (exact: I − J_W^+ J, J N = 0), shape (m, m)."""
        j_a = np.ascontiguousarray(jac[:, self._index])
        return robust_inverse(j_a, self._metric_inverse, *self._settings())[1]

    def _settings(self) -> tuple[float, float, bool]:
        return self.singular_threshold, self.singular_damping, self.singular_projector == "damped"
