"""Console helpers shared by every CLI sub-command group (core: family CLIs import it, the top-level CLI mounts them).

Conventions (all commands follow them):

* ``--json`` prints one JSON document to stdout with stable keys and nothing else
  on stdout; human-readable tables go to stdout only without ``--json``.
* Progress bars and messages go to stderr (a Rich console), so they never mix
  with JSON output.
* A user error raises :class:`aquarom.errors.AquaromError`; :func:`aquarom.cli.main`
  prints it as one line ``error: ...`` and exits with status 2, no traceback.
* Angles are given in degrees and speeds in rpm at the CLI (option names end in
  ``-deg`` / ``-rpm``); everything is converted to SI before any computation.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator, Sequence
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from .jsonutil import dumps

__all__ = ["JsonFlag", "PlotOption", "SetOption", "emit_json", "print_table", "progress", "err", "out"]

#: stderr console (progress, messages, errors)
err = Console(stderr=True)
#: stdout console (human-readable tables)
out = Console()

JsonFlag = Annotated[bool, typer.Option("--json", help="Print machine-readable JSON to stdout (stable keys).")]
PlotOption = Annotated[
    str | None, typer.Option("--plot", help="Write a figure to this file (.png, .pdf, .svg).", metavar="FILE")
]
SetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        help="Override a parameter, key=value in SI units (repeatable; dotted keys for nested).",
        metavar="KEY=VALUE",
    ),
]


def emit_json(obj: Any) -> None:
    """Write ``obj`` as JSON to stdout (numpy-safe, NaN as null)."""
    sys.stdout.write(dumps(obj))
    sys.stdout.write("\n")
    sys.stdout.flush()


def print_table(title: str, columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    """A Rich table on stdout; floats shown with 4 significant digits.

    Cell text is shown literally (square brackets such as units ``[deg]`` are not markup).
    """
    from rich.markup import escape

    table = Table(title=escape(title))
    for c in columns:
        table.add_column(escape(str(c)))
    for row in rows:
        table.add_row(*[escape(f"{v:.4g}" if isinstance(v, float) else str(v)) for v in row])
    out.print(table)


@contextlib.contextmanager
def progress(description: str, total: int | None = None, *, enabled: bool = True) -> Iterator[Any]:
    """A Rich progress bar on stderr; yields ``advance(n=1, description=None)``.

    Disabled (a no-op) when ``enabled`` is False.
    """
    if not enabled:
        yield lambda n=1, description=None: None
        return
    columns = [
        TextColumn("[progress.description]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("eta"),
        TimeRemainingColumn(),
    ]
    with Progress(*columns, console=err, transient=False) as bar:
        task = bar.add_task(description, total=total)

        def advance(n: int = 1, description: str | None = None) -> None:
            kw: dict[str, Any] = {"description": description} if description else {}
            bar.update(task, advance=n, **kw)

        yield advance
