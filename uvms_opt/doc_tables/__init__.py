"""Tables of docs/ generated from docs/data: marked blocks, named generators, a check.

``python analysis/doc_tables.py`` rewrites every ``<!-- generated: NAME
ARGS -->`` … ``<!-- end -->`` block of README.md and docs/*.md from its
data; ``--check`` lists the blocks that differ and exits 1
(tests/test_doc_tables.py runs the check).
"""

from .blocks import Block, find_blocks, render, rewrite
from .registry import GENERATORS, check, doc_files, update

__all__ = [
    "GENERATORS",
    "Block",
    "check",
    "doc_files",
    "find_blocks",
    "render",
    "rewrite",
    "update",
]
