"""Output folders as sets: staging, the manifest, the swap, refusals (issue 15)."""

import json
import os
import shutil
import subprocess
import sys

import pytest

from uvms_opt import interrupts, outputs
from uvms_opt.exceptions import ConfigError
from uvms_opt.io import atomic_write_text
from uvms_opt.outputs import MANIFEST, OutputFolder, inside, read_manifest, verify


def _write_set(out, files: dict[str, str], command: str = "test") -> dict:
    folder = OutputFolder(out, command=command)
    folder.expect(files)
    with folder:
        for name, text in files.items():
            atomic_write_text(folder.path(name), text)
    return read_manifest(out)


def _tree(root) -> list[str]:
    return sorted(
        os.path.relpath(os.path.join(d, f), root) for d, _, fs in os.walk(root) for f in fs
    )


@pytest.mark.parametrize(
    "name", ["../escape", "/etc/passwd", "a/../../b", "", ".", "a//b", "a\x00b", "x" * 300]
)
def test_inside_refuses_names_that_leave_the_folder(tmp_path, name):
    with pytest.raises(ConfigError) as info:
        inside(tmp_path, name)
    assert info.value.field == "out"


def test_inside_refuses_a_link_out_of_the_folder(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "runs").symlink_to(tmp_path)
    with pytest.raises(ConfigError, match="outside"):
        inside(tmp_path / "out", "runs/x.json")
    assert inside(tmp_path / "out", "sub/x.json") == (tmp_path / "out" / "sub" / "x.json").resolve()


def test_a_set_is_written_with_its_manifest(tmp_path):
    out = tmp_path / "deep" / "out"
    m = _write_set(out, {"a.json": "{}", "runs/b.json": "[1]"}, command="uvms-opt x")
    assert m["command"] == "uvms-opt x" and m["format"] == outputs.MANIFEST_FORMAT
    assert [e["path"] for e in m["files"]] == ["a.json", "runs/b.json"]
    assert m["files"][1]["bytes"] == 3 and len(m["files"][1]["sha256"]) == 64
    assert verify(out) == []
    assert sorted(os.listdir(out.parent)) == ["out"]  # no staging folder left beside it
    (out / "runs" / "b.json").write_text("[2]")
    assert verify(out) == ["runs/b.json: SHA-256 differs from the manifest's"]


def test_a_rerun_with_fewer_files_keeps_no_stale_file(tmp_path):
    out = tmp_path / "out"
    _write_set(out, {f"runs/m{i}.json": str(i) for i in range(6)} | {"comparison.json": "6"})
    _write_set(out, {"runs/m0.json": "new", "comparison.json": "1"})
    assert _tree(out) == ["comparison.json", MANIFEST, "runs/m0.json"]
    assert (out / "runs" / "m0.json").read_text() == "new" and verify(out) == []


@pytest.mark.parametrize("swap", ["exchange", "two renames"])
def test_an_error_or_interrupt_inside_leaves_the_earlier_set_intact(tmp_path, monkeypatch, swap):
    if swap == "two renames":
        monkeypatch.setattr(outputs, "_exchange", lambda a, b: False)
    out = tmp_path / "out"
    earlier = _write_set(out, {"comparison.json": "old", "runs/a.json": "old"})
    before = {p: (out / p).read_bytes() for p in _tree(out)}
    for exc in (KeyboardInterrupt, RuntimeError):
        folder = OutputFolder(out)
        with pytest.raises(exc), folder:
            atomic_write_text(folder.path("runs/b.json"), "new")
            atomic_write_text(folder.path("comparison.json"), "new")
            raise exc
        assert {p: (out / p).read_bytes() for p in _tree(out)} == before
        assert read_manifest(out) == earlier and sorted(os.listdir(tmp_path)) == ["out"]
    _write_set(out, {"c.json": "new"})  # and the next complete run replaces it whole
    assert _tree(out) == ["c.json", MANIFEST] and sorted(os.listdir(tmp_path)) == ["out"]


def test_an_interrupt_requested_before_the_commit_discards_the_run(tmp_path):
    out = tmp_path / "out"
    folder = OutputFolder(out)
    try:
        with pytest.raises(KeyboardInterrupt), folder:
            atomic_write_text(folder.root / "a.json", "x")
            interrupts.request()  # as the handler does; the commit is the next safe point
    finally:
        interrupts.restore()
    assert not out.exists() and os.listdir(tmp_path) == []


def test_a_folder_with_files_no_manifest_lists_is_refused_before_any_work(tmp_path):
    out = tmp_path / "out"
    _write_set(out, {"plan.json": "{}"})
    (out / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match=r"holds 1 entry no manifest.json .*'notes.txt'"):
        OutputFolder(out)
    other = tmp_path / "other"
    other.mkdir()
    (other / "plan.json").mkdir()
    with pytest.raises(ConfigError, match=r"'plan.json/'"):
        OutputFolder(other)
    assert (out / "notes.txt").read_text() == "mine" and (other / "plan.json").is_dir()


def test_a_broken_manifest_makes_the_folder_foreign(tmp_path):
    out = tmp_path / "out"
    _write_set(out, {"a.json": "1"})
    (out / MANIFEST).write_text(json.dumps({"format": "something else", "files": []}))
    with pytest.raises(ConfigError, match="holds 2 entries"):
        OutputFolder(out)


@pytest.mark.parametrize("where", ["cwd", "an ancestor of cwd", "root"])
def test_the_working_folder_is_never_replaced(tmp_path, monkeypatch, where):
    sub = tmp_path / "a" / "b"
    sub.mkdir(parents=True)
    monkeypatch.chdir(sub)
    value = {"cwd": ".", "an ancestor of cwd": str(tmp_path / "a"), "root": "/"}[where]
    with pytest.raises(ConfigError) as info:
        OutputFolder(value)
    assert info.value.field == "out"


def test_out_that_is_a_file_or_inside_one(tmp_path):
    f = tmp_path / "f"
    f.write_text("keep")
    for value, msg in ((f, "is not a folder"), (f / "sub", "cannot be made")):
        with pytest.raises(ConfigError, match=msg):
            OutputFolder(value)
    assert f.read_text() == "keep"


def test_expect_checks_every_name_before_work(tmp_path):
    folder = OutputFolder(tmp_path / "out")
    folder.expect(["a.json", "runs/x.json"])
    for bad in (["../x"], ["a.json/b"], ["/abs"]):
        with pytest.raises(ConfigError):
            folder.expect(bad)
    assert not (tmp_path / "out").exists()


def test_the_missing_parents_made_for_a_discarded_run_are_removed(tmp_path):
    out = tmp_path / "a" / "b" / "out"
    folder = OutputFolder(out)
    with pytest.raises(RuntimeError), folder:
        atomic_write_text(folder.path("x"), "x")
        raise RuntimeError
    assert os.listdir(tmp_path) == []


def test_a_dead_process_staging_folder_is_removed(tmp_path):
    proc = os.fork()
    if proc == 0:
        os._exit(0)
    os.waitpid(proc, 0)  # a pid that no longer runs
    stale = tmp_path / f".out{outputs.STAGING_MARK}{proc}-deadbeef"
    stale.mkdir()
    (stale / "half.json").write_text("{")
    mine = tmp_path / f".out{outputs.STAGING_MARK}{os.getpid()}-0000"
    mine.mkdir()  # a live process's: kept
    _write_set(tmp_path / "out", {"a": "1"})
    assert sorted(os.listdir(tmp_path)) == sorted(["out", mine.name])


# ----------------------------------------------------------------------------- the attacks
SCENARIO = 'name = "L"\nbase = "line"\nduration = 0.1\n'
ENTRY = [sys.executable, "-m", "uvms_opt_entry"]  # what the uvms-opt console script runs


def _cli(cwd, *argv):
    proc = subprocess.run(
        [*ENTRY, *argv], cwd=cwd, capture_output=True, text=True, check=False, timeout=600
    )
    return proc.returncode, proc.stderr.strip().splitlines()


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    """A set written by ``uvms-opt simulate`` (one run, copied by each test)."""
    root = tmp_path_factory.mktemp("simulated")
    (root / "L.toml").write_text(SCENARIO)
    code, err = _cli(root, "simulate", "--scenario", "L.toml", "--out", "set")
    assert code == 0, err
    return root / "set"


def _copy(simulated, tmp_path):
    (tmp_path / "L.toml").write_text(SCENARIO)
    shutil.copytree(simulated, tmp_path / "set")
    return tmp_path / "set"


def test_a_link_loop_is_one_line_exit_2(tmp_path):
    (tmp_path / "L.toml").write_text(SCENARIO)
    (tmp_path / "loop").symlink_to("loop")
    code, err = _cli(tmp_path, "simulate", "--scenario", "L.toml", "--out", "loop")
    assert code == 2 and err == ["uvms-opt: error: out: 'loop' is a symbolic-link loop"], err
    for value in (tmp_path / "loop", tmp_path / "loop" / "sub"):
        with pytest.raises(ConfigError, match="symbolic-link loop"):
            OutputFolder(value)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "runs").symlink_to("runs")
    with pytest.raises(ConfigError, match=r"'runs/x\.json' is a symbolic-link loop"):
        inside(tmp_path / "out", "runs/x.json")


@pytest.mark.parametrize("sub", ["new", "runs/new"])
def test_an_out_inside_a_set_is_refused(simulated, tmp_path, sub):
    out = _copy(simulated, tmp_path)
    code, err = _cli(tmp_path, "simulate", "--scenario", "L.toml", "--out", f"set/{sub}")
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith(f"uvms-opt: error: out: 'set/{sub}' lies inside {str(out)!r}")
    assert verify(out) == [] and not (out / "new").exists() and not (out / "runs").exists()


def test_an_out_inside_a_set_reached_through_a_link_is_refused(tmp_path):
    _write_set(tmp_path / "set", {"a.json": "1"})
    (tmp_path / "link").symlink_to(tmp_path / "set")
    with pytest.raises(ConfigError, match="an output set of uvms-opt"):
        OutputFolder(tmp_path / "link" / "sub")
    OutputFolder(tmp_path / "set")  # the set itself: replaced whole, as before


@pytest.mark.parametrize("staging", [f".set{outputs.STAGING_MARK}999999-dead", None])
def test_an_out_in_or_named_like_a_staging_folder_is_refused(tmp_path, staging):
    (tmp_path / "L.toml").write_text(SCENARIO)
    value = f"{staging}/new" if staging else f".x{outputs.STAGING_MARK}1-ab"
    if staging:
        (tmp_path / staging).mkdir()
    code, err = _cli(tmp_path, "simulate", "--scenario", "L.toml", "--out", value)
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith(f"uvms-opt: error: out: {value!r} lies in ") and "staging" in err[0]
    assert not (tmp_path / value).exists()


def test_a_rerun_over_an_edited_file_is_refused_before_any_work(simulated, tmp_path):
    out = _copy(simulated, tmp_path)
    with open(out / "L_proposed_c1.json", "a") as f:
        f.write("notes\n")
    edited = (out / "L_proposed_c1.json").read_bytes()
    code, err = _cli(tmp_path, "simulate", "--scenario", "L.toml", "--out", "set")
    assert code == 2 and err == [
        "uvms-opt: error: out: 'set': 'L_proposed_c1.json' changed since uvms-opt wrote it "
        "(1 file); the run replaces --out whole: move it away or delete it"
    ], err
    assert (out / "L_proposed_c1.json").read_bytes() == edited
    assert sorted(os.listdir(tmp_path)) == ["L.toml", "set"]


def test_an_edit_of_the_same_size_is_found_by_its_hash(tmp_path):
    out = tmp_path / "out"
    _write_set(out, {"a.json": "1", "runs/b.json": "22"})
    (out / "runs" / "b.json").write_text("23")
    with pytest.raises(ConfigError, match=r"'runs/b\.json' changed since uvms-opt wrote it"):
        OutputFolder(out)
    (out / "runs" / "b.json").unlink()  # a listed file removed: nothing of the user's to lose
    _write_set(out, {"c.json": "3"})
    assert _tree(out) == ["c.json", MANIFEST]


def test_an_edit_during_the_run_stops_the_commit(tmp_path):
    out = tmp_path / "out"
    _write_set(out, {"a.json": "1"})
    folder = OutputFolder(out)
    with pytest.raises(ConfigError, match=r"changed during the run: 'a\.json' was edited"), folder:
        atomic_write_text(folder.path("a.json"), "new")
        (out / "a.json").write_text("2")
    assert (out / "a.json").read_text() == "2" and sorted(os.listdir(tmp_path)) == ["out"]
