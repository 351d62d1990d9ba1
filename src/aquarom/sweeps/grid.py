"""Sweep grids: named axes, the ``--vary`` mini-language, memory estimates.

A :class:`Grid` is the Cartesian product of named 1-D :class:`Axis` objects. Its
points are numbered in C order (the last axis varies fastest), so a flat point
index ``i`` maps to one value per axis through :func:`numpy.unravel_index`, and a
*chunk* is a contiguous range of flat indices.

The ``--vary`` syntax (:func:`parse_values`, :func:`parse_vary`)::

    name=LO:HI:N        N evenly spaced values from LO to HI, both included
    name=log:LO:HI:N    N logarithmically spaced values (LO, HI > 0)
    name=A,B,C          an explicit list (no duplicates)
    name=A              a single value

An empty (``N = 0``), inverted (``LO > HI``) or degenerate (``LO == HI`` with
``N > 1``) range, a non-finite value or a duplicate is a
:class:`~aquarom.errors.ParameterError` naming the axis and the text.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError

__all__ = [
    "Axis",
    "Grid",
    "parse_values",
    "parse_vary",
    "estimate_bytes",
    "default_memory_limit",
    "check_memory",
    "format_bytes",
]


@dataclass(frozen=True, eq=False)
class Axis:
    """One swept quantity.

    Attributes
    ----------
    name: the variable name (a dimension of the result).
    values: the values, 1-D float array, SI units.
    unit: unit of ``values``.
    doc: what the quantity is.
    label: how figures label it (default ``name [unit]``).
    """

    name: str
    values: np.ndarray
    unit: str = "-"
    doc: str = ""
    label: str = ""
    #: the ``--vary`` text the axis came from, if any (kept in the manifest)
    spec: str = ""

    def __post_init__(self) -> None:
        if not self.name or not isinstance(self.name, str):
            raise ParameterError(f"axis name must be a non-empty string, got {self.name!r}")
        v = np.array(self.values, dtype=float).reshape(-1)
        if v.size == 0:
            raise ParameterError(f"axis {self.name!r} has no values")
        if not np.all(np.isfinite(v)):
            raise ParameterError(f"axis {self.name!r} has non-finite values: {v[~np.isfinite(v)][:3].tolist()}")
        if np.unique(v).size != v.size:
            raise ParameterError(f"axis {self.name!r} has duplicate values")
        v.setflags(write=False)
        object.__setattr__(self, "values", v)

    @property
    def size(self) -> int:
        """Number of values on the axis."""
        return int(self.values.size)

    def to_dict(self) -> dict:
        """The axis as JSON-ready data (name, values, unit, doc, label, spec), as the store's manifest keeps it."""
        return {
            "name": self.name,
            "values": [float(x) for x in self.values],
            "unit": self.unit,
            "doc": self.doc,
            "label": self.label,
            "spec": self.spec,
        }

    @classmethod
    def from_dict(cls, d: Mapping) -> Axis:
        """The axis :meth:`to_dict` wrote (a missing unit reads as ``"-"``)."""
        return cls(
            d["name"],
            np.asarray(d["values"], float),
            d.get("unit", "-"),
            d.get("doc", ""),
            d.get("label", ""),
            d.get("spec", ""),
        )

    def display_label(self) -> str:
        """The axis's label for plots and tables: ``label``, else ``"name [unit]"``, else the bare name."""
        return self.label or (f"{self.name} [{self.unit}]" if self.unit and self.unit != "-" else self.name)


@dataclass(frozen=True, eq=False)
class Grid:
    """The Cartesian product of named axes (C order: last axis fastest)."""

    axes: tuple[Axis, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        axes = tuple(self.axes)
        if not axes:
            raise ParameterError("a sweep needs at least one axis (e.g. --vary period=0.5:2:10)")
        names = [a.name for a in axes]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ParameterError(f"axis {dup[0]!r} is given more than once")
        object.__setattr__(self, "axes", axes)

    @classmethod
    def from_mapping(
        cls, axes: Mapping[str, Sequence[float] | np.ndarray | Axis], units: Mapping[str, str] | None = None
    ) -> Grid:
        """``Grid.from_mapping({"period": np.linspace(0.25, 5, 100), ...})``.

        Parameters
        ----------
        axes:
            ``{name: values}`` [each axis in its own unit, SI], or ``{name: Axis}``.
        units:
            ``{name: unit}`` of the plain value axes (default ``"-"``, dimensionless).
        """
        units = dict(units or {})
        out = []
        for name, v in axes.items():
            out.append(v if isinstance(v, Axis) else Axis(name, np.asarray(v, float), units.get(name, "-")))
        return cls(tuple(out))

    @property
    def names(self) -> tuple[str, ...]:
        """The axis names, in grid order."""
        return tuple(a.name for a in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        """The number of values on each axis, in grid order."""
        return tuple(a.size for a in self.axes)

    @property
    def size(self) -> int:
        """The number of grid points (the product of :attr:`shape`)."""
        return int(math.prod(self.shape))

    def __getitem__(self, name: str) -> Axis:
        for a in self.axes:
            if a.name == name:
                return a
        raise KeyError(name)

    def points(self, start: int = 0, stop: int | None = None) -> dict[str, np.ndarray]:
        """Values of every axis at flat indices ``start .. stop-1``: ``name -> (n,)``.

        Parameters
        ----------
        start:
            First flat index (C order) [-].
        stop:
            One past the last flat index [-] (default: the grid's size).
        """
        stop = self.size if stop is None else stop
        if not 0 <= start <= stop <= self.size:
            raise IndexError(f"point range [{start}, {stop}) outside the grid of {self.size} points")
        idx = np.unravel_index(np.arange(start, stop), self.shape)
        return {a.name: a.values[i] for a, i in zip(self.axes, idx)}

    def chunks(self, chunk_size: int) -> list[tuple[int, int]]:
        """Flat ranges ``[(start, stop), ...]`` of at most ``chunk_size`` points."""
        if chunk_size < 1:
            raise ParameterError(f"chunk_size = {chunk_size} must be >= 1")
        return [(s, min(s + chunk_size, self.size)) for s in range(0, self.size, chunk_size)]

    def to_dict(self) -> list[dict]:
        """The axes as JSON-ready data, one :meth:`Axis.to_dict` each."""
        return [a.to_dict() for a in self.axes]

    @classmethod
    def from_dict(cls, data: Iterable[Mapping]) -> Grid:
        """The grid :meth:`to_dict` wrote."""
        return cls(tuple(Axis.from_dict(d) for d in data))


# -- parsing -----------------------------------------------------------------------


def _num(text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ParameterError(f"{what}: {text.strip()!r} is not a number") from None
    if not math.isfinite(v):
        raise ParameterError(f"{what}: {text.strip()!r} is not a finite number")
    return v


def parse_values(text: str, name: str = "axis") -> np.ndarray:
    """Parse the value part of a ``--vary`` option (see the module docstring)."""
    what = f"--vary {name}={text}"
    s = text.strip()
    if not s:
        raise ParameterError(f"{what}: no values given; use LO:HI:N, log:LO:HI:N, A,B,C or a single value")
    if ":" in s:
        parts = [p.strip() for p in s.split(":")]
        log = parts[0].lower() == "log"
        if log:
            parts = parts[1:]
        if len(parts) != 3:
            raise ParameterError(f"{what}: a range is LO:HI:N (or log:LO:HI:N), got {len(parts)} field(s)")
        lo, hi = _num(parts[0], what), _num(parts[1], what)
        try:
            n_f = float(parts[2])
        except ValueError:
            raise ParameterError(f"{what}: the number of points {parts[2]!r} is not an integer") from None
        if not n_f.is_integer():
            raise ParameterError(f"{what}: the number of points {parts[2]!r} is not an integer")
        n = int(n_f)
        if n < 1:
            raise ParameterError(f"{what}: empty range (N = {n}); N must be >= 1")
        if lo > hi:
            raise ParameterError(f"{what}: inverted range (LO = {lo:g} > HI = {hi:g}); give LO <= HI")
        if n > 1 and lo == hi:
            raise ParameterError(f"{what}: empty range (LO = HI = {lo:g}) with N = {n} points")
        if n == 1 and lo != hi:
            raise ParameterError(
                f"{what}: N = 1 point cannot span LO = {lo:g} to HI = {hi:g}; use N >= 2 or a single value"
            )
        if log:
            if lo <= 0:
                raise ParameterError(f"{what}: a log range needs LO > 0, got {lo:g}")
            return np.geomspace(lo, hi, n)
        return np.linspace(lo, hi, n)
    values = [_num(p, what) for p in s.split(",") if p.strip() != ""]
    if not values:
        raise ParameterError(f"{what}: no values given")
    arr = np.asarray(values, float)
    if np.unique(arr).size != arr.size:
        raise ParameterError(f"{what}: duplicate values in the list")
    return arr


def parse_vary(text: str) -> tuple[str, np.ndarray]:
    """``"period=0.25:5:100"`` -> ``("period", array of 100 values)``."""
    if "=" not in text:
        raise ParameterError(f"--vary {text!r}: expected NAME=VALUES, e.g. period=0.25:5:100 or duty=0.2,0.4")
    name, _, values = text.partition("=")
    name = name.strip()
    if not name:
        raise ParameterError(f"--vary {text!r}: empty parameter name")
    return name, parse_values(values, name)


# -- memory ---------------------------------------------------------------------------

#: bytes per grid point besides the metrics: status (stored as 8-byte slot in
#: the estimate), message (an object pointer) and the assembly copy margin.
_PER_POINT_SLOTS = 2


def estimate_bytes(grid: Grid | Sequence[int] | int, n_metrics: int) -> int:
    """Memory the assembled result needs [bytes].

    ``points x (metrics + status + message) x 8`` bytes, plus the coordinates.
    (Metrics are float64, the status an int8 code and the message an object
    pointer; both are counted as 8-byte slots to leave room for the copy made
    while assembling.)

    Parameters
    ----------
    grid:
        The grid, its shape, or its number of points [-].
    n_metrics:
        Number of metrics per point [-].
    """
    if isinstance(grid, Grid):
        n = grid.size
        coords = sum(a.size for a in grid.axes) * 8
    elif isinstance(grid, int):
        n, coords = grid, 0
    else:
        n, coords = int(math.prod(grid)), int(sum(grid)) * 8
    return int(n) * (int(n_metrics) + _PER_POINT_SLOTS) * 8 + coords


def default_memory_limit() -> int:
    """Largest result a sweep builds without being told otherwise [bytes].

    ``AQUAROM_SWEEP_MEMORY_LIMIT`` (bytes, or with a suffix ``K``, ``M``, ``G``)
    if set, else half of the memory currently available (``/proc/meminfo``) or,
    where that cannot be read, half of the physical memory.
    """
    env = os.environ.get("AQUAROM_SWEEP_MEMORY_LIMIT")
    if env:
        return parse_bytes(env)
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024 // 2
    except OSError:
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2
    except (ValueError, OSError, AttributeError):  # pragma: no cover
        return 4 * 1024**3


def parse_bytes(text: str) -> int:
    """``"2G"`` / ``"512MiB"`` / ``"1e9"`` -> bytes."""
    s = str(text).strip().upper().removesuffix("IB").removesuffix("B")
    mult = 1
    for suffix, m in (("K", 1024), ("M", 1024**2), ("G", 1024**3), ("T", 1024**4)):
        if s.endswith(suffix):
            s, mult = s[:-1], m
            break
    try:
        v = float(s) * mult
    except ValueError:
        raise ParameterError(f"memory limit {text!r} is not a size (e.g. 2G, 512M, 1e9)") from None
    if not v > 0:
        raise ParameterError(f"memory limit {text!r} must be positive")
    return int(v)


def format_bytes(n: float) -> str:
    """A byte count in words, in binary units: ``"512 B"``, ``"1.5 KiB"``, ``"2.0 GiB"``, ...

    Parameters
    ----------
    n:
        The number of bytes [bytes].
    """
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.1f} PiB"  # pragma: no cover


def check_memory(grid: Grid, n_metrics: int, limit: int | None = None) -> int:
    """Estimate the result's memory; raise :class:`ParameterError` above ``limit``.

    Returns the estimate [bytes]. Called before anything is computed or written.
    """
    need = estimate_bytes(grid, n_metrics)
    limit = default_memory_limit() if limit is None else int(limit)
    if need > limit:
        dims = " x ".join(f"{a.name}={a.size}" for a in grid.axes)
        raise ParameterError(
            f"the sweep grid ({dims} = {grid.size:,} points, {n_metrics} metrics) needs about "
            f"{format_bytes(need)} ({need:,} bytes = points x (metrics + status + message) x 8), above the limit of "
            f"{format_bytes(limit)}; use a coarser grid, fewer axes, or raise the limit (--max-memory / "
            f"AQUAROM_SWEEP_MEMORY_LIMIT)"
        )
    return need
