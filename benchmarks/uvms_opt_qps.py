"""The recorded problem set of ``uvms-opt bench solvers`` as a qpbenchmark test set.

Run (qpbenchmark installed: ``pip install qpbenchmark``; it is not a dependency)::

    uvms-opt bench solvers --scenario all --out out/bench/solvers  # writes its problems/
    UVMS_QP_SET=out/bench/solvers/problems qpbenchmark benchmarks/uvms_opt_qps.py run

qpbenchmark loads this file and instantiates the :class:`~qpbenchmark.test_set.TestSet`
subclass named after it (``uvms_opt_qps`` → ``UvmsOptQps``). Each problem is a
``qpbenchmark.problem.Problem`` (a ``qpsolvers.Problem`` with a ``name``) built
from the ``.npz`` / JSON set of :mod:`uvms_opt.bench.problems`; its name is
``<origin>-<scenario>-<step>-<key>`` (spaces replaced), so qpbenchmark's
per-problem results can be traced back to the control period that built it.

Checked against qpbenchmark 2.7.1 (``description``, ``title``, ``sparse_only``,
``define_tolerances``, ``__iter__``; ``Tolerance(primal, dual, gap, runtime)``):
the set instantiates and yields its problems (``python benchmarks/uvms_opt_qps.py``
prints the first ones); a full ``qpbenchmark ... run`` over the 21 000 recorded
problems takes long and was not run here.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

from qpbenchmark.problem import Problem
from qpbenchmark.test_set import TestSet
from qpbenchmark.tolerance import Tolerance

from uvms_opt.bench.problems import load_problems

_DEFAULT = Path(__file__).resolve().parents[1] / "out" / "bench" / "solvers" / "problems"


class UvmsOptQps(TestSet):
    """The QPs the HQP planner and the QP allocator of uvms_opt build in closed loop."""

    @property
    def description(self) -> str:
        """Description of the test set."""
        return (
            "Small dense QPs recorded in closed-loop runs of uvms_opt (online hierarchical "
            "QP planner levels, 8 variables or fewer; thruster allocation, 8 variables, box "
            f"only). Folder: {self.folder}."
        )

    @property
    def title(self) -> str:
        """Test set title."""
        return "uvms_opt closed-loop QPs"

    @property
    def sparse_only(self) -> bool:
        """The problems are dense."""
        return False

    @property
    def folder(self) -> Path:
        """The problem-set folder (``$UVMS_QP_SET``, default ``out/bench/solvers/problems``)."""
        return Path(os.environ.get("UVMS_QP_SET", _DEFAULT))

    def define_tolerances(self) -> None:
        """Tolerances: a 50 Hz loop needs answers within the period (runtime 20 ms)."""
        self.tolerances = {
            "default": Tolerance(primal=1e-6, dual=1e-6, gap=1e-6, runtime=0.02),
            "mid_accuracy": Tolerance(primal=1e-6, dual=1e-6, gap=1e-6, runtime=0.02),
            "high_accuracy": Tolerance(primal=1e-9, dual=1e-9, gap=1e-9, runtime=0.02),
            "low_accuracy": Tolerance(primal=1e-3, dual=1e-3, gap=1e-3, runtime=0.02),
        }

    def __iter__(self) -> Iterator[Problem]:
        """The problems of the set, in recording order."""
        for rec in load_problems(self.folder):
            qp = rec.problem()
            name = f"{rec.origin}-{rec.scenario}-{rec.step}-{rec.name}".replace(" ", "_")
            yield Problem.from_qpsolvers(qp, name)


if __name__ == "__main__":  # smoke check: the set instantiates and yields problems
    import itertools

    test_set = UvmsOptQps()
    for problem in itertools.islice(iter(test_set), 3):
        print(problem.name, problem.P.shape)
    print(sorted(test_set.tolerances), sorted(test_set.solvers))
