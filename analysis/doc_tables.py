"""Rewrite the generated tables of README.md and docs/*.md from docs/data.

    python analysis/doc_tables.py            # rewrite every stale block
    python analysis/doc_tables.py --check    # list the stale blocks, exit 1 if any

A block is ``<!-- generated: NAME key=value ... -->`` … ``<!-- end -->``;
NAME is a generator of ``uvms_opt.doc_tables.GENERATORS`` (``--list``).
tests/test_doc_tables.py fails when a block differs from its data.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uvms_opt.doc_tables import GENERATORS, check, update
from uvms_opt.exceptions import UvmsError

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    """The command; exit status 0, 1 (``--check``: stale blocks) or 2 (bad marker or data)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only list the stale blocks")
    ap.add_argument("--list", action="store_true", help="list the generators")
    ap.add_argument("--root", type=Path, default=ROOT, help="the repository (default: this one)")
    args = ap.parse_args(argv)
    if args.list:
        for name, fn in sorted(GENERATORS.items()):
            print(f"{name}: {(fn.__doc__ or '').strip().splitlines()[0]}")
        return 0
    try:
        blocks = check(args.root) if args.check else update(args.root)
    except UvmsError as exc:
        print(f"doc_tables: {exc}", file=sys.stderr)
        return 2
    verb = "differs from its data" if args.check else "rewritten"
    for b in blocks:
        print(f"{b.path.relative_to(args.root)}:{b.line} {b.name}: {verb}")
    return 1 if args.check and blocks else 0


if __name__ == "__main__":
    sys.exit(main())
