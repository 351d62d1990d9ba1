"""Benchmark: how often the AQUA joint fit lands in a wrong minimum, single start against multi-start.

Each case draws a true model around a preset (pitch, roll, yaw in turn; C1, K1, K2, T_sat
each scaled by a log-uniform factor in [0.6, 1.6]), synthesises two 12 s logs at 100 Hz
(100 % and 50 % doublets, the default IMU noise), and fits C1, K1, K2, T_sat, M_off from
the preset with a starting K2 scaled by a log-uniform factor in [0.1, 10] (kappa from
about 0.8 to 80 for pitch). An outcome is a *wrong minimum* when some fitted parameter is
more than 5 of its reported standard errors and more than 5 % from the truth (for a true
K2 of 0: 5 % of the K2 at kappa = 1). A wrong outcome is *flagged* when the fit says it
is not identifiable (``FitResult.identifiable`` is False).

    .venv/bin/python benchmarks/aqua_fit_multistart.py            # 60 cases
    .venv/bin/python benchmarks/aqua_fit_multistart.py --cases 99 # more
    .venv/bin/python benchmarks/aqua_fit_multistart.py --jacobian differences  # finite differences (fit's default)

The default here is ``--jacobian sensitivities`` (the optimiser's Jacobian of ``fit_axes``); with either,
4/60 wrong minima, 3 of them flagged (2026-12-17, #14 ``fit3``).
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
import warnings

import numpy as np

from aquarom.aqua.identify import fit
from aquarom.aqua.identify.problem import get_value
from aquarom.aqua.logs import experiment_from_arrays
from aquarom.aqua.params import preset
from aquarom.aqua.synth import synthesize

CHECKED = ("c1", "k1", "k2", "t_sat")


def case(seed: int):
    """(truth, start, logs, axis) of one random case."""
    rng = np.random.default_rng(seed)
    axis = ("pitch", "roll", "yaw")[seed % 3]
    p = preset(axis)

    def f() -> float:
        return float(np.exp(rng.uniform(math.log(0.6), math.log(1.6))))

    truth = p.replace(
        **{
            "body.c1": p.body.c1 * f(),
            "flipper.k1": p.flipper.k1 * f(),
            "flipper.k2": p.flipper.k2 * f(),
            "flipper.t_sat": p.flipper.t_sat * f(),
        }
    )
    exps = []
    for j, level in enumerate((100.0, 50.0)):
        df = synthesize(truth, duration=12.0, level=level, hold=(1.0, 2.0), seed=1000 * seed + j)
        exps.append(
            experiment_from_arrays(df.time_s, df.command_pct, df.angle_deg, df.rate_deg_s, name=f"case{seed}-{j}")
        )
    k2f = float(np.exp(rng.uniform(math.log(0.1), math.log(10.0))))
    k2_ref = p.flipper.k2 if p.flipper.k2 > 0 else 8 * p.flipper.k1 * p.filter.tau**2 / p.surface_angle_max
    start = p.replace(**{"flipper.k2": k2_ref * k2f})
    return truth, start, exps, axis


def wrong(result, truth) -> bool:
    """Some parameter > 5 SE and > 5 % from the truth."""
    for n in CHECKED:
        e = result.estimate(n)
        t = get_value(truth, n)
        ref = abs(t) if t else truth.flipper.k1 * truth.filter.tau**2 / truth.surface_angle_max
        z = abs(e.value - t) / e.se if e.se > 0 else math.inf
        if z > 5 and abs(e.value - t) > 0.05 * ref:
            return True
    return False


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", type=int, default=60, help="number of random cases (seeds 0 .. N-1)")
    ap.add_argument("--verbose", action="store_true", help="one line per case")
    ap.add_argument(
        "--jacobian",
        default="sensitivities",
        choices=("sensitivities", "differences"),
        help="the optimiser's Jacobian (fit(jacobian=...); 'differences': finite differences, as before #14's fit3)",
    )
    args = ap.parse_args()
    fit(case(0)[2][:1], preset("pitch"), multistart=False)  # warm-up: load the cached kernel
    stats = {
        False: {"wrong": 0, "flagged": 0, "flagged_any": 0, "t": []},
        True: {"wrong": 0, "flagged": 0, "flagged_any": 0, "t": []},
    }
    for seed in range(args.cases):
        truth, start, exps, axis = case(seed)
        line = [f"{seed:3d} {axis:5s}"]
        for ms in (False, True):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                t0 = time.perf_counter()
                r = fit(exps, start, multistart=ms, jacobian=args.jacobian)
                dt = time.perf_counter() - t0
            s = stats[ms]
            s["t"].append(dt)
            w = wrong(r, truth)
            s["wrong"] += w
            s["flagged"] += w and not r.identifiable
            s["flagged_any"] += not r.identifiable
            line.append(
                f"{'multi' if ms else 'single'}: {'WRONG' if w else 'ok   '}"
                f"{' flagged' if not r.identifiable else '        '} ssr {r.ssr:8.1f} {dt:5.2f} s"
            )
        if args.verbose:
            print("  ".join(line), flush=True)
    n = args.cases
    print(
        f"AQUA joint fit, {n} random cases (2 logs x 12 s at 100 Hz; free c1,k1,k2,t_sat,m_off; "
        f"Jacobian: {args.jacobian})"
    )
    for ms in (False, True):
        s = stats[ms]
        unflagged = s["wrong"] - s["flagged"]
        print(
            f"{'multi-start ' if ms else 'single start'}: wrong minimum {s['wrong']:3d}/{n} ({100 * s['wrong'] / n:5.1f} %),"
            f" of them flagged not identifiable {s['flagged']:3d}, wrong and unflagged {unflagged:3d}/{n}"
            f" ({100 * unflagged / n:5.1f} %); flagged in all {s['flagged_any']:3d};"
            f" fit time median {statistics.median(s['t']):.3f} s, max {max(s['t']):.2f} s"
        )
    ratio = statistics.median(stats[True]["t"]) / statistics.median(stats[False]["t"])
    print(f"median time ratio multi / single = {ratio:.2f}x")


if __name__ == "__main__":
    main()
