"""Record the QPs the library builds in a closed-loop run, and save them as a problem set.

:func:`record` runs :func:`uvms_opt.sim.simulate` inside :class:`Recorder`, a
context manager that, *while it is active and only then*, wraps (monkeypatches
at runtime, restored on exit) these library functions:

* ``QPAllocator.allocate`` — before each call, ``build_problem(u_c, t)`` (the
  very QP the allocator solves, ``build_problem`` reads the state and changes
  nothing) is recorded, origin ``"allocation"``;
* ``uvms_opt.planning.hqp.build_level`` / ``build_weighted`` /
  ``build_relaxation`` — each problem built is recorded, origin
  ``"hqp level k"`` (``"hqp level k polish"`` for the proximal re-solve),
  ``"hqp weighted"``, ``"hqp relaxation"``;
* ``uvms_opt.planning.hqp._cascade`` — the compiled pass that answers the
  levels whose unconstrained optimum is feasible without building their
  problem — is made to answer none, so that every level goes through
  ``build_level`` and its QP is recorded. The levels are then answered by
  the same kernel (:func:`~uvms_opt.planning.hqp._level_qp`, the problem's
  ``unconstrained``) with the same operations: the plan is unchanged
  (``tests/test_bench.py`` checks it), only slower.

Nothing in the library is edited. Recorded problems with a non-finite entry
are skipped (counted in :attr:`Recorder.skipped`).

**File format** (:func:`save_problems` / :func:`load_problems`): a folder with

* ``problems.json`` — ``{"format": "uvms-opt-qp-set", "version": 1,
  "problems": [{"name", "origin", "scenario", "step", "t", "n", "m_ineq",
  "m_eq", "box", "unconstrained_feasible"}, …], "meta": {…}}``;
* ``problems.npz`` — for problem ``name``, arrays ``name/P`` (n, n) dense,
  ``name/q`` (n,), and where present ``name/G`` (m, n), ``name/h`` (m,),
  ``name/A`` (p, n), ``name/b`` (p,), ``name/lb``, ``name/ub`` (n,)
  (``±inf`` allowed in the bounds). The QP is
  ``min ½xᵀPx + qᵀx`` s.t. ``Gx ≤ h``, ``Ax = b``, ``lb ≤ x ≤ ub`` (the
  qpsolvers convention).

Reload with ``load_problems(folder)`` (numpy only: ``np.load`` and ``json``).
"""

from __future__ import annotations

import io
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import qpsolvers
from scipy import sparse

from ..io import atomic_write_bytes, atomic_write_json

__all__ = [
    "FIELDS",
    "QPRecord",
    "Recorder",
    "load_problems",
    "record",
    "save_problems",
]

FIELDS = ("P", "q", "G", "h", "A", "b", "lb", "ub")
"""The arrays of a QP, in the qpsolvers convention."""

FORMAT = "uvms-opt-qp-set"
VERSION = 1


def _dense(a: Any) -> np.ndarray | None:
    if a is None:
        return None
    if sparse.issparse(a):
        return np.asarray(a.toarray(), dtype=float)
    return np.array(a, dtype=float)


@dataclass
class QPRecord:
    """One recorded QP ``min ½xᵀPx + qᵀx`` s.t. ``Gx ≤ h``, ``Ax = b``, ``lb ≤ x ≤ ub``.

    Attributes
    ----------
    name
        Unique key in its set (``p00012``).
    origin
        ``"allocation"``, ``"hqp level k"``, ``"hqp level k polish"``,
        ``"hqp weighted"`` or ``"hqp relaxation"``.
    scenario
        Scenario name.
    step
        Control period index of the run (0-based).
    t
        Time of the period [s] (NaN if unknown).
    arrays
        ``P`` (n, n) dense, ``q`` (n,), and optional ``G`` (m, n), ``h`` (m,),
        ``A`` (p, n), ``b`` (p,), ``lb``, ``ub`` (n,).
    unconstrained_feasible
        True when ``−P⁻¹q`` satisfies every constraint (the planner's shortcut
        answers such a problem without a backend).
    """

    name: str
    origin: str
    scenario: str
    step: int
    t: float
    arrays: dict[str, np.ndarray]
    unconstrained_feasible: bool = False

    @classmethod
    def of(
        cls,
        problem: qpsolvers.Problem,
        name: str,
        origin: str,
        scenario: str,
        step: int,
        t: float,
    ) -> QPRecord:
        """A record of ``problem`` (copied, P made dense)."""
        arrays: dict[str, np.ndarray] = {}
        for f in FIELDS:
            a = _dense(getattr(problem, f))
            if a is not None:
                arrays[f] = a
        rec = cls(name, origin, scenario, step, t, arrays)
        rec.unconstrained_feasible = rec._unconstrained_feasible()
        return rec

    @property
    def n(self) -> int:
        """Number of variables."""
        return int(self.arrays["q"].shape[0])

    @property
    def m_ineq(self) -> int:
        """Number of rows of G."""
        return int(self.arrays["G"].shape[0]) if "G" in self.arrays else 0

    @property
    def m_eq(self) -> int:
        """Number of rows of A."""
        return int(self.arrays["A"].shape[0]) if "A" in self.arrays else 0

    @property
    def box(self) -> bool:
        """True if the problem has box bounds."""
        return "lb" in self.arrays or "ub" in self.arrays

    def problem(self) -> qpsolvers.Problem:
        """The QP as a :class:`qpsolvers.Problem` (fresh arrays)."""
        a = {f: v.copy() for f, v in self.arrays.items()}
        return qpsolvers.Problem(
            a["P"], a["q"], a.get("G"), a.get("h"), a.get("A"), a.get("b"), a.get("lb"), a.get("ub")
        )

    def finite(self) -> bool:
        """True if P, q, G, h, A, b are finite (bounds may be ±inf, never NaN)."""
        for f, a in self.arrays.items():
            if f in ("lb", "ub"):
                if np.isnan(a).any():
                    return False
            elif not np.all(np.isfinite(a)):
                return False
        return True

    def _unconstrained_feasible(self, tol: float = 1e-9) -> bool:
        a = self.arrays
        try:
            x = np.linalg.solve(a["P"], -a["q"])
        except np.linalg.LinAlgError:
            return False
        if "G" in a and np.any(a["G"] @ x > a["h"] + tol):
            return False
        if "A" in a and np.any(np.abs(a["A"] @ x - a["b"]) > tol):
            return False
        if "lb" in a and np.any(x < a["lb"] - tol):
            return False
        return not ("ub" in a and np.any(x > a["ub"] + tol))

    def index_entry(self) -> dict[str, Any]:
        """The JSON index entry of this problem."""
        return {
            "name": self.name, "origin": self.origin, "scenario": self.scenario,
            "step": self.step, "t": self.t, "n": self.n, "m_ineq": self.m_ineq,
            "m_eq": self.m_eq, "box": self.box,
            "unconstrained_feasible": self.unconstrained_feasible,
        }  # fmt: skip


@dataclass
class Recorder:
    """Collects the QPs built while active (a context manager; see the module docstring).

    Attributes
    ----------
    scenario
        Scenario name stored with each record.
    records
        The problems recorded, in build order.
    skipped
        Problems not recorded (a non-finite entry).
    """

    scenario: str = ""
    records: list[QPRecord] = field(default_factory=list)
    skipped: int = 0
    _step: int = 0
    _t: float = float("nan")
    _undo: list[Callable[[], None]] = field(default_factory=list)

    def add(self, problem: qpsolvers.Problem, origin: str, t: float | None = None) -> None:
        """Record ``problem`` with ``origin`` at the current step (time ``t`` [s] if given)."""
        tt = self._t if t is None else float(t)
        rec = QPRecord.of(
            problem, f"p{len(self.records):06d}", origin, self.scenario, self._step, tt
        )
        if rec.finite():
            self.records.append(rec)
        else:
            self.skipped += 1

    def _patch(self, owner: Any, name: str, wrapper: Callable[..., Any]) -> None:
        original = getattr(owner, name)
        setattr(owner, name, wrapper(original))
        self._undo.append(lambda: setattr(owner, name, original))

    def __enter__(self) -> Recorder:
        from ..allocation.qp import QPAllocator
        from ..planning import hqp

        rec = self
        dt_guess = 0.02

        def allocate(original: Callable[..., Any]) -> Callable[..., Any]:
            def wrapped(self: QPAllocator, u_c: np.ndarray, t: float | None = None) -> Any:
                if t is not None:
                    rec._t = float(t)
                    rec._step = round(float(t) / dt_guess)
                try:
                    problem = self.build_problem(u_c, t)
                except Exception:  # never let recording change what the allocator does
                    rec.skipped += 1
                else:
                    rec.add(problem, "allocation", t)
                return original(self, u_c, t)

            return wrapped

        def build_stack(original: Callable[..., Any]) -> Callable[..., Any]:
            def wrapped(self: Any, conf: Any, t: float, *args: Any, **kwargs: Any) -> Any:
                nonlocal dt_guess
                dt_guess = float(self.dt)
                rec._t = float(t)
                rec._step = round(float(t) / dt_guess)
                return original(self, conf, t, *args, **kwargs)

            return wrapped

        def build_level(original: Callable[..., Any]) -> Callable[..., Any]:
            def wrapped(stack: Any, k: int, *args: Any, **kwargs: Any) -> Any:
                problem = original(stack, k, *args, **kwargs)
                polish = kwargs.get("anchor") is not None or len(args) >= 5
                rec.add(problem, f"hqp level {k}" + (" polish" if polish else ""))
                return problem

            return wrapped

        def built(origin: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
            def wrap(original: Callable[..., Any]) -> Callable[..., Any]:
                def wrapped(*args: Any, **kwargs: Any) -> Any:
                    problem = original(*args, **kwargs)
                    rec.add(problem, origin)
                    return problem

                return wrapped

            return wrap

        def no_cascade(original: Callable[..., Any]) -> Callable[..., Any]:
            def wrapped(A_all: np.ndarray, b_all: np.ndarray, rows: np.ndarray,
                        lb: np.ndarray, *args: Any) -> Any:  # fmt: skip
                n, L = lb.shape[0], rows.shape[0]
                zeros = np.zeros(L, dtype=np.int64)
                return 0, np.zeros(n), np.eye(n), zeros, zeros.copy()

            return wrapped

        self._patch(QPAllocator, "allocate", allocate)
        self._patch(hqp.HierarchicalPlanner, "build_stack", build_stack)
        self._patch(hqp, "build_level", build_level)
        self._patch(hqp, "build_weighted", built("hqp weighted"))
        self._patch(hqp, "build_relaxation", built("hqp relaxation"))
        self._patch(hqp, "_cascade", no_cascade)
        return self

    def __exit__(self, *exc: object) -> None:
        while self._undo:
            self._undo.pop()()


def record(
    scenario: Any,
    methods: Sequence[tuple[str, str, str]] = (("proposed", "hqp", "qp"),),
    progress: Callable[[str], None] | None = None,
) -> list[QPRecord]:
    """The QPs built in closed-loop runs of ``methods`` on ``scenario``.

    Parameters
    ----------
    scenario
        A :class:`~uvms_opt.sim.scenario.Scenario`.
    methods
        (controller, planner, allocator) triples run with :func:`uvms_opt.sim.simulate`;
        default the online HQP planner with QP allocation.
    progress
        Receives one line per run.
    """
    from ..sim import simulate

    out: list[QPRecord] = []
    for ctrl, planner, alloc in methods:
        if progress is not None:
            progress(f"recording {scenario.name}: {ctrl}_{planner}_{alloc} ...")
        with Recorder(scenario.name) as rec:
            simulate(scenario, planner, ctrl, alloc)
        for r in rec.records:
            r.name = f"p{len(out):06d}"
            out.append(r)
    return out


def save_problems(
    records: Sequence[QPRecord], folder: str | Path, meta: dict[str, Any] | None = None
) -> Path:
    """Write ``folder/problems.npz`` and ``folder/problems.json`` (module docstring); the folder."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    arrays = {f"{r.name}/{k}": v for r in records for k, v in r.arrays.items()}
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)  # type: ignore[arg-type]
    atomic_write_bytes(out / "problems.npz", buf.getvalue())
    index = {
        "format": FORMAT,
        "version": VERSION,
        "convention": "min 1/2 x'Px + q'x  s.t.  Gx <= h, Ax = b, lb <= x <= ub",
        "meta": meta or {},
        "problems": [r.index_entry() for r in records],
    }
    atomic_write_json(out / "problems.json", index)
    return out


def load_problems(folder: str | Path) -> list[QPRecord]:
    """The problem set saved by :func:`save_problems` in ``folder``."""
    from ..exceptions import ParameterError

    path = Path(folder)
    index = json.loads((path / "problems.json").read_text())
    if index.get("format") != FORMAT:
        raise ParameterError("problem set", f"{path} is not a {FORMAT} folder")
    out: list[QPRecord] = []
    with np.load(path / "problems.npz") as data:
        for e in index["problems"]:
            arrays = {f: np.array(data[f"{e['name']}/{f}"]) for f in FIELDS
                      if f"{e['name']}/{f}" in data}  # fmt: skip
            out.append(
                QPRecord(
                    e["name"],
                    e["origin"],
                    e["scenario"],
                    int(e["step"]),
                    float(e["t"]),
                    arrays,
                    bool(e["unconstrained_feasible"]),
                )
            )
    return out
