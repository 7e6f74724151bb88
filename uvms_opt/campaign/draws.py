"""Draws of a campaign: the conditions of one run, seeded, typed, mapped to scenario changes.

A :class:`Draw` holds the values of the varied conditions (docs/robustness.md,
*Draws*) and the run's noise seed; :meth:`Draw.changes` is the scenario
``changes`` table that reproduces it (``uvms_opt.sim.load(base, draw.changes(...))``).
Each variable is drawn from its own stream, ``SeedSequence(seed, spawn_key=(index, j))``
(j its position in :data:`VARIABLES`), so a draw depends only on the campaign's
seed and its index, and changing one variable's distribution leaves the others'
values as they were.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from ..exceptions import ParameterError
from ..model.parameter_types import UNCERTAINTY_GROUPS

__all__ = [
    "MAX_RUNS",
    "VARIABLES",
    "Distribution",
    "Draw",
    "Variable",
    "check_variable",
    "draw",
    "draws",
    "parse_distribution",
    "parse_vary",
]

MAX_RUNS = 10_000
"""The most draws of one campaign (the command line's ``--runs`` bound too)."""

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_CALL = re.compile(r"^\s*(const|uniform|normal|choice)\s*\((.*)\)\s*$")


@dataclass(frozen=True)
class Distribution:
    """A named distribution of one number.

    Attributes
    ----------
    kind
        ``"const"``, ``"uniform"`` (low, high), ``"normal"`` (mean, σ),
        ``"choice"`` (equally likely values) or ``"none"`` (nothing drawn: the
        condition is off).
    params
        The numbers in the parentheses.
    """

    kind: str
    params: tuple[float, ...] = ()

    def sample(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """``size`` independent draws (size,) from ``rng``."""
        if self.kind == "const":
            return np.full(size, self.params[0])
        if self.kind == "uniform":
            return rng.uniform(self.params[0], self.params[1], size)
        if self.kind == "normal":
            return rng.normal(self.params[0], self.params[1], size)
        if self.kind == "choice":
            return np.asarray(self.params, dtype=float)[rng.integers(0, len(self.params), size)]
        return np.full(size, np.nan)  # "none"

    def __str__(self) -> str:
        if self.kind == "none":
            return "none"
        return f"{self.kind}({', '.join(f'{p:g}' for p in self.params)})"


def parse_distribution(text: str, name: str = "vary") -> Distribution:
    """A distribution's text as a :class:`Distribution`.

    ``"uniform(0, 2)"``, ``"normal(1, 0.2)"``, ``"choice(-1, 1)"``, ``"const(3)"``,
    ``"3"`` or ``"none"``.

    Raises
    ------
    ParameterError
        Field ``name``: not one of these forms, or a uniform with high < low,
        a normal with σ < 0, an empty choice.
    """
    s = str(text).strip()
    forms = "a number, const(x), uniform(low, high), normal(mean, sigma), choice(a, b, ...), none"
    if s == "none":
        return Distribution("none")
    if re.fullmatch(_NUMBER, s):
        return Distribution("const", (float(s),))
    m = _CALL.match(s)
    if m is None:
        raise ParameterError(name, f"expected {forms}; got {s!r}")
    kind, inner = m.group(1), m.group(2)
    parts = [p.strip() for p in inner.split(",")] if inner.strip() else []
    if not all(re.fullmatch(_NUMBER, p) for p in parts):
        raise ParameterError(name, f"{kind}(...) takes numbers, got {s!r}")
    params = tuple(float(p) for p in parts)
    need = {"const": 1, "uniform": 2, "normal": 2}
    if kind in need and len(params) != need[kind]:
        raise ParameterError(name, f"{kind} takes {need[kind]} numbers, got {len(params)}")
    if kind == "choice" and not params:
        raise ParameterError(name, "choice takes at least one number")
    if kind == "uniform" and params[1] < params[0]:
        raise ParameterError(name, f"uniform(low, high) needs high >= low, got {s!r}")
    if kind == "normal" and params[1] < 0.0:
        raise ParameterError(name, f"normal(mean, sigma) needs sigma >= 0, got {s!r}")
    return Distribution(kind, params)


@dataclass(frozen=True)
class Variable:
    """One varied condition.

    Attributes
    ----------
    name
        The ``--vary`` name.
    default
        Its default distribution (docs/model.md §11's conditions).
    unit
        Unit of a drawn value.
    columns
        The names of the values it gives (one per component drawn).
    doc
        What it is.
    """

    name: str
    default: str
    unit: str
    columns: tuple[str, ...]
    doc: str


_COORDS = ("x", "y", "z", "phi", "theta", "psi")


def _offset_columns(n_joints: int) -> tuple[str, ...]:
    return tuple(f"offset_{c}" for c in (*_COORDS, *(f"q{i + 1}" for i in range(n_joints))))


def _variables(n_joints: int = 3) -> tuple[Variable, ...]:
    groups = tuple(f"uncertainty_{g}" for g in UNCERTAINTY_GROUPS)
    return (
        Variable("uncertainty_level", "0.1", "-", groups,
                 "relative model error of each parameter group (the paper's 10 %)"),
        Variable("uncertainty_sign", "choice(-1, 1)", "-", groups,
                 "sign of each group's error (the paper does not give it)"),
        Variable("current_scale", "1", "-", ("current_scale",),
                 "factor on the mean and the amplitudes of the current (38)"),
        Variable("current_phase_deg", "0", "deg",
                 ("current_phase_x_deg", "current_phase_y_deg", "current_phase_z_deg"),
                 "phase of the current's oscillation per NED axis"),
        Variable("current_heading_deg", "0", "deg", ("current_heading_deg",),
                 "direction of the current's mean flow from north, toward east"),
        Variable("payload_mass", "1", "kg", ("payload_mass",),
                 "payload at the end-effector (net weight mass × g in water)"),
        Variable("offset_scale", "1", "-", ("offset_scale",),
                 "factor on the magnitudes of the sensors' fixed offsets"),
        Variable("offset_sign", "choice(-1, 1)", "-", _offset_columns(n_joints),
                 "sign of each coordinate's sensor offset (its direction)"),
        Variable("fault", "none", "-", ("fault_actuator",),
                 "the failed actuator, an index into F_td (0..4 the thrusters); none: no fault"),
        Variable("fault_at", "uniform(0.2, 0.8)", "-", ("fault_at",),
                 "when the actuator fails, as a fraction of the run's duration"),
    )  # fmt: skip


VARIABLES: tuple[Variable, ...] = _variables()
"""The variables, in the order of their streams (a new one goes at the end)."""

_SIGNS = ("uncertainty_sign", "offset_sign")
_FRACTIONS = ("fault_at",)


def _support(dist: Distribution) -> tuple[float, ...] | None:
    """The values ``dist`` can give, or (low, high) of a uniform; None: unbounded or none."""
    if dist.kind in ("const", "choice"):
        return dist.params
    if dist.kind == "uniform":
        return dist.params
    if dist.kind == "normal" and dist.params[1] == 0.0:
        return dist.params[:1]
    return None


def check_variable(name: str, dist: Distribution) -> None:
    """Refuse a distribution that cannot give a valid value of variable ``name``.

    A sign (``uncertainty_sign``, ``offset_sign``) takes only −1 and +1 (a
    ``const`` or a ``choice`` of them); ``fault_at`` is a fraction of the run, in
    [0, 1] (a ``uniform`` within it, or values within it).

    Raises
    ------
    ParameterError
        Field ``vary.<name>``.
    """
    values = _support(dist)
    if name in _SIGNS:
        if dist.kind not in ("const", "choice") or any(v not in (-1.0, 1.0) for v in dist.params):
            raise ParameterError(
                f"vary.{name}", f"a sign takes only -1 and 1 (const or choice), got {dist}"
            )
    elif name in _FRACTIONS:
        if values is None or any(not 0.0 <= v <= 1.0 for v in values):
            raise ParameterError(
                f"vary.{name}", f"expected values in [0, 1] (a fraction of the run), got {dist}"
            )


def parse_vary(items: Sequence[str] | str | None) -> dict[str, Distribution]:
    """``["payload_mass=uniform(0,2)", ...]`` (or one comma-joined text) as name → distribution.

    Raises
    ------
    ParameterError
        Field ``vary``: an item without ``=``, an unknown name (the message lists
        the known ones), or a bad distribution (field ``vary.<name>``).
    """
    if items is None:
        return {}
    if isinstance(items, str):
        if not items.strip():
            raise ParameterError("vary", "empty; expected NAME=DIST[,NAME=DIST...]")
        items = _split_items(items)
    known = [v.name for v in VARIABLES]
    out: dict[str, Distribution] = {}
    for item in items:
        name, eq, dist = item.partition("=")
        name = name.strip()
        if not eq:
            raise ParameterError("vary", f"expected NAME=DIST, got {item!r}")
        if name not in known:
            raise ParameterError("vary", f"unknown name {name!r}; known: {', '.join(known)}")
        if name in out:
            raise ParameterError("vary", f"{name!r} given twice; give each name once")
        out[name] = parse_distribution(dist, f"vary.{name}")
        check_variable(name, out[name])
    return out


def _split_items(text: str) -> list[str]:
    """Split ``a=uniform(0,1),b=2`` at the commas outside parentheses."""
    items, depth, cur = [], 0, ""
    for ch in text:
        depth += (ch == "(") - (ch == ")")
        if ch == "," and depth == 0:
            items.append(cur)
            cur = ""
        else:
            cur += ch
    if cur.strip():
        items.append(cur)
    return [i for i in items if i.strip()]


@dataclass(frozen=True)
class Draw:
    """One draw of the conditions.

    Attributes
    ----------
    index
        Its index in the campaign.
    campaign_seed
        The campaign's seed (the draw's stream is ``SeedSequence(campaign_seed,
        spawn_key=(index, j))``).
    seed
        The run's seed (its noise; the scenario's ``seed``).
    values
        Column → value: the signed error per parameter group ``uncertainty_<group>``
        [-], ``current_scale`` [-], ``current_phase_{x,y,z}_deg`` and
        ``current_heading_deg`` [deg], ``payload_mass`` [kg], ``offset_scale`` [-],
        the signed offsets ``offset_{x,y,z}`` [m], ``offset_{phi,theta,psi,q1..}``
        [deg], ``fault_actuator`` (-1: none) and ``fault_start`` [s].
    """

    index: int
    campaign_seed: int
    seed: int
    values: Mapping[str, float] = field(default_factory=dict)

    def record(self) -> dict[str, Any]:
        """JSON-ready: index, campaign_seed, seed, values."""
        return {"index": self.index, "campaign_seed": self.campaign_seed, "seed": self.seed,
                "values": dict(self.values)}  # fmt: skip

    @classmethod
    def from_record(cls, d: Mapping[str, Any]) -> Draw:
        """The inverse of :meth:`record`."""
        return cls(int(d["index"]), int(d["campaign_seed"]), int(d["seed"]),
                   {k: float(v) for k, v in d["values"].items()})  # fmt: skip

    def changes(self, current: bool = True, gravity: float = 9.81) -> dict[str, Any]:
        """The scenario ``changes`` of this draw (docs/model.md §11 keys).

        Parameters
        ----------
        current
            Whether the scenario has the paper's current (its keys are
            written only then).
        gravity
            g [m/s²], for the payload's net weight m g.
        """
        v = self.values
        groups = {g: v[f"uncertainty_{g}"] for g in UNCERTAINTY_GROUPS}
        plant: dict[str, Any] = {
            "uncertainty_mode": "group",
            "uncertainty_groups": groups,
            "payload_mass": v["payload_mass"],
            "payload_net_weight": v["payload_mass"] * gravity,
        }
        if current:
            plant["current_scale"] = v["current_scale"]
            plant["current_phase_deg"] = [v[f"current_phase_{a}_deg"] for a in "xyz"]
            plant["current_heading_deg"] = v["current_heading_deg"]
        if v["fault_actuator"] >= 0:
            plant["fault"] = {"actuator": int(v["fault_actuator"]), "value": 0.0,
                              "start": v["fault_start"]}  # fmt: skip
        joints = sorted(k for k in v if k.startswith("offset_q"))
        sensors = {
            "position_mean": [v["offset_x"], v["offset_y"], v["offset_z"]],
            "attitude_mean_deg": [v["offset_phi"], v["offset_theta"], v["offset_psi"]],
            "joint_mean_deg": [v[k] for k in joints],
        }
        return {"seed": self.seed, "plant": plant, "sensors": sensors}


def draw(
    index: int,
    campaign_seed: int,
    offsets: npt.ArrayLike,
    duration: float,
    vary: Mapping[str, Distribution] | None = None,
) -> Draw:
    """Draw ``index`` of a campaign seeded ``campaign_seed``.

    Parameters
    ----------
    index, campaign_seed
        Non-negative integers.
    offsets
        The scenario's sensor offsets (6+n,) [m, rad]: their magnitudes are kept,
        their signs drawn.
    duration
        The run's duration [s] (a fault's start is a fraction of it).
    vary
        Distributions that replace the defaults, by variable name.

    Raises
    ------
    ParameterError
        Field ``fault``: an actuator that is not an integer index ≥ 0.
    """
    offsets = np.asarray(offsets, dtype=float)
    n_joints = offsets.shape[0] - 6
    variables = _variables(n_joints)
    dists = {v.name: parse_distribution(v.default, v.name) for v in variables}
    dists.update(vary or {})
    seed_rng = np.random.default_rng(np.random.SeedSequence(campaign_seed, spawn_key=(index, 0)))
    seed = int(seed_rng.integers(0, 2**63 - 1))
    raw: dict[str, np.ndarray] = {}
    for j, var in enumerate(variables, start=1):
        rng = np.random.default_rng(np.random.SeedSequence(campaign_seed, spawn_key=(index, j)))
        raw[var.name] = dists[var.name].sample(rng, len(var.columns))
    values: dict[str, float] = {}
    level, sign = raw["uncertainty_level"], raw["uncertainty_sign"]
    for k, g in enumerate(UNCERTAINTY_GROUPS):
        values[f"uncertainty_{g}"] = float(level[k] * sign[k])
    values["current_scale"] = float(raw["current_scale"][0])
    for k, a in enumerate("xyz"):
        values[f"current_phase_{a}_deg"] = float(raw["current_phase_deg"][k])
    values["current_heading_deg"] = float(raw["current_heading_deg"][0])
    values["payload_mass"] = float(raw["payload_mass"][0])
    scale = float(raw["offset_scale"][0])
    values["offset_scale"] = scale
    magnitude = np.abs(offsets)
    for k, col in enumerate(_offset_columns(n_joints)):
        m = magnitude[k] if k < 3 else math.degrees(magnitude[k])  # angles in degrees
        values[col] = float(scale * m * raw["offset_sign"][k])
    actuator = float(raw["fault"][0])
    if math.isnan(actuator):
        values["fault_actuator"], values["fault_start"] = -1.0, 0.0
    else:
        if actuator < 0 or actuator != int(actuator):
            raise ParameterError("fault", f"an actuator index is an integer >= 0, got {actuator:g}")
        values["fault_actuator"] = actuator
        values["fault_start"] = float(raw["fault_at"][0]) * duration
    return Draw(index, campaign_seed, seed, values)


def draws(
    n: int,
    campaign_seed: int,
    offsets: npt.ArrayLike,
    duration: float,
    vary: Mapping[str, Distribution] | None = None,
    start: int = 0,
) -> list[Draw]:
    """Draws ``start .. start + n − 1`` (:func:`draw`); n in [1, :data:`MAX_RUNS`]."""
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_RUNS:
        raise ParameterError("runs", f"expected an integer in [1, {MAX_RUNS}], got {n!r}")
    for name, dist in (vary or {}).items():
        check_variable(name, dist)
    if isinstance(campaign_seed, bool) or not isinstance(campaign_seed, int) or campaign_seed < 0:
        raise ParameterError("seed", f"expected an integer >= 0, got {campaign_seed!r}")
    return [draw(i, campaign_seed, offsets, duration, vary) for i in range(start, start + n)]
