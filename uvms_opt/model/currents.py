"""Ocean-current models: velocity and acceleration of the current in NED.

Currents are irrotational; each model returns the linear velocity (3,) [m/s]
and acceleration (3,) [m/s²] in NED at time t [s].

A model of the form ``v_c,i(t) = mean_i + amplitude_i cos(omega_i t + phase_i)``
also gives its :meth:`CurrentModel.coefficients`, so that the compiled plant
integration (:func:`uvms_opt.model.integration.integrate_period`) evaluates it
inside the kernel; any other model returns None there and is integrated by
the (slower, same-result) Python path.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from ..exceptions import DimensionError, ParameterError

__all__ = [
    "ConstantCurrent",
    "CurrentModel",
    "NoCurrent",
    "SinusoidalCurrent",
    "paper_current",
    "varied_paper_current",
]


_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)


def _vec3(x: object, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.shape != (3,):
        raise DimensionError(name, (3,), a.shape)
    return a


class CurrentModel(ABC):
    """A current velocity field, uniform in space.

    Subclasses implement :meth:`velocity` and :meth:`acceleration`; those that
    are constant or sinusoidal per axis also override :meth:`coefficients`.
    """

    @abstractmethod
    def velocity(self, t: float) -> np.ndarray:
        """Current velocity in NED at time t, shape (3,) [m/s]."""

    @abstractmethod
    def acceleration(self, t: float) -> np.ndarray:
        """Its time derivative, shape (3,) [m/s²]."""

    def samples(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`velocity` and :meth:`acceleration` at each of ``times`` (N,), each (N, 3).

        Row k equals ``velocity(times[k])`` (``acceleration``) bit for bit; the
        models here evaluate all rows at once.
        """
        t = np.asarray(times, dtype=float)
        v = np.empty((t.shape[0], 3))
        a = np.empty((t.shape[0], 3))
        for k in range(t.shape[0]):
            v[k] = self.velocity(float(t[k]))
            a[k] = self.acceleration(float(t[k]))
        return v, a

    def coefficients(self) -> np.ndarray | None:
        """The current as ``v_c,i(t) = mean_i + amplitude_i cos(omega_i t + phase_i)``, if so.

        Returns
        -------
        numpy.ndarray or None
            Rows ``mean`` [m/s], ``amplitude`` [m/s], ``omega`` [rad/s], shape
            (3, 3) (row, NED axis; phase 0), or (4, 3) with a fourth row
            ``phase`` [rad]; then ``velocity(t)`` and ``acceleration(t)``
            must equal that form and its derivative. None (the default) when
            the model has no such form: integrators then call
            :meth:`velocity` and :meth:`acceleration` from Python.
        """
        return None


class NoCurrent(CurrentModel):
    """Still water."""

    def velocity(self, t: float) -> np.ndarray:  # noqa: D102
        return np.zeros(3)

    def acceleration(self, t: float) -> np.ndarray:  # noqa: D102
        return np.zeros(3)

    def samples(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # noqa: D102
        n = np.asarray(times).shape[0]
        return np.zeros((n, 3)), np.zeros((n, 3))

    def coefficients(self) -> np.ndarray:  # noqa: D102
        return np.zeros((3, 3))


class ConstantCurrent(CurrentModel):
    """A constant current ``v_c`` [m/s] in NED."""

    def __init__(self, v_c: object) -> None:
        self.v_c = _vec3(v_c, "v_c")

    def velocity(self, t: float) -> np.ndarray:  # noqa: D102
        return self.v_c.copy()

    def acceleration(self, t: float) -> np.ndarray:  # noqa: D102
        return np.zeros(3)

    def coefficients(self) -> np.ndarray:  # noqa: D102
        return np.array([self.v_c, _ZERO3, _ZERO3])


class SinusoidalCurrent(CurrentModel):
    """``v_c,i(t) = mean_i + amplitude_i cos(omega_i t + phase_i)`` per NED axis.

    Parameters
    ----------
    mean, amplitude
        [m/s], shape (3,).
    omega
        Angular frequencies [rad/s], shape (3,).
    phase
        Phases [rad], shape (3,); None for none (the form without them,
        evaluated as ``cos(omega_i t)``).
    """

    def __init__(
        self, mean: object, amplitude: object, omega: object, phase: object = None
    ) -> None:
        self.mean = _vec3(mean, "mean")
        self.amplitude = _vec3(amplitude, "amplitude")
        self.omega = _vec3(omega, "omega")
        self.phase = None if phase is None else _vec3(phase, "phase")

    def _angle(self, t: float | np.ndarray) -> np.ndarray:
        wt = self.omega * t
        return wt if self.phase is None else wt + self.phase

    def velocity(self, t: float) -> np.ndarray:  # noqa: D102
        return self.mean + self.amplitude * np.cos(self._angle(t))

    def acceleration(self, t: float) -> np.ndarray:  # noqa: D102
        return -self.amplitude * self.omega * np.sin(self._angle(t))

    def samples(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # noqa: D102
        # the same operations as velocity() and acceleration(), one row per time
        angle = self._angle(np.asarray(times, dtype=float)[:, None])
        return (
            self.mean + self.amplitude * np.cos(angle),
            -self.amplitude * self.omega * np.sin(angle),
        )

    def coefficients(self) -> np.ndarray:  # noqa: D102
        rows = [self.mean, self.amplitude, self.omega]
        return np.array(rows if self.phase is None else [*rows, self.phase])


def paper_current() -> SinusoidalCurrent:
    """The time-varying current of (38).

    ``ν_c = [0.15 + 0.1 cos 0.3t, 0.05 cos 0.1πt, 0.1 cos 0.2t]`` m/s in NED.
    """
    return SinusoidalCurrent(
        mean=(0.15, 0.0, 0.0), amplitude=(0.1, 0.05, 0.1), omega=(0.3, 0.1 * math.pi, 0.2)
    )


def varied_paper_current(
    scale: float = 1.0, phase_deg: object = (0.0, 0.0, 0.0), heading_deg: float = 0.0
) -> SinusoidalCurrent:
    """The current of (38) varied: scaled, phase-shifted per axis, its mean flow turned.

    ``v_c = s [R_z(ψ) m + a ∘ cos(ω t + φ)]`` with m, a, ω of
    :func:`paper_current` (the mean flow m = 0.15 m/s north is horizontal, so
    turning it by the heading ψ about the down axis keeps the per-axis form);
    with the defaults it is :func:`paper_current` itself.

    Parameters
    ----------
    scale
        Factor s on the mean and the amplitudes [-], ≥ 0.
    phase_deg
        Phase φ per NED axis [deg], shape (3,).
    heading_deg
        Direction ψ of the mean flow from north, positive toward east [deg].
    """
    base = paper_current()
    phase = np.radians(_vec3(phase_deg, "phase_deg"))
    if scale == 1.0 and heading_deg == 0.0 and not phase.any():
        return base
    if not (math.isfinite(scale) and scale >= 0.0):
        raise ParameterError("scale", f"must be a finite number >= 0, got {scale!r}")
    psi = math.radians(heading_deg)
    speed = float(base.mean[0])
    mean = scale * np.array([speed * math.cos(psi), speed * math.sin(psi), base.mean[2]])
    return SinusoidalCurrent(mean, scale * base.amplitude, base.omega, phase)
