"""Record the QPs the library builds in a closed-loop run, and save them as a problem set.

:func:`record` runs a method (:func:`uvms_opt.sim.build_method`) with a
:class:`Recorder`, an :class:`~uvms_opt.sim.Observer` that records:

* each period, just before the allocator runs, the QP the allocator is about
  to solve (``QPAllocator.build_problem(u_c, t)``, which reads its state and
  changes nothing), origin ``"allocation"``;
* every QP the online HQP planner builds (its ``observer`` hook,
  :data:`uvms_opt.planning.hqp.ProblemObserver`), origin ``"hqp level k"``
  (``"hqp level k polish"`` for the proximal re-solve), ``"hqp weighted"``,
  ``"hqp relaxation"``. With a problem observer the planner builds every
  strict level as a problem (its compiled pass for the levels whose
  unconstrained optimum is feasible builds none), with the same plan
  (``tests/test_bench.py`` checks it), only slower.

Nothing in the library is patched. Recorded problems with a non-finite entry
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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import qpsolvers
from scipy import sparse

from ..io import atomic_write_bytes, atomic_write_json
from ..sim.method import Method
from ..sim.observer import Observer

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


class Recorder(Observer):
    """Collects the QPs a run builds (an observer of :meth:`uvms_opt.sim.Method.run`).

    Parameters
    ----------
    scenario
        Scenario name stored with each record (default: the run's).

    Attributes
    ----------
    records
        The problems recorded, in build order.
    skipped
        Problems not recorded (a non-finite entry, or a build that failed).
    """

    def __init__(self, scenario: str = "") -> None:
        self.scenario = scenario
        self.records: list[QPRecord] = []
        self.skipped = 0
        self._pending: list[tuple[qpsolvers.Problem, str]] = []
        self._allocator: Any = None
        self._planner: Any = None

    def add(self, problem: qpsolvers.Problem, origin: str, step: int, t: float) -> None:
        """Record ``problem`` with ``origin`` at control period ``step``, time ``t`` [s]."""
        rec = QPRecord.of(problem, f"p{len(self.records):06d}", origin, self.scenario, step, t)
        if rec.finite():
            self.records.append(rec)
        else:
            self.skipped += 1

    def _planned(self, problem: qpsolvers.Problem, origin: str) -> None:
        # built while the period is planned, before its number is handed out: kept until then
        self._pending.append((problem, origin))

    def start(self, method: Method) -> None:
        """Hook the planner's problem observer; note the allocator."""
        if not self.scenario:
            self.scenario = method.scenario.name
        self._allocator = method.allocator if hasattr(method.allocator, "build_problem") else None
        planner = method.source.planner
        if hasattr(planner, "observer"):
            self._planner = planner
            planner.observer = self._planned

    def before_allocation(self, k: int, t: float, u_c: np.ndarray) -> None:
        """The period's planner problems, then the allocator's, stamped with k and t."""
        for problem, origin in self._pending:
            self.add(problem, origin, k, t)
        self._pending.clear()
        if self._allocator is None:
            return
        try:
            problem = self._allocator.build_problem(u_c, t)
        except Exception:  # never let recording change what the allocator does
            self.skipped += 1
        else:
            self.add(problem, "allocation", k, t)

    def finish(self, result: Any) -> None:
        """Unhook the planner."""
        if self._planner is not None:
            self._planner.observer = None
            self._planner = None
        self.skipped += len(self._pending)
        self._pending.clear()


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
        (controller, planner, allocator) triples, assembled with
        :func:`uvms_opt.sim.build_method`; default the online HQP planner with
        QP allocation.
    progress
        Receives one line per run.
    """
    from ..sim import build_method

    out: list[QPRecord] = []
    for ctrl, planner, alloc in methods:
        if progress is not None:
            progress(f"recording {scenario.name}: {ctrl}_{planner}_{alloc} ...")
        rec = Recorder(scenario.name)
        build_method(scenario, planner, ctrl, alloc).run(observers=[rec])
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
