"""Setting up a fit: the fittable parameters, their bounds, and the starting point.

:data:`FITTABLE` names the model parameters a fit may free (with their place in
:class:`~aquarom.aqua.params.AxisModel`, unit and default bounds); :func:`check_free_and_bounds`
validates a choice; :func:`starting_values` and :func:`steady_start` pick a start from the
model and the logs; :func:`typical_scale` gives each parameter the magnitude the optimiser
works in.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ...errors import ParameterError
from ...params import _META_KEY
from ..logs import Experiment
from ..params import AxisModel

__all__ = [
    "FITTABLE",
    "DEFAULT_FREE",
    "get_value",
    "with_values",
    "with_values_fast",
    "check_free_and_bounds",
    "abs_rate",
    "starting_values",
    "steady_pairs",
    "steady_start",
    "typical_scale",
    "rate_guess",
]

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


def get_value(model: AxisModel, name: str) -> float:
    """The value of the fittable parameter ``name`` in ``model`` (SI units)."""
    head, _, tail = FITTABLE[name][0].partition(".")
    return float(getattr(getattr(model, head), tail))


def with_values(model: AxisModel, values: Mapping[str, float]) -> AxisModel:
    """``model`` with the fittable parameters ``values`` (``{name: value}`` [SI unit of each parameter])
    replaced."""
    return model.replace(**{FITTABLE[k][0]: float(v) for k, v in values.items()})


_SPECS: dict[tuple[type, str], Any] = {}


def _spec(obj: Any, name: str) -> Any:
    key = (type(obj), name)
    if key not in _SPECS:
        _SPECS[key] = next(f for f in dataclasses.fields(obj) if f.name == name).metadata.get(_META_KEY)
    return _SPECS[key]


def with_values_fast(model: AxisModel, values: Mapping[str, float]) -> AxisModel:
    """:func:`with_values` for the inner loop of a fit: the same validated model, checking only the changed
    fields (``values``: ``{name: value}`` [SI unit of each parameter]) and the cross-field rules instead of
    every field of every nested parameter set (a tenth of the cost; raises the same
    :class:`~aquarom.errors.ParameterError`)."""
    subs: dict[str, Any] = {}
    for k, v in values.items():
        head, _, tail = FITTABLE[k][0].partition(".")
        sub = subs.get(head)
        if sub is None:
            sub = subs[head] = copy.copy(getattr(model, head))
        spec = _spec(sub, tail)
        val = spec.check(type(sub).__name__, tail, float(v)) if spec is not None else float(v)
        object.__setattr__(sub, tail, val)
    out = copy.copy(model)
    for head, sub in subs.items():
        sub.__check_init__()
        object.__setattr__(out, head, sub)
    out.__check_init__()
    return out


def check_free_and_bounds(
    model: AxisModel, free: Sequence[str], bounds: Mapping[str, tuple[float, float]] | None, damping: str
) -> tuple[AxisModel, list[str], dict[str, tuple[float, float]]]:
    """Validate the free parameters, the damping law and the ``bounds`` (``{name: (low, high)}`` [SI unit of
    each parameter], overriding the defaults).

    Returns the model (``c2`` set to 0 for linear damping), the free names (``c2`` added for
    ``"linear+quadratic"``) and ``{name: (low, high)}`` bounds in SI units.
    """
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
            raise ParameterError(
                f"bounds for {name} = ({lo:g}, {hi:g}) {FITTABLE[name][1]} leave the valid range [{dlo:g}, {dhi:g}]"
            )
        if name in b:
            b[name] = (lo, hi)
    return model, free, b


def abs_rate(e: Experiment, window: float = 0.1) -> np.ndarray:
    """|body rate| [rad/s] of a log: the rate column, or the angle differenced over ``window`` s (noise-robust)."""
    if e.rate is not None:
        return np.abs(e.rate)
    k = max(1, int(np.searchsorted(e.t - e.t[0], window)))
    if e.n <= k:
        return np.abs(np.diff(e.angle) / np.diff(e.t))
    return np.abs((e.angle[k:] - e.angle[:-k]) / (e.t[k:] - e.t[:-k]))


def starting_values(
    model: AxisModel,
    free: list[str],
    bnds: Mapping[str, tuple[float, float]],
    exps: list[Experiment],
    split_damping: bool = True,
) -> tuple[AxisModel, list[str]]:
    """The starting model (a torque limit where there was none, a damping split) and notes saying what was chosen.

    ``bnds`` holds the bounds ``{name: (low, high)}`` [SI unit of each parameter] the starting values are kept in.
    """
    notes = []
    changes: dict[str, float] = {}
    scale_m = model.flipper.k1 * model.surface_angle_max
    for name in free:
        v = get_value(model, name)
        if name == "t_sat" and not math.isfinite(v):
            v = 2.0 * max(scale_m, 1e-6)
            notes.append(f"t_sat starts at 2 K1 theta_max = {v:.4g} N m (the starting model had no torque limit)")
        if name == "c2" and v == 0.0 and split_damping:
            # split the starting damping between linear and quadratic at a typical rate
            rates = np.concatenate([abs_rate(e) for e in exps])
            r_typ = float(np.percentile(rates, 90)) if rates.size else 1.0
            r_typ = max(r_typ, 1e-3)
            c1 = model.body.c1
            v = 0.5 * c1 / r_typ
            changes["c1"] = 0.5 * c1 if "c1" in free else c1
            notes.append(
                f"linear+quadratic damping starts from C1/2 = {0.5 * c1:.4g} and C2 = C1/(2 r90) = {v:.4g} (r90 = {r_typ:.3g} rad/s)"
            )
        lo, hi = bnds[name]
        if not lo <= v <= hi:
            raise ParameterError(
                f"starting value {name} = {v:g} {FITTABLE[name][1]} is outside its bounds [{lo:g}, {hi:g}]; change the start or the bounds"
            )
        changes[name] = v
    return with_values(model, changes), notes


def steady_pairs(exps: list[Experiment], tau: float, min_hold: float) -> np.ndarray:
    """(command %, settled rate rad/s) from every long constant-command segment of the logs.

    A segment counts if it holds for at least ``min_hold`` [s]; its last 40 % (at least ``3 tau / 10``, with
    ``tau`` the command filter's time constant [s]) gives the settled rate.
    """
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


def steady_start(model: AxisModel, exps: list[Experiment], free: list[str]) -> dict[str, float] | None:
    """K1, T_sat, M_off from the settled rates of the logs' long holds, with C from ``model``.

    Fits ``r(u) = (clip(K1 theta(u), +-T_sat) + M_off) / C`` (small-angle steady state,
    linear damping at the typical rate) to the (command, rate) pairs; ``T_sat`` is
    taken only if a knee explains the pairs clearly better than a straight line.
    """
    if model.body.c2 != 0.0 or not ({"k1", "t_sat", "m_off"} & set(free)):
        return None
    pairs = steady_pairs(
        exps,
        model.filter.tau,
        min_hold=max(1.0, 3.0 * model.filter.tau + 4.0 * model.body.inertia / max(model.body.c1, 1e-9)),
    )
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
    assert best is not None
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


def typical_scale(name: str, value: float, model: AxisModel) -> float:
    """A magnitude [SI unit of parameter ``name``] for scaling and finite-difference steps of its ``value``
    [same unit] (non-zero even where the value is 0)."""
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


def rate_guess(e: Experiment) -> float:
    """Initial body rate [rad/s] of a log when it is not fitted: the mean of the first rate samples (0 without a rate column)."""
    if e.rate is not None:
        k = min(e.n, 5)
        return float(np.mean(e.rate[:k]))
    return 0.0
