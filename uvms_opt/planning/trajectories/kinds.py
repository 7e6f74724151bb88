"""The ``[trajectory]`` kinds a scenario names: each reads its keys and builds the reference.

Positions are offsets in NED [m] from the end-effector's initial position p0
(the paper's paths start there); the orientation held is the initial one
unless the table gives a rotation matrix. Every key is documented in
:attr:`TrajectoryKind.keys` and in docs/model.md §8 (References).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...exceptions import ParameterError
from ...validation import number, vector
from . import _validate as _v
from .paper import CIRCLE_DIAMETER, CIRCLE_PHASES, LINE_DIRECTION, LINE_LENGTH, LINE_PHASES
from .path import Path
from .paths import CirclePath, HelixPath, LinePath
from .polyline import PolylinePath
from .profiles import HalfSineProfile
from .trajectory import Trajectory

__all__ = ["COMMON_KEYS", "LIBRARY_KINDS", "TrajectoryKind"]

_P = "trajectory"
_OFFSET = 1e3  # largest |offset| or direction component [m]

Builder = Callable[[Mapping[str, Any], np.ndarray, np.ndarray], Trajectory]
"""``build(table, p0, R0) -> Trajectory``: p0 (3,) [m] and R0 (3, 3) the end-effector's
initial pose in NED; the table is the scenario's ``[trajectory]`` (keys already checked)."""

PathBuilder = Callable[[Mapping[str, Any], np.ndarray, np.ndarray], Path]
"""``path(table, p0, R0) -> Path``: the path only, starting at p0; the registry reads the
common keys (:data:`COMMON_KEYS`: the profile and the orientation) around it."""

COMMON_KEYS: dict[str, str] = {
    "kind": "the path: one of the registered kinds",
    "accel_time": "T_a [s], in [0.01, 1e5]: half-sine acceleration from rest to v_c",
    "cruise_time": "T_c [s], in [0, 1e5]: constant speed v_c",
    "decel_time": "T_d [s], in [0.01, 1e5]: half-sine deceleration to rest",
    "cruise_speed": "v_c [m/s], in [1e-4, 10] (or give length, not both)",
    "length": "arc length travelled L [m], in [1e-4, 1e4]: v_c = L / (T_a/2 + T_c + T_d/2)",
    "orientation": '"initial" (default: held at the initial R_E) or R_Ed, a 3×3 rotation '
    "matrix (end-effector to NED, rows)",
}
"""Keys every kind accepts: the half-sine speed profile and the held orientation."""


@dataclass(frozen=True)
class TrajectoryKind:
    """A ``[trajectory] kind``: its name, its keys and how it builds the reference.

    Attributes
    ----------
    name
        The value of ``kind``.
    summary
        One line for help texts.
    keys
        Its own keys (beyond :data:`COMMON_KEYS`) → description with units and range.
    build
        ``build(table, p0, R0) -> Trajectory`` (:data:`Builder`): the whole
        reference. It must handle the common keys itself (``accel_time``,
        ``cruise_time``, ``decel_time``, ``cruise_speed`` or ``length``,
        ``orientation``); :meth:`make` refuses a reference that ignores a given
        ``orientation`` or ``length``. None if ``path`` is given.
    path
        ``path(table, p0, R0) -> Path`` (:data:`PathBuilder`): the path only;
        :meth:`make` then reads the common keys (the half-sine profile, its
        length by default the path's, and the orientation) as the library's
        kinds do. Give ``build`` or ``path``, not both.

    A builder validates its own keys and raises
    :class:`~uvms_opt.exceptions.ParameterError` naming ``trajectory.<key>``;
    a ``ValueError``, ``TypeError`` or ``KeyError`` it raises instead is turned
    into one (:meth:`make`).
    """

    name: str
    summary: str
    keys: Mapping[str, str]
    build: Builder | None = None
    path: PathBuilder | None = None

    def __post_init__(self) -> None:
        if (self.build is None) == (self.path is None):
            raise ParameterError(
                "kind", f"{self.name!r}: give build (the reference) or path (the path), not both"
            )

    @property
    def accepted(self) -> tuple[str, ...]:
        """Every key this kind accepts, sorted."""
        return tuple(sorted({*COMMON_KEYS, *self.keys}))

    def make(self, table: Mapping[str, Any], p0: np.ndarray, R0: np.ndarray) -> Trajectory:
        """The reference of ``table`` from the initial pose (p0 (3,) [m], R0 (3, 3)).

        Raises
        ------
        ParameterError
            Naming ``trajectory.<key>`` where the failure names a key or its
            value, else ``trajectory``.
        """
        try:
            if self.path is not None:
                return _from_path(self.path(table, p0, R0), table, R0)
            assert self.build is not None
            out = self.build(table, p0, R0)
        except ParameterError:
            raise
        except KeyError as exc:
            key = exc.args[0] if exc.args else "?"
            raise ParameterError(
                f"{_P}.{key}", f"missing: kind {self.name!r} needs it ({self.keys.get(key, '')})"
            ) from None
        except (TypeError, ValueError) as exc:
            raise ParameterError(
                _blamed(table, str(exc)), f"kind {self.name!r}: {type(exc).__name__}: {exc}"
            ) from None
        return _checked(self.name, out, table, R0)


# --------------------------------------------------------------------------- readers
def _phases(
    d: Mapping[str, Any], default: tuple[float, float, float] | None
) -> tuple[float, float, float]:
    out = []
    for i, (key, low) in enumerate((("accel_time", 0.01), ("cruise_time", 0.0),
                                    ("decel_time", 0.01))):  # fmt: skip
        if key in d:
            out.append(number(d, key, low, 1e5, _P))
        elif default is not None:
            out.append(default[i])
        else:
            raise ParameterError(f"{_P}.{key}", f"missing: a time in [{low}, 100000.0] s")
    return out[0], out[1], out[2]


def _profile(
    d: Mapping[str, Any],
    phases: tuple[float, float, float],
    default_length: float | None = None,
    default_speed: Callable[[], float] | None = None,
) -> HalfSineProfile:
    t_a, t_c, t_d = phases
    if "cruise_speed" in d and "length" in d:
        raise ParameterError(f"{_P}.length", "give cruise_speed or length, not both")
    if "cruise_speed" in d:
        return HalfSineProfile(t_a, t_c, t_d, number(d, "cruise_speed", 1e-4, 10.0, _P))
    if "length" in d:
        return HalfSineProfile.from_length(number(d, "length", 1e-4, 1e4, _P), *phases)
    if default_length is not None:
        return HalfSineProfile.from_length(default_length, *phases)
    if default_speed is not None:
        return HalfSineProfile(t_a, t_c, t_d, default_speed())
    raise ParameterError(f"{_P}.cruise_speed", "missing: give cruise_speed [m/s] or length [m]")


def _direction(d: Mapping[str, Any], key: str) -> np.ndarray:
    a = vector(d, key, 3, -_OFFSET, _OFFSET, _P)
    norm = float(np.linalg.norm(a))
    if norm <= 1e-9:
        raise ParameterError(f"{_P}.{key}", f"must be a non-zero direction, got {a.tolist()}")
    return a / norm


def _frame(
    d: Mapping[str, Any], tangent: tuple[float, ...], normal: tuple[float, ...]
) -> tuple[Any, Any]:
    """The tangent and normal: the defaults exactly, or the table's normalized (n made ⟂ t)."""
    t = _direction(d, "tangent") if "tangent" in d else np.array(tangent)
    if "normal" not in d and "tangent" not in d:
        return tangent, normal
    n = _direction(d, "normal") if "normal" in d else np.array(normal)
    dot = float(t @ n)
    if abs(dot) > 1e-6:
        raise ParameterError(
            f"{_P}.normal",
            f"must be orthogonal to trajectory.tangent (|t·n| ≤ 1e-6 once both are "
            f"normalized), got t·n = {dot:.3g}",
        )
    n = n - dot * t
    return t, n / np.linalg.norm(n)


def _orientation(d: Mapping[str, Any], R0: np.ndarray) -> np.ndarray:
    value = d.get("orientation", "initial")
    if value == "initial":
        return np.asarray(R0, dtype=float)
    if isinstance(value, str) or not isinstance(value, list):
        raise ParameterError(
            f"{_P}.orientation", f'expected "initial" or a 3×3 rotation matrix, got {value!r}'
        )
    rows = [vector({"orientation": row}, "orientation", 3, -1.0, 1.0, _P) for row in value]
    if len(rows) != 3:
        raise ParameterError(f"{_P}.orientation", f"expected 3 rows of 3 numbers, got {value!r}")
    return _v.rotation(np.array(rows), f"{_P}.orientation")


def _waypoints(d: Mapping[str, Any]) -> np.ndarray:
    value = d.get("waypoints")
    if not isinstance(value, list) or not value or not all(isinstance(w, list) for w in value):
        raise ParameterError(
            f"{_P}.waypoints",
            f"expected a list of [dx, dy, dz] points (offsets [m]), e.g. [[0.3, 0, 0]], "
            f"got {value!r}",
        )
    pts = np.array([vector({"waypoints": w}, "waypoints", 3, -_OFFSET, _OFFSET, _P) for w in value])
    if np.all(pts[0] == 0.0):  # the start itself, written out
        pts = pts[1:]
    if pts.shape[0] == 0:
        raise ParameterError(f"{_P}.waypoints", "needs at least one point besides the start")
    return np.vstack([np.zeros(3), pts])


def _blamed(table: Mapping[str, Any], message: str) -> str:
    """``trajectory.<key>`` if exactly one key (or its value) appears in ``message``."""
    hits = [k for k, v in table.items() if k in message or (v != "" and repr(v) in message)]
    return f"{_P}.{hits[0]}" if len(hits) == 1 else _P


def _from_path(path: Path, d: Mapping[str, Any], R0: np.ndarray) -> Trajectory:
    """A path with the common keys: the half-sine profile and the orientation."""
    if not isinstance(path, Path):
        raise ParameterError(_P, f"the path builder gave a {type(path).__name__}, not a Path")
    length = path.length if math.isfinite(path.length) else None
    profile = _profile(d, _phases(d, None), default_length=length)
    if profile.length > path.length * (1.0 + 1e-12):
        key = "length" if "length" in d else "cruise_speed"
        raise ParameterError(
            f"{_P}.{key}",
            f"the profile covers {profile.length:.6g} m, beyond the path's {path.length:.6g} m",
        )
    return Trajectory(path, profile, _orientation(d, R0))


def _checked(name: str, out: Any, d: Mapping[str, Any], R0: np.ndarray) -> Trajectory:
    """A full builder's reference, refused if it ignored ``orientation`` or ``length``."""
    if not isinstance(out, Trajectory):
        raise ParameterError(_P, f"kind {name!r}'s builder gave a {type(out).__name__}")
    hint = "a builder must handle the common keys (or give TrajectoryKind(path=...))"
    if "orientation" in d:
        want = _orientation(d, R0)
        if not np.allclose(np.asarray(out.orientation), want, atol=1e-9):
            raise ParameterError(f"{_P}.orientation", f"kind {name!r} ignored it: {hint}")
    if "length" in d:
        want_l = number(d, "length", 1e-4, 1e4, _P)
        if not math.isclose(out.length, want_l, rel_tol=1e-9):
            raise ParameterError(
                f"{_P}.length", f"kind {name!r} covers {out.length:.6g} m, not {want_l:.6g}: {hint}"
            )
    return out


# --------------------------------------------------------------------------- builders
def _line(d: Mapping[str, Any], p0: np.ndarray, R0: np.ndarray) -> Trajectory:
    direction = _direction(d, "direction") if "direction" in d else LINE_DIRECTION
    profile = _profile(d, _phases(d, LINE_PHASES), default_length=LINE_LENGTH)
    return Trajectory(LinePath(p0, direction), profile, _orientation(d, R0))


def _circle(d: Mapping[str, Any], p0: np.ndarray, R0: np.ndarray) -> Trajectory:
    h = math.sqrt(0.5)
    t, n = _frame(d, (1.0, 0.0, 0.0), (0.0, h, h))
    radius = number(d, "radius", 1e-3, 1e3, _P) if "radius" in d else 0.5 * CIRCLE_DIAMETER
    phases = _phases(d, CIRCLE_PHASES)

    def one_turn() -> float:  # one turn during the cruise, as the paper's circle
        if phases[1] <= 0.0:
            raise ParameterError(
                f"{_P}.cruise_speed", "missing: with cruise_time = 0 give cruise_speed or length"
            )
        return math.pi * (2.0 * radius) / phases[1]

    profile = _profile(d, phases, default_speed=one_turn)
    return Trajectory(CirclePath(p0, t, n, radius), profile, _orientation(d, R0))


def _helix(d: Mapping[str, Any], p0: np.ndarray, R0: np.ndarray) -> Trajectory:
    t, n = _frame(d, (1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    for key in ("radius", "pitch"):
        if key not in d:
            raise ParameterError(f"{_P}.{key}", "missing: a length [m]")
    path = HelixPath(
        p0, t, n, number(d, "radius", 1e-3, 1e3, _P), number(d, "pitch", -1e3, 1e3, _P)
    )
    return Trajectory(path, _profile(d, _phases(d, None)), _orientation(d, R0))


def _polyline(d: Mapping[str, Any], p0: np.ndarray, R0: np.ndarray) -> Trajectory:
    offsets = _waypoints(d)
    blend = number(d, "blend_radius", 0.0, 1e3, _P) if "blend_radius" in d else 0.0
    try:
        path = PolylinePath(np.asarray(p0, dtype=float) + offsets, blend)
    except ParameterError as exc:
        raise ParameterError(f"{_P}.{exc.field}", exc.message) from None
    profile = _profile(d, _phases(d, None), default_length=path.length)
    if profile.length > path.length * (1.0 + 1e-12):
        key = "length" if "length" in d else "cruise_speed"
        raise ParameterError(
            f"{_P}.{key}",
            f"the profile covers {profile.length:.6g} m, beyond the polyline's {path.length:.6g} m",
        )
    return Trajectory(path, profile, _orientation(d, R0))


_FRAME_KEYS = {
    "tangent": "initial tangent t, 3 numbers (normalized)",
    "normal": "direction from the start to the centre n, 3 numbers (normalized; ⟂ tangent "
    "within 1e-6)",
}

LIBRARY_KINDS: tuple[TrajectoryKind, ...] = (
    TrajectoryKind(
        "line",
        "a straight line; defaults: the paper's (7.0 m along (1, 0.5, 0.5), 10/10/10 s)",
        {"direction": "direction d, 3 numbers (normalized); default (1, 0.5, 0.5)"},
        _line,
    ),
    TrajectoryKind(
        "circle",
        "a circle through the start; defaults: the paper's (R = 1.12 m, 10/30/10 s)",
        {
            "tangent": _FRAME_KEYS["tangent"] + "; default (1, 0, 0)",
            "normal": _FRAME_KEYS["normal"] + "; default (0, 1, 1)/√2",
            "radius": "R [m], in [0.001, 1000]; default 1.12",
        },
        _circle,
    ),
    TrajectoryKind(
        "helix",
        "a circular helix through the start, advancing pitch along t × n per turn",
        {
            "tangent": _FRAME_KEYS["tangent"] + " of the projected circle; default (1, 0, 0)",
            "normal": _FRAME_KEYS["normal"] + "; default (0, 1, 0)",
            "radius": "R [m], in [0.001, 1000]; required",
            "pitch": "advance per turn along t × n [m], in [-1000, 1000]; required",
        },
        _helix,
    ),
    TrajectoryKind(
        "polyline",
        "straight segments from the start through waypoints, corners sharp or arc-blended",
        {
            "waypoints": "points after the start, offsets [dx, dy, dz] from it [m] (a leading "
            "[0, 0, 0] is the start itself); required",
            "blend_radius": "corner arc radius r [m], in [0, 1000]; default 0 (sharp)",
        },
        _polyline,
    ),
)
"""The kinds the library ships, in the order the help lists them."""
