"""Per-method settings of a campaign: method label → that method's own scenario changes.

A campaign compares methods on the same draws of the conditions; each method
may carry its own tuning (its estimator's, controller's or planner's keys,
e.g. the H∞ weights or the IDC time constant). A method *label* is
``<controller>_<planner>[_<allocator>][@<tag>]``: the part before ``@`` is the
method run, the whole label names its rows and run files, so one campaign can
hold several settings of one method (``proposed_c1@s03``). A settings file
(JSON, or TOML with one table per label) maps labels to changes::

    {"proposed_c1": {"controller": {"T": 0.4}},
     "hinf_ekf_c1": {"controller": {"hinf": {"gamma": 3.0}}}}

The draw owns ``seed``, ``plant`` and ``sensors`` (the conditions) and the
scenario owns the task (``trajectory``, ``duration``), so a method's settings
may change only :data:`SECTIONS`.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..exceptions import ConfigError, ParameterError

__all__ = ["SECTIONS", "load_settings", "method_of", "validate_settings"]

SECTIONS: tuple[str, ...] = ("controller", "estimator", "planner")
"""The scenario tables a method's settings may change."""

_TAG = re.compile(r"^[A-Za-z0-9_.+-]{1,64}$")


def method_of(label: str) -> str:
    """The method a label runs: ``"proposed_c1@s03"`` → ``"proposed_c1"``.

    Raises
    ------
    ParameterError
        Field ``method``: a tag that is empty, longer than 64 characters or not
        of letters, digits and ``_.+-`` (it becomes part of a file name).
    """
    name, at, tag = str(label).partition("@")
    if at and not _TAG.match(tag):
        raise ParameterError(
            "method", f"{label!r}: the tag after '@' must be 1-64 of letters, digits, _.+-"
        )
    return name


def validate_settings(
    settings: Mapping[str, Any], methods: Sequence[str]
) -> dict[str, dict[str, Any]]:
    """``settings`` checked against the campaign's ``methods``: a plain dict of dicts.

    Only the shape is checked here (each key a label in ``methods``, each value
    a table of :data:`SECTIONS`); the keys inside are checked by the scenario's
    schema when the campaign builds each run's scenario, before any run.

    Raises
    ------
    ParameterError
        Field ``settings``: not a table, or a label not in ``methods`` (the
        message lists them); field ``settings.<label>``: not a table, or a
        table other than :data:`SECTIONS`.
    """
    if not isinstance(settings, Mapping):
        raise ParameterError("settings", f"expected a table of method → changes, got {settings!r}")
    out: dict[str, dict[str, Any]] = {}
    for label, changes in settings.items():
        if label not in methods:
            raise ParameterError(
                "settings", f"{label!r} is not a method of the campaign; methods: "
                f"{', '.join(methods)}"
            )  # fmt: skip
        if not isinstance(changes, Mapping):
            raise ParameterError(f"settings.{label}", f"expected a table, got {changes!r}")
        bad = sorted(set(changes) - set(SECTIONS))
        if bad:
            raise ParameterError(
                f"settings.{label}", f"a method may change only {', '.join(SECTIONS)} (the draw "
                f"sets seed, plant, sensors); got {', '.join(map(repr, bad))}"
            )  # fmt: skip
        for k, v in changes.items():
            if not isinstance(v, Mapping):
                raise ParameterError(f"settings.{label}.{k}", f"expected a table, got {v!r}")
        out[str(label)] = json.loads(json.dumps(changes))  # a plain, JSON-ready copy
    return out


def load_settings(path: str | Path) -> dict[str, Any]:
    """A settings file: JSON (``.json``) or TOML (any other name); label → changes.

    Raises
    ------
    ConfigError
        Field ``settings``: the file is missing or not valid JSON / TOML.
    """
    from ..io import parse_toml, read_json, read_text

    p = Path(path)
    if not p.is_file():
        raise ConfigError("settings", f"{p} is not a file")
    if p.suffix.lower() == ".json":
        try:
            data = read_json(p, "settings")
        except ParameterError as exc:
            raise ConfigError("settings", f"{p}: {exc.message}") from None
    else:
        try:
            data = parse_toml(read_text(p), "settings")
        except ParameterError as exc:
            raise ConfigError("settings", f"{p}: {exc.message}") from None
    if not isinstance(data, dict):
        raise ConfigError("settings", f"{p}: expected a table of method → changes")
    return data
