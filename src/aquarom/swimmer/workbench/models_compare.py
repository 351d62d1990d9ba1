"""Every swimmer model side by side: a table over the gait presets and a disagreement map.

:func:`compare_models` runs every model of :data:`COMPARED_MODELS` on every gait preset
(:data:`~aquarom.swimmer.GAITS`) and tabulates, per model and gait, the forward speed, the
lateral drift, the turn per stroke, the joint torque (peak and RMS), the joint work and the cost
of transport (:data:`QUANTITIES`). :func:`disagreement_map` sweeps every model over the paper's
Fig. 5 timing grid (the rowing gait's period and duty at the hardware optimum's angles, as
:mod:`aquarom.swimmer.workbench.reproduce` sweeps it) through the shared sweep machinery
(:class:`aquarom.sweeps.Sweep`: durable and resumable with a store directory, any executor),
and gives for each model pair the relative difference of speed and turn per grid point;
:func:`plot_disagreement` draws one heat map per pair.

The relative difference of two values ``a``, ``b`` is ``|a - b| / max(|a|, |b|, floor)`` [-]
(0: agree, 1: one is zero or they have opposite signs and equal size, up to 2), with the floor
:data:`SPEED_FLOOR` for speeds and :data:`TURN_FLOOR` for turns, so that two models that both
barely move do not count as disagreeing.

A new model is one more entry in :data:`COMPARED_MODELS` (a :class:`ComparedModel`: its
``simulate`` name and backend, or its own ``run``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import ParameterError
from ...plotting import save_figure, subplots
from ...results import BatchResult, Reason
from ...sweeps import Sweep
from ..gaits import GAITS, BuehlerGait, Gait
from ..mujoco_fit import SC_FIT_FLUIDCOEF
from ..mujoco_model import MujocoFluid, simulate_mujoco
from ..params import TRIDENT, SwimmerParams
from ..results import SwimResult
from ..simulate import simulate

__all__ = [
    "ComparedModel",
    "COMPARED_MODELS",
    "run_mujoco_fitted",
    "QUANTITIES",
    "QUANTITY_UNITS",
    "FIG5_PERIOD",
    "FIG5_DUTY",
    "FIG5_ANGLES",
    "SPEED_FLOOR",
    "TURN_FLOOR",
    "ModelComparison",
    "compare_models",
    "model_quantities",
    "relative_difference",
    "ModelEvaluator",
    "disagreement_map",
    "plot_disagreement",
    "disagreement_figure",
    "model_names",
]


@dataclass(frozen=True)
class ComparedModel:
    """One model of the comparison.

    Parameters
    ----------
    name:
        Its :func:`~aquarom.swimmer.simulate` model name (the table's key).
    backend:
        The backend it runs on (``"compiled"``, every :func:`~aquarom.swimmer.simulate` model has one;
        ``"reference"`` to compare against the numpy implementations).
    description:
        One line for tables and help.
    runner:
        ``runner(params, gait, strokes, samples_per_stroke) -> SwimResult`` replacing
        :func:`~aquarom.swimmer.simulate` (a model that is not a ``simulate`` model; picklable for
        process executors: a module-level function).
    """

    name: str
    backend: str = "compiled"
    description: str = ""
    runner: Callable[..., SwimResult] | None = None

    def run(self, params: SwimmerParams, gait: Gait, strokes: int, samples_per_stroke: int = 50) -> SwimResult:
        """Simulate ``strokes`` strokes [-] of ``gait`` from rest (``samples_per_stroke`` [-] output samples).

        Parameters
        ----------
        params:
            The swimmer.
        gait:
            The gait.
        strokes:
            Whole strokes [-].
        samples_per_stroke:
            Output samples per stroke [-].
        """
        if self.runner is not None:
            return self.runner(params, gait, strokes, samples_per_stroke)
        return simulate(
            params, gait, model=self.name, backend=self.backend, strokes=strokes, samples_per_stroke=samples_per_stroke
        )


#: the models compared, in table order (add one line for a new model)
def run_mujoco_fitted(params: SwimmerParams, gait: Gait, strokes: int, samples_per_stroke: int = 50) -> SwimResult:
    """The MuJoCo ellipsoid model with the ``fluidcoef`` fitted to the SC model
    (:data:`aquarom.swimmer.mujoco_fit.SC_FIT_FLUIDCOEF`, fitted for Trident's geometry).

    Parameters
    ----------
    params:
        The swimmer.
    gait:
        The gait.
    strokes:
        Whole strokes [-].
    samples_per_stroke:
        Output samples per stroke [-].
    """
    fluid = MujocoFluid.from_params(params).with_fluidcoef(SC_FIT_FLUIDCOEF)
    return simulate_mujoco(params, gait, fluid=fluid, strokes=strokes, samples_per_stroke=samples_per_stroke)


COMPARED_MODELS: tuple[ComparedModel, ...] = (
    ComparedModel("sc", "compiled", "slender cylinders: drag, added mass, PD joints with motor limits"),
    ComparedModel("pf", "compiled", "potential flow at zero momentum (kinematic)"),
    # the hybrid and Lighthill run in the kernels' Dopri5 driver: 10-35x faster than their reference
    # backend per run (benchmarks/swimmer_speed.py --hybrid-only); the table's quantities agree with
    # it within 3e-4 relative, the size of either backend's own error at the default tolerances
    ComparedModel("hybrid", "compiled", "SC drag and joints with the coupled PF added mass (tabulated)"),
    ComparedModel("lighthill", "compiled", "Lighthill's elongated-body theory with SC drag and joints"),
    ComparedModel(
        "mujoco-fit",
        "compiled",
        "MuJoCo's ellipsoid fluid model, fluidcoef fitted to the SC model (Trident), added-mass acceleration not applied",
        runner=run_mujoco_fitted,
    ),
)

#: the compared quantities, their units and meanings
_QUANTITIES: tuple[tuple[str, str, str], ...] = (
    ("forward_speed_m_s", "m/s", "forward displacement / duration (along the initial body axis)"),
    ("lateral_drift_m_s", "m/s", "lateral displacement / duration (+ to the left)"),
    ("speed_m_s", "m/s", "net displacement / duration"),
    ("turn_per_stroke_rad", "rad", "heading change per stroke (+ counter-clockwise)"),
    ("peak_torque_n_m", "N m", "largest |joint torque| (NaN for the kinematic PF model)"),
    ("rms_torque_n_m", "N m", "RMS joint torque over the joints and samples (NaN for PF)"),
    ("positive_work_j", "J", "positive joint work (NaN for PF)"),
    ("cost_of_transport", "-", "positive work / (robot weight * displacement) (NaN for PF)"),
)
#: quantity name -> unit
QUANTITY_UNITS: dict[str, str] = {k: u for k, u, _ in _QUANTITIES}
#: the quantity names, in table order
QUANTITIES: tuple[str, ...] = tuple(QUANTITY_UNITS)

#: Fig. 5's timing grid: the rowing gait's period range [s] and duty range [-], at the hardware
#: optimum's angles (as ``aquarom.swimmer.workbench.reproduce`` sweeps it)
FIG5_PERIOD = (0.25, 5.0)
FIG5_DUTY = (0.15, 0.85)
#: the hardware optimum's angles of the Fig. 5 timing sweep: theta_offset, theta_max [rad]
FIG5_ANGLES = (math.radians(9.0), math.radians(39.0))
#: floors of the relative difference: speed [m/s] and turn per stroke [rad]
SPEED_FLOOR = 1e-3
TURN_FLOOR = 1e-2


def model_names(models: Sequence[str] | None = None) -> tuple[ComparedModel, ...]:
    """The :class:`ComparedModel` entries named by ``models`` (default all), refused if unknown.

    Parameters
    ----------
    models:
        Model names (``"sc"``, ``"pf"``, ``"hybrid"``, ``"lighthill"``, ...).
    """
    known = {m.name: m for m in COMPARED_MODELS}
    if models is None:
        return COMPARED_MODELS
    out = []
    for m in models:
        if m not in known:
            raise ParameterError(f"model = {m!r} is not valid: must be one of {', '.join(known)}")
        out.append(known[m])
    if not out:
        raise ParameterError("models is empty: give at least one of " + ", ".join(known))
    return tuple(out)


def model_quantities(result: SwimResult) -> dict[str, float]:
    """The :data:`QUANTITIES` of one run (NaN where the model has none, or the run failed).

    Parameters
    ----------
    result:
        A swimmer run.
    """
    m = result.metrics
    T = float(m.get("duration_s", math.nan))
    tau = result.outputs.get("joint_torque") if result.status == "success" else None
    kinematic = result.model == "pf"
    nan = math.nan
    return {
        "forward_speed_m_s": float(m["forward_displacement_m"]) / T,
        "lateral_drift_m_s": float(m["lateral_displacement_m"]) / T,
        "speed_m_s": float(m["mean_speed_m_s"]),
        "turn_per_stroke_rad": float(m["heading_change_per_stroke_rad"]),
        "peak_torque_n_m": nan if kinematic else float(m["peak_torque_n_m"]),
        "rms_torque_n_m": nan if (kinematic or tau is None) else float(np.sqrt(np.mean(np.square(tau)))),
        "positive_work_j": nan if kinematic else float(m["positive_work_j"]),
        "cost_of_transport": nan if kinematic else float(m["cost_of_transport"]),
    }


@dataclass(frozen=True)
class ModelComparison:
    """The comparison table: one row per (gait, model).

    Attributes
    ----------
    rows:
        Dicts with ``gait``, ``model``, ``status``, ``reason``, ``message`` and the :data:`QUANTITIES`.
    strokes:
        Strokes per run [-].
    params:
        The swimmer.
    """

    rows: tuple[dict[str, Any], ...]
    strokes: int
    params: SwimmerParams

    def to_pandas(self) -> Any:
        """The table as a :class:`pandas.DataFrame` (units in ``attrs["units"]``)."""
        import pandas as pd

        df = pd.DataFrame(list(self.rows))
        df.attrs["units"] = dict(QUANTITY_UNITS)
        return df

    def to_json_dict(self) -> dict[str, Any]:
        """A JSON-ready dict: ``rows``, ``units``, ``strokes``, ``params`` (NaN as None)."""

        def clean(v: Any) -> Any:
            return None if isinstance(v, float) and not math.isfinite(v) else v

        return {
            "strokes": self.strokes,
            "units": dict(QUANTITY_UNITS),
            "models": sorted({r["model"] for r in self.rows}),
            "rows": [{k: clean(v) for k, v in r.items()} for r in self.rows],
            "params": self.params.to_dict(),
        }

    def to_csv(self, path: str | Path) -> None:
        """Write the table as CSV (one row per gait and model).

        Parameters
        ----------
        path:
            The file.
        """
        self.to_pandas().to_csv(path, index=False)

    def value(self, gait: str, model: str, quantity: str) -> float:
        """One entry of the table [unit of ``quantity``].

        Parameters
        ----------
        gait:
            The gait name.
        model:
            The model name.
        quantity:
            One of :data:`QUANTITIES`.
        """
        for r in self.rows:
            if r["gait"] == gait and r["model"] == model:
                return float(r[quantity])
        raise KeyError((gait, model))


def _gait_items(gaits: Sequence[str | Gait] | Mapping[str, Gait] | None) -> list[tuple[str, Gait]]:
    if gaits is None:
        return [(name, GAITS[name]) for name in GAITS]
    if isinstance(gaits, Mapping):
        return [(str(k), v) for k, v in gaits.items()]
    out = []
    for g in gaits:
        if isinstance(g, str):
            out.append((g, GAITS[g]))
        elif isinstance(g, Gait):
            out.append((g.describe_gait() if hasattr(g, "describe_gait") else type(g).__name__, g))
        else:
            raise ParameterError(f"gaits: {g!r} is not a gait preset name or a Gait")
    return out


def _check_strokes(strokes: Any) -> int:
    if isinstance(strokes, bool) or not isinstance(strokes, (int, np.integer)) or strokes < 1:
        raise ParameterError(f"strokes = {strokes!r} must be a whole number >= 1")
    return int(strokes)


def compare_models(
    params: SwimmerParams = TRIDENT,
    gaits: Sequence[str | Gait] | Mapping[str, Gait] | None = None,
    *,
    models: Sequence[str] | None = None,
    strokes: int = 3,
    samples_per_stroke: int = 50,
) -> ModelComparison:
    """Run every model on every gait: the comparison table.

    Parameters
    ----------
    params:
        The swimmer (default Table I).
    gaits:
        Gait preset names or gaits, or ``{name: gait}`` (default: every preset of :data:`~aquarom.swimmer.GAITS`).
    models:
        Model names (default: all of :data:`COMPARED_MODELS`).
    strokes:
        Strokes per run, from rest [-].
    samples_per_stroke:
        Output samples per stroke [-].

    Returns
    -------
    ModelComparison
        A failed run is a row with its ``status``/``reason``/``message`` and NaN quantities.
    """
    if not isinstance(params, SwimmerParams):
        raise ParameterError(f"params must be a SwimmerParams, got {type(params).__name__}")
    entries = model_names(models)
    strokes = _check_strokes(strokes)
    items = _gait_items(gaits)
    for _, g in items:
        g.check_joints(params.n_joints, params.joint_limit)
    rows = []
    for (gname, g), m in itertools.product(items, entries):
        r = m.run(params, g, strokes, samples_per_stroke)
        row: dict[str, Any] = {
            "gait": gname,
            "model": m.name,
            "status": r.status,
            "reason": r.reason.name.lower() if r.reason is not None else "success",
            "message": r.message,
        }
        row.update(model_quantities(r) if r.status == "success" else {k: math.nan for k in QUANTITIES})
        rows.append(row)
    return ModelComparison(tuple(rows), strokes, params)


def relative_difference(a: Any, b: Any, floor: float) -> Any:
    """``|a - b| / max(|a|, |b|, floor)`` elementwise [-] (NaN where either is NaN).

    Parameters
    ----------
    a, b:
        Values of one quantity [its unit].
    floor:
        Smallest denominator [the quantity's unit].
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return np.abs(a - b) / np.maximum(np.maximum(np.abs(a), np.abs(b)), floor)


_MAP_METRICS = ("speed_m_s", "turn_per_stroke_rad")


@dataclass(frozen=True)
class ModelEvaluator:
    """Batch evaluator of one model over the rowing gait's ``period`` [s] and ``duty`` [-] (picklable).

    Parameters
    ----------
    model:
        The model name (an entry of :data:`COMPARED_MODELS`).
    params:
        The swimmer.
    gait:
        The base gait (its ``period`` and ``duty`` are replaced per point).
    strokes:
        Strokes per run [-].
    samples_per_stroke:
        Output samples per stroke [-].
    """

    model: str
    params: SwimmerParams
    gait: BuehlerGait
    strokes: int
    samples_per_stroke: int = 20

    def __call__(self, points: Mapping[str, np.ndarray]) -> BatchResult:
        """Simulate every point; ``points`` holds ``period`` [s] and ``duty`` [-] arrays."""
        (entry,) = model_names([self.model])
        n = len(points["period"])
        out = {k: np.full(n, np.nan) for k in _MAP_METRICS}
        reason = np.full(n, int(Reason.SUCCESS), np.int16)
        msg = [""] * n
        for i in range(n):
            g = self.gait.replace(period=float(points["period"][i]), duty=float(points["duty"][i]))
            r = entry.run(self.params, g, self.strokes, self.samples_per_stroke)
            if r.status != "success":
                reason[i] = int(r.reason) if r.reason is not None else int(Reason.SOLVER_ERROR)
                msg[i] = r.message
                continue
            q = model_quantities(r)
            for k in _MAP_METRICS:
                out[k][i] = q[k]
        return BatchResult(out, reason, tuple(msg), metric_units={"speed_m_s": "m/s", "turn_per_stroke_rad": "rad"})


def _check_axis(name: str, values: Any, lo: float, hi: float) -> np.ndarray:
    arr = np.asarray(values, dtype=float).ravel()
    if arr.size < 2 or not np.all(np.isfinite(arr)) or np.any(np.diff(arr) <= 0):
        raise ParameterError(f"{name} = {values!r} must be at least two finite, increasing values")
    if arr[0] < lo or arr[-1] > hi:
        raise ParameterError(f"{name} = {values!r} must lie in [{lo:g}, {hi:g}]")
    return arr


def disagreement_map(
    params: SwimmerParams = TRIDENT,
    *,
    models: Sequence[str] | None = None,
    periods: Any = None,
    duties: Any = None,
    n: int = 6,
    strokes: int = 2,
    store: str | Path | None = None,
    executor: str = "serial",
    samples_per_stroke: int = 20,
) -> Any:
    """Sweep every model over Fig. 5's timing grid and compare them pairwise.

    Parameters
    ----------
    params:
        The swimmer.
    models:
        Model names (default all of :data:`COMPARED_MODELS`; at least one).
    periods:
        The gait periods [s] (default ``n`` values over :data:`FIG5_PERIOD`).
    duties:
        The power-stroke fractions [-] (default ``n`` values over :data:`FIG5_DUTY`).
    n:
        Grid points per axis when ``periods``/``duties`` are not given [-].
    strokes:
        Strokes per run from rest [-].
    store:
        Directory of the durable sweep stores (one sub-directory per model; an interrupted map
        resumes there); None: in memory.
    executor:
        The sweep executor (``"serial"``, ``"threads"``, ``"processes"``, ``"dask"``).
    samples_per_stroke:
        Output samples per stroke [-].

    Returns
    -------
    xarray.Dataset
        ``speed_m_s`` and ``turn_per_stroke_rad`` on ``(model, period, duty)``, their ``reason``,
        and ``speed_difference`` / ``turn_difference`` on ``(pair, period, duty)`` (pairs ``"a|b"``,
        :func:`relative_difference` with :data:`SPEED_FLOOR` / :data:`TURN_FLOOR`).
    """
    import xarray as xr

    entries = model_names(models)
    strokes = _check_strokes(strokes)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ParameterError(f"n = {n!r} must be a whole number >= 2")
    P = _check_axis("periods", np.linspace(*FIG5_PERIOD, n) if periods is None else periods, 0.05, 100.0)
    D = _check_axis("duties", np.linspace(*FIG5_DUTY, n) if duties is None else duties, 0.01, 0.99)
    if not isinstance(params, SwimmerParams):
        raise ParameterError(f"params must be a SwimmerParams, got {type(params).__name__}")
    rowing = GAITS["rowing"]
    assert isinstance(rowing, BuehlerGait)
    base = rowing.replace(theta_offset=FIG5_ANGLES[0], theta_max=FIG5_ANGLES[1])
    base.check_joints(params.n_joints, params.joint_limit)
    per_model = []
    for m in entries:
        sweep = Sweep(
            {"period": P, "duty": D},
            evaluate=ModelEvaluator(m.name, params, base, strokes, samples_per_stroke),
            metrics=list(_MAP_METRICS),
            metric_units={"speed_m_s": "m/s", "turn_per_stroke_rad": "rad"},
            units={"period": "s", "duty": "-"},
            inputs={"model": m.name, "strokes": strokes, "params": params.to_dict(), "gait": base.to_dict()},
            chunk_size=max(1, P.size * D.size // 4),
        )
        ds = sweep.run(None if store is None else Path(store) / m.name, executor=executor)
        per_model.append(ds[[*_MAP_METRICS, "reason", "message"]].expand_dims(model=[m.name]))
    out = xr.concat(per_model, dim="model")
    pairs = list(itertools.combinations(range(len(entries)), 2))
    names = [f"{entries[a].name}|{entries[b].name}" for a, b in pairs]
    sp = np.asarray(out["speed_m_s"])
    tu = np.asarray(out["turn_per_stroke_rad"])
    shape = (len(pairs), P.size, D.size)
    sd = np.array([relative_difference(sp[a], sp[b], SPEED_FLOOR) for a, b in pairs]).reshape(shape)
    td = np.array([relative_difference(tu[a], tu[b], TURN_FLOOR) for a, b in pairs]).reshape(shape)
    out = out.assign_coords(pair=names)
    out["speed_difference"] = (("pair", "period", "duty"), sd)
    out["turn_difference"] = (("pair", "period", "duty"), td)
    out["speed_difference"].attrs["units"] = "-"
    out["turn_difference"].attrs["units"] = "-"
    out.attrs.update({"strokes": strokes, "speed_floor_m_s": SPEED_FLOOR, "turn_floor_rad": TURN_FLOOR})
    return out


def disagreement_figure(ds: Any, quantity: str = "speed") -> Any:
    """The heat maps of the disagreement, one per model pair (a matplotlib figure, no pyplot).

    Parameters
    ----------
    ds:
        A :func:`disagreement_map` dataset.
    quantity:
        ``"speed"`` or ``"turn"``.
    """
    if quantity not in ("speed", "turn"):
        raise ParameterError(f"quantity = {quantity!r} must be 'speed' or 'turn'")
    var = ds[f"{quantity}_difference"]
    pairs = [str(p) for p in var["pair"].values]
    k = max(1, len(pairs))
    cols = min(3, k)
    rows = -(-k // cols)
    fig, axes = subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), squeeze=False)
    for i, (ax, pair) in enumerate(zip(axes.ravel(), pairs)):
        v = var.values[i]
        top = float(np.nanmax(v)) if np.any(np.isfinite(v)) else 1.0
        im = ax.pcolormesh(ds["duty"].values, ds["period"].values, v, vmin=0.0, vmax=max(1.0, top), shading="nearest")
        ax.set_title(pair.replace("|", " vs "))
        ax.set_xlabel("duty [-]")
        ax.set_ylabel("period [s]")
        fig.colorbar(im, ax=ax, label=f"relative {quantity} difference [-]")
    for ax in axes.ravel()[len(pairs) :]:
        ax.axis("off")
    return fig


def plot_disagreement(ds: Any, path: str | Path, quantity: str = "speed") -> None:
    """Heat maps of the disagreement, one per model pair, into one figure file.

    Parameters
    ----------
    ds:
        A :func:`disagreement_map` dataset.
    path:
        The figure file (``.png``, ``.pdf``, ``.svg``).
    quantity:
        ``"speed"`` or ``"turn"``.
    """
    save_figure(disagreement_figure(ds, quantity), path)
