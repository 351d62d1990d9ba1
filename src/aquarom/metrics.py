"""Fit and step-response metrics shared by every model family.

All functions take plain arrays, validate them (same shape, finite) and return
floats or small frozen dataclasses. Units are those of the inputs.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .errors import ParameterError

__all__ = [
    "fit_percent",
    "rmse",
    "mse",
    "max_abs_error",
    "FitMetrics",
    "fit_metrics",
    "StepMetrics",
    "step_metrics",
    "response_time",
]


def _pair(y: ArrayLike, yhat: ArrayLike, name: str = "y") -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(y, dtype=float)
    b = np.asarray(yhat, dtype=float)
    if a.shape != b.shape:
        raise ParameterError(f"{name} and its prediction have different shapes {a.shape} and {b.shape}")
    if a.size == 0:
        raise ParameterError(f"{name} is empty")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ParameterError(f"{name} or its prediction contains NaN or inf")
    return a, b


def fit_percent(y: ArrayLike, yhat: ArrayLike) -> float:
    """MATLAB-style normalised fit: ``100 (1 - ||y - yhat|| / ||y - mean(y)||)`` [%].

    100 is a perfect fit, 0 is no better than the mean of ``y``, and it is
    negative for a prediction worse than the mean. For 2-D inputs the norm is
    taken over all entries.

    Parameters
    ----------
    y:
        The measured signal [any unit].
    yhat:
        The prediction, same shape [the unit of ``y``].
    """
    a, b = _pair(y, yhat)
    den = float(np.linalg.norm(a - a.mean()))
    if den == 0.0:
        raise ParameterError("fit % is undefined for a constant measured signal")
    return 100.0 * (1.0 - float(np.linalg.norm(a - b)) / den)


def mse(y: ArrayLike, yhat: ArrayLike) -> float:
    """Mean squared error, in the square of the signal's unit.

    Parameters
    ----------
    y:
        The measured signal [any unit].
    yhat:
        The prediction, same shape [the unit of ``y``].
    """
    a, b = _pair(y, yhat)
    return float(np.mean((a - b) ** 2))


def rmse(y: ArrayLike, yhat: ArrayLike) -> float:
    """Root-mean-square error, in the signal's unit.

    Parameters
    ----------
    y:
        The measured signal [any unit].
    yhat:
        The prediction, same shape [the unit of ``y``].
    """
    return math.sqrt(mse(y, yhat))


def max_abs_error(y: ArrayLike, yhat: ArrayLike) -> float:
    """Largest absolute error, in the signal's unit.

    Parameters
    ----------
    y:
        The measured signal [any unit].
    yhat:
        The prediction, same shape [the unit of ``y``].
    """
    a, b = _pair(y, yhat)
    return float(np.max(np.abs(a - b)))


@dataclass(frozen=True)
class FitMetrics:
    """Agreement of a prediction with a measurement.

    Attributes
    ----------
    fit_percent: MATLAB-style normalised fit [%].
    rmse: root-mean-square error [signal unit].
    max_error: largest absolute error [signal unit].
    range: peak-to-peak range of the measurement [signal unit].
    max_error_percent_of_range: ``100 max_error / range`` [%].
    n: number of samples.
    """

    fit_percent: float
    rmse: float
    max_error: float
    range: float
    max_error_percent_of_range: float
    n: int

    def to_dict(self) -> dict[str, Any]:
        """The metrics as a plain ``{field: value}`` dict."""
        return asdict(self)


def fit_metrics(y: ArrayLike, yhat: ArrayLike) -> FitMetrics:
    """All fit metrics of ``yhat`` against ``y`` at once.

    Parameters
    ----------
    y:
        The measured signal [any unit].
    yhat:
        The prediction, same shape [the unit of ``y``].
    """
    a, b = _pair(y, yhat)
    rng = float(np.ptp(a))
    me = max_abs_error(a, b)
    return FitMetrics(
        fit_percent=fit_percent(a, b),
        rmse=rmse(a, b),
        max_error=me,
        range=rng,
        max_error_percent_of_range=100.0 * me / rng if rng > 0 else math.inf,
        n=int(a.size),
    )


@dataclass(frozen=True)
class StepMetrics:
    """Characteristics of a step response.

    Attributes
    ----------
    response_time:
        Time from ``t0`` after which the signal stays within ``band`` (a fraction
        of the step size ``|final - initial|``) of ``final`` [s]. ``inf`` if it
        never settles inside the record.
    initial, final:
        Initial and final (steady-state) values used [signal unit].
    band:
        Settling band as a fraction of the step size [-].
    rise_time:
        Time from 10 % to 90 % of the step [s] (``nan`` if not reached).
    overshoot_percent:
        Peak excursion beyond ``final`` as % of the step size [%] (0 if none).
    peak:
        Extreme value in the direction of the step [signal unit].
    """

    response_time: float
    initial: float
    final: float
    band: float
    rise_time: float
    overshoot_percent: float
    peak: float

    def to_dict(self) -> dict[str, Any]:
        """The metrics as a plain ``{field: value}`` dict."""
        return asdict(self)


def step_metrics(
    t: ArrayLike,
    y: ArrayLike,
    *,
    band: float = 0.1,
    initial: float | None = None,
    final: float | None = None,
    t0: float | None = None,
    final_window: float = 0.05,
) -> StepMetrics:
    """Step-response metrics of ``y(t)`` for a step applied at ``t0``.

    Parameters
    ----------
    t:
        Time [s], strictly increasing.
    y:
        Response [any unit], same length as ``t``.
    band:
        Settling band as a fraction of the step size [-] (0.1 = within 10 %).
    initial:
        Value before the step [the unit of ``y``]; default ``y`` at ``t0``.
    final:
        Steady-state value [the unit of ``y``]; default the mean of the last ``final_window``
        fraction of the samples.
    t0:
        Time the step is applied [s]; default ``t[0]``.
    final_window:
        Fraction of the record averaged for the default ``final`` (0, 1].
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or t.shape != y.shape or t.size < 2:
        raise ParameterError(f"t and y must be 1-D of equal length >= 2, got {t.shape} and {y.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        raise ParameterError("t or y contains NaN or inf")
    if np.any(np.diff(t) <= 0):
        raise ParameterError("t must be strictly increasing")
    if not 0 < band < 1:
        raise ParameterError(f"band = {band} is outside the valid range (0, 1)")
    if not 0 < final_window <= 1:
        raise ParameterError(f"final_window = {final_window} is outside the valid range (0, 1]")
    t0 = float(t[0]) if t0 is None else float(t0)
    if not t[0] <= t0 < t[-1]:
        raise ParameterError(f"t0 = {t0} s is outside the record [{t[0]}, {t[-1]}) s")
    i0 = int(np.searchsorted(t, t0))
    if initial is None:
        initial = float(y[i0])
    if final is None:
        k = max(1, int(round(final_window * (t.size - i0))))
        final = float(np.mean(y[-k:]))
    step = final - initial
    if step == 0.0:
        raise ParameterError("the step size (final - initial) is zero; response time is undefined")
    tt, yy = t[i0:], y[i0:]
    tol = band * abs(step)
    outside = np.abs(yy - final) > tol
    if not outside.any():
        resp = 0.0
    elif outside[-1]:
        resp = math.inf
    else:
        last = int(np.nonzero(outside)[0][-1])
        # linear interpolation of the moment the signal enters the band for good
        ya, yb = yy[last] - final, yy[last + 1] - final
        edge = math.copysign(tol, ya)
        frac = (ya - edge) / (ya - yb) if ya != yb else 1.0
        resp = float(tt[last] + frac * (tt[last + 1] - tt[last]) - t0)
    s = (yy - initial) / step  # normalised 0 -> 1
    rise = math.nan
    i10 = np.nonzero(s >= 0.1)[0]
    i90 = np.nonzero(s >= 0.9)[0]
    if i10.size and i90.size:
        rise = float(tt[i90[0]] - tt[i10[0]])
    peak_idx = int(np.argmax(s))
    overshoot = max(0.0, float(s[peak_idx] - 1.0) * 100.0)
    return StepMetrics(
        response_time=resp,
        initial=float(initial),
        final=float(final),
        band=float(band),
        rise_time=rise,
        overshoot_percent=overshoot,
        peak=float(yy[peak_idx]),
    )


def response_time(t: ArrayLike, y: ArrayLike, *, band: float = 0.1, **kwargs: Any) -> float:
    """Shorthand for ``step_metrics(t, y, band=band, **kwargs).response_time`` [s]."""
    return step_metrics(t, y, band=band, **kwargs).response_time
