"""Benchmark: joint fit of 4 experiments x 30 s at 1 kHz (AQUA pitch), against plain numpy + scipy.

Ours: the Numba kernel with the bounded Levenberg-Marquardt of :func:`aquarom.aqua.fit`.
Baseline (same run, same data, same start, same residuals): the plain-Python step loop
(:func:`aquarom.aqua.model.run_reference`) with :func:`scipy.optimize.least_squares`
(trust-region reflective). Also shown: the compiled kernel with scipy's solver, to
separate the two gains.

    .venv/bin/python benchmarks/aqua_fit.py            # full (the baseline takes minutes)
    .venv/bin/python benchmarks/aqua_fit.py --quick    # 4 x 8 s, for a smoke test
"""

from __future__ import annotations

import argparse

from _timing import timed

from aquarom.aqua.identify import fit
from aquarom.aqua.logs import experiment_from_arrays
from aquarom.aqua.params import preset
from aquarom.aqua.synth import synthesize


def experiments(duration: float, rate_hz: float):
    m = preset("pitch")
    out = []
    for seed, level in zip(range(4), (100.0, 50.0, 100.0, 50.0)):
        df = synthesize(m, duration=duration, level=level, rate_hz=rate_hz, hold=(1.0, 2.0), seed=seed)
        out.append(experiment_from_arrays(df.time_s, df.command_pct, df.angle_deg, df.rate_deg_s, name=f"exp{seed}"))
    return m, out


def start_model(m, f=1.25):
    return m.replace(
        **{
            "body.c1": m.body.c1 * f,
            "flipper.k1": m.flipper.k1 / f,
            "flipper.k2": m.flipper.k2 * f,
            "flipper.t_sat": m.flipper.t_sat * f,
            "flipper.m_off": 0.0,
        }
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="4 x 8 s instead of 4 x 30 s")
    ap.add_argument("--repeats", type=int, default=5, help="repeats of the compiled fit (median reported)")
    ap.add_argument("--baseline-repeats", type=int, default=1, help="repeats of the plain numpy + scipy baseline")
    args = ap.parse_args()
    duration = 8.0 if args.quick else 30.0
    truth, exps = experiments(duration, 1000.0)
    start = start_model(truth)
    n = sum(e.n for e in exps)
    print(
        f"AQUA pitch: joint fit of {len(exps)} experiments x {duration:g} s at 1 kHz ({n} samples), free c1,k1,k2,t_sat,m_off + 8 initial states"
    )

    fit(exps[:1], start)  # warm-up: load the cached kernel (or compile it once)
    t_ours, all_ours, r_ours = timed(lambda: fit(exps, start), args.repeats)
    print(
        f"ours  (numba kernel + bounded LM)   median {t_ours:8.3f} s  runs {[f'{x:.3f}' for x in all_ours]}  nfev {r_ours.optimizer['nfev']}"
    )
    t_mid, _, r_mid = timed(lambda: fit(exps, start, solver="scipy"), 1)
    print(f"      (numba kernel + scipy trf)           {t_mid:8.3f} s  nfev {r_mid.optimizer['nfev']}")
    t_base, all_base, r_base = timed(
        lambda: fit(exps, start, solver="scipy", backend="reference"), args.baseline_repeats
    )
    print(
        f"base  (python loop + scipy trf)     median {t_base:8.3f} s  runs {[f'{x:.3f}' for x in all_base]}  nfev {r_base.optimizer['nfev']}"
    )
    print(
        f"ratio baseline / ours = {t_base / t_ours:.1f}x;  target: ours < 5 s -> {'met' if t_ours < 5 else 'NOT met'}"
    )
    print("agreement (ours vs baseline, in units of our standard error) and truth:")
    for name in r_ours.free:
        a, b = r_ours.estimate(name), r_base.estimate(name)
        tv = {
            "c1": truth.body.c1,
            "k1": truth.flipper.k1,
            "k2": truth.flipper.k2,
            "t_sat": truth.flipper.t_sat,
            "m_off": truth.flipper.m_off,
        }[name]
        print(
            f"  {name:6s} ours {a.value:11.6g} +- {a.se:.2g}   baseline {b.value:11.6g}   diff {abs(a.value - b.value) / a.se:5.2f} SE   truth {tv:.6g}"
        )
    print(
        f"  SSR ours {r_ours.ssr:.6f} deg^2, baseline {r_base.ssr:.6f} deg^2 (rel diff {abs(r_ours.ssr / r_base.ssr - 1):.1e})"
    )


if __name__ == "__main__":
    main()
