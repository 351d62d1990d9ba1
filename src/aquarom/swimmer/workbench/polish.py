"""Optimising from a sweep's best point: the optimiser never ends worse than the sweep it was given.

A local optimiser (Nelder-Mead, as in the paper) started at the centre of the box can stop
at a poor corner while a sweep of the same box has already found a far better region (the
rowing gait's period-duty map: a corner at 0.26 cm/s against a sweep peak of 0.83 cm/s).
:func:`optimize_from_sweep` adds the sweep's best grid point as a start (after the usual
first start), so the result is at least as good as the sweep's best (the first evaluation
of that start is the grid point itself) and is polished from there.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ...errors import ParameterError
from ...optimize import OptimizationResult, Space, optimize
from ...optimize.evaluator import BatchEvaluator
from ...sweeps.output import best_point

__all__ = ["sweep_start", "optimize_from_sweep"]


def sweep_start(ds: Any, space: Space, metric: str, direction: str = "max") -> tuple[dict[str, float], float]:
    """The sweep's best grid point restricted to ``space``'s names, and its ``metric`` value.

    The sweep's axes must all be parameters of ``space`` (raises
    :class:`~aquarom.errors.ParameterError` naming them otherwise); a point outside the
    bounds of ``space`` is clipped into them.
    """
    dims = [str(d) for d in ds["status"].dims]
    missing = [d for d in dims if d not in space.names]
    if missing:
        raise ParameterError(
            f"the sweep's axes {dims} are not all optimised parameters {list(space.names)} (missing: {', '.join(missing)})"
        )
    x, value = best_point(ds, metric, direction)
    lo = dict(zip(space.names, space.lower))
    hi = dict(zip(space.names, space.upper))
    return {n: min(max(v, float(lo[n])), float(hi[n])) for n, v in x.items()}, value


def optimize_from_sweep(
    evaluate: BatchEvaluator,
    space: Space | Mapping[str, tuple[float, float]],
    metric: str,
    sweep: Any,
    *,
    direction: str = "max",
    **kwargs: Any,
) -> OptimizationResult:
    """:func:`aquarom.optimize.optimize`, with the best grid point of ``sweep`` added as a start.

    Parameters
    ----------
    evaluate, space, metric, direction:
        As for :func:`~aquarom.optimize.optimize` (``space`` bounds [SI unit of each parameter]).
    sweep:
        A sweep dataset of the same evaluator (:meth:`aquarom.sweeps.Sweep.run`,
        :func:`aquarom.sweeps.open_dataset`) whose axes are parameters of ``space``
        and which has ``metric``.
    kwargs:
        Passed on (``x0``, ``starts``, ``method``, ``max_evals``, ``journal``, ...); extra
        starts given as ``extra_starts`` come after the sweep's.

    The result's ``info["sweep_best"]`` holds the sweep's best point and value; the result is
    never worse than that value when the evaluator is the sweep's.
    """
    if not isinstance(space, Space):
        space = Space.from_bounds(space)
    x_best, v_best = sweep_start(sweep, space, metric, direction)
    extra = [x_best, *(kwargs.pop("extra_starts", None) or ())]
    res = optimize(evaluate, space, metric, direction=direction, extra_starts=extra, **kwargs)
    res.info["sweep_best"] = {"x": x_best, "value": v_best}
    return res
