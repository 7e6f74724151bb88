"""Writing benchmark results: one JSON record and one Markdown table per benchmark."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..io import atomic_write_json, atomic_write_text
from .timing import Timing, machine_info

__all__ = ["save_record", "save_results"]


def save_record(
    out_dir: str | Path, name: str, record: dict[str, Any], markdown: str
) -> tuple[Path, Path]:
    """Write ``out_dir/name.json`` and ``out_dir/name.md`` (each atomically); their paths."""
    out = Path(out_dir)
    paths = (out / f"{name}.json", out / f"{name}.md")
    atomic_write_json(paths[0], record)
    atomic_write_text(paths[1], markdown)
    return paths


def save_results(
    out_dir: str | Path,
    name: str,
    title: str,
    command: str,
    timings: Sequence[Timing],
    *,
    pinned: bool,
    target: dict[str, Any],
    target_line: str,
    extra_rows: Sequence[str] = (),
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Write ``out_dir/name.json`` and ``out_dir/name.md`` and return the JSON record.

    Parameters
    ----------
    timings
        The measured calls (rows of the table).
    target
        Machine-readable target and whether it was met.
    target_line
        The sentence under the table that states the target and the result.
    extra_rows
        Further Markdown table rows (``| name | median | p99 | calls |``).
    extra
        Further JSON fields.
    """
    machine = machine_info()
    record = {
        "command": command,
        "machine": machine,
        "pinned_to_one_core": pinned,
        "timings": [t.as_dict() for t in timings],
        "target": target,
        **(extra or {}),
    }
    versions = machine["versions"]
    lines = [
        f"# {title}",
        "",
        f"Command: `{command}`  ",
        f"Machine: {machine['cpu']}, {machine['cores']} cores, pinned to one: {pinned}, "
        f"Python {machine['python']}, numpy {versions['numpy']}, numba {versions['numba']}",
        "",
        "| call | median µs | p99 µs | calls |",
        "|---|---|---|---|",
        *(f"| {t.name} | {t.median_us:.2f} | {t.p99_us:.2f} | {t.calls} |" for t in timings),
        *extra_rows,
        "",
        target_line,
    ]
    out = Path(out_dir)
    atomic_write_json(out / f"{name}.json", record)
    atomic_write_text(out / f"{name}.md", "\n".join(lines) + "\n")
    return record
