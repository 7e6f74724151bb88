"""The manifest of an output folder: the files of its last complete run, with sizes and hashes.

``manifest.json`` at the top of a folder written by :class:`~uvms_opt.outputs.OutputFolder`
lists every other file (``path``, ``bytes``, ``sha256``) with the command and the versions.
:func:`verify` says whether a folder is exactly that set; :func:`foreign_entries`, what in it
no manifest lists (a folder uvms-opt would refuse to replace).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path, PurePosixPath
from typing import Any

__all__ = [
    "MANIFEST",
    "MANIFEST_FORMAT",
    "foreign_entries",
    "read_manifest",
    "sha256",
    "verify",
    "walk",
]

MANIFEST = "manifest.json"
"""The file that lists an output folder's set, at its top."""

MANIFEST_FORMAT = "uvms-opt output folder 1"
"""The manifest's ``format``."""

_MAX_MANIFEST_BYTES = 64 * 1024 * 1024
_MAX_SCAN = 100_000  # entries walked at most


def read_manifest(folder: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The manifest of ``folder``, or None if it has none or it is not one."""
    path = Path(folder) / MANIFEST
    try:
        if path.is_symlink() or not path.is_file() or path.stat().st_size > _MAX_MANIFEST_BYTES:
            return None
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError):
        return None
    if not isinstance(data, dict) or data.get("format") != MANIFEST_FORMAT:
        return None
    files = data.get("files")
    if not isinstance(files, list):
        return None
    for entry in files:
        if not (
            isinstance(entry, dict)
            and isinstance(entry.get("path"), str)
            and isinstance(entry.get("bytes"), int)
            and isinstance(entry.get("sha256"), str)
        ):
            return None
    return data


def sha256(path: Path) -> str:
    """The SHA-256 of a file's bytes, hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def walk(folder: Path) -> tuple[list[str], list[str], list[str]]:
    """Relative (files, folders, others) under ``folder``; links are not followed.

    ``others`` are symbolic links and what could not be read (``"<name>: unreadable"``).
    """
    files: list[str] = []
    dirs: list[str] = []
    links: list[str] = []

    def unreadable(exc: OSError) -> None:
        name = Path(exc.filename).relative_to(folder).as_posix() if exc.filename else "?"
        links.append(f"{name}: unreadable")

    for dirpath, dirnames, filenames in os.walk(folder, onerror=unreadable):
        rel = Path(dirpath).relative_to(folder)
        for d in list(dirnames):
            r = (rel / d).as_posix()
            if os.path.islink(os.path.join(dirpath, d)):
                links.append(r)
                dirnames.remove(d)
            else:
                dirs.append(r)
        for f in filenames:
            r = (rel / f).as_posix()
            (links if os.path.islink(os.path.join(dirpath, f)) else files).append(r)
        if len(files) + len(dirs) + len(links) > _MAX_SCAN:
            break
    return sorted(files), sorted(dirs), sorted(links)


def verify(folder: str | os.PathLike[str]) -> list[str]:
    """What keeps ``folder`` from being exactly the set its manifest lists (empty: nothing).

    Checks that the manifest is there and valid, that every file it lists is
    there with its size and SHA-256, and that nothing else is.
    """
    root = Path(folder)
    manifest = read_manifest(root)
    if manifest is None:
        return [f"{MANIFEST}: missing or not a manifest"]
    problems = []
    listed = {e["path"]: e for e in manifest["files"]}
    files, dirs, links = walk(root)
    for rel, e in listed.items():
        p = root / rel
        if rel not in files:
            problems.append(f"{rel}: listed, missing")
        elif p.stat().st_size != e["bytes"]:
            problems.append(f"{rel}: {p.stat().st_size} bytes, listed {e['bytes']}")
        elif sha256(p) != e["sha256"]:
            problems.append(f"{rel}: SHA-256 differs from the manifest's")
    parents = {str(p) for r in listed for p in PurePosixPath(r).parents}
    problems += [f"{r}: not listed" for r in files if r not in listed and r != MANIFEST]
    problems += [f"{r}/: a folder no listed file is in" for r in dirs if r not in parents]
    problems += [f"{r}: not a file (a link, or unreadable)" for r in links]
    return problems


def foreign_entries(folder: Path) -> list[str]:
    """Entries of an existing ``folder`` that no manifest of an earlier set lists."""
    manifest = read_manifest(folder)
    listed = {e["path"] for e in manifest["files"]} if manifest is not None else set()
    parents = {str(p) for r in listed for p in PurePosixPath(r).parents}
    files, dirs, links = walk(folder)
    own = listed | ({MANIFEST} if manifest is not None else set())
    foreign = [r for r in files if r not in own]
    foreign += [r + "/" for r in dirs if r not in parents]
    return sorted(foreign + links)
