"""A document of sections, paragraphs, tables and figures, rendered to Markdown and HTML.

The stability and bandwidth report (:mod:`.report`) is written once into a
:class:`Document` and rendered twice: Markdown with the figures as files,
and a self-contained HTML page with the PNGs embedded as base64.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["Document", "format_cell", "json_float"]


class Document:
    """Sections of paragraphs, tables and figures, rendered to Markdown and HTML.

    Parameters
    ----------
    title
        The document's title (its ``#`` heading and the HTML title).
    """

    def __init__(self, title: str) -> None:
        self.title = title
        self.parts: list[tuple[str, Any]] = []

    def h(self, text: str) -> None:
        """Open a section headed ``text``."""
        self.parts.append(("h", text))

    def p(self, text: str) -> None:
        """A paragraph."""
        self.parts.append(("p", text))

    def table(self, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
        """A table; floats as by :func:`format_cell`."""
        self.parts.append(("t", (list(header), [[format_cell(c) for c in r] for r in rows])))

    def fig(self, name: str, caption: str) -> None:
        """A figure: the PNG file ``name`` with its caption."""
        self.parts.append(("f", (name, caption)))

    def keep_figures(self, names: Sequence[str]) -> None:
        """Drop the figures not in ``names`` (those that were not drawn)."""
        self.parts = [p for p in self.parts if p[0] != "f" or p[1][0] in names]

    def markdown(self) -> str:
        """The document as Markdown, the figures referenced as files."""
        out = [f"# {self.title}", ""]
        for kind, v in self.parts:
            if kind == "h":
                out += [f"## {v}", ""]
            elif kind == "p":
                out += [v, ""]
            elif kind == "t":
                header, rows = v
                out.append("| " + " | ".join(header) + " |")
                out.append("|" + "---|" * len(header))
                out += ["| " + " | ".join(r) + " |" for r in rows]
                out.append("")
            else:
                name, cap = v
                out += [f"![{cap}]({name})", "", f"*{cap}*", ""]
        return "\n".join(out)

    def html(self, images: dict[str, bytes]) -> str:
        """The document as a self-contained HTML page, ``images`` (PNG bytes by name) inlined."""
        e = html.escape
        out = [
            "<!DOCTYPE html>",
            '<html lang="en">',
            "<head>",
            '<meta charset="utf-8">',
            f"<title>{e(self.title)}</title>",
            "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.4}"
            "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;"
            "padding:2px 6px;text-align:right}th{background:#eee}img{max-width:100%}"
            "figure{margin:1em 0}figcaption{font-style:italic}</style>",
            "</head>",
            "<body>",
            f"<h1>{e(self.title)}</h1>",
        ]
        for kind, v in self.parts:
            if kind == "h":
                out.append(f"<h2>{e(v)}</h2>")
            elif kind == "p":
                out.append(f"<p>{e(v)}</p>")
            elif kind == "t":
                header, rows = v
                out.append("<table><tr>" + "".join(f"<th>{e(c)}</th>" for c in header) + "</tr>")
                out += ["<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in rows]
                out.append("</table>")
            else:
                name, cap = v
                b64 = base64.b64encode(images[name]).decode("ascii")
                out.append(
                    f'<figure><img alt="{e(cap)}" src="data:image/png;base64,{b64}">'
                    f"<figcaption>{e(cap)} ({e(name)})</figcaption></figure>"
                )
        out += ["</body>", "</html>", ""]
        return "\n".join(out)


def format_cell(v: Any) -> str:
    """A table cell: floats to 4 significant digits, inf as "inf", nan as "–"."""
    if isinstance(v, float | np.floating):
        x = float(v)
        if math.isinf(x):
            return "inf"
        if math.isnan(x):
            return "–"
        return f"{x:.4g}"
    return str(v)


def json_float(x: float) -> float | None:
    """A JSON-ready float (None for nan, a large number kept as is, inf as None)."""
    x = float(x)
    return x if math.isfinite(x) else None
