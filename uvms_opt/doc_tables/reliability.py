"""Generator of docs/reliability.md's interrupt table (``analysis/fuzz_interrupts.py``'s JSON)."""

from __future__ import annotations

from pathlib import Path

from .fmt import table
from .single_seed import read_json

__all__ = ["fuzz_interrupts"]


def _bold(n: int) -> str:
    return f"**{n}**"


def fuzz_interrupts(root: Path, data: str = "docs/data/fuzz_interrupts.json") -> str:
    """What SIGINT did to ``uvms-opt compare``: exit codes, tracebacks, the folder afterwards."""
    rec = read_json(root, data)
    s, trials = rec["summary"], rec["trials"]
    sig = s["signals"]
    reruns = sum(bool(t["rerun_into_earlier_result"]) for t in trials)
    new = [t for t in trials if t["folder"] == "new"]
    new_reruns = sum(bool(t["rerun_into_earlier_result"]) for t in new)
    folders = s["folders"]
    rows = [
        ["SIGINT reached the running command", str(s["interrupted"])],
        ["… exit 130 with one line on stderr", _bold(s["exit_130_one_line"])],
        ["… tracebacks", _bold(s["tracebacks"])],
        ["… SIGABRT", _bold(s["sigabrt"])],
        ["… exit 0", _bold(s["exit_0_after_sigint"])],
        [
            f"SIGINT after the command had ended ({sig.get('not sent: the command had ended', 0)} "
            f"not sent: it had exited; {sig.get('sent while the process was exiting', 0)} sent "
            "while it was inside exit(2))",
            f"{s['finished_before_sigint']}, exit 0, output complete",
        ],
        [
            "folder afterwards: the earlier set, unchanged "
            "(manifest verifies and is the earlier one)",
            f"{folders.get('previous', 0)} of {reruns} re-runs",
        ],
        [
            "… the new complete set (the command had ended)",
            f"{len(new)} ({new_reruns} re-runs, {len(new) - new_reruns} new folders)",
        ],
        ["… absent (a new folder, interrupted)", str(folders.get("absent", 0))],
        ["… **mixed** (anything else)", _bold(s["mixed_folders"])],
        [
            "entries left beside `--out` (staging folders, files outside it)",
            _bold(s["entries_left_beside_out"]),
        ],
    ]
    return table(["", "trials"], rows)
