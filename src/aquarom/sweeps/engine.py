"""The sweep driver: evaluate a grid chunk by chunk, store each chunk as it finishes.

A *batch evaluator* is any callable ``evaluate(points) -> BatchResult`` (see
:mod:`aquarom.optimize.evaluator`): ``points`` maps each axis name to an ``(n,)``
array, the result is the core :class:`aquarom.results.BatchResult` with every metric
at the ``n`` points, a :class:`~aquarom.results.Reason` per point and a message per
point. A compiled batch path carries whole chunks; a per-point Python function is
wrapped by :func:`pointwise`. The older ``(metrics, status, message)`` tuple is still
accepted (a plain "failed" becomes :attr:`Reason.MODEL_ERROR
<aquarom.results.Reason.MODEL_ERROR>`). A failed point keeps its reason and message in
the result: nothing is dropped.

:class:`Sweep` ties a :class:`~aquarom.sweeps.grid.Grid`, an evaluator and the
metric names together; :meth:`Sweep.run` estimates the memory (refusing a grid
that does not fit before anything is written), opens or resumes a
:class:`~aquarom.sweeps.store.ChunkStore`, evaluates the pending chunks on an
executor, writes each finished chunk atomically, reports progress, and returns
an :class:`xarray.Dataset` (see :func:`aquarom.sweeps.output.to_dataset`).

What a worker receives is :meth:`Sweep.chunk_job`: a :func:`functools.partial` of the
module-level :func:`run_chunk` over the evaluator, the metric names and the axes. It
pickles to references into this module and the evaluator's own module, so a worker
process (local or on a Dask cluster) needs nothing but the library to run it.
"""

from __future__ import annotations

import functools
import pickle
import time
from collections import Counter
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..contract import deprecated
from ..errors import AquaromError, IntegrationError, ParameterError
from ..optimize.evaluator import BatchEvaluator, as_batch_result, reasons_from_status, status_codes
from ..results import BatchResult, Reason
from .executors import Executor, make_executor
from .grid import Grid, check_memory, estimate_bytes
from .output import to_dataset
from .store import ChunkStore

__all__ = [
    "point_warnings",
    "Sweep",
    "SweepProgress",
    "SweepInterrupted",
    "ChunkResult",
    "pointwise",
    "run_chunk",
    "evaluate_chunk",
    "normalise_status",
    "BatchResult",
]

#: names a metric may not have (they are variables of every sweep dataset)
RESERVED = ("status", "reason", "message", "warnings")


class SweepInterrupted(AquaromError):
    """A sweep stopped early (Ctrl-C); what finished is stored. Re-run to resume."""

    def __init__(self, message: str, done: int, total: int, store: Path | None) -> None:
        """The interruption, with how far the sweep got.

        Parameters
        ----------
        message:
            What happened.
        done:
            Chunks stored so far [-].
        total:
            Chunks of the whole sweep [-].
        store:
            The chunk store that keeps them (None: in memory only).
        """
        super().__init__(message)
        self.done = done
        self.total = total
        self.store = store


@dataclass(frozen=True)
class SweepProgress:
    """Where a running sweep stands (passed to the ``progress`` callback).

    Attributes
    ----------
    done: points finished (this run and earlier runs resumed from the store).
    failed: of those, points whose evaluation failed.
    total: points in the grid.
    resumed: points that were already stored when the run started.
    elapsed: seconds since this run started.
    eta: estimated seconds left (from this run's rate; ``nan`` before the first chunk).
    failures: the failed points counted by cause (``{"max_steps": 3}``, as :meth:`BatchResult.failures`).
    """

    done: int
    failed: int
    total: int
    resumed: int
    elapsed: float
    eta: float
    failures: Mapping[str, int] = field(default_factory=dict)

    @property
    def rate(self) -> float:
        """Points per second in this run."""
        new = self.done - self.resumed
        return new / self.elapsed if self.elapsed > 0 else float("nan")


class ChunkResult(NamedTuple):
    """What a worker sends back for one chunk: flat arrays over the chunk's points."""

    metrics: dict[str, np.ndarray]
    reason: np.ndarray
    message: list[str]
    seconds: float
    #: one text per point: the warnings its evaluation raised (``""`` when none), from the batch's
    #: ``info["warnings"]`` (see :func:`point_warnings`)
    warnings: Sequence[str] = ()


def _warning_text(w: Any) -> str:
    if isinstance(w, Mapping):
        cat = str(w.get("category", "") or "").rsplit(".", 1)[-1]
        msg = str(w.get("message", "") or "")
        return f"{cat}: {msg}" if cat and msg else (msg or cat)
    return str(w)


def point_warnings(info: Mapping[str, Any], n: int) -> list[str]:
    """One text per point of a batch from its ``info["warnings"]`` (``""`` for a point that did not warn).

    A record with an integer ``index`` (``{"index", "category", "message"}``, as the evaluators of
    :mod:`aquarom.quadruped.multibody.design` write them) belongs to that point; one without (a plain
    string, or a record of the whole call) to every point of the batch. A point's several warnings are
    joined by ``"; "``, each once.

    Parameters
    ----------
    info:
        The batch's ``info`` mapping.
    n:
        Points in the batch [-].
    """
    raw = info.get("warnings") if isinstance(info, Mapping) else None
    per: list[list[str]] = [[] for _ in range(n)]
    for w in raw if isinstance(raw, (list, tuple)) else ([raw] if raw else []):
        text = _warning_text(w)
        if not text:
            continue
        idx = w.get("index") if isinstance(w, Mapping) else None
        targets = [int(idx)] if isinstance(idx, (int, np.integer)) and 0 <= int(idx) < n else range(n)
        for i in targets:
            if text not in per[i]:
                per[i].append(text)
    return ["; ".join(t) for t in per]


def normalise_status(status: Any, n: int) -> np.ndarray:
    """Deprecated: status codes (1 success, 2 failed) from booleans, strings or codes.

    Use :func:`aquarom.optimize.evaluator.reasons_from_status` (a :class:`Reason` per point).
    """
    deprecated("aquarom.sweeps.normalise_status", "aquarom.optimize.evaluator.reasons_from_status")
    return status_codes(reasons_from_status(status, n))


def _point_call(fn: Callable[..., Any], metrics: Sequence[str], points: Mapping[str, np.ndarray]) -> BatchResult:
    names = list(points)
    n = len(points[names[0]]) if names else 0
    out = {m: np.full(n, np.nan) for m in metrics}
    reason = np.full(n, Reason.SUCCESS, np.int16)
    message = [""] * n
    for i in range(n):
        kwargs = {k: float(points[k][i]) for k in names}
        try:
            res = fn(**kwargs)
        except IntegrationError as exc:  # a failed run raised for its status: keep its cause
            reason[i] = int(exc.reason) if isinstance(exc.reason, Reason) else Reason.MODEL_ERROR
            message[i] = str(exc)
            continue
        except Exception as exc:  # a failed point, not a failed sweep
            reason[i] = Reason.MODEL_ERROR
            message[i] = Reason.MODEL_ERROR.describe(f"{type(exc).__name__}: {exc}")
            continue
        values: Mapping[str, Any] = res
        if isinstance(res, tuple) and len(res) == 2 and isinstance(res[1], (str, Reason)):
            values, why = res
            if isinstance(why, Reason):
                if why is not Reason.SUCCESS:
                    reason[i] = int(why)
                    message[i] = why.describe(why.label.replace("_", " "))
            elif why:
                reason[i] = Reason.MODEL_ERROR
                message[i] = why
        for m in metrics:
            if m in values:
                out[m][i] = float(values[m])
    return BatchResult(out, reason, tuple(message))


def pointwise(fn: Callable[..., Any], metrics: Sequence[str]) -> Callable[[Mapping[str, np.ndarray]], BatchResult]:
    """Turn ``fn(**point) -> {metric: value}`` into a batch evaluator (returning a :class:`BatchResult`).

    An exception raised at a point marks that point failed with :attr:`Reason.MODEL_ERROR
    <aquarom.results.Reason.MODEL_ERROR>` and the exception's text (the sweep goes on); an
    :class:`~aquarom.errors.IntegrationError` (``result.raise_for_status()``) keeps its own
    ``reason``. ``fn`` may also return ``(metrics, why)``: a non-empty message (a model error) or a
    :class:`~aquarom.results.Reason` reports a failure. The result is picklable when ``fn`` is (a
    module-level function), so it works with the process and Dask executors.
    """
    return functools.partial(_point_call, fn, tuple(metrics))


def evaluate_chunk(
    evaluate: BatchEvaluator,
    metrics: tuple[str, ...],
    grid_axes: tuple[tuple[str, np.ndarray], ...],
    start: int,
    stop: int,
) -> ChunkResult:
    """Runs in the worker: rebuild the chunk's points, evaluate, check the contract.

    Parameters
    ----------
    evaluate:
        The batch evaluator.
    metrics:
        The metric names it must return.
    grid_axes:
        ``((name, values), ...)`` of the grid, values in each axis's unit [SI].
    start:
        First flat index of the chunk [-].
    stop:
        One past its last flat index [-].
    """
    shape = tuple(v.size for _, v in grid_axes)
    idx = np.unravel_index(np.arange(start, stop), shape)
    points = {name: values[i] for (name, values), i in zip(grid_axes, idx)}
    n = stop - start
    t0 = time.perf_counter()
    batch = as_batch_result(evaluate(points), n, metrics=metrics)
    out = {k: np.asarray(batch.metrics[k], dtype=float) for k in metrics}
    seconds = time.perf_counter() - t0
    return ChunkResult(out, batch.reason, list(batch.message), seconds, point_warnings(batch.info, n))


def run_chunk(evaluate_range: Callable[[int, int], ChunkResult], item: tuple[int, int, int]) -> tuple[int, ChunkResult]:
    """The job a worker runs: ``item = (chunk index, start, stop)`` -> ``(index, ChunkResult)``.

    Parameters
    ----------
    evaluate_range:
        ``evaluate_range(start, stop)``: the chunk's results from its flat index range [-].
    item:
        ``(chunk index, start, stop)`` [-].
    """
    i, start, stop = item
    return i, evaluate_range(start, stop)


@dataclass
class Sweep:
    """A sweep of a batch evaluator over an N-D grid.

    Parameters
    ----------
    axes:
        ``{name: values}`` (SI units) or a :class:`Grid`, or a sequence of :class:`Axis`.
    evaluate:
        The batch evaluator (see the module docstring).
    metrics:
        Names of the metrics ``evaluate`` returns (each becomes a variable).
    metric_units:
        ``{metric: unit}`` for the dataset's attributes.
    units:
        ``{axis: unit}`` when ``axes`` is a plain mapping.
    inputs:
        Everything besides the axes that defines the results (model, parameters,
        gait, strokes...): JSON-friendly; stored in the manifest and the
        dataset's attributes, and part of the store's fingerprint.
    attrs:
        Extra descriptive attributes (title, command line); not fingerprinted.
    chunk_size:
        Points per chunk (the unit of storage, resumption and parallel work).
    """

    axes: Any
    evaluate: BatchEvaluator
    metrics: Sequence[str]
    metric_units: Mapping[str, str] = field(default_factory=dict)
    units: Mapping[str, str] = field(default_factory=dict)
    inputs: Mapping[str, Any] = field(default_factory=dict)
    attrs: Mapping[str, Any] = field(default_factory=dict)
    chunk_size: int = 256
    grid: Grid = field(init=False)

    def __post_init__(self) -> None:
        if isinstance(self.axes, Grid):
            self.grid = self.axes
        elif isinstance(self.axes, Mapping):
            self.grid = Grid.from_mapping(self.axes, self.units)
        else:
            self.grid = Grid(tuple(self.axes))
        self.metrics = tuple(self.metrics)
        if not self.metrics:
            raise ParameterError("a sweep needs at least one metric")
        reserved = set(RESERVED) | set(self.grid.names)
        clash = [m for m in self.metrics if m in reserved]
        if clash:
            raise ParameterError(
                f"metric name {clash[0]!r} clashes with an axis or a reserved name ({', '.join(RESERVED)})"
            )
        if len(set(self.metrics)) != len(self.metrics):
            raise ParameterError("metric names must be unique")
        if int(self.chunk_size) < 1:
            raise ParameterError(f"chunk_size = {self.chunk_size} must be >= 1")
        if not callable(self.evaluate):
            raise ParameterError("evaluate must be a callable batch evaluator")

    # -- sizing ------------------------------------------------------------------------
    @property
    def size(self) -> int:
        """Points in the grid."""
        return self.grid.size

    def estimate_bytes(self) -> int:
        """Memory of the assembled result [bytes] (see :func:`~aquarom.sweeps.grid.estimate_bytes`)."""
        return estimate_bytes(self.grid, len(self.metrics))

    # -- what a worker gets ------------------------------------------------------------------
    def chunk_job(self) -> Callable[[tuple[int, int, int]], tuple[int, ChunkResult]]:
        """The picklable job sent to workers: ``job((i, start, stop)) -> (i, ChunkResult)``."""
        axes_payload = tuple((a.name, a.values) for a in self.grid.axes)
        evaluate_range = functools.partial(evaluate_chunk, self.evaluate, tuple(self.metrics), axes_payload)
        return functools.partial(run_chunk, evaluate_range)

    def _preferred_pool(self) -> str:
        """Local processes for a picklable :func:`pointwise` Python function (it holds the GIL), else threads."""
        if isinstance(self.evaluate, functools.partial) and self.evaluate.func is _point_call:
            try:
                pickle.dumps(self.evaluate)
            except Exception:
                return "threads"
            return "processes"
        return "threads"

    # -- running --------------------------------------------------------------------------
    def run(
        self,
        store: str | Path | None = None,
        *,
        executor: str | Executor = "auto",
        workers: int | None = None,
        scheduler: str | None = None,
        progress: Callable[[SweepProgress], None] | None = None,
        memory_limit: int | None = None,
        max_chunks: int | None = None,
    ) -> Any:
        """Evaluate every pending chunk; return the :class:`xarray.Dataset`.

        Parameters
        ----------
        store:
            Directory of the durable chunk store (created, or resumed if it holds
            the same sweep). ``None`` keeps results in memory only.
        executor:
            ``"auto"`` (default: Dask if ``scheduler`` is given, else local processes for a
            picklable :func:`pointwise` Python function -- which holds the GIL -- and local
            threads for any other batch evaluator, e.g. a compiled GIL-free batch),
            ``"serial"``, ``"threads"``, ``"processes"``, ``"dask"``, a ``tcp://``
            scheduler address, or an :class:`Executor`.
        workers:
            Local workers (default: the number of CPUs).
        scheduler:
            Dask scheduler address (with ``executor="dask"`` or ``"auto"``).
        progress:
            Called with a :class:`SweepProgress` after each stored chunk (and once at the start).
        memory_limit:
            Refuse grids whose result exceeds this size [bytes] (default
            :func:`~aquarom.sweeps.grid.default_memory_limit`).
        max_chunks:
            Stop after evaluating this many chunks [-] (tests, budgets); the rest stay pending.

        A stored chunk in which the evaluator left points :attr:`~aquarom.results.Reason.NOT_RUN`
        is evaluated again on resume.

        Raises
        ------
        ParameterError: the grid does not fit in ``memory_limit`` (before anything is written).
        StoreError: ``store`` holds a different sweep.
        SweepInterrupted: Ctrl-C; finished chunks are stored.
        """
        check_memory(self.grid, len(self.metrics), memory_limit)
        ranges = self.grid.chunks(int(self.chunk_size))
        n = self.grid.size
        cs: ChunkStore | None = None
        if store is not None:
            cs = ChunkStore.open(
                store,
                self.grid,
                self.metrics,
                chunk_size=int(self.chunk_size),
                inputs=self.inputs,
                metric_units=self.metric_units,
                attrs=self.attrs,
            )
            ranges = cs.chunk_ranges()  # the stored chunking wins on resume
        done = cs.done() if cs is not None else set()
        metrics = {k: np.full(n, np.nan) for k in self.metrics}
        reason = np.full(n, Reason.NOT_RUN, np.int16)
        message = np.full(n, "", dtype=object)
        warns = np.full(n, "", dtype=object)
        if cs is not None and done:
            metrics, reason, message = cs.assemble()
            warns = cs.assemble_warnings()
            for i in sorted(done):  # a chunk with points the evaluator did not run is redone whole
                start, stop = ranges[i]
                if np.any(reason[start:stop] == Reason.NOT_RUN):
                    done.discard(i)
                    reason[start:stop] = Reason.NOT_RUN
                    message[start:stop] = ""
                    warns[start:stop] = ""
                    for k in self.metrics:
                        metrics[k][start:stop] = np.nan
        resumed = int(np.count_nonzero(reason != Reason.NOT_RUN))
        todo = [i for i in range(len(ranges)) if i not in done]
        if max_chunks is not None:
            todo = todo[: max(0, int(max_chunks))]
        ex = make_executor(executor, workers=workers, scheduler=scheduler, prefer=self._preferred_pool())
        own = not isinstance(executor, Executor)
        job = self.chunk_job()
        t0 = time.perf_counter()
        finished = resumed
        causes: Counter[str] = _failure_counts(reason)
        compute_s = 0.0
        todo_points = sum(ranges[i][1] - ranges[i][0] for i in todo)

        def report() -> None:
            if progress is None:
                return
            elapsed = time.perf_counter() - t0
            new = finished - resumed
            remaining = todo_points - new
            eta = (elapsed / new) * remaining if new > 0 else float("nan")
            progress(
                SweepProgress(finished, sum(causes.values()), n, resumed, elapsed, eta, dict(causes.most_common()))
            )

        report()
        try:
            for i, res in _dispatch(ex, job, ranges, todo):
                compute_s += res.seconds
                start, stop = ranges[i]
                if cs is not None:
                    cs.write_chunk(i, res.metrics, res.reason, res.message, warnings=res.warnings)
                for k in self.metrics:
                    metrics[k][start:stop] = res.metrics[k]
                reason[start:stop] = res.reason
                message[start:stop] = res.message
                warns[start:stop] = list(res.warnings) or ""
                finished += int(np.count_nonzero(res.reason != Reason.NOT_RUN))
                causes.update(_failure_counts(res.reason))
                report()
        except KeyboardInterrupt:
            where = f" in {cs.path}" if cs is not None else " (in memory only: not kept)"
            raise SweepInterrupted(
                f"sweep interrupted: {finished:,} of {n:,} points done{where}; run the same command again to resume",
                finished,
                n,
                cs.path if cs is not None else None,
            ) from None
        except AquaromError:
            raise
        except Exception as exc:
            raise AquaromError(
                f"the sweep's evaluator raised {type(exc).__name__}: {exc} (finished chunks are kept"
                f"{' in ' + str(cs.path) if cs is not None else ''})"
            ) from exc
        finally:
            if own:
                ex.close()
        elapsed = time.perf_counter() - t0
        run_info = {
            **ex.describe(),
            "chunks": len(ranges),
            "chunk_size": int(ranges[0][1] - ranges[0][0]) if ranges else 0,
            "points_this_run": finished - resumed,
            "points_resumed": resumed,
            "wall_s": elapsed,
            "evaluator_s": compute_s,
        }
        return to_dataset(
            self.grid,
            metrics,
            reason,
            message,
            metric_units=self.metric_units,
            inputs=self.inputs,
            attrs=self.attrs,
            run=run_info,
            warnings=warns,
        )


def _failure_counts(reason: np.ndarray) -> Counter[str]:
    """Failed points counted by cause (neither successes nor pending points)."""
    r = np.asarray(reason)
    bad = r[(r != Reason.SUCCESS) & (r != Reason.NOT_RUN)]
    codes, counts = np.unique(bad, return_counts=True)
    return Counter({Reason(int(c)).label: int(k) for c, k in zip(codes, counts)})


def _dispatch(
    ex: Executor,
    job: Callable[[tuple[int, int, int]], tuple[int, ChunkResult]],
    ranges: Sequence[tuple[int, int]],
    todo: Sequence[int],
) -> Iterator[tuple[int, ChunkResult]]:
    """Submit ``(i, start, stop)`` jobs; yield ``(i, result)`` as they finish."""
    for _, (i, res) in ex.imap_unordered(job, [(i, *ranges[i]) for i in todo]):
        yield i, res
