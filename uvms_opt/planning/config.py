"""Planner configuration from the scenario files (``[trajectory]`` and ``[planner]``).

The shipped scenarios ``line`` and ``circle`` hold Table 5 as decoded in
SPEC §6; a user passes the path of their own TOML file in the same layout.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ConfigError, ParameterError

__all__ = ["SCENARIOS", "PlannerConfig", "load_scenario"]

SCENARIOS = ("line", "circle")
"""Scenarios shipped with the package."""

_VARIANTS = ("pinv", "c1", "c2", "c1_explicit")
_KINDS = ("line", "circle")


def load_scenario(name_or_path: str | Path) -> dict[str, Any]:
    """The raw scenario table of a shipped scenario name or a TOML file path."""
    name = str(name_or_path)
    try:
        if name in SCENARIOS:
            text = resources.files("uvms_opt").joinpath(f"data/scenarios/{name}.toml").read_text()
        else:
            path = Path(name)
            if not path.is_file():
                raise ConfigError(
                    "scenario", f"{name!r} is neither one of {list(SCENARIOS)} nor a file"
                )
            text = path.read_text()
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("scenario", f"{name}: invalid TOML: {exc}") from exc
    except OSError as exc:
        raise ConfigError("scenario", f"{name}: cannot read: {exc}") from exc


def _num(d: Mapping[str, Any], key: str, low: float, high: float, path: str) -> float:
    v = d.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ParameterError(f"{path}.{key}", f"expected a number in [{low}, {high}], got {v!r}")
    if not low <= v <= high:
        raise ParameterError(f"{path}.{key}", f"must lie in [{low}, {high}], got {v}")
    return float(v)


def _vec(d: Mapping[str, Any], key: str, n: int, low: float, high: float, path: str) -> np.ndarray:
    v = d.get(key)
    if not isinstance(v, list) or len(v) != n:
        raise ParameterError(f"{path}.{key}", f"expected a list of {n} numbers, got {v!r}")
    out = np.array([_num({key: x}, key, low, high, path) for x in v])
    return out


def _choice(d: Mapping[str, Any], key: str, choices: tuple[str, ...], path: str) -> str:
    v = d.get(key)
    if v not in choices:
        raise ParameterError(f"{path}.{key}", f"expected one of {list(choices)}, got {v!r}")
    return str(v)


@dataclass(frozen=True)
class PlannerConfig:
    """Settings of the closed-form planner (SPEC §6, Table 5).

    Attributes
    ----------
    trajectory
        ``"line"`` or ``"circle"``.
    variant
        ``"pinv"``, ``"c1"``, ``"c2"`` (or the rejected ``"c1_explicit"``).
    dt
        Planning period [s].
    K_f
        Primary gain diagonal (6,) [1/s].
    K_s
        Secondary gain [1/s].
    alpha
        α1..α4 of (39) as used (after ``table5_reading``), shape (4,).
    lam, t_s
        λ [1/s] and t_s [s] of (8).
    K_zeta
        Self-motion gain diagonal (9,).
    table5_reading
        ``"aligned"`` (SPEC's default) or ``"shifted"`` for the line row.
    w_reading
        ``"weight"`` (default) or ``"inverse"`` for the (40) matrix.
    """

    trajectory: str
    variant: str
    dt: float
    K_f: np.ndarray
    K_s: float
    alpha: np.ndarray
    lam: float
    t_s: float
    K_zeta: np.ndarray
    table5_reading: str = "aligned"
    w_reading: str = "weight"

    @classmethod
    def from_scenario(cls, scenario: Mapping[str, Any], **overrides: Any) -> PlannerConfig:
        """Validated settings from a scenario table; ``overrides`` replace planner fields."""
        traj = scenario.get("trajectory")
        plan = scenario.get("planner")
        if not isinstance(traj, Mapping):
            raise ParameterError("trajectory", "missing table")
        if not isinstance(plan, Mapping):
            raise ParameterError("planner", "missing table")
        plan = {**plan, **{k: v for k, v in overrides.items() if v is not None}}
        p = "planner"
        alpha = _vec(plan, "alpha", 4, -1.0, 1.0, p)
        reading = _choice(plan, "table5_reading", ("aligned", "shifted"), p)
        if reading == "shifted":
            # The line row's "0.05 0.3" read as α3, α4 (SPEC §6: rejected).
            alpha = np.array([alpha[0], alpha[1], alpha[3], plan.get("lam", 0.3)], dtype=float)
        return cls(
            trajectory=_choice(traj, "kind", _KINDS, "trajectory"),
            variant=_choice(plan, "variant", _VARIANTS, p),
            dt=_num(plan, "dt", 1e-4, 1.0, p),
            K_f=_vec(plan, "K_f", 6, 0.0, 1e3, p),
            K_s=_num(plan, "K_s", 0.0, 1e3, p),
            alpha=alpha,
            lam=_num(plan, "lam", 1e-6, 1e3, p),
            t_s=_num(plan, "t_s", 0.0, 1e5, p),
            K_zeta=_vec(plan, "K_zeta", 9, 0.0, 1e3, p),
            table5_reading=reading,
            w_reading=_choice(plan, "w_reading", ("weight", "inverse"), p),
        )
