"""Declarative schemas of the input files: what keys a table holds and what each value may be.

A schema is a tree of specs (:class:`Table`, :class:`TableArray`,
:class:`Number`, :class:`Integer`, :class:`Vector`, :class:`Flag`,
:class:`Choice`, :class:`Text`, :class:`AnyOf`, :class:`Opaque`);
``spec.check(value, field)`` returns the value checked and normalized or
raises :class:`~uvms_opt.exceptions.ParameterError` whose one-line message
starts with the dotted field (``manipulator.links[2].length``) and states the
accepted keys or range. Relations between a table's values are functions run
once every value of the table is checked. Each file kind has one schema:
:data:`uvms_opt.model.parameter_schema.PARAMETER_FILE`,
:data:`uvms_opt.sim.scenario_schema.SCENARIO_FILE` and
:data:`~uvms_opt.sim.scenario_schema.RUN_RECORD`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from .exceptions import ParameterError

__all__ = [
    "AnyOf",
    "Choice",
    "Context",
    "Deferred",
    "Flag",
    "Integer",
    "Number",
    "Opaque",
    "Relation",
    "Spec",
    "Table",
    "TableArray",
    "Text",
    "Vector",
]

Context = Mapping[str, int]
"""Sizes a schema refers to by name (``{"n_dof": 9, "n_joints": 3}``)."""

Relation = Callable[[dict[str, Any], str, Context], None]
"""``relation(table, path, context)``: raises ParameterError naming the field it rejects; the
table's values are already checked."""


def _fmt(x: float) -> str:
    return "inf" if x == math.inf else "-inf" if x == -math.inf else f"{x:g}"


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else f"{text[:57]}..."


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, list | tuple):
        return "an array"
    return type(value).__name__


class Spec(ABC):
    """What one value may be."""

    @abstractmethod
    def check(self, value: Any, name: str, context: Context | None = None) -> Any:
        """``value`` checked (and normalized) as the field ``name``; else ParameterError."""

    @abstractmethod
    def describe(self) -> str:
        """The accepted values, for messages and documentation."""


@dataclass(frozen=True)
class Number(Spec):
    """A finite real number in a range (booleans are not numbers).

    Attributes
    ----------
    low, high
        Bounds of the range.
    low_open, high_open
        Whether the bound itself is excluded.
    unit
        Unit for messages, e.g. ``"kg"``.
    """

    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False
    unit: str = ""

    def describe(self) -> str:
        """``"a number in (0, 100] kg"`` (``"a finite number"`` without bounds)."""
        if self.low == -math.inf and self.high == math.inf:
            return "a finite number"
        return f"a number in {self.range()}"

    def range(self) -> str:
        """The interval as text, with the unit."""
        lo = "(" if self.low_open or self.low == -math.inf else "["
        hi = ")" if self.high_open or self.high == math.inf else "]"
        unit = f" {self.unit}" if self.unit else ""
        return f"{lo}{_fmt(self.low)}, {_fmt(self.high)}{hi}{unit}"

    def check(self, value: Any, name: str, context: Context | None = None) -> float:
        """``value`` as a float inside the range."""
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParameterError(name, f"expected {self.describe()}, got {_short(value)}")
        try:
            x = float(value)
        except OverflowError:  # an integer beyond the float range
            x = math.inf if value > 0 else -math.inf
        if not math.isfinite(x):
            bounded = self.low > -math.inf or self.high < math.inf
            where = f", in {self.range()}" if bounded else ""
            raise ParameterError(name, f"must be finite{where}, got {x}")
        below = x <= self.low if self.low_open else x < self.low
        above = x >= self.high if self.high_open else x > self.high
        if below or above:
            raise ParameterError(name, f"must lie in {self.range()}, got {x:g}")
        return x


@dataclass(frozen=True)
class Integer(Spec):
    """An integer in [low, high] (a float with an integral value is not accepted)."""

    low: int
    high: int

    def describe(self) -> str:
        """``"an integer in [1, 100]"``."""
        return f"an integer in [{self.low}, {self.high}]"

    def check(self, value: Any, name: str, context: Context | None = None) -> int:
        """``value`` as an int inside the range."""
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(name, f"expected {self.describe()}, got {_short(value)}")
        if not self.low <= value <= self.high:
            raise ParameterError(name, f"must be {self.describe()}, got {_short(value)}")
        return int(value)


@dataclass(frozen=True)
class Flag(Spec):
    """A boolean: TOML/JSON ``true`` or ``false`` (the string ``"false"`` is not one)."""

    def describe(self) -> str:
        """``"true or false"``."""
        return "true or false"

    def check(self, value: Any, name: str, context: Context | None = None) -> bool:
        """``value`` if it is a bool."""
        if not isinstance(value, bool):
            raise ParameterError(name, f"expected true or false, got {_short(value)}")
        return value


@dataclass(frozen=True)
class Choice(Spec):
    """One of a fixed set of strings."""

    options: tuple[str, ...]

    def describe(self) -> str:
        """``"one of ['a', 'b']"``."""
        return f"one of {list(self.options)}"

    def check(self, value: Any, name: str, context: Context | None = None) -> str:
        """``value`` if it is one of the options."""
        if not isinstance(value, str) or value not in self.options:
            raise ParameterError(name, f"expected {self.describe()}, got {_short(value)}")
        return value


@dataclass(frozen=True)
class Text(Spec):
    """A non-empty string of printable characters, at most ``max_length`` long."""

    max_length: int = 4096

    def describe(self) -> str:
        """``"a non-empty string of at most N characters"``."""
        return f"a non-empty string of at most {self.max_length} characters"

    def check(self, value: Any, name: str, context: Context | None = None) -> str:
        """``value`` if it is such a string."""
        if not isinstance(value, str) or not value or len(value) > self.max_length:
            raise ParameterError(name, f"expected {self.describe()}, got {_short(value)}")
        if not value.isprintable():
            raise ParameterError(name, f"must hold printable characters only, got {_short(value)}")
        return value


@dataclass(frozen=True)
class Vector(Spec):
    """An array of numbers, each checked by ``item``; ``field[i]`` names a bad entry.

    Attributes
    ----------
    item
        The spec of every entry.
    size
        The exact length, an int or the name of a size in the context
        (``"n_dof"``); None: any length in [min_size, max_size].
    broadcast
        Whether one number stands for ``size`` equal entries.
    """

    item: Spec
    size: int | str | None = None
    broadcast: bool = False
    min_size: int = 1
    max_size: int = 64

    def _size(self, context: Context | None) -> int | None:
        if isinstance(self.size, str):
            return None if context is None else context.get(self.size)
        return self.size

    def describe(self) -> str:
        """``"a list of 3 numbers in [...]"``."""
        n = self.size if self.size is not None else f"{self.min_size}..{self.max_size}"
        scalar = " (or one, for all)" if self.broadcast else ""
        return f"a list of {n} entries{scalar}, each {self.item.describe()}"

    def check(self, value: Any, name: str, context: Context | None = None) -> list[Any]:
        """``value`` as a list of checked entries."""
        n = self._size(context)
        if self.broadcast and n is not None and not isinstance(value, list | tuple | Mapping):
            return [self.item.check(value, name, context)] * n
        if not isinstance(value, list | tuple):
            raise ParameterError(name, f"expected {self.describe()}, got {_short(value)}")
        if n is not None and len(value) != n:
            raise ParameterError(
                name, f"expected a list of {n} entries, got {len(value)}: {_short(value)}"
            )
        if not self.min_size <= len(value) <= self.max_size:
            raise ParameterError(
                name, f"expected {self.min_size} to {self.max_size} entries, got {len(value)}"
            )
        return [self.item.check(v, f"{name}[{i}]", context) for i, v in enumerate(value)]


@dataclass(frozen=True)
class AnyOf(Spec):
    """The first of several specs that accepts the value (e.g. ``"all"`` or a list)."""

    options: tuple[Spec, ...]

    def describe(self) -> str:
        """The options joined by "or"."""
        return " or ".join(o.describe() for o in self.options)

    def check(self, value: Any, name: str, context: Context | None = None) -> Any:
        """The value as the first option that accepts it."""
        for option in self.options:
            try:
                return option.check(value, name, context)
            except ParameterError:
                continue
        raise ParameterError(name, f"expected {self.describe()}, got {_short(value)}")


@dataclass(frozen=True)
class Opaque(Spec):
    """A value the section's own reader checks (named in ``reader``); here any value."""

    reader: str

    def describe(self) -> str:
        """Where it is checked."""
        return f"checked by {self.reader}"

    def check(self, value: Any, name: str, context: Context | None = None) -> Any:
        """``value`` unchanged."""
        return value


@dataclass(frozen=True)
class Deferred(Spec):
    """A spec built when a value is checked: for tables whose keys come from a registry.

    Attributes
    ----------
    factory
        Returns the spec (e.g. a :class:`Table` with one sub-table per
        registered controller).
    summary
        What it accepts, for messages.
    """

    factory: Callable[[], Spec]
    summary: str

    def describe(self) -> str:
        """The summary."""
        return self.summary

    def check(self, value: Any, name: str, context: Context | None = None) -> Any:
        """``value`` checked by the spec the factory returns now."""
        return self.factory().check(value, name, context)


@dataclass(frozen=True)
class Table(Spec):
    """A table with known keys: each checked by its spec, then the relations.

    Attributes
    ----------
    fields
        Key → spec.
    optional
        Keys that may be absent (every other key is required).
    relations
        Checks between the values (:data:`Relation`), run in order.
    open
        Whether keys not in ``fields`` are accepted (unchecked); never for a
        file's own tables.
    """

    fields: Mapping[str, Spec]
    optional: frozenset[str] = frozenset()
    relations: tuple[Relation, ...] = ()
    open: bool = False
    summary: str = field(default="a table")

    def describe(self) -> str:
        """``"a table of keys [...]"``."""
        return f"{self.summary} of keys {sorted(self.fields)}"

    def check(self, value: Any, name: str, context: Context | None = None) -> dict[str, Any]:
        """``value`` as a dict of checked values (absent optional keys stay absent)."""
        ctx = context or {}
        if not isinstance(value, Mapping):
            what = "missing table" if value is None else f"expected a table, got {_short(value)}"
            raise ParameterError(name or "file", what)
        prefix = f"{name}." if name else ""
        out: dict[str, Any] = {}
        for key in value:
            if key not in self.fields and not self.open:
                raise ParameterError(
                    f"{prefix}{key}", f"unknown key; expected one of {sorted(self.fields)}"
                )
        for key, spec in self.fields.items():
            if key not in value:
                if key not in self.optional:
                    raise ParameterError(f"{prefix}{key}", f"missing field: {spec.describe()}")
                continue
            out[key] = spec.check(value[key], f"{prefix}{key}", ctx)
        if self.open:
            out.update({k: v for k, v in value.items() if k not in self.fields})
        for relation in self.relations:
            relation(out, name, ctx)
        return out


@dataclass(frozen=True)
class TableArray(Spec):
    """An array of tables (TOML ``[[name]]``), ``field[i].key`` naming a bad entry."""

    item: Table
    min_size: int = 1
    max_size: int = 16

    def describe(self) -> str:
        """``"an array of 1..16 tables"``."""
        return f"an array of {self.min_size} to {self.max_size} tables"

    def check(self, value: Any, name: str, context: Context | None = None) -> list[dict[str, Any]]:
        """``value`` as a list of checked tables."""
        if not isinstance(value, Sequence) or isinstance(value, str):
            raise ParameterError(name, f"expected {self.describe()}, got {_short(value)}")
        if not self.min_size <= len(value) <= self.max_size:
            raise ParameterError(name, f"expected {self.describe()}, got {len(value)}")
        return [self.item.check(v, f"{name}[{i}]", context) for i, v in enumerate(value)]
