r"""The IDC filter and its residual: G_f(s), e_δ/δ, bandwidths, residual, noise.

**Continuous** (29): :math:`G_f = 1/(1 + Ts)`, :math:`e_δ/δ = Ts/(1 + Ts)`;
both have their corner at 1/T (|G_f|² + |e_δ/δ|² = 1), the −3.01 dB
(1/√2) bandwidth of G_f.

**Sampled at Δt, as implemented** (:mod:`uvms_opt.control.idc`):
:math:`\hat δ_k = β \hat δ_{k−1} + (1 − β) \bar δ_k`, β = e^{−Δt/T}, with
:math:`\bar δ_k` the mean of δ over [t_{k−1}, t_k]. This is the exact
discretization of G_f for an input constant over each period at its mean, so
:math:`\hat δ = G_{f,Δt}(z) \bar δ` with :math:`G_{f,Δt} = (1−β) z/(z − β) =
z\, \mathrm{c2d}(G_f, Δt, \mathrm{zoh})` (the mean of the period that ends at
t_k is known at t_k, one sample ahead of a hold of δ(t_{k−1})). Seen from the
samples δ_k, with the mean by the trapezoid :math:`(δ_k + δ_{k−1})/2`
(exact to O((ωΔt)²)),

.. math::

    G_d(z) = \frac{(1 − β)(z + 1)}{2 (z − β)}, \qquad
    E_d(z) = 1 − G_d(z) = \frac{1 + β}{2} \frac{z − 1}{z − β},

so :math:`|E_d(e^{jωΔt})| = (1 + β)\sin(ωΔt/2)/\sqrt{1 − 2β\cos ωΔt + β²}`,
which is the closed form Tω/√(1 + T²ω²) with T replaced by
:math:`T_{Δt} = \frac{Δt}{2}\coth\frac{Δt}{2T} = T(1 + (Δt/T)²/12 + …)`, to
O((ωΔt)²): 0.33 % above it at T = 0.1 s, 0.08 % at 0.2 s.

**Bandwidths.** :func:`bandwidth` uses ``control.bandwidth`` for continuous
systems with the drop −20 log10 √2 dB (so that the first-order corner is
exactly 1/T); for sampled systems ``control.bandwidth`` 0.10.2 evaluates
``sys(jω)``, i.e. z = jω, so the same bisection runs here on
:math:`|G(e^{jωΔt})|` up to the Nyquist frequency π/Δt.

**Noise.** The filter's input differences the velocity estimate:
:math:`\bar δ_k ∋ M^*(\hat ζ_k − \hat ζ_{k−1})/Δt`. A white velocity error of
covariance Σ reaches δ̂ through :math:`M^* (1 − β)(z − 1)/(Δt (z − β))`, whose
squared H2 norm is :math:`\sum h_k² = \frac{(1 − β)²}{Δt²}\frac{2}{1 + β}`
(h_0 = (1−β)/Δt, h_k = −(1−β)²β^{k−1}/Δt), hence

.. math::

    \mathrm{Cov}(\hat δ) = \frac{2 (1 − β)²}{(1 + β) Δt²} M^* Σ M^{*T}
    \;≈\; \frac{M^* Σ M^{*T}}{T²} \quad (Δt ≪ T):

the noise in δ̂ (and in the command) grows as 1/T while the residual at a
frequency ω shrinks as Tω. :func:`idc_noise_gain` is that factor;
:func:`uvms_opt.analysis.estimator.estimator_noise` replaces the white error by
the EKF's own (coloured) velocity error.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.optimize

from ..exceptions import DimensionError, ParameterError
from ..model.coordinates import coordinate_names
from ..sim.result import SimulationResult

__all__ = [
    "CURRENT_FREQUENCIES",
    "HALF_POWER_DB",
    "FilterBandwidth",
    "ResidualComparison",
    "bandwidth",
    "discrete_residual_gain",
    "error_corner",
    "filter_bandwidths",
    "idc_error_transfer",
    "idc_filter",
    "idc_noise_gain",
    "predicted_residual",
    "residual_comparison",
    "residual_gain",
]

CURRENT_FREQUENCIES = (0.2, 0.3, 0.1 * math.pi)
"""The frequencies of the ocean current (38) [rad/s]: heave, surge, sway terms."""

HALF_POWER_DB = -20.0 * math.log10(math.sqrt(2.0))
"""The drop −3.0103 dB of the half-power bandwidth (|G| = |G(0)|/√2)."""


def _time_constant(T: float) -> float:
    if not (math.isfinite(T) and T > 0.0):
        raise ParameterError("controller.T", f"must be finite and > 0 [s], got {T}")
    return float(T)


def _period(dt: float | None) -> float | None:
    if dt is None:
        return None
    if not (math.isfinite(dt) and dt > 0.0):
        raise ParameterError("dt", f"must be finite and > 0 [s], got {dt}")
    return float(dt)


def idc_filter(
    T: float, dt: float | None = None, *, from_samples: bool = False
) -> ct.TransferFunction:
    """G_f: ``1/(1 + Ts)``, or sampled at ``dt`` [s] as implemented.

    Sampled: ``(1 − β) z/(z − β)`` from the interval mean δ̄_k to δ̂_k, or with
    ``from_samples`` the G_d(z) of the module docstring from the samples δ_k.
    """
    T = _time_constant(T)
    dt = _period(dt)
    if dt is None:
        return ct.tf([1.0], [T, 1.0], name="G_f")
    beta = math.exp(-dt / T)
    if from_samples:
        return ct.tf([0.5 * (1 - beta), 0.5 * (1 - beta)], [1.0, -beta], dt, name="G_d")
    return ct.tf([1.0 - beta, 0.0], [1.0, -beta], dt, name="G_f_dt")


def idc_error_transfer(T: float, dt: float | None = None) -> ct.TransferFunction:
    """e_δ/δ: ``Ts/(1 + Ts)`` (29), or E_d(z) = (1+β)(z−1)/(2(z−β)) sampled at ``dt``."""
    T = _time_constant(T)
    dt = _period(dt)
    if dt is None:
        return ct.tf([T, 0.0], [T, 1.0], name="E")
    beta = math.exp(-dt / T)
    return ct.tf([0.5 * (1 + beta), -0.5 * (1 + beta)], [1.0, -beta], dt, name="E_d")


def residual_gain(T: float, omega: float | np.ndarray) -> np.ndarray:
    """The closed form |e_δ/δ|(jω) = Tω/√(1 + T²ω²) of (29), ω [rad/s]."""
    x = _time_constant(T) * np.asarray(omega, dtype=float)
    return np.asarray(x / np.sqrt(1.0 + x**2))


def discrete_residual_gain(T: float, dt: float, omega: float | np.ndarray) -> np.ndarray:
    """The closed form |E_d(e^{jωΔt})| = (1+β) sin(ωΔt/2)/√(1 − 2β cos ωΔt + β²)."""
    _period(dt)
    beta = math.exp(-dt / _time_constant(T))
    wd = np.asarray(omega, dtype=float) * dt
    return np.asarray(
        (1 + beta) * np.abs(np.sin(0.5 * wd)) / np.sqrt(1 - 2 * beta * np.cos(wd) + beta**2)
    )


def _gain(sys: ct.LTI, w: float) -> float:
    if sys.isdtime(strict=True):
        return float(abs(sys(np.exp(1j * w * sys.dt))))
    return float(abs(sys(1j * w)))


def bandwidth(sys: ct.LTI, dbdrop: float = HALF_POWER_DB) -> float:
    """First frequency [rad/s] where the gain is ``dbdrop`` dB below the DC gain.

    ``control.bandwidth`` for a continuous system; for a sampled one the same
    definition, by bisection on |G(e^{jωΔt})| below the Nyquist frequency
    (inf if the gain never drops that far there).
    """
    if not sys.isdtime(strict=True):
        return float(ct.bandwidth(sys, dbdrop))
    level = abs(complex(sys.dcgain())) * 10.0 ** (dbdrop / 20.0)
    nyquist = math.pi / sys.dt
    grid = np.geomspace(1e-6 * nyquist, nyquist, 2000)
    below = np.flatnonzero([_gain(sys, w) < level for w in grid])
    if below.size == 0:
        return math.inf
    j = int(below[0])
    lo = grid[j - 1] if j > 0 else 0.0
    res = scipy.optimize.root_scalar(
        lambda w: _gain(sys, w) - level, bracket=[lo, grid[j]], method="bisect", xtol=1e-14
    )
    return float(res.root)


def error_corner(sys: ct.LTI) -> float:
    """Corner of a high-pass [rad/s]: the frequency where |E| reaches 1/√2 (bisection).

    The high-frequency gain of e_δ/δ is 1 (continuous, and at Nyquist for E_d).
    """
    level = 1.0 / math.sqrt(2.0)
    hi = math.pi / sys.dt if sys.isdtime(strict=True) else 1e6
    res = scipy.optimize.root_scalar(
        lambda w: _gain(sys, w) - level, bracket=[1e-9, hi], method="bisect", xtol=1e-14
    )
    return float(res.root)


def idc_noise_gain(T: float, dt: float) -> float:
    """√(2/(1+β)) (1 − β)/Δt [1/s]: σ(δ̂) per unit M* σ(ζ̂) for white ζ̂ error (≈ 1/T)."""
    _period(dt)
    beta = math.exp(-dt / _time_constant(T))
    return math.sqrt(2.0 / (1.0 + beta)) * (1.0 - beta) / dt


@dataclass(frozen=True)
class FilterBandwidth:
    """Bandwidths and residuals of the IDC filter for one T.

    Attributes
    ----------
    T
        Time constant [s].
    dt
        Sampling period [s].
    bandwidth
        Half-power bandwidth of G_f(s) [rad/s] (= 1/T).
    bandwidth_sampled
        Half-power bandwidth of G_d(z) [rad/s].
    error_corner
        Corner of e_δ/δ = Ts/(1+Ts) [rad/s] (= 1/T).
    error_corner_sampled
        Corner of E_d(z) [rad/s].
    residual
        |e_δ/δ| at :data:`CURRENT_FREQUENCIES` (continuous, closed form) [-].
    residual_sampled
        |E_d| there [-].
    noise_gain
        :func:`idc_noise_gain` [1/s].
    """

    T: float
    dt: float
    bandwidth: float
    bandwidth_sampled: float
    error_corner: float
    error_corner_sampled: float
    residual: tuple[float, ...]
    residual_sampled: tuple[float, ...]
    noise_gain: float


def filter_bandwidths(T_values: Sequence[float], dt: float) -> list[FilterBandwidth]:
    """:class:`FilterBandwidth` for each T [s] at the period ``dt`` [s]."""
    out = []
    w = np.array(CURRENT_FREQUENCIES)
    for T in T_values:
        g, gd = idc_filter(T), idc_filter(T, dt, from_samples=True)
        e, ed = idc_error_transfer(T), idc_error_transfer(T, dt)
        out.append(
            FilterBandwidth(
                T=float(T), dt=float(dt), bandwidth=bandwidth(g), bandwidth_sampled=bandwidth(gd),
                error_corner=error_corner(e), error_corner_sampled=error_corner(ed),
                residual=tuple(float(_gain(e, x)) for x in w),
                residual_sampled=tuple(float(_gain(ed, x)) for x in w),
                noise_gain=idc_noise_gain(T, dt),
            )
        )  # fmt: skip
    return out


def predicted_residual(T: float, dt: float, time: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """e_δ the sampled filter leaves on the samples ``delta`` (N, c): E_d(z) applied per channel.

    ``control.forced_response`` of :func:`idc_error_transfer` from rest (the
    filter starts at δ̂ = 0, as the controller's does).
    """
    delta = np.atleast_2d(np.asarray(delta, dtype=float).T).T
    t = np.asarray(time, dtype=float)
    if delta.shape[0] != t.shape[0]:
        raise DimensionError("delta", (t.shape[0], delta.shape[1]), delta.shape)
    ed = idc_error_transfer(T, dt)
    t_grid = t[0] + dt * np.arange(t.shape[0])  # forced_response wants multiples of dt
    out = np.empty_like(delta)
    for i in range(delta.shape[1]):
        out[:, i] = ct.forced_response(ed, t_grid, delta[:, i]).outputs
    return out


def _rms(x: np.ndarray) -> np.ndarray:
    return np.asarray(np.sqrt(np.mean(np.square(x), axis=0)))


@dataclass(frozen=True, eq=False)
class ResidualComparison:
    """Predicted against measured e_δ = δ − δ̂ of one run.

    Attributes
    ----------
    T
        IDC time constant of the run [s].
    estimator
        ``"exact"`` or ``"ekf"``: the state the controller saw.
    channels
        Coordinate names (6+n,).
    time
        t_k (N,) [s].
    measured
        δ_true − δ̂ recorded by the harness (N, 6+n) [N, N·m].
    predicted
        E_d(z) applied to the disturbance (N, 6+n) [N, N·m] (:func:`predicted_residual`).
    rms_measured, rms_predicted
        RMS per channel (6+n,) [N, N·m].
    rms_noise
        Predicted RMS of the estimator's part of δ̂ per channel (6+n,) [N, N·m]
        (:func:`uvms_opt.analysis.estimator.estimator_noise`), zeros for the
        exact state.
    """

    T: float
    estimator: str
    channels: tuple[str, ...]
    time: np.ndarray
    measured: np.ndarray
    predicted: np.ndarray
    rms_measured: np.ndarray
    rms_predicted: np.ndarray
    rms_noise: np.ndarray

    @property
    def rms_predicted_total(self) -> np.ndarray:
        """√(rms_predicted² + rms_noise²) per channel: filter lag and estimator noise."""
        return np.asarray(np.hypot(self.rms_predicted, self.rms_noise))

    @property
    def ratio(self) -> np.ndarray:
        """rms_measured / rms_predicted_total per channel [-]."""
        return np.asarray(self.rms_measured / self.rms_predicted_total)


def residual_comparison(
    result: SimulationResult,
    T: float,
    dt: float,
    estimator: str = "exact",
    rms_noise: np.ndarray | None = None,
    delta_signal: np.ndarray | None = None,
) -> ResidualComparison:
    """The residual the harness measured (``delta_true − delta_hat``) against the prediction.

    Parameters
    ----------
    result
        A finished run with IDC of time constant T.
    T, dt
        IDC time constant and control period [s].
    estimator
        What the controller saw (a label: ``"exact"`` or ``"ekf"``).
    rms_noise
        Predicted RMS of the estimator's noise in δ̂ per channel (6+n,), added
        in quadrature to the filter's residual (default 0).
    delta_signal
        The disturbance whose filter residual is predicted (N, 6+n), default
        the run's ``delta_true``. With the EKF, pass the exact-state run's
        δ_true: the EKF run's own δ_true holds the plant's reaction to the
        noisy command (thruster lag), which the noise term already counts.
    """
    if not result.completed:
        raise ParameterError("result", f"the run did not finish: {result.message}")
    measured = result.delta_true - result.delta_hat
    signal = result.delta_true if delta_signal is None else np.asarray(delta_signal, dtype=float)
    if signal.shape != measured.shape:
        raise DimensionError("delta_signal", measured.shape, signal.shape)
    predicted = predicted_residual(T, dt, result.time, signal)
    m = measured.shape[1]
    names = coordinate_names(m - 6)
    noise = np.zeros(m) if rms_noise is None else np.asarray(rms_noise, dtype=float)
    return ResidualComparison(
        T=float(T), estimator=estimator, channels=tuple(names), time=result.time.copy(),
        measured=measured, predicted=predicted, rms_measured=_rms(measured),
        rms_predicted=_rms(predicted), rms_noise=noise,
    )  # fmt: skip
