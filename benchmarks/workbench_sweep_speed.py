"""Speed of the gait-design sweep: a 100 x 100 grid of 10-stroke SC rowing simulations.

Target (issue #4): <= 10 s on the 2-core machine, with the achieved simulations
per second. Measured in the same run:

* ``sweep``    -- the full workbench path: ``Sweep`` + ``SwimEvaluator`` (gait copies,
  validation), the compiled multi-threaded batch, durable chunk files (fsync'd)
  in a temporary store, and the assembled xarray Dataset;
* ``batch``    -- the swimmer's ``simulate_batch`` alone on the same 10 000 gaits
  (the engine's overhead is the difference);
* ``loop``     -- the baseline: a plain Python loop over ``simulate`` on a random
  subsample of the same grid, extrapolated to simulations per second.

Usage: python benchmarks/workbench_sweep_speed.py [--n 100] [--repeats 3] [--subsample 100]
(compile time of the first call is excluded and printed separately).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100, help="grid points per axis")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--subsample", type=int, default=100, help="points of the serial simulate() baseline")
    ap.add_argument("--strokes", type=int, default=10)
    args = ap.parse_args()

    import aquarom.swimmer as sw
    from aquarom.sweeps import Axis, Grid, Sweep
    from aquarom.swimmer.workbench.evaluators import SwimEvaluator, metric_names
    from aquarom.swimmer.workbench.model import base_gait, base_params, resolve

    gait, params = base_gait("rowing"), base_params("trident")
    periods = np.linspace(0.25, 5.0, args.n)
    duties = np.linspace(0.15, 0.85, args.n)
    t0 = time.perf_counter()
    sw.simulate_batch(params, [gait], model="sc", strokes=args.strokes)  # compile
    compile_s = time.perf_counter() - t0
    targets = (resolve("period", gait, params), resolve("duty", gait, params))
    ev = SwimEvaluator(gait, params, targets, model="sc", strokes=args.strokes)
    n_points = args.n * args.n

    ev1 = SwimEvaluator(gait, params, targets, model="sc", strokes=args.strokes, threads=1)
    grid = Grid((Axis("period", periods, "s"), Axis("duty", duties, "-")))
    configs = {
        "threads x 1-thread batches, chunk 200 (CLI default)": (ev1, "threads", 200),
        "serial chunks x multi-threaded batch, chunk 500": (ev, "serial", 500),
    }
    timings: dict[str, list[float]] = {k: [] for k in configs}
    failed = 0
    for _ in range(args.repeats):
        for name, (e, kind, cs) in configs.items():
            with tempfile.TemporaryDirectory() as d:
                s = Sweep(grid, evaluate=e, metrics=list(metric_names()), chunk_size=cs)
                t = time.perf_counter()
                ds = s.run(f"{d}/store", executor=kind)
                timings[name].append(time.perf_counter() - t)
                failed = int(ds.attrs["n_failed"])
    sweep_s = timings[next(iter(configs))]

    P, D = np.meshgrid(periods, duties, indexing="ij")
    gaits = [gait.replace(period=float(p), duty=float(q)) for p, q in zip(P.ravel(), D.ravel())]
    batch_s = []
    for _ in range(args.repeats):
        t = time.perf_counter()
        sw.simulate_batch(params, gaits, model="sc", strokes=args.strokes)
        batch_s.append(time.perf_counter() - t)

    rng = np.random.default_rng(0)
    pick = rng.choice(n_points, size=min(args.subsample, n_points), replace=False)
    t = time.perf_counter()
    for i in pick:
        sw.simulate(params, gaits[i], model="sc", strokes=args.strokes)
    loop_rate = pick.size / (time.perf_counter() - t)

    med_sweep, med_batch = statistics.median(sweep_s), statistics.median(batch_s)
    print(
        f"grid: {args.n} x {args.n} = {n_points} SC simulations of {args.strokes} strokes (rowing, period 0.25-5 s x duty 0.15-0.85); failed points: {failed}"
    )
    print(f"compile (first call, excluded): {compile_s:.2f} s")
    for name, ts in timings.items():
        m = statistics.median(ts)
        print(
            f"sweep [{name}], durable store: median {m:.2f} s over {args.repeats}: {n_points / m:.0f} sims/s  [target <= 10 s]"
        )
    print(
        f"simulate_batch alone              median {med_batch:.2f} s: {n_points / med_batch:.0f} sims/s  (CLI-default sweep / batch: {med_sweep / med_batch:.2f})"
    )
    print(
        f"baseline: serial loop over simulate() on {pick.size} random points: {loop_rate:.0f} sims/s -> full grid would take {n_points / loop_rate:.1f} s"
    )
    print(f"ratio sweep / serial loop: {n_points / med_sweep / loop_rate:.2f} x")


if __name__ == "__main__":
    main()
