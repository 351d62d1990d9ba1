"""The fit driver: start, optimise, estimate the uncertainty, report.

:func:`fit` chains the pieces of the package: the set-up (:mod:`.problem`), the stacked
residuals (:mod:`.residuals`), the bounded Levenberg-Marquardt of
:func:`aquarom.optimize.least_squares.levenberg_marquardt` (handing over to SciPy's
trust-region reflective method if it stalls) and the result objects (:mod:`.results`).
"""

from __future__ import annotations

import math
import time
import warnings as _warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from ...contract import check_backend
from ...errors import AquaromWarning, ParameterError
from ...optimize.blas import with_single_threaded_blas
from ...optimize.least_squares import FTOL, MAX_NFEV, STALLED, levenberg_marquardt, normal_equations
from ..logs import Experiment
from ..params import AxisModel
from .bootstrap import block_bootstrap, residual_diagnostics, spread_jacobian
from .multistart import (
    MAX_POLISH,
    POLISH_NFEV,
    POLISH_RATIO,
    REMEDY,
    SCREEN_NFEV,
    chi2_95,
    describe_rivals,
    near_equal_minima,
    same_basin,
    structured_starts,
)
from .problem import DEFAULT_FREE, FITTABLE, check_free_and_bounds, get_value, rate_guess, starting_values, steady_start
from .residuals import Problem, simulate_experiment
from .results import FitResult, LogMetrics, ParamEstimate, log_metrics
from .shooting import SegmentedProblem

__all__ = [
    "fit",
    "fit_initial_only",
    "drift_choice",
    "drift_test",
    "SOLVERS",
    "DRIFT_KNOT_S",
    "DRIFT_MIN_LOG_S",
    "AUTO_SEGMENT_S",
    "DRIFT_TEST_ALPHA",
    "DRIFT_TEST_MEMORY_S",
]

#: The optimisers :func:`fit` offers (``solver=``).
SOLVERS: tuple[str, ...] = ("lm", "scipy")

_CORR_WARN = 0.95
#: Segment length [s] that ``segment_s="auto"`` chooses when the drift test fires.
AUTO_SEGMENT_S: float = 2.5
#: The drift test fires (``segment_s="auto"`` then shoots multiply) below this p-value.
DRIFT_TEST_ALPHA: float = 0.01
#: The drift test's long-run noise variance counts residual correlation up to this lag [s].
DRIFT_TEST_MEMORY_S: float = 0.25
#: Knot spacing [s] of the piecewise-linear angle drift that ``drift="auto"`` estimates.
DRIFT_KNOT_S: float = 2.5
#: ``drift="auto"`` estimates the drift only in logs at least this long [s] (two knots).
DRIFT_MIN_LOG_S: float = 2 * DRIFT_KNOT_S
_Z95 = 1.959963984540054


@dataclass(frozen=True)
class _Box:
    """The scaled bounds: ``lo``/``hi`` of the free parameters, ``x_lo``/``x_hi`` of all unknowns."""

    lo: np.ndarray
    hi: np.ndarray
    x_lo: np.ndarray
    x_hi: np.ndarray


def _unknowns(g: np.ndarray, a0: np.ndarray, r0: np.ndarray, fit_rate0: bool, nd: int = 0) -> np.ndarray:
    return np.concatenate([g, a0] + ([r0] if fit_rate0 else []) + [np.zeros(nd)])


def _choose_start(
    prob: Problem,
    model: AxisModel,
    exps: list[Experiment],
    free: list[str],
    box: _Box,
    a0: np.ndarray,
    r0: np.ndarray,
    fit_rate0: bool,
    notes: list[str],
) -> np.ndarray:
    """The scaled start of the free parameters: the model's, or K1/T_sat/M_off from the settled rates, T_sat from a scan."""
    lo, hi = box.lo, box.hi
    g0 = np.array([get_value(model, n) for n in free]) / prob.scale
    ss_start = steady_start(model, exps, free)
    if ss_start:
        x_user = _unknowns(g0, a0, r0, fit_rate0, prob.nd)
        g_ss = g0.copy()
        for name, v in ss_start.items():
            i = free.index(name)
            g_ss[i] = min(max(v / prob.scale[i], lo[i]), hi[i])
        x_ss = _unknowns(g_ss, a0, r0, fit_rate0, prob.nd)
        r_user, r_ss = prob.residuals(x_user), prob.residuals(x_ss)
        if float(r_ss @ r_ss) < float(r_user @ r_user):
            g0 = g_ss
            notes.append(
                "start from the settled rates of the long holds: "
                + ", ".join(f"{k} = {v:.4g} {FITTABLE[k][1]}" for k, v in ss_start.items())
                + " (with C1 from the starting model); it fitted better than the given start"
            )
    if "t_sat" in free:
        # The torque limit has no gradient where it never acts; start from the best of a
        # coarse scan of T_sat / (K1 theta_max) so that a limit the data need is found.
        i_t = free.index("t_sat")
        x_try = _unknowns(g0, a0, r0, fit_rate0, prob.nd)
        hold = get_value(model, "k1") * model.surface_angle_max
        cands = [g0[i_t]] + [f * hold / prob.scale[i_t] for f in (0.3, 0.45, 0.6, 0.75, 0.9, 1.05, 1.25, 1.6, 2.5)]
        costs = []
        for c in cands:
            xc = x_try.copy()
            xc[i_t] = min(max(c, lo[i_t]), hi[i_t])
            rr = prob.residuals(xc)
            costs.append(float(rr @ rr))
        best_c = cands[int(np.argmin(costs))]
        if best_c != g0[i_t]:
            notes.append(
                f"t_sat starts at {best_c * prob.scale[i_t]:.4g} N m, the best of a scan of T_sat/(K1 theta_max) in [0.3, 2.5] "
                "(a torque limit that never acts has no gradient)"
            )
        g0 = g0.copy()
        g0[i_t] = min(max(best_c, lo[i_t]), hi[i_t])
    return g0


def _solve(
    prob: Problem, x0: np.ndarray, box: _Box, *, solver: str, ftol: float, max_nfev: int, finish: bool = True
) -> Any:
    """One least-squares run from ``x0`` (LM, finished by SciPy's trf if it stalls and ``finish``; or trf alone)."""
    from scipy.optimize import least_squares as scipy_least_squares

    x_lo, x_hi = box.x_lo, box.x_hi
    x0 = np.clip(x0, x_lo, x_hi)
    if solver == "lm":
        res: Any = levenberg_marquardt(
            prob.residuals,
            x0,
            prob.jacobian,
            bounds=(x_lo, x_hi),
            ftol=ftol,
            xtol=ftol,
            gtol=ftol,
            max_nfev=max_nfev,
        )
        if res.status == FTOL and prob.sensitivities and res.nfev < max_nfev:
            # With the sensitivity Jacobian the damping can grow in the valley of the per-period switches
            # until an accepted step gains less than ftol well above the optimum (on the 30 s pitch log of
            # benchmarks/aqua_fit_axes.py: 2 residual variances above it); one restart (damping reset) confirms
            # the stop or finishes the descent, in a few evaluations.
            again = levenberg_marquardt(
                prob.residuals,
                res.x,
                prob.jacobian,
                bounds=(x_lo, x_hi),
                ftol=ftol,
                xtol=ftol,
                gtol=ftol,
                max_nfev=max_nfev - res.nfev,
            )
            if float(again.cost) <= float(res.cost):
                again.message = f"{res.message}; restarted: {again.message}"
                res = again
        if finish and res.status in (MAX_NFEV, STALLED):
            # stalled in a curved valley or out of evaluations: finish with scipy's trf
            lm_msg = res.message
            res = scipy_least_squares(
                prob.residuals,
                res.x,
                jac=cast(Any, prob.jacobian),
                bounds=(x_lo, x_hi),
                method="trf",
                x_scale="jac",
                ftol=ftol,
                xtol=ftol,
                gtol=ftol,
                max_nfev=max(4 * max_nfev, 50),
            )
            res.message = f"lm: {lm_msg}; then scipy trf: {res.message}"
        return res
    return scipy_least_squares(
        prob.residuals,
        x0,
        jac=cast(Any, prob.jacobian),
        bounds=(x_lo, x_hi),
        method="trf",
        x_scale="jac",
        ftol=ftol,
        xtol=ftol,
        gtol=ftol,
        max_nfev=max_nfev,
    )


def _optimise(
    prob: Problem,
    g0: np.ndarray,
    a0: np.ndarray,
    r0: np.ndarray,
    box: _Box,
    *,
    starts: int,
    seed: int,
    solver: str,
    ftol: float,
    max_nfev: int,
    fit_rate0: bool,
) -> Any:
    """The best of ``starts`` least-squares runs (the first from ``g0``, the others perturbed)."""
    lo, hi = box.lo, box.hi
    rng = np.random.default_rng(seed)
    best: Any = None
    for k in range(starts):
        g = g0 if k == 0 else np.clip(g0 * np.exp(rng.uniform(-math.log(3), math.log(3), g0.size)), lo, hi)
        res = _solve(prob, _unknowns(g, a0, r0, fit_rate0, prob.nd), box, solver=solver, ftol=ftol, max_nfev=max_nfev)
        if best is None or res.cost < best.cost:
            best = res
    assert best is not None
    return best


def _multistart(
    prob: Problem,
    best: Any,
    model: AxisModel,
    exps: list[Experiment],
    free: list[str],
    g0: np.ndarray,
    a0: np.ndarray,
    r0: np.ndarray,
    box: _Box,
    *,
    solver: str,
    ftol: float,
    max_nfev: int,
    fit_rate0: bool,
) -> tuple[Any, str, list[tuple[str, Any]], list[dict[str, Any]]]:
    """Screen the structured extra starts, run the promising ones to convergence, keep the lowest cost.

    Returns ``(best run, its start's label, every converged run as (label, run), a record per start)``.
    """
    ng = prob.ng
    label_best = "chosen start"
    runs: list[tuple[str, Any]] = [(label_best, best)]
    record: list[dict[str, Any]] = [
        {"start": label_best, "screen_ssr_deg2": None, "ssr_deg2": 2.0 * float(best.cost), "polished": True}
    ]
    screened = []
    for st in structured_starts(g0, free, prob.scale, box.lo, box.hi, model, exps):
        res = _solve(
            prob,
            _unknowns(st.g, a0, r0, fit_rate0, prob.nd),
            box,
            solver="lm",
            ftol=ftol,
            max_nfev=SCREEN_NFEV,
            finish=False,
        )
        screened.append((st.label, res))
        record.append(
            {"start": st.label, "screen_ssr_deg2": 2.0 * float(res.cost), "ssr_deg2": None, "polished": False}
        )
    order = sorted(range(len(screened)), key=lambda j: float(screened[j][1].cost))
    polished_x: list[np.ndarray] = [best.x[:ng]]
    n_pol = 0
    for j in order:
        label, res = screened[j]
        if n_pol >= MAX_POLISH or not float(res.cost) < POLISH_RATIO * float(best.cost):
            break
        if float(res.cost) >= float(best.cost) * (1.0 - 1e-3) and (
            float(res.cost) <= float(best.cost) * (1.0 + 1e-3) and same_basin(res.x[:ng], best.x[:ng])
        ):
            continue  # already at the chosen start's optimum
        if any(same_basin(res.x[:ng], x, tol=2e-3) for x in polished_x):
            continue
        # Levenberg-Marquardt alone on a budget of POLISH_NFEV: a polish that stalls in a curved valley far
        # above the best cost is not worth the full budget and SciPy's trust-region finish (on 30 s at 1 kHz
        # one such finish took 25 s of the 29 s fit); the winner alone gets them below
        full = _solve(prob, res.x, box, solver=solver, ftol=ftol, max_nfev=min(max_nfev, POLISH_NFEV), finish=False)
        n_pol += 1
        polished_x.append(full.x[:ng])
        runs.append((label, full))
        record[j + 1].update(ssr_deg2=2.0 * float(full.cost), polished=True)
    winner = min(runs, key=lambda lr: float(lr[1].cost))
    if winner is not runs[0] and solver == "lm" and winner[1].status in (MAX_NFEV, STALLED):
        k = runs.index(winner)
        done = _solve(prob, winner[1].x, box, solver=solver, ftol=ftol, max_nfev=max_nfev)
        if float(done.cost) <= float(winner[1].cost):
            runs[k] = winner = (winner[0], done)
            record[1 + [r["start"] for r in record[1:]].index(winner[0])].update(ssr_deg2=2.0 * float(done.cost))
    # a minimum lower than the chosen start's by less than the noise (chi2_0.95(k) s^2) is a tie: keep the chosen one
    dof = max(prob.nres - best.x.size, 1)
    tol = chi2_95(ng) * 2.0 * float(winner[1].cost) / dof
    if 2.0 * (float(best.cost) - float(winner[1].cost)) <= tol:
        winner = runs[0]
    return winner[1], winner[0], runs, record


@dataclass(frozen=True)
class _Uncertainty:
    s2: float  # residual variance [deg^2]
    se: np.ndarray  # standard errors of all unknowns (physical units; inf where undetermined)
    corr: np.ndarray  # correlation matrix of the free parameters
    deficient: int  # rank deficiency of J
    undetermined: np.ndarray  # unknowns along a null direction of J
    J: np.ndarray  # the central-difference Jacobian at the optimum


def _uncertainty(prob: Problem, x: np.ndarray, resid: np.ndarray, ssr: float) -> _Uncertainty:
    """Covariance ``s^2 (J^T J)^-1`` from a central-difference Jacobian at the optimum."""
    dof = max(prob.nres - x.size, 1)
    s2 = ssr / dof
    J = prob.jacobian(x, central=True)
    # (J^T J)^-1 from the column-scaled Gram matrix (cheap, no BLAS on the tall J); directions whose
    # singular value is below 1e-6 of the largest are treated as undetermined
    G, _, _ = normal_equations(J, resid)
    dn = np.sqrt(np.diag(G))
    dn = np.where(dn > 0, dn, 1.0)
    lam, V = np.linalg.eigh(G / np.outer(dn, dn))
    lam_tol = max(float(lam.max()), 0.0) * 1e-12
    keep = lam > lam_tol
    inv = np.where(keep, 1.0 / np.where(keep, lam, 1.0), 0.0)
    cov_x = ((V * inv) @ V.T) / np.outer(dn, dn) * s2
    deficient = int(np.sum(~keep))
    Vt = V.T
    sc = np.concatenate([prob.scale, np.ones(x.size - prob.ng)])
    cov = cov_x * np.outer(sc, sc)
    se_all = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    undetermined = np.zeros(x.size, dtype=bool)
    if deficient:  # parameters moving along a null direction of J are not determined at all
        null = Vt[~keep]
        undetermined = np.max(np.abs(null), axis=0) > 1e-3
        se_all = np.where(undetermined, np.inf, se_all)
    se_g = se_all[: prob.ng]
    d = np.where(se_g > 0, se_g, 1.0)
    corr = cov[: prob.ng, : prob.ng] / np.outer(d, d)
    np.fill_diagonal(corr, 1.0)
    return _Uncertainty(s2, se_all, corr, deficient, undetermined, J)


def _estimates(
    fitted: AxisModel,
    free: list[str],
    g: np.ndarray,
    bnds: Mapping[str, tuple[float, float]],
    unc: _Uncertainty,
    warnings: list[str],
) -> list[ParamEstimate]:
    """Every fittable parameter (free ones with SE and 95 % interval); warnings for bounds and poor determination."""
    se_g = unc.se[: len(free)]
    estimates = []
    for name in FITTABLE:
        unit = FITTABLE[name][1]
        if name in free:
            i = free.index(name)
            v = float(g[i])
            lo_b, hi_b = bnds[name]
            at_b = bool(
                math.isclose(v, lo_b, rel_tol=1e-6, abs_tol=1e-12) or math.isclose(v, hi_b, rel_tol=1e-6, abs_tol=1e-12)
            )
            if at_b:
                warnings.append(
                    f"{name} = {v:.6g} {unit} is at its bound [{lo_b:g}, {hi_b:g}]; its standard error is not meaningful"
                )
            se = float(se_g[i])
            estimates.append(ParamEstimate(name, v, unit, True, se, v - _Z95 * se, v + _Z95 * se, at_b))
            if v != 0 and math.isfinite(se) and se > abs(v):
                warnings.append(
                    f"{name} is poorly determined: standard error {se:.3g} exceeds the value {v:.3g} {unit}"
                )
        else:
            estimates.append(ParamEstimate(name, get_value(fitted, name), unit, False))
    return estimates


def _refitter(
    prob: Problem, x: np.ndarray, resid: np.ndarray, box: _Box, *, solver: str, ftol: float, max_nfev: int
) -> Any:
    """A function refitting the unknowns to measurements moved by resampled residuals (for the bootstrap)."""
    import copy

    base_pred = [m + resid[prob.offsets[j] : prob.offsets[j + 1]] * math.pi / 180.0 for j, m in enumerate(prob.meas)]

    def refit(es: np.ndarray) -> np.ndarray:
        p2 = copy.copy(prob)
        p2.meas = [bp + es[prob.offsets[j] : prob.offsets[j + 1]] * math.pi / 180.0 for j, bp in enumerate(base_pred)]
        p2._last = None  # the latest residuals belong to the original measurements
        return _solve(p2, x, box, solver=solver, ftol=ftol, max_nfev=max_nfev).x

    return refit


@with_single_threaded_blas
def fit_initial_only(
    model: AxisModel, exps: list[Experiment], backend: str, fit_rate0: bool
) -> list[tuple[float, float]]:
    """Initial angle [rad] and rate [rad/s] of each (validation) log with the model fixed."""
    from scipy.optimize import least_squares as scipy_least_squares

    out = []
    for e in exps:
        prob = Problem(model, [], [e], backend, fit_rate0)
        x0 = np.array([e.angle[0]] + ([rate_guess(e)] if fit_rate0 else []))
        res = scipy_least_squares(
            prob.residuals,
            x0,
            jac=cast(Any, prob.jacobian),
            method="trf",
            x_scale="jac",
            ftol=1e-12,
            xtol=1e-12,
            gtol=1e-12,
            max_nfev=100,
        )
        _, a0, r0 = prob.split(res.x)
        out.append((float(a0[0]), float(r0[0])))
    return out


def _check_arguments(exps: list[Experiment], model: Any, backend: str, solver: str, starts: Any) -> None:
    if not exps:
        raise ParameterError("fit needs at least one estimation log")
    if not isinstance(model, AxisModel):
        raise ParameterError(f"model must be an AxisModel, got {type(model).__name__}")
    check_backend(backend)
    if solver not in SOLVERS:
        raise ParameterError(f"solver = {solver!r} is not valid: must be 'lm' or 'scipy'")
    if not (isinstance(starts, int) and starts >= 1):
        raise ParameterError(f"starts = {starts!r} must be an integer >= 1")


def _long_run_variance(r: np.ndarray, lags: int) -> float:
    """Bartlett (Newey-West) long-run variance [unit of r squared] of ``r`` over ``lags`` [samples]."""
    from .bootstrap import acf

    r = np.asarray(r, dtype=float)
    c0 = float(np.mean((r - r.mean()) ** 2))
    L = int(max(0, min(lags, r.size - 2)))
    if L == 0 or c0 <= 0:
        return c0
    rho = acf(r, L)[1:]
    w = 1.0 - np.arange(1, L + 1) / (L + 1)
    return max(c0 * (1.0 + 2.0 * float(np.sum(w * rho))), 1e-3 * c0)


@with_single_threaded_blas
def drift_test(
    J: np.ndarray, resid: np.ndarray, offsets: Sequence[int] | np.ndarray, times: Sequence[np.ndarray], segment_s: float
) -> dict[str, Any]:
    """Score (Lagrange-multiplier) test for a slow angle drift in the residuals of a single-shooting fit.

    The alternative: each log's angle carries a bias piecewise linear in time with knots every
    ``segment_s`` [s] (:func:`~aquarom.aqua.identify.residuals.drift_basis`). Its columns, made orthogonal
    to the fit's Jacobian ``J`` [deg per unknown], are tested against the residuals ``resid`` [deg] (rows
    ``offsets[j]:offsets[j+1]`` of log ``j``, ``offsets`` [samples], sample times ``times[j]`` [s]), each log's rows scaled by its
    long-run noise standard deviation (Bartlett, correlation up to :data:`DRIFT_TEST_MEMORY_S`), so that
    coloured noise of short memory does not fire the test; the statistic is chi-square with one degree of
    freedom per knot under no drift. Returns ``{"statistic", "dof", "p", "alpha", "drift"}``.
    """
    from scipy.stats import chi2

    from .residuals import drift_basis

    n, k = J.shape
    cols, w = [], np.empty(n)
    for j, t in enumerate(times):
        a, b = int(offsets[j]), int(offsets[j + 1])
        B = drift_basis(t, segment_s)
        full = np.zeros((n, B.shape[1]))
        full[a:b] = B
        cols.append(full)
        dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
        lrv = _long_run_variance(resid[a:b], int(math.ceil(DRIFT_TEST_MEMORY_S / max(dt, 1e-12))))
        w[a:b] = 1.0 / math.sqrt(lrv) if lrv > 0 else 0.0
    D = np.hstack(cols) * w[:, None]
    Jw = J[:, :k] * w[:, None]
    rw = resid[:n] * w
    Q, _ = np.linalg.qr(Jw)
    Dt = D - Q @ (Q.T @ D)
    g = Dt.T @ rw
    G = Dt.T @ Dt
    lam, V = np.linalg.eigh(G)
    keep = lam > max(float(lam.max()), 0.0) * 1e-9
    z = (V.T @ g)[keep]
    stat = float(np.sum(z**2 / lam[keep]))
    dof = int(np.sum(keep))
    p = float(chi2.sf(stat, dof)) if dof else 1.0
    return {"statistic": stat, "dof": dof, "p": p, "alpha": DRIFT_TEST_ALPHA, "drift": bool(p < DRIFT_TEST_ALPHA)}


def drift_choice(
    drift: str | float | None, exps: Sequence[Experiment], segment_s: float | None
) -> tuple[float | None, str]:
    """``(knot spacing [s] or None, why)``: the angle-drift terms :func:`fit` estimates for ``drift``
    (``"auto"``, ``None``/``"none"`` or a knot spacing [s]) on the logs ``exps``, with multiple shooting
    segments of ``segment_s`` [s] (or ``None``)."""
    if drift is None or drift == "none":
        return None, "none (drift=None)"
    if isinstance(drift, str):
        if drift != "auto":
            raise ParameterError(
                f"drift = {drift!r} is not valid: choose 'auto', None/'none' or a knot spacing [s] > 0"
            )
        if segment_s is not None:
            return None, "none: multiple shooting (segment_s) absorbs the drift in the segments' initial angles"
        shortest = min(e.duration for e in exps)
        if shortest < DRIFT_MIN_LOG_S:
            return None, f"none: the shortest log ({shortest:.3g} s) is shorter than {DRIFT_MIN_LOG_S:g} s"
        return DRIFT_KNOT_S, f"auto: piecewise-linear angle drift with knots every {DRIFT_KNOT_S:g} s"
    if isinstance(drift, bool) or not isinstance(drift, (int, float)) or not (math.isfinite(drift) and drift > 0):
        raise ParameterError(f"drift = {drift!r} is not valid: choose 'auto', None/'none' or a knot spacing [s] > 0")
    if segment_s is not None:
        raise ParameterError(
            f"drift = {drift!r} s and segment_s = {segment_s!r} s: choose one remedy for drift (multiple shooting or "
            "estimated drift terms), not both"
        )
    return float(drift), f"piecewise-linear angle drift with knots every {float(drift):g} s (drift={drift!r})"


@with_single_threaded_blas
def fit(
    experiments: Sequence[Experiment],
    model: AxisModel,
    *,
    free: Iterable[str] = DEFAULT_FREE,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    validate: Sequence[Experiment] = (),
    damping: str = "linear",
    fit_initial_rate: bool = True,
    starts: int = 1,
    seed: int = 0,
    backend: str = "compiled",
    max_nfev: int = 200,
    ftol: float = 1e-8,
    solver: str = "lm",
    split_damping: bool = True,
    multistart: bool = True,
    segment_s: float | str | None = None,
    continuity: float = 1.0,
    drift: str | float | None = None,
    bootstrap: int = 0,
    bootstrap_seed: int = 0,
    bootstrap_refit: bool = False,
    bootstrap_scheme: str = "ar-sieve",
    bootstrap_jacobian: str = "spread",
    jacobian: str = "differences",
) -> FitResult:
    """Joint least-squares fit of ``model``'s free parameters to ``experiments``.

    It runs with the BLAS on one thread (:func:`aquarom.optimize.blas.single_threaded_blas`), so that the
    fitted values are the same bits on any core count and any ``OPENBLAS_NUM_THREADS``.

    Parameters
    ----------
    experiments:
        Estimation logs (:func:`~aquarom.aqua.logs.load_log`), all of one axis.
    model:
        Starting model (e.g. the axis preset); its fixed parameters, ``I`` included, are kept.
    free:
        Model parameters to fit (see :data:`~aquarom.aqua.identify.FITTABLE`); the others stay as in ``model``.
    bounds:
        ``{name: (low, high)}`` overriding the default bounds [SI unit of each parameter].
    validate:
        Validation logs: predicted with the fitted parameters (initial state fitted).
    damping:
        ``"linear"`` (the paper's model: ``c2`` fixed at 0) or ``"linear+quadratic"``
        (``c2`` free as well).
    fit_initial_rate:
        Fit each log's initial rate (default) or take it from the log's rate column
        (0 if absent).
    starts:
        Number of starts; the extra ones perturb the free parameters at random
        (log-uniform within a factor 3, seeded) and the best is kept.
    seed:
        Seed of the extra starts.
    backend:
        ``"compiled"`` or ``"reference"`` (plain Python, for checks and benchmarks).
    max_nfev:
        Limit on residual evaluations per start [-] (Jacobian evaluations not counted).
    ftol:
        Stop when an accepted step lowers the cost by less than this fraction [-].
    split_damping:
        With ``damping="linear+quadratic"`` and a start without quadratic damping, start
        from half the linear damping plus an equal quadratic share at the 90th-percentile
        rate (default), or from ``c2 = 0`` exactly (``False``).
    multistart:
        Also start from structurally different points (``K2 = 0``, a weak and a strong
        transient, the body time constant halved and doubled, the linear-damping start;
        see :mod:`aquarom.aqua.identify.multistart`), keep the lowest cost, and report
        when distinct minima fit the logs equally well (``FitResult.identifiable``,
        ``FitResult.minima``, an :class:`~aquarom.errors.AquaromWarning`). Default on;
        ``False`` gives the single-start fit of earlier versions.
    segment_s:
        Multiple shooting: cut every log into segments of this length [s], each with its own
        fitted initial angle and rate (see :mod:`aquarom.aqua.identify.shooting`); for long
        logs with drift. ``None`` (default): single shooting, one initial state per log. ``"auto"``:
        single shooting, then a score test for a slow angle drift in its residuals
        (:func:`drift_test`, robust to coloured noise of short memory); if it fires (p below
        :data:`DRIFT_TEST_ALPHA`) the fit is redone by multiple shooting with segments of
        :data:`AUTO_SEGMENT_S` (2.5 s), started from the single-shooting optimum. The choice and
        the test are recorded in ``FitResult.optimizer["shooting"]`` (and the model export).
        Not the default: the test also fires on model error (a model whose structure is not the
        data's, a wrong local minimum), where multiple shooting changes the fit without a drift
        to remove, and on the coverage study's small drift it did not raise the coverage.
    continuity:
        Weight [s] of the rate-continuity penalty at the segment boundaries (multiple shooting
        only; 0: none).
    drift:
        Angle drift of the IMU estimated as nuisance unknowns: a bias piecewise linear in time
        per log, zero at its first sample, with knots every ``drift`` seconds [s] (exact Jacobian
        columns, no extra model evaluations). ``"auto"``: knots every :data:`DRIFT_KNOT_S`
        (2.5 s) in single-shooting fits of logs at least :data:`DRIFT_MIN_LOG_S` long, none
        otherwise; ``None`` (default): none. A bias linear in time cannot be told from ``M_off``
        (a constant moment gives a constant rate) except by the transients, so ``m_off`` is then
        poorly determined; for drift prefer multiple shooting (``segment_s``). The choice is
        recorded in ``FitResult.optimizer["drift"]``.
    bootstrap:
        Number of bootstrap resamples [-] (0: none; at least 20): intervals that
        survive coloured noise and drift, reported beside the white-noise ones
        (``ParamEstimate.boot_low``/``boot_high``; :mod:`aquarom.aqua.identify.bootstrap`).
    bootstrap_seed:
        Seed of the resampling [-].
    bootstrap_refit:
        Refit each resample by least squares (slow) instead of one Gauss-Newton step from the optimum.
    bootstrap_scheme:
        ``"ar-sieve"`` (default: an autoregression of the residuals resampled by its innovations) or
        ``"moving-block"`` (see :mod:`aquarom.aqua.identify.bootstrap`).
    bootstrap_jacobian:
        The Jacobian of the bootstrap's Gauss-Newton step: ``"spread"`` (default: central differences with
        steps of one bootstrap standard error, iterated, the secant slope over the estimates' spread; the
        flipper model's residuals are not smooth at smaller scales) or ``"local"`` (the 1e-6 step of the
        white-noise intervals); see :func:`~aquarom.aqua.identify.bootstrap.spread_jacobian`.
    jacobian:
        The optimiser's Jacobian: ``"differences"`` (default: forward differences, one model run per free
        parameter) or ``"sensitivities"`` (forward sensitivities integrated alongside the model, one
        compiled run per log, :meth:`~aquarom.aqua.identify.residuals.Problem.sensitivity_jacobian`, where
        they apply: single shooting, the small-angle flipper with linear damping, only C1, K1, K2, T_sat,
        M_off free; finite differences otherwise; the default of
        :func:`~aquarom.aqua.identify.fit_axes`). Both reach the same minimum to the fit's tolerance, not
        to the last digit (the residuals are not smooth at the per-period switches, and the stopping
        tests decide on small gains), so the single-axis default stays the one the reproduction's claims
        were computed with. The intervals' Jacobian is central differences either way.
    solver:
        ``"lm"`` (default: the bounded Levenberg-Marquardt of
        :func:`aquarom.optimize.least_squares.levenberg_marquardt`, fast for many samples, handing
        over to SciPy's trust-region reflective method if it stalls) or ``"scipy"``
        (:func:`scipy.optimize.least_squares`, trust-region reflective, alone); both minimise
        the same sum of squares.
    """
    t_start = time.perf_counter()
    exps = list(experiments)
    vals = list(validate)
    _check_arguments(exps, model, backend, solver, starts)
    damping = "linear+quadratic" if damping == "quadratic" else damping
    model, free_l, bnds = check_free_and_bounds(model, list(free), bounds, damping)
    if bootstrap_scheme not in ("moving-block", "ar-sieve"):
        raise ParameterError(
            f"bootstrap_scheme = {bootstrap_scheme!r} is not valid: choose 'moving-block' or 'ar-sieve'"
        )
    if bootstrap_jacobian not in ("spread", "local"):
        raise ParameterError(f"bootstrap_jacobian = {bootstrap_jacobian!r} is not valid: choose 'spread' or 'local'")
    if bootstrap and not (isinstance(bootstrap, int) and bootstrap >= 20):
        raise ParameterError(f"bootstrap = {bootstrap!r} must be 0 or an integer >= 20 (resamples)")
    if jacobian not in ("sensitivities", "differences"):
        raise ParameterError(f"jacobian = {jacobian!r} is not valid: choose 'sensitivities' or 'differences'")
    auto_shooting = isinstance(segment_s, str)
    if auto_shooting and segment_s != "auto":
        raise ParameterError(f"segment_s = {segment_s!r} is not valid: choose 'auto', None or a segment length [s] > 0")
    seg_fixed: float | None = None if isinstance(segment_s, str) else segment_s
    drift_s, drift_why = drift_choice(drift, exps, seg_fixed)
    model, start_notes = starting_values(model, free_l, bnds, exps, split_damping)
    prob: Problem
    if seg_fixed is not None:
        prob = SegmentedProblem(model, free_l, exps, backend, fit_initial_rate, seg_fixed, continuity)
    else:
        prob = Problem(model, free_l, exps, backend, fit_initial_rate, drift_s)
    prob.use_sensitivities = jacobian == "sensitivities"
    lo = np.array([bnds[n][0] for n in free_l]) / prob.scale
    hi = np.array([bnds[n][1] for n in free_l]) / prob.scale
    prob.x_lo, prob.x_hi = lo, hi
    a0 = np.array([e.angle[0] for e in prob.exps])
    r0 = prob.rate0_fixed.copy()
    box = _Box(
        lo,
        hi,
        np.concatenate(
            [lo, np.full(prob.ne, -np.inf)]
            + ([np.full(prob.ne, -50.0)] if fit_initial_rate else [])
            + [np.full(prob.nd, -np.inf)]
        ),
        np.concatenate(
            [hi, np.full(prob.ne, np.inf)]
            + ([np.full(prob.ne, 50.0)] if fit_initial_rate else [])
            + [np.full(prob.nd, np.inf)]
        ),
    )
    g0 = _choose_start(prob, model, exps, free_l, box, a0, r0, fit_initial_rate, start_notes)
    best = _optimise(
        prob,
        g0,
        a0,
        r0,
        box,
        starts=starts,
        seed=seed,
        solver=solver,
        ftol=ftol,
        max_nfev=max_nfev,
        fit_rate0=fit_initial_rate,
    )
    runs: list[tuple[str, Any]] = [("chosen start", best)]
    ms_record: list[dict[str, Any]] = []
    best_label = "chosen start"
    if multistart:
        best0 = best
        best, best_label, runs, ms_record = _multistart(
            prob,
            best,
            model,
            exps,
            free_l,
            g0,
            a0,
            r0,
            box,
            solver=solver,
            ftol=ftol,
            max_nfev=max_nfev,
            fit_rate0=fit_initial_rate,
        )
        if best is not best0:
            start_notes.append(
                f"multi-start: the start '{best_label}' reached a lower sum of squares ({2 * best.cost:.6g} deg^2) "
                f"than the chosen start ({2 * best0.cost:.6g} deg^2); its minimum is reported"
            )
    x = best.x
    g, a0f, r0f = prob.split(x)
    fitted = prob.model_for(g)
    resid = prob.residuals(x)
    ssr = float(np.dot(resid, resid))
    N = prob.nres
    kfree = x.size
    unc = _uncertainty(prob, x, resid, ssr)
    shooting_info: dict[str, Any] = {
        "mode": "auto" if auto_shooting else ("multiple" if seg_fixed is not None else "single"),
        "chosen": "multiple" if seg_fixed is not None else "single",
        "segment_s": seg_fixed,
        "drift_test": None,
        "why": "segment_s given" if seg_fixed is not None else "segment_s=None",
    }
    redo = False
    if auto_shooting:
        if drift_s is not None:
            shooting_info["why"] = "auto: single shooting (the drift is estimated as nuisance terms, drift=...)"
        elif max(e.duration for e in exps) < 2 * AUTO_SEGMENT_S:
            shooting_info["why"] = f"auto: single shooting (no log is {2 * AUTO_SEGMENT_S:g} s long)"
        else:
            test = drift_test(unc.J, resid, prob.offsets, [e.t for e in exps], AUTO_SEGMENT_S)
            shooting_info["drift_test"] = test
            redo = test["drift"]
            shooting_info["why"] = (
                f"auto: the drift test fired (chi2 = {test['statistic']:.3g} on {test['dof']} dof, p = {test['p']:.2g} "
                f"< {DRIFT_TEST_ALPHA:g}): multiple shooting with {AUTO_SEGMENT_S:g} s segments"
                if redo
                else f"auto: single shooting (drift test p = {test['p']:.2g} >= {DRIFT_TEST_ALPHA:g})"
            )
    boot: dict[str, Any] = {}
    if bootstrap and not redo:
        refit_fn = None
        if bootstrap_refit:
            refit_fn = _refitter(prob, x, resid, box, solver=solver, ftol=ftol, max_nfev=max_nfev)
        spread: dict[str, Any] = {}
        if bootstrap_jacobian == "spread" and refit_fn is None:
            J_boot, _, spread = spread_jacobian(
                lambda st: prob.jacobian(x, central=True, steps=st),
                x,
                resid,
                prob.offsets,
                prob.scale,
                prob.ng,
                bounds=(prob.x_lo, prob.x_hi),
                resamples=bootstrap,
                seed=bootstrap_seed,
                scheme=bootstrap_scheme,
            )
        else:
            J_boot = prob.jacobian(x, central=True)
        boot = block_bootstrap(
            x,
            resid,
            J_boot,
            prob.offsets,
            prob.scale,
            prob.ng,
            resamples=bootstrap,
            seed=bootstrap_seed,
            refit=refit_fn,
            scheme=bootstrap_scheme,
        )
        boot["jacobian"] = "spread" if spread else "local"
        if spread:
            boot["spread_iterations"] = spread["iterations"]
            boot["spread_converged"] = spread["converged"]
            boot["spread_steps_rel"] = spread["steps_rel"]

    warnings: list[str] = []
    notes = [
        f"I is fixed at {fitted.body.inertia:g} kg m^2 (not identifiable: I, C1, C2, K1, K2, T_sat and M_off can all be "
        "scaled by one factor without changing the response); the fitted values are the identifiable ratios "
        "C1/I, C2/I, K1/I, K2/I, T_sat/I, M_off/I times this I",
        "each log's initial angle (which absorbs a constant IMU angle bias) "
        + ("and initial rate are" if fit_initial_rate else "is")
        + " fitted; validation logs get their own initial state with the model parameters fixed",
        f"standard errors from a central-difference Jacobian, s^2 = SSR/(N-k) = {unc.s2:.4g} deg^2, 95 % intervals = +-1.96 SE",
    ] + start_notes
    if unc.deficient:
        names_u = [free_l[i] for i in range(prob.ng) if unc.undetermined[i]]
        warnings.append(
            f"the Jacobian is rank-deficient by {unc.deficient}: "
            + (
                f"{', '.join(names_u)} not determined by these logs (no influence on the angle, e.g. a torque limit that never acts); "
                "fix them or use logs that excite them"
                if names_u
                else "some combinations of the initial states are not determined"
            )
        )
    estimates = _estimates(fitted, free_l, g, bnds, unc, warnings)
    if boot:
        from dataclasses import replace as _dc_replace

        for i, name in enumerate(free_l):
            k = [e.name for e in estimates].index(name)
            estimates[k] = _dc_replace(
                estimates[k],
                boot_se=float(boot["se"][i]),
                boot_low=float(boot["ci_low"][i]),
                boot_high=float(boot["ci_high"][i]),
            )
        notes.append(
            f"bootstrap intervals: {boot['scheme']} bootstrap of the residuals, {bootstrap} resamples "
            + (
                f"({boot['method']}), block lengths {sorted(set(boot['block_lengths']))} samples "
                "(max(n^(1/3), 3 x the decorrelation lag), at most n/8)"
                if boot["scheme"] == "moving-block"
                else f"({boot['method']}), AR orders {sorted(set(boot['ar_orders']))} (Yule-Walker, AIC)"
            )
            + f", 95 % intervals = estimate +- {boot['t_quantile']:.3f} bootstrap SE"
            + (
                "; Gauss-Newton step with the Jacobian at the estimates' spread (central differences of one "
                f"bootstrap SE, {boot['spread_iterations']} iterations"
                + ("" if boot.get("spread_converged") else ", not converged to 5 %")
                + ")"
                if boot.get("jacobian") == "spread"
                else ""
            )
        )
    rivals: list[dict[str, Any]] = []
    tol_ssr = math.nan
    if multistart:
        others = [(lab, prob.split(r.x)[0], 2.0 * float(r.cost), int(r.status) > 0) for lab, r in runs if r is not best]
        tol_ssr, rivals = near_equal_minima(g, ssr, unc.se[: prob.ng], unc.s2, free_l, others)
    if rivals:
        msg = (
            "the fit is not identifiable from these logs: distinct minima fit them equally well "
            f"(sum of squares within chi2_0.95(k) s^2 = {tol_ssr:.3g} deg^2 of the best, from the start '{best_label}'): "
            + describe_rivals(g, free_l, rivals)
            + "; the reported values are one of several and their intervals are too narrow. Remedy: "
            + REMEDY
        )
        warnings.append(msg)
        _warnings.warn(msg, AquaromWarning, stacklevel=2)
    if redo:
        from dataclasses import replace as _replace

        shooting_info.update(chosen="multiple", segment_s=AUTO_SEGMENT_S)
        r2 = fit(
            exps,
            fitted,
            free=free_l,
            bounds=bounds,
            validate=vals,
            damping=damping,
            fit_initial_rate=fit_initial_rate,
            starts=1,
            seed=seed,
            backend=backend,
            max_nfev=max_nfev,
            ftol=ftol,
            solver=solver,
            split_damping=split_damping,
            multistart=False,
            segment_s=AUTO_SEGMENT_S,
            continuity=continuity,
            drift=None,
            bootstrap=bootstrap,
            bootstrap_seed=bootstrap_seed,
            bootstrap_refit=bootstrap_refit,
            bootstrap_scheme=bootstrap_scheme,
            bootstrap_jacobian=bootstrap_jacobian,
            jacobian=jacobian,
        )
        opt = dict(r2.optimizer)
        opt.update(
            shooting=shooting_info,
            nfev=int(opt["nfev"]) + int(prob.nfev),
            single_shooting_nfev=int(prob.nfev),
            multistart={
                "enabled": multistart,
                "best_start": best_label,
                "ssr_tolerance_deg2": tol_ssr,
                "starts": ms_record,
            },
            seconds=time.perf_counter() - t_start,
        )
        return _replace(
            r2,
            optimizer=opt,
            notes=(
                shooting_info["why"] + "; started from the single-shooting optimum (its multi-start chose the basin)",
            )
            + r2.notes,
            warnings=tuple(w for w in warnings if "not identifiable" in w) + r2.warnings,
            identifiable=r2.identifiable and not rivals,
            minima=tuple(rivals) + r2.minima,
        )
    corr = unc.corr
    pairs = [
        f"{free_l[i]}-{free_l[j]} ({corr[i, j]:+.3f})"
        for i in range(prob.ng)
        for j in range(i + 1, prob.ng)
        if abs(corr[i, j]) > _CORR_WARN
    ]
    if pairs:
        warnings.append(
            f"strongly correlated parameters (|r| > {_CORR_WARN}): {', '.join(pairs)}; the logs hardly separate them "
            "(their combinations are well determined, the single values less so)"
        )

    preds = prob.predict(g, a0f, r0f)
    drifts = prob.drift_of(x)
    drift_info: dict[str, Any] = {"mode": "auto" if drift == "auto" else drift, "knot_s": drift_s, "why": drift_why}
    if prob.nd:
        preds = [p + d for p, d in zip(preds, drifts)]  # the fit's prediction: the model angle plus the drift
        drift_info["knots"] = [int(b.shape[1]) for b in prob.drift_bases]
        drift_info["end_drift_deg"] = [math.degrees(float(d[-1])) for d in drifts]
        drift_info["max_abs_drift_deg"] = [math.degrees(float(np.max(np.abs(d)))) for d in drifts]
        notes.append(
            f"angle drift estimated: a bias piecewise linear in time per log, knots every {drift_s:g} s "
            f"({prob.nd} nuisance unknowns, exact Jacobian columns); largest fitted drift "
            f"{max(drift_info['max_abs_drift_deg']):.3g} deg; 'model_deg' of the predictions includes it "
            "('drift_deg' alone); drift=None switches it off"
        )
    shooting: dict[str, Any] = {}
    if isinstance(prob, SegmentedProblem):
        jumps = [
            math.degrees(float(a0f[k + 1] - preds[k][-1])) for k in prob.boundaries
        ]  # fitted angle at a segment's start minus the model angle at the previous one's last sample
        shooting = {
            "segment_s": prob.segment_s,
            "segments": len(prob.segments),
            "continuity_s": prob.continuity,
            "angle_jumps_deg": jumps,
            "initial_angles_deg": [math.degrees(float(v)) for v in a0f],
            "initial_rates_deg_s": [math.degrees(float(v)) for v in r0f],
        }
        notes.append(
            f"multiple shooting: {len(prob.segments)} segments of {prob.segment_s:g} s, each with its own initial angle "
            f"and rate; rate continuity penalty {prob.continuity:g} s; the angle is free to jump at the boundaries "
            f"(largest jump {max((abs(j) for j in jumps), default=0.0):.3g} deg: the drift absorbed)"
        )
        first = prob.first_segments()
        preds = prob.per_log(preds)
        a0f, r0f = a0f[first], r0f[first]
    est_metrics = tuple(
        log_metrics(e.name, "estimation", e.angle, p, float(a), float(r)) for e, p, a, r in zip(exps, preds, a0f, r0f)
    )
    lag = [m.residual_lag1 for m in est_metrics if math.isfinite(m.residual_lag1)]
    diagnostics = residual_diagnostics(
        [np.degrees(p - e.angle) for e, p in zip(exps, preds)],
        [e.name for e in exps],
        [float(np.median(np.diff(e.t))) for e in exps],
    )
    if lag and max(lag) > 0.5:
        warnings.append(
            f"residuals are strongly autocorrelated (lag-1 up to {max(lag):.2f}): model error or coloured noise; "
            "the standard errors and intervals are then too optimistic"
        )
    if not diagnostics["white_noise"]:
        warnings.append(
            f"the white-noise assumption of the intervals fails: Ljung-Box p = {diagnostics['ljung_box_p_min']:.2g} "
            f"< {diagnostics['alpha']:g} (residuals autocorrelated: coloured noise, drift or model error); "
            + (
                "use the bootstrap intervals"
                if boot
                else "use bootstrap intervals (bootstrap=200, --bootstrap 200) and for drift multiple shooting (segment_s, --multiple-shooting)"
            )
        )
    predictions: dict[str, dict[str, Any]] = {
        e.name: {"t": e.t, "measured_deg": np.degrees(e.angle), "model_deg": np.degrees(p), "role": "estimation"}
        for e, p in zip(exps, preds)
    }
    if prob.nd:
        for e, d in zip(exps, drifts):
            predictions[e.name]["drift_deg"] = np.degrees(d)
    val_metrics: list[LogMetrics] = []
    if vals:
        inits = fit_initial_only(fitted, vals, backend, fit_initial_rate)
        for e, (a, r) in zip(vals, inits):
            p = simulate_experiment(fitted, e, a, r, backend=backend)
            val_metrics.append(log_metrics(e.name, "validation", e.angle, p, a, r))
            predictions[e.name] = {
                "t": e.t,
                "measured_deg": np.degrees(e.angle),
                "model_deg": np.degrees(p),
                "role": "validation",
            }
    lnL = N * math.log(ssr / N) if ssr > 0 else -math.inf
    for e in exps + vals:
        for note in e.notes:
            notes.append(f"{e.name}: {note}")
    return FitResult(
        model=fitted,
        estimates=tuple(estimates),
        free=tuple(free_l),
        correlation=corr,
        estimation=est_metrics,
        validation=tuple(val_metrics),
        ssr=ssr,
        n=N,
        k=kfree,
        aic=lnL + 2 * kfree,
        bic=lnL + kfree * math.log(N),
        sigma_deg=math.sqrt(unc.s2),
        damping=damping,
        warnings=tuple(warnings),
        notes=tuple(notes),
        identifiable=not rivals,
        minima=tuple(rivals),
        optimizer={
            "success": bool(best.success),
            "status": int(best.status),
            "message": str(best.message),
            "nfev": int(prob.nfev),
            "starts": starts,
            "multistart": {
                "enabled": multistart,
                "best_start": best_label,
                "ssr_tolerance_deg2": tol_ssr,
                "starts": ms_record,
            },
            "solver": solver,
            "jacobian": "sensitivities" if prob.sensitivities else "differences",
            "backend": backend,
            "drift": drift_info,
            "shooting": shooting_info,
            "seconds": time.perf_counter() - t_start,
        },
        predictions=predictions,
        diagnostics=diagnostics,
        bootstrap=boot,
        shooting=shooting,
    )
