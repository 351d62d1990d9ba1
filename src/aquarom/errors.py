"""Exceptions and warnings raised by aquarom.

Every error a user can cause derives from :class:`AquaromError`, so the CLI can
print one clear line and exit non-zero instead of a traceback. Errors that are
about a bad value also derive from :class:`ValueError`, so plain Python code that
catches ``ValueError`` keeps working.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

__all__ = [
    "AquaromError",
    "ParameterError",
    "DataFormatError",
    "WorkspaceError",
    "IntegrationError",
    "StoreError",
    "ForeignFileError",
    "AquaromWarning",
    "AquaromDeprecationWarning",
    "PhysicalLimitWarning",
]


class AquaromError(Exception):
    """Base class of every error a user of aquarom can cause."""


class ParameterError(AquaromError, ValueError):
    """A parameter is out of its valid range, of the wrong type, or inconsistent.

    The message always names the parameter, its value and the valid range.
    """


class DataFormatError(AquaromError, ValueError):
    """A data file (log, recording, table) does not follow its documented schema.

    The message names the file, the column and (where it applies) the row.
    """


class WorkspaceError(ParameterError):
    """A requested pose lies outside a mechanism's workspace or on a singularity.

    Attributes
    ----------
    point:
        The requested point [m].
    nearest:
        The nearest reachable, non-singular point [m], where one could be found.
    """

    def __init__(self, message: str, point: Any = None, nearest: Any = None) -> None:
        super().__init__(message)
        self.point = point
        self.nearest = nearest


class IntegrationError(AquaromError, RuntimeError):
    """Raised by :meth:`aquarom.results.SimResult.raise_for_status` on a failed run.

    Attributes
    ----------
    reason:
        The :class:`aquarom.results.Reason` of the failed run (``None`` when raised elsewhere).
        (Typed ``Any`` here: this module is the bottom layer and cannot import :mod:`aquarom.results`.)
    """

    def __init__(self, message: str, reason: Any = None) -> None:
        super().__init__(message)
        self.reason = reason


class StoreError(AquaromError, RuntimeError):
    """A durable store (sweep chunks, trial database) refused an operation."""


class AquaromWarning(UserWarning):
    """Base class of aquarom's warnings."""


class AquaromDeprecationWarning(AquaromWarning, DeprecationWarning):
    """An old spelling (a name, an argument order, a CLI group) that still works for one release.

    The message names the new spelling. Shown by default (it derives from
    :class:`UserWarning` too), so a script's user sees it, not only its author.
    """


class PhysicalLimitWarning(AquaromWarning):
    """A computed load or speed exceeds a physical limit (bearing capacity, motor rating)."""


class ForeignFileError(StoreError, DataFormatError):
    """A file is not the kind aquarom expected there (empty, truncated, another program's, a newer format).

    The message names the file, what it is, what was expected and the remedy; the file was only read,
    never written. Both a :class:`StoreError` and a :class:`DataFormatError`, so either ``except`` catches it.
    """


# -- warnings recorded in one place (a worker, a batch) and warned again in another ---------------------------
# Records are ``{"category": "<module>.<qualname>", "message": str, ...}`` dicts (picklable, JSON-ready), as the
# sweep evaluators keep them in a result's ``info["warnings"]``.
def warning_category(name: str) -> type[Warning]:
    """The warning class a record's ``category`` names (``"aquarom.errors.PhysicalLimitWarning"``); ``UserWarning`` if unknown."""
    module, _, qualname = name.rpartition(".")
    obj: Any = sys.modules.get(module or "builtins")
    for part in qualname.split("."):
        obj = getattr(obj, part, None)
    return obj if isinstance(obj, type) and issubclass(obj, Warning) else UserWarning


def warn_once_per_category(
    records: Sequence[Mapping[str, Any]],
    warned: set[str],
    text: Callable[[str, list[Mapping[str, Any]]], str],
    *,
    stacklevel: int = 3,
) -> None:
    """Warn ``records`` again in this process: one warning per category not yet in ``warned`` (then added).

    ``text(category, records_of_it)`` writes the warning's message (for example the first point and a count);
    the warning's class is the records' :func:`warning_category`. ``stacklevel`` [-] is counted from the
    caller of this function, as :func:`warnings.warn` counts it.
    """
    by_category: dict[str, list[Mapping[str, Any]]] = {}
    for rec in records:
        by_category.setdefault(str(rec["category"]), []).append(rec)
    for category, recs in by_category.items():
        if category in warned:
            continue
        warned.add(category)
        warnings.warn(text(category, recs), warning_category(category), stacklevel=stacklevel + 1)
