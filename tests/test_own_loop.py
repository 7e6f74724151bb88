"""docs/own_loop.md: its code blocks, run as they stand, reproduce simulate() exactly."""

import re
from pathlib import Path

import numpy as np
import pytest

DOC = Path(__file__).resolve().parents[1] / "docs" / "own_loop.md"


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)


def test_the_page_has_the_three_examples():
    assert len(_blocks()) == 3


@pytest.mark.parametrize("i", range(3))
def test_block_runs_and_matches_simulate(i):
    ns: dict = {}
    exec(compile(_blocks()[i], f"{DOC.name} block {i}", "exec"), ns)  # its asserts run here
    if i < 2:  # the two hand-written loops: the arrays are simulate()'s, bit for bit
        run = ns["run"]
        assert ns["xi"].shape == run.xi.shape and run.ok
        np.testing.assert_array_equal(ns["xi"], run.xi)
        np.testing.assert_array_equal(ns["u_c"], run.u_c)
        assert np.abs(ns["xi"][-1] - ns["xi"][0]).max() > 0.1  # the vehicle moved
    else:
        assert len(ns["demand"]) == ns["result"].time.shape[0] > 1
