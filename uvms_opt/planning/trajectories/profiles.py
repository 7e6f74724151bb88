"""Speed profiles: the arc length s(t) a reference travels along its path, and its rates."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from ...exceptions import ParameterError
from . import _validate as _v

__all__ = ["HalfSineProfile", "ProfileSamples", "ProfileState", "SpeedProfile"]


class ProfileState(NamedTuple):
    """Arc length and its rates at one time (Python floats)."""

    s: float
    """Arc length travelled [m]."""
    s_dot: float
    """Path speed ṡ [m/s]."""
    s_ddot: float
    """Path acceleration s̈ [m/s²]."""


class ProfileSamples(NamedTuple):
    """Arc length and its rates at an array of times, each of the times' shape."""

    s: np.ndarray
    """Arc length travelled [m]."""
    s_dot: np.ndarray
    """Path speed ṡ [m/s]."""
    s_ddot: np.ndarray
    """Path acceleration s̈ [m/s²]."""


class SpeedProfile(ABC):
    """A rest-to-rest arc-length profile s(t) on ``[0, T]``.

    Contract: s(0) = 0 and s(T) = :attr:`length`, ṡ(0) = ṡ(T) = 0, s̈(0) = s̈(T)
    = 0, s non-decreasing; outside ``[0, T]`` the profile is clamped to rest at
    s = 0 (before) or s = length (after).
    """

    @property
    @abstractmethod
    def duration(self) -> float:
        """Total time T [s]."""

    @property
    @abstractmethod
    def length(self) -> float:
        """Total arc length L = s(T) [m]."""

    @abstractmethod
    def evaluate(self, t: float) -> ProfileState:
        """The arc length s and its rates ṡ, s̈ at time t [s] (clamped to ``[0, T]``)."""

    @abstractmethod
    def evaluate_many(self, times: npt.ArrayLike) -> ProfileSamples:
        """The arc length s and its rates ṡ, s̈ at an array of times [s], of the times' shape."""


@dataclass(frozen=True)
class HalfSineProfile(SpeedProfile):
    r"""Accelerate, cruise, decelerate, with half-sine acceleration phases (the paper's §5.1).

    With ``T_a, T_c, T_d`` the accel, cruise and decel times and v_c the cruise
    speed,

    .. math::

        \ddot s = a_{max} \sin(\pi t / T_a), \quad a_{max} = \frac{\pi v_c}{2 T_a},
        \qquad 0 \le t \le T_a,

    so ṡ = (v_c/2)(1 − cos(π t/T_a)) rises from 0 to v_c with zero acceleration at
    both ends of the phase; then ṡ = v_c for T_c; then the mirror image
    s̈ = −(π v_c / 2 T_d) sin(π τ / T_d), τ = t − T_a − T_c, brings the speed back
    to 0 in T_d. Speed and acceleration are continuous (the jerk is not: it
    jumps at the phase boundaries). The distance is

    .. math::

        L = v_c \left(\tfrac{T_a}{2} + T_c + \tfrac{T_d}{2}\right),

    and the mean speed is L / T. Use :meth:`from_length` to give L instead of v_c.

    Parameters
    ----------
    accel_time
        T_a [s], > 0.
    cruise_time
        T_c [s], ≥ 0 (0: no cruise phase).
    decel_time
        T_d [s], > 0.
    cruise_speed
        v_c [m/s], > 0; the peak speed.

    Raises
    ------
    ParameterError
        If a time or the speed is out of range or not finite.
    """

    accel_time: float
    cruise_time: float
    decel_time: float
    cruise_speed: float
    _w_a: float = field(init=False, repr=False, compare=False)
    _w_d: float = field(init=False, repr=False, compare=False)
    _half_v: float = field(init=False, repr=False, compare=False)
    _t_cruise_end: float = field(init=False, repr=False, compare=False)
    _t_end: float = field(init=False, repr=False, compare=False)
    _s_accel: float = field(init=False, repr=False, compare=False)
    _s_cruise_end: float = field(init=False, repr=False, compare=False)
    _length: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        t_a = _v.number(self.accel_time, "accel_time", low=0.0, low_open=True)
        t_c = _v.number(self.cruise_time, "cruise_time", low=0.0)
        t_d = _v.number(self.decel_time, "decel_time", low=0.0, low_open=True)
        v_c = _v.number(self.cruise_speed, "cruise_speed", low=0.0, low_open=True)
        put = object.__setattr__
        put(self, "accel_time", t_a)
        put(self, "cruise_time", t_c)
        put(self, "decel_time", t_d)
        put(self, "cruise_speed", v_c)
        put(self, "_w_a", math.pi / t_a)
        put(self, "_w_d", math.pi / t_d)
        put(self, "_half_v", 0.5 * v_c)
        put(self, "_t_cruise_end", t_a + t_c)
        put(self, "_t_end", t_a + t_c + t_d)
        put(self, "_s_accel", 0.5 * v_c * t_a)
        put(self, "_s_cruise_end", 0.5 * v_c * t_a + v_c * t_c)
        put(self, "_length", v_c * (0.5 * t_a + t_c + 0.5 * t_d))

    @classmethod
    def from_length(
        cls, length: float, accel_time: float, cruise_time: float, decel_time: float
    ) -> HalfSineProfile:
        """The profile covering ``length`` [m] in the given phase times [s].

        Solves ``v_c = L / (T_a/2 + T_c + T_d/2)``; e.g. 7.0 m in 10/10/10 s gives
        v_c = 0.35 m/s.

        Raises
        ------
        ParameterError
            If ``length`` is not > 0, or a time is out of range.
        """
        l = _v.number(length, "length", low=0.0, low_open=True)
        t_a = _v.number(accel_time, "accel_time", low=0.0, low_open=True)
        t_c = _v.number(cruise_time, "cruise_time", low=0.0)
        t_d = _v.number(decel_time, "decel_time", low=0.0, low_open=True)
        return cls(t_a, t_c, t_d, l / (0.5 * t_a + t_c + 0.5 * t_d))

    @property
    def duration(self) -> float:
        """T = T_a + T_c + T_d [s]."""
        return self._t_end

    @property
    def length(self) -> float:
        """L = v_c (T_a/2 + T_c + T_d/2) [m]."""
        return self._length

    @property
    def peak_acceleration(self) -> float:
        """Largest s̈ of the accel phase, π v_c / (2 T_a) [m/s²]."""
        return self._half_v * self._w_a

    @property
    def peak_deceleration(self) -> float:
        """Largest −s̈ of the decel phase, π v_c / (2 T_d) [m/s²]."""
        return self._half_v * self._w_d

    def evaluate(self, t: float) -> ProfileState:
        """Arc length s [m], ṡ [m/s], s̈ [m/s²] at time t [s], clamped to ``[0, T]``.

        Raises
        ------
        ParameterError
            If t is NaN.
        """
        if t <= 0.0:
            return ProfileState(0.0, 0.0, 0.0)
        hv = self._half_v
        if t < self.accel_time:
            w = self._w_a
            x = w * t
            return ProfileState(
                hv * (t - math.sin(x) / w), hv * (1.0 - math.cos(x)), hv * w * math.sin(x)
            )
        if t < self._t_cruise_end:
            return ProfileState(
                self._s_accel + self.cruise_speed * (t - self.accel_time), self.cruise_speed, 0.0
            )
        if t < self._t_end:
            w = self._w_d
            tau = t - self._t_cruise_end
            x = w * tau
            return ProfileState(
                self._s_cruise_end + hv * (tau + math.sin(x) / w),
                hv * (1.0 + math.cos(x)),
                -hv * w * math.sin(x),
            )
        if t >= self._t_end:
            return ProfileState(self._length, 0.0, 0.0)
        raise ParameterError("t", f"must be a number, got {t!r}")

    def evaluate_many(self, times: npt.ArrayLike) -> ProfileSamples:
        """Arc length s, ṡ, s̈ at an array of times [s]; outputs have the times' shape.

        Raises
        ------
        ParameterError
            If a time is NaN.
        """
        t = _v.times(times)
        s = np.zeros(t.shape)
        v = np.zeros(t.shape)
        a = np.zeros(t.shape)
        hv = self._half_v

        m = (t > 0.0) & (t < self.accel_time)
        w = self._w_a
        x = w * t[m]
        s[m] = hv * (t[m] - np.sin(x) / w)
        v[m] = hv * (1.0 - np.cos(x))
        a[m] = hv * w * np.sin(x)

        m = (t >= self.accel_time) & (t < self._t_cruise_end)
        s[m] = self._s_accel + self.cruise_speed * (t[m] - self.accel_time)
        v[m] = self.cruise_speed

        m = (t >= self._t_cruise_end) & (t < self._t_end)
        w = self._w_d
        tau = t[m] - self._t_cruise_end
        x = w * tau
        s[m] = self._s_cruise_end + hv * (tau + np.sin(x) / w)
        v[m] = hv * (1.0 + np.cos(x))
        a[m] = -hv * w * np.sin(x)

        s[t >= self._t_end] = self._length
        return ProfileSamples(s, v, a)
