"""Residual diagnostics and moving-block bootstrap intervals of a fit.

The white-noise intervals of :func:`~aquarom.aqua.identify.fit` (``s^2 (J^T J)^-1``) assume
independent residuals. IMU noise is often coloured and drift adds slow trends; the intervals
are then too narrow. This module gives the fit two things:

Diagnostics (:func:`residual_diagnostics`)
    Per log, the residual autocorrelation function up to ``max_lag`` (with the white-noise
    band ``+-1.96/sqrt(n)``) and the Ljung-Box statistic ``Q = n(n+2) sum_k rho_k^2/(n-k)``
    over ``h = min(20, n/5)`` lags with its p-value (chi-square with ``h`` degrees of
    freedom). The white-noise assumption is flagged as failed when any log's p-value is
    below :data:`LJUNG_BOX_ALPHA` (0.01).

Moving-block bootstrap (:func:`block_bootstrap`)
    Residuals are resampled in blocks of ``b`` consecutive samples (blocks do not cross
    logs or segments; drawn uniformly among all ``n - b + 1`` starting points, concatenated,
    cut to the log's length), which keeps their correlation within a block. The block
    length rule (:func:`block_length`): ``b = max(ceil(n^(1/3)), 3 L)``, capped at ``n/8``,
    where ``L`` is the first lag at which the residual ACF falls inside the white-noise
    band (the decorrelation lag; ``n^(1/3)`` is the classical rate for the moving-block
    bootstrap of a weakly dependent series, ``3 L`` makes blocks span the correlation).
    Each resample is refitted from the optimum by one Gauss-Newton step
    ``dx = (J^T J)^+ J^T e*`` (the linearised estimator; exact for a model linear in the
    parameters, and the same local approximation as the white-noise intervals), or by a
    full least-squares run (``refit=True``, slower). The intervals are the 2.5 and 97.5 %
    percentiles of the resampled parameters; the standard error is their standard
    deviation.

AR-sieve bootstrap (``scheme="ar-sieve"``, :func:`ar_sieve_fit`)
    Each log's centred residuals are fitted by an autoregression ``e_t = sum_k phi_k e_{t-k} + a_t``
    (Yule-Walker, order ``p <= min(20, n/10)`` by AIC); a resample draws the innovations ``a_t``
    independently with replacement and runs them through the fitted recursion from a stationary
    start (a burn-in of ``200 + 10 p`` samples, dropped). Unlike the blocks, it keeps the
    correlation at every lag (the moving-block variance is the residual autocovariance weighted
    by ``1 - |h|/b``, a Bartlett window: with AR(1) 0.8 noise and ``b ~ 40`` that drops ~10 % of
    the variance, ~5 % of the standard error). Intervals: centre ``+- 1.96`` bootstrap SE.
    Both schemes share the same refit (one Gauss-Newton step by default).

Jacobian at the estimates' spread (:func:`spread_jacobian`, the default of :func:`~aquarom.aqua.identify.fit`)
    The flipper model switches per control period (torque limit on or off, retraction gain by the
    sign of the surface step), so its residuals are not smooth in K1, K2 and T_sat: the columns of a
    Jacobian by differences of ``1e-6`` move by 10-40 % as the step grows to ``1e-2``, and the local
    slope misstates how the estimates move under the noise (with the *true* noise covariance, the
    linearised intervals of 100 synthetic logs with AR(1) 0.8 noise covered 88-91 %). What the
    Gauss-Newton step needs is the slope over the region the estimates actually spread over, the
    secant over about one standard error. So the Jacobian is taken by central differences with steps
    of :data:`SPREAD_FACTOR` (1) bootstrap standard errors, the bootstrap repeated with it, and the
    two iterated until no standard error changes by more than 5 % (at most 4 Jacobians). The model is
    not changed; the white-noise intervals keep the local Jacobian. Measured by
    ``benchmarks/aqua_interval_coverage.py`` (the table is in the CHANGELOG, #14).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ...errors import ParameterError

__all__ = [
    "LJUNG_BOX_ALPHA",
    "acf",
    "ljung_box",
    "residual_diagnostics",
    "block_length",
    "block_bootstrap",
    "ar_sieve_fit",
    "spread_jacobian",
    "SCHEMES",
    "SPREAD_FACTOR",
]

#: The resampling schemes of :func:`block_bootstrap`.
SCHEMES = ("moving-block", "ar-sieve")

#: A Ljung-Box p-value below this flags the white-noise assumption as failed.
LJUNG_BOX_ALPHA = 0.01
#: The Jacobian at the estimates' spread uses difference steps of this many bootstrap standard errors.
SPREAD_FACTOR = 1.0
#: Blocks span this many decorrelation lags (see :func:`block_length`).
BLOCK_FACTOR = 3


def acf(r: np.ndarray, max_lag: int) -> np.ndarray:
    """Autocorrelation [-] of ``r`` [any unit] at lags ``0..max_lag`` (``max_lag`` [samples]; by FFT; ``rho_0 = 1``)."""
    r = np.asarray(r, dtype=float) - float(np.mean(r))
    n = r.size
    max_lag = int(min(max_lag, n - 1))
    den = float(r @ r)
    if n < 3 or den <= 0:
        return np.full(max_lag + 1, np.nan)
    m = 1 << int(math.ceil(math.log2(2 * n)))
    f = np.fft.rfft(r, m)
    c = np.fft.irfft(f * np.conj(f), m)[: max_lag + 1]
    return c / den


def ljung_box(r: np.ndarray, lags: int | None = None) -> tuple[float, float, int]:
    """``(Q, p-value, h)``: the Ljung-Box statistic of ``r`` [any unit] over ``h`` lags (default ``min(20, n/5)``)."""
    from scipy.stats import chi2

    n = int(np.asarray(r).size)
    h = int(lags if lags is not None else max(1, min(20, n // 5)))
    rho = acf(r, h)[1:]
    if not np.all(np.isfinite(rho)):
        return math.nan, math.nan, h
    k = np.arange(1, rho.size + 1)
    q = float(n * (n + 2) * np.sum(rho**2 / (n - k)))
    return q, float(chi2.sf(q, rho.size)), h


def block_length(r: np.ndarray) -> int:
    """The block length [samples] of the moving-block bootstrap for residuals ``r`` (rule in the module docstring)."""
    n = int(np.asarray(r).size)
    base = int(math.ceil(n ** (1.0 / 3.0)))
    cap = max(1, n // 8)
    rho = acf(r, cap)
    band = 1.96 / math.sqrt(max(n, 1))
    inside = np.nonzero(np.abs(rho[1:]) < band)[0]
    lag = int(inside[0]) + 1 if inside.size else cap
    return int(max(1, min(max(base, BLOCK_FACTOR * lag), cap)))


def residual_diagnostics(
    residuals: list[np.ndarray], names: list[str], dt: list[float], max_lag: int = 50
) -> dict[str, Any]:
    """ACF, white-noise band and Ljung-Box test of each log's ``residuals`` [deg] (``names``; sample intervals
    ``dt`` [s]); ``max_lag`` [samples] is the longest lag kept for display."""
    logs = []
    for r, name, d in zip(residuals, names, dt):
        n = int(r.size)
        q, p, h = ljung_box(r)
        rho = acf(r, max_lag)
        logs.append(
            {
                "name": name,
                "n": n,
                "lag_s": float(d),
                "acf": [float(v) for v in rho],
                "band": 1.96 / math.sqrt(max(n, 1)),
                "ljung_box_q": q,
                "ljung_box_lags": h,
                "ljung_box_p": p,
                "block_length": block_length(r),
            }
        )
    ps = [g["ljung_box_p"] for g in logs if math.isfinite(g["ljung_box_p"])]
    p_min = min(ps) if ps else math.nan
    return {
        "logs": logs,
        "ljung_box_p_min": p_min,
        "alpha": LJUNG_BOX_ALPHA,
        "white_noise": bool(not ps or p_min >= LJUNG_BOX_ALPHA),
    }


def _pinv_gram(J: np.ndarray) -> np.ndarray:
    """``(J^T J)^+ J^T`` [x units per residual unit], null directions dropped (as the white-noise intervals do)."""
    G = J.T @ J
    dn = np.sqrt(np.diag(G))
    dn = np.where(dn > 0, dn, 1.0)
    lam, V = np.linalg.eigh(G / np.outer(dn, dn))
    keep = lam > max(float(lam.max()), 0.0) * 1e-12
    inv = np.where(keep, 1.0 / np.where(keep, lam, 1.0), 0.0)
    Ginv = ((V * inv) @ V.T) / np.outer(dn, dn)
    return Ginv @ J.T


def _resample(r: np.ndarray, b: int, rng: np.random.Generator) -> np.ndarray:
    n = r.size
    nb = -(-n // b)
    starts = rng.integers(0, n - b + 1, nb)
    idx = (starts[:, None] + np.arange(b)[None, :]).ravel()[:n]
    return r[idx]


def ar_sieve_fit(r: np.ndarray, max_order: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """``(phi, innovations)``: the AR coefficients [-] of the centred series ``r`` [any unit] (Yule-Walker, order
    by AIC up to ``max_order`` [-] and n/10) and its centred innovations [unit of r] (see the module docstring)."""
    from scipy.linalg import solve_toeplitz

    r = np.asarray(r, dtype=float) - float(np.mean(r))
    n = r.size
    pmax = int(max(0, min(max_order, n // 10)))
    c0 = float(r @ r) / n
    if pmax == 0 or c0 <= 0:
        return np.zeros(0), r.copy()
    g = acf(r, pmax) * c0
    best = (n * math.log(c0), np.zeros(0))
    for p in range(1, pmax + 1):
        phi = solve_toeplitz(g[:p], g[1 : p + 1])
        s2 = float(g[0] - phi @ g[1 : p + 1])
        if s2 <= 0:
            break
        aic = n * math.log(s2) + 2 * p
        if aic < best[0]:
            best = (aic, phi)
    phi = best[1]
    p = phi.size
    a = r[p:] - sum(phi[k] * r[p - 1 - k : n - 1 - k] for k in range(p)) if p else r.copy()
    return phi, a - a.mean()


def _sieve_resample(phi: np.ndarray, a: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    from scipy.signal import lfilter

    burn = 200 + 10 * phi.size
    draws = a[rng.integers(0, a.size, n + burn)]
    if phi.size == 0:
        return draws[burn:]
    return np.asarray(lfilter([1.0], np.r_[1.0, -phi], draws))[burn:]


def block_bootstrap(
    x: np.ndarray,
    resid: np.ndarray,
    J: np.ndarray,
    offsets: np.ndarray,
    scale: np.ndarray,
    ng: int,
    *,
    resamples: int = 200,
    seed: int = 0,
    refit: Callable[[np.ndarray], np.ndarray] | None = None,
    scheme: str = "moving-block",
) -> dict[str, Any]:
    """Moving-block (or AR-sieve) bootstrap of the free parameters (see the module docstring).

    Parameters
    ----------
    x:
        The unknowns at the optimum [mixed: scaled parameters, initial states].
    resid:
        The stacked residuals there [deg]; rows past ``offsets[-1]`` (penalty rows) are kept as they are.
    J:
        Their Jacobian [deg per unit of x].
    offsets:
        Start row of each log (or segment) and the end [-].
    scale:
        The scale of the free parameters [SI unit of each].
    ng:
        The number of free model parameters [-].
    resamples:
        The number of bootstrap resamples [-] (at least 20).
    seed:
        Random seed [-].
    refit:
        ``None`` (one Gauss-Newton step) or a function taking resampled residuals [deg] and returning the
        refitted unknowns.
    scheme:
        ``"moving-block"`` (default) or ``"ar-sieve"`` (see the module docstring).
    """
    if scheme not in SCHEMES:
        raise ParameterError(f"bootstrap scheme = {scheme!r} is not valid: choose from {', '.join(SCHEMES)}")
    if not (isinstance(resamples, int) and resamples >= 20):
        raise ParameterError(f"bootstrap resamples = {resamples!r} must be an integer >= 20")
    t0 = time.perf_counter()
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 4049]))
    e = -np.asarray(resid, dtype=float)  # measured minus model
    pieces = []
    blocks = []
    sieves = []
    for j in range(offsets.size - 1):
        seg = e[offsets[j] : offsets[j + 1]]
        seg = seg - seg.mean()
        pieces.append(seg)
        blocks.append(block_length(seg))
        if scheme == "ar-sieve":
            sieves.append(ar_sieve_fit(seg))
    P = None if refit is not None else _pinv_gram(J)
    draws = np.empty((resamples, ng))
    for s in range(resamples):
        if scheme == "ar-sieve":
            parts = [_sieve_resample(phi, a, p.size, rng) for p, (phi, a) in zip(pieces, sieves)]
        else:
            parts = [_resample(p, b, rng) for p, b in zip(pieces, blocks)]
        es = np.concatenate(parts + [np.zeros(e.size - offsets[-1])])
        if refit is None:
            assert P is not None
            dx = P @ es
            xs = x + dx
        else:
            xs = refit(es)
        draws[s] = xs[:ng] * scale
    se = draws.std(axis=0, ddof=1)
    plo, phi = np.percentile(draws, [2.5, 97.5], axis=0)
    from scipy.stats import t as student_t

    n_blocks = sum(max(1, (offsets[j + 1] - offsets[j]) // b) for j, b in enumerate(blocks))
    tq = float(student_t.ppf(0.975, max(n_blocks - 1, 1))) if scheme == "moving-block" else 1.959963984540054
    centre = x[:ng] * scale
    return {
        "resamples": resamples,
        "method": "refit" if refit is not None else "gauss-newton",
        "scheme": scheme,
        "ar_orders": [int(phi.size) for phi, _ in sieves],
        "block_lengths": blocks,
        "se": se,
        "ci_low": centre - tq * se,
        "ci_high": centre + tq * se,
        "percentile_low": plo,
        "percentile_high": phi,
        "blocks": int(n_blocks),
        "t_quantile": tq,
        "seconds": time.perf_counter() - t0,
        "seed": seed,
    }


def spread_jacobian(
    jacobian: Callable[[np.ndarray | None], np.ndarray],
    x: np.ndarray,
    resid: np.ndarray,
    offsets: np.ndarray,
    scale: np.ndarray,
    ng: int,
    *,
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
    resamples: int = 200,
    seed: int = 0,
    scheme: str = "ar-sieve",
    factor: float = SPREAD_FACTOR,
    iterations: int = 4,
    rtol: float = 0.05,
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """The Jacobian at the scale of the estimates' spread: central differences with steps of ``factor``
    bootstrap standard errors, iterated (see the module docstring).

    Parameters
    ----------
    jacobian:
        ``jacobian(steps)``: the central-difference Jacobian [deg per unit of x] with the given steps of the
        free parameters [scaled units] (``None``: the default small step).
    x:
        The unknowns at the optimum [mixed].
    resid:
        The stacked residuals there [deg].
    offsets:
        Start row of each log (or segment) and the end [-].
    scale:
        The scale of the free parameters [SI unit of each].
    ng:
        The number of free model parameters [-].
    bounds:
        The scaled bounds ``(low, high)`` of the free parameters [-]; a step is at most a quarter of the range.
    resamples:
        Bootstrap resamples per iteration [-].
    seed:
        Random seed [-].
    scheme:
        The bootstrap scheme of the standard errors (see :data:`SCHEMES`).
    factor:
        Step in bootstrap standard errors [-].
    iterations:
        At most this many re-evaluations of the Jacobian [-].
    rtol:
        Stop when no standard error changes by more than this fraction [-].

    Returns ``(J, steps [scaled units], info)``; ``info`` has ``iterations`` (Jacobians at the spread),
    ``converged`` and the relative steps ``steps_rel``.
    """
    x = np.asarray(x, dtype=float)
    floor = 1e-6 * np.maximum(np.abs(x[:ng]), 1.0)
    cap = np.full(ng, np.inf)
    if bounds is not None:
        rng_ = np.asarray(bounds[1], dtype=float)[:ng] - np.asarray(bounds[0], dtype=float)[:ng]
        cap = np.where(np.isfinite(rng_), 0.25 * rng_, np.inf)
    J = jacobian(None)
    se_prev = None
    steps = floor.copy()
    done = 0
    converged = False
    while True:
        b = block_bootstrap(x, resid, J, offsets, scale, ng, resamples=resamples, seed=seed, scheme=scheme)
        se = np.asarray(b["se"], dtype=float) / scale
        if se_prev is not None and np.all(np.abs(se - se_prev) <= rtol * np.maximum(se_prev, 1e-300)):
            converged = True
            break
        if done >= iterations:
            break
        se_prev = se
        steps = np.clip(np.where(np.isfinite(se), factor * se, floor), floor, cap)
        J = jacobian(steps)
        done += 1
    return (
        J,
        steps,
        {
            "iterations": done,
            "converged": converged,
            "steps_rel": [float(v) for v in steps / np.maximum(np.abs(x[:ng]), 1e-12)],
        },
    )
