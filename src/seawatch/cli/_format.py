"""The one output layer of the ``seawatch`` command, shared by every command group.

* :func:`fmt`: a number (or ``None``) as text, ``-`` for a missing value;
* :func:`table` / :func:`print_table`: a rich table from rows of dicts;
* :func:`say`: one plain line on stdout through the shared rich console;
* :func:`to_json` / :func:`print_json`: the ``--json`` output;
* :func:`progress_bar`: a rich progress bar on stderr over a count of items;
* :func:`fail`: the error path -- the message on stderr, then exit 2 (bad input or config)
  or the code given.

Heavy modules stay out of here (``seawatch --help`` imports this module); ``rich.table`` is
imported on first use.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Collection, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, NoReturn

import typer
from rich.console import Console

if TYPE_CHECKING:
    from rich.table import Table

from seawatch._jsonsafe import finite_or_none

__all__ = ["console", "fail", "finite_or_none", "fmt", "print_json", "print_table", "progress_bar", "say",
           "table", "to_json"]

console = Console()


def fmt(value: Any, spec: str = ".1f", *, missing: str | None = "-", floats_only: bool = True,
        finite: bool = False) -> str:
    """``value`` as text for a table or a report line.

    ``None`` and NaN print as ``missing`` (``missing=None``: no substitution, ``None`` prints
    as ``None``, NaN as ``format`` writes it), and so do infinities with ``finite=True``.
    Floats print with ``spec``, other values with ``str``; with ``floats_only=False`` every
    value that is not missing goes through ``format(value, spec)`` (an int 3 prints ``3.000``
    with ``.3f``).
    """
    if missing is not None and (value is None or (isinstance(value, float) and (
            math.isnan(value) or (finite and math.isinf(value))))):
        return missing
    if isinstance(value, float) or not floats_only:
        return format(value, spec)
    return str(value)


def table(rows: Iterable[Mapping[str, Any]], columns: Sequence[str] | None = None, *,
          title: str | None = None, right: Collection[str] = (),
          footer: Iterable[Mapping[str, Any]] = (), spec: str = ".1f",
          missing: str | None = "-") -> Table:
    """A rich table of ``rows`` (one dict per row, keyed by column header).

    ``columns``: the headers in order (default: the keys of the rows, first seen first); a key
    a row lacks is an empty cell. ``right``: the right-justified columns. ``footer``: rows after
    a section line (none: no line). Strings go in as they are (rich markup included), other
    values through :func:`fmt` with ``spec`` and ``missing``.
    """
    from rich.table import Table

    rows, footer = list(rows), list(footer)
    if columns is None:
        columns = list(dict.fromkeys(key for row in rows + footer for key in row))
    out = Table(title=title)
    for col in columns:
        out.add_column(col, justify="right" if col in right else "left")

    def cells(row: Mapping[str, Any]) -> list[str]:
        return [v if isinstance(v := row.get(col, ""), str) else fmt(v, spec, missing=missing)
                for col in columns]

    for row in rows:
        out.add_row(*cells(row))
    if footer:
        out.add_section()
        for row in footer:
            out.add_row(*cells(row))
    return out


def print_table(rows: Iterable[Mapping[str, Any]], columns: Sequence[str] | None = None,
                **kwargs: Any) -> None:
    """:func:`table` printed on the shared console."""
    console.print(table(rows, columns, **kwargs))


def say(text: str) -> None:
    """One line on stdout through the shared console: rich markup, no automatic highlighting."""
    console.print(text, highlight=False)


def to_json(data: Any, *, indent: int | None = None, default: Callable[[Any], Any] | None = None,
            clean: bool = False) -> str:
    """``data`` as JSON text (``clean``: non-finite floats as ``null``, see :func:`finite_or_none`)."""
    return json.dumps(finite_or_none(data) if clean else data, indent=indent, default=default)


def print_json(data: Any, **kwargs: Any) -> None:
    """The ``--json`` output: :func:`to_json` of ``data`` and a newline on stdout."""
    typer.echo(to_json(data, **kwargs))


def _no_progress(text: str = "") -> None:
    """The ``advance`` of a progress bar that is not shown."""


@contextmanager
def progress_bar(total: int, description: str, enabled: bool = True) -> Iterator[Callable[[str], None]]:
    """A rich bar on stderr over ``total`` items; yields ``advance(text)``, which counts one item
    and shows ``text`` (the last item done) beside the bar. ``enabled=False``: nothing shown."""
    if not enabled:
        yield _no_progress
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), TextColumn("{task.fields[last]}"), console=Console(stderr=True)) as bar:
        task = bar.add_task(description, total=total, last="")

        def advance(text: str = "") -> None:
            bar.update(task, advance=1, last=text)

        yield advance


def fail(message: str, code: int = 2) -> NoReturn:
    """Print ``message`` on stderr as it is (no rich wrapping: field paths stay on one line) and
    exit with ``code``: 2 for invalid input or config (the default), 1 for a run that found
    nothing to do."""
    typer.echo(message, err=True)
    raise typer.Exit(code) from None
