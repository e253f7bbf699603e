"""A small, dependency-free HTML report writer (``urushi demo``'s report.html).

A report is a list of sections; each section holds paragraphs, tables (rows of dicts) and
figures (PNG files shown by relative path, so the report folder can be moved or zipped).
Text is HTML-escaped; numbers are formatted with a fixed number of significant digits.
"""

from __future__ import annotations

import html
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from .atomic import write_text_atomic

_STYLE = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
h1{border-bottom:2px solid #a0282a;padding-bottom:.2em} h2{margin-top:2em;color:#a0282a}
table{border-collapse:collapse;margin:1em 0;font-size:.92em} th,td{border:1px solid #ccc;padding:.3em .6em;text-align:right}
th{background:#f4eeee} td:first-child,th:first-child{text-align:left}
figure{display:inline-block;margin:.5em;vertical-align:top} figure img{max-width:520px;border:1px solid #ddd}
figcaption{font-size:.85em;color:#555;max-width:520px} .note{background:#fff6e0;border-left:4px solid #e0a000;padding:.5em 1em}
"""


def format_value(value: Any, digits: int = 4) -> str:
    """Format a table cell: floats to ``digits`` significant digits, ``None`` as an en dash."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if not math.isfinite(value):
            return str(value)
        return f"{value:.{digits}g}"
    return str(value)


@dataclass
class Section:
    """One titled part of a report."""

    title: str
    blocks: list[str] = field(default_factory=list)

    def paragraph(self, text: str, note: bool = False) -> "Section":
        """Add a paragraph (escaped); ``note=True`` renders it highlighted."""
        cls = ' class="note"' if note else ""
        self.blocks.append(f"<p{cls}>{html.escape(text)}</p>")
        return self

    def table(self, rows: Sequence[Mapping[str, Any]], columns: Iterable[str] | None = None,
              digits: int = 4) -> "Section":
        """Add a table; ``columns`` defaults to the keys of the first row."""
        rows = list(rows)
        if not rows:
            return self
        cols = list(columns) if columns is not None else list(rows[0].keys())
        head = "".join(f"<th>{html.escape(c)}</th>" for c in cols)
        body = "".join("<tr>" + "".join(f"<td>{html.escape(format_value(r.get(c), digits))}</td>" for c in cols)
                       + "</tr>" for r in rows)
        self.blocks.append(f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
        return self

    def figure(self, path: str | os.PathLike, caption: str, relative_to: str | os.PathLike) -> "Section":
        """Add a PNG figure, linked relative to the report's folder."""
        rel = os.path.relpath(Path(path), Path(relative_to)).replace(os.sep, "/")
        self.blocks.append(f'<figure><img src="{html.escape(rel)}" alt="{html.escape(caption)}">'
                           f"<figcaption>{html.escape(caption)}</figcaption></figure>")
        return self


def write_html(path: str | os.PathLike, title: str, sections: Sequence[Section], intro: str = "") -> Path:
    """Write the report atomically and return its path."""
    parts = [f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{html.escape(title)}</title>",
             f"<style>{_STYLE}</style></head><body><h1>{html.escape(title)}</h1>"]
    if intro:
        parts.append(f"<p>{html.escape(intro)}</p>")
    for section in sections:
        parts.append(f"<h2>{html.escape(section.title)}</h2>")
        parts.extend(section.blocks)
    parts.append("</body></html>\n")
    return write_text_atomic(path, "\n".join(parts))
