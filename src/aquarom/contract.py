"""The family contract: what every model family in aquarom promises (``docs/conventions.md``).

This module holds the small pieces every family uses to keep that promise:

* :data:`BACKENDS` and :func:`check_backend` -- ``backend="compiled"`` (the fast path)
  or ``"reference"`` (the plain, independent implementation it is tested against);
* :func:`check_horizon` -- the run length, ``duration`` [s] or a family-natural count
  (``strokes``, ``cycles``), exactly one of them, validated;
* :func:`check_number` and :func:`check_array` -- a public function's numeric argument refused
  (NaN, inf, out of range) with a :class:`~aquarom.errors.ParameterError` naming the parameter,
  its value and the valid range, before anything is computed;
* :func:`check_memory` and :data:`MEMORY_LIMIT` -- the guard every ``simulate`` calls with its
  estimate of the recorded arrays' size before it allocates them;
* :class:`ModelSpec` -- one entry of a family's ``MODELS`` registry: the model id
  (``family.model``), its ``simulate``, and a small example run the conformance test
  (``tests/test_contract.py``) drives, plus one deliberately failing run;
* :func:`deprecated` and :func:`deprecated_alias` -- old spellings kept for one release,
  each use warning with :class:`~aquarom.errors.AquaromDeprecationWarning` and naming the new one.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, TypeVar

import numpy as np

from .errors import AquaromDeprecationWarning, ParameterError

__all__ = [
    "Backend",
    "BACKENDS",
    "check_backend",
    "check_horizon",
    "check_memory",
    "check_number",
    "check_array",
    "MEMORY_LIMIT",
    "ModelSpec",
    "deprecated",
    "deprecated_alias",
    "DEPRECATED_SINCE",
    "REMOVED_IN",
]

Backend = Literal["compiled", "reference"]
#: The two implementations every model offers.
BACKENDS: tuple[str, ...] = ("compiled", "reference")

#: Release that introduced the contract (old spellings deprecated) and the one that removes them.
DEPRECATED_SINCE = "0.2.0"
REMOVED_IN = "0.3.0"


def check_backend(backend: str) -> str:
    """``backend`` if it is ``"compiled"`` or ``"reference"``, else a :class:`ParameterError`."""
    if backend not in BACKENDS:
        raise ParameterError(f"backend = {backend!r} is not valid: must be one of {', '.join(map(repr, BACKENDS))}")
    return backend


def check_horizon(
    *,
    default: tuple[str, float] | None = None,
    integer: Mapping[str, bool] | None = None,
    maximum: Mapping[str, float] | None = None,
    **given: float | int | None,
) -> tuple[str, float]:
    """The one run length a caller gave, as ``(name, value)``, validated.

    ``given`` maps the accepted names (``duration`` [s], ``strokes``, ``cycles`` [-]) to the
    caller's values (``None`` = not given). Exactly one must be given unless ``default``
    (``(name, value)``) applies. The value must be finite and > 0; names in ``integer`` must be
    whole numbers; ``maximum`` caps a name (a guard against a run that cannot fit in memory).
    Raises :class:`ParameterError` naming the parameter, its value and the valid range.

    Parameters
    ----------
    default:
        ``(name, value)`` used when none is given [value in its name's unit: ``duration`` [s], counts [-]].
    integer:
        ``{name: True}`` for the names that must be whole numbers.
    maximum:
        ``{name: cap}``, each cap in its name's unit (``duration`` [s], counts [-]).
    given:
        The accepted names and the caller's values.
    """
    chosen = [(k, v) for k, v in given.items() if v is not None]
    if len(chosen) > 1:
        raise ParameterError(f"give one run length, not {' and '.join(k for k, _ in chosen)}")
    if not chosen:
        if default is None:
            raise ParameterError(f"give the run length: one of {', '.join(given)}")
        chosen = [default]
    name, value = chosen[0]
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r} must be a number") from None
    if not math.isfinite(v) or v <= 0:
        raise ParameterError(f"{name} = {value!r} is not valid: must be a finite number > 0")
    if (integer or {}).get(name) and v != int(v):
        raise ParameterError(f"{name} = {value!r} is not valid: must be a whole number >= 1")
    cap = (maximum or {}).get(name)
    if cap is not None and v > cap:
        raise ParameterError(f"{name} = {value!r} is too long: at most {cap:g}")
    return name, v


def _range_text(ge: float | None, gt: float | None, le: float | None, lt: float | None) -> str:
    lo = f">= {ge:g}" if ge is not None else (f"> {gt:g}" if gt is not None else "")
    hi = f"<= {le:g}" if le is not None else (f"< {lt:g}" if lt is not None else "")
    return " and ".join(x for x in (lo, hi) if x)


def _in_range(v: np.ndarray, ge: float | None, gt: float | None, le: float | None, lt: float | None) -> np.ndarray:
    ok = np.isfinite(v)
    if ge is not None:
        ok &= v >= ge
    if gt is not None:
        ok &= v > gt
    if le is not None:
        ok &= v <= le
    if lt is not None:
        ok &= v < lt
    return ok


def check_number(
    name: str,
    value: Any,
    unit: str = "",
    *,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
) -> float:
    """``value`` as a float if it is a finite real number in range, else a :class:`ParameterError`.

    The message names the parameter, its value (with ``unit``) and the valid range
    (``ge``/``gt``/``le``/``lt`` bounds; finite always). Booleans and strings are refused.

    Parameters
    ----------
    name:
        The parameter's name, for the message.
    value:
        The value to check [in ``unit``].
    unit:
        Its unit, for the message (``""``: none).
    ge, gt, le, lt:
        Bounds [in ``unit``]: greater-or-equal, greater-than, less-or-equal, less-than (None: no
        bound).
    """
    u = f" {unit}" if unit else ""
    rng = _range_text(ge, gt, le, lt)
    want = "a finite number" + (f" {rng}{u}" if rng else "")
    if isinstance(value, (bool, str, bytes)):
        raise ParameterError(f"{name} = {value!r} is not valid: must be {want}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r} is not valid: must be {want}") from None
    if not bool(_in_range(np.asarray(v), ge, gt, le, lt)):
        raise ParameterError(f"{name} = {v!r}{u} is not valid: must be {want}")
    return v


def check_array(
    name: str,
    value: Any,
    unit: str = "",
    *,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
) -> np.ndarray:
    """``value`` as a float array if every element is finite and in range, else a :class:`ParameterError`.

    The message names the parameter, the first offending element (its index and value) and the
    valid range. Scalars are accepted (a 0-d array is returned).

    Parameters
    ----------
    name:
        The parameter's name, for the message.
    value:
        The value to check [in ``unit``].
    unit:
        Its unit, for the message (``""``: none).
    ge, gt, le, lt:
        Bounds [in ``unit``]: greater-or-equal, greater-than, less-or-equal, less-than (None: no
        bound).
    """
    u = f" {unit}" if unit else ""
    rng = _range_text(ge, gt, le, lt)
    want = "finite numbers" + (f" {rng}{u}" if rng else "")
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r} is not valid: must be {want}") from None
    if a.ndim == 0:
        want = "a finite number" + (f" {rng}{u}" if rng else "")
    ok = _in_range(a, ge, gt, le, lt)
    if not bool(np.all(ok)):
        idx = tuple(int(i) for i in np.argwhere(~ok)[0]) if a.ndim else ()
        bad = a[idx] if a.ndim else a
        where = f"[{', '.join(map(str, idx))}]" if idx else ""
        raise ParameterError(f"{name}{where} = {float(bad)!r}{u} is not valid: must be {want}")
    return a


#: The most memory [bytes] the recorded arrays of one run may take (2 GiB): a larger run is refused
#: before anything is allocated, with the remedy (a shorter run, a coarser output step).
MEMORY_LIMIT = 2 * 1024**3


def check_memory(n_bytes: float, *, what: str, remedy: str, limit: float | None = None) -> float:
    """``n_bytes`` if the recorded arrays of a run fit, else a :class:`ParameterError`.

    ``n_bytes`` is the caller's estimate [bytes] of what the run records (time grid, states,
    outputs, the setpoint tables on the step grid), made from the horizon and the output step
    before anything is allocated; ``what`` names the run (``"duration = 1e+09 s at dt = 0.001 s"``),
    ``remedy`` says how to make it fit. ``limit`` [bytes] defaults to :data:`MEMORY_LIMIT`.
    """
    cap = MEMORY_LIMIT if limit is None else float(limit)
    if not (n_bytes <= cap):  # NaN refuses too
        raise ParameterError(
            f"{what} would record about {_size(n_bytes)}, more than the limit of {_size(cap)} per run; {remedy}"
        )
    return float(n_bytes)


def _size(n: float) -> str:
    for unit, scale in (("TiB", 1024.0**4), ("GiB", 1024.0**3), ("MiB", 1024.0**2)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.3g} bytes"


@dataclass(frozen=True)
class ModelSpec:
    """One model of a family, as the conformance test and the docs see it.

    Attributes
    ----------
    id:
        ``family.model``, the value of ``info["model"]`` of every result it returns.
    simulate:
        The family's ``simulate(params, input, *, <horizon>, solver=..., backend=...)``.
    example:
        ``() -> SimResult``: a short successful run (well under a second once compiled).
    failing:
        ``() -> SimResult``: a run that fails on purpose (e.g. a step budget of 5), or ``None``.
    failing_reason:
        The :class:`~aquarom.results.Reason` label ``failing`` must report.
    backends:
        The backends the model offers (both, unless a reference does not exist).
    reference:
        ``() -> SimResult``: the example run through ``backend="reference"``, or ``None``.
    description:
        One line for tables.
    """

    id: str
    simulate: Callable[..., Any]
    example: Callable[[], Any]
    failing: Callable[[], Any] | None = None
    failing_reason: str | None = None
    backends: tuple[str, ...] = BACKENDS
    reference: Callable[[], Any] | None = None
    description: str = ""
    extra: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        family, _, model = self.id.partition(".")
        if not family or not model or not self.id.replace(".", "").replace("_", "").isalnum():
            raise ValueError(f"model id {self.id!r} must be 'family.model'")


F = TypeVar("F", bound=Callable[..., Any])


def _warn(old: str, new: str, stacklevel: int) -> None:
    warnings.warn(
        f"{old} is deprecated since aquarom {DEPRECATED_SINCE} and will be removed in {REMOVED_IN}; use {new}",
        AquaromDeprecationWarning,
        stacklevel=stacklevel,
    )


def deprecated(old: str, new: str, *, stacklevel: int = 3) -> None:
    """Warn that the spelling ``old`` is deprecated in favour of ``new`` (call at the old entry point)."""
    _warn(old, new, stacklevel)


def deprecated_alias(func: F, old: str, new: str | None = None) -> F:
    """A wrapper of ``func`` under its old name ``old`` that warns on every call."""
    import functools

    target = new or f"{func.__module__}.{func.__qualname__}"

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        _warn(old, target, 3)
        return func(*args, **kwargs)

    wrapper.__doc__ = f"Deprecated alias of :func:`{target}` (since {DEPRECATED_SINCE})."
    return wrapper  # type: ignore[return-value]
