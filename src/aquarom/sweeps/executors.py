"""Where a sweep's chunks are evaluated: serially, in threads, in processes, on Dask.

Every executor has one method, :meth:`Executor.imap_unordered`, which calls
``fn(item)`` for each item and yields ``(item, result)`` pairs as they finish,
keeping at most ``max_inflight`` calls outstanding (so a huge grid never sits in
memory as futures). The sweep driver, in the calling process, writes each result
to the store as it arrives: workers never write files.

* :class:`SerialExecutor` -- in the calling thread (debugging; batch evaluators
  that parallelise internally, such as a compiled multi-threaded batch).
* :class:`ThreadExecutor` -- a thread pool; right for evaluators that release the
  GIL (numba ``nogil`` kernels, numpy).
* :class:`ProcessExecutor` -- local processes (``forkserver`` start; the
  evaluator must be picklable: a module-level function or a
  :func:`functools.partial` of one). Workers ignore SIGINT: Ctrl-C reaches the
  driver, which cancels what is pending and keeps what is stored.
* :class:`DaskExecutor` -- a ``dask.distributed`` cluster
  (``DaskExecutor("tcp://host:8786")``, or an existing ``Client``); dask is
  imported only here.

:func:`make_executor` builds one from a name: ``"serial"``, ``"threads"``,
``"processes"``, ``"dask"`` or ``"auto"``, or a ``tcp://`` scheduler address.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import pickle
import signal
import time
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from ..errors import ParameterError

__all__ = [
    "Executor",
    "SerialExecutor",
    "ThreadExecutor",
    "ProcessExecutor",
    "DaskExecutor",
    "make_executor",
    "EXECUTORS",
]

EXECUTORS = ("auto", "serial", "threads", "processes", "dask")


class Executor:
    """Base class: ``imap_unordered(fn, items)`` yields ``(item, fn(item))`` as each finishes."""

    name = "executor"
    workers = 1

    def imap_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[Any, Any]]:
        """Call ``fn(item)`` for every item; yield ``(item, result)`` as each finishes."""
        raise NotImplementedError

    def close(self) -> None:
        """Release workers (idempotent)."""

    def describe(self) -> dict[str, Any]:
        """What ran the chunks (recorded in the dataset's ``run_json``)."""
        return {"executor": self.name, "workers": self.workers}

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class SerialExecutor(Executor):
    """Evaluate chunks one after another in the calling thread."""

    name = "serial"

    def imap_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[Any, Any]]:
        """Call ``fn(item)`` for every item in order, in this thread."""
        for item in items:
            yield item, fn(item)


class _PoolExecutor(Executor):
    """Shared logic of the concurrent.futures pools: bounded submission, cancel on interrupt."""

    def __init__(self, workers: int | None = None, max_inflight: int | None = None) -> None:
        self.workers = int(workers or os.cpu_count() or 1)
        if self.workers < 1:
            raise ParameterError(f"workers = {workers} must be >= 1")
        self.max_inflight = int(max_inflight or 2 * self.workers)
        self._pool: cf.Executor | None = None

    def _make_pool(self) -> cf.Executor:  # pragma: no cover - abstract
        raise NotImplementedError

    def imap_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[Any, Any]]:
        """Keep at most ``max_inflight`` calls in the pool; yield each as it finishes (cancel the rest on error)."""
        if self._pool is None:
            self._pool = self._make_pool()
        pool = self._pool
        it = iter(items)
        pending: dict[cf.Future, Any] = {}
        try:
            for item in it:
                pending[pool.submit(fn, item)] = item
                if len(pending) >= self.max_inflight:
                    break
            while pending:
                done, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    item = pending.pop(fut)
                    result = fut.result()
                    nxt = next(it, _END)
                    if nxt is not _END:
                        pending[pool.submit(fn, nxt)] = nxt
                    yield item, result
        except BaseException:
            for fut in pending:
                fut.cancel()
            self.close(wait=False)
            raise

    def close(self, wait: bool = True) -> None:
        """Shut the pool down (``wait``: for the running calls), cancelling what is queued."""
        if self._pool is not None:
            self._pool.shutdown(wait=wait, cancel_futures=True)
            self._pool = None


_END = object()


class ThreadExecutor(_PoolExecutor):
    """A local thread pool (``workers`` threads, default the number of CPUs)."""

    name = "threads"

    def _make_pool(self) -> cf.Executor:
        return cf.ThreadPoolExecutor(max_workers=self.workers, thread_name_prefix="aquarom-sweep")


def _ignore_sigint() -> None:  # pragma: no cover - runs in workers
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class ProcessExecutor(_PoolExecutor):
    """Local worker processes (``forkserver`` start method; picklable evaluators only).

    Parameters
    ----------
    workers:
        Worker processes [-] (default: the number of CPUs).
    max_inflight:
        Most chunks submitted at once [-] (default: 2 x ``workers``).
    start_method:
        The :mod:`multiprocessing` start method.
    """

    name = "processes"

    def __init__(
        self, workers: int | None = None, max_inflight: int | None = None, start_method: str = "forkserver"
    ) -> None:
        super().__init__(workers, max_inflight)
        self.start_method = start_method

    def _make_pool(self) -> cf.Executor:
        return cf.ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context(self.start_method),
            initializer=_ignore_sigint,
        )

    def imap_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[Any, Any]]:
        """As the thread pool, after checking that ``fn`` can be sent to the workers."""
        try:
            pickle.dumps(fn)
        except Exception as exc:
            raise ParameterError(
                f"the evaluator {fn!r} cannot be sent to worker processes ({exc}); use a module-level function, "
                "or the 'threads' or 'serial' executor"
            ) from exc
        return super().imap_unordered(fn, items)


class DaskExecutor(Executor):
    """Chunks on a ``dask.distributed`` cluster.

    Parameters
    ----------
    address:
        Scheduler address, e.g. ``"tcp://10.0.0.5:8786"``; ``None`` with ``client``.
    client:
        An existing ``distributed.Client`` (e.g. of a ``LocalCluster``); not closed by :meth:`close`.
    max_inflight:
        Most chunks submitted at once [-] (default 2 x the cluster's threads, followed as workers come
        and go: re-read from the scheduler at most every ``refresh_s`` seconds while chunks finish).
    timeout:
        How long to wait for the scheduler [s].
    refresh_s:
        Least interval [s] between two looks at the cluster's thread count (default 0.5).

    Workers may join or leave mid-sweep: a joining worker gets chunks (the number in flight grows
    with the cluster), and the chunks a lost worker held are run again elsewhere by the scheduler.
    A cluster with no worker left keeps the sweep waiting until one joins (Ctrl-C keeps what is
    stored). Workers never write files: results come back to the client, which stores them.
    """

    name = "dask"

    def __init__(
        self,
        address: str | None = None,
        *,
        client: Any = None,
        max_inflight: int | None = None,
        timeout: float = 10.0,
        refresh_s: float = 0.5,
    ) -> None:
        try:
            import distributed
        except ImportError as exc:  # pragma: no cover - optional dependency
            raise ParameterError("the dask executor needs 'distributed': pip install 'aquarom[sweeps]'") from exc
        if client is None and address is None:
            raise ParameterError(
                "the dask executor needs a scheduler address (--scheduler tcp://host:port) or a client"
            )
        self._owns = client is None
        if client is None:
            try:
                client = distributed.Client(address, timeout=f"{float(timeout)}s")
            except Exception as exc:
                raise ParameterError(f"cannot connect to the Dask scheduler {address!r}: {exc}") from exc
        self.client = client
        self.address = address or getattr(client.scheduler, "address", "?")
        self._fixed_inflight = max_inflight is not None
        self.refresh_s = float(refresh_s)
        self._looked = float("-inf")
        self.workers = 1
        self.max_inflight = int(max_inflight or 2)
        self._inflight()

    def _inflight(self) -> int:
        """How many chunks may be out now: ``max_inflight`` as given, else 2 x the cluster's threads now."""
        now = time.monotonic()
        if now - self._looked >= self.refresh_s and self.client is not None:
            self._looked = now
            try:
                threads = int(sum(self.client.nthreads().values()))
            except Exception:  # pragma: no cover - a scheduler gone away: keep the last count
                threads = 0
            if threads > 0:  # no worker now: keep the last count (the chunks wait for one to join)
                self.workers = threads
                if not self._fixed_inflight:
                    self.max_inflight = 2 * threads
        return self.max_inflight

    def describe(self) -> dict[str, Any]:
        """The executor, its threads and the scheduler's address."""
        return {"executor": self.name, "workers": self.workers, "scheduler": str(self.address)}

    def imap_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[Any, Any]]:
        """Submit at most ``max_inflight`` chunks to the cluster; yield each as it completes."""
        import distributed

        client = self.client
        if client is None:
            raise ParameterError("this Dask executor is closed; make a new one")
        it = iter(items)
        pending: dict[Any, Any] = {}
        ac = distributed.as_completed()
        try:
            for item in it:
                fut = client.submit(fn, item, pure=False)
                pending[fut.key] = (fut, item)
                ac.add(fut)
                if len(pending) >= self._inflight():
                    break
            exhausted = False
            for fut in ac:
                _, item = pending.pop(fut.key)
                result = fut.result()
                while not exhausted and len(pending) < self._inflight():  # top up: workers may have joined
                    nxt = next(it, _END)
                    if nxt is _END:
                        exhausted = True
                        break
                    nf = client.submit(fn, nxt, pure=False)
                    pending[nf.key] = (nf, nxt)
                    ac.add(nf)
                yield item, result
                fut.release()
        except BaseException:
            for f, _ in pending.values():
                f.cancel()
            raise

    def close(self) -> None:
        """Close the client this executor connected (not one it was given)."""
        if self._owns and self.client is not None:
            try:
                self.client.close()
            finally:
                self.client = None


def make_executor(
    kind: str | Executor | None = "auto",
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    prefer: str = "threads",
) -> Executor:
    """An executor by name.

    ``"auto"`` (default): the Dask executor when ``scheduler`` is given, else a
    local pool of ``prefer`` (``"threads"`` or ``"processes"``; an evaluator
    that parallelises internally prefers ``"serial"``). A ``tcp://`` string is a
    scheduler address.
    """
    if isinstance(kind, Executor):
        return kind
    kind = (kind or "auto").strip()
    if kind.startswith(("tcp://", "tls://", "ucx://", "inproc://")):
        scheduler, kind = kind, "dask"
    if kind == "auto":
        kind = "dask" if scheduler else prefer
    if kind == "serial":
        return SerialExecutor()
    if kind == "threads":
        return ThreadExecutor(workers)
    if kind == "processes":
        return ProcessExecutor(workers)
    if kind == "dask":
        return DaskExecutor(scheduler)
    raise ParameterError(
        f"executor = {kind!r} is not valid: must be one of {', '.join(EXECUTORS)} or a tcp:// scheduler address"
    )
