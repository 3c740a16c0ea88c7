"""``index.html`` of a batch or a sweep: one table row per recording, links to each ``report.html``.

Small and self-contained like ``report.html`` (:mod:`seawatch.reporting.html`, whose style,
escaping and cell format it reuses): no script, no external URL, every text escaped; the links
are relative (``<name>/report.html``), so the output folder can be moved or served as it is.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any
from urllib.parse import quote

from seawatch.reporting.html import _CSS, _cell, _e, _mapping_table

__all__ = ["render_fleet_index", "write_fleet_index"]


def _row(row: Mapping[str, Any], columns: Sequence[str], link_column: str) -> str:
    cells = []
    for col in columns:
        if col == link_column:
            href = row.get(col)
            cells.append(f'<td><a href="{_e(quote(str(href)))}">report</a></td>' if href else "<td>\u2013</td>")
        else:
            cells.append(_cell(row.get(col)))
    return "<tr>" + "".join(cells) + "</tr>"


def render_fleet_index(title: str, rows: Sequence[Mapping[str, Any]], totals: Mapping[str, Any], *,
                       note: str = "", link_column: str = "report") -> str:
    """The page's HTML: a header, the per-recording table (columns in order of first appearance;
    ``link_column`` holds a relative URL shown as a link) and the totals."""
    columns: list[str] = []
    for row in rows:
        columns += [k for k in row if k not in columns]
    head = "".join(f"<th>{_e(c)}</th>" for c in columns)
    body = "".join(_row(row, columns, link_column) for row in rows)
    table = f'<div class="scroll"><table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>'
    header = f'<header><h1>{_e(title)}</h1><div class="bag">{_e(note)}</div></header>'
    sections = (f"<section><h2>Recordings</h2>{table}</section>"
                f"<section><h2>Totals</h2>{_mapping_table(dict(totals))}</section>")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>{header}<main>{sections}</main>"
            "</body></html>\n")


def write_fleet_index(path: str | Path, title: str, rows: Sequence[Mapping[str, Any]],
                      totals: Mapping[str, Any], *, note: str = "", link_column: str = "report") -> Path:
    """Write :func:`render_fleet_index` to ``path`` (a temporary file renamed over it)."""
    path = Path(path)
    text = render_fleet_index(title, rows, totals, note=note, link_column=link_column)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
    return path
