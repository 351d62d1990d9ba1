"""Loading logs and recordings (CSV or Parquet) against a documented schema.

A :class:`TableSchema` lists the columns a file must (or may) have, their units
and valid ranges. :meth:`TableSchema.load` reads a ``.csv`` (``#`` comment lines
allowed) or ``.parquet`` file and checks it before anything is computed: missing
columns, duplicated columns, non-numeric or NaN values, values out of range and a
time column that does not strictly increase are reported as :class:`~aquarom.errors.DataFormatError`
naming the file, the column and the first offending row.

Each family defines its own schema (``aquarom.aqua.LOG_SCHEMA`` for IMU logs,
for example) and :meth:`TableSchema.markdown` renders it as Markdown (the docs build their tables from the schema itself).
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np

from .errors import DataFormatError

if TYPE_CHECKING:  # pragma: no cover - annotations only; pandas is imported when a table is read
    import pandas as pd

__all__ = ["Column", "TableSchema", "read_table", "atomic_path", "describe_file", "file_mode"]


@dataclass(frozen=True)
class Column:
    """One column of a table schema.

    Attributes
    ----------
    name: canonical column name (units in the name, e.g. ``angle_deg``).
    unit: unit of the values.
    description: what the column holds.
    required: whether the file must have it.
    ge, le: inclusive bounds on the values (``None``: unbounded).
    allow_nan: whether missing values (NaN / empty cells) are allowed (dropouts).
    aliases: other names accepted for the column (e.g. Vicon-style headers).
    """

    name: str
    unit: str
    description: str
    required: bool = True
    ge: float | None = None
    le: float | None = None
    allow_nan: bool = False
    aliases: tuple[str, ...] = ()


@dataclass(frozen=True)
class TableSchema:
    """A documented table layout.

    Attributes
    ----------
    name: what the table is, used in messages ("AQUA IMU log").
    columns: the columns.
    time_column: name of the time column, which must strictly increase (``None``: no check).
    min_rows: the least number of rows accepted.
    """

    name: str
    columns: tuple[Column, ...]
    time_column: str | None = "time_s"
    min_rows: int = 2
    notes: tuple[str, ...] = field(default=())

    def column(self, name: str) -> Column:
        """The column called ``name`` (``KeyError`` if the schema has none)."""
        for c in self.columns:
            if c.name == name:
                return c
        raise KeyError(name)

    def load(self, path: str | Path) -> pd.DataFrame:
        """Read and validate a CSV or Parquet file; returns a :class:`pandas.DataFrame`.

        The frame has the canonical column names (aliases renamed), float dtype,
        and ``df.attrs["source"]`` set to the path.
        """
        df = read_table(path, what=f"a {self.name}")
        return self.validate(df, source=str(path))

    def validate(self, df: pd.DataFrame, source: str = "<table>") -> pd.DataFrame:
        """Validate a DataFrame against the schema (see :meth:`load`)."""
        import pandas as pd

        df = df.copy()
        df.columns = [str(c).strip() for c in df.columns]
        self._check_duplicates([str(c) for c in df.columns], source)
        rename: dict[str, str] = {}
        for c in self.columns:
            if c.name in df.columns:
                continue
            for a in c.aliases:
                if a in df.columns:
                    rename[a] = c.name
                    break
        df = df.rename(columns=rename)
        missing = [c.name for c in self.columns if c.required and c.name not in df.columns]
        if missing:
            raise DataFormatError(
                f"{source}: {self.name} is missing column(s) {', '.join(repr(m) for m in missing)}; "
                f"required: {', '.join(c.name for c in self.columns if c.required)}; "
                f"found: {', '.join(map(str, df.columns)) or '(none)'}"
            )
        if len(df) < self.min_rows:
            raise DataFormatError(f"{source}: {self.name} has {len(df)} rows, needs at least {self.min_rows}")
        for c in self.columns:
            if c.name not in df.columns:
                continue
            col = cast("pd.Series", pd.to_numeric(df[c.name], errors="coerce"))  # a column in, a column out
            bad_text = col.isna() & df[c.name].notna()
            if bad_text.any():
                row = int(np.nonzero(bad_text.to_numpy())[0][0])
                raise DataFormatError(
                    f"{source}: column {c.name!r} has a non-numeric value {df[c.name].iloc[row]!r} at row {row + 1}"
                )
            values = col.to_numpy(dtype=float)
            nan = ~np.isfinite(values)
            if nan.any() and not c.allow_nan:
                rows = np.nonzero(nan)[0]
                raise DataFormatError(
                    f"{source}: column {c.name!r} has {rows.size} NaN/inf value(s), first at row {rows[0] + 1}"
                )
            finite = values[~nan]
            if c.ge is not None and finite.size and finite.min() < c.ge:
                row = int(np.nonzero(values < c.ge)[0][0])
                raise DataFormatError(
                    f"{source}: column {c.name!r} value {values[row]:g} {c.unit} at row {row + 1} "
                    f"is below the valid range [{_f(c.ge)}, {_f(c.le)}]"
                )
            if c.le is not None and finite.size and finite.max() > c.le:
                row = int(np.nonzero(values > c.le)[0][0])
                raise DataFormatError(
                    f"{source}: column {c.name!r} value {values[row]:g} {c.unit} at row {row + 1} "
                    f"is above the valid range [{_f(c.ge)}, {_f(c.le)}]"
                )
            df[c.name] = values
        if self.time_column is not None:
            t = df[self.time_column].to_numpy(dtype=float)
            dt = np.diff(t)
            if np.any(dt <= 0):
                row = int(np.nonzero(dt <= 0)[0][0]) + 1
                raise DataFormatError(
                    f"{source}: column {self.time_column!r} is not strictly increasing at row {row + 1} "
                    f"({t[row]:g} s after {t[row - 1]:g} s)"
                )
        keep = [c.name for c in self.columns if c.name in df.columns]
        out = cast("pd.DataFrame", df[keep]).reset_index(drop=True)
        out.attrs["source"] = source
        return out

    def _check_duplicates(self, names: list[str], source: str) -> None:
        """Refuse a schema column (or alias) given twice: verbatim, or as pandas renames a CSV's repeat (``x.1``)."""
        known = {c.name for c in self.columns} | {a for c in self.columns for a in c.aliases}
        seen: set[str] = set()
        for n in names:
            if n in seen and n in known:
                raise DataFormatError(
                    f"{source}: column {n!r} appears more than once; keep one (which copy is meant is not known)"
                )
            seen.add(n)
        for n in names:
            base, dot, num = n.rpartition(".")
            if dot and num.isdigit() and base in known and base in seen:
                raise DataFormatError(
                    f"{source}: column {base!r} appears more than once (the CSV reader renamed the repeat to {n!r}); "
                    "keep one (which copy is meant is not known)"
                )

    def markdown(self) -> str:
        """The schema as a Markdown table (for ``--help`` and plain-text docs)."""
        lines = [
            "| column | unit | required | description |",
            "| --- | --- | --- | --- |",
        ]
        for c in self.columns:
            desc = c.description
            if c.aliases:
                desc += f" (also accepted: {', '.join(f'`{a}`' for a in c.aliases)})"
            lines.append(f"| `{c.name}` | {c.unit} | {'yes' if c.required else 'no'} | {desc} |")
        return "\n".join(lines)


def _f(x: float | None) -> str:
    return "inf" if x is None else f"{x:g}"


#: leading bytes of the file formats a user may hand aquarom by mistake, and what they are
_MAGIC: tuple[tuple[bytes, str], ...] = (
    (b"SQLite format 3\x00", "an SQLite database"),
    (b"\x89HDF\r\n\x1a\n", "an HDF5/NetCDF-4 file"),
    (b"CDF\x01", "a classic NetCDF file"),
    (b"CDF\x02", "a 64-bit-offset NetCDF file"),
    (b"PAR1", "a Parquet file"),
    (b"\x89PNG\r\n\x1a\n", "a PNG image"),
    (b"%PDF", "a PDF document"),
    (b"PK\x03\x04", "a ZIP archive"),
    (b"\x1f\x8b", "a gzip file"),
    (b"\xff\xd8\xff", "a JPEG image"),
    (b"GIF8", "a GIF image"),
    (b"\x7fELF", "an executable (ELF)"),
)


def describe_file(path: str | Path) -> str:
    """What a file looks like from its first bytes, for error messages (reads, never writes).

    ``"empty (0 bytes)"``, ``"a PNG image"``, ``"an SQLite database"``, ``"an HDF5/NetCDF-4 file"``,
    ``"a directory"``, ``"text"``, ``"binary data"``, ...; ``"missing"`` if there is nothing there.
    """
    p = Path(path)
    if not p.exists():
        return "missing"
    if p.is_dir():
        return "a Zarr store (directory)" if (p / ".zgroup").exists() or (p / "zarr.json").exists() else "a directory"
    try:
        with open(p, "rb") as fh:
            head = fh.read(4096)
    except OSError as exc:
        return f"unreadable ({exc.strerror})"
    if not head:
        return "empty (0 bytes)"
    for magic, what in _MAGIC:
        if head.startswith(magic):
            return what
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError:
        if b"\x00" in head or sum(b < 9 or 13 < b < 32 for b in head) > len(head) // 20:
            return "binary data"
        return "text (not UTF-8)"
    stripped = text.lstrip()
    if stripped.startswith(("{", "[")):
        return "JSON text"
    return "text"


def read_table(path: str | Path, what: str = "table") -> pd.DataFrame:
    """Read a ``.csv`` / ``.txt`` (``#`` comments allowed) or ``.parquet`` / ``.pq`` file.

    The file is identified first (:func:`describe_file`): an empty file, a binary file given as CSV,
    or a file that is not Parquet given as ``.parquet`` is a :class:`DataFormatError` naming the
    file, what it is and ``what`` was expected; so is a file the parser cannot read (truncated).
    """
    import pandas as pd

    p = Path(path)
    if not p.exists():
        raise DataFormatError(f"{p}: no such file")
    suffix = p.suffix.lower()
    if suffix not in (".parquet", ".pq", ".csv", ".txt", ".tsv"):
        raise DataFormatError(f"{p}: unsupported file type {suffix!r}; use .csv or .parquet")
    kind = "Parquet" if suffix in (".parquet", ".pq") else "CSV"
    found = describe_file(p)
    if kind == "Parquet" and found != "a Parquet file" or kind == "CSV" and not found.startswith(("text", "JSON")):
        raise DataFormatError(f"{p} is {found}, not a {kind} file; expected {what} ({kind}, by its suffix {suffix})")
    try:
        if kind == "Parquet":
            return pd.read_parquet(p)
        sep = "\t" if suffix == ".tsv" else ","
        df = pd.read_csv(p, comment="#", sep=sep)
        _check_not_torn(p, sep, len(df.columns), what)
        return df
    except DataFormatError:
        raise
    except Exception as exc:  # parser errors (a truncated or damaged file): say which file, in one line
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise DataFormatError(
            f"{p}: cannot be read as {suffix[1:]} ({first}); expected {what}: truncated or damaged?"
        ) from exc


def _check_not_torn(p: Path, sep: str, n_columns: int, what: str) -> None:
    """A CSV whose last line has fewer fields than the header and no newline was cut mid-row (truncated)."""
    with open(p, "rb") as fh:
        fh.seek(0, os.SEEK_END)
        size = fh.tell()
        fh.seek(max(0, size - 65536))
        tail = fh.read()
    if not tail or tail.endswith((b"\n", b"\r")):
        return
    last = tail.splitlines()[-1].decode("utf-8", "replace")
    if last.lstrip().startswith("#"):
        return
    fields = last.count(sep) + 1
    if fields < n_columns:
        raise DataFormatError(
            f"{p}: the last line ends mid-row ({fields} of {n_columns} fields, no newline after it): "
            f"the file is truncated; expected {what}: copy it again"
        )


@contextlib.contextmanager
def atomic_path(path: str | Path, *, fsync: bool = True) -> Iterator[Path]:
    """Write a file so that it is never seen half-written.

    Yields a temporary path in the same directory as ``path`` (same suffix, so
    writers that pick a format from it still work). When the block finishes
    normally the temporary file is flushed to disk (``fsync``) and renamed onto
    ``path`` (atomic on POSIX), then the directory entry is synced; if the block
    raises, the temporary file is removed and ``path`` is left as it was.
    Temporary names are ``.<name>.<random>.tmp<suffix>``: a writer killed mid-way
    leaves one of those behind, never a partial ``path``::

        with atomic_path("out/log.parquet") as tmp:
            frame.to_parquet(tmp)
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{path.suffix}", dir=path.parent)
    tmp = Path(name)
    try:
        # mkstemp makes the file 0600; give it the mode a plain open() would (0666 & ~umask),
        # or the mode of the file it replaces
        os.fchmod(fd, file_mode(path))
    finally:
        os.close(fd)
    try:
        yield tmp
        if fsync:
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    if fsync:
        _fsync_dir(path.parent)


def file_mode(path: str | Path) -> int:
    """The permission bits a file written at ``path`` should get.

    The mode of the file already there (overwriting keeps it), else what
    ``open(path, "w")`` would create: ``0o666`` less the process umask.
    """
    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        return 0o666 & ~_umask()


def _umask() -> int:
    """The process umask, read without changing it where the platform allows."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    old = os.umask(0o022)  # pragma: no cover - no /proc: set and restore
    os.umask(old)  # pragma: no cover
    return old  # pragma: no cover


def _fsync_dir(path: Path) -> None:
    """Sync a directory entry (so a rename survives a power cut); a no-op where unsupported."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory fds
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)
