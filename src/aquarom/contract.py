"""The family contract: what every model family in aquarom promises (``docs/conventions.md``).

This module holds the small pieces every family uses to keep that promise:

* :data:`BACKENDS` and :func:`check_backend` -- ``backend="compiled"`` (the fast path)
  or ``"reference"`` (the plain, independent implementation it is tested against);
* :func:`check_horizon` -- the run length, ``duration`` [s] or a family-natural count
  (``strokes``, ``cycles``), exactly one of them, validated;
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

from .errors import AquaromDeprecationWarning, ParameterError

__all__ = [
    "Backend",
    "BACKENDS",
    "check_backend",
    "check_horizon",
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
