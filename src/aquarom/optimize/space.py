"""Bounded search spaces: named parameters, SI bounds, the normalised unit box.

Both optimisers work in the unit box ``[0, 1]^d``: ``u = (x - lower) / (upper - lower)``.
This makes one step size and one tolerance meaningful for parameters of very
different scales (an angle in rad beside a period in s and a duty factor), and
turns the bounds into the faces of the box.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError

__all__ = ["Space"]


@dataclass(frozen=True, eq=False)
class Space:
    """Named, bounded parameters.

    Attributes
    ----------
    names: parameter names.
    lower, upper: bounds (SI units), ``lower < upper``.
    units: one unit per parameter (``"-"`` if dimensionless).
    """

    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    units: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        names = tuple(self.names)
        lo = np.asarray(self.lower, float).reshape(-1)
        hi = np.asarray(self.upper, float).reshape(-1)
        if not names:
            raise ParameterError("an optimisation needs at least one parameter")
        if len(set(names)) != len(names):
            raise ParameterError(f"parameter names must be unique, got {list(names)}")
        if lo.shape != (len(names),) or hi.shape != (len(names),):
            raise ParameterError(f"bounds need one (lower, upper) pair per parameter ({len(names)})")
        for n, a, b in zip(names, lo, hi):
            if not (np.isfinite(a) and np.isfinite(b)):
                raise ParameterError(f"bounds of {n!r} must be finite, got [{a}, {b}]")
            if not a < b:
                raise ParameterError(f"bounds of {n!r} are empty or inverted: lower = {a:g} must be < upper = {b:g}")
        units = tuple(self.units) if self.units else ("-",) * len(names)
        if len(units) != len(names):
            raise ParameterError("give one unit per parameter")
        lo.setflags(write=False)
        hi.setflags(write=False)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "units", units)

    @classmethod
    def from_bounds(cls, bounds: Mapping[str, tuple[float, float]], units: Mapping[str, str] | None = None) -> Space:
        """``Space.from_bounds({"period": (0.25, 5), "duty": (0.15, 0.85)})``.

        Parameters
        ----------
        bounds:
            ``{name: (lower, upper)}`` [SI, each in the parameter's unit].
        units:
            ``{name: unit}`` (default ``"-"``, dimensionless).
        """
        units = dict(units or {})
        names = tuple(bounds)
        return cls(
            names,
            np.array([bounds[n][0] for n in names], float),
            np.array([bounds[n][1] for n in names], float),
            tuple(units.get(n, "-") for n in names),
        )

    @property
    def dim(self) -> int:
        """The number of parameters."""
        return len(self.names)

    def to_unit(self, x: ArrayLike) -> np.ndarray:
        """SI -> unit box (``(..., d)`` arrays).

        Parameters
        ----------
        x:
            Points, shape ``(..., d)`` [SI, each parameter in its unit].
        """
        return (np.asarray(x, float) - self.lower) / (self.upper - self.lower)

    def from_unit(self, u: ArrayLike) -> np.ndarray:
        """Unit box -> SI.

        Parameters
        ----------
        u:
            Points in the unit box [-], shape ``(..., d)``.
        """
        return self.lower + np.asarray(u, float) * (self.upper - self.lower)

    def as_dict(self, x: ArrayLike) -> dict[str, float]:
        """A point (SI) as ``{name: value}``.

        Parameters
        ----------
        x:
            The point, shape ``(d,)`` [SI, each parameter in its unit].
        """
        return {n: float(v) for n, v in zip(self.names, np.asarray(x, float).reshape(-1))}

    def vector(self, values: Mapping[str, float] | Sequence[float] | np.ndarray, *, what: str = "x0") -> np.ndarray:
        """A point (SI) from a mapping or a sequence; checked against the bounds.

        Parameters
        ----------
        values:
            ``{name: value}`` or ``d`` values in order [SI, each parameter in its unit].
        what:
            What the point is, for the error message.
        """
        if isinstance(values, Mapping):
            unknown = set(values) - set(self.names)
            if unknown:
                raise ParameterError(
                    f"{what}: unknown parameter {sorted(unknown)[0]!r}; parameters: {', '.join(self.names)}"
                )
            missing = [n for n in self.names if n not in values]
            if missing:
                raise ParameterError(f"{what}: no value for {', '.join(missing)}")
            x = np.array([float(values[n]) for n in self.names])
        else:
            x = np.asarray(values, float).reshape(-1)
            if x.shape != (self.dim,):
                raise ParameterError(f"{what} has {x.size} values, expected {self.dim} ({', '.join(self.names)})")
        for n, v, a, b, u in zip(self.names, x, self.lower, self.upper, self.units):
            if not (np.isfinite(v) and a <= v <= b):
                raise ParameterError(f"{what}: {n} = {v:g} {u} is outside its bounds [{a:g}, {b:g}]")
        return x

    def centre(self) -> np.ndarray:
        """The centre of the box [SI, each parameter in its unit], shape ``(d,)``."""
        return 0.5 * (self.lower + self.upper)

    def to_dict(self) -> dict:
        """The space as JSON-ready data: names, bounds and units."""
        return {
            "names": list(self.names),
            "lower": [float(v) for v in self.lower],
            "upper": [float(v) for v in self.upper],
            "units": list(self.units),
        }

    @classmethod
    def from_dict(cls, d: Mapping) -> Space:
        """The space :meth:`to_dict` wrote."""
        return cls(
            tuple(d["names"]), np.asarray(d["lower"], float), np.asarray(d["upper"], float), tuple(d.get("units", ()))
        )
