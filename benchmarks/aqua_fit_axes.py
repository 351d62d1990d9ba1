"""Benchmark: three-axis fit of one recording (3 x 30 s at 1 kHz) and bootstrap intervals; coverage.

Ours: :func:`aquarom.aqua.identify.fit_axes` (the three decoupled axes in threads, the
compiled kernel releases the GIL). Baseline (same run, same data, same starts): the
single-axis :func:`aquarom.aqua.identify.fit` called three times, one axis after the
other. Both with the multi-start on (the default) and off (``--single-start`` fits), and each
with the optimiser's Jacobian by forward sensitivities (``jacobian="sensitivities"``,
:func:`~aquarom.aqua.identify.fit_axes`' default: one compiled run per log with the derivative
states alongside) and by finite differences (``"FD"``: one run per free parameter, the single-axis
:func:`~aquarom.aqua.identify.fit`'s default and fit_axes' before #14's fit3); the speed-up of the
sensitivities is the ratio of the two medians of the same run. Model runs count a sensitivity run as
one (it costs about 1.3 plain runs).

Measured (one pinned core, ``taskset -c 1``, busy 2-core machine, same run): see the CHANGELOG (#14).
Then the bootstrap with 200 resamples on one axis (the default: AR-sieve, Gauss-Newton steps with
the Jacobian at the estimates' spread; target: under 30 s), and with ``--coverage N`` the coverage
of the 95 % intervals (white-noise and bootstrap) over N synthetic logs with AR(1) noise (the levels
of ``tests/aqua/identify/test_interval_coverage.py``; ``benchmarks/aqua_interval_coverage.py``
compares every interval method on the same fits, with drift as well).

    .venv/bin/python benchmarks/aqua_fit_axes.py              # 3 x 30 s at 1 kHz
    .venv/bin/python benchmarks/aqua_fit_axes.py --quick      # 3 x 8 s
    .venv/bin/python benchmarks/aqua_fit_axes.py --coverage 200
    .venv/bin/python benchmarks/aqua_fit_axes.py --quick --coverage 40 --refit   # full refit per resample
    .venv/bin/python benchmarks/aqua_fit_axes.py --quick --jacobian-steps        # why the intervals are narrow

``--jacobian-steps`` prints, for one 10 s log of the coverage set, the norm of each
Jacobian column by central differences with relative steps 1e-8 .. 1e-2. The intervals
(white-noise and the one-Gauss-Newton-step bootstrap alike) use the columns at 1e-6; where
the norms change with the step at the scale of the estimates' spread (1e-3 .. 1e-2) the
residuals are not smooth in that parameter (the per-period switches of the flipper model:
torque limit on/off, retraction gain by the sign of the surface step), and the local slope
misstates the information the log carries. See the CHANGELOG (#14) for the measured figures.
"""

from __future__ import annotations

import argparse
import math
import time
import warnings
from typing import Any

import numpy as np
from _timing import timed

from aquarom.aqua.identify import fit, fit_axes
from aquarom.aqua.logs import experiment_from_arrays
from aquarom.aqua.params import preset
from aquarom.aqua.recording import recording_from_frame
from aquarom.aqua.synth import ImuNoise, synthesize, synthesize_recording

AXES = ("roll", "pitch", "yaw")


def start_model(m, f=1.1):
    return m.replace(**{"body.c1": m.body.c1 * f, "flipper.k1": m.flipper.k1 / f, "flipper.m_off": 0.0})


def coverage(n_logs: int, refit: bool = False, resamples: int = 200) -> None:
    m = preset("pitch")
    noise = ImuNoise(angle_noise=math.radians(0.1), angle_ar1=0.8)
    truth = {"c1": m.body.c1, "k1": m.flipper.k1, "k2": m.flipper.k2, "t_sat": m.flipper.t_sat, "m_off": 0.0}
    white, boot = [], []
    t0 = time.perf_counter()
    for s in range(n_logs):
        df = synthesize(m, duration=10.0, rate_hz=100.0, hold=(1.0, 2.0), noise=noise, seed=1000 + s)
        e = experiment_from_arrays(df.time_s, df.command_pct, df.angle_deg, df.rate_deg_s, name=f"s{s}")
        r = fit([e], m, multistart=False, bootstrap=resamples, bootstrap_seed=s, bootstrap_refit=refit)
        white.append([r.estimate(n).ci_low <= v <= r.estimate(n).ci_high for n, v in truth.items()])
        boot.append([r.estimate(n).boot_low <= v <= r.estimate(n).boot_high for n, v in truth.items()])
    w, b = np.array(white), np.array(boot)
    print(
        f"coverage of the 95 % intervals over {n_logs} logs (10 s, 100 Hz, AR(1) 0.8, 0.1 deg; bootstrap "
        f"{resamples} resamples, {'full refit' if refit else 'one Gauss-Newton step'} each), "
        f"{time.perf_counter() - t0:.1f} s:"
    )
    print("  parameter   white-noise   bootstrap")
    for i, n in enumerate(truth):
        print(f"  {n:9s}   {w[:, i].mean():11.3f}   {b[:, i].mean():9.3f}")
    print(f"  pooled      {w.mean():11.3f}   {b.mean():9.3f}")


def jacobian_steps() -> None:
    """Norms of the Jacobian columns against the finite-difference step, at the optimum of one log."""
    import aquarom.aqua.identify.driver as drv

    m = preset("pitch")
    noise = ImuNoise(angle_noise=math.radians(0.1), angle_ar1=0.8)
    df = synthesize(m, duration=10.0, rate_hz=100.0, hold=(1.0, 2.0), noise=noise, seed=1000)
    e = experiment_from_arrays(df.time_s, df.command_pct, df.angle_deg, df.rate_deg_s, name="s0")
    seen = {}
    orig = drv._uncertainty

    def spy(prob, x, resid, ssr):
        seen.update(prob=prob, x=x.copy())
        return orig(prob, x, resid, ssr)

    drv._uncertainty = spy
    try:
        r = fit([e], m, multistart=False)
    finally:
        drv._uncertainty = orig
    prob, x = seen["prob"], seen["x"]
    names = list(r.free)
    print("Jacobian column norms [deg per scaled unit] by central differences, relative step h (one log, 10 s):")
    print("  h        " + "".join(f"{n:>10s}" for n in names))
    for h_rel in (1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2):
        row = []
        for i in range(len(names)):
            h = h_rel * max(abs(x[i]), 1.0)
            xp, xm = x.copy(), x.copy()
            xp[i] += h
            xm[i] -= h
            row.append(float(np.linalg.norm((prob.residuals(xp) - prob.residuals(xm)) / (2 * h))))
        print(f"  {h_rel:<8g} " + "".join(f"{v:10.4g}" for v in row))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="3 x 8 s instead of 3 x 30 s")
    ap.add_argument("--repeats", type=int, default=3, help="repeats (median reported)")
    ap.add_argument("--coverage", type=int, default=0, help="also the interval coverage over this many logs")
    ap.add_argument("--refit", action="store_true", help="coverage: refit each resample fully (slower)")
    ap.add_argument("--resamples", type=int, default=200, help="coverage: bootstrap resamples per log")
    ap.add_argument("--jacobian-steps", action="store_true", help="only the Jacobian step check (see the docstring)")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    if args.jacobian_steps:
        jacobian_steps()
        return
    duration = 8.0 if args.quick else 30.0
    models = {a: preset(a) for a in AXES}
    rec = recording_from_frame(synthesize_recording(models, duration=duration, rate_hz=1000.0, seed=11), "bench")
    starts = {a: start_model(m) for a, m in models.items()}
    print(f"AQUA three-axis fit: {len(AXES)} axes x {duration:g} s at 1 kHz ({rec.t.size} samples per axis)")
    fit([rec.experiment("pitch")], starts["pitch"], multistart=False)  # warm-up: load the cached kernels
    fit_axes(rec, starts, axes=("roll",), multistart=False)  # warm-up: the map check's imports
    variants: list[tuple[str, dict[str, Any]]] = [
        ("single start, FD", {"multistart": False, "jacobian": "differences"}),
        ("single start", {"multistart": False, "jacobian": "sensitivities"}),
        ("multi-start, FD", {"jacobian": "differences"}),
        ("multi-start (default)", {"jacobian": "sensitivities"}),
    ]
    medians: dict[str, float] = {}
    for label, kw in variants:
        t_ours, runs, r_ours = timed(lambda kw=kw: fit_axes(rec, starts, check_map=True, **kw), args.repeats)

        def baseline(kw=kw):
            return {a: fit([rec.experiment(a)], starts[a], **kw) for a in AXES}

        t_base, runs_b, r_base = timed(baseline, args.repeats)
        same = all(
            abs(r_ours[a].estimate(n).value - r_base[a].estimate(n).value) <= 1e-9 * abs(r_base[a].estimate(n).value)
            for a in AXES
            for n in r_base[a].free
        )
        medians[label] = t_ours
        print(
            f"  {label:22s} ours (fit_axes, threads, map check) median {t_ours:7.3f} s {[f'{x:.3f}' for x in runs]}; "
            f"baseline (fit x 3) median {t_base:7.3f} s; ratio {t_base / t_ours:.2f}x; "
            f"target < 1 s -> {'met' if t_ours < 1.0 else 'NOT met'}; same estimates: {same}; model runs "
            f"{sum(int(r_ours[a].optimizer['nfev']) for a in AXES)} (load-independent; the Jacobians' included)"
        )
    for a, b in (("single start", "single start, FD"), ("multi-start (default)", "multi-start, FD")):
        print(f"  {a}: sensitivity Jacobian against finite differences (FD): {medians[b] / medians[a]:.2f}x faster")
    e = rec.experiment("pitch")
    t_fit, _, _ = timed(lambda: fit([e], starts["pitch"], multistart=False), args.repeats)
    t_boot, _, rb = timed(lambda: fit([e], starts["pitch"], multistart=False, bootstrap=200), args.repeats)
    print(
        f"  bootstrap, 200 resamples, pitch {duration:g} s at 1 kHz: fit + bootstrap median {t_boot:.3f} s "
        f"(fit alone {t_fit:.3f} s; the resampling itself {rb.bootstrap['seconds']:.3f} s); "
        f"target < 30 s -> {'met' if t_boot < 30 else 'NOT met'}"
    )
    if args.coverage:
        coverage(args.coverage, args.refit, args.resamples)


if __name__ == "__main__":
    main()
