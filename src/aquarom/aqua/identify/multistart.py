"""Multi-start of the joint fit: structurally different starts, and minima the logs cannot tell apart.

A single start can settle in a wrong local minimum of the sum of squares: with a
starting ``K2`` far from the truth the Levenberg-Marquardt iteration may trade the
transient (``K2``) against the damping and the gain (``C1``, ``K1`` tens of percent
off) and still converge, with tight intervals from the local Jacobian. So the fit
also starts from points that differ in *structure*, not only in scale:

* ``K2 = 0`` (no transient moment; the basin of the plain first-order response),
* ``K2`` at ``kappa = K2 theta_max / (K1 tau^2) = 1`` and ``= 8`` (a weak and a strong
  transient; the presets have ``kappa`` of 0 to 8),
* ``C1`` and ``K1`` both doubled (the same settled rate ``K1 theta / C1`` with the body
  time constant ``I/C1`` halved; halving them instead never won in the measurements of
  ``benchmarks/aqua_fit_multistart.py`` and was dropped),
* ``T_sat = 3 K1 theta_max`` (a torque limit that never acts; the basin of the
  unsaturated response),
* with ``damping="linear+quadratic"``: the linear-damping start (``C2 = 0`` and the
  whole damping in ``C1``).

Each extra start is first *screened*: a Levenberg-Marquardt run with a small budget
(:data:`SCREEN_NFEV` evaluations). The most promising screened points (at most
:data:`MAX_POLISH`, only those whose cost is below :data:`POLISH_RATIO` times the chosen
start's optimum and that have not already reached it: within 2 % in every parameter and
0.1 % in cost) are then polished: Levenberg-Marquardt alone with a budget of :data:`POLISH_NFEV`
evaluations (a polish stalling in a curved valley far above the best cost is not worth more; on a
30 s, 1 kHz log one such run, finished by the trust-region method, took 25 s). The lowest cost
wins (and, if its polish has not converged, is finished with the fit's full budget), unless it is lower than the chosen start's optimum by less than the noise
(``chi2_0.95(k) s^2``, see below): such a tie keeps the chosen start's optimum (and is
reported as a disagreement).

Disagreement
    Two converged minima are *distinct* when some free parameter differs by more than
    :data:`DISTINCT_SE` standard errors (of the best minimum; for a parameter the logs do
    not determine at all, an infinite standard error, any difference counts) and by more
    than 1 % of its magnitude. A distinct minimum whose sum of squares exceeds the best one's by less than
    ``chi2_0.95(k) s^2`` (``k`` free model parameters, ``s^2`` the residual variance; the
    likelihood-ratio test at 95 %) cannot be told apart from it by these logs: the fit is
    then reported as *not identifiable* (``FitResult.identifiable = False``, the minima in
    ``FitResult.minima``, and an :class:`~aquarom.errors.AquaromWarning` with the remedy).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..logs import Experiment
from ..params import AxisModel
from .problem import FITTABLE, abs_rate

__all__ = [
    "SCREEN_NFEV",
    "MAX_POLISH",
    "POLISH_NFEV",
    "POLISH_RATIO",
    "DISTINCT_SE",
    "Start",
    "structured_starts",
    "same_basin",
    "near_equal_minima",
    "chi2_95",
    "REMEDY",
    "describe_rivals",
]

#: Evaluation budget of a screening run from an extra start.
SCREEN_NFEV: int = 8
#: At most this many extra starts are run to convergence.
MAX_POLISH: int = 2
#: Evaluation budget of the Levenberg-Marquardt polish of an extra start [-]; only the winner, if it has not
#: converged by then, gets the fit's full budget and the trust-region finish.
POLISH_NFEV: int = 25
#: An extra start is run to convergence only if its screened cost is below this multiple of the chosen start's optimum.
POLISH_RATIO: float = 4.0
#: Minima whose free parameters differ by more than this many standard errors are distinct.
DISTINCT_SE: float = 3.0
#: What to do when the minima disagree.
REMEDY: str = (
    "record a larger-amplitude log (commands up to 100 % in both directions, so that the torque limit acts) "
    "with long holds and sharp command steps (they separate K1/C1 from K2), or fix the parameters that differ "
    "(--free / free=...) at known values"
)


@dataclass(frozen=True)
class Start:
    """One start of the multi-start: a label and the scaled free parameters."""

    label: str
    g: np.ndarray


def _set(g: np.ndarray, free: Sequence[str], scale: np.ndarray, lo: np.ndarray, hi: np.ndarray, **vals: float):
    out = g.copy()
    for name, v in vals.items():
        if name in free:
            i = list(free).index(name)
            out[i] = min(max(v / scale[i], lo[i]), hi[i])
    return out


def structured_starts(
    g0: np.ndarray,
    free: Sequence[str],
    scale: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    model: AxisModel,
    exps: Sequence[Experiment],
) -> list[Start]:
    """The extra starts (see the module docstring) around the chosen start ``g0`` (scaled by ``scale``).

    ``g0`` is the chosen start in scaled coordinates [-] (value / ``scale``), ``scale`` the scale of each
    free parameter [SI unit of that parameter], ``lo`` and ``hi`` the scaled bounds [-]; each start is
    clipped to them. ``model`` supplies the values of the parameters that are not free, ``exps`` the
    measured rates used to convert quadratic into linear damping.
    """
    free = list(free)
    val = {n: float(g0[i] * scale[i]) for i, n in enumerate(free)}
    k1 = val.get("k1", model.flipper.k1)
    c1 = val.get("c1", model.body.c1)
    kappa_unit = k1 * model.filter.tau**2 / model.surface_angle_max  # K2 at kappa = 1
    out: list[Start] = []
    if "k2" in free:
        out.append(Start("K2 = 0", _set(g0, free, scale, lo, hi, k2=0.0)))
        out.append(Start("kappa = 1", _set(g0, free, scale, lo, hi, k2=kappa_unit)))
        out.append(Start("kappa = 8", _set(g0, free, scale, lo, hi, k2=8.0 * kappa_unit)))
    if "c1" in free and "k1" in free:
        for f, label in ((2.0, "C1, K1 x 2"),):
            vals = {"c1": f * c1, "k1": f * k1}
            if "t_sat" in free:
                vals["t_sat"] = f * val["t_sat"]
            if "m_off" in free:
                vals["m_off"] = f * val["m_off"]
            out.append(Start(label, _set(g0, free, scale, lo, hi, **vals)))
    if "t_sat" in free:
        theta_max = model.surface_angle_max
        out.append(Start("T_sat never acting", _set(g0, free, scale, lo, hi, t_sat=3.0 * k1 * theta_max)))
    if "c2" in free and val.get("c2", 0.0) > 0.0:
        rates = np.concatenate([abs_rate(e) for e in exps]) if exps else np.array([1.0])
        r90 = max(float(np.percentile(rates, 90)) if rates.size else 1.0, 1e-3)
        out.append(Start("linear damping (C2 = 0)", _set(g0, free, scale, lo, hi, c2=0.0, c1=c1 + val["c2"] * r90)))
    # drop starts equal to the chosen one (a value clipped to the same bound)
    return [s for s in out if not np.allclose(s.g, g0, rtol=1e-9, atol=1e-12)]


def same_basin(ga: np.ndarray, gb: np.ndarray, tol: float = 0.02) -> bool:
    """Whether two scaled parameter vectors ``ga`` and ``gb`` [-] agree to ``tol`` [-] (relative to
    ``max(|a|, |b|, 1)``)."""
    d = np.abs(ga - gb) / np.maximum(np.maximum(np.abs(ga), np.abs(gb)), 1.0)
    return bool(np.all(d <= tol))


def chi2_95(k: int) -> float:
    """The 95 % quantile of the chi-square distribution with ``k`` degrees of freedom."""
    from scipy.stats import chi2

    return float(chi2.ppf(0.95, max(k, 1)))


def near_equal_minima(
    best_g: np.ndarray,
    best_ssr: float,
    se: np.ndarray,
    s2: float,
    free: Sequence[str],
    minima: Sequence[tuple[str, np.ndarray, float, bool]],
) -> tuple[float, list[dict[str, Any]]]:
    """The converged minima distinct from the best one that these logs cannot tell apart from it.

    ``minima`` holds ``(label, free parameter values [SI], ssr [deg^2], converged)``; ``best_g``
    and ``se`` are the best minimum's values and standard errors [SI], ``best_ssr`` its sum of squared
    residuals [deg^2] and ``s2`` the residual variance [deg^2]. Returns the tolerance
    ``chi2_0.95(k) s^2`` [deg^2] and a dict per rival minimum (label, ssr, delta_ssr, values,
    and the parameters that differ).
    """
    tol = chi2_95(len(free)) * s2
    out = []
    for label, g, ssr, converged in minima:
        if not converged or not math.isfinite(ssr):
            continue
        diff = []
        for i, name in enumerate(free):
            d = abs(float(g[i]) - float(best_g[i]))
            mag = max(abs(float(best_g[i])), abs(float(g[i])))
            # an undetermined parameter (infinite SE) differs wherever it differs by more than 1 %
            se_i = float(se[i]) if math.isfinite(float(se[i])) else 0.0
            if d > DISTINCT_SE * se_i and d > 0.01 * mag:
                diff.append(name)
        if diff and ssr - best_ssr <= tol:
            out.append(
                {
                    "start": label,
                    "ssr_deg2": float(ssr),
                    "delta_ssr_deg2": float(ssr - best_ssr),
                    "values": {n: float(g[i]) for i, n in enumerate(free)},
                    "differs_in": diff,
                }
            )
    return tol, out


def describe_rivals(best_g: np.ndarray, free: Sequence[str], rivals: Sequence[dict[str, Any]]) -> str:
    """The rival minima in words (for the warning); ``best_g`` holds the best minimum's values of ``free``
    [SI unit of each parameter]."""
    parts = []
    for r in rivals:
        vs = ", ".join(
            f"{n} {r['values'][n]:.4g} vs {float(best_g[list(free).index(n)]):.4g} {FITTABLE[n][1]}"
            for n in r["differs_in"]
        )
        parts.append(
            f"from the start '{r['start']}': {vs} (SSR {r['delta_ssr_deg2']:+.3g} deg^2 against the reported one)"
        )
    return "; ".join(parts)
