r"""The EKF's default covariances and the checks of its arguments.

:func:`default_process_noise` stands for a model error of a fraction of the
typical generalized forces (:func:`typical_forces`) held over each period, plus
the disturbance state's random walk; :func:`default_initial_covariance` for one
measurement of ξ, a chosen σ of ζ and F_typ on d (``docs/model.md`` §9, "EKF").
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ..exceptions import DimensionError, ParameterError
from ..model.uvms import UVMSModel
from .noise import paper_noise

__all__ = [
    "DISTURBANCE_TIME",
    "MODEL_ERROR",
    "default_initial_covariance",
    "default_process_noise",
    "typical_forces",
]

MODEL_ERROR = 0.1
"""Relative model error behind the default process noise [-]."""

DISTURBANCE_TIME = 5.0
"""Time T_d [s] in which the default random walk lets d drift by F_typ."""


def typical_forces(n_joints: int) -> np.ndarray:
    """F_typ = (20, 20, 20 N; 2, 5, 5 N·m; 1 N·m per joint), shape (6+n,).

    About half the peak generalized forces of the shipped closed-loop runs
    (``docs/results.md``); the scale of the default process noise.
    """
    return np.concatenate([[20.0, 20.0, 20.0, 2.0, 5.0, 5.0], np.full(n_joints, 1.0)])


def default_process_noise(
    model: UVMSModel,
    dt: float,
    augment_disturbance: bool = False,
    xi: npt.ArrayLike | None = None,
    model_error: float = MODEL_ERROR,
    disturbance_time: float = DISTURBANCE_TIME,
    disturbance_channels: npt.ArrayLike | None = None,
) -> np.ndarray:
    r"""Q (N, N) for a model error of a fraction of :func:`typical_forces`.

    The model error acts as a force error ``model_error · F_typ`` held over
    each period: acceleration error covariance
    :math:`Σ_a = M^{-1} \mathrm{diag}((\mathrm{model\_error}\, F_{typ})^2) M^{-1}`
    at ``xi``, and ``Q = diag((Δt²/2)² σ_a², Δt² σ_a²)`` on (ξ, ζ) with σ_a² the
    diagonal of Σ_a (the piecewise-constant acceleration model, its ξ–ζ cross
    terms dropped; the sizes of σ_a on the paper's model: ``docs/model.md`` §9).
    The disturbance random walk lets d drift by F_typ in T_d,
    ``Q_dd = diag(F_typ²) Δt / T_d``: a shorter T_d follows faster changes with
    a noisier d̂.

    Parameters
    ----------
    model
        The filter's (nominal) model.
    dt
        Control period Δt [s], > 0.
    augment_disturbance
        Append the disturbance random walk block (N = 3(6+n), else 2(6+n)).
    xi
        Configuration (6+n,) [m, rad] at which M is evaluated; default the
        model's initial state.
    model_error
        Relative error of :func:`typical_forces` behind Q on ζ [-], ≥ 0.
    disturbance_time
        T_d [s], > 0: the random walk lets d drift by F_typ in T_d.
    disturbance_channels
        Indices of the coordinates the disturbance block estimates (k of
        them, N = 2(6+n) + k); default all.

    Returns
    -------
    numpy.ndarray
        Diagonal Q (N, N) [m², rad², (m/s)², (rad/s)², N², (N·m)²].
    """
    dt = _period(dt)
    xi0 = model.initial_state()[0] if xi is None else _finite_vector(xi, "xi", model.n_dof)
    m_inv = np.linalg.inv(model.mass_matrix(xi0))
    f_typ = typical_forces(model.n_joints)
    if not (math.isfinite(model_error) and model_error >= 0.0):
        raise ParameterError("estimator.model_error", f"must be >= 0, got {model_error}")
    if not (math.isfinite(disturbance_time) and disturbance_time > 0.0):
        raise ParameterError(
            "estimator.disturbance_time", f"must be > 0 [s], got {disturbance_time}"
        )
    sigma_a2 = np.diag(m_inv @ np.diag((model_error * f_typ) ** 2) @ m_inv)  # (m/s²)², (rad/s²)²
    blocks = [(0.5 * dt * dt) ** 2 * sigma_a2, dt * dt * sigma_a2]
    if augment_disturbance:
        blocks.append(
            f_typ[_channels(disturbance_channels, model.n_dof)] ** 2 * dt / disturbance_time
        )
    return np.diag(np.concatenate(blocks))


def default_initial_covariance(
    model: UVMSModel,
    augment_disturbance: bool = False,
    measurement_variance: npt.ArrayLike | None = None,
    zeta_sigma: float = 0.1,
    disturbance_channels: npt.ArrayLike | None = None,
) -> np.ndarray:
    """P0 (N, N): one measurement on ξ, ``zeta_sigma`` on ζ, F_typ on d.

    P0 = diag(F_typ²) on d makes the disturbance estimate converge fast from 0
    whatever T_d.

    Parameters
    ----------
    model
        The filter's model.
    augment_disturbance
        Append the disturbance block.
    measurement_variance
        Variances (6+n,) [m², rad²] of ξ (the diagonal of R); default the
        paper's sensor noise (``docs/model.md`` §11).
    zeta_sigma
        Initial standard deviation of ζ [m/s, rad/s], > 0 (0.1 by default; a
        run that starts at rest knows ζ far better).
    disturbance_channels
        As in :func:`default_process_noise`.

    Returns
    -------
    numpy.ndarray
        Diagonal P0 (N, N).
    """
    m = model.n_dof
    if measurement_variance is None:
        var_xi = paper_noise(model.n_joints).sigma ** 2
    else:
        var_xi = _finite_vector(measurement_variance, "measurement_variance", m)
    if not (math.isfinite(zeta_sigma) and zeta_sigma > 0.0):
        raise ParameterError("estimator.zeta_sigma", f"must be > 0, got {zeta_sigma}")
    blocks = [var_xi, np.full(m, zeta_sigma**2)]
    if augment_disturbance:
        f_typ = typical_forces(model.n_joints)
        blocks.append(f_typ[_channels(disturbance_channels, m)] ** 2)
    return np.diag(np.concatenate(blocks))


def _channels(channels: npt.ArrayLike | None, m: int) -> np.ndarray:
    """The disturbance channels as a sorted int array (default all m)."""
    if channels is None:
        return np.arange(m)
    c = np.asarray(channels)
    if (
        c.ndim != 1
        or c.size == 0
        or not np.issubdtype(c.dtype, np.integer)
        or np.unique(c).size != c.size
        or c.min() < 0
        or c.max() >= m
    ):
        raise ParameterError(
            "estimator.disturbance_channels",
            f"expected distinct coordinate indices in [0, {m}), got {channels!r}",
        )
    return np.sort(c).astype(np.int64)


def _period(dt: float) -> float:
    try:
        value = float(dt)
    except (TypeError, ValueError):
        raise ParameterError("ekf.dt", f"expected a number > 0 [s], got {dt!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise ParameterError("ekf.dt", f"must be finite and > 0 [s], got {value}")
    return value


def _finite_vector(value: object, name: str, size: int) -> np.ndarray:
    a = np.array(value, dtype=float)
    if a.shape != (size,):
        raise DimensionError(name, (size,), a.shape)
    if not np.isfinite(a).all():
        raise ParameterError(name, "must be finite (no NaN or inf)")
    return a


def _covariance(value: npt.ArrayLike, name: str, size: int, definite: bool) -> np.ndarray:
    """A covariance (size, size) from a matrix or its diagonal; checked, symmetrized, C-order."""
    a = np.array(value, dtype=float)
    if a.ndim == 1 and a.shape == (size,):
        a = np.diag(a)
    if a.shape != (size, size):
        raise DimensionError(name, (size, size), a.shape)
    kind = "positive definite" if definite else "positive semidefinite"
    if not np.isfinite(a).all():
        raise ParameterError(name, f"must be finite and symmetric {kind}")
    scale = float(np.abs(a).max())
    if np.abs(a - a.T).max() > 1e-12 * scale:
        raise ParameterError(name, f"must be symmetric {kind}")
    a = np.ascontiguousarray(0.5 * (a + a.T))
    if definite:
        try:
            np.linalg.cholesky(a)
        except np.linalg.LinAlgError:
            raise ParameterError(name, f"must be symmetric {kind}") from None
    elif np.linalg.eigvalsh(a).min() < -1e-12 * scale:
        raise ParameterError(name, f"must be symmetric {kind}")
    return a
