"""Coverage study of the 95 % intervals of the AQUA fit under coloured noise and drift (issue #14).

For each of N synthetic logs (pitch preset, 10 s at 100 Hz, the five default free parameters,
single start, as ``tests/aqua/identify/test_interval_coverage.py``) one fit is made, then every
interval method is formed from that same fit and checked against the truth:

``white``          ``+-1.96 SE``, ``s^2 (J^T J)^-1`` with the 1e-6 difference Jacobian (the fit's default)
``white-spread``   the same with the Jacobian at the estimates' spread (:func:`spread_jacobian`)
``mb``             moving-block bootstrap, one Gauss-Newton step per resample, 1e-6 Jacobian
``sieve``          AR-sieve bootstrap, one Gauss-Newton step, 1e-6 Jacobian
``mb-spread``      moving-block, Jacobian at the spread
``sieve-spread``   AR-sieve, Jacobian at the spread (the new default for coloured noise)
``oracle``         ``P S P^T`` with the *true* noise covariance ``S``, 1e-6 Jacobian
``oracle-spread``  the same with the Jacobian at the spread
With ``--segment S`` the fit is by multiple shooting (segments of S seconds, each with its own initial
state: the remedy the fit names for drift), and every interval is formed from that fit.

``sieve-refit``    AR-sieve with a full refit of each resample (warm start at the optimum), centre +- 1.96 SE
``sieve-refit-basic``  the same resamples, basic interval ``2 x - q(97.5 %) .. 2 x - q(2.5 %)``

Noise cases: ``ar1`` (AR(1) 0.8 per sample, 0.1 deg) and ``ar1+drift`` (the same plus a random-walk
drift of 0.03 deg/s^0.5, 0.095 deg after 10 s). The Monte-Carlo standard error of a coverage p over
n intervals is ``sqrt(p (1 - p) / n)``; the five intervals of one log are correlated, so the pooled
figure's error is quoted with n = logs (conservative) beside n = intervals.

    .venv/bin/python benchmarks/aqua_interval_coverage.py --logs 100 --case ar1
    .venv/bin/python benchmarks/aqua_interval_coverage.py --logs 100 --case ar1+drift --refit 100
"""

from __future__ import annotations

import argparse
import json
import math
import time
import warnings
from typing import Any

import numpy as np

import aquarom.aqua.identify.driver as drv
from aquarom.aqua.identify import fit
from aquarom.aqua.identify.bootstrap import _pinv_gram, block_bootstrap, spread_jacobian
from aquarom.aqua.logs import experiment_from_arrays
from aquarom.aqua.params import preset
from aquarom.aqua.synth import ImuNoise, synthesize

CASES = {
    "ar1": ImuNoise(angle_noise=math.radians(0.1), angle_ar1=0.8),
    "ar1+drift": ImuNoise(angle_noise=math.radians(0.1), angle_ar1=0.8, angle_walk=math.radians(0.03)),
}
NAMES = ("c1", "k1", "k2", "t_sat", "m_off")


def true_cov(t: np.ndarray, noise: ImuNoise) -> np.ndarray:
    """The covariance [deg^2] of the synthetic angle errors at the sample times ``t`` [s]."""
    sd = math.degrees(noise.angle_noise)
    k = np.arange(t.size)
    S = sd**2 * noise.angle_ar1 ** np.abs(k[:, None] - k[None, :])
    if noise.angle_walk > 0:
        dt = float(np.median(np.diff(t)))
        S = S + math.degrees(noise.angle_walk) ** 2 * dt * np.minimum(k[:, None], k[None, :])
    return S


def one_log(
    seed: int,
    noise: ImuNoise,
    resamples: int,
    refit: int,
    segment_s: float | str | None = None,
    drift: float | str | None = None,
) -> dict:
    m = preset("pitch")
    truth = np.array([m.body.c1, m.flipper.k1, m.flipper.k2, m.flipper.t_sat, 0.0])
    df = synthesize(m, duration=10.0, rate_hz=100.0, hold=(1.0, 2.0), noise=noise, seed=seed)
    e = experiment_from_arrays(df.time_s, df.command_pct, df.angle_deg, df.rate_deg_s, name=f"s{seed}")
    seen: dict = {}
    orig = drv._uncertainty

    def spy(prob, x, resid, ssr):
        seen.update(prob=prob, x=x.copy())
        return orig(prob, x, resid, ssr)

    drv._uncertainty = spy
    try:
        r = fit([e], m, multistart=False, segment_s=segment_s, drift=drift)
    finally:
        drv._uncertainty = orig
    prob, x = seen["prob"], seen["x"]
    ng, sc = prob.ng, prob.scale
    resid = prob.residuals(x)
    est = x[:ng] * sc
    out: dict[str, list[bool]] = {}

    def add(name: str, lo: np.ndarray, hi: np.ndarray) -> None:
        out[name] = [bool(a <= v <= b) for a, v, b in zip(lo, truth, hi)]

    add("white", np.array([r.estimate(n).ci_low for n in NAMES]), np.array([r.estimate(n).ci_high for n in NAMES]))
    J6 = prob.jacobian(x, central=True)
    kw: dict[str, Any] = dict(resamples=resamples, seed=seed)
    for scheme, lab in (("moving-block", "mb"), ("ar-sieve", "sieve")):
        b = block_bootstrap(x, resid, J6, prob.offsets, sc, ng, scheme=scheme, **kw)
        add(lab, b["ci_low"], b["ci_high"])
    Js, steps, info = spread_jacobian(
        lambda st: prob.jacobian(x, central=True, steps=st),
        x,
        resid,
        prob.offsets,
        sc,
        ng,
        bounds=(prob.x_lo, prob.x_hi),
        seed=seed,
        resamples=resamples,
    )
    for scheme, lab in (("moving-block", "mb-spread"), ("ar-sieve", "sieve-spread")):
        b = block_bootstrap(x, resid, Js, prob.offsets, sc, ng, scheme=scheme, **kw)
        add(lab, b["ci_low"], b["ci_high"])
    s2 = float(resid @ resid) / max(resid.size - x.size, 1)
    S = np.zeros((resid.size, resid.size))
    S[: e.n, : e.n] = true_cov(e.t, noise)  # rows past the samples: the continuity penalty (multiple shooting)
    for J, lab in ((J6, ""), (Js, "-spread")):
        P = _pinv_gram(J)
        if lab:
            G = P @ P.T * s2
            se = np.sqrt(np.diag(G))[:ng] * sc
            add("white-spread", est - 1.96 * se, est + 1.96 * se)
        se_o = np.sqrt(np.einsum("in,nm,im->i", P[:ng], S, P[:ng])) * sc
        add("oracle" + lab, est - 1.96 * se_o, est + 1.96 * se_o)
    secs = math.nan
    if refit:
        t0 = time.perf_counter()
        box = drv._Box(
            prob.x_lo,
            prob.x_hi,
            np.r_[prob.x_lo, np.full(x.size - ng, -np.inf)],
            np.r_[prob.x_hi, np.full(x.size - ng, np.inf)],
        )
        rf = drv._refitter(prob, x, resid, box, solver="lm", ftol=1e-8, max_nfev=200)
        b = block_bootstrap(x, resid, J6, prob.offsets, sc, ng, scheme="ar-sieve", refit=rf, resamples=refit, seed=seed)
        add("sieve-refit", b["ci_low"], b["ci_high"])
        add("sieve-refit-basic", 2 * est - b["percentile_high"], 2 * est - b["percentile_low"])
        secs = time.perf_counter() - t0
    return {
        "seed": seed,
        "inside": out,
        "steps_rel": list(steps[:ng] / np.maximum(np.abs(x[:ng]), 1e-12)),
        "iterations": info["iterations"],
        "refit_s": secs,
        "multiple": r.optimizer["shooting"]["chosen"] == "multiple",
    }


def table(rows: list[dict], label: str) -> None:
    methods = list(rows[0]["inside"])
    n = len(rows)
    print(f"coverage of the nominal 95 % intervals, case {label}, {n} logs ({5 * n} intervals); MC SE in brackets")
    print("  method              " + "".join(f"{p:>8s}" for p in NAMES) + "    pooled (SE n=intervals / n=logs)")
    for mth in methods:
        a = np.array([r["inside"][mth] for r in rows], dtype=float)
        cols = a.mean(axis=0)
        p = float(a.mean())
        se_i = math.sqrt(p * (1 - p) / a.size)
        se_l = math.sqrt(p * (1 - p) / n)
        print(f"  {mth:18s}  " + "".join(f"{c:8.3f}" for c in cols) + f"    {p:.3f} ({se_i:.3f} / {se_l:.3f})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--logs", type=int, default=100)
    ap.add_argument("--case", choices=tuple(CASES), default="ar1")
    ap.add_argument("--resamples", type=int, default=200, help="Gauss-Newton bootstrap resamples per log")
    ap.add_argument(
        "--refit", type=int, default=0, help="also the full-refit AR-sieve bootstrap with this many resamples"
    )
    ap.add_argument("--seed0", type=int, default=1000)
    ap.add_argument(
        "--segment",
        default="none",
        help="segment length [s] of multiple shooting, 'auto' or 'none' (default: single shooting, the fit's default)",
    )
    ap.add_argument(
        "--drift",
        default="none",
        help="knot spacing [s] of the estimated piecewise-linear angle drift, 'auto' or 'none' (the fit's default)",
    )
    ap.add_argument("--out", default="", help="append one JSON line per log here (durable)")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    rows = []
    t0 = time.perf_counter()
    seg: float | str | None = (
        None if args.segment == "none" else "auto" if args.segment == "auto" else float(args.segment)
    )
    drift: float | str | None = None if args.drift == "none" else "auto" if args.drift == "auto" else float(args.drift)
    for s in range(args.logs):
        row = one_log(args.seed0 + s, CASES[args.case], args.resamples, args.refit, seg, drift)
        rows.append(row)
        if args.out:
            with open(args.out, "a") as f:
                f.write(json.dumps(row) + "\n")
    print(
        f"{time.perf_counter() - t0:.1f} s; segment_s = {seg!r}, drift = {drift!r}: multiple shooting in {sum(r['multiple'] for r in rows)}/{len(rows)} logs"
    )
    table(rows, args.case)


if __name__ == "__main__":
    main()
