"""The one output layer of the ``seawatch`` command, shared by every command group.

* :func:`fmt`: a number (or ``None``) as text, ``-`` for a missing value;
* :func:`table` / :func:`print_table`: a rich table from rows of dicts;
* :func:`say`: one plain line on stdout through the shared rich console;
* :func:`to_json` / :func:`print_json`: JSON text, and the ``--json`` document;
* :func:`progress_bar`: a rich progress bar on stderr over a count of items;
* :func:`fail`: the error path -- the message on stderr, then exit 2 (bad input or config)
  or the code given;
* :class:`JsonAwareGroup` / :func:`json_mode`: the ``--json`` contract of every command.

``--json``: every command that produces a result takes the flag (``JSON_OPTION``); with it,
stdout holds exactly one JSON document. :class:`JsonAwareGroup` (the root group of the app)
runs each command that has the flag inside :func:`json_mode`, so no command has to remember
it: stdout is sent to stderr for the command's duration (Python's ``sys.stdout``, and file
descriptor 1 when it is a real one, so that child processes and C libraries follow), rich
tables, progress bars, warnings and log lines included; :func:`print_json` then holds the
one document, written on the real stdout when the command ends, non-finite floats as
``null``. An error (:func:`fail`, a bad parameter, an exception) becomes the document
``{"error": MESSAGE, "exit_code": CODE}`` when no result was printed, the human message on
stderr as without ``--json``.

Heavy modules stay out of here (``seawatch --help`` imports this module); ``rich.table`` is
imported on first use.
"""

from __future__ import annotations

import functools
import json
import math
import os
import sys
from collections.abc import Callable, Collection, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager, redirect_stdout
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, NoReturn

import typer
from rich.console import Console
from typer.core import TyperGroup

if TYPE_CHECKING:
    from rich.table import Table

from seawatch._jsonsafe import finite_or_none

__all__ = ["JSON_OPTION", "JsonAwareGroup", "console", "fail", "finite_or_none", "fmt", "json_mode", "print_json",
           "print_table", "progress_bar", "say", "table", "to_json"]

JSON_OPTION = typer.Option(False, "--json", help="print one JSON document on stdout (the keys: see the "
                           "command's help), everything else on stderr")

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


def _plain(value: Any) -> Any:
    """``value`` with NumPy arrays and scalars, paths, tuples and sets as plain JSON types."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple | set | frozenset):
        return [_plain(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    if hasattr(value, "tolist") and not isinstance(value, str | bytes):  # NumPy, without importing it
        return _plain(value.tolist())
    return value


class _JsonDocument:
    """The one document of a command run with ``--json``; a second one is a bug of the command."""

    def __init__(self) -> None:
        self.data: Any = None
        self.set = False

    def put(self, data: Any) -> None:
        if self.set:
            raise RuntimeError("--json: a command printed a second JSON document; it prints one")
        self.data, self.set = data, True


_document: _JsonDocument | None = None  # set while a command runs under --json


def print_json(data: Any, **kwargs: Any) -> None:
    """The result as JSON: with ``--json``, the command's one document (written on stdout when
    the command ends, non-finite floats as ``null``, NumPy values as plain numbers); otherwise
    :func:`to_json` of ``data`` (``kwargs``) and a newline on stdout now."""
    if _document is not None:
        _document.put(data)
    else:
        typer.echo(to_json(data, **kwargs))


def _error_document(message: str, code: int) -> None:
    """``{"error": ..., "exit_code": ...}`` as the document, unless the result was printed."""
    if _document is not None and not _document.set:
        _document.put({"error": message, "exit_code": code})


@contextmanager
def _stdout_to_stderr(real: IO[str]) -> Iterator[None]:
    """Send stdout (``real``) to stderr: ``sys.stdout`` and, where ``real`` is a real file, its
    descriptor."""
    real.flush()
    try:
        fd, err_fd = real.fileno(), sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):  # a captured stream (tests) has no descriptor
        fd = err_fd = -1
    saved = os.dup(fd) if fd >= 0 else -1
    if saved >= 0:
        os.dup2(err_fd, fd)
    try:
        with redirect_stdout(sys.stderr):
            yield
    finally:
        sys.stderr.flush()
        real.flush()  # what a stale reference to stdout wrote goes to stderr too
        if saved >= 0:
            os.dup2(saved, fd)
            os.close(saved)


@contextmanager
def json_mode(enabled: bool) -> Iterator[None]:
    """Run a command under ``--json`` (module docstring); ``enabled=False``: as it is."""
    global _document
    if not enabled or _document is not None:
        yield
        return
    document = _document = _JsonDocument()
    real = sys.stdout
    try:
        with _stdout_to_stderr(real):
            try:
                yield
            except typer.Exit as exc:
                if exc.exit_code:
                    _error_document(f"exit status {exc.exit_code}", exc.exit_code)
                raise
            except typer.TyperException as exc:  # a bad parameter, a usage error
                _error_document(exc.format_message(), exc.exit_code)
                raise
            except Exception as exc:  # the traceback goes to stderr as it would without --json
                _error_document(f"{type(exc).__name__}: {exc}", 1)
                raise
    finally:
        _document = None
        if document.set:
            real.write(json.dumps(finite_or_none(_plain(document.data)), allow_nan=False) + "\n")
            real.flush()


def _json_param(command: Any) -> str | None:
    """The name of ``command``'s ``--json`` flag, ``None`` without one."""
    return next((p.name for p in command.params if "--json" in getattr(p, "opts", ())), None)


def _with_json_mode(command: Any) -> None:
    """Wrap ``command``'s callback (and those of a group's commands) in :func:`json_mode`."""
    if isinstance(command, TyperGroup):
        for sub in command.commands.values():
            _with_json_mode(sub)
        return
    name, callback = _json_param(command), command.callback
    if name is None or callback is None or getattr(callback, "_json_mode", False):
        return

    @functools.wraps(callback)
    def run(*args: Any, **kwargs: Any) -> Any:
        with json_mode(bool(kwargs.get(name))):
            return callback(*args, **kwargs)

    run._json_mode = True  # type: ignore[attr-defined]
    command.callback = run


class JsonAwareGroup(TyperGroup):
    """The root group: every command below it with a ``--json`` flag runs in :func:`json_mode`."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        _with_json_mode(self)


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
    nothing to do. With ``--json`` the message is also the error document."""
    typer.echo(message, err=True)
    _error_document(message, code)
    raise typer.Exit(code) from None
