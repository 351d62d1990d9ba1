"""Bounded nonlinear least squares by Levenberg-Marquardt on the normal equations.

:func:`levenberg_marquardt` minimises ``0.5 * sum(fun(x)**2)`` over a box ``lo <= x <= hi``.
It is built for problems with many residuals and few parameters (a model fitted to long
time series: 10^5 residuals, 10 parameters): each iteration forms the small ``k x k``
normal matrix ``J^T J`` (:func:`normal_equations`, one compiled single-threaded pass
over the tall Jacobian) instead of factorising the ``N x k`` Jacobian as
:func:`scipy.optimize.least_squares` does, which makes an iteration several times cheaper
there. For small or badly conditioned problems prefer SciPy's trust-region methods.

Algorithm (Madsen, Nielsen & Tingleff, *Methods for non-linear least squares problems*,
2004, section 3.2; damping update of Nielsen, 1999):

* the step solves ``(A + mu D) s = -g`` with ``A = J^T J``, ``g = J^T r`` and
  ``D = diag(A)`` (Marquardt's scaling, so the result does not depend on the units of ``x``),
  starting from ``mu = 1e-3``;
* the gain ratio ``rho`` = actual / predicted reduction of the cost decides: a step with
  ``rho > 0`` is taken and ``mu *= max(1/3, 1 - (2 rho - 1)^3)``; otherwise ``mu *= nu``,
  ``nu *= 2``;
* bounds: parameters on a bound with the gradient pushing outwards are held for the step,
  and the trial point is clipped to the box (a projected step).

It stops on ``gtol`` (projected gradient small), ``ftol`` (relative cost reduction of an
accepted step), ``xtol`` (relative step length), when the damping is exhausted, or on the
statistical criterion ``chi2_tol``: an accepted step lowered the sum of squares by less
than ``chi2_tol`` residual variances (``s^2 = SSR / (N - k)``) while the full Gauss-Newton
step promises less than ``10 s^2`` as well, i.e. the optimum is within a few tenths of a
standard error. If instead the steps gain nothing although Gauss-Newton promises much (a
curved valley), it returns :data:`STALLED` so that the caller can continue with a
trust-region method (:func:`scipy.optimize.least_squares` with ``method="trf"``).

This module is generic: it knows nothing about any model.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ParameterError

__all__ = [
    "levenberg_marquardt",
    "LeastSquaresResult",
    "normal_equations",
    "forward_difference_jacobian",
    "MAX_NFEV",
    "GTOL",
    "FTOL",
    "XTOL",
    "CHI2",
    "STALLED",
]

#: ``status`` codes of :class:`LeastSquaresResult`.
MAX_NFEV = 0  #: the evaluation budget ``max_nfev`` ran out
GTOL = 1  #: the projected gradient is below ``gtol``
FTOL = 2  #: an accepted step lowered the cost by less than ``ftol`` (relative)
XTOL = 3  #: the step is below ``xtol`` (relative), or the damping is exhausted
CHI2 = 4  #: the last step gained less than ``chi2_tol`` residual variances, and Gauss-Newton promises little more
STALLED = 5  #: the steps gain nothing although Gauss-Newton promises much (continue with a trust-region method)

Residuals = Callable[[np.ndarray], np.ndarray]
Jacobian = Callable[[np.ndarray], np.ndarray]


@dataclass
class LeastSquaresResult:
    """Outcome of :func:`levenberg_marquardt`.

    Attributes
    ----------
    x: the solution, inside the bounds.
    cost: ``0.5 * sum(fun(x)**2)``.
    fun: the residuals at ``x``.
    success: a convergence criterion was met (``status > 0``; :data:`STALLED` counts, see below).
    status: :data:`MAX_NFEV`, :data:`GTOL`, :data:`FTOL`, :data:`XTOL`, :data:`CHI2` or :data:`STALLED`.
    message: the status in words.
    nfev: evaluations of ``fun`` by the solver (not counting a finite-difference Jacobian's).
    njev: evaluations of the Jacobian.
    nit: iterations.
    active_mask: ``-1``/``+1`` where ``x`` is on its lower/upper bound, 0 elsewhere (as SciPy's).

    :data:`STALLED` sets ``success`` (the point is the best found and usually close), but a
    caller that wants the optimum should continue from ``x`` with a trust-region method.
    """

    x: np.ndarray
    cost: float
    fun: np.ndarray
    success: bool
    status: int
    message: str
    nfev: int
    njev: int
    nit: int
    active_mask: np.ndarray


def _normal_equations_py(J: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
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


_COMPILED: dict[str, Any] = {}


def normal_equations(J: np.ndarray, r: np.ndarray, *, compiled: bool = True) -> tuple[np.ndarray, np.ndarray, float]:
    """``(J^T J, J^T r, r^T r)`` of an ``(N, k)`` Jacobian ``J`` [residual unit per unknown's unit] and ``N``
    residuals ``r`` [residual unit].

    ``compiled`` (default): one single-threaded compiled pass (numba, cached on disk), rows
    in order, deliberately not BLAS: on a busy machine a multi-threaded BLAS call on the tall
    Jacobian costs more than a whole iteration of the fit (its threads spin). ``False``:
    numpy's ``J.T @ J`` (BLAS), the same numbers up to rounding.
    """
    J = np.ascontiguousarray(J, dtype=np.float64)
    r = np.ascontiguousarray(r, dtype=np.float64)
    if J.ndim != 2 or r.shape != (J.shape[0],):
        raise ParameterError(
            f"normal_equations needs J of shape (N, k) and r of shape (N,), got {J.shape} and {r.shape}"
        )
    if not compiled:
        return J.T @ J, J.T @ r, float(r @ r)
    fn = _COMPILED.get("gram")
    if fn is None:
        from ..integrate.numba_settings import kernel  # numba: compiled on first use

        fn = _COMPILED["gram"] = kernel(_normal_equations_py)
    A, g, c = fn(J, r)
    return A, g, float(c)


def forward_difference_jacobian(
    fun: Residuals,
    x: np.ndarray,
    r: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    rel_step: float = 1.4901161193847656e-08,
) -> np.ndarray:
    """One-sided finite-difference Jacobian of ``fun`` at ``x`` (residuals ``r``), staying inside ``[lo, hi]``.

    The step of component ``i`` is ``rel_step * max(|x_i|, 1)`` (default ``sqrt(eps)``), taken
    backwards where a forward step would leave the box.

    Parameters
    ----------
    fun:
        ``fun(x) -> r``, the residuals.
    x:
        The point [parameter units], shape ``(k,)``.
    r:
        The residuals at ``x`` [residual units].
    lo, hi:
        The box [parameter units].
    rel_step:
        Relative step [-].
    """
    J = np.empty((r.size, x.size))
    for i in range(x.size):
        h = rel_step * max(abs(float(x[i])), 1.0)
        if x[i] + h > hi[i]:
            h = -h
        xp = x.copy()
        xp[i] += h
        J[:, i] = (np.asarray(fun(xp), dtype=float) - r) / h
    return J


def _sumsq(r: np.ndarray) -> float:
    return float(np.sum(r * r))


def _check_bounds(bounds: tuple[Any, Any], n: int) -> tuple[np.ndarray, np.ndarray]:
    try:
        lo = np.broadcast_to(np.asarray(bounds[0], dtype=float), (n,)).copy()
        hi = np.broadcast_to(np.asarray(bounds[1], dtype=float), (n,)).copy()
    except (TypeError, ValueError, IndexError):
        raise ParameterError(f"bounds must be a pair (lo, hi) of scalars or arrays of length {n}") from None
    bad = np.flatnonzero(~(lo < hi))
    if bad.size:
        i = int(bad[0])
        raise ParameterError(f"bounds for x[{i}] = ({lo[i]:g}, {hi[i]:g}): the lower bound must be below the upper one")
    return lo, hi


def levenberg_marquardt(
    fun: Residuals,
    x0: np.ndarray | list[float],
    jac: Jacobian | None = None,
    *,
    bounds: tuple[Any, Any] = (-math.inf, math.inf),
    ftol: float = 1e-8,
    xtol: float = 1e-8,
    gtol: float = 1e-8,
    chi2_tol: float = 0.01,
    max_nfev: int = 200,
    compiled: bool = True,
) -> LeastSquaresResult:
    """Minimise ``0.5 * sum(fun(x)**2)`` subject to ``bounds[0] <= x <= bounds[1]`` (see the module docstring).

    Parameters
    ----------
    fun:
        ``fun(x) -> r``, the ``N`` residuals (``N >= 1``) at ``x`` (``k`` parameters).
    x0:
        Start [parameter units]; clipped into the bounds.
    jac:
        ``jac(x) -> J`` of shape ``(N, k)``; default: one-sided finite differences
        (:func:`forward_difference_jacobian`).
    bounds:
        ``(lo, hi)``, scalars or arrays of length ``k``; ``+-inf`` for none.
    ftol, xtol, gtol, chi2_tol:
        Stopping tolerances, all relative [-] (see the module docstring): cost reduction,
        step length, projected gradient, and the gain in residual variances; ``chi2_tol = 0``
        switches the statistical criterion off.
    max_nfev:
        Budget of ``fun`` evaluations [-] (the finite-difference Jacobian's not counted).
    compiled:
        Form the normal equations in compiled code (default) or with numpy/BLAS
        (:func:`normal_equations`).

    Returns
    -------
    LeastSquaresResult
    """
    x = np.asarray(x0, dtype=float).ravel()
    if x.size == 0:
        raise ParameterError("x0 is empty: give at least one parameter")
    if not np.all(np.isfinite(x)):
        raise ParameterError(f"x0 = {x.tolist()} must be finite")
    if not (isinstance(max_nfev, (int, np.integer)) and max_nfev >= 1):
        raise ParameterError(f"max_nfev = {max_nfev!r} must be an integer >= 1")
    for name, tol in (("ftol", ftol), ("xtol", xtol), ("gtol", gtol), ("chi2_tol", chi2_tol)):
        if not (math.isfinite(tol) and tol >= 0):
            raise ParameterError(f"{name} = {tol!r} must be a finite number >= 0")
    lo, hi = _check_bounds(bounds, x.size)
    x = np.clip(x, lo, hi)
    r = np.asarray(fun(x), dtype=float)
    if r.ndim != 1 or r.size == 0:
        raise ParameterError(f"fun(x) must return a non-empty 1-D array of residuals, got shape {r.shape}")

    def jacobian(xx: np.ndarray, rr: np.ndarray) -> np.ndarray:
        if jac is None:
            return forward_difference_jacobian(fun, xx, rr, lo, hi)
        J = np.asarray(jac(xx), dtype=float)
        if J.shape != (rr.size, xx.size):
            raise ParameterError(f"jac(x) must have shape ({rr.size}, {xx.size}), got {J.shape}")
        return J

    cost = 0.5 * _sumsq(r)
    nfev, njev, nit = 1, 1, 0
    mu, nu = None, 2.0
    status, msg = MAX_NFEV, "maximum number of function evaluations reached"
    J = jacobian(x, r)
    A, g, _ = normal_equations(J, r, compiled=compiled)
    while nfev < max_nfev:
        nit += 1
        free = ~(((x <= lo) & (g > 0)) | ((x >= hi) & (g < 0)))
        if np.max(np.abs(g[free]), initial=0.0) <= gtol * max(1.0, 2.0 * cost):
            status, msg = GTOL, "gradient small (gtol)"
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
        r_new = np.asarray(fun(x_new), dtype=float)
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
                status, msg = FTOL, "relative reduction of the cost below ftol"
                break
            if tiny_chi2:
                s2 = 2.0 * cost / (r.size - x.size)
                if gn_gain < 10.0 * s2:
                    status, msg = CHI2, f"step lowered the sum of squares by less than {chi2_tol:g} residual variances"
                else:
                    status, msg = (
                        STALLED,
                        f"stalled: Gauss-Newton promises {gn_gain / s2:.3g} residual variances but the steps gain none",
                    )
                break
            if small_step:
                status, msg = XTOL, "step below xtol"
                break
            J = jacobian(x, r)
            njev += 1
            A, g, _ = normal_equations(J, r, compiled=compiled)
        else:
            mu *= nu
            nu *= 2.0
            if mu > 1e16:
                status, msg = XTOL, "no further decrease possible (damping exhausted)"
                break
    active = np.where(x <= lo, -1, np.where(x >= hi, 1, 0)).astype(np.int64)
    return LeastSquaresResult(x, cost, r, status > 0, status, msg, nfev, njev, nit, active)
