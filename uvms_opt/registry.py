"""Named components: a registry maps a name to a factory, its one-line summary and its needs.

The loop's parts (planners, controllers, estimators, allocators) are chosen by
name from a scenario, the CLI or :func:`uvms_opt.sim.build_method`; each kind
has one :class:`Registry`, and a user adds a component by registering a
factory, never by editing the code that dispatches.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from .exceptions import ParameterError

__all__ = ["Entry", "Registry"]

F = TypeVar("F", bound=Callable[..., Any])


@dataclass(frozen=True)
class Entry(Generic[F]):
    """One registered component.

    Attributes
    ----------
    name
        The name it is chosen by.
    factory
        Builds the component (the signature is the registry's, see its docstring).
    summary
        One line: what the component is (the first line of the factory's docstring
        unless given).
    needs
        What the component needs from the other parts of the loop, e.g.
        ``("disturbance estimate",)`` for a law that reads the estimator's
        lumped-disturbance state.
    provides
        What it gives the others, e.g. ``("disturbance estimate",)`` for an
        estimator that can carry one.
    """

    name: str
    factory: F
    summary: str
    needs: tuple[str, ...] = ()
    provides: tuple[str, ...] = ()


class Registry(Mapping[str, Entry[F]]):
    """Components of one kind by name, in registration order.

    Parameters
    ----------
    kind
        What is registered (``"planner"``, ``"controller"``, …): the field an
        unknown name is reported under.

    Examples
    --------
    >>> from uvms_opt.registry import Registry
    >>> shapes = Registry("shape")
    >>> @shapes.register("unit")
    ... def unit() -> float:
    ...     '''A shape of size one.'''
    ...     return 1.0
    >>> shapes["unit"].summary
    'A shape of size one.'
    >>> shapes["square"]
    Traceback (most recent call last):
    ...
    uvms_opt.exceptions.ParameterError: shape: expected one of ['unit'], got 'square'
    """

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, Entry[F]] = {}

    def register(
        self,
        name: str,
        factory: F | None = None,
        *,
        summary: str | None = None,
        needs: tuple[str, ...] = (),
        provides: tuple[str, ...] = (),
        replace: bool = False,
    ) -> Any:
        """Register ``factory`` under ``name``; without a factory, a decorator that does.

        Parameters
        ----------
        name
            A new name (an existing one only with ``replace=True``).
        factory
            The factory; omitted, ``register`` returns a decorator.
        summary
            One line; default the first line of the factory's docstring.
        needs, provides
            See :class:`Entry`.
        replace
            Allow replacing an existing entry.
        """
        if not isinstance(name, str) or not name or not name.isidentifier():
            raise ParameterError(self.kind, f"a name must be an identifier, got {name!r}")
        if name in self._entries and not replace:
            raise ParameterError(self.kind, f"{name!r} is already registered")

        def add(f: F) -> F:
            if not callable(f):
                raise ParameterError(self.kind, f"the factory of {name!r} is not callable")
            text = summary if summary is not None else (f.__doc__ or "").strip()
            line = text.splitlines()[0].strip() if text else ""
            if not line:
                raise ParameterError(self.kind, f"{name!r} needs a one-line summary")
            self._entries[name] = Entry(name, f, line, tuple(needs), tuple(provides))
            return f

        if factory is None:
            return add
        add(factory)
        return factory

    def __getitem__(self, name: str) -> Entry[F]:
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            raise ParameterError(
                self.kind, f"expected one of {list(self._entries)}, got {name!r}"
            ) from None

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {list(self._entries)})"

    def check(self, name: str) -> str:
        """``name`` if registered, else the one-line error listing the known names."""
        return self[name].name

    def help(self, indent: str = "  ") -> str:
        """One line per entry, ``name  summary [needs: …]`` (what the CLI's help lists)."""
        width = max((len(n) for n in self._entries), default=0)
        lines = []
        for e in self._entries.values():
            extra = f" [needs: {', '.join(e.needs)}]" if e.needs else ""
            lines.append(f"{indent}{e.name:<{width}}  {e.summary}{extra}")
        return "\n".join(lines)
