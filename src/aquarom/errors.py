"""Exceptions and warnings raised by aquarom.

Every error a user can cause derives from :class:`AquaromError`, so the CLI can
print one clear line and exit non-zero instead of a traceback. Errors that are
about a bad value also derive from :class:`ValueError`, so plain Python code that
catches ``ValueError`` keeps working.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any, TypeVar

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
#
# ``warnings.catch_warnings`` swaps process-wide state (the filters, ``showwarning``) and is not thread-safe: two
# chunks of a threads executor recording at once would each restore what the other installed, losing warnings or
# putting one thread's warnings in the other's record. Instead one recording hook is installed while any thread
# records (a count under a lock), with the "always" filter (a repeated warning is recorded at each point, whatever
# the filters or the modules' warning registries say), and each warning goes to the record of the thread that
# raised it (its innermost recording); a thread that is not recording gets the display installed before.
_T = TypeVar("_T")
_REC_LOCK = threading.Lock()
_REC: dict[str, Any] = {"depth": 0, "saved": None, "show": None}
_REC_LOCAL = threading.local()


def _record_or_show(
    message: Any, category: Any, filename: Any, lineno: Any, file: Any = None, line: Any = None
) -> None:
    """``warnings.showwarning`` while recording: into this thread's record, else the display it replaced."""
    log: list[dict[str, str]] | None = getattr(_REC_LOCAL, "log", None)
    if log is not None:
        rec = {"category": f"{category.__module__}.{category.__qualname__}", "message": str(message)}
        if rec not in log:
            log.append(rec)
        return
    show = _REC["show"] or warnings.showwarning  # kept after the last recording ended (a thread racing it)
    if show is not _record_or_show:
        show(message, category, filename, lineno, file, line)


@contextlib.contextmanager
def recording_warnings() -> Iterator[list[dict[str, str]]]:
    """Record the warnings this thread raises meanwhile, instead of showing them; thread-safe.

    Yields the record: a list of ``{"category": "<module>.<qualname>", "message": text}`` dicts, in the order
    raised, a repeated (category, message) kept once. Every warning is recorded (the "always" filter holds
    while any thread records), each into the record of the thread that raised it (of its innermost
    recording: a nested recording's warnings are not in the outer one's); other threads' warnings are shown
    as before, and the filters and ``warnings.showwarning`` are restored when the last recording ends.
    (While any thread records, every thread sees the "always" filter.)
    """
    with _REC_LOCK:
        if _REC["depth"] == 0:
            saved = warnings.catch_warnings()
            saved.__enter__()
            warnings.simplefilter("always")
            _REC["saved"], _REC["show"] = saved, warnings.showwarning
            warnings.showwarning = _record_or_show
        _REC["depth"] += 1
    outer = getattr(_REC_LOCAL, "log", None)
    log: list[dict[str, str]] = []
    _REC_LOCAL.log = log
    try:
        yield log
    finally:
        _REC_LOCAL.log = outer
        with _REC_LOCK:
            _REC["depth"] -= 1
            if _REC["depth"] == 0:
                saved, _REC["saved"] = _REC["saved"], None
                saved.__exit__(None, None, None)


def recorded_warnings(fn: Callable[..., _T], *args: Any, **kwargs: Any) -> tuple[_T, list[dict[str, str]]]:
    """``fn(*args, **kwargs)`` and the warnings it raised in this thread, as :func:`recording_warnings` records.

    What a worker (a process, a thread of a threads executor) keeps instead of warning where nobody sees
    it; :func:`warn_once_per_category` (or the family's own re-emitter) warns them again in the caller.
    """
    with recording_warnings() as log:
        value = fn(*args, **kwargs)
    return value, list(log)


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
