"""Actuator faults: "actuator i stuck at value v from time t".

An allocator only needs the stuck values at the time it allocates
(:meth:`FaultMask.stuck`). Which faults are active depends on that time as
soon as one has a start time: asking without a time is then an error
(:class:`~uvms_opt.exceptions.ParameterError` naming ``t``), never a guess —
with "every fault" a fault due at 12 s would act from the start, with "none"
it would never act.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass

import numpy as np

from ..exceptions import ParameterError
from .base import check_time

__all__ = ["Fault", "FaultMask"]


@dataclass(frozen=True)
class Fault:
    """One actuator stuck at a value.

    Attributes
    ----------
    actuator
        Index in F_td (0–4 thrusters, 5… joint motors).
    value
        The stuck command [N for a thruster, N·m for a joint motor].
    start
        Time from which it is stuck [s]; ``-inf`` for "always".
    """

    actuator: int
    value: float
    start: float = -math.inf

    def __post_init__(self) -> None:
        if isinstance(self.actuator, bool) or not isinstance(self.actuator, int | np.integer):
            raise ParameterError("fault.actuator", f"expected an int, got {self.actuator!r}")
        if self.actuator < 0:
            raise ParameterError("fault.actuator", f"must be >= 0, got {self.actuator}")
        if not math.isfinite(float(self.value)):
            raise ParameterError("fault.value", f"must be finite, got {self.value}")
        if math.isnan(float(self.start)):
            raise ParameterError("fault.start", "must not be NaN")

    @property
    def timed(self) -> bool:
        """True if the fault starts at a time (not "always"): it then needs the time."""
        return self.start != -math.inf

    def active(self, t: float | None = None) -> bool:
        """True if stuck at time ``t`` [s].

        ``t=None`` is allowed for a fault that is always active only; a timed
        fault raises :class:`~uvms_opt.exceptions.ParameterError` (field ``t``).
        """
        t = check_time(t, finite=False)
        if t is None:
            if self.timed:
                raise ParameterError(
                    "t",
                    f"the fault of actuator {self.actuator} starts at {self.start} s: "
                    "give the time [s] it is asked at",
                )
            return True
        return self.start <= t


@dataclass(frozen=True)
class FaultMask:
    """A set of actuator faults.

    When several faults of one actuator are active, the one started last
    holds (ties: the later in ``faults``).

    Attributes
    ----------
    faults
        The faults, in any order.
    """

    faults: tuple[Fault, ...] = ()

    def __post_init__(self) -> None:
        faults = tuple(self.faults)
        for f in faults:
            if not isinstance(f, Fault):
                raise ParameterError("faults", f"expected Fault items, got {f!r}")
        object.__setattr__(self, "faults", faults)

    @classmethod
    def of(cls, faults: FaultMask | Fault | Iterable[Fault] | None) -> FaultMask:
        """``faults`` as a mask (None: no fault; one :class:`Fault`: that fault).

        Raises
        ------
        ParameterError
            Field ``fault``: not a mask, a Fault, nor an iterable of Faults.
        """
        if faults is None:
            return cls()
        if isinstance(faults, FaultMask):
            return faults
        if isinstance(faults, Fault):
            return cls((faults,))
        if isinstance(faults, (str, bytes, Mapping)) or not isinstance(faults, Iterable):
            raise ParameterError(
                "fault", f"expected a FaultMask, a Fault or Faults, got {faults!r}"[:300]
            )
        return cls(tuple(faults))

    def __iter__(self) -> Iterator[Fault]:
        return iter(self.faults)

    def __len__(self) -> int:
        return len(self.faults)

    @property
    def timed(self) -> bool:
        """True if some fault starts at a time: :meth:`stuck` then needs ``t``."""
        return any(f.timed for f in self.faults)

    def check(self, n_inputs: int) -> None:
        """ParameterError unless every actuator index is < ``n_inputs``."""
        for f in self.faults:
            if f.actuator >= n_inputs:
                raise ParameterError(
                    "fault.actuator", f"{f.actuator} out of range: there are {n_inputs} actuators"
                )

    def stuck(self, n_inputs: int, t: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Mask (n_inputs,) of the actuators stuck at ``t`` [s] and their values (n_inputs,).

        ``t=None`` only when no fault is timed (:attr:`timed`); otherwise
        :class:`~uvms_opt.exceptions.ParameterError` (field ``t``). Values of
        free actuators are 0.
        """
        self.check(n_inputs)
        mask = np.zeros(n_inputs, dtype=bool)
        values = np.zeros(n_inputs)
        since = np.full(n_inputs, -math.inf)
        for f in self.faults:
            if f.active(t) and (not mask[f.actuator] or f.start >= since[f.actuator]):
                mask[f.actuator] = True
                values[f.actuator] = float(f.value)
                since[f.actuator] = f.start
        return mask, values
