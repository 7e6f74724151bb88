"""Fuzz the parameter and scenario loaders with mutants of the shipped files.

``python analysis/fuzz_files.py --scenarios 2000 --parameters 2000 --out
docs/data/fuzz_files.json`` writes each mutant to a file (TOML, or bytes that
are not UTF-8), loads it with ``load_parameters`` or ``uvms_opt.sim.load`` and
counts the outcomes: accepted; rejected with a one-line error naming a field
(:class:`~uvms_opt.exceptions.ParameterError`); a traceback (any other
exception, or a multi-line or unnamed error); accepted nonsense, that is an
accepted mutant that an independent check of the loaded object rejects
(:func:`nonsense`). Mutations: wrong types, NaN/inf, huge, negative and
rescaled numbers, unknown and deleted keys, tables replaced by scalars, deep
nesting, non-UTF-8 bytes (UTF-16, latin-1, gzip, random bytes). Seeded: the
same command gives the same counts. ``tests/test_validation_files.py`` uses
the mutators and :func:`dump_toml`.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import gzip
import json
import math
import sys
import tempfile
import time
import tomllib
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from uvms_opt.exceptions import ParameterError, UvmsError
from uvms_opt.model.parameters import load_parameters
from uvms_opt.planning.config import SCENARIOS, load_scenario

Path_ = tuple[Any, ...]


# --------------------------------------------------------------------------- TOML out
@dataclasses.dataclass(frozen=True)
class Deep:
    """A value nested ``depth`` levels deep (arrays and inline tables), written as text only."""

    depth: int

    def toml(self) -> str:
        """The nested value in TOML, built without recursion."""
        opening = "".join("[" if i % 2 else "{x = " for i in range(self.depth))
        closing = "".join("]" if i % 2 else "}" for i in reversed(range(self.depth)))
        return f"{opening}1.0{closing}"


def _toml_value(v: Any) -> str:
    if isinstance(v, Deep):
        return v.toml()
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return (
            "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        )
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, dict):
        return (
            "{" + ", ".join(f"{json.dumps(str(k))} = {_toml_value(x)}" for k, x in v.items()) + "}"
        )
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return json.dumps(str(v))


def dump_toml(table: dict[str, Any]) -> str:
    """A TOML document of ``table``: one ``key = value`` line per top-level key, inline tables."""
    return "".join(f"{json.dumps(str(k))} = {_toml_value(v)}\n" for k, v in table.items())


# --------------------------------------------------------------------------- the shipped files
def shipped_parameters() -> dict[str, Any]:
    """The shipped parameter file's table."""
    text = resources.files("uvms_opt").joinpath("data/paper_uvms.toml").read_text("utf-8")
    return tomllib.loads(text)


def shipped_scenarios() -> dict[str, dict[str, Any]]:
    """The shipped scenarios' tables, ``base`` resolved."""
    return {name: load_scenario(name) for name in SCENARIOS}


# --------------------------------------------------------------------------- mutations
def paths(node: Any, prefix: Path_ = ()) -> list[Path_]:
    """Every path (keys and indices) to a value inside ``node``, tables and arrays included."""
    out: list[Path_] = []
    items = (
        node.items()
        if isinstance(node, dict)
        else enumerate(node)
        if isinstance(node, list)
        else ()
    )
    for key, value in items:
        out.append((*prefix, key))
        out.extend(paths(value, (*prefix, key)))
    return out


def _get(node: Any, path: Path_) -> Any:
    for key in path:
        node = node[key]
    return node


def wrong_values(old: Any) -> list[Any]:
    """Values of another type or out of any range, for a value ``old``."""
    out: list[Any] = ["abc", "", "false", True, [1.0, 2.0], {"x": 1.0}, [], {}]
    out += [math.nan, math.inf, -math.inf, 1e300, -1e300, 10**400, -(10**30), 0, 0.0, -1.0]
    if isinstance(old, int | float) and not isinstance(old, bool) and abs(old) < 1e300:
        out += [-old, old * 1e6, old * 1e-6, old + 1.0, old * 2.0, old * 0.5]
    if isinstance(old, list) and old:
        out += [old[:-1], [*old, old[-1]], [old], old[0]]
    if isinstance(old, str):
        out += [old.upper(), old + "x", "\x00", "a" * 5000]
    return out


def mutate(table: dict[str, Any], rng: np.random.Generator) -> tuple[dict[str, Any], str]:
    """A copy of ``table`` with 1 to 3 random mutations, and their description."""
    t = copy.deepcopy(table)
    done = []
    for _ in range(int(rng.integers(1, 4))):
        all_paths = paths(t)
        if not all_paths:
            break
        path = all_paths[int(rng.integers(len(all_paths)))]
        parent, key = _get(t, path[:-1]), path[-1]
        op = str(rng.choice(["value", "value", "value", "unknown", "delete", "scalar", "deep"]))
        if op == "value":
            options = wrong_values(parent[key])
            parent[key] = options[int(rng.integers(len(options)))]
        elif op == "unknown" and isinstance(parent, dict):
            parent[f"{key}_typo"] = 1.0
        elif op == "delete" and isinstance(parent, dict):
            del parent[key]
        elif op == "scalar":
            parent[key] = float(rng.choice([3.0, -1.0, 0.0]))
        else:
            op = "deep"
            parent[key] = Deep(int(rng.choice([17, 40, 400, 3000])))
        done.append(f"{op} {'.'.join(map(str, path))}")
    return t, "; ".join(done)


def encode(text: str, rng: np.random.Generator) -> tuple[bytes, str]:
    """The file's bytes: UTF-8 mostly, else UTF-16, latin-1, gzip or random bytes."""
    how = str(rng.choice(["utf-8"] * 6 + ["utf-16", "latin-1", "gzip", "random", "nul"]))
    if how == "utf-16":
        return text.encode("utf-16"), how
    if how == "latin-1":
        return ("# é\n" + text).encode("latin-1", errors="replace"), how
    if how == "gzip":
        return gzip.compress(text.encode()), how
    if how == "random":
        data = bytearray(text.encode())
        for _ in range(8):
            data[int(rng.integers(len(data)))] = int(rng.integers(128, 256))
        return bytes(data), how
    if how == "nul":
        return text.encode().replace(b"\n", b"\n\x00", 1), how
    return text.encode(), how


# --------------------------------------------------------------------------- checks
def one_line_error(exc: BaseException) -> str | None:
    """None if ``exc`` is a one-line ParameterError naming a field; else what is wrong."""
    if not isinstance(exc, UvmsError):
        return f"{type(exc).__name__}: {str(exc)[:200]}"
    if not isinstance(exc, ParameterError) or not exc.field:
        return f"unnamed {type(exc).__name__}: {str(exc)[:200]}"
    if "\n" in str(exc):
        return f"multi-line {type(exc).__name__}: {str(exc)[:200]}"
    return None


def _numbers(obj: Any, depth: int = 0) -> list[float]:
    if depth > 8:
        return []
    if isinstance(obj, bool):
        return []
    if isinstance(obj, int | float):
        return [float(obj)]
    if isinstance(obj, np.ndarray) and obj.dtype.kind in "fiu":
        return [float(x) for x in obj.ravel()]
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return [
            x for f in dataclasses.fields(obj) for x in _numbers(getattr(obj, f.name), depth + 1)
        ]
    if isinstance(obj, list | tuple):
        return [x for v in obj for x in _numbers(v, depth + 1)]
    return []


def nonsense(params: Any) -> str | None:
    """An independent check of loaded parameters: what is physically wrong, or None."""
    from uvms_opt.model.uvms import UVMSModel
    from uvms_opt.model.vehicle import quadratic_drag_matrix

    if not all(math.isfinite(x) for x in _numbers(params)):
        return "a non-finite value"
    env, v = params.environment, params.vehicle
    for name, body in [
        ("vehicle", v),
        *((f"link{k}", b) for k, b in enumerate(params.manipulator.links)),
    ]:
        if abs(body.weight - body.mass * env.gravity) > 0.05 * body.mass * env.gravity:
            return f"{name}: weight {body.weight} N against mass·g {body.mass * env.gravity} N"
        if body.diameter >= body.length:
            return f"{name}: diameter >= length"
    d = quadratic_drag_matrix(v.drag)
    nu = np.random.default_rng(0).normal(size=(2000, 6))
    if (np.einsum("ki,ij,kj->k", nu, d, np.abs(nu) * nu) > 1e-9).any():
        return "drag adds energy"
    model = UVMSModel(params)
    M = model.mass_matrix(model.initial_state()[0])
    eig = np.linalg.eigvalsh(0.5 * (M + M.T))
    if not np.isfinite(eig).all() or eig[0] <= 0.0:
        return "M not positive definite at the initial state"
    return None


def scenario_nonsense(sc: Any) -> str | None:
    """An independent check of a loaded scenario: what is wrong, or None."""
    from uvms_opt.sim.scenario_schema import MAX_DURATION

    wrong = nonsense(sc.parameters)
    if wrong:
        return wrong
    if sc.duration is not None and not sc.dt <= sc.duration <= MAX_DURATION:
        return f"duration {sc.duration} s"
    h = sc.hqp
    if not all(
        isinstance(getattr(h, k), bool) for k in ("relax", "native", "shortcut", "actuator")
    ):
        return "a non-boolean HQP flag"
    if h.v_max.shape != (sc.parameters.manipulator.n_joints + 6,):
        return f"v_max of shape {h.v_max.shape}"
    for part in (sc.planner, sc.plant, sc.hqp, sc.estimator):
        if not all(math.isfinite(x) for x in _numbers(part)):
            return f"a non-finite value in {type(part).__name__}"
    return None


# --------------------------------------------------------------------------- the campaign
Loader = Callable[[Path], Any]


def run_one(data: bytes, suffix: str, loader: Loader, check: Callable[[Any], str | None],
            folder: Path) -> tuple[str, str]:  # fmt: skip
    """Write ``data``, load it; the outcome ("accepted", "rejected", "traceback", "nonsense")."""
    path = folder / f"mutant{suffix}"
    path.write_bytes(data)
    try:
        obj = loader(path)
    except BaseException as exc:  # every outcome is counted, none is lost
        if isinstance(exc, KeyboardInterrupt):
            raise
        wrong = one_line_error(exc)
        return ("traceback", wrong) if wrong else ("rejected", str(exc))
    try:
        wrong = check(obj)
    except Exception as exc:  # the accepted object breaks the check: nonsense too
        wrong = f"the check raised {type(exc).__name__}: {str(exc)[:200]}"
    return ("nonsense", wrong) if wrong else ("accepted", "")


def campaign(kind: str, count: int, seed: int, folder: Path) -> dict[str, Any]:
    """``count`` mutants of the shipped ``kind`` ("parameters" or "scenarios"), counted."""
    from uvms_opt.sim import load

    rng = np.random.default_rng(seed)
    if kind == "parameters":
        bases = {"paper_uvms": shipped_parameters()}
        loader: Loader = load_parameters
        check = nonsense
    else:
        bases = shipped_scenarios()
        loader, check = load, scenario_nonsense
    counts = {"accepted": 0, "rejected": 0, "traceback": 0, "nonsense": 0}
    examples: dict[str, list[str]] = {"traceback": [], "nonsense": [], "accepted": []}
    t0 = time.perf_counter()
    names = sorted(bases)
    for _ in range(count):
        base = bases[names[int(rng.integers(len(names)))]]
        table, what = mutate(base, rng)
        data, how = encode(dump_toml(table), rng)
        outcome, detail = run_one(data, ".toml", loader, check, folder)
        counts[outcome] += 1
        if outcome in examples and len(examples[outcome]) < 10:
            examples[outcome].append(f"{what} [{how}]: {detail}")
    return {
        "mutants": count,
        **counts,
        "examples": examples,
        "wall_s": round(time.perf_counter() - t0, 1),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", type=int, default=2000)
    parser.add_argument("--parameters", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=20261213)
    parser.add_argument("--out", default="docs/data/fuzz_files.json")
    args = parser.parse_args()
    command = "python analysis/fuzz_files.py " + " ".join(sys.argv[1:])
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        report = {
            "command": command,
            "seed": args.seed,
            "parameters": campaign("parameters", args.parameters, args.seed, folder),
            "scenarios": campaign("scenarios", args.scenarios, args.seed + 1, folder),
        }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=2, ensure_ascii=False) + "\n")
    for kind in ("parameters", "scenarios"):
        r = report[kind]
        print(
            f"{kind}: {r['mutants']} mutants, {r['accepted']} accepted, {r['rejected']} rejected "
            f"with a one-line error, {r['traceback']} tracebacks, {r['nonsense']} accepted "
            f"nonsense ({r['wall_s']} s)"
        )
    return 0 if all(report[k]["traceback"] == 0 for k in ("parameters", "scenarios")) else 1


if __name__ == "__main__":
    sys.exit(main())
