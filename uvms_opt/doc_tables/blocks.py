"""Generated blocks in Markdown: find, render and compare them with the file.

A block is the text between a marker line and an end line::

    <!-- generated: NAME key=value key=value -->
    | the | table |
    <!-- end -->

``NAME`` is a generator of :data:`~.registry.GENERATORS`; the ``key=value``
arguments (shell-quoted values allowed) are passed to it as strings. A
generator reads its docs/data file(s) and returns the block's text. The
command ``python analysis/doc_tables.py`` rewrites every block of docs/*.md;
``--check`` reports the blocks that differ (tests/test_doc_tables.py).
"""

from __future__ import annotations

import re
import shlex
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from ..exceptions import ParameterError

__all__ = ["Block", "find_blocks", "render", "rewrite"]

_OPEN = re.compile(r"^<!-- generated: (?P<spec>.*?) -->\s*$")
_END = re.compile(r"^<!-- end -->\s*$")

Generator = Callable[..., str]


@dataclass(frozen=True)
class Block:
    """One generated block of a Markdown file.

    Attributes
    ----------
    path
        The Markdown file.
    line
        1-based line number of the marker.
    name
        The generator's name.
    args
        Its arguments (strings).
    start, stop
        Character offsets of the block's text (after the marker line, before the end line).
    text
        The text now in the file between the two lines.
    """

    path: Path
    line: int
    name: str
    args: Mapping[str, str]
    start: int
    stop: int
    text: str

    @property
    def where(self) -> str:
        """``file:line NAME`` for messages."""
        return f"{self.path}:{self.line} {self.name}"


def _parse_spec(spec: str, where: str) -> tuple[str, dict[str, str]]:
    try:
        words = shlex.split(spec)
    except ValueError as exc:
        raise ParameterError("marker", f"{where}: {exc}") from None
    if not words:
        raise ParameterError("marker", f"{where}: expected a generator name")
    args: dict[str, str] = {}
    for w in words[1:]:
        key, eq, value = w.partition("=")
        if not eq or not key:
            raise ParameterError("marker", f"{where}: expected key=value, got {w!r}")
        args[key] = value
    return words[0], args


def find_blocks(path: Path, text: str | None = None) -> list[Block]:
    """The generated blocks of the Markdown file ``path`` (or of ``text``), in order.

    Raises
    ------
    ParameterError
        Field ``marker``: a marker without its end line, an end line without
        a marker, or malformed arguments (file and line in the message).
    """
    if text is None:
        text = path.read_text(encoding="utf-8")
    blocks: list[Block] = []
    pos = 0
    open_: tuple[int, str, dict[str, str], int] | None = None
    for number, line in enumerate(text.splitlines(keepends=True), start=1):
        if (m := _OPEN.match(line)) is not None:
            if open_ is not None:
                raise ParameterError(
                    "marker", f"{path}:{open_[0]}: no '<!-- end -->' before line {number}"
                )
            name, args = _parse_spec(m["spec"], f"{path}:{number}")
            open_ = (number, name, args, pos + len(line))
        elif _END.match(line):
            if open_ is None:
                raise ParameterError("marker", f"{path}:{number}: '<!-- end -->' without a marker")
            first, name, args, start = open_
            blocks.append(Block(path, first, name, args, start, pos, text[start:pos]))
            open_ = None
        pos += len(line)
    if open_ is not None:
        raise ParameterError("marker", f"{path}:{open_[0]}: no '<!-- end -->' after the marker")
    return blocks


def render(block: Block, generators: Mapping[str, Generator], root: Path) -> str:
    """The text ``block`` should hold: its generator's output, ending in a newline.

    ``root`` is the repository (the generators' paths are relative to it).
    """
    gen = generators.get(block.name)
    if gen is None:
        raise ParameterError(
            "marker", f"{block.where}: unknown generator; known: {', '.join(sorted(generators))}"
        )
    try:
        out = gen(root, **block.args)
    except TypeError as exc:
        raise ParameterError("marker", f"{block.where}: {exc}") from None
    except ParameterError as exc:
        raise ParameterError(exc.field, f"{block.where}: {exc.message}") from None
    return out.rstrip("\n") + "\n"


def rewrite(path: Path, generators: Mapping[str, Generator], root: Path) -> tuple[str, list[Block]]:
    """The file's text with every block rendered, and the blocks that differed."""
    text = path.read_text(encoding="utf-8")
    out, last, stale = [], 0, []
    for b in find_blocks(path, text):
        new = render(b, generators, root)
        if new != b.text:
            stale.append(b)
        out += [text[last : b.start], new]
        last = b.stop
    out.append(text[last:])
    return "".join(out), stale
