"""Swimmer models: compiled kernels against a plain numpy + solve_ivp baseline, measured in the same run.

Usage::

    .venv/bin/python benchmarks/swimmer_speed.py            # full (about 3-6 minutes on 2 cores)
    .venv/bin/python benchmarks/swimmer_speed.py --quick    # fewer repeats, shorter accuracy reference

Prints medians and ratios:

* a single 10-stroke SC simulation (Table I, rowing gait, default tolerances): the baseline is the
  same model written in plain numpy (``aquarom.swimmer.reference``, Newton-Euler with the joints as
  constraints) under ``scipy.integrate.solve_ivp`` (``backend="reference"``: RK45, same tolerances,
  restarted at the gait's corners); the compiled path is ``aquarom.swimmer.simulate`` (end to end,
  result object included) and its kernel alone;
* the three-link SC fast path (``aquarom.swimmer.kernels.sc3``, unrolled) against the generic N-link
  path on the same simulations (the fast path is kept only while it pays at least 1.3x);
* a batch of 1000 different Buehler gaits (random theta_O, theta_max, period, duty) per second, 1 and 2 threads;
* the PF model, single and batch;
* the hybrid SC+PF and Lighthill models: a single 10-stroke simulation (rowing, sinusoid) and a batch
  of 20 Buehler gaits, compiled (the kernels' Dopri5 driver) against ``backend="reference"`` (their
  compiled vector fields under solve_ivp, RK45, the same tolerances) in the same run
  (``--hybrid-only`` runs this section alone);
* numba compile time (a cold cache, in a subprocess), reported apart;
* accuracy: final displacement at the default tolerances against scipy DOP853 at rtol 1e-12 on the
  numpy implementation; energy-balance residuals.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # no spinning BLAS threads stealing the cores
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402

import numpy as np  # noqa: E402
from _timing import timed  # noqa: E402


def cold_compile_seconds() -> float:
    """Seconds to import, compile and run both models once with an empty numba cache (a subprocess)."""
    code = (
        "import time; t=time.perf_counter();"
        "from aquarom.swimmer import simulate, simulate_batch, TRIDENT;"
        "simulate(TRIDENT, 'rowing', strokes=1); simulate_batch(TRIDENT, ['rowing'], strokes=1);"
        "print(time.perf_counter()-t)"
    )
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def random_gaits(n: int, seed: int = 0) -> list:
    """``n`` random Buehler rowing gaits (theta_O, theta_max, period, duty)."""
    from aquarom.swimmer import BuehlerGait

    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        to = rng.uniform(0.0, 30.0)
        tm = rng.uniform(to + 10.0, 80.0)
        out.append(
            BuehlerGait(
                theta_offset=np.radians(to),
                theta_max=np.radians(tm),
                period=rng.uniform(0.5, 3.0),
                duty=rng.uniform(0.15, 0.85),
            )
        )
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats and a 3-stroke accuracy reference")
    ap.add_argument("--hybrid-only", action="store_true", help="only the hybrid and Lighthill section")
    args = ap.parse_args(argv)
    quick = args.quick
    if args.hybrid_only:
        print(f"python {sys.version.split()[0]}, {os.cpu_count()} cores; medians of repeated runs")
        hybrid_section(quick)
        return 0

    from aquarom.integrate import Dopri5, ScipyIVP
    from aquarom.swimmer import GAITS, TRIDENT, simulate, simulate_batch
    from aquarom.swimmer.kernels.layout import PARAM
    from aquarom.swimmer.reference import kinetic_energy
    from aquarom.swimmer.simulate import _Item, _pack, _run

    reference = ScipyIVP(method="RK45")

    print(f"python {sys.version.split()[0]}, {os.cpu_count()} cores; medians of repeated runs")
    print("numba cold compile (fresh cache, subprocess): ", end="", flush=True)
    print(f"{cold_compile_seconds():.1f} s (cached afterwards; excluded from the timings below)")

    # warm up
    simulate(TRIDENT, "rowing")
    simulate(TRIDENT, "rowing", model="pf")
    simulate_batch(TRIDENT, random_gaits(4), threads=2)

    print("\n== single 10-stroke SC simulation (Table I, rowing, rtol 1e-6, atol 1e-9) ==")
    base = timed(lambda: simulate(TRIDENT, "rowing", backend="reference", solver=reference), 1 if quick else 3)[0]
    comp = timed(lambda: simulate(TRIDENT, "rowing"), 20 if quick else 100)[0]
    pk = _pack("sc", [_Item(TRIDENT, GAITS["rowing"], 13.8, 10.0, 1001)])
    opts = Dopri5()
    kern = timed(lambda: _run("sc", pk, 100, opts, 1, keep=False), 20 if quick else 100)[0]
    r_base = simulate(TRIDENT, "rowing", backend="reference", solver=reference)
    r_comp = simulate(TRIDENT, "rowing")
    print(f"baseline numpy + solve_ivp RK45 : {base * 1e3:9.1f} ms   ({r_base.info['nfev']} evaluations)")
    print(
        f"compiled simulate() end to end  : {comp * 1e3:9.3f} ms   ({r_comp.info['nfev']} evaluations)"
        f"   ratio {base / comp:7.0f}x  (target >= 500x)"
    )
    print(f"compiled kernel alone           : {kern * 1e3:9.3f} ms   ratio {base / kern:7.0f}x")

    print("\n== three-link SC fast path (kernels.sc3) against the generic N-link path (kernels.sc), kernel alone ==")
    pk_gen = _pack("sc", [_Item(TRIDENT, GAITS["rowing"], 13.8, 10.0, 1001)])
    pk_gen.P[:, PARAM.generic] = 1.0
    gen = timed(lambda: _run("sc", pk_gen, 100, opts, 1, keep=False), 20 if quick else 100)[0]
    print(
        f"rowing, 10 strokes: fast {kern * 1e3:.3f} ms, generic {gen * 1e3:.3f} ms   ratio {gen / kern:.2f}x"
        "  (kept while >= 1.3x)"
    )
    few = random_gaits(100 if quick else 300, seed=1)
    pk_many = _pack("sc", [_Item(TRIDENT, g, 10 * g.period, 10.0, 1001) for g in few])
    fast_many = timed(lambda: _run("sc", pk_many, 100, opts, 1, keep=False), 1 if quick else 3)[0]
    pk_many.P[:, PARAM.generic] = 1.0
    gen_many = timed(lambda: _run("sc", pk_many, 100, opts, 1, keep=False), 1 if quick else 3)[0]
    print(
        f"{len(few)} Buehler gaits, 1 thread: fast {fast_many:.3f} s, generic {gen_many:.3f} s   "
        f"ratio {gen_many / fast_many:.2f}x"
    )

    print("\n== batch: 1000 different Buehler gaits, 10 strokes, SC ==")
    gaits = random_gaits(1000)
    for threads in (1, 2):
        t = timed(lambda threads=threads: simulate_batch(TRIDENT, gaits, threads=threads), 1 if quick else 3)[0]
        print(
            f"threads={threads}: {1000 / t:7.0f} simulations/s   ({t:.2f} s)"
            + ("   (target >= 1500/s)" if threads == 2 else "")
        )

    print("\n== PF model ==")
    pf_single = timed(lambda: simulate(TRIDENT, "sinusoid", model="pf"), 20 if quick else 100)[0]
    pf_base = timed(
        lambda: simulate(TRIDENT, "sinusoid", model="pf", backend="reference", solver=reference), 1 if quick else 3
    )[0]
    print(
        f"single 10-stroke PF sinusoid: compiled {pf_single * 1e3:.3f} ms, numpy + solve_ivp {pf_base * 1e3:.1f} ms,"
        f" ratio {pf_base / pf_single:.0f}x"
    )
    t = timed(lambda: simulate_batch(TRIDENT, gaits, model="pf", threads=2), 1 if quick else 3)[0]
    print(f"batch of 1000 Buehler gaits, 2 threads: {1000 / t:.0f} simulations/s")

    hybrid_section(quick)

    print("\n== accuracy at the default tolerances vs scipy DOP853 (rtol 1e-12) on the numpy implementation ==")
    strokes = 3 if quick else 10
    for gait in ("rowing", "sinusoid", "z-turn"):
        ref = simulate(
            TRIDENT,
            gait,
            strokes=strokes,
            backend="reference",
            solver=ScipyIVP(method="DOP853", rtol=1e-12, atol=1e-14),
        )
        got = simulate(TRIDENT, gait, strokes=strokes)
        d0 = np.array([ref.metrics["forward_displacement_m"], ref.metrics["lateral_displacement_m"]])
        d1 = np.array([got.metrics["forward_displacement_m"], got.metrics["lateral_displacement_m"]])
        rel = np.linalg.norm(d1 - d0) / np.linalg.norm(d0)
        print(
            f"{gait:10s} {strokes} strokes: |d| = {100 * np.linalg.norm(d0):.4f} cm, relative error {rel:.2e}"
            f"   (target <= 1e-4)"
        )

    print("\n== energy balance: max |W_joints - dT - E_drag| / W+ over the run ==")
    for gait in ("rowing", "sinusoid", "limping-turn", "z-turn"):
        for rtol, atol in ((1e-6, 1e-9), (1e-10, 1e-12)):
            r = simulate(TRIDENT, gait, solver=Dopri5(rtol=rtol, atol=atol))
            n = 5
            T = kinetic_energy(TRIDENT, r.states[:, :n], r.states[:, n : 2 * n])
            res = np.max(np.abs(r["net_work"] - (T - T[0]) - r["drag_dissipation"])) / r["positive_work"][-1]
            print(f"{gait:13s} rtol {rtol:g}: {res:.2e}")
    return 0


def hybrid_section(quick: bool) -> None:
    """The hybrid and Lighthill models, compiled against the reference backend, medians in the same run."""
    from aquarom.integrate import ScipyIVP
    from aquarom.swimmer import TRIDENT, simulate, simulate_batch

    reference = ScipyIVP(method="RK45")
    print("\n== hybrid SC+PF and Lighthill: compiled (Dopri5 driver) vs reference (solve_ivp RK45), 10 strokes ==")
    for model in ("hybrid", "lighthill"):
        simulate(TRIDENT, "rowing", model=model, strokes=1)  # compile / build the table outside the timings
        simulate(TRIDENT, "rowing", model=model, strokes=1, backend="reference", solver=reference)
        for gait in ("rowing", "sinusoid"):
            ref = timed(
                lambda gait=gait, model=model: simulate(
                    TRIDENT, gait, model=model, backend="reference", solver=reference
                ),
                1 if quick else 3,
            )
            comp = timed(lambda gait=gait, model=model: simulate(TRIDENT, gait, model=model), 3 if quick else 10)
            d = abs(comp[2].metrics["displacement_m"] - ref[2].metrics["displacement_m"])
            print(
                f"{model:9s} {gait:8s}: reference {ref[0] * 1e3:8.1f} ms ({ref[2].info['nfev']} evaluations), "
                f"compiled {comp[0] * 1e3:7.1f} ms ({comp[2].info['nfev']} evaluations)   ratio {ref[0] / comp[0]:5.1f}x"
                f"   |displacement difference| {d:.1e} m"
            )
        gaits = random_gaits(20, seed=2)
        ref_b = timed(
            lambda model=model, gaits=gaits: simulate_batch(
                TRIDENT, gaits, model=model, backend="reference", solver=reference
            ),
            1,
        )[0]
        comp_b = timed(
            lambda model=model, gaits=gaits: simulate_batch(TRIDENT, gaits, model=model, threads=2), 1 if quick else 3
        )[0]
        print(
            f"{model:9s} batch of 20 Buehler gaits: reference {ref_b:.2f} s, compiled (2 threads) {comp_b:.2f} s"
            f"   ratio {ref_b / comp_b:.1f}x"
        )


if __name__ == "__main__":
    sys.exit(main())
