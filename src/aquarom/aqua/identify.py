"""Fitting the axis model to IMU logs: one joint least-squares fit over several experiments.

:func:`fit` estimates the chosen model parameters (shared by all experiments) and
each experiment's initial body angle and rate by minimising the squared angle error
[deg^2] over every sample of every estimation log, within bounds, by a bounded
Levenberg-Marquardt on the normal equations (default; it hands over to
:func:`scipy.optimize.least_squares` if it stalls) or by ``least_squares``
(trust-region reflective) alone. Before that it picks a start: the given model, or
K1, T_sat and M_off from the settled rates of the logs' long holds if these fit
better, and T_sat from a coarse scan (a torque limit that never acts has no
gradient). It then
reports, for the estimation and the validation logs, the fit % (normalised RMSE
fit), the RMSE and the largest error in degrees and the largest error in % of the
test range (the paper's metric, section V-E), and standard errors and 95 %
intervals of the parameters from the Jacobian at the optimum.

Identifiability
    The response is unchanged when ``I, C1, C2, K1, K2, T_sat, M_off`` are scaled by one
    factor, so ``I`` is never fitted: it stays at the value of the starting model
    (1 kg m^2 for the presets) and the fitted values are the identifiable ratios
    ``C1/I, C2/I, K1/I, K2/I, T_sat/I, M_off/I`` times that ``I``. Every result says so.
    ``T_sat`` is identifiable only if the logs make the torque limit act, ``K2`` only
    if they contain command steps; strongly correlated parameters are flagged.

Experiments
    Each log is replayed with its command held between samples (zero-order hold) on
    the model's 1 ms grid starting at the log's first sample; the model angle is
    interpolated at the log's sample times. The filter and surface start in the
    steady state of the first command; the initial body angle (which also absorbs a
    constant IMU angle bias) and rate are fitted per experiment. Validation logs get
    their own initial angle and rate fitted with the model parameters held fixed.

Uncertainty
    ``cov = s^2 (J^T J)^-1`` with ``s^2 = SSR / (N - k)``, from a central-difference
    Jacobian at the optimum; 95 % intervals are ``+-1.96`` standard errors. These
    assume independent residuals; the lag-1 autocorrelation of the residuals is
    reported and a warning is given when it is large (model error or coloured noise
    make the intervals too narrow).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import DataFormatError, ParameterError
from ..metrics import fit_metrics
from . import model as _m
from .logs import Experiment
from .params import AxisModel

__all__ = ["FITTABLE", "DEFAULT_FREE", "ParamEstimate", "LogMetrics", "FitResult", "DampingComparison", "fit", "compare_damping", "simulate_experiment"]

#: Parameters that can be fitted: name -> (dotted path in AxisModel, unit, default bounds).
FITTABLE: dict[str, tuple[str, str, tuple[float, float]]] = {
    "c1": ("body.c1", "N m s/rad", (0.0, 1e4)),
    "c2": ("body.c2", "N m s^2/rad^2", (0.0, 1e4)),
    "k1": ("flipper.k1", "N m/rad", (1e-9, 1e6)),
    "k2": ("flipper.k2", "N m s^2/rad^2", (0.0, 1e6)),
    "t_sat": ("flipper.t_sat", "N m", (1e-9, 1e6)),
    "m_off": ("flipper.m_off", "N m", (-1e3, 1e3)),
    "retraction_gain": ("flipper.retraction_gain", "-", (0.02, 50.0)),
    "dead_band": ("flipper.dead_band", "rad", (0.0, 0.2)),
}
#: Free by default (the paper's tuned parameters apart from I).
DEFAULT_FREE: tuple[str, ...] = ("c1", "k1", "k2", "t_sat", "m_off")

_CORR_WARN = 0.95
_Z95 = 1.959963984540054


def _get(model: AxisModel, name: str) -> float:
    head, _, tail = FITTABLE[name][0].partition(".")
    return float(getattr(getattr(model, head), tail))


def _with(model: AxisModel, values: Mapping[str, float]) -> AxisModel:
    return model.replace(**{FITTABLE[k][0]: float(v) for k, v in values.items()})


# =============================================================================
# Replaying experiments
# =============================================================================
@dataclass(frozen=True)
class _Prepared:
    exp: Experiment
    cmd: np.ndarray  # command on the model grid
    idx: np.ndarray  # left grid index of each log sample
    w: np.ndarray  # interpolation weight of idx + 1
    y0: float  # filter state y(-1)
    first_cmd: float
    stride: int = 0  # > 0: the log samples are exactly every `stride` grid points (no interpolation)


def _prepare(exp: Experiment, model: AxisModel) -> _Prepared:
    T = model.filter.period
    t = exp.t - exp.t[0]
    n = int(math.floor(t[-1] / T + 1e-9)) + 2
    if n > 20_000_000:
        raise DataFormatError(f"{exp.name}: {exp.duration:g} s at T = {T:g} s is {n} steps; the limit is 2e7 per log")
    grid = np.arange(n) * T
    k = np.searchsorted(t, grid + 1e-9, side="right") - 1
    cmd = exp.command_pct[np.clip(k, 0, t.size - 1)]
    pos = t / T
    idx = np.minimum(np.floor(pos + 1e-9).astype(np.int64), n - 2)
    w = np.clip(pos - idx, 0.0, 1.0)
    stride = 0
    if idx.size > 1 and np.all(w < 1e-9):
        k = int(idx[1] - idx[0])
        if k > 0 and np.array_equal(idx, np.arange(idx.size) * k):
            stride = k
    return _Prepared(exp, np.ascontiguousarray(cmd), idx, w, float(exp.command_pct[0]), float(exp.command_pct[0]), stride)


def _initial(model: AxisModel, prep: _Prepared, angle0: float, rate0: float) -> _m.AxisState:
    ss = _m.steady_state(model, prep.first_cmd)
    return _m.AxisState(prep.y0, ss["surface"], angle0, rate0)


def _replay(model: AxisModel, prep: _Prepared, angle0: float, rate0: float, backend: str, packed=None) -> np.ndarray:
    """Model angle [rad] at the log's sample times."""
    init = _initial(model, prep, angle0, rate0)
    if backend == "compiled":
        out, _, n_done = _m.run_compiled(packed if packed is not None else _m.pack(model), prep.cmd, init, record=False)
        phi = out[:, 0]
    else:
        out, _, n_done = _m.run_reference(model, prep.cmd, init)
        phi = out[:, 3]
    if n_done < prep.cmd.size:
        return np.full(prep.idx.size, np.nan)
    if prep.stride:
        return phi[: prep.stride * prep.idx.size : prep.stride]
    return (1.0 - prep.w) * phi[prep.idx] + prep.w * phi[prep.idx + 1]


def simulate_experiment(model: AxisModel, exp: Experiment, angle0: float | None = None, rate0: float = 0.0, *, backend: str = "compiled") -> np.ndarray:
    """The model's angle [rad] at the log's sample times, for the log's command.

    ``angle0`` defaults to the first measured angle.
    """
    prep = _prepare(exp, model)
    return _replay(model, prep, float(exp.angle[0] if angle0 is None else angle0), float(rate0), backend)


# =============================================================================
# Results
# =============================================================================
@dataclass(frozen=True)
class ParamEstimate:
    """One parameter of a fit: value, unit, standard error and 95 % interval (``nan`` if fixed)."""

    name: str
    value: float
    unit: str
    free: bool
    se: float = math.nan
    ci_low: float = math.nan
    ci_high: float = math.nan
    at_bound: bool = False

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name, "value": self.value, "unit": self.unit, "free": self.free, "se": self.se,
            "ci95": [self.ci_low, self.ci_high], "rel_se": self.se / abs(self.value) if self.free and self.value else math.nan,
            "at_bound": self.at_bound,
        }


@dataclass(frozen=True)
class LogMetrics:
    """Agreement of the model with one log (angles in degrees)."""

    name: str
    role: str  # "estimation" or "validation"
    fit_percent: float
    rmse_deg: float
    max_error_deg: float
    range_deg: float
    max_error_percent_of_range: float
    n: int
    angle0_deg: float
    rate0_deg_s: float
    residual_lag1: float

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class FitResult:
    """Outcome of :func:`fit`.

    Attributes
    ----------
    model: the fitted axis model (fixed parameters as given).
    estimates: every fittable parameter, free or fixed.
    free: names of the free model parameters.
    correlation: correlation matrix of the free model parameters (order of ``free``).
    estimation, validation: per-log metrics.
    ssr: sum of squared angle errors over the estimation logs [deg^2].
    n: number of estimation samples. k: number of free parameters (model + initial states).
    aic, bic: ``N ln(SSR/N) + 2k`` and ``N ln(SSR/N) + k ln N``.
    sigma_deg: residual standard deviation [deg].
    damping: ``"linear"`` or ``"linear+quadratic"``.
    warnings, notes: what the user must know (correlations, bounds, identifiability).
    optimizer: status, message, evaluations, seconds.
    predictions: measured and model angle per log [deg] (for plots; not in JSON).
    """

    model: AxisModel
    estimates: tuple[ParamEstimate, ...]
    free: tuple[str, ...]
    correlation: np.ndarray
    estimation: tuple[LogMetrics, ...]
    validation: tuple[LogMetrics, ...]
    ssr: float
    n: int
    k: int
    aic: float
    bic: float
    sigma_deg: float
    damping: str
    warnings: tuple[str, ...]
    notes: tuple[str, ...]
    optimizer: dict[str, Any]
    predictions: dict[str, dict[str, np.ndarray]] = field(default_factory=dict, repr=False)

    @property
    def ok(self) -> bool:
        return bool(self.optimizer.get("success", False))

    def estimate(self, name: str) -> ParamEstimate:
        for e in self.estimates:
            if e.name == name:
                return e
        raise KeyError(name)

    def summary(self, role: str = "estimation") -> dict[str, float]:
        """Pooled metrics over the logs of ``role``: worst max error, mean fit %, ..."""
        logs = self.estimation if role == "estimation" else self.validation
        if not logs:
            return {}
        return {
            "fit_percent_mean": float(np.mean([m.fit_percent for m in logs])),
            "fit_percent_min": float(np.min([m.fit_percent for m in logs])),
            "rmse_deg_max": float(np.max([m.rmse_deg for m in logs])),
            "max_error_deg": float(np.max([m.max_error_deg for m in logs])),
            "max_error_percent_of_range": float(np.max([m.max_error_percent_of_range for m in logs])),
        }

    def to_dict(self) -> dict[str, Any]:
        return {
            "axis": self.model.axis,
            "damping": self.damping,
            "free": list(self.free),
            "parameters": [e.to_dict() for e in self.estimates],
            "correlation": {"names": list(self.free), "matrix": self.correlation.tolist()},
            "estimation": [m.to_dict() for m in self.estimation],
            "validation": [m.to_dict() for m in self.validation],
            "estimation_summary": self.summary("estimation"),
            "validation_summary": self.summary("validation"),
            "ssr_deg2": self.ssr,
            "n": self.n,
            "k": self.k,
            "aic": self.aic,
            "bic": self.bic,
            "sigma_deg": self.sigma_deg,
            "warnings": list(self.warnings),
            "notes": list(self.notes),
            "optimizer": self.optimizer,
            "model": self.model.to_dict(),
            "normalised": self.model.normalised(),
        }


# =============================================================================
# The fit
# =============================================================================
def _check_free_and_bounds(model: AxisModel, free: Sequence[str], bounds: Mapping[str, tuple[float, float]] | None, damping: str):
    free = list(dict.fromkeys(free))
    if "inertia" in free or "I" in free:
        raise ParameterError(
            "inertia cannot be fitted: the response is unchanged when I, C1, C2, K1, K2, T_sat and M_off are all scaled "
            "by one factor; fix I (the starting model's value) and fit the others, which are then ratios to I"
        )
    bad = [f for f in free if f not in FITTABLE]
    if bad:
        raise ParameterError(f"unknown free parameter(s) {', '.join(map(repr, bad))}; fittable: {', '.join(FITTABLE)}")
    if damping not in ("linear", "linear+quadratic", "quadratic"):
        raise ParameterError(f"damping = {damping!r} is not valid: must be 'linear' or 'linear+quadratic'")
    if damping == "linear":
        free = [f for f in free if f != "c2"]
        if model.body.c2 != 0.0:
            model = model.replace(**{"body.c2": 0.0})
    elif "c2" not in free:
        free.append("c2")
    if not free:
        raise ParameterError("no free parameters: give at least one of " + ", ".join(FITTABLE))
    b: dict[str, tuple[float, float]] = {}
    inertia = model.body.inertia
    for name in free:
        lo, hi = FITTABLE[name][2]
        if name == "c1":
            hi = min(hi, 0.5 * inertia / model.filter.period)
        b[name] = (lo, hi)
    for name, rng in (bounds or {}).items():
        if name not in FITTABLE:
            raise ParameterError(f"bounds given for unknown parameter {name!r}; fittable: {', '.join(FITTABLE)}")
        try:
            lo, hi = (float(rng[0]), float(rng[1]))
        except (TypeError, ValueError, IndexError):
            raise ParameterError(f"bounds for {name} = {rng!r} must be a pair (low, high)") from None
        dlo, dhi = FITTABLE[name][2]
        if not (lo < hi) or math.isnan(lo) or math.isnan(hi):
            raise ParameterError(f"bounds for {name} = ({lo:g}, {hi:g}) {FITTABLE[name][1]}: low must be below high")
        if lo < dlo or hi > dhi:
            raise ParameterError(f"bounds for {name} = ({lo:g}, {hi:g}) {FITTABLE[name][1]} leave the valid range [{dlo:g}, {dhi:g}]")
        if name in b:
            b[name] = (lo, hi)
    return model, free, b


def _abs_rate(e: Experiment, window: float = 0.1) -> np.ndarray:
    """|body rate| [rad/s] of a log: the rate column, or the angle differenced over ``window`` s (noise-robust)."""
    if e.rate is not None:
        return np.abs(e.rate)
    k = max(1, int(np.searchsorted(e.t - e.t[0], window)))
    if e.n <= k:
        return np.abs(np.diff(e.angle) / np.diff(e.t))
    return np.abs((e.angle[k:] - e.angle[:-k]) / (e.t[k:] - e.t[:-k]))


def _starting_values(model: AxisModel, free: list[str], bnds: dict, exps: list[Experiment], split_damping: bool = True) -> tuple[AxisModel, list[str]]:
    notes = []
    changes: dict[str, float] = {}
    scale_m = model.flipper.k1 * model.surface_angle_max
    for name in free:
        v = _get(model, name)
        if name == "t_sat" and not math.isfinite(v):
            v = 2.0 * max(scale_m, 1e-6)
            notes.append(f"t_sat starts at 2 K1 theta_max = {v:.4g} N m (the starting model had no torque limit)")
        if name == "c2" and v == 0.0 and split_damping:
            # split the starting damping between linear and quadratic at a typical rate
            rates = np.concatenate([_abs_rate(e) for e in exps])
            r_typ = float(np.percentile(rates, 90)) if rates.size else 1.0
            r_typ = max(r_typ, 1e-3)
            c1 = model.body.c1
            v = 0.5 * c1 / r_typ
            changes["c1"] = 0.5 * c1 if "c1" in free else c1
            notes.append(f"linear+quadratic damping starts from C1/2 = {0.5 * c1:.4g} and C2 = C1/(2 r90) = {v:.4g} (r90 = {r_typ:.3g} rad/s)")
        lo, hi = bnds[name]
        if not lo <= v <= hi:
            raise ParameterError(
                f"starting value {name} = {v:g} {FITTABLE[name][1]} is outside its bounds [{lo:g}, {hi:g}]; change the start or the bounds"
            )
        changes[name] = v
    return _with(model, changes), notes


def _steady_pairs(exps: list[Experiment], tau: float, min_hold: float) -> np.ndarray:
    """(command %, settled rate rad/s) from every long constant-command segment of the logs."""
    pairs = []
    for e in exps:
        c = e.command_pct
        cuts = np.r_[0, np.nonzero(np.diff(c) != 0)[0] + 1, c.size]
        for a, b in zip(cuts[:-1], cuts[1:]):
            if b - a < 8 or e.t[b - 1] - e.t[a] < min_hold:
                continue
            i0 = a + int(0.6 * (b - a))
            if b - i0 < 4 or e.t[b - 1] - e.t[i0] < 3 * tau / 10:
                continue
            slope = np.polyfit(e.t[i0:b] - e.t[i0], e.angle[i0:b], 1)[0]
            pairs.append((float(c[a]), float(slope)))
    return np.array(pairs).reshape(-1, 2)


def _steady_start(model: AxisModel, exps: list[Experiment], free: list[str]) -> dict[str, float] | None:
    """K1, T_sat, M_off from the settled rates of the logs' long holds, with C from ``model``.

    Fits ``r(u) = (clip(K1 theta(u), +-T_sat) + M_off) / C`` (small-angle steady state,
    linear damping at the typical rate) to the (command, rate) pairs; ``T_sat`` is
    taken only if a knee explains the pairs clearly better than a straight line.
    """
    if model.body.c2 != 0.0 or not ({"k1", "t_sat", "m_off"} & set(free)):
        return None
    pairs = _steady_pairs(exps, model.filter.tau, min_hold=max(1.0, 3.0 * model.filter.tau + 4.0 * model.body.inertia / max(model.body.c1, 1e-9)))
    if pairs.shape[0] < 3 or np.unique(np.abs(pairs[pairs[:, 0] != 0, 0])).size < 2:
        return None
    theta = pairs[:, 0] / 100.0 * model.surface_angle_max
    r = pairs[:, 1]
    th_max = float(np.max(np.abs(theta)))
    best = None
    for knee in [math.inf] + list(np.linspace(0.25, 1.0, 31) * th_max):
        x = np.clip(theta, -knee, knee)
        A = np.column_stack([x, np.ones_like(x)])
        coef, *_ = np.linalg.lstsq(A, r, rcond=None)
        ssr = float(np.sum((A @ coef - r) ** 2))
        if best is None or ssr < best[0]:
            best = (ssr, knee, coef)
    ssr_lin = None
    x = theta
    coef_lin, *_ = np.linalg.lstsq(np.column_stack([x, np.ones_like(x)]), r, rcond=None)
    ssr_lin = float(np.sum((np.column_stack([x, np.ones_like(x)]) @ coef_lin - r) ** 2))
    ssr, knee, coef = best
    if not (math.isfinite(knee) and ssr < 0.5 * ssr_lin):
        knee, coef = math.inf, coef_lin
    a, o = float(coef[0]), float(coef[1])
    if not a > 0:
        return None
    C = model.body.c1
    out = {"k1": a * C, "m_off": o * C}
    if math.isfinite(knee):
        out["t_sat"] = a * C * knee
    return {k: v for k, v in out.items() if k in free}


def _typical(name: str, value: float, model: AxisModel) -> float:
    """A magnitude for scaling and finite-difference steps (non-zero even where the value is 0)."""
    moment = max(model.flipper.k1 * model.surface_angle_max, 1e-9)
    if name == "m_off":
        return max(abs(value), 1e-2 * moment)
    if name == "k2":  # kappa = K2 theta_max / (K1 tau^2) = 1
        return max(abs(value), model.flipper.k1 * model.filter.tau**2 / model.surface_angle_max, 1e-9)
    if name == "c2":  # quadratic damping equal to the linear one at 1 rad/s
        return max(abs(value), model.body.c1, 1e-9)
    if name == "t_sat":
        return max(abs(value), moment)
    if name == "dead_band":
        return max(abs(value), 0.01)
    return max(abs(value), 1e-9)


class _Problem:
    """Stacked residuals of several experiments and their Jacobian."""

    def __init__(self, model: AxisModel, free: list[str], exps: list[Experiment], backend: str, fit_rate0: bool):
        self.base = model
        self.free = free
        self.exps = exps
        self.backend = backend
        self.fit_rate0 = fit_rate0
        self.preps = [_prepare(e, model) for e in exps]
        self.meas = [e.angle for e in exps]
        self.ne = len(exps)
        self.ng = len(free)
        self.scale = np.array([_typical(n, _get(model, n), model) for n in free])
        self.rate0_fixed = np.array([_rate_guess(e) for e in exps])
        self.offsets = np.cumsum([0] + [e.n for e in exps])
        self.x_lo = np.full(self.ng, -np.inf)
        self.x_hi = np.full(self.ng, np.inf)
        self.nres = int(self.offsets[-1])
        self.nfev = 0

    # x = [globals / scale, angle0 (rad), rate0 (rad/s) if fitted]
    def split(self, x):
        g = x[: self.ng] * self.scale
        a0 = x[self.ng : self.ng + self.ne]
        r0 = x[self.ng + self.ne :] if self.fit_rate0 else self.rate0_fixed
        return g, a0, r0

    def model_for(self, g) -> AxisModel:
        return _with(self.base, dict(zip(self.free, g)))

    def predict(self, g, a0, r0) -> list[np.ndarray]:
        model = self.model_for(g)
        packed = _m.pack(model) if self.backend == "compiled" else None
        return [_replay(model, p, float(a), float(r), self.backend, packed) for p, a, r in zip(self.preps, a0, r0)]

    def residuals(self, x) -> np.ndarray:
        self.nfev += 1
        try:
            pred = self.predict(*self.split(x))
        except ParameterError:
            return np.full(self.nres, 1e6)
        r = np.empty(self.nres)
        for j, p in enumerate(pred):
            sl = slice(self.offsets[j], self.offsets[j + 1])
            np.subtract(p, self.meas[j], out=r[sl])
        r *= 180.0 / math.pi
        if not np.all(np.isfinite(r)):
            r[~np.isfinite(r)] = 1e6
        return r

    def jacobian(self, x, central: bool = False) -> np.ndarray:
        nx = x.size
        J = np.zeros((self.nres, nx))
        g, a0, r0 = self.split(x)
        base = None if central else self.residuals(x)
        for i in range(self.ng):
            h = 1e-6 * max(abs(x[i]), 1.0)
            up_ok = x[i] + h <= self.x_hi[i]
            down_ok = x[i] - h >= self.x_lo[i]
            if central and up_ok and down_ok:
                xp, xm = x.copy(), x.copy()
                xp[i] += h
                xm[i] -= h
                J[:, i] = (self.residuals(xp) - self.residuals(xm)) / (2 * h)
            else:  # one-sided, staying inside the bounds
                if base is None:
                    base = self.residuals(x)
                hh = h if up_ok else -h
                xp = x.copy()
                xp[i] += hh
                J[:, i] = (self.residuals(xp) - base) / hh
        # initial angles: exact (the dynamics do not depend on the angle)
        for j in range(self.ne):
            J[self.offsets[j] : self.offsets[j + 1], self.ng + j] = math.degrees(1.0)
        if self.fit_rate0:
            h = 1e-6
            cols = self.ng + self.ne + np.arange(self.ne)
            xp = x.copy()
            xp[cols] += h
            if central:
                xm = x.copy()
                xm[cols] -= h
                d = (self.residuals(xp) - self.residuals(xm)) / (2 * h)
            else:
                d = (self.residuals(xp) - base) / h
            for j in range(self.ne):
                sl = slice(self.offsets[j], self.offsets[j + 1])
                J[sl, cols[j]] = d[sl]
        return J


def _rate_guess(e: Experiment) -> float:
    if e.rate is not None:
        k = min(e.n, 5)
        return float(np.mean(e.rate[:k]))
    return 0.0


def _lag1(r: np.ndarray) -> float:
    r = r - r.mean()
    den = float(np.sum(r * r))
    return float(np.sum(r[:-1] * r[1:]) / den) if den > 0 and r.size > 2 else math.nan


def _fit_initial_only(model: AxisModel, exps: list[Experiment], backend: str, fit_rate0: bool):
    """Initial angle and rate of each validation log with the model fixed."""
    from scipy.optimize import least_squares

    out = []
    for e in exps:
        prob = _Problem(model, [], [e], backend, fit_rate0)
        x0 = np.array([e.angle[0]] + ([_rate_guess(e)] if fit_rate0 else []))
        res = least_squares(prob.residuals, x0, jac=prob.jacobian, method="trf", x_scale="jac", ftol=1e-12, xtol=1e-12, gtol=1e-12, max_nfev=100)
        _, a0, r0 = prob.split(res.x)
        out.append((float(a0[0]), float(r0[0])))
    return out


def _metrics(name: str, role: str, meas: np.ndarray, pred: np.ndarray, a0: float, r0: float) -> LogMetrics:
    ym, yp = np.degrees(meas), np.degrees(pred)
    if not np.all(np.isfinite(yp)):
        nan = math.nan
        return LogMetrics(name, role, nan, nan, nan, float(np.ptp(ym)), nan, int(ym.size), math.degrees(a0), math.degrees(r0), nan)
    m = fit_metrics(ym, yp)
    return LogMetrics(
        name, role, m.fit_percent, m.rmse, m.max_error, m.range, m.max_error_percent_of_range, m.n,
        math.degrees(a0), math.degrees(r0), _lag1(yp - ym),
    )


_GRAM = None


def _gram(J: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """``(J^T J, J^T r, r^T r)`` in one compiled pass, single-threaded.

    Deliberately not BLAS: on a busy machine a multi-threaded BLAS call on the tall
    (N x k) Jacobian costs more than the whole fit iteration (its threads spin).
    """
    global _GRAM
    if _GRAM is None:
        import numba as nb

        @nb.njit(cache=True, nogil=True)
        def gram(J, r):
            n, k = J.shape
            A = np.zeros((k, k))
            g = np.zeros(k)
            c = 0.0
            for i in range(n):
                ri = r[i]
                c += ri * ri
                for a in range(k):
                    ja = J[i, a]
                    if ja == 0.0:
                        continue
                    g[a] += ja * ri
                    for b in range(a, k):
                        A[a, b] += ja * J[i, b]
            for a in range(k):
                for b in range(a):
                    A[a, b] = A[b, a]
            return A, g, c

        _GRAM = gram
    A, g, c = _GRAM(np.ascontiguousarray(J, dtype=np.float64), np.ascontiguousarray(r, dtype=np.float64))
    return A, g, float(c)


def _sumsq(r: np.ndarray) -> float:
    return float(np.sum(r * r))


@dataclass
class _LMResult:
    x: np.ndarray
    cost: float
    success: bool
    status: int
    message: str
    nit: int


def _lm(fun, jac, x0, lo, hi, *, ftol: float = 1e-8, xtol: float = 1e-8, gtol: float = 1e-8, chi2_tol: float = 0.01,
        max_nfev: int = 200) -> _LMResult:
    """Levenberg-Marquardt with box constraints on the normal equations (Nielsen's damping update).

    Cheap for many residuals and few parameters: each iteration forms ``J^T J`` (k x k)
    instead of factorising the (N x k) Jacobian. Bounds: the trial point is clipped to
    the box, and parameters sitting on a bound with the gradient pushing outwards are
    held for the step.

    Besides ``ftol``/``xtol``/``gtol`` it stops when an accepted step lowers the sum of
    squares by less than ``chi2_tol`` residual variances (``s^2 = SSR / (N - k)``) while
    the full Gauss-Newton step would gain less than ``10 s^2`` as well: the optimum is
    then within a few tenths of a standard error, and the torque limit makes the cost
    slightly rough at that scale, so the last 1e-6 of the cost would otherwise take
    dozens of iterations along the valleys of correlated parameters. If the steps gain
    nothing although Gauss-Newton promises much (a curved valley), it reports
    ``status = 5`` ("stalled") so the caller can continue with a trust-region method.
    """
    x = np.clip(np.asarray(x0, float), lo, hi)
    r = fun(x)
    cost = 0.5 * _sumsq(r)
    nfev, nit = 1, 0
    mu, nu = None, 2.0
    status, msg = 0, "maximum number of function evaluations reached"
    J = jac(x)
    A, g, _ = _gram(J, r)
    while nfev < max_nfev:
        nit += 1
        free = ~(((x <= lo) & (g > 0)) | ((x >= hi) & (g < 0)))
        if np.max(np.abs(g[free]), initial=0.0) <= gtol * max(1.0, 2.0 * cost):
            status, msg = 1, "gradient small (gtol)"
            break
        d = np.diag(A).copy()
        d[d <= 0] = 1.0
        Af = A[np.ix_(free, free)]
        gf = g[free]
        if mu is None:
            mu = 1e-3
        df = d[free]
        try:
            gn = np.linalg.solve(Af + 1e-12 * np.diag(df), -gf)
            gn_gain = float(-gf @ gn)  # SSR reduction promised by the undamped Gauss-Newton step
        except np.linalg.LinAlgError:
            gn_gain = math.inf
        try:
            step_f = np.linalg.solve(Af + mu * np.diag(df), -gf)
        except np.linalg.LinAlgError:
            mu *= nu
            nu *= 2.0
            continue
        step = np.zeros_like(x)
        step[free] = step_f
        x_new = np.clip(x + step, lo, hi)
        step = x_new - x
        r_new = fun(x_new)
        nfev += 1
        cost_new = 0.5 * _sumsq(r_new)
        predicted = -(g @ step) - 0.5 * float(step @ (A @ step))
        rho = (cost - cost_new) / predicted if predicted > 0 else -1.0
        if rho > 0 and math.isfinite(cost_new):
            small_step = np.linalg.norm(step) <= xtol * (xtol + np.linalg.norm(x))
            small_cost = (cost - cost_new) <= ftol * cost
            tiny_chi2 = r.size > x.size and (cost - cost_new) < chi2_tol * cost_new / (r.size - x.size)
            x, r, cost = x_new, r_new, cost_new
            mu *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
            nu = 2.0
            if small_cost:
                status, msg = 2, "relative reduction of the cost below ftol"
                break
            if tiny_chi2:
                s2 = 2.0 * cost / (r.size - x.size)
                if gn_gain < 10.0 * s2:
                    status, msg = 4, f"step lowered the sum of squares by less than {chi2_tol:g} residual variances"
                else:
                    status, msg = 5, f"stalled: Gauss-Newton promises {gn_gain / s2:.3g} residual variances but the steps gain none"
                break
            if small_step:
                status, msg = 3, "step below xtol"
                break
            J = jac(x)
            A, g, _ = _gram(J, r)
        else:
            mu *= nu
            nu *= 2.0
            if mu > 1e16:
                status, msg = 3, "no further decrease possible (damping exhausted)"
                break
    return _LMResult(x, cost, status > 0, status, msg, nit)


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
) -> FitResult:
    """Joint least-squares fit of ``model``'s free parameters to ``experiments``.

    Parameters
    ----------
    experiments:
        Estimation logs (:func:`~aquarom.aqua.logs.load_log`), all of one axis.
    model:
        Starting model (e.g. the axis preset); its fixed parameters, ``I`` included, are kept.
    free:
        Model parameters to fit (see :data:`FITTABLE`); the others stay as in ``model``.
    bounds:
        ``{name: (low, high)}`` overriding the default bounds (SI units).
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
    backend:
        ``"compiled"`` or ``"reference"`` (plain Python, for checks and benchmarks).
    max_nfev:
        Limit on residual evaluations per start (Jacobian evaluations not counted).
    ftol:
        Stop when an accepted step lowers the cost by less than this fraction.
    split_damping:
        With ``damping="linear+quadratic"`` and a start without quadratic damping, start
        from half the linear damping plus an equal quadratic share at the 90th-percentile
        rate (default), or from ``c2 = 0`` exactly (``False``).
    solver:
        ``"lm"`` (default: bounded Levenberg-Marquardt on the normal equations, fast for
        many samples) or ``"scipy"`` (:func:`scipy.optimize.least_squares`, trust-region
        reflective); both minimise the same sum of squares.
    """
    from scipy.optimize import least_squares

    t_start = time.perf_counter()
    exps = list(experiments)
    vals = list(validate)
    if not exps:
        raise ParameterError("fit needs at least one estimation log")
    if not isinstance(model, AxisModel):
        raise ParameterError(f"model must be an AxisModel, got {type(model).__name__}")
    if backend not in ("compiled", "reference"):
        raise ParameterError(f"backend = {backend!r} is not valid: must be 'compiled' or 'reference'")
    if solver not in ("lm", "scipy"):
        raise ParameterError(f"solver = {solver!r} is not valid: must be 'lm' or 'scipy'")
    if not (isinstance(starts, int) and starts >= 1):
        raise ParameterError(f"starts = {starts!r} must be an integer >= 1")
    damping = "linear+quadratic" if damping == "quadratic" else damping
    model, free_l, bnds = _check_free_and_bounds(model, list(free), bounds, damping)
    model, start_notes = _starting_values(model, free_l, bnds, exps, split_damping)
    prob = _Problem(model, free_l, exps, backend, fit_initial_rate)
    lo = np.array([bnds[n][0] for n in free_l]) / prob.scale
    hi = np.array([bnds[n][1] for n in free_l]) / prob.scale
    prob.x_lo, prob.x_hi = lo, hi
    g0 = np.array([_get(model, n) for n in free_l]) / prob.scale
    a0 = np.array([e.angle[0] for e in exps])
    r0 = prob.rate0_fixed.copy()
    x_lo = np.concatenate([lo, np.full(prob.ne, -np.inf)] + ([np.full(prob.ne, -50.0)] if fit_initial_rate else []))
    x_hi = np.concatenate([hi, np.full(prob.ne, np.inf)] + ([np.full(prob.ne, 50.0)] if fit_initial_rate else []))
    ss_start = _steady_start(model, exps, free_l)
    if ss_start:
        x_user = np.concatenate([g0, a0] + ([r0] if fit_initial_rate else []))
        g_ss = g0.copy()
        for name, v in ss_start.items():
            i = free_l.index(name)
            g_ss[i] = min(max(v / prob.scale[i], lo[i]), hi[i])
        x_ss = np.concatenate([g_ss, a0] + ([r0] if fit_initial_rate else []))
        r_user, r_ss = prob.residuals(x_user), prob.residuals(x_ss)
        if float(r_ss @ r_ss) < float(r_user @ r_user):
            g0 = g_ss
            start_notes.append(
                "start from the settled rates of the long holds: "
                + ", ".join(f"{k} = {v:.4g} {FITTABLE[k][1]}" for k, v in ss_start.items())
                + " (with C1 from the starting model); it fitted better than the given start"
            )
    if "t_sat" in free_l:
        # The torque limit has no gradient where it never acts; start from the best of a
        # coarse scan of T_sat / (K1 theta_max) so that a limit the data need is found.
        i_t = free_l.index("t_sat")
        x_try = np.concatenate([g0, a0] + ([r0] if fit_initial_rate else []))
        hold = _get(model, "k1") * model.surface_angle_max
        cands = [g0[i_t]] + [f * hold / prob.scale[i_t] for f in (0.3, 0.45, 0.6, 0.75, 0.9, 1.05, 1.25, 1.6, 2.5)]
        costs = []
        for c in cands:
            xc = x_try.copy()
            xc[i_t] = min(max(c, lo[i_t]), hi[i_t])
            rr = prob.residuals(xc)
            costs.append(float(rr @ rr))
        best_c = cands[int(np.argmin(costs))]
        if best_c != g0[i_t]:
            start_notes.append(
                f"t_sat starts at {best_c * prob.scale[i_t]:.4g} N m, the best of a scan of T_sat/(K1 theta_max) in [0.3, 2.5] "
                "(a torque limit that never acts has no gradient)"
            )
        g0 = g0.copy()
        g0[i_t] = min(max(best_c, lo[i_t]), hi[i_t])
    rng = np.random.default_rng(seed)
    best = None
    for k in range(starts):
        g = g0 if k == 0 else np.clip(g0 * np.exp(rng.uniform(-math.log(3), math.log(3), g0.size)), lo, hi)
        x0 = np.concatenate([g, a0] + ([r0] if fit_initial_rate else []))
        x0 = np.clip(x0, x_lo, x_hi)
        if solver == "lm":
            res = _lm(prob.residuals, prob.jacobian, x0, x_lo, x_hi, ftol=ftol, xtol=ftol, gtol=ftol, max_nfev=max_nfev)
            if res.status in (0, 5):  # stalled in a curved valley or out of evaluations: finish with scipy's trf
                lm_msg = res.message
                res = least_squares(
                    prob.residuals, res.x, jac=prob.jacobian, bounds=(x_lo, x_hi), method="trf", x_scale="jac",
                    ftol=ftol, xtol=ftol, gtol=ftol, max_nfev=max(4 * max_nfev, 50),
                )
                res.message = f"lm: {lm_msg}; then scipy trf: {res.message}"
        else:
            res = least_squares(
                prob.residuals, x0, jac=prob.jacobian, bounds=(x_lo, x_hi), method="trf", x_scale="jac",
                ftol=ftol, xtol=ftol, gtol=ftol, max_nfev=max_nfev,
            )
        if best is None or res.cost < best.cost:
            best = res
    assert best is not None
    x = best.x
    g, a0f, r0f = prob.split(x)
    fitted = prob.model_for(g)
    resid = prob.residuals(x)
    ssr = float(np.dot(resid, resid))
    N = prob.nres
    kfree = x.size
    dof = max(N - kfree, 1)
    s2 = ssr / dof
    # covariance from a central-difference Jacobian at the optimum (physical units)
    J = prob.jacobian(x, central=True)
    # (J^T J)^-1 from the column-scaled Gram matrix (cheap, no BLAS on the tall J); directions whose
    # singular value is below 1e-6 of the largest are treated as undetermined
    G, _, _ = _gram(J, resid)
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

    warnings: list[str] = []
    notes = [
        f"I is fixed at {fitted.body.inertia:g} kg m^2 (not identifiable: I, C1, C2, K1, K2, T_sat and M_off can all be "
        "scaled by one factor without changing the response); the fitted values are the identifiable ratios "
        "C1/I, C2/I, K1/I, K2/I, T_sat/I, M_off/I times this I",
        "each log's initial angle (which absorbs a constant IMU angle bias) "
        + ("and initial rate are" if fit_initial_rate else "is")
        + " fitted; validation logs get their own initial state with the model parameters fixed",
        f"standard errors from a central-difference Jacobian, s^2 = SSR/(N-k) = {s2:.4g} deg^2, 95 % intervals = +-1.96 SE",
    ] + start_notes
    if deficient:
        names_u = [free_l[i] for i in range(prob.ng) if undetermined[i]]
        warnings.append(
            f"the Jacobian is rank-deficient by {deficient}: "
            + (f"{', '.join(names_u)} not determined by these logs (no influence on the angle, e.g. a torque limit that never acts); "
               "fix them or use logs that excite them" if names_u else "some combinations of the initial states are not determined")
        )
    estimates = []
    for name in FITTABLE:
        unit = FITTABLE[name][1]
        if name in free_l:
            i = free_l.index(name)
            v = float(g[i])
            lo_b, hi_b = bnds[name]
            at_b = bool(math.isclose(v, lo_b, rel_tol=1e-6, abs_tol=1e-12) or math.isclose(v, hi_b, rel_tol=1e-6, abs_tol=1e-12))
            if at_b:
                warnings.append(f"{name} = {v:.6g} {unit} is at its bound [{lo_b:g}, {hi_b:g}]; its standard error is not meaningful")
            se = float(se_g[i])
            estimates.append(ParamEstimate(name, v, unit, True, se, v - _Z95 * se, v + _Z95 * se, at_b))
            if v != 0 and math.isfinite(se) and se > abs(v):
                warnings.append(f"{name} is poorly determined: standard error {se:.3g} exceeds the value {v:.3g} {unit}")
        else:
            estimates.append(ParamEstimate(name, _get(fitted, name), unit, False))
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
    est_metrics = tuple(
        _metrics(e.name, "estimation", e.angle, p, float(a), float(r)) for e, p, a, r in zip(exps, preds, a0f, r0f)
    )
    lag = [m.residual_lag1 for m in est_metrics if math.isfinite(m.residual_lag1)]
    if lag and max(lag) > 0.5:
        warnings.append(
            f"residuals are strongly autocorrelated (lag-1 up to {max(lag):.2f}): model error or coloured noise; "
            "the standard errors and intervals are then too optimistic"
        )
    predictions = {e.name: {"t": e.t, "measured_deg": np.degrees(e.angle), "model_deg": np.degrees(p), "role": "estimation"} for e, p in zip(exps, preds)}
    val_metrics = []
    if vals:
        prep_model = fitted
        inits = _fit_initial_only(prep_model, vals, backend, fit_initial_rate)
        for e, (a, r) in zip(vals, inits):
            p = simulate_experiment(prep_model, e, a, r, backend=backend)
            val_metrics.append(_metrics(e.name, "validation", e.angle, p, a, r))
            predictions[e.name] = {"t": e.t, "measured_deg": np.degrees(e.angle), "model_deg": np.degrees(p), "role": "validation"}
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
        sigma_deg=math.sqrt(s2),
        damping=damping,
        warnings=tuple(warnings),
        notes=tuple(notes),
        optimizer={
            "success": bool(best.success),
            "status": int(best.status),
            "message": str(best.message),
            "nfev": int(prob.nfev),
            "starts": starts,
            "solver": solver,
            "backend": backend,
            "seconds": time.perf_counter() - t_start,
        },
        predictions=predictions,
    )


@dataclass(frozen=True)
class DampingComparison:
    """Linear against linear-plus-quadratic damping, fitted to the same logs."""

    linear: FitResult
    quadratic: FitResult

    def rows(self) -> list[dict[str, Any]]:
        out = []
        for label, r in (("linear", self.linear), ("linear+quadratic", self.quadratic)):
            out.append(
                {
                    "damping": label,
                    "k": r.k,
                    "ssr_deg2": r.ssr,
                    "aic": r.aic,
                    "bic": r.bic,
                    "estimation_fit_percent": r.summary("estimation").get("fit_percent_mean", math.nan),
                    "validation_fit_percent": r.summary("validation").get("fit_percent_mean", math.nan),
                    "validation_max_error_deg": r.summary("validation").get("max_error_deg", math.nan),
                }
            )
        return out

    def preferred(self) -> dict[str, str]:
        lin, quad = self.linear, self.quadratic
        pref = {
            "aic": "linear+quadratic" if quad.aic < lin.aic else "linear",
            "bic": "linear+quadratic" if quad.bic < lin.bic else "linear",
        }
        if lin.validation and quad.validation:
            pref["validation"] = (
                "linear+quadratic"
                if quad.summary("validation")["fit_percent_mean"] > lin.summary("validation")["fit_percent_mean"]
                else "linear"
            )
        return pref

    def to_dict(self) -> dict[str, Any]:
        return {
            "rows": self.rows(),
            "delta_aic": self.quadratic.aic - self.linear.aic,
            "delta_bic": self.quadratic.bic - self.linear.bic,
            "preferred": self.preferred(),
            "linear": self.linear.to_dict(),
            "linear+quadratic": self.quadratic.to_dict(),
        }


def compare_damping(experiments, model: AxisModel, *, validate=(), free: Iterable[str] = DEFAULT_FREE, **kwargs) -> DampingComparison:
    """Fit with linear and with linear-plus-quadratic damping and compare (AIC, BIC, validation fit)."""
    free = [f for f in free if f != "c2"]
    lin = fit(experiments, model.replace(**{"body.c2": 0.0}) if model.body.c2 else model, free=free, validate=validate, damping="linear", **kwargs)
    # the richer model from two starts: the linear optimum itself (c2 = 0, so it cannot end worse) and a damping split
    quads = [
        fit(experiments, lin.model, free=free, validate=validate, damping="linear+quadratic", split_damping=split, **kwargs)
        for split in (False, True)
    ]
    quad = min(quads, key=lambda r: r.ssr)
    return DampingComparison(lin, quad)
