r"""The H∞-EKF baseline (42), after the paper's reference [23] (docs/model.md §9).

.. math::

    u = M^*(\dot ζ_d − K_v \dot e − K_p e) + n^*(\hat ξ, \hat ζ)
        − M^* R^{-1} B_h^T X \tilde x − \hat τ_c,
    \qquad \tilde x = [e; \dot e],\ B_h = [0; I],

with X the stabilizing solution of the H∞ Riccati equation

.. math::

    A^T X + X A + Q − X B_h (R^{-1} − γ^{-2} I) B_h^T X = 0,
    \qquad A = \begin{bmatrix} 0 & I \\ −K_p & −K_v \end{bmatrix},

and :math:`\hat τ_c` the lumped disturbance estimated by an EKF whose state
is augmented with it (``ExtendedKalmanFilter(augment_disturbance=True)``).
It is the standard ARE :math:`A^TX + XA − X B_h \tilde R^{-1} B_h^T X + Q = 0`
with :math:`\tilde R = (R^{-1} − γ^{-2} I)^{-1}`, which exists for
:math:`γ² > λ_{\max}(R)`; it is solved by :func:`scipy.linalg.solve_continuous_are`.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..estimation.base import StateEstimate
from ..exceptions import DimensionError, ParameterError
from ..model.uvms import UVMSModel
from .base import Controller, ControlOutput, Reference
from .errors import tracking_terms
from .law import _float_vectors, _hinf_law, _pose_arrays

__all__ = ["HInfinityController", "HInfinityDesign", "hinf_riccati", "riccati_residual"]


def _hinf_matrices(K_p: np.ndarray, K_v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    m = K_p.shape[0]
    A = np.zeros((2 * m, 2 * m))
    A[:m, m:] = np.eye(m)
    A[m:, :m] = -np.diag(K_p)
    A[m:, m:] = -np.diag(K_v)
    B_h = np.zeros((2 * m, m))
    B_h[m:] = np.eye(m)
    return A, B_h


def hinf_riccati(
    K_p: np.ndarray, K_v: np.ndarray, Q: np.ndarray, R: np.ndarray, gamma: float
) -> np.ndarray:
    """X (2m, 2m), the stabilizing solution of the H∞ Riccati equation of (42).

    Parameters
    ----------
    K_p, K_v
        Diagonals (m,) of the proportional [1/s²] and derivative [1/s] gains.
    Q
        State weight (2m, 2m), symmetric positive semidefinite.
    R
        Input weight (m, m), symmetric positive definite.
    gamma
        Attenuation level γ > √λ_max(R).

    Raises
    ------
    ParameterError
        γ too small (``R^{-1} − γ^{-2} I`` not positive definite) or no
        stabilizing solution.
    """
    m = K_p.shape[0]
    A, B_h = _hinf_matrices(K_p, K_v)
    if Q.shape != (2 * m, 2 * m):
        raise DimensionError("hinf.Q", (2 * m, 2 * m), Q.shape)
    if R.shape != (m, m):
        raise DimensionError("hinf.R", (m, m), R.shape)
    if not (np.isfinite(gamma) and gamma > 0.0):
        raise ParameterError("hinf.gamma", f"must be > 0, got {gamma}")
    r_tilde_inv = np.linalg.inv(R) - np.eye(m) / gamma**2
    eig = np.linalg.eigvalsh(0.5 * (r_tilde_inv + r_tilde_inv.T))
    if eig.min() <= 0.0:
        bound = float(np.sqrt(np.linalg.eigvalsh(R).max()))
        raise ParameterError("hinf.gamma", f"must exceed sqrt(lambda_max(R)) = {bound:.6g}")
    try:
        X = scipy.linalg.solve_continuous_are(A, B_h, Q, np.linalg.inv(r_tilde_inv))
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ParameterError("hinf", f"no stabilizing Riccati solution: {exc}") from exc
    return 0.5 * (X + X.T)


_RICCATI: dict[bytes, np.ndarray] = {}
_RICCATI_SIZE = 32
_RICCATI_LOCK = threading.Lock()


def _kept_riccati(
    K_p: np.ndarray, K_v: np.ndarray, Q: np.ndarray, R: np.ndarray, gamma: float
) -> np.ndarray:
    """:func:`hinf_riccati`, solved once per set of inputs in a process (a copy of it).

    Every run of a campaign builds the baseline with the same gains and
    weights; the solution (tens of ms) is the same numbers each time.
    """
    key = b"|".join(
        np.ascontiguousarray(a, dtype=float).tobytes() + str(np.shape(a)).encode()
        for a in (K_p, K_v, Q, R, np.float64(gamma))
    )
    with _RICCATI_LOCK:
        X = _RICCATI.get(key)
    if X is None:
        X = hinf_riccati(K_p, K_v, Q, R, gamma)
        with _RICCATI_LOCK:
            if len(_RICCATI) >= _RICCATI_SIZE:
                _RICCATI.pop(next(iter(_RICCATI)))
            _RICCATI[key] = X.copy()
        return X
    return X.copy()


def riccati_residual(
    X: np.ndarray, K_p: np.ndarray, K_v: np.ndarray, Q: np.ndarray, R: np.ndarray, gamma: float
) -> float:
    """The residual max |AᵀX + XA + Q − X B_h (R^{-1} − γ^{-2} I) B_hᵀ X| of the equation."""
    A, B_h = _hinf_matrices(K_p, K_v)
    m = K_p.shape[0]
    mid = np.linalg.inv(R) - np.eye(m) / gamma**2
    res = A.T @ X + X @ A + Q - X @ B_h @ mid @ B_h.T @ X
    return float(np.abs(res).max())


@dataclass(frozen=True, eq=False)
class HInfinityDesign:
    """Weights of the H∞ term: Q = diag(q_e I, q_edot I), R = r I, and γ.

    Attributes
    ----------
    q_e, q_edot
        Weights on e and ė (scalars or (m,)).
    r
        Input weight (scalar or (m,)), > 0.
    gamma
        Attenuation level, > √max(r).
    """

    q_e: float | np.ndarray
    q_edot: float | np.ndarray
    r: float | np.ndarray
    gamma: float

    def matrices(self, m: int) -> tuple[np.ndarray, np.ndarray]:
        """(Q (2m, 2m), R (m, m))."""
        q = np.concatenate(
            [np.broadcast_to(self.q_e, (m,)), np.broadcast_to(self.q_edot, (m,))]
        ).astype(float)
        r = np.broadcast_to(np.asarray(self.r, dtype=float), (m,)).copy()
        if not (np.isfinite(q).all() and (q >= 0.0).all()):
            raise ParameterError("hinf.q_e", "weights must be finite and >= 0")
        if not (np.isfinite(r).all() and (r > 0.0).all()):
            raise ParameterError("hinf.r", "weights must be finite and > 0")
        return np.diag(q), np.diag(r)


class HInfinityController(Controller):
    """The H∞-EKF baseline law (42).

    Parameters
    ----------
    model
        The controller's nominal model.
    K_p, K_v
        Gain diagonals (6+n,) [1/s², 1/s]; the same as the proposed law's k1, k2
        for a fair comparison.
    design
        The H∞ weights and γ.
    dt
        Control period [s].

    Attributes
    ----------
    X
        The Riccati solution (2(6+n), 2(6+n)).
    K_h
        The H∞ feedback ``R^{-1} B_hᵀ X`` (6+n, 2(6+n)).
    """

    needs = ("disturbance estimate",)  # τ̂_c: the augmented EKF's disturbance state

    def __init__(
        self,
        model: UVMSModel,
        K_p: np.ndarray,
        K_v: np.ndarray,
        design: HInfinityDesign,
        dt: float,
    ) -> None:
        m = model.n_dof
        K_p = np.asarray(K_p, dtype=float)
        K_v = np.asarray(K_v, dtype=float)
        for name, k in (("controller.k1", K_p), ("controller.k2", K_v)):
            if k.shape != (m,):
                raise DimensionError(name, (m,), k.shape)
        if not dt > 0.0:
            raise ParameterError("dt", f"must be > 0 [s], got {dt}")
        Q, R = design.matrices(m)
        self.model = model
        self.K_p, self.K_v = K_p, K_v
        self.design = design
        self.dt = float(dt)
        self.X = _kept_riccati(K_p, K_v, Q, R, design.gamma)
        _, B_h = _hinf_matrices(K_p, K_v)
        self.K_h = np.linalg.solve(R, B_h.T @ self.X)

    def reset(self) -> None:  # noqa: D102
        return None

    def compute(  # noqa: D102
        self, t: float, estimate: StateEstimate, reference: Reference, tau_prev: np.ndarray
    ) -> ControlOutput:
        if estimate.disturbance is None:
            raise ParameterError(
                "estimate.disturbance",
                "the H-infinity controller needs an EKF augmented with the lumped disturbance",
            )
        xi, zeta = estimate.xi, estimate.zeta
        tau_c = estimate.disturbance
        if _float_vectors(self.K_p.shape, xi, zeta, reference.xi, reference.zeta,
                          reference.zeta_dot, tau_c) and _pose_arrays(reference):  # fmt: skip
            a = self.model._a  # law (42) in one kernel: the same numbers as below
            rows, e_E = _hinf_law(
                xi, zeta, reference.xi, reference.zeta, reference.zeta_dot,
                reference.ee_position, reference.ee_rotation, tau_c, self.K_p, self.K_v,
                self.K_h, a.mount_rotation, a.mount_position, a.dh, a.I_rb, a.I_a, a.I_total,
                a.restoring, a.D_quadratic, a.D_lift, a.link_hydro, a.rho, a.strips,
            )  # fmt: skip
            u, e, e_dot = rows  # views of the kernel's fresh array
            return ControlOutput(u_c=u, u=u, delta_hat=tau_c.copy(), u_fuzzy=np.zeros_like(u),
                                 e=e, e_dot=e_dot, e_E=e_E)  # fmt: skip
        err, M, n = tracking_terms(self.model, xi, zeta, reference)
        x_tilde = np.concatenate([err.e, err.e_dot])
        v = reference.zeta_dot - self.K_v * err.e_dot - self.K_p * err.e - self.K_h @ x_tilde
        u = M @ v + n - tau_c
        return ControlOutput(
            u_c=u, u=u, delta_hat=tau_c.copy(), u_fuzzy=np.zeros_like(u),
            e=err.e, e_dot=err.e_dot, e_E=err.e_E,
        )  # fmt: skip
