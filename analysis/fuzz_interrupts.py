"""SIGINT at random moments of ``uvms-opt compare``: exit codes, tracebacks, folder states.

``python analysis/fuzz_interrupts.py --runs 30 --out docs/data/fuzz_interrupts.json``
runs ``uvms-opt compare --scenario <3 s line> --out X`` (the default methods)
once to time it and to make an earlier result, then ``--runs`` times with a
SIGINT: half of the trials after a delay drawn stratified over that time
(startup and imports, numba's cache load, the runs, the figures, the
writing), half 0-50 ms after a line of the output drawn stratified over the
lines (the start and each 10 % of each run). ``--cold`` of them
(default 4) start on an empty numba cache (``NUMBA_CACHE_DIR``), so that the
interrupt lands while the kernels compile (delays stratified over
:data:`COLD_WINDOW_S`). Half of the trials interrupt a re-run into a folder
that holds the earlier result, half a run into a new folder.

Each trial records the exit status, whether stderr holds a traceback and how
many lines, and the folder's state afterwards: ``previous`` (the earlier set,
unchanged: its manifest verifies and equals the one before), ``new`` (a
complete new set: the commit was under way), ``absent`` (a new folder, never
made) or ``mixed`` (anything else); and any entry left beside ``--out`` (a
staging folder, a file outside it). docs/reliability.md has the counts.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from uvms_opt.io import atomic_write_json
from uvms_opt.outputs import MANIFEST, read_manifest, verify
from uvms_opt.sim.compare import PAPER_METHODS

SCENARIO = 'name = "fuzz"\nbase = "line"\nduration = 3\n'
TIMEOUT_S = 600.0
COLD_WINDOW_S = (1.0, 40.0)
"""Delays [s] of the trials on an empty numba cache (compiling takes about a minute)."""


def _command() -> list[str]:
    """The installed console script run by this interpreter, else its module."""
    script = Path(sys.executable).with_name("uvms-opt")
    if script.is_file():
        return [sys.executable, str(script)]
    return [sys.executable, "-m", "uvms_opt_entry"]


def _run(
    cmd: list[str],
    cwd: Path,
    delay: float | None,
    env: dict[str, str] | None = None,
    after_line: int | None = None,
) -> dict[str, Any]:
    """Run ``cmd``; SIGINT ``delay`` s after the start, or after its ``after_line``-th line."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
    )  # fmt: skip
    sent = False
    head = ""
    if after_line is not None and proc.stdout is not None:
        for _ in range(after_line):
            line = proc.stdout.readline()
            if not line:
                break
            head += line
        time.sleep(delay or 0.0)
    exiting = False
    if delay is not None:
        try:
            proc.wait(timeout=0.0 if after_line is not None else delay)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGINT)
            sent = True
            exiting = _exiting(proc.pid)
    try:
        out, err = proc.communicate(timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    return {
        "returncode": proc.returncode,
        "signal_sent": sent,
        "already_exiting": exiting,
        "wall_s": time.perf_counter() - t0,
        "stdout": head + out,
        "stderr": err,
    }


_PF_EXITING = 0x4  # the kernel's flag of a process inside exit(2)


def _exiting(pid: int) -> bool:
    """True if ``pid`` is already ending (``PF_EXITING``): a signal now is one after the end."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return True
    fields = stat[stat.rindex(")") + 2 :].split()
    return fields[0] in ("Z", "X") or bool(int(fields[6]) & _PF_EXITING)


def _phase(stdout: str) -> str:
    """Where the interrupt landed, from the last progress line printed."""
    lines = [ln for ln in stdout.splitlines() if ln.strip()]
    if not lines:
        return "startup, imports, numba cache"
    last = lines[-1]
    if last.startswith("|") or last.startswith("#") or "wrote" in last:
        return "figures, writing, commit"
    if f"{PAPER_METHODS[-1]}  99 %" in last or f"{PAPER_METHODS[-1]} 100 %" in last:
        return "figures, writing, commit"  # after the last period of the last run
    if "%" in last:
        return "in a run"
    return "assembling a method (warm-up, planning)"


def _state(out: Path, before: dict[str, Any] | None) -> str:
    if not out.exists():
        return "absent" if before is None else "mixed"
    if verify(out):
        return "mixed"
    manifest = read_manifest(out)
    if before is not None and manifest == before:
        return "previous"
    return "new"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--cold", type=int, default=4, help="trials on an empty numba cache")
    parser.add_argument("--seed", type=int, default=20261213)
    parser.add_argument("--out", type=Path, help="JSON file to write")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    base = _command()
    with tempfile.TemporaryDirectory(prefix="uvms-fuzz-") as tmp:
        work = Path(tmp)
        (work / "fuzz.toml").write_text(SCENARIO)
        compare = [*base, "compare", "--scenario", "fuzz.toml", "--out"]
        first = _run([*compare, "earlier"], work, None)
        if first["returncode"] not in (0, 1):
            raise SystemExit(f"the uninterrupted run failed:\n{first['stderr']}")
        full_s = first["wall_s"]
        earlier = read_manifest(work / "earlier")
        print(f"uninterrupted: exit {first['returncode']}, {full_s:.1f} s", flush=True)
        rows = []
        n_lines = len(first["stdout"].splitlines())
        n_warm = args.runs - args.cold
        n_timed = sum(i % 4 < 2 for i in range(n_warm))
        for i in range(args.runs):
            cold = i >= n_warm
            env = None
            after_line = None
            if cold:
                j, lo, hi = i - n_warm, *COLD_WINDOW_S
                delay = float(lo + (j + rng.random()) / args.cold * (hi - lo))
                env = {**os.environ, "NUMBA_CACHE_DIR": str(work / f"numba{i:02d}")}
            elif i % 4 < 2:  # a delay from the start, stratified over the whole run
                k = (i // 4) * 2 + i % 2
                delay = float((k + rng.random()) / n_timed * full_s)
            else:  # after a line of the output, stratified over the lines, then 0-50 ms
                k = (i // 4) * 2 + i % 2
                after_line = 1 + int((k + rng.random()) / (n_warm - n_timed) * (n_lines - 1))
                delay = float(0.05 * rng.random())
            trial = work / f"t{i:02d}"
            trial.mkdir()
            shutil.copy(work / "fuzz.toml", trial / "fuzz.toml")
            rerun = i % 2 == 0
            if rerun:
                shutil.copytree(work / "earlier", trial / "X")
            before = read_manifest(trial / "X") if rerun else None
            listing = sorted(os.listdir(trial))
            r = _run([*compare, "X"], trial, delay, env, after_line)
            after = sorted(os.listdir(trial))
            beside = [n for n in after if n not in listing and n != "X"]
            err_lines = [ln for ln in r["stderr"].splitlines() if ln.strip()]
            row = {
                "trial": i,
                "delay_s": round(delay, 3),
                "after_output_line": after_line,
                "rerun_into_earlier_result": rerun,
                "numba_cache": "empty (compiling)" if cold else "warm",
                "signal": "sent while the process was exiting"
                if r["already_exiting"]
                else ("sent" if r["signal_sent"] else "not sent: the command had ended"),
                "phase": _phase(r["stdout"])
                if r["signal_sent"] and not r["already_exiting"]
                else "finished before SIGINT",
                "returncode": r["returncode"],
                "traceback": "Traceback" in r["stderr"],
                "stderr_lines": len(err_lines),
                "stderr_last": err_lines[-1] if err_lines else "",
                "folder": _state(trial / "X", before),
                "left_beside_out": beside,
                "manifest_equals_earlier": before is not None
                and read_manifest(trial / "X") == earlier,
            }
            rows.append(row)
            print(
                f"[{i + 1}/{args.runs}] {delay:5.2f} s {row['phase']:40s} "
                f"exit {r['returncode']:4d} "
                f"traceback {row['traceback']!s:5s} lines {row['stderr_lines']} "
                f"folder {row['folder']:8s} beside {beside}",
                flush=True,
            )
            shutil.rmtree(trial, ignore_errors=True)
            shutil.rmtree(work / f"numba{i:02d}", ignore_errors=True)
    interrupted = [r for r in rows if r["phase"] != "finished before SIGINT"]
    codes: dict[str, int] = {}
    for r in interrupted:
        codes[str(r["returncode"])] = codes.get(str(r["returncode"]), 0) + 1
    phases: dict[str, int] = {}
    for r in interrupted:
        key = f"{r['phase']} ({'cold' if r['numba_cache'] != 'warm' else 'warm'} cache)"
        phases[key] = phases.get(key, 0) + 1
    summary = {
        "trials": len(rows),
        "interrupted": len(interrupted),
        "finished_before_sigint": len(rows) - len(interrupted),
        "signals": {k: sum(r["signal"] == k for r in rows) for k in {r["signal"] for r in rows}},
        "exit_codes": codes,
        "exit_130_one_line": sum(
            r["returncode"] == 130 and r["stderr_lines"] == 1 for r in interrupted
        ),
        "tracebacks": sum(r["traceback"] for r in rows),
        "sigabrt": sum(r["returncode"] == -signal.SIGABRT for r in rows),
        "exit_0_after_sigint": sum(r["returncode"] == 0 for r in interrupted),
        "mixed_folders": sum(r["folder"] == "mixed" for r in rows),
        "folders": {s: sum(r["folder"] == s for r in rows) for s in ("previous", "new", "absent")},
        "entries_left_beside_out": sum(bool(r["left_beside_out"]) for r in rows),
        "phases": phases,
    }
    record = {
        "command": f"python analysis/fuzz_interrupts.py --runs {args.runs} --cold {args.cold} "
        f"--seed {args.seed}" + (f" --out {args.out}" if args.out else ""),
        "interrupted_command": "uvms-opt compare --scenario fuzz.toml --out X",
        "runner": " ".join(base),
        "scenario_file": SCENARIO,
        "uninterrupted_wall_s": round(full_s, 2),
        "manifest_file": MANIFEST,
        "summary": summary,
        "trials": rows,
    }
    print(json.dumps(summary, indent=2))
    if args.out:
        atomic_write_json(args.out, record)
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
