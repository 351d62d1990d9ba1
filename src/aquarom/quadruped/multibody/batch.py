"""Many multibody runs at once, over worker processes: :func:`simulate_batch`.

MuJoCo's ``mjData`` and the loop's state are per run, and the fused loop holds the GIL
while it steps (it calls MuJoCo from compiled code), so the parallel unit is a process:
each worker runs :func:`~.sim.simulate` on its share of the runs and sends the
:class:`~.results.QuadrupedResult` back. A run is deterministic, so a batch's results are
the single runs' results, bit for bit, whatever the number of workers or their order.

A warning a run raises (the soil's bearing limit, a step above the accuracy band) is raised in
its worker, where nobody sees it: each run records its warnings in ``result.info["warnings"]``
(``[{"category": "aquarom.errors.PhysicalLimitWarning", "message": ...}]``) and
:func:`simulate_batch` warns them again in the caller, once each, naming the run.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import inspect
import multiprocessing
import os
import pickle
import signal
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

from ...errors import ParameterError, recorded_warnings, warning_category
from .results import QuadrupedResult
from .sim import simulate

__all__ = ["simulate_batch"]

#: keyword arguments of :func:`~.sim.simulate` that a batch run may set (not ``progress``: a
#: callback does not cross processes)
_ALLOWED = tuple(n for n in inspect.signature(simulate).parameters if n not in ("progress", "robot", "options"))


def _ignore_sigint() -> None:  # pragma: no cover - runs in the workers
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _reemit(records: Sequence[Mapping[str, str]], where: str, *, stacklevel: int = 3) -> None:
    """Warn each record again in this process, its text prefixed with ``where`` (the run it came from)."""
    for rec in records:
        warnings.warn(f"{where}: {rec['message']}", warning_category(rec["category"]), stacklevel=stacklevel)


def _one(kwargs: dict[str, Any]) -> QuadrupedResult:
    res, caught = recorded_warnings(simulate, **kwargs)
    if not caught:
        return res
    return dataclasses.replace(res, info={**res.info, "warnings": caught})


def _describe_run(i: int, run: Mapping[str, Any]) -> str:
    """``runs[i] (soil='soft_clay', duration=0.4)``: the run's own arguments, each value shortened."""
    parts = []
    for k, v in run.items():
        text = repr(v)
        parts.append(f"{k}={text if len(text) <= 40 else text[:37] + '...'}")
    return f"runs[{i}]" + (f" ({', '.join(parts)})" if parts else "")


def simulate_batch(
    runs: Sequence[Mapping[str, Any]],
    *,
    workers: int | None = None,
    start_method: str = "forkserver",
    **common: Any,
) -> list[QuadrupedResult]:
    """Run :func:`~.sim.simulate` once per entry of ``runs``, in worker processes.

    Parameters
    ----------
    runs:
        ``n`` mappings of :func:`~.sim.simulate`'s keyword arguments (``params``, ``gait``,
        ``soil``, ``duration`` or ``cycles``, ``solver``, ``servo``, ``drag``, ``ramp_time``, ...),
        each over ``common``: ``simulate_batch([{"soil": "firm_mud"}, {"soil": "soft_clay"}],
        gait=g, duration=2.0)``. Every value must pickle (a gait object, a preset name).
    workers:
        Worker processes [-] (default: ``min(n, os.cpu_count())``); ``1`` runs them one after
        the other in this process (no pickling). The results do not depend on it.
    start_method:
        The :mod:`multiprocessing` start method of the workers [-] (``"forkserver"``, ``"spawn"``;
        ``"fork"`` is refused: the parent may hold MuJoCo and numba state).
    common:
        Keyword arguments shared by every run.

    Returns
    -------
    list of QuadrupedResult
        ``n`` results in the order of ``runs``, each equal to ``simulate(**{**common, **run})``
        (a failed run is a failed result with its reason, the others are unaffected). A run that
        warned has its warnings in ``info["warnings"]``; each is warned again here, once, prefixed
        with the run (``runs[1] (soil='soft_clay'): foot LF's load peaks at ...``), whether the run
        went to a worker process or not.

    Raises
    ------
    ParameterError
        Before anything runs: an unknown argument name, an empty ``runs``, a bad ``workers``
        or ``start_method``, or a value that does not pickle.
    """
    if isinstance(runs, Mapping) or not isinstance(runs, Sequence) or len(runs) == 0:
        raise ParameterError(f"runs = {runs!r} is not valid: must be a non-empty sequence of keyword mappings")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ParameterError(f"workers = {workers!r} is not valid: must be a positive integer or None")
    if start_method not in ("forkserver", "spawn"):
        raise ParameterError(f"start_method = {start_method!r} is not valid: must be 'forkserver' or 'spawn'")
    jobs = []
    for i, run in enumerate(runs):
        if not isinstance(run, Mapping):
            raise ParameterError(f"runs[{i}] = {run!r} is not valid: must be a mapping of simulate() arguments")
        kw = {**common, **run}
        bad = sorted(set(kw) - set(_ALLOWED))
        if bad:
            raise ParameterError(
                f"runs[{i}]: {', '.join(bad)} is not a simulate_batch argument (valid: {', '.join(_ALLOWED)})"
            )
        jobs.append(kw)
    n_workers = min(len(jobs), os.cpu_count() or 1) if workers is None else min(workers, len(jobs))
    if n_workers == 1:
        return _reemit_all([_one(kw) for kw in jobs], runs)
    for i, kw in enumerate(jobs):
        try:
            pickle.dumps(kw)
        except Exception as exc:
            raise ParameterError(f"runs[{i}] cannot be sent to a worker process ({exc}); use workers=1") from exc
    ctx = multiprocessing.get_context(start_method)
    with cf.ProcessPoolExecutor(max_workers=n_workers, mp_context=ctx, initializer=_ignore_sigint) as pool:
        out = list(pool.map(_one, jobs))
    return _reemit_all(out, runs)


def _reemit_all(results: list[QuadrupedResult], runs: Sequence[Mapping[str, Any]]) -> list[QuadrupedResult]:
    for i, (res, run) in enumerate(zip(results, runs)):
        _reemit(res.info.get("warnings", ()), _describe_run(i, run), stacklevel=4)
    return results
