"""Heat maps of sweep results (Fig. 5 style), failed points drawn as failed.

:func:`heatmap` draws one metric over two axes of a sweep dataset. Failed points
are never hidden or interpolated over: they are painted in a separate solid
colour (``failed_color``, default dark grey) with an ``x`` marker and counted in
the legend (by cause, when there is more than one: ``max_steps``, ``blow_up``...); successful points whose metric is not finite (e.g. a settling time
of ``inf``) are light grey and dotted; pending (not yet computed) points are
white and hatched. Every category is counted in the legend.
Other axes are fixed with ``fixed={"axis": value}`` (nearest grid value).
Optional overlays: ``optimum={"x": .., "y": ..}`` (a star), ``points`` (e.g. the
simplex members of a pool optimisation, as grey dots), ``contours``.

matplotlib is imported only when a function here is called, and pyplot never: a new
figure comes from :func:`aquarom.plotting.subplots` (save it with
:func:`aquarom.plotting.save_figure`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..plotting import subplots
from .output import failures
from .store import STATUS_FAILED, STATUS_PENDING

__all__ = ["heatmap", "select_plane"]

_RESERVED = ("status", "reason", "message")


def select_plane(ds: Any, x: str, y: str, fixed: Mapping[str, float] | None = None) -> Any:
    """The 2-D slice ``(y, x)`` of a sweep dataset; other axes at ``fixed`` (``{axis: value}`` [SI unit of the
    axis], nearest grid value) or their only value."""
    dims = [d for d in ds["status"].dims]
    for name in (x, y):
        if name not in dims:
            raise ParameterError(f"heat-map axis {name!r} is not a sweep axis; axes: {', '.join(dims)}")
    if x == y:
        raise ParameterError("heat-map x and y axes must differ")
    fixed = dict(fixed or {})
    sel: dict[str, Any] = {}
    for d in dims:
        if d in (x, y):
            continue
        if d in fixed:
            sel[d] = fixed[d]
        elif ds.sizes[d] == 1:
            sel[d] = float(ds[d].values[0])
        else:
            raise ParameterError(
                f"the sweep has a third axis {d!r} ({ds.sizes[d]} values): fix it with fixed={{{d!r}: value}}"
            )
    unknown = set(fixed) - set(dims)
    if unknown:
        raise ParameterError(f"fixed axis {sorted(unknown)[0]!r} is not a sweep axis; axes: {', '.join(dims)}")
    plane = ds.sel(sel, method="nearest") if sel else ds
    return plane.transpose(y, x)


def _edges(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, float)
    if v.size == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def heatmap(
    ds: Any,
    metric: str,
    *,
    x: str,
    y: str,
    fixed: Mapping[str, float] | None = None,
    ax: Any = None,
    scale: Mapping[str, float] | None = None,
    labels: Mapping[str, str] | None = None,
    optimum: Mapping[str, float] | Any | None = None,
    optimum_label: str = "optimum",
    points: Sequence[Mapping[str, float]] | None = None,
    points_label: str = "trials",
    extra_markers: Sequence[Mapping[str, Any]] | None = None,
    contours: int | Sequence[float] | None = None,
    cmap: str = "viridis",
    failed_color: str = "0.25",
    title: str | None = None,
) -> Any:
    """Draw ``metric`` over ``(x, y)``; returns the matplotlib ``Axes`` (a new figure's if ``ax`` is None).

    Parameters
    ----------
    ds: a sweep dataset (:func:`~aquarom.sweeps.output.to_dataset`).
    metric: the variable to colour.
    x, y: the two axes.
    fixed: values for the other axes [SI unit of each axis] (nearest grid value is used).
    scale: display factors per name [-] (e.g. ``{"theta_max": 180/pi, "mean_speed_m_s": 100}``) applied to
        coordinates, overlays and the metric.
    labels: display labels per name (defaults: ``name [units]``).
    optimum: ``{x: .., y: ..}`` drawn as a black star [SI units, like the axes], or an
        :class:`~aquarom.optimize.OptimizationResult` of this metric: then the sweep's best
        point of the plotted plane is marked too (a white star, "sweep best"), and the
        optimiser's point is labelled ``optimum_label`` only if it is at least as good as
        the sweep's best, otherwise "optimiser result (worse than the sweep best)".
    points: more points drawn as grey dots [SI units, like the axes] (e.g. trials of a pool optimisation).
    extra_markers: ``[{"x":..,"y":..,"marker":"*","color":..,"label":..}]``.
    contours: number of contour levels [-], or the levels [unit of the metric], drawn over the map.
    """
    from matplotlib.colors import ListedColormap
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    if metric not in ds.data_vars or metric in _RESERVED:
        known = [v for v in ds.data_vars if v not in _RESERVED]
        raise ParameterError(f"metric {metric!r} is not in the sweep; metrics: {', '.join(known)}")
    plane = select_plane(ds, x, y, fixed)
    scale = dict(scale or {})
    labels = dict(labels or {})
    sx, sy, sm = scale.get(x, 1.0), scale.get(y, 1.0), scale.get(metric, 1.0)
    xv = plane[x].values * sx
    yv = plane[y].values * sy
    z = plane[metric].values.astype(float) * sm
    st = plane["status"].values
    if ax is None:
        _, ax = subplots(figsize=(6, 4.5))
    good = np.where(st == 1, z, np.nan)
    xe, ye = _edges(xv), _edges(yv)
    mesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(good), cmap=cmap, shading="flat")
    cb = ax.figure.colorbar(mesh, ax=ax)
    cb.set_label(labels.get(metric, f"{metric} [{ds[metric].attrs.get('units', '-')}]"))
    failed = st == STATUS_FAILED
    pending = st == STATUS_PENDING
    handles = []
    if failed.any():
        ax.pcolormesh(
            xe, ye, np.ma.masked_where(~failed, np.ones_like(z)), cmap=ListedColormap([failed_color]), shading="flat"
        )
        yy, xx = np.nonzero(failed)
        if failed.sum() <= 2500:
            ax.plot(xv[xx], yv[yy], "x", color="red", ms=3, mew=0.6, ls="none")
        handles.append(Patch(facecolor=failed_color, edgecolor="red", label=f"failed ({int(failed.sum())})"))
        by_cause = failures(plane)
        if len(by_cause) > 1:
            for label, count in by_cause.items():
                handles.append(Patch(facecolor=failed_color, edgecolor="none", label=f"  {label} ({count})"))
    nonfinite = (st == 1) & ~np.isfinite(z)
    if nonfinite.any():
        ax.pcolormesh(
            xe,
            ye,
            np.ma.masked_where(~nonfinite, np.ones_like(z)),
            cmap=ListedColormap(["0.85"]),
            hatch="..",
            shading="flat",
        )
        handles.append(
            Patch(facecolor="0.85", hatch="..", edgecolor="0.4", label=f"no finite value ({int(nonfinite.sum())})")
        )
    if pending.any():
        ax.pcolormesh(
            xe,
            ye,
            np.ma.masked_where(~pending, np.ones_like(z)),
            cmap=ListedColormap(["white"]),
            hatch="//",
            shading="flat",
        )
        handles.append(
            Patch(facecolor="white", hatch="//", edgecolor="0.5", label=f"not computed ({int(pending.sum())})")
        )
    if contours is not None and np.isfinite(good).sum() > 4:
        cs = ax.contour(xv, yv, good, levels=contours, colors="w", linewidths=0.6, alpha=0.8)
        ax.clabel(cs, fontsize=6, fmt="%.3g")
    if points:
        px = [p[x] * sx for p in points]
        py = [p[y] * sy for p in points]
        ax.plot(px, py, "o", color="0.6", mec="k", mew=0.3, ms=4, ls="none")
        handles.append(
            Line2D([], [], marker="o", color="0.6", mec="k", ls="none", label=f"{points_label} ({len(points)})")
        )
    for m in extra_markers or []:
        ax.plot(
            m["x"] * sx,
            m["y"] * sy,
            m.get("marker", "P"),
            color=m.get("color", "w"),
            mec="k",
            ms=m.get("ms", 10),
            ls="none",
        )
        handles.append(
            Line2D(
                [],
                [],
                marker=m.get("marker", "P"),
                color=m.get("color", "w"),
                mec="k",
                ls="none",
                label=m.get("label", ""),
            )
        )
    if optimum is not None and hasattr(optimum, "x") and hasattr(optimum, "direction"):
        res: Any = optimum  # an OptimizationResult (duck-typed: sweeps sit above optimize, but need not import it)
        opt_x = dict(res.x)
        if getattr(res, "metric", metric) == metric and np.isfinite(good).any():
            sign = 1.0 if res.direction == "max" else -1.0
            k = np.unravel_index(int(np.nanargmax(sign * good)), good.shape)
            best_val = float(good[k]) / sm
            ax.plot(xv[k[1]], yv[k[0]], "*", color="w", mec="k", ms=13, ls="none")
            handles.append(
                Line2D(
                    [], [], marker="*", color="w", mec="k", ms=10, ls="none", label=f"sweep best ({best_val * sm:.4g})"
                )
            )
            if sign * float(res.value) < sign * best_val:
                optimum_label = "optimiser result (worse than the sweep best)"
            optimum_label = f"{optimum_label} ({float(res.value) * sm:.4g})"
        optimum = opt_x
    if optimum:
        ax.plot(optimum[x] * sx, optimum[y] * sy, "*", color="k", mec="w", ms=14, ls="none")
        handles.append(Line2D([], [], marker="*", color="k", mec="w", ms=10, ls="none", label=optimum_label))
    ax.set_xlabel(labels.get(x, f"{x} [{ds[x].attrs.get('units', '-')}]"))
    ax.set_ylabel(labels.get(y, f"{y} [{ds[y].attrs.get('units', '-')}]"))
    ax.set_xlim(xe[0], xe[-1])
    ax.set_ylim(ye[0], ye[-1])
    if title:
        ax.set_title(title, fontsize=9)
    if handles:
        ax.legend(handles=handles, fontsize=7, loc="upper right", framealpha=0.85)
    return ax
