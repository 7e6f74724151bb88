"""Settings read from one scenario table, and that table's entry in the scenario schema.

:class:`TableSettings` is the base of the frozen settings dataclasses of
``[planner.trajopt]`` (:class:`~.settings.TrajoptSettings`) and
``[planner.rhc]`` (:class:`~.receding.RecedingSettings`): absent keys take
the defaults, an unknown key is refused with the known ones, each value is
checked by the dataclass itself. :class:`TableSpec` puts such a table in a
scenario's schema.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import Any, ClassVar, Self

from ...exceptions import ParameterError
from ...schema import Context, Spec

__all__ = ["TableSettings", "TableSpec"]


class TableSettings:
    """A frozen dataclass of one scenario table (``TABLE``: its dotted name)."""

    TABLE: ClassVar[str]

    @classmethod
    def from_table(cls, raw: Mapping[str, Any] | None) -> Self:
        """The settings of the table ``raw`` (absent keys: the defaults; None: all of them)."""
        raw = {} if raw is None else raw
        if not isinstance(raw, Mapping):
            raise ParameterError(cls.TABLE, f"expected a table, got {raw!r}")
        known = {f.name for f in fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(raw) - known)
        if unknown:
            raise ParameterError(
                f"{cls.TABLE}.{unknown[0]}", f"unknown key; expected one of {sorted(known)}"
            )
        return cls(**dict(raw))

    def to_record(self) -> dict[str, Any]:
        """The settings as JSON-ready values."""
        return {f.name: getattr(self, f.name) for f in fields(self)}  # type: ignore[arg-type]


class TableSpec(Spec):
    """A scenario table checked by a :class:`TableSettings` class; ``doc`` says where it is read."""

    def __init__(self, settings: type[TableSettings], doc: str) -> None:
        self.settings = settings
        self.doc = doc

    def describe(self) -> str:
        """What it accepts."""
        return f"the [{self.settings.TABLE}] table ({self.doc})"

    def check(self, value: Any, name: str, context: Context | None = None) -> Any:
        """``value`` if the settings class accepts it."""
        self.settings.from_table(value)
        return value
