"""SIGINT at any moment: exit 130, one line, no traceback, --out as it was (issue 15)."""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from uvms_opt import interrupts
from uvms_opt.cli import main
from uvms_opt.io import atomic_write_text
from uvms_opt.outputs import OutputFolder, read_manifest, verify

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc, signals")

SHORT = 'name = "short"\nbase = "line"\nduration = 2\n'
ENTRY = [sys.executable, "-m", "uvms_opt_entry"]  # what the uvms-opt console script runs


@pytest.fixture
def restored():
    yield
    interrupts.restore()


def _earlier(out: Path) -> dict:
    """A complete earlier set in ``out``."""
    folder = OutputFolder(out, command="earlier")
    with folder:
        atomic_write_text(folder.path("comparison.json"), '{"earlier": true}\n')
        atomic_write_text(folder.path("runs/short_proposed_c1.json"), "{}\n")
    return read_manifest(out)


def test_check_does_nothing_until_installed_and_requested(restored):
    interrupts.check()
    interrupts.install()
    assert signal.getsignal(signal.SIGINT) is interrupts._handler
    interrupts.check()
    os.kill(os.getpid(), signal.SIGINT)  # recorded, not raised
    time.sleep(0.01)
    assert interrupts.requested()
    with pytest.raises(KeyboardInterrupt):
        interrupts.check()
    interrupts.restore()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert not interrupts.requested()


def test_an_interrupt_while_writing_keeps_the_earlier_set(tmp_path, monkeypatch, capsys, restored):
    import uvms_opt.io as io

    out = tmp_path / "out"
    earlier = _earlier(out)
    real = io.atomic_write_text

    def write_then_interrupt(path, text):
        interrupts.request()  # SIGINT lands while the first file is written
        return real(path, text)

    monkeypatch.setattr(io, "atomic_write_text", write_then_interrupt)
    assert main(["plan", "--scenario", "line", "--out", str(out)]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["uvms-opt: interrupted"]
    assert read_manifest(out) == earlier and verify(out) == []
    assert sorted(os.listdir(tmp_path)) == ["out"]


def _start(tmp_path: Path, *extra: str) -> subprocess.Popen:
    (tmp_path / "short.toml").write_text(SHORT)
    cmd = [*ENTRY, "compare", "--scenario", "short.toml", "--methods", "proposed_c1", *extra]
    return subprocess.Popen(
        [*cmd, "--out", "X"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip


def _wait_for_line(proc: subprocess.Popen, predicate) -> list[str]:
    lines = []
    for line in proc.stdout:
        lines.append(line)
        if predicate(line):
            return lines
    raise AssertionError(f"the run ended before the moment: {lines[-3:]}")


def _finish(proc: subprocess.Popen, tmp_path: Path, earlier: dict) -> str:
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, (proc.returncode, err)
    assert "Traceback" not in err and err.strip().splitlines() == ["uvms-opt: interrupted"], err
    assert read_manifest(tmp_path / "X") == earlier and verify(tmp_path / "X") == []
    assert sorted(os.listdir(tmp_path)) == ["X", "short.toml"]  # no staging left, nothing else
    return out


def test_sigint_during_the_imports(tmp_path):
    earlier = _earlier(tmp_path / "X")
    proc = _start(tmp_path)
    maps = Path(f"/proc/{proc.pid}/maps")
    deadline = time.monotonic() + 60
    while "numpy" not in maps.read_text():  # importing uvms_opt: numpy, then numba
        assert time.monotonic() < deadline and proc.poll() is None
        time.sleep(0.002)
    proc.send_signal(signal.SIGINT)
    out = _finish(proc, tmp_path, earlier)
    assert out == ""  # stopped before the command did anything


def test_sigint_in_a_run(tmp_path):
    earlier = _earlier(tmp_path / "X")
    proc = _start(tmp_path)
    _wait_for_line(proc, lambda line: line.rstrip().endswith(" 30 %"))
    proc.send_signal(signal.SIGINT)
    assert " 90 %" not in _finish(proc, tmp_path, earlier)


def test_sigint_after_the_last_run_while_figures_and_files_are_written(tmp_path):
    earlier = _earlier(tmp_path / "X")
    proc = _start(tmp_path)
    _wait_for_line(proc, lambda line: re.search(r" (9\d|100) %$", line.rstrip()) is not None)
    proc.send_signal(signal.SIGINT)
    assert "# Comparison" not in _finish(proc, tmp_path, earlier)


def test_a_second_sigint_ends_at_once_with_one_line(tmp_path):
    earlier = _earlier(tmp_path / "X")
    proc = _start(tmp_path)
    _wait_for_line(proc, lambda line: line.startswith("short: proposed_c1 ..."))
    proc.send_signal(signal.SIGINT)
    time.sleep(0.2)  # apart: two signals pending at once are handled as one
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and err.strip().splitlines() == ["uvms-opt: interrupted"], err
    assert read_manifest(tmp_path / "X") == earlier  # at most a staging folder beside it
    assert all(n in ("X", "short.toml") or ".uvms-staging-" in n for n in os.listdir(tmp_path))
