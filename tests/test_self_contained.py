"""The repository is self-contained: docs/model.md is the reference (docs/model.md §14).

No tracked file cites a document outside the repository, and the equation →
code table of docs/model.md §14 names modules, functions and scenario keys
that exist.
"""

from __future__ import annotations

import importlib
import re
import subprocess
import tomllib
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
MODEL_MD = ROOT / "docs" / "model.md"
DATA = ROOT / "uvms_opt" / "data"

# Spelled in pieces so that this file does not match itself.
OUTSIDE = ("SPEC" + " §", "SPEC" + ".md", ".." + "/shared")
#: Generated files whose generator another module owns (docs/data/comparison.md).
EXEMPT_PREFIXES = ("docs/data/",)

ROW = re.compile(r"^\|(.+)\|\s*$")
CODE = re.compile(r"`([^`]+)`")
NUMBERS = re.compile(r"\((\d+)\)(?:\s*[–-]\s*\((\d+)\))?")


def _tracked_files() -> list[str]:
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout: no tracked files to read")
    out = subprocess.run(
        ["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True
    ).stdout
    return [p for p in out.decode().split("\0") if p]


def test_no_tracked_file_cites_a_document_outside_the_repository() -> None:
    hits = []
    for rel in _tracked_files():
        if rel.startswith(EXEMPT_PREFIXES):
            continue
        path = ROOT / rel
        if not path.is_file():  # deleted in the working tree, not yet committed
            continue
        text = path.read_bytes().decode("utf-8", errors="ignore")
        for lineno, line in enumerate(text.splitlines(), 1):
            if any(s in line for s in OUTSIDE):
                hits.append(f"{rel}:{lineno}: {line.strip()[:100]}")
    assert not hits, f"{len(hits)} lines cite a document outside the repository:\n" + "\n".join(
        hits
    )


def _equation_table() -> list[list[str]]:
    """The rows of docs/model.md §14's table, as lists of cells."""
    text = MODEL_MD.read_text(encoding="utf-8")
    match = re.search(r"^## 14\. .*?$(.*?)(?=^## |\Z)", text, flags=re.M | re.S)
    assert match, "docs/model.md has no section 14 (the equation table)"
    rows = []
    for line in match.group(1).splitlines():
        m = ROW.match(line.strip())
        if not m:
            continue
        cells = [c.strip() for c in m.group(1).split("|")]
        if cells[0] in ("paper", "") or set(cells[0]) <= {"-"}:
            continue  # header and separator
        rows.append(cells)
    return rows


def test_equation_table_has_five_columns_and_covers_every_equation() -> None:
    rows = _equation_table()
    assert len(rows) >= 42
    assert all(len(r) == 5 for r in rows), [r for r in rows if len(r) != 5]
    covered: set[int] = set()
    for r in rows:
        for a, b in NUMBERS.findall(r[0]):
            covered.update(range(int(a), int(b or a) + 1))
    assert covered >= set(range(1, 43)), sorted(set(range(1, 43)) - covered)
    tables = {r[0] for r in rows if r[0].startswith("Table")}
    assert tables >= {f"Table {k}" for k in ("1", "2", "3", "4", "5", "6", "A1")}


def _resolve(module: Any, dotted: str) -> Any:
    obj = module
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj


def test_every_module_in_the_equation_table_defines_the_named_code() -> None:
    missing = []
    for paper, _what, module_cell, names_cell, _keys in _equation_table():
        modules = CODE.findall(module_cell)
        names = CODE.findall(names_cell)
        if not modules:  # "—": not implemented, and the text says why
            assert module_cell == names_cell == "—", (paper, module_cell, names_cell)
            continue
        assert len(modules) == 1 and names, (paper, module_cell, names_cell)
        try:
            mod = importlib.import_module(modules[0])
        except ImportError as exc:
            missing.append(f"{paper}: {modules[0]} ({exc})")
            continue
        for name in names:
            try:
                _resolve(mod, name)
            except AttributeError:
                missing.append(f"{paper}: {modules[0]}.{name}")
    assert not missing, "the equation table names code that does not exist:\n" + "\n".join(missing)


def _shipped_tables() -> list[dict[str, Any]]:
    files = [DATA / "paper_uvms.toml", *sorted((DATA / "scenarios").glob("*.toml"))]
    return [tomllib.loads(f.read_text(encoding="utf-8")) for f in files]


def _in_table(table: Any, parts: list[str]) -> bool:
    if not parts:
        return True
    if isinstance(table, list):  # an array of tables: any element
        return any(_in_table(t, parts) for t in table)
    return isinstance(table, dict) and parts[0] in table and _in_table(table[parts[0]], parts[1:])


def _accepted_by_the_loader(parts: list[str]) -> bool:
    """A key no shipped file spells out: the scenario loader must not call it unknown."""
    from uvms_opt.exceptions import ConfigError, ParameterError
    from uvms_opt.sim import load

    changes: dict[str, Any] = {}
    node = changes
    for p in parts[:-1]:
        node = node.setdefault(p, {})
    node[parts[-1]] = "\0not a value"
    try:
        load("line", changes)
    except ParameterError as exc:
        return "unknown key" not in str(exc)
    except (ConfigError, TypeError, ValueError):  # a known key, a value of the wrong kind
        return True
    return True


def test_every_key_in_the_equation_table_is_a_key_of_the_shipped_files() -> None:
    shipped = _shipped_tables()
    unknown = []
    for paper, *_rest, keys_cell in _equation_table():
        for key in CODE.findall(keys_cell):
            parts = key.split(".")
            if not any(_in_table(t, parts) for t in shipped) and not _accepted_by_the_loader(parts):
                unknown.append(f"{paper}: {key}")
    assert not unknown, "the equation table names unknown keys:\n" + "\n".join(unknown)


def test_every_test_the_docs_name_exists() -> None:
    """The docs say where a property is tested: each named test is defined there."""
    defined: dict[str, set[str]] = {}
    for f in sorted((ROOT / "tests").glob("test_*.py")):
        defined[f.name] = set(re.findall(r"^\s*def (test_\w+)", f.read_text("utf-8"), re.M))
    everywhere = set().union(*defined.values())
    missing = []
    for doc in sorted((ROOT / "docs").glob("*.md")):
        text = doc.read_text(encoding="utf-8")
        for file, name in re.findall(r"`(?:tests/(test_\w+\.py)::)?(test_\w+)`", text):
            if name not in (defined.get(file, set()) if file else everywhere):
                missing.append(f"{doc.name}: {file + '::' if file else ''}{name}")
    assert not missing, "the docs name tests that do not exist:\n" + "\n".join(missing)
