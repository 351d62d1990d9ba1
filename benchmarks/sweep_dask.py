"""Speed of a swimmer sweep on a real Dask cluster against the local thread executor (issue #17).

The issue's sweep (period 0.25..5 s x duty 0.15..0.85, 10 strokes of SC rowing from rest, 40 x 40
points by default), run in one process invocation three ways:

* ``threads``   -- locally, the thread executor with one thread per core (the CLI's default);
* ``dask x1``   -- a cluster of ``dask scheduler`` + 1 ``dask worker --nthreads 1 --no-nanny`` process;
* ``dask x2``   -- the same with 2 worker processes.

Every run writes its chunks to a fresh temporary store, as the CLI does. Each configuration is
timed ``--repeats`` times and the median is reported (points/s, and the speed-ups ``x2/x1`` and
``x2/threads``). Excluded and stated: starting the cluster, connecting the client, and one small
warm-up sweep per cluster (each worker process loads the compiled kernels from numba's cache on
its first chunk). Also printed: how much of the time each slot (thread or worker) had a chunk in
progress, and the chunks' summed wall time (against the workers' CPU seconds it shows how much of
a core each got: the machine is shared). Targets from the issue on the 2-core machine: ``x2/x1 >= 1.7`` and
``x2/threads >= 0.85``.

Usage: python benchmarks/sweep_dask.py [--n 40] [--strokes 10] [--chunk-size 100] [--repeats 3]
(run with the library on PYTHONPATH; the workers get the same PYTHONPATH).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "sweeps"))
from _timing import timed  # noqa: E402
from daskcluster import ProcessCluster  # noqa: E402


def uptime() -> str:
    """The load average line of ``uptime`` (the machine is shared)."""
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True, timeout=5).stdout.strip()
    except Exception:  # pragma: no cover
        return "?"


def make_sweep(n: int, strokes: int, chunk_size: int) -> Any:
    """The issue's period x duty sweep as a :class:`~aquarom.sweeps.Sweep` (one-thread batches per chunk)."""
    from aquarom.sweeps import Axis, Grid, Sweep
    from aquarom.swimmer.workbench.evaluators import SwimEvaluator
    from aquarom.swimmer.workbench.model import base_gait, base_params, resolve

    g, p = base_gait("rowing", []), base_params("trident", [])
    targets = (resolve("period", g, p), resolve("duty", g, p))
    ev = SwimEvaluator(g, p, targets, strokes=strokes, threads=1)
    grid = Grid((Axis("period", np.linspace(0.25, 5.0, n), "s"), Axis("duty", np.linspace(0.15, 0.85, n), "-")))
    return Sweep(grid, evaluate=ev, metrics=list(ev.metrics), inputs=ev.describe(), chunk_size=chunk_size)


def cpu_seconds(pids: list[int]) -> float:
    """User + system CPU seconds so far of the given processes."""
    import psutil

    return sum(sum(psutil.Process(pid).cpu_times()[:2]) for pid in pids)


def main() -> None:
    """Run the three configurations and print points/s, the speed-ups and where the CPU went."""
    import distributed

    from aquarom.sweeps import DaskExecutor, ThreadExecutor

    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=40, help="grid points per axis")
    ap.add_argument("--strokes", type=int, default=10)
    ap.add_argument("--chunk-size", type=int, default=100, help="points per chunk (16 chunks at 40 x 40)")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    cores = os.cpu_count() or 1
    sweep = make_sweep(args.n, args.strokes, args.chunk_size)
    n_points = sweep.size
    n_chunks = len(sweep.grid.chunks(args.chunk_size))
    print(f"sweep: {n_points} points ({args.n} x {args.n}), {args.strokes} strokes, chunk size {args.chunk_size}")
    print(f"       ({n_chunks} chunks), {args.repeats} repeats, median; {cores} cores; {uptime()}")
    make_sweep(2, args.strokes, 2).run(executor="serial")  # compile / load numba's cache in this process

    chunk_s: list[float] = []  # per run: seconds the chunks took inside the workers, summed

    def run_with(executor: Any) -> Any:
        with tempfile.TemporaryDirectory() as d:
            ds = sweep.run(Path(d) / "s", executor=executor)
        chunk_s.append(float(json.loads(ds.attrs["run_json"])["evaluator_s"]))
        return ds

    def report(name: str, med: float, times: list[float], cpu: str, slots: int) -> None:
        busy = statistics.median(chunk_s) / (slots * med)
        print(f"{name:<28}: {n_points / med:6.0f} points/s  median {med:.3f} s of {[round(t, 3) for t in times]}")
        print(f"{'':<28}  CPU per run: {cpu}; load {os.getloadavg()[0]:.2f}")
        print(
            f"{'':<28}  chunks in progress {busy:.0%} of the time per slot; chunk wall time, summed "
            f"{statistics.median(chunk_s):.2f} s"
        )
        chunk_s.clear()

    results: dict[str, float] = {}
    c0 = time.process_time()
    med, times, _ = timed(lambda: run_with(ThreadExecutor(cores)), args.repeats)
    results["threads"] = med
    report(
        f"threads ({cores} threads)",
        med,
        times,
        f"this process {(time.process_time() - c0) / args.repeats:.2f} s",
        cores,
    )
    for k in (1, 2):
        with ProcessCluster(k, timeout=120) as cluster, distributed.Client(cluster.address, timeout="60s") as client:
            ex = DaskExecutor(client=client)
            make_sweep(4, args.strokes, 2).run(executor=ex)  # warm-up: every worker loads the kernels
            workers = [p.pid for p in cluster.workers]
            sched = [cluster.scheduler.pid] if cluster.scheduler is not None else []
            w0, s0, c0 = cpu_seconds(workers), cpu_seconds(sched), time.process_time()
            med, times, _ = timed(lambda ex=ex: run_with(ex), args.repeats)
            w, sc, c = (
                (cpu_seconds(workers) - w0) / args.repeats,
                (cpu_seconds(sched) - s0) / args.repeats,
                (time.process_time() - c0) / args.repeats,
            )
            results[f"dask x{k}"] = med
            report(
                f"dask x{k} ({k} worker process{'es' if k > 1 else ''})",
                med,
                times,
                f"workers {w:.2f} s, scheduler {sc:.2f} s, client {c:.2f} s (max in flight {ex.max_inflight})",
                k,
            )
    s21 = results["dask x1"] / results["dask x2"]
    s2t = results["threads"] / results["dask x2"]
    print(f"speed-up dask x2 / dask x1  : {s21:.2f}  (target >= 1.7: {'met' if s21 >= 1.7 else 'MISSED'})")
    print(f"speed-up dask x2 / threads  : {s2t:.2f}  (target >= 0.85: {'met' if s2t >= 0.85 else 'MISSED'})")
    print("excluded: cluster start-up, client connection, one warm-up sweep per cluster;", uptime())


if __name__ == "__main__":
    main()
