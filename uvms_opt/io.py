"""Files in and out: input files read as checked UTF-8 TOML or JSON; atomic output.

Reading (:func:`read_toml`, :func:`read_json`) bounds a file's size and its
nesting depth and decodes it as UTF-8, so that a binary, UTF-16, latin-1 or
gzip file, or one nested a thousand levels deep, is a one-line
:class:`~uvms_opt.exceptions.ConfigError` naming the file rather than a
traceback. Writing is atomic: a file is either written whole or not at all.
"""

from __future__ import annotations

import json
import os
import stat
import tempfile
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .exceptions import ConfigError

__all__ = [
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "check_depth",
    "decode_text",
    "parse_toml",
    "read_json",
    "read_text",
    "read_toml",
]

MAX_FILE_BYTES = 4 * 1024 * 1024
"""Largest input file [bytes]: the shipped parameter and scenario files are under 8 kB, a
saved run's record under 64 kB; a larger one is not such a file."""

MAX_DEPTH = 16
"""Deepest nesting of tables and arrays accepted in an input file (a saved run's record,
the deepest file kind, nests 6 levels)."""

_SIGNATURES = (
    (b"\x1f\x8b", "gzip-compressed data (decompress it first)"),
    (b"PK\x03\x04", "a zip archive"),
    (b"\xff\xfe", "UTF-16 (little-endian) text; save it as UTF-8"),
    (b"\xfe\xff", "UTF-16 (big-endian) text; save it as UTF-8"),
    (b"PAR1", "a Parquet file (a run's record is the .json beside it)"),
)


def decode_text(data: bytes, source: str) -> str:
    """``data`` decoded as UTF-8 (a leading byte-order mark dropped).

    Raises
    ------
    ConfigError
        Field ``source``: the bytes are not UTF-8 text, with what they look like
        (gzip, UTF-16, binary) and the offset of the first bad byte.
    """
    for magic, what in _SIGNATURES:
        if data.startswith(magic):
            raise ConfigError(source, f"not UTF-8 text: the file is {what}")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            source,
            f"not UTF-8 text: byte 0x{data[exc.start]:02x} at offset {exc.start} "
            "(binary, or another encoding such as latin-1; save the file as UTF-8)",
        ) from None
    if "\x00" in text:
        raise ConfigError(source, f"not text: a NUL byte at offset {text.index(chr(0))}")
    return text.removeprefix("\ufeff")


def read_text(path: str | os.PathLike[str], source: str | None = None) -> str:
    """The UTF-8 text of the file ``path`` (at most :data:`MAX_FILE_BYTES`).

    Raises
    ------
    ConfigError
        Field ``source`` (default: the path): missing, unreadable, not a regular
        file (a FIFO or a device, whose read would block or never end), too
        large or not UTF-8 text.
    """
    name = str(path) if source is None else source
    try:
        mode = os.stat(path).st_mode
    except OSError as exc:
        raise ConfigError(name, f"cannot read: {exc.strerror or exc}") from None
    if not stat.S_ISREG(mode) and not stat.S_ISDIR(mode):  # a folder: open() says so
        raise ConfigError(name, "not a regular file (a FIFO, socket or device): not an input file")
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ConfigError(name, f"cannot read: {exc.strerror or exc}") from None
    if len(data) > MAX_FILE_BYTES:
        raise ConfigError(name, f"larger than {MAX_FILE_BYTES} bytes: not an input file")
    return decode_text(data, name)


def check_depth(obj: Any, source: str, limit: int = MAX_DEPTH) -> None:
    """Reject tables and arrays nested deeper than ``limit`` (iterative: no recursion).

    Raises
    ------
    ConfigError
        Field ``source``: the nesting depth exceeds ``limit``.
    """
    stack: list[tuple[Any, int]] = [(obj, 0)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, Mapping):
            children: Any = node.values()
        elif isinstance(node, list | tuple):
            children = node
        else:
            continue
        if depth >= limit:
            raise ConfigError(source, f"tables and arrays nested deeper than {limit} levels")
        stack.extend((child, depth + 1) for child in children)


def parse_toml(text: str, source: str) -> dict[str, Any]:
    """The table of a TOML document, nesting bounded by :data:`MAX_DEPTH`.

    Raises
    ------
    ConfigError
        Field ``source``: invalid TOML, or nested too deep.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(source, f"invalid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(
            source, f"tables and arrays nested deeper than {MAX_DEPTH} levels"
        ) from None
    check_depth(data, source)
    return data


def read_toml(path: str | os.PathLike[str], source: str | None = None) -> dict[str, Any]:
    """The table of the TOML file ``path`` (:func:`read_text`, then :func:`parse_toml`)."""
    name = str(path) if source is None else source
    return parse_toml(read_text(path, name), name)


def read_json(path: str | os.PathLike[str], source: str | None = None) -> Any:
    """The value of the JSON file ``path``, nesting bounded by :data:`MAX_DEPTH`.

    Python's ``NaN`` and ``Infinity`` are read (a saved run's metrics may hold
    them); the schema of what the file holds decides where they are allowed.

    Raises
    ------
    ConfigError
        Field ``source`` (default: the path): unreadable, not UTF-8, invalid
        JSON or nested too deep.
    """
    name = str(path) if source is None else source
    text = read_text(path, name)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(name, f"invalid JSON: {exc}") from None
    except RecursionError:
        raise ConfigError(
            name, f"tables and arrays nested deeper than {MAX_DEPTH} levels"
        ) from None
    check_depth(data, name)
    return data


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp's 0600 is not what a user's files get
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Atomically write UTF-8 text."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | Path, obj: Any) -> Path:
    """Atomically write JSON (indented, keys in insertion order)."""
    return atomic_write_text(path, json.dumps(obj, indent=2) + "\n")
