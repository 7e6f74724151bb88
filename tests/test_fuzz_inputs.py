"""Bounded hypothesis fuzz of what issue 15 asks beyond one-line errors.

``tests/test_validation_files.py`` fuzzes scenario and parameter files (a
one-line error naming a field, or a load), ``tests/test_qp_nan.py`` and
``tests/test_hqp_nan.py`` the QP entry points and the HQP step (no non-finite
or infeasible result called optimal). This module adds the two checks they
leave out, with the campaigns' own independent checks (analysis/fuzz_files.py):

- an accepted fuzzed file is not nonsense: every number finite, W ≈ m g, link
  diameter below length, dissipative drag, M positive definite, duration in
  bounds, boolean HQP flags, ``v_max`` of shape (6+n,);
- a fuzzed scenario name run through ``uvms-opt simulate`` writes nothing
  outside ``--out``: either exit 2 with nothing written, or the run's set in
  ``--out`` and nothing else new anywhere under the test's folder.

Bounded to about 15 s (80 + 80 files, 30 command runs of one control period).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from analysis_scripts import analysis_module
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uvms_opt.cli import main
from uvms_opt.exceptions import UvmsError
from uvms_opt.manifest import verify
from uvms_opt.model.parameters import load_parameters
from uvms_opt.sim import load

fuzz = analysis_module("fuzz_files")

_PARAMS = fuzz.shipped_parameters()
_SCENARIOS = fuzz.shipped_scenarios()
_BOUNDED = settings(
    deadline=None, derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)  # fmt: skip


@settings(_BOUNDED, max_examples=80)
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(["parameters", "scenario"]))
def test_an_accepted_fuzzed_file_is_not_nonsense(tmp_path, seed, kind):
    rng = np.random.default_rng(seed)
    if kind == "parameters":
        base, loader, check = _PARAMS, load_parameters, fuzz.nonsense
    else:
        names = sorted(_SCENARIOS)
        base = _SCENARIOS[names[int(rng.integers(len(names)))]]
        loader, check = load, fuzz.scenario_nonsense
    table, what = fuzz.mutate(base, rng)
    data, how = fuzz.encode(fuzz.dump_toml(table), rng)
    path = tmp_path / f"{kind}.toml"
    path.write_bytes(data)
    try:
        obj = loader(path)
    except UvmsError as exc:
        assert fuzz.one_line_error(exc) is None, (what, how, str(exc))
        return
    assert check(obj) is None, (what, how, check(obj))


# Names: paths, dots, separators, NUL, control characters, long and empty ones, unicode;
# "{root}" is replaced by the test's folder (an absolute path inside it).
_PATHLIKE = st.sampled_from([
    "../../escape", "../x", "{root}/abs", "a/b", "a\\b", ".", "..", "", " ", "a\x00b",
    "x" * 300, "ok-name", "ok_name.v2", "-dash", "é", "a:b", "a*b", "\n", "con",
])  # fmt: skip
_NAMES = st.one_of(
    _PATHLIKE,
    st.text(st.sampled_from(list("aZ09._+-/\\\x00 é:*.\n")), min_size=0, max_size=12),
    st.text(min_size=1, max_size=8),
)


def _snapshot(root: Path) -> set[Path]:
    return {p for p in root.rglob("*")}


@settings(_BOUNDED, max_examples=30)
@given(name=_NAMES, rerun=st.booleans())
def test_a_fuzzed_name_writes_nothing_outside_out(tmp_path_factory, name, rerun):
    root = tmp_path_factory.mktemp("names")
    name = name.replace("{root}", str(root))
    src = root / "in" / "scenario.toml"
    src.parent.mkdir()
    src.write_text(fuzz.dump_toml({"name": name, "base": "line", "duration": 0.02}))
    out = root / "work" / "out"
    out.parent.mkdir()
    args = ["simulate", "--scenario", str(src), "--out", str(out)]
    if rerun:  # into a folder that holds an earlier complete set
        earlier = root / "in" / "earlier.toml"
        earlier.write_text('name = "earlier"\nbase = "line"\nduration = 0.02\n')
        assert main(["simulate", "--scenario", str(earlier), "--out", str(out)]) == 0
    before = _snapshot(root)
    code = main(args)
    new = _snapshot(root) - before
    assert code in (0, 2), (name, code)
    outside = [p for p in new if out != p and out not in p.parents]
    assert not outside, (name, outside)
    if code == 2:
        assert not new, (name, sorted(new))  # refused before anything was written
    else:
        assert verify(out) == [], (name, verify(out))
