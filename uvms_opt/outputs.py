"""Output folders written as a set: staged beside ``--out``, put in place when complete.

A command writes every file into a fresh staging folder, a hidden sibling of
``--out`` on the same file system (``.<out>.uvms-staging-<pid>-<token>``),
then ``manifest.json`` (every file with its size and SHA-256, the command,
the versions), and puts the folder in place in one step: on Linux one
``renameat2(RENAME_EXCHANGE)`` swaps it with the previous one (elsewhere two
renames). A command that fails or is interrupted removes its staging folder:
``--out`` keeps the previous complete set untouched, or does not appear.

``--out`` is replaced whole, so it must be missing, empty, or hold nothing but
what its manifest lists (an earlier run's set); a folder with any other file,
or the working folder, is refused before any work: uvms-opt deletes only what
it wrote. A listed file whose size or SHA-256 no longer matches (the user
changed it), an ``--out`` inside another set or inside a staging folder, and a
symbolic-link loop are refused too. Every output name is checked
(:func:`inside`) to lie under the folder.
"""

from __future__ import annotations

import ctypes
import errno
import json
import os
import secrets
import shutil
import sys
import tempfile
import time
from collections.abc import Iterable
from pathlib import Path, PurePosixPath
from types import TracebackType
from typing import Any

from . import interrupts
from .exceptions import ConfigError
from .manifest import (
    MANIFEST,
    MANIFEST_FORMAT,
    foreign_entries,
    read_manifest,
    sha256,
    verify,
    walk,
)

__all__ = [
    "MANIFEST",
    "MANIFEST_FORMAT",
    "PACKAGE_DIR",
    "OutputFolder",
    "check_placement",
    "inside",
    "read_manifest",
    "verify",
]

STAGING_MARK = ".uvms-staging-"
"""Part of a staging folder's name: ``.<out name>.uvms-staging-<pid>-<token>``."""

_MAX_NAME_BYTES = 255  # one path component, common file systems

PACKAGE_DIR = Path(__file__).resolve().parent
"""The installed package's folder: no output goes inside it (:func:`check_placement`)."""


# ----------------------------------------------------------------------------- names
def _resolve(path: Path, shown: str) -> Path:
    """``path.resolve()``; a link loop or an unreadable link is a ConfigError (field ``out``)."""
    try:
        return path.resolve()
    except RuntimeError:  # Python < 3.13: "Symlink loop"
        raise ConfigError("out", f"{shown!r} is a symbolic-link loop") from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise ConfigError("out", f"{shown!r} is a symbolic-link loop") from None
        raise ConfigError("out", f"{shown!r} cannot be resolved: {exc.strerror}") from None


def check_placement(out: Path, real: Path, given: str) -> None:
    """An output folder lies in no staging folder, no output set and not in the package.

    ``out`` is the absolute path as given, ``real`` the same resolved (links
    followed); ``given`` is shown in the message. Used by every command that
    writes, the campaign's resumable folder included.

    Raises
    ------
    ConfigError
        Field ``out``: inside (or named like) a staging folder of another run,
        inside an output set (an ancestor holds its ``manifest.json``: the
        set's next run would replace it), or inside the installed package
        :data:`PACKAGE_DIR` (its own files; a package upgrade removes it).
    """
    for part in (out, real):
        staged = [p for p in (part, *part.parents) if _is_staging_name(p.name)]
        if staged:
            raise ConfigError(
                "out",
                f"{given!r} lies in {str(staged[-1])!r}, a staging folder of another "
                "run (removed when that run ends): name a folder outside it",
            )
    for ancestor in real.parents:
        if read_manifest(ancestor) is not None:
            raise ConfigError(
                "out",
                f"{given!r} lies inside {str(ancestor)!r}, an output set of uvms-opt "
                "(replaced whole by its next run): name a folder outside it",
            )
    if real.is_relative_to(PACKAGE_DIR):
        raise ConfigError(
            "out",
            f"{given!r} lies inside the installed package {str(PACKAGE_DIR)!r} (its code "
            "and data; a reinstall replaces it): name a folder outside it",
        )


def _is_staging_name(part: str) -> bool:
    """Whether a path component is named like a staging folder (``.<name>.uvms-staging-...``)."""
    return part.startswith(".") and STAGING_MARK in part


def _relative(name: str | os.PathLike[str]) -> PurePosixPath:
    """``name`` as a relative path with no ``..``, ``.``, empty or oversized part.

    Raises
    ------
    ConfigError
        Field ``out``: what is wrong with the name.
    """
    text = os.fspath(name)
    if not isinstance(text, str):
        raise ConfigError("out", f"an output name must be text, got {text!r}")
    if "\x00" in text or not text:
        raise ConfigError("out", f"{text!r} is not a file name")
    parts = text.split("/")
    if text.startswith("/") or any(p in ("", ".", "..") for p in parts):
        raise ConfigError("out", f"{text!r} is not a name inside the output folder")
    for p in parts:
        if len(p.encode("utf-8", "surrogateescape")) > _MAX_NAME_BYTES:
            raise ConfigError("out", f"{p[:40]!r}...: longer than {_MAX_NAME_BYTES} bytes")
    return PurePosixPath(text)


def inside(root: str | os.PathLike[str], name: str | os.PathLike[str]) -> Path:
    """``root / name``, resolved and proven to lie inside ``root``.

    Parameters
    ----------
    root
        The folder (need not exist yet).
    name
        A relative name (``"runs/line_proposed_c1.json"``).

    Returns
    -------
    Path
        The resolved path; symbolic links that exist are followed, so a link
        out of ``root`` is caught.

    Raises
    ------
    ConfigError
        Field ``out``: ``name`` is absolute, climbs out (``..``), holds a NUL
        byte or an oversized part, or resolves outside ``root``.
    """
    rel = _relative(name)
    base = _resolve(Path(root), str(root))
    path = _resolve(base / rel, str(name))
    if path == base or not path.is_relative_to(base):
        raise ConfigError("out", f"{str(name)!r} resolves to {str(path)!r}, outside {str(base)!r}")
    return path


# ----------------------------------------------------------------------------- the folder
class OutputFolder:
    """An output folder written as one set (module notes).

    Built from the ``--out`` argument, it checks the folder before any work
    (:meth:`expect` checks the names that will be written); used as a context
    manager it stages, and on leaving the block commits (manifest, then the
    swap) or, on an exception or an interrupt, discards::

        out = OutputFolder(args.out, command="uvms-opt plan ...")
        out.expect(["plan.csv", "plan.json"])
        ...  # compute
        with out:
            atomic_write_text(out.path("plan.csv"), text)

    Parameters
    ----------
    value
        The ``--out`` argument: a folder (replaced whole), or a path whose
        nearest existing ancestor is a writable folder.
    command
        The command line, recorded in the manifest.

    Raises
    ------
    ConfigError
        Field ``out``, one line: the path is a file, cannot be written or
        made, is the working folder (or holds it), or holds files no manifest
        lists.
    """

    def __init__(self, value: str | os.PathLike[str], command: str = "") -> None:
        self.given = str(value)
        self.target = Path(os.path.abspath(value))
        self.command = command
        self.staging: Path | None = None
        self._expected: list[PurePosixPath] = []
        self._created: list[Path] = []
        self._check()
        self.target = _resolve(self.target, self.given)  # a link to a folder: it is replaced

    # --- checks before any work
    def _check(self) -> None:
        out, given = self.target, self.given
        if out.exists() and not out.is_dir():
            raise ConfigError("out", f"{given!r} exists and is not a folder")
        real = _resolve(out, given)
        if real.parent == real:
            raise ConfigError("out", f"{given!r} is the root of the file system")
        try:
            cwd = Path.cwd().resolve()
        except (OSError, RuntimeError):  # the working folder was deleted
            cwd = None
        if cwd is not None and cwd.is_relative_to(real):
            raise ConfigError(
                "out",
                f"{given!r} is the working folder or holds it; the run replaces --out "
                "whole: name a folder inside it",
            )
        check_placement(out, real, given)
        base = real.parent
        while not base.exists():
            if base.parent == base:
                break
            base = base.parent
        if not base.is_dir():
            raise ConfigError("out", f"{given!r} cannot be made: {str(base)!r} is not a folder")
        what = "cannot be written" if base == real.parent else "cannot be made"
        if not os.access(base, os.W_OK | os.X_OK):
            raise ConfigError(
                "out", f"{given!r} {what}: no permission in {str(base)!r} (it is staged there)"
            )
        try:  # what the permission bits do not tell (a read-only file system, /proc)
            with tempfile.TemporaryFile(dir=base):
                pass
        except OSError as exc:
            raise ConfigError("out", f"{given!r} {what}: {exc.strerror}") from None
        if real.is_dir():
            foreign = foreign_entries(real)
            if foreign:
                shown = ", ".join(repr(f) for f in foreign[:3])
                raise ConfigError(
                    "out",
                    f"{given!r} holds {len(foreign)} entr{'y' if len(foreign) == 1 else 'ies'} "
                    f"no {MANIFEST} of an earlier run lists ({shown}"
                    f"{', ...' if len(foreign) > 3 else ''}); the run replaces --out whole and "
                    "deletes only what uvms-opt wrote: empty it or name another folder",
                )
            changed = changed_entries(real)
            if changed:
                raise ConfigError(
                    "out",
                    f"{given!r}: {changed[0]!r} changed since uvms-opt wrote it "
                    f"({len(changed)} file{'' if len(changed) == 1 else 's'}); the run "
                    "replaces --out whole: move it away or delete it",
                )

    def expect(self, names: Iterable[str | os.PathLike[str]]) -> None:
        """Check the names that will be written (relative, inside, not clashing), before work.

        Raises
        ------
        ConfigError
            Field ``out``: a name is not a name inside the folder, or one is
            both a file and a folder of another.
        """
        new = [_relative(n) for n in names]
        every = self._expected + new
        files = {str(p) for p in every}
        for p in every:
            for parent in p.parents:
                if str(parent) in files:
                    raise ConfigError("out", f"{str(parent)!r} is both a file and a folder")
        self._expected = every

    # --- staging
    def open(self) -> Path:
        """Create the staging folder (and ``--out``'s missing parents); its path."""
        if self.staging is not None:
            return self.staging
        parent = self.target.parent
        missing = []
        p = parent
        while not p.exists():
            missing.append(p)
            p = p.parent
        for d in reversed(missing):
            d.mkdir()
            self._created.append(d)
        self._remove_stale(parent)
        name = f".{self.target.name[:100]}{STAGING_MARK}{os.getpid()}-{secrets.token_hex(4)}"
        staging = parent / name
        staging.mkdir()
        self.staging = staging
        return staging

    def _remove_stale(self, parent: Path) -> None:
        """Staging folders of this ``--out`` left by a process that no longer runs."""
        prefix = f".{self.target.name[:100]}{STAGING_MARK}"
        try:
            entries = list(parent.iterdir())
        except OSError:
            return
        for entry in entries:
            if not entry.name.startswith(prefix) or entry.is_symlink() or not entry.is_dir():
                continue
            pid_text = entry.name[len(prefix) :].split("-", 1)[0]
            if pid_text.isdigit() and not _alive(int(pid_text)):
                shutil.rmtree(entry, ignore_errors=True)

    @property
    def root(self) -> Path:
        """The staging folder, where the set is written (open only: in the ``with`` block)."""
        if self.staging is None:
            raise ConfigError("out", "the output folder is not open (use it in a with block)")
        return self.staging

    def path(self, name: str | os.PathLike[str]) -> Path:
        """The staged path of ``name`` (:func:`inside` the staging folder); a safe point."""
        interrupts.check()
        return inside(self.root, name)

    def final(self, path: str | os.PathLike[str]) -> Path:
        """Where a staged ``path`` will be (is, after the commit) under ``--out``."""
        p = Path(path)
        if self.staging is not None and p.is_relative_to(self.staging):
            return self.target / p.relative_to(self.staging)
        return p

    # --- the end
    def commit(self) -> dict[str, Any]:
        """Write the manifest and put the staged set in place of ``--out``; the manifest.

        An interrupt that arrived before raises ``KeyboardInterrupt`` (nothing
        is put in place); one during the commit waits for its end.
        """
        staging = self.staging
        if staging is None:
            raise ConfigError("out", "the output folder is not open")
        interrupts.check()
        with interrupts.critical():
            manifest = self._manifest(staging)
            data = (json.dumps(manifest, indent=2) + "\n").encode("utf-8")
            _write_synced(staging / MANIFEST, data)
            if self.target.is_dir():
                foreign = foreign_entries(self.target)  # written into since the check?
                if foreign:
                    raise ConfigError(
                        "out", f"{self.given!r} changed during the run: {foreign[0]!r} appeared"
                    )
                changed = changed_entries(self.target)
                if changed:
                    raise ConfigError(
                        "out", f"{self.given!r} changed during the run: {changed[0]!r} was edited"
                    )
            _swap(staging, self.target)
            self.staging = None
            self._created = []
            _fsync_folder(self.target.parent)
        return manifest

    def discard(self) -> None:
        """Remove the staging folder and the parents :meth:`open` made; ``--out`` untouched."""
        if self.staging is not None:
            shutil.rmtree(self.staging, ignore_errors=True)
            self.staging = None
        for d in reversed(self._created):
            try:
                d.rmdir()
            except OSError:
                break
        self._created = []

    def _manifest(self, staging: Path) -> dict[str, Any]:
        from . import __version__
        from .sim.storage import package_versions

        files, _, links = walk(staging)
        if links:
            raise ConfigError("out", f"{links[0]!r}: a symbolic link in the output")
        entries = [
            {"path": rel, "bytes": (staging / rel).stat().st_size, "sha256": sha256(staging / rel)}
            for rel in files
            if rel != MANIFEST
        ]
        return {
            "format": MANIFEST_FORMAT,
            "command": self.command,
            "uvms_opt": __version__,
            "written_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "versions": package_versions(),
            "files": entries,
        }

    def __enter__(self) -> OutputFolder:
        self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is not None:
            self.discard()
            return
        try:
            self.commit()
        except BaseException:
            self.discard()
            raise


# ----------------------------------------------------------------------------- file system
def changed_entries(folder: Path) -> list[str]:
    """Files ``folder``'s manifest lists whose size or SHA-256 differs (missing ones are not).

    The size is compared first; only a file of the listed size is hashed.
    """
    manifest = read_manifest(folder)
    if manifest is None:
        return []
    changed = []
    for entry in manifest["files"]:
        p = folder / entry["path"]
        try:
            if p.is_symlink() or not p.is_file():
                continue  # missing (nothing of the user's to lose) or foreign (refused apart)
            if p.stat().st_size != entry["bytes"] or sha256(p) != entry["sha256"]:
                changed.append(entry["path"])
        except OSError:
            changed.append(entry["path"])
    return changed


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # exists, another user's
    return True


def _write_synced(path: Path, data: bytes) -> None:
    with open(path, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def _fsync_folder(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap ``a`` and ``b`` atomically (Linux ``renameat2``); False where unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
        return False  # the file system or the kernel cannot: two renames instead
    raise OSError(err, os.strerror(err), str(b))


def _swap(staging: Path, target: Path) -> None:
    """Put ``staging`` at ``target``; the previous ``target`` folder is removed after."""
    if not target.exists():
        os.rename(staging, target)
        return
    if _exchange(staging, target):
        shutil.rmtree(staging, ignore_errors=True)  # now the previous set
        return
    old = staging.with_name(staging.name + "-previous")
    os.rename(target, old)
    try:
        os.rename(staging, target)
    except BaseException:
        os.rename(old, target)
        raise
    shutil.rmtree(old, ignore_errors=True)
