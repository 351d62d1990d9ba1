"""The swimmer as a batch evaluator: what a sweep or an optimisation sends to its workers.

:class:`SwimEvaluator` is the picklable batch evaluator of the workbench: for each
point it builds the gait and parameter copies (``replace``, validated), groups the
points by parameter set, calls the swimmer's ``simulate_batch`` once per group, and
returns the core :class:`aquarom.results.BatchResult` (a
:class:`~aquarom.results.Reason` per point). A combination that is not a valid gait
(e.g. a sinusoid beyond the joint range) is a failed point
(:attr:`Reason.BAD_INPUT <aquarom.results.Reason.BAD_INPUT>`) with the validation
message, never skipped.

Everything here is importable from the library alone (no CLI, no test helper), so a
pickled evaluator unpickles in a fresh interpreter, a process pool's worker or a Dask
worker. The results record the model id (``"swimmer.sc"``/``"swimmer.pf"``) and the
solver options object (:class:`~aquarom.integrate.Dopri5`).

A point's warnings (anything its gait, parameter copies or run warns) are recorded, not lost in a
worker: the result's ``info["warnings"]`` holds one ``{"index", "point", "category", "message"}``
record each, which the sweep engine keeps, one text per point, through its chunk store and the
dataset's ``warnings`` variable (:mod:`aquarom.sweeps`), as for the quadruped's design evaluator.
A warning the call raises outside every point's own steps (its setup, the result's assembly) is a
record of the whole call, ``{"category", "message"}`` with no index, which the engine gives to every
point of the batch.
The evaluator warns them again in its caller, once per category (unless it runs in a worker
process, where nobody would see them). The recording is per thread
(:func:`aquarom.errors.recording_warnings`), so the chunks of a ``threads`` executor (the swimmer
sweep's default) each keep their own points' warnings.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import multiprocessing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ... import swimmer as sw
from ...contract import deprecated
from ...errors import ParameterError, recorded_warnings, recording_warnings, warn_once_per_category
from ...integrate import Dopri5
from ...params import ParamSpec
from ...results import BatchResult, Reason

__all__ = [
    "SwimEvaluator",
    "Target",
    "MODELS",
    "AXIS_METRIC",
    "model_id",
    "short_model",
    "metric_names",
    "metric_unit",
    "simulate",
    "simulate_batch",
    "batch_reasons",
]


@dataclass(frozen=True)
class Target:
    """Where a user-facing name lands.

    Attributes
    ----------
    name: the SI field name used in results (``theta_max``, ``drag_transverse``).
    where: ``"gait"`` or ``"params"``.
    given: the name as the user wrote it (``theta_max_deg``).
    scale: factor from the user's unit to SI (``pi/180`` for ``_deg``, else 1).
    unit: the SI unit.
    spec: the field's :class:`~aquarom.params.ParamSpec` (range, doc).
    """

    name: str
    where: str
    given: str
    scale: float
    unit: str
    spec: ParamSpec

    def to_si(self, values: Any) -> np.ndarray:
        """Values in the user's unit -> SI."""
        return np.asarray(values, float) * self.scale

    def check_range(self, lo: float, hi: float, what: str = "--vary") -> None:
        """Refuse values ``lo`` to ``hi`` [SI unit of the field] that are outside the field's valid range, before
        computing (``what`` names the option in the message)."""
        for v in (lo, hi):
            try:
                self.spec.check(self.where, self.name, float(v))
            except ParameterError as exc:
                shown = f"{v / self.scale:g}" + (" deg" if self.scale != 1 else "")
                raise ParameterError(f"{what} {self.given}: value {shown} is invalid ({exc})") from None


#: the swimmer's fluid models, by their short name (``model=`` of the swimmer's functions)
MODELS = ("sc", "pf")

#: the signed speed along a chosen direction (see :class:`SwimEvaluator`)
AXIS_METRIC = "speed_along_axis_m_s"

#: solver keywords the swimmer took before solver options objects (folded into ``solver=``)
_SOLVER_KEYWORDS = ("rtol", "atol", "first_step", "max_step", "max_steps", "max_abs")


def short_model(model: str) -> str:
    """``"sc"`` for ``"sc"`` or ``"swimmer.sc"`` (likewise ``pf``); anything else is a :class:`ParameterError`."""
    name = str(model).strip().lower()
    name = name.removeprefix("swimmer.")
    if name not in MODELS:
        raise ParameterError(f"model = {model!r} must be one of {', '.join(MODELS)} (or swimmer.sc, swimmer.pf)")
    return name


def model_id(model: str) -> str:
    """The model id results record: ``"swimmer.sc"`` or ``"swimmer.pf"``."""
    return f"swimmer.{short_model(model)}"


def metric_names() -> tuple[str, ...]:
    """The swimmer's metric names (stable keys of ``SwimResult.metrics``)."""
    return tuple(sw.METRICS)


def metric_unit(name: str) -> str:
    """Unit of a swimmer metric (or of :data:`AXIS_METRIC`)."""
    if name in sw.METRIC_UNITS:
        return sw.METRIC_UNITS[name]
    if name == AXIS_METRIC:
        return "m/s"
    for suffix, unit in (
        ("_m_s", "m/s"),
        ("_rad_s", "rad/s"),
        ("_n_m", "N m"),
        ("_rad", "rad"),
        ("_m", "m"),
        ("_w", "W"),
        ("_j", "J"),
        ("_s", "s"),
    ):
        if name.endswith(suffix):
            return unit
    return "-"


# -- the swimmer's functions, called with a solver options object -------------------------------
# The swimmer takes ``solver=Dopri5(...)``; a swimmer of aquarom 0.1 took the loose keywords
# (rtol=, atol=, ...) instead. Both are served, so this module runs against either.
_TAKES_SOLVER_OBJECT = "solver" in inspect.signature(sw.simulate_batch).parameters


def _solver_kwargs(solver: Dopri5) -> dict[str, Any]:
    if _TAKES_SOLVER_OBJECT:
        return {"solver": solver}
    return {k: getattr(solver, k) for k in _SOLVER_KEYWORDS}  # a swimmer of aquarom 0.1


def simulate(
    params: Any, gait: Any, *, model: str = "sc", strokes: int = 10, solver: Dopri5 | None = None, **options: Any
) -> Any:
    """``aquarom.swimmer.simulate`` with a solver options object (default :class:`~aquarom.integrate.Dopri5`)."""
    return sw.simulate(
        params, gait, model=short_model(model), strokes=int(strokes), **_solver_kwargs(solver or Dopri5()), **options
    )


def simulate_batch(
    params: Any,
    gaits: Sequence[Any],
    *,
    model: str = "sc",
    strokes: int = 10,
    threads: int | None = None,
    solver: Dopri5 | None = None,
    **options: Any,
) -> Any:
    """``aquarom.swimmer.simulate_batch`` with a solver options object (default :class:`~aquarom.integrate.Dopri5`)."""
    return sw.simulate_batch(
        params,
        list(gaits),
        model=short_model(model),
        strokes=int(strokes),
        threads=threads,
        **_solver_kwargs(solver or Dopri5()),
        **options,
    )


def batch_reasons(batch: Any) -> np.ndarray:
    """``(n,)`` int16 Reason codes of a swimmer batch: its ``reason``, else success/model_error from its ``status``."""
    reason = getattr(batch, "reason", None)
    if reason is not None:
        return np.asarray(reason).astype(np.int16)
    status = np.asarray(batch.status)  # a swimmer of aquarom 0.1: no reasons
    ok = status if status.dtype == bool else np.asarray([str(s) == "success" for s in status.reshape(-1)])
    return np.where(ok, Reason.SUCCESS, Reason.MODEL_ERROR).astype(np.int16)


def _reemit(records: list[dict[str, Any]], n: int, warned: set[str]) -> None:
    """Warn the points' records again in the caller: once per category (not in ``warned``, then added)."""

    def text(category: str, recs: list[Any]) -> str:
        first = recs[0]
        if "point" not in first:  # a record of the whole call (outside every point's own steps)
            return (
                f"swimmer batch of {n} points: {first['message']} ({category.rpartition('.')[2]}, warned by the "
                "evaluation of the whole batch; this evaluator warns it once, it is in every result's "
                "info['warnings'])"
            )
        point = ", ".join(f"{k}={v:g}" for k, v in first["point"].items())
        points = len({r["index"] for r in recs})
        return (
            f"swimmer point {point}: {first['message']} ({points} of {n} points of this batch warned: "
            f"{category.rpartition('.')[2]}; this evaluator warns it once, every point's warnings are in its "
            "result's info['warnings'])"
        )

    warn_once_per_category(records, warned, text, stacklevel=3)


class _UnpackableBatch(BatchResult):
    """A :class:`BatchResult` that still unpacks as the old ``(metrics, ok, message)`` (deprecated)."""

    def __iter__(self) -> Any:
        deprecated(
            "unpacking SwimEvaluator(...)(points) as (metrics, ok, message)",
            "the BatchResult it returns (.metrics, .ok, .reason, .message)",
        )
        return iter((self.metrics, self.ok, list(self.message)))


@dataclass(frozen=True)
class SwimEvaluator:
    """Batch evaluator of the swimmer over named gait/parameter values (picklable).

    Parameters
    ----------
    gait: the base gait (fields not swept keep its values).
    params: the base robot/fluid parameters.
    targets: one :class:`~aquarom.swimmer.workbench.model.Target` per swept name, matching the
        ``points`` keys by ``Target.name``.
    model: ``"sc"`` or ``"pf"`` (or the model ids ``"swimmer.sc"``, ``"swimmer.pf"``).
    strokes: strokes simulated from rest.
    threads: threads of the compiled batch (``None``: all cores).
    options: more keywords for ``simulate_batch`` (``samples_per_stroke``). Solver keywords
        (``rtol``, ``atol``, ...) here are deprecated: give ``solver=Dopri5(...)``.
    axis: if given [rad, CCW from the middle link's initial heading], one more metric,
        ``speed_along_axis_m_s`` = the signed mean speed along that direction
        (``(forward cos(axis) + lateral sin(axis)) / duration``): unlike ``mean_speed_m_s``
        (a magnitude) it tells swimming the intended way from swimming backwards.
    solver: the integrator's options (:class:`~aquarom.integrate.Dopri5`; default its defaults).

    Calling it returns a :class:`~aquarom.results.BatchResult` of the points (metrics ``(n,)``, a
    :class:`~aquarom.results.Reason` and a message per point, ``info["model"]`` the model id).
    Unpacking that result as the old ``(metrics, ok, message)`` still works, with a deprecation warning.
    """

    gait: Any
    params: Any
    targets: tuple[Target, ...]
    model: str = "sc"
    strokes: int = 10
    threads: int | None = None
    options: Mapping[str, Any] = field(default_factory=dict)
    axis: float | None = None
    solver: Dopri5 = field(default_factory=Dopri5)
    #: warning categories already warned again in this process (each once per evaluator; every
    #: point's warnings stay in each result's ``info["warnings"]``)
    _warned: set[str] = field(default_factory=set, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.axis is not None and not math.isfinite(self.axis):
            raise ParameterError(f"axis = {self.axis} rad must be finite")
        short_model(self.model)
        if int(self.strokes) < 1:
            raise ParameterError(f"strokes = {self.strokes} must be >= 1")
        if not isinstance(self.solver, Dopri5):
            raise ParameterError(
                f"solver = {self.solver!r} must be an aquarom.integrate.Dopri5 (the swimmer's compiled integrator)"
            )
        loose = {k: v for k, v in self.options.items() if k in _SOLVER_KEYWORDS}
        if loose:
            deprecated(
                f"SwimEvaluator(options={{{', '.join(map(repr, loose))}: ...}})", "SwimEvaluator(solver=Dopri5(...))"
            )
            object.__setattr__(self, "solver", self.solver.replace(**loose))
            object.__setattr__(self, "options", {k: v for k, v in self.options.items() if k not in loose})

    @property
    def model_id(self) -> str:
        """``"swimmer.sc"`` or ``"swimmer.pf"``."""
        return model_id(self.model)

    @property
    def metrics(self) -> tuple[str, ...]:
        """The metric names this evaluator returns."""
        return metric_names() + ((AXIS_METRIC,) if self.axis is not None else ())

    def describe(self) -> dict[str, Any]:
        """What defines the numbers (a sweep's ``inputs``): model id, strokes, gait, parameters, solver, options."""
        g = self.gait
        return {
            "model": self.model_id,
            "strokes": int(self.strokes),
            "gait_kind": getattr(g, "kind_name", type(g).__name__),
            "gait": g.to_dict() if hasattr(g, "to_dict") else str(g),
            "params": self.params.to_dict(),
            "solver": self.solver.describe_solver(),
            "options": dict(self.options),
        }

    def __call__(self, points: Mapping[str, np.ndarray]) -> BatchResult:
        """Simulate every point: ``points`` maps each target to an ``(n,)`` array of values [SI unit of the target]."""
        # One recording held across the whole call: the hook and the "always" filter stay installed between
        # the steps (not swapped in and out at each point, while other threads' chunks record too). Each
        # step records its own warnings (a nested recording keeps them); what the call warns outside every
        # step (its setup, the result's assembly) lands in ``stray``: a record of the whole call (no index).
        stray: list[dict[str, str]] = []
        try:
            with recording_warnings() as stray:
                res = self._evaluate(points)
        except BaseException:
            if stray and multiprocessing.parent_process() is None:
                _reemit(stray, len(next(iter(points.values()), ())), self._warned)
            raise
        caught = [*res.info.get("warnings", ()), *stray]
        if stray:
            res = dataclasses.replace(res, info={**res.info, "warnings": caught})
        if caught and multiprocessing.parent_process() is None:  # in a worker process nobody would see it
            _reemit(caught, len(res.reason), self._warned)
        return res

    def _evaluate(self, points: Mapping[str, np.ndarray]) -> BatchResult:
        """:meth:`__call__` without warning the recorded warnings again."""
        names = list(points)
        n = len(points[names[0]]) if names else 0
        by = {t.name: t for t in self.targets}
        unknown = [k for k in names if k not in by]
        if unknown:
            raise ParameterError(f"the evaluator got point values for {unknown}, which are not its targets")
        metrics_out = {k: np.full(n, np.nan) for k in metric_names()}
        reason = np.full(n, Reason.SUCCESS, np.int16)
        msg = [""] * n
        groups: dict[Any, list[tuple[int, Any]]] = {}
        param_objs: dict[Any, sw.SwimmerParams] = {}
        given = [{k: float(points[k][i]) for k in names} for i in range(n)]
        caught: list[dict[str, Any]] = []

        def keep(i: int, records: list[dict[str, str]]) -> None:
            caught.extend({"index": i, "point": given[i], **w} for w in records)

        for i in range(n):
            gch = {k: v for k, v in given[i].items() if by[k].where == "gait"}
            pch = {k: v for k, v in given[i].items() if by[k].where == "params"}
            try:
                with recording_warnings() as log:
                    g = self.gait.replace(**gch) if gch else self.gait
                    key = tuple(sorted(pch.items()))
                    if key not in param_objs:
                        param_objs[key] = self.params.replace(**pch) if pch else self.params
                    p = param_objs[key]
                    if hasattr(g, "check_joints"):
                        g.check_joints(p.n_joints, p.joint_limit)
            except ParameterError as exc:
                reason[i] = Reason.BAD_INPUT
                msg[i] = Reason.BAD_INPUT.describe(f"invalid parameters: {exc}")
                continue
            finally:
                keep(i, log)
            groups.setdefault(key, []).append((i, g))
        short = short_model(self.model)
        kw = {"model": short, "strokes": int(self.strokes), "threads": self.threads, "solver": self.solver}
        for key, items in groups.items():
            idx = np.asarray([i for i, _ in items])
            res, ws = recorded_warnings(
                simulate_batch, param_objs[key], [g for _, g in items], **kw, **dict(self.options)
            )
            if ws and len(items) > 1:
                # the batch warned: which of its runs did? One run at a time (the same numbers, the
                # same warnings; only for a batch that warned); a warning no single run gives is the batch's
                left = list(ws)
                for i, g in items:
                    _, own = recorded_warnings(simulate_batch, param_objs[key], [g], **kw, **dict(self.options))
                    keep(i, own)
                    left = [w for w in left if w not in own]
                for i, _ in items:
                    keep(i, left)
            elif ws:
                keep(items[0][0], ws)
            for k, v in dict(res.metrics).items():
                metrics_out.setdefault(k, np.full(n, np.nan))[idx] = np.asarray(v, float).reshape(-1)
            r = batch_reasons(res)
            reason[idx] = r
            for j, i in enumerate(idx):
                if r[j] != Reason.SUCCESS:
                    text = str(res.message[j]) if j < len(res.message) else ""
                    msg[i] = text or Reason(int(r[j])).describe("simulation failed")
        if self.axis is not None:
            c, s_ = math.cos(self.axis), math.sin(self.axis)
            with np.errstate(invalid="ignore", divide="ignore"):
                metrics_out[AXIS_METRIC] = (
                    c * metrics_out["forward_displacement_m"] + s_ * metrics_out["lateral_displacement_m"]
                ) / metrics_out["duration_s"]
        info: dict[str, Any] = {
            "model": self.model_id,
            "solver": self.solver.describe_solver(),
            "backend": "compiled",
            "strokes": int(self.strokes),
        }
        if caught:
            info["warnings"] = caught
        return _UnpackableBatch(
            metrics_out, reason, tuple(msg), metric_units={k: metric_unit(k) for k in metrics_out}, info=info
        )
