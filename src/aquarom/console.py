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
import os
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from .errors import ParameterError
from .jsonutil import dumps

__all__ = [
    "JsonFlag",
    "PlotOption",
    "SetOption",
    "PLOT_SUFFIXES",
    "TABLE_SUFFIXES",
    "VIDEO_SUFFIXES",
    "check_output",
    "output_option",
    "video_suffixes",
    "emit_json",
    "print_table",
    "progress",
    "err",
    "out",
    "SWEEP_SUFFIXES",
    "SweepOutOption",
    "SweepStoreOption",
    "SchedulerOption",
    "MaxMemoryOption",
    "OverwriteOption",
    "KeepStoreOption",
    "check_sweep_store",
]

#: stderr console (progress, messages, errors)
err = Console(stderr=True, soft_wrap=True)  # a message is one line (the terminal wraps it), never cut into several
#: stdout console (human-readable tables)
out = Console()

JsonFlag = Annotated[bool, typer.Option("--json", help="Print machine-readable JSON to stdout (stable keys).")]

# -- output paths: one policy for every command ------------------------------------------------

#: figure formats every ``--plot`` writes (matplotlib, no extra dependency)
PLOT_SUFFIXES = (".png", ".pdf", ".svg")
#: tables (pandas): CSV always, Parquet with pyarrow
TABLE_SUFFIXES = (".csv", ".parquet", ".pq")
#: animations: GIF (Pillow) always; these need ffmpeg on PATH
VIDEO_SUFFIXES = (".mp4", ".webm", ".mkv", ".mov", ".avi")


def video_suffixes() -> tuple[str, ...]:
    """The animation formats that can be written here: ``.gif``, plus the ffmpeg ones if ffmpeg is installed."""
    return (".gif", *VIDEO_SUFFIXES) if shutil.which("ffmpeg") else (".gif",)


def _show(path: Path | str) -> str:
    return f"'{path}'"


def _probe_writable(directory: Path) -> str | None:
    """None if a file can be created in ``directory``, else why not (a real probe: os.access says yes to root)."""
    if not os.access(directory, os.W_OK | os.X_OK):
        return "permission denied"
    try:
        before = directory.stat()
        fd, name = tempfile.mkstemp(prefix=".aquarom-write-probe.", dir=directory)
    except OSError as exc:
        return f"a file cannot be created there: {(exc.strerror or type(exc).__name__).lower()}"
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(name)
        # the probe leaves no trace: the directory's times are put back (a refused command changes nothing)
        os.utime(directory, ns=(before.st_atime_ns, before.st_mtime_ns))
    return None


def check_output(
    value: str | Path,
    *,
    option: str,
    suffixes: Sequence[str] | Callable[[], Sequence[str]] | None = None,
    kind: str = "file",
    directory_suffixes: Sequence[str] = (),
) -> Path:
    """Check an output path before any computation; return it as a :class:`~pathlib.Path`.

    The policy every command follows (``option`` is the flag named in the error):

    * ``kind="file"``: the parent directory must exist (it is never created), be a directory and be
      writable (a real probe, so paths under ``/proc`` or on a read-only mount fail even for root);
      an existing directory at the path is refused, except for ``directory_suffixes`` (e.g. ``.zarr``,
      a store that is a directory); an existing file must be writable.
    * ``kind="dir"``: an output directory; it may exist (then it must be a writable directory) or be
      created as the leaf of an existing, writable parent directory.
    * ``suffixes``: the extensions the command can write (case-insensitive), or a function giving
      them (e.g. :func:`video_suffixes`, which depends on ffmpeg being installed); None for any name.

    Raises :class:`~aquarom.errors.ParameterError` naming the option, its value and what is valid.
    """
    text = str(value)
    if not text.strip():
        raise ParameterError(f"{option} is empty: give a file name")
    p = Path(text).expanduser()
    if suffixes is not None:
        valid = tuple(s.lower() for s in (suffixes() if callable(suffixes) else suffixes))
        if p.suffix.lower() not in valid:
            got = f"extension {p.suffix!r}" if p.suffix else "no extension"
            extra = ""
            if set(VIDEO_SUFFIXES) & {p.suffix.lower()} and not shutil.which("ffmpeg"):
                extra = f" ({p.suffix} needs ffmpeg, which is not installed)"
            raise ParameterError(f"{option} {_show(p)} has {got}{extra}; valid: {', '.join(valid)}")
    parent = p.parent
    if kind == "dir":
        if p.exists():
            if not p.is_dir():
                raise ParameterError(f"{option} {_show(p)} is an existing file; valid: a directory")
            why = _probe_writable(p)
            if why:
                raise ParameterError(f"{option} {_show(p)}: cannot write in this directory ({why})")
            return p
    elif p.is_dir() and p.suffix.lower() not in {s.lower() for s in directory_suffixes}:
        raise ParameterError(f"{option} {_show(p)} is an existing directory; valid: a file name")
    if not parent.exists():
        # never create parent directories: a typo must not leave a tree behind
        raise ParameterError(
            f"{option} {_show(p)}: the directory {_show(parent)} does not exist; valid: a path in an existing directory"
        )
    if not parent.is_dir():
        raise ParameterError(f"{option} {_show(p)}: {_show(parent)} is not a directory")
    why = _probe_writable(parent)
    if why:
        raise ParameterError(f"{option} {_show(p)}: cannot write in the directory {_show(parent)} ({why})")
    if p.is_file() and not os.access(p, os.W_OK):
        raise ParameterError(f"{option} {_show(p)}: the existing file is not writable")
    return p


def _option_name(param: Any) -> str:
    opts = [o for o in getattr(param, "opts", ()) if o.startswith("--")] or list(getattr(param, "opts", ()))
    return max(opts, key=len) if opts else str(getattr(param, "name", "?")).upper()


def output_option(
    *decls: str,
    help: str,
    suffixes: Sequence[str] | Callable[[], Sequence[str]] | None = None,
    kind: str = "file",
    directory_suffixes: Sequence[str] = (),
    template: dict[str, str] | None = None,
    metavar: str | None = None,
    **kw: Any,
) -> Any:
    """A ``typer.Option`` for an output path, checked by :func:`check_output` while the command line is parsed.

    So a bad output path fails before any computation, with one ``error:`` line. ``template``: the value
    is a ``str.format`` pattern (e.g. ``{"seed": "0"}`` for ``log-{seed}.csv``), checked as formatted.
    """

    def callback(ctx: Any, param: Any, value: Any) -> Any:
        if value is None or getattr(ctx, "resilient_parsing", False):
            return value
        name = _option_name(param)
        for v in value if isinstance(value, (list, tuple)) else [value]:
            text = str(v)
            if template:
                try:
                    text = text.format(**template)
                except (KeyError, IndexError, ValueError):
                    raise ParameterError(
                        f"{name} {_show(v)}: braces may only hold {', '.join('{' + k + '}' for k in template)}"
                    ) from None
            try:
                check_output(text, option=name, suffixes=suffixes, kind=kind, directory_suffixes=directory_suffixes)
            except ParameterError as exc:  # show what the user typed, not the formatted pattern
                raise ParameterError(str(exc).replace(_show(text), _show(v), 1)) from None
        return value

    # what the tests of the command tree read (typer's callback wrapper copies __dict__)
    callback.aquarom_output = {  # type: ignore[attr-defined]
        "suffixes": suffixes,
        "kind": kind,
        "directory_suffixes": tuple(directory_suffixes),
        "template": dict(template or {}),
    }
    return typer.Option(
        *decls, help=help, callback=callback, metavar=metavar or ("DIR" if kind == "dir" else "FILE"), **kw
    )


PlotOption = Annotated[
    str | None, output_option("--plot", help="Write a figure to this file (.png, .pdf, .svg).", suffixes=PLOT_SUFFIXES)
]
SetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        help="Override a parameter, key=value in SI units (repeatable; dotted keys for nested).",
        metavar="KEY=VALUE",
    ),
]


# -- the durable sweep's options: one declaration for every family's ``sweep`` command ------------

#: what a sweep's ``--out`` writes: NetCDF, or a Zarr directory
SWEEP_SUFFIXES = (".nc", ".zarr")
SweepOutOption = Annotated[
    Path,
    output_option(
        "--out", help="Result file: .nc (NetCDF) or .zarr.", suffixes=SWEEP_SUFFIXES, directory_suffixes=(".zarr",)
    ),
]
SweepStoreOption = Annotated[
    Path | None,
    output_option("--store", help="Chunk directory for resuming (default OUT.parts; created).", kind="dir"),
]
SchedulerOption = Annotated[str | None, typer.Option("--scheduler", help="Dask scheduler address tcp://host:port.")]
MaxMemoryOption = Annotated[
    str | None, typer.Option("--max-memory", help="Refuse grids whose result needs more (e.g. 2G).")
]
OverwriteOption = Annotated[bool, typer.Option("--overwrite", help="Replace OUT if it exists.")]
KeepStoreOption = Annotated[bool, typer.Option("--keep-store", help="Keep the chunk directory after success.")]


def check_sweep_store(store: Path) -> Path:
    """Refuse a ``--store`` that cannot be a sweep's chunk store, before the sweep starts (and its progress bar).

    Parameters
    ----------
    store:
        The chunk directory (it may not exist yet).

    Raises
    ------
    ForeignFileError
        ``store`` is a file (or anything but a directory).
    StoreError
        ``store`` is a non-empty directory without a sweep manifest.
    """
    from .dataio import describe_file
    from .errors import ForeignFileError, StoreError

    if store.exists() and not store.is_dir():
        raise ForeignFileError(
            f"--store {store} is {describe_file(store)}, not a sweep chunk store (a directory); choose another --store path"
        )
    if store.is_dir() and any(store.iterdir()) and not (store / "manifest.json").exists():
        raise StoreError(f"--store {store} exists, is not empty and is not a sweep store; choose another directory")
    return store


def emit_json(obj: Any) -> None:
    """Write ``obj`` as JSON to stdout (numpy-safe, NaN as null)."""
    sys.stdout.write(dumps(obj))
    sys.stdout.write("\n")
    sys.stdout.flush()


def _cell(v: Any) -> str:
    """A table cell as a person reads it: 4 significant digits, a range as 'a to b', no Python reprs."""
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, tuple) and len(v) == 2 and all(isinstance(x, (int, float)) for x in v):
        return f"{_cell(v[0])} to {_cell(v[1])}"
    if isinstance(v, (list, tuple)):
        return ", ".join(_cell(x) for x in v)
    if isinstance(v, dict):
        return ", ".join(f"{k} {_cell(x)}" for k, x in v.items())
    try:  # numpy scalars
        import numbers

        if isinstance(v, numbers.Real) and not isinstance(v, numbers.Integral):
            return f"{float(v):.4g}"
    except Exception:  # pragma: no cover
        pass
    return str(v)


def print_table(
    title: str, columns: Sequence[str], rows: Sequence[Sequence[Any]], *, keep: Sequence[int] = (0,)
) -> None:
    """A Rich table on stdout; floats shown with 4 significant digits.

    Cell text is shown literally (square brackets such as units ``[deg]`` are not markup). Nothing
    is ever cut with an ellipsis: on a narrow terminal long cells fold onto the next line, and the
    ``keep`` columns (indices [-]; default the first, which holds the names a user types: presets, gaits,
    parameters) are never folded or cut at all.
    """
    from rich.markup import escape

    cells = [[_cell(v) for v in row] for row in rows]
    table = Table(title=escape(title))
    for i, c in enumerate(columns):
        col = [r[i] for r in cells if i < len(r)]
        if i in keep:  # a name: whole, on one line
            table.add_column(escape(str(c)), no_wrap=True, overflow="ignore", min_width=max(map(len, col), default=1))
        else:  # wrap at spaces, but never split a word (a number, a unit)
            words = [w for v in col for w in v.split()]
            table.add_column(escape(str(c)), overflow="fold", min_width=max(map(len, words), default=1))
    for row in cells:
        table.add_row(*[escape(v) for v in row])
    out.print(table, crop=False)


@contextlib.contextmanager
def progress(description: str, total: int | None = None, *, enabled: bool = True) -> Iterator[Any]:
    """A Rich progress bar on stderr; yields ``advance(n=1, description=None)``.

    ``total`` is the number of steps [-] (``None``: unknown, an indeterminate bar). Disabled (a no-op)
    when ``enabled`` is False.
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
