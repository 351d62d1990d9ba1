"""Model-agnostic N-D parameter sweeps: grids, executors, durable chunked stores, heat maps.

Any model can be swept: give a *batch evaluator* ``evaluate(points) -> BatchResult``
(``points``: ``{name: (n,)}`` arrays; the result: the core
:class:`aquarom.results.BatchResult`, ``metrics[name]`` of shape ``(n,)`` and a
:class:`~aquarom.results.Reason` and a message per point; see
:mod:`aquarom.optimize.evaluator`), or wrap a per-point function with :func:`pointwise`::

    import numpy as np
    from aquarom.sweeps import Sweep, failures, pointwise, save_dataset

    def bowl(a, b):                       # any model: a closed form, an AQUA run, ...
        return {"f": (a - 1) ** 2 + (b + 2) ** 2}

    sweep = Sweep({"a": np.linspace(-3, 3, 61), "b": np.linspace(-4, 0, 41)},
                  evaluate=pointwise(bowl, ["f"]), metrics=["f"])
    ds = sweep.run("bowl.sweep", executor="threads")   # resumable chunk store
    save_dataset(ds, "bowl.nc")                         # or bowl.zarr
    failures(ds)                                        # {} here; e.g. {"max_steps": 3} when runs fail

The result is an :class:`xarray.Dataset`: one dimension per axis, one variable
per metric, a ``reason`` (the :class:`~aquarom.results.Reason` code: ``success``,
``not_run`` for a pending point, or the cause of a failure), the derived ``status``
(0 pending, 1 success, 2 failed) and a ``message`` per point, the inputs in the
attributes. Failed points stay in the dataset (NaN metrics, their reason) and
:func:`heatmap` draws them as failed; :func:`failures` counts them by cause.
The older evaluator return value ``(metrics, status, message)`` is still accepted.

Executors (:mod:`aquarom.sweeps.executors`): ``serial``, ``threads``,
``processes``, ``dask`` (``scheduler="tcp://host:port"``). Durability
(:mod:`aquarom.sweeps.store`): every finished chunk is one atomically written
file; an interrupted sweep resumes where it stopped, recomputing nothing.
"""

from __future__ import annotations

from ..optimize.evaluator import BatchEvaluator, as_batch_result
from ..results import BatchResult, Reason
from .engine import ChunkResult, Sweep, SweepInterrupted, SweepProgress, normalise_status, pointwise
from .executors import DaskExecutor, Executor, ProcessExecutor, SerialExecutor, ThreadExecutor, make_executor
from .grid import (
    Axis,
    Grid,
    check_memory,
    default_memory_limit,
    estimate_bytes,
    format_bytes,
    parse_bytes,
    parse_values,
    parse_vary,
)
from .output import (
    best_point,
    check_output_path,
    counts,
    dataset_from_store,
    failures,
    inputs_of,
    open_dataset,
    reasons_of,
    save_dataset,
    to_dataset,
    warning_counts,
)
from .plot import heatmap, select_plane
from .store import STATUS_FAILED, STATUS_PENDING, STATUS_SUCCESS, ChunkStore

__all__ = [
    "Axis",
    "Grid",
    "Sweep",
    "SweepProgress",
    "SweepInterrupted",
    "BatchResult",
    "BatchEvaluator",
    "Reason",
    "ChunkResult",
    "as_batch_result",
    "pointwise",
    "normalise_status",
    "parse_values",
    "parse_vary",
    "estimate_bytes",
    "check_memory",
    "default_memory_limit",
    "format_bytes",
    "parse_bytes",
    "Executor",
    "SerialExecutor",
    "ThreadExecutor",
    "ProcessExecutor",
    "DaskExecutor",
    "make_executor",
    "ChunkStore",
    "STATUS_PENDING",
    "STATUS_SUCCESS",
    "STATUS_FAILED",
    "to_dataset",
    "warning_counts",
    "save_dataset",
    "open_dataset",
    "dataset_from_store",
    "check_output_path",
    "inputs_of",
    "counts",
    "failures",
    "best_point",
    "reasons_of",
    "heatmap",
    "select_plane",
]
