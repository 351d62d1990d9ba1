"""The batch-evaluator protocol shared by :func:`~aquarom.optimize.optimize` and :mod:`aquarom.sweeps`.

A *batch evaluator* is any callable ``evaluate(points) -> BatchResult``: ``points`` maps
each parameter name to an ``(n,)`` array of SI values, and the result is the core
:class:`aquarom.results.BatchResult` (``metrics[name]`` of shape ``(n,)``, a
:class:`~aquarom.results.Reason` per point, a message per point). A compiled batch path
carries a whole set of points at once; a per-point Python function is wrapped by
:func:`aquarom.sweeps.pointwise`.

The older return value ``(metrics, status, message)`` is still accepted: ``status`` is
boolean (True = success), the strings ``"success"`` / ``"failed"`` (or any
:class:`~aquarom.results.Reason` label, e.g. ``"max_steps"``), :class:`~aquarom.results.Reason`
members, or the codes 1 (success) / 2 (failed). A plain "failed" carries no cause: it
becomes :attr:`Reason.MODEL_ERROR <aquarom.results.Reason.MODEL_ERROR>`.

:func:`as_batch_result` turns either form into a :class:`~aquarom.results.BatchResult`
and checks the shapes; both consumers call it, so an evaluator behaves the same in a
sweep and in an optimisation.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import numpy as np

from ..results import BatchResult, Reason

__all__ = ["BatchEvaluator", "LegacyBatch", "as_batch_result", "reasons_from_status", "status_codes"]

#: The older return value of a batch evaluator: ``(metrics, status, message)``.
LegacyBatch = tuple[Mapping[str, Any], Any, Sequence[str]]

#: status codes of the older evaluator contract (and of the sweep datasets' ``status``)
_LEGACY_SUCCESS = 1
_LEGACY_FAILED = 2


class BatchEvaluator(Protocol):
    """``evaluate(points) -> BatchResult`` (or the older ``(metrics, status, message)``)."""

    def __call__(self, points: Mapping[str, np.ndarray]) -> BatchResult | LegacyBatch:
        """Evaluate a batch of points.

        Parameters
        ----------
        points:
            ``{name: values}``, one array of the same length per varied parameter, each in the
            parameter's unit [SI].
        """
        ...


def reasons_from_status(status: Any, n: int) -> np.ndarray:
    """``(n,)`` int16 :class:`~aquarom.results.Reason` codes from an older evaluator's ``status``.

    Booleans, ``"success"``/``"ok"``/``"failed"``, Reason labels, Reason members, or the codes
    1 (success) / 2 (failed). Anything else raises :class:`ValueError` naming the bad value.
    """
    if isinstance(status, (list, tuple)) and status and all(isinstance(v, Reason) for v in status):
        codes = np.asarray([int(v) for v in status], dtype=np.int16)
        if codes.shape != (n,):
            raise ValueError(f"the evaluator returned a status of shape {codes.shape}, expected ({n},)")
        return codes
    s = np.asarray(status)
    if s.shape != (n,):
        raise ValueError(f"the evaluator returned a status of shape {s.shape}, expected ({n},)")
    if s.dtype == bool:
        return np.where(s, Reason.SUCCESS, Reason.MODEL_ERROR).astype(np.int16)
    if s.dtype.kind in "US" or s.dtype == object:
        out = np.empty(n, np.int16)
        for i, v in enumerate(s):
            if isinstance(v, Reason):
                out[i] = int(v)
                continue
            txt = str(v).strip().lower()
            if txt in ("success", "ok"):
                out[i] = Reason.SUCCESS
            elif txt == "failed":
                out[i] = Reason.MODEL_ERROR
            else:
                try:
                    out[i] = int(Reason.parse(txt))
                except ValueError:
                    raise ValueError(
                        f"the evaluator returned status {str(v)!r}; use 'success', 'failed' or a failure reason "
                        f"({', '.join(m.label for m in Reason)})"
                    ) from None
        return out
    codes = s.astype(np.int64)
    if not np.all(np.isin(codes, [_LEGACY_SUCCESS, _LEGACY_FAILED])):
        raise ValueError(
            f"the evaluator returned status codes {np.unique(codes).tolist()}; use 1 (success) or 2 (failed), "
            "or return an aquarom.results.BatchResult with a Reason per point"
        )
    return np.where(codes == _LEGACY_SUCCESS, Reason.SUCCESS, Reason.MODEL_ERROR).astype(np.int16)


def status_codes(reason: Any) -> np.ndarray:
    """The sweep datasets' ``status`` (int8: 0 pending, 1 success, 2 failed) of Reason codes.

    :attr:`Reason.NOT_RUN <aquarom.results.Reason.NOT_RUN>` is pending, :attr:`Reason.SUCCESS
    <aquarom.results.Reason.SUCCESS>` success, every other reason failed.
    """
    r = np.asarray(reason)
    return np.where(r == Reason.SUCCESS, 1, np.where(r == Reason.NOT_RUN, 0, 2)).astype(np.int8)


def as_batch_result(
    res: BatchResult | LegacyBatch,
    n: int,
    *,
    metrics: Sequence[str] | None = None,
    what: str = "the evaluator",
) -> BatchResult:
    """An evaluator's return value as a checked :class:`~aquarom.results.BatchResult` of ``n`` points.

    ``metrics``, if given, are the names that must be present (others are kept). A failed point's
    message gets its reason's label when the evaluator gave none, so a failure is never silent.

    Raises
    ------
    ValueError: wrong type, shapes or codes (the message says what the evaluator returned).
    """
    if isinstance(res, BatchResult):
        batch = res
        if len(batch) != n:
            raise ValueError(f"{what} returned a BatchResult of {len(batch)} runs for {n} points")
    elif isinstance(res, tuple) and len(res) == 3:
        m, status, message = res
        if not isinstance(m, Mapping):
            raise ValueError(
                f"{what} returned metrics of type {type(m).__name__}; expected a mapping name -> (n,) array"
            )
        _check_present(m, metrics, what)
        values: dict[str, np.ndarray] = {}
        for k, v in m.items():
            a = np.asarray(v, dtype=float).reshape(-1)
            if a.shape != (n,):
                raise ValueError(f"{what} returned metric {k!r} of shape {np.shape(v)}, expected ({n},)")
            values[str(k)] = a
        msgs = [str(x) for x in message]
        if len(msgs) != n:
            raise ValueError(f"{what} returned {len(msgs)} messages for {n} points")
        batch = BatchResult(values, reasons_from_status(status, n), tuple(msgs))
    else:
        raise ValueError(
            f"{what} returned {type(res).__name__}; a batch evaluator returns an aquarom.results.BatchResult "
            "(or the older (metrics, status, message) tuple)"
        )
    _check_present(batch.metrics, metrics, what)
    if any(not batch.message[i] for i in np.flatnonzero(~batch.ok)):
        msgs = tuple(
            m if (m or ok) else Reason(int(r)).describe(Reason(int(r)).label.replace("_", " "))
            for m, ok, r in zip(batch.message, batch.ok, batch.reason)
        )
        batch = BatchResult(
            batch.metrics,
            batch.reason,
            msgs,
            metric_units=batch.metric_units,
            t=batch.t,
            signals=batch.signals,
            params=batch.params,
            inputs=batch.inputs,
            info=batch.info,
        )
    return batch


def _check_present(got: Mapping[str, Any], metrics: Sequence[str] | None, what: str) -> None:
    if metrics is not None:
        missing = [k for k in metrics if k not in got]
        if missing:
            raise ValueError(f"{what} did not return metric(s) {missing}; it returned {sorted(got)}")
