"""The compiled kernels of the hierarchical QP: a level's QP, the shortcut cascade, row checks.

numba kernels on flat arrays (no Python objects), so the strict cascade can
answer every level whose unconstrained optimum is feasible in one call.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["FEAS_TOL", "cascade", "checked_cascade", "level_qp", "n_active", "unconstrained"]

FEAS_TOL = 1e-9
"""Added to h_z below the top level [constraint units]: the optimum above lies on its
active rows up to rounding, and strict backends must still find z = 0 feasible."""
_FEAS_TOL = FEAS_TOL


@njit(cache=True)
def level_qp(
    A: np.ndarray,
    b: np.ndarray,
    origin: np.ndarray,
    basis: np.ndarray,
    anchor: np.ndarray,
    top: bool,
    rcond: float,
    reg: float,
    lb: np.ndarray,
    ub: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, np.ndarray, np.ndarray, np.ndarray, bool]:
    """Level ``½‖A(o + Z z) − b‖²`` as a QP in z, with its constraints and shortcut.

    From the eigen-decomposition ``(AZ)ᵀ(AZ) = V diag(s²) Vᵀ``: directions
    with ``s² ≤ rcond · s_1²`` are left free, held near ``anchor`` by
    ``½ μ ‖V_fᵀ(z − z_a)‖²`` (``μ = reg · s_1²``, ``z_a = Zᵀ(anchor − o)``)
    so that P is definite; the objective is projected off them.

    Returns P (d, d), q (d,), the next basis Z V_f (n, d − r), the rank r,
    the rows ``G_z z ≤ h_z`` of every hard constraint on ``o + Z z`` (empty for
    the top level, whose box and rows apply to z = ζ directly; non-finite rows
    dropped; h_z + _FEAS_TOL), the unconstrained minimizer ``−P^{-1} q`` and
    whether it satisfies every row.
    """
    az = A.copy() if top else np.ascontiguousarray(A @ basis)
    r = b - A @ origin
    d = az.shape[1]
    lam, v = np.linalg.eigh(az.T @ az)  # ascending
    lam = lam[::-1].copy()
    v = np.ascontiguousarray(v[:, ::-1])
    rank = 0
    if d > 0 and lam[0] > 0.0:
        cut = rcond * lam[0]
        for i in range(d):
            if lam[i] > cut:
                rank += 1
    mu = reg * (lam[0] if rank > 0 else 1.0)
    ev = np.full(d, mu)
    ev[:rank] = lam[:rank]
    P = (v * ev) @ v.T
    P = 0.5 * (P + P.T)
    vr = np.ascontiguousarray(v[:, :rank])
    vf = np.ascontiguousarray(v[:, rank:])
    z_a = (anchor - origin) if top else np.ascontiguousarray(basis.T) @ (anchor - origin)
    q = -(vr @ (vr.T @ (az.T @ r))) - mu * (vf @ (vf.T @ z_a))
    nxt = vf.copy() if top else basis @ vf
    x = -(v @ ((v.T @ q) / ev))
    feasible = True
    if top:
        for i in range(d):  # "not <=": a NaN row is not satisfied
            if not (lb[i] <= x[i] and x[i] <= ub[i]):
                feasible = False
        for i in range(G.shape[0]):
            if not G[i] @ x <= h[i]:
                feasible = False
        return P, q, nxt, rank, np.zeros((0, d)), np.zeros(0), x, feasible
    n = basis.shape[0]
    m = G.shape[0]
    gz = np.empty((2 * n + m, d))
    hz = np.empty(2 * n + m)
    k = 0
    for i in range(n):
        if np.isfinite(ub[i]):
            gz[k] = basis[i]
            hz[k] = ub[i] - origin[i] + _FEAS_TOL
            k += 1
        if np.isfinite(lb[i]):
            gz[k] = -basis[i]
            hz[k] = origin[i] - lb[i] + _FEAS_TOL
            k += 1
    if m > 0:
        gb = G @ basis
        go = G @ origin
        for i in range(m):
            gz[k] = gb[i]
            hz[k] = h[i] - go[i] + _FEAS_TOL
            k += 1
    gz = gz[:k].copy()
    hz = hz[:k].copy()
    for i in range(k):
        if not gz[i] @ x <= hz[i]:
            feasible = False
    return P, q, nxt, rank, gz, hz, x, feasible


@njit(cache=True)
def unconstrained(
    P: np.ndarray,
    q: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
) -> tuple[np.ndarray, bool]:
    """``x = −P^{-1} q`` and whether it satisfies ``G x ≤ h`` and ``lb ≤ x ≤ ub``."""
    x = np.linalg.solve(P, -q)
    for i in range(lb.shape[0]):  # "not <=": a NaN row is not satisfied
        if not (lb[i] <= x[i] and x[i] <= ub[i]):
            return x, False
    for i in range(G.shape[0]):
        if not G[i] @ x <= h[i]:
            return x, False
    return x, True


@njit(cache=True)
def n_active(
    x: np.ndarray, lb: np.ndarray, ub: np.ndarray, G: np.ndarray, h: np.ndarray, tol: float
) -> int:
    """Rows of ``lb ≤ x ≤ ub`` (if given) and ``G x ≤ h`` within ``tol`` of their bound."""
    k = 0
    for i in range(min(x.shape[0], lb.shape[0])):
        if x[i] >= ub[i] - tol or x[i] <= lb[i] + tol:
            k += 1
    for i in range(G.shape[0]):
        if G[i] @ x >= h[i] - tol:
            k += 1
    return k


@njit(cache=True)
def cascade(
    A_all: np.ndarray,
    b_all: np.ndarray,
    rows: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    anchor: np.ndarray,
    rcond: float,
    reg: float,
) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The strict cascade as far as every level's unconstrained optimum is feasible.

    The levels' ``A``, ``b`` stacked (``rows`` each); each level exactly as
    :func:`~.stack.build_level` builds it (:func:`level_qp`). Returns the first level
    whose QP needs a backend (L if none), the optimum ``origin`` and ``basis``
    reached before it, and the ranks and free directions (dofs) of the levels.
    """
    n = lb.shape[0]
    L = rows.shape[0]
    ranks = np.zeros(L, dtype=np.int64)
    dofs = np.zeros(L, dtype=np.int64)
    origin = np.zeros(n)
    basis = np.eye(n)
    start = 0
    for k in range(L):
        stop = start + rows[k]
        d = basis.shape[1]
        dofs[k] = d
        if d > 0:
            A = np.ascontiguousarray(A_all[start:stop])
            _, _, nxt, rank, _, _, x, feasible = level_qp(
                A, b_all[start:stop], origin, basis, anchor, k == 0, rcond, reg, lb, ub, G, h
            )
            if not feasible:
                return k, origin, basis, ranks, dofs
            origin = origin + basis @ x
            basis = nxt
            ranks[k] = rank
        start = stop
    return L, origin, basis, ranks, dofs


@njit(cache=True)
def checked_cascade(
    A_all: np.ndarray,
    b_all: np.ndarray,
    rows: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    anchor: np.ndarray,
    rcond: float,
    reg: float,
) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`cascade`, or first level −1 (nothing solved) where the box contradicts itself.

    A box with some ``lb > ub`` needs the relaxation before any level
    (:func:`~.solve.solve_stack`); checked here to save the strict step a call.
    """
    for i in range(lb.shape[0]):
        if lb[i] > ub[i]:
            n = lb.shape[0]
            L = rows.shape[0]
            return (-1, np.zeros(n), np.eye(n), np.zeros(L, dtype=np.int64),
                    np.zeros(L, dtype=np.int64))  # fmt: skip
    return cascade(A_all, b_all, rows, lb, ub, G, h, anchor, rcond, reg)


@njit(cache=True)
def tighten(
    lb: np.ndarray, ub: np.ndarray, other_lb: np.ndarray, other_ub: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The intersection of two boxes: ``max(lb, lb')``, ``min(ub, ub')`` (new arrays)."""
    return np.maximum(lb, other_lb), np.minimum(ub, other_ub)


@njit(cache=True)
def tighten_select(
    lb: np.ndarray, ub: np.ndarray, other_lb: np.ndarray, other_ub: np.ndarray, index: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The intersection of two boxes on the coordinates ``index`` (n_v,)."""
    n = index.shape[0]
    lo = np.empty(n)
    hi = np.empty(n)
    for i in range(n):
        c = index[i]
        lo[i] = max(lb[c], other_lb[c])
        hi[i] = min(ub[c], other_ub[c])
    return lo, hi


@njit(cache=True)
def select_box(lb: np.ndarray, ub: np.ndarray, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``lb[index]``, ``ub[index]`` (n_v,)."""
    n = index.shape[0]
    lo = np.empty(n)
    hi = np.empty(n)
    for i in range(n):
        lo[i] = lb[index[i]]
        hi[i] = ub[index[i]]
    return lo, hi
