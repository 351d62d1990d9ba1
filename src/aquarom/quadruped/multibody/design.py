"""Gait and actuator design on the multibody model: the batch evaluator of sweeps and optimisations.

The multibody quadruped as the second client (after the swimmer's workbench) of the shared
:mod:`aquarom.sweeps` and :mod:`aquarom.optimize` machinery: :class:`GaitDesign` is a picklable
*batch evaluator* ``evaluate(points) -> BatchResult`` (see :mod:`aquarom.optimize.evaluator`) over
the design variables of :data:`VARIABLES`:

* ``stride`` [m] -- the fore-aft sweep of a stance foot relative to its hip;
* ``lift`` [m] -- the swing height above the stance line;
* ``duty`` [-] -- the stance fraction of the cycle;
* ``speed`` [m/s] -- the commanded body speed; the gait period follows by no-slip kinematics,
  ``T = stride / (duty speed)`` (a stance foot moves back at the body's speed);
* ``gait`` and ``soil`` [-] -- indices into the evaluator's ``gaits`` (names of
  :data:`aquarom.quadruped.gait.GAITS`: walk, trot, pace, bound, pronk) and ``soils`` (soil presets);
* ``phase_lf``, ``phase_rf``, ``phase_lh``, ``phase_rh`` [cycle] -- explicit leg phase offsets
  (replacing the gait type's).

The gait is :class:`DesignGait`: a straight stance line traversed at constant speed (so that all stance
feet agree with one body speed) and a swing back along a cubic Hermite curve in x that meets the stance
velocity at lift-off and touch-down, lifted by ``lift sin^2(pi s)``: the setpoints are C1 (no rate
step for the servos' damping term). Each point is one :func:`~.sim.simulate` run with the default fast
fused loop: ``settle_time`` standing (0.5 s), an amplitude ramp of one gait period, then ``cycles``
whole gait periods (default 2) over which every metric is measured (the window: at the default point,
walk on firm mud at 0.05 m/s, 2 against 4 cycles changes the walking speed by 1%, the peak joint torque and
speed by under 0.5%).

Metrics per point (:data:`METRICS`, units in :data:`METRIC_UNITS`): the achieved body speed, per joint
and over the joints the peak and RMS torque and speed and the peak power, the cost of transport
(``sum_j |tau_j omega_j|`` integrated over the window, over the dry weight ``m g`` times the distance
walked; infinite when the robot did not advance), the maximum penetration, the bearing limit ratio and
margin (eq. 7, ``1 - peak load / F_limit``), the loop-closure error, and the actuator numbers: the
smallest rated power of a rated-point motor (:mod:`aquarom.quadruped.actuator`) behind an ideal ratio,
``P = T_peak omega_peak / eta``, the design point's load on the evaluator's motor and gearbox
(default the paper's 10 W BlueRobotics motor behind 6^3), and ``design_cost_w``, the power penalised
by a speed shortfall (what :func:`aquarom.optimize.optimize` minimises). A failed run carries its
:class:`~aquarom.results.Reason` (``fell_over``, ``constraint_violated``, ``blow_up``,
``left_workspace``; ``bearing_limit`` with ``bearing="fail"``) and NaN metrics, never a number.

A point's warnings (the soil's bearing limit, a step above the accuracy band) are raised in whatever
process ran it; the evaluator records them and returns them in its result's ``info["warnings"]``
(``{"index", "point", "category", "message"}`` each) and warns them again in its caller, once per
warning category and evaluator (the first point, and how many of that call's points warned), unless the
evaluator itself runs in a worker process (a sweep's chunk), where a warning would only reach the
worker's stderr: there the result's ``info["warnings"]`` is all, and the sweep engine keeps it, one text per
point, through its chunk store, a resume and the dataset's ``warnings`` variable (:mod:`aquarom.sweeps`).

Everything here imports from the library alone, so a pickled evaluator runs in a process pool's
worker or on a Dask worker.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...errors import ParameterError, recorded_warnings, warn_once_per_category
from ...params import preset_key
from ...results import BatchResult, Reason
from ..actuator import MOTOR_PRESETS, PAPER_GEARBOX, GearboxParams, MotorParams
from ..fivebar import home_pose
from ..gait import GAITS
from ..soil import SOIL_PRESETS
from .batch import _reemit
from .params import JOINT_NAMES, LEG_NAMES, RobotParams, StepOptions
from .results import QuadrupedResult, RunTooShortError
from .sim import MODEL_ID, simulate

__all__ = [
    "DesignGait",
    "GaitDesign",
    "Variable",
    "VARIABLES",
    "METRICS",
    "METRIC_UNITS",
    "DEFAULT_POINT",
    "check_value",
    "design_metrics",
    "metric_unit",
    "SEARCH_BOUNDS",
    "smallest_motor_search",
]


@dataclass(frozen=True)
class Variable:
    """A design variable: its unit, valid range and meaning.

    Attributes
    ----------
    name: the name in points, ``--vary`` and ``--param``.
    unit: its SI unit.
    lo, hi: the valid range [SI unit of the variable]; ``lo_open``/``hi_open``: whether an end is excluded.
    doc: what it is.
    categorical: an index into the evaluator's ``gaits`` or ``soils``.
    """

    name: str
    unit: str
    lo: float
    hi: float
    doc: str
    lo_open: bool = False
    hi_open: bool = False
    categorical: bool = False

    def check(self, value: float) -> float:
        """``value`` [SI unit of the variable] as a float, or a :class:`ParameterError` naming it and the range."""
        v = float(value)
        lo_ok = v > self.lo if self.lo_open else v >= self.lo
        hi_ok = v < self.hi if self.hi_open else v <= self.hi
        if not (math.isfinite(v) and lo_ok and hi_ok):
            rng = f"{'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'}"
            raise ParameterError(
                f"{self.name} = {v:g} {self.unit} is not valid: must be a finite number in {rng} {self.unit} ({self.doc})"
            )
        return v


#: the design variables, by name
VARIABLES: dict[str, Variable] = {
    v.name: v
    for v in (
        Variable("stride", "m", 0.0, 0.5, "fore-aft sweep of a stance foot relative to its hip", lo_open=True),
        Variable("lift", "m", 0.0, 0.3, "swing height of the foot above the stance line"),
        Variable("duty", "-", 0.0, 1.0, "stance fraction of the gait cycle", lo_open=True, hi_open=True),
        Variable("speed", "m/s", 0.0, 1.0, "commanded body speed (gait period = stride / (duty speed))", lo_open=True),
        Variable("gait", "-", 0, 99, "index into the evaluator's gait types", categorical=True),
        Variable("soil", "-", 0, 99, "index into the evaluator's soil presets", categorical=True),
        *(
            Variable(f"phase_{leg.lower()}", "cycle", 0.0, 1.0, f"phase offset of leg {leg}", hi_open=True)
            for leg in LEG_NAMES
        ),
    )
}

#: the point the evaluator runs where a variable is not given (``gait`` and ``soil`` by name)
DEFAULT_POINT: dict[str, Any] = {
    "stride": 0.08,
    "lift": 0.02,
    "duty": 0.75,
    "speed": 0.05,
    "gait": "walk",
    "soil": "firm-mud",
}

_PER_JOINT = (
    ("peak_torque_n_m", "N m"),
    ("rms_torque_n_m", "N m"),
    ("peak_speed_rad_s", "rad/s"),
    ("rms_speed_rad_s", "rad/s"),
)

#: ``{metric: unit}`` of every metric, in the evaluator's order
METRIC_UNITS: dict[str, str] = {
    "speed_m_s": "m/s",
    "commanded_speed_m_s": "m/s",
    "period_s": "s",
    "peak_torque_n_m": "N m",
    "rms_torque_n_m": "N m",
    "peak_speed_rad_s": "rad/s",
    "rms_speed_rad_s": "rad/s",
    "peak_power_w": "W",
    **{f"{j}_{k}": u for j in JOINT_NAMES for k, u in _PER_JOINT},
    "cost_of_transport": "-",
    "max_penetration_m": "m",
    "bearing_ratio": "-",
    "bearing_margin": "-",
    "max_closure_error_m": "m",
    "motor_power_w": "W",
    "motor_torque_ratio": "-",
    "motor_speed_ratio": "-",
    "motor_load": "-",
    "fits_motor": "-",
    "design_cost_w": "W",
}

#: the metric names (stable keys)
METRICS: tuple[str, ...] = tuple(METRIC_UNITS)


def metric_unit(name: str) -> str:
    """The unit of a design metric (``"-"`` for an unknown name)."""
    return METRIC_UNITS.get(name, "-")


def check_value(name: str, value: float) -> float:
    """Check one design variable's value [SI unit of the variable] (:data:`VARIABLES`); returns it as a float."""
    if name not in VARIABLES:
        raise ParameterError(f"{name!r} is not a design variable; variables: {', '.join(VARIABLES)}")
    return VARIABLES[name].check(value)


# -- the gait ------------------------------------------------------------------------------------------
def _default_centre() -> tuple[float, float]:
    from ..fivebar import PAPER_LEG

    h = home_pose(PAPER_LEG)
    return float(h[0]), float(h[1]) + 0.01


@dataclass(frozen=True)
class DesignGait:
    """Foot trajectories with a stance line at constant speed and a smooth lifted swing (duty factor free).

    Each leg ``L`` at phase ``phi = ((t / T) - offset_L) mod 1``: in stance (``phi < duty``) the foot moves
    from ``+stride/2`` to ``-stride/2`` about ``centre_x`` at the constant hip-relative speed
    ``stride / (duty T)``, at height ``centre_y``; in swing (``s = (phi - duty) / (1 - duty)``) x follows
    the cubic Hermite curve from ``-stride/2`` to ``+stride/2`` with the stance velocity at both ends and y
    rises by ``lift sin^2(pi s)``. ``scale`` (the simulation's amplitude ramp) multiplies the deviations.

    Attributes
    ----------
    stride: fore-aft sweep of a stance foot [m].
    lift: swing height [m].
    duty: stance fraction [-].
    period: gait cycle T [s].
    offsets: phase offsets of LF, RF, LH, RH [cycle].
    centre_x, centre_y: middle of the stance line in the leg frame [m] (default: the paper leg's home
        stance point, 10 mm higher).
    name: label for reports.
    """

    stride: float = 0.08
    lift: float = 0.02
    duty: float = 0.75
    period: float = 1.2
    offsets: tuple[float, float, float, float] = (0.25, 0.75, 0.0, 0.5)
    centre_x: float = field(default_factory=lambda: _default_centre()[0])
    centre_y: float = field(default_factory=lambda: _default_centre()[1])
    name: str = "design"

    def __post_init__(self) -> None:
        check_value("stride", self.stride)
        check_value("lift", self.lift)
        check_value("duty", self.duty)
        if not (math.isfinite(self.period) and self.period > 0):
            raise ParameterError(f"period = {self.period!r} s is not valid: must be a finite number > 0")
        offs = tuple(float(x) for x in self.offsets)
        if len(offs) != 4:
            raise ParameterError(f"offsets = {self.offsets!r} must be 4 phase offsets (LF, RF, LH, RH) [cycle]")
        for leg, x in zip(LEG_NAMES, offs):
            check_value(f"phase_{leg.lower()}", x)
        object.__setattr__(self, "offsets", offs)
        for k in ("centre_x", "centre_y"):
            if not math.isfinite(getattr(self, k)):
                raise ParameterError(f"{k} = {getattr(self, k)!r} m must be finite")

    @classmethod
    def for_speed(
        cls, speed: float, *, stride: float, duty: float, lift: float, gait: str = "walk", **kw: Any
    ) -> DesignGait:
        """The gait with period ``stride / (duty speed)`` and ``gait``'s phase offsets.

        Parameters
        ----------
        speed:
            Commanded body speed [m/s].
        stride:
            Stance sweep [m].
        duty:
            Stance fraction [-].
        lift:
            Swing height [m].
        gait:
            Gait type, a name of :data:`aquarom.quadruped.gait.GAITS` (its phase offsets).
        kw:
            More fields (``offsets`` overrides the gait type's, ``centre_x``, ``centre_y``, ``name``).
        """
        speed = check_value("speed", speed)
        stride, duty = check_value("stride", stride), check_value("duty", duty)
        off = GAITS[gait].as_dict()
        kw.setdefault("offsets", tuple(off[L] for L in LEG_NAMES))
        kw.setdefault("name", gait)
        return cls(stride=stride, lift=lift, duty=duty, period=stride / (duty * speed), **kw)

    @property
    def speed(self) -> float:
        """The no-slip body speed stride / (duty T) [m/s]."""
        return self.stride / (self.duty * self.period)

    def foot_positions(self, t: Any, scale: Any = 1.0) -> np.ndarray:
        """Foot targets [m], shape ``(n, 4, 2)``; ``scale`` [-] (scalar or ``(n,)``) multiplies the deviations."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s_amp = np.broadcast_to(np.asarray(scale, dtype=float), t.shape)[:, None]
        phi = np.mod(t[:, None] / self.period - np.asarray(self.offsets)[None, :], 1.0)
        L, b = self.stride, self.duty
        stance = phi < b
        u = phi / b
        s = np.clip((phi - b) / (1.0 - b), 0.0, 1.0)
        m = -L * (1.0 - b) / b  # the stance velocity in the swing's parameter s
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        dx_swing = -0.5 * L * h00 + m * h10 + 0.5 * L * h01 + m * h11
        dx = np.where(stance, 0.5 * L - L * u, dx_swing)
        dy = np.where(stance, 0.0, self.lift * np.sin(np.pi * s) ** 2)
        return np.stack([self.centre_x + s_amp * dx, self.centre_y + s_amp * dy], axis=-1)

    def stance_point(self) -> np.ndarray:
        """The middle of the stance line [m]: the pose the model is assembled in."""
        return np.array([self.centre_x, self.centre_y])

    def to_dict(self) -> dict[str, Any]:
        """The gait as JSON-ready data (SI)."""
        return {
            "kind": "design",
            "name": self.name,
            "stride": self.stride,
            "lift": self.lift,
            "duty": self.duty,
            "period": self.period,
            "speed": self.speed,
            "offsets": list(self.offsets),
            "centre": [self.centre_x, self.centre_y],
        }


# -- metrics of one run -----------------------------------------------------------------------------------
def design_metrics(
    result: QuadrupedResult,
    *,
    motor: MotorParams | None = None,
    gearbox: GearboxParams = PAPER_GEARBOX,
    target_speed: float | None = None,
    speed_tol: float = 0.05,
    penalty: float = 10.0,
) -> dict[str, float]:
    """The design metrics (:data:`METRICS`) of a successful run, over its last whole gait cycles.

    Parameters
    ----------
    result:
        A successful :class:`~.results.QuadrupedResult` with at least one gait cycle after the ramp.
    motor:
        The motor the design point is checked against (default the paper's, ``bluerobotics-table4``).
    gearbox:
        Its gearbox (default the paper's 6^3, efficiency 1).
    target_speed:
        The speed the design must reach [m/s] (default the commanded speed).
    speed_tol:
        Allowed shortfall before the penalty starts [-].
    penalty:
        ``design_cost_w = motor_power_w (1 + penalty * shortfall)`` [-], shortfall = ``max(0, 1 - tol - v/target)``.
    """
    motor = motor or MOTOR_PRESETS["bluerobotics-table4"]
    env = result.envelope()
    w = result.walking_window()
    t = result.t[w]
    tau = result.joint_array("torque")[w]
    om = result.joint_array("rate")[w]
    x = result["x"][w]
    v = float((x[-1] - x[0]) / (t[-1] - t[0]))
    gait = result.info.get("gait", {})
    commanded = float(gait.get("speed", math.nan)) if isinstance(gait, dict) else math.nan
    out: dict[str, float] = {
        "speed_m_s": v,
        "commanded_speed_m_s": commanded,
        "period_s": float(result.info["gait_period"]),
    }
    d = env.design()
    out["peak_torque_n_m"] = float(d["torque_n_m"])
    out["rms_torque_n_m"] = float(d["rms_torque_n_m"])
    out["peak_speed_rad_s"] = float(d["speed_rad_s"])
    out["rms_speed_rad_s"] = max(float(j["rms_speed_rad_s"]) for j in env.joints.values())
    out["peak_power_w"] = float(d["power_w"])
    for j in JOINT_NAMES:
        for k, _ in _PER_JOINT:
            out[f"{j}_{k}"] = float(env.joints[j][k])
    power = np.abs(tau * om).sum(axis=1)
    energy = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t)))
    dist = float(x[-1] - x[0])
    weight = result.params.weight() if isinstance(result.params, RobotParams) else math.nan
    out["cost_of_transport"] = energy / (weight * dist) if dist > 0 else math.inf
    out["max_penetration_m"] = result.max_penetration()
    b = result.bearing()
    out["bearing_ratio"] = float(b["ratio_max"])
    out["bearing_margin"] = 1.0 - float(b["ratio_max"])
    out["max_closure_error_m"] = result.max_closure_error()
    eta = gearbox.efficiency
    out["motor_power_w"] = out["peak_torque_n_m"] * out["peak_speed_rad_s"] / eta
    w_out = motor.rated_speed / gearbox.ratio
    t_out = eta * motor.rated_power / w_out
    out["motor_torque_ratio"] = out["peak_torque_n_m"] / t_out
    out["motor_speed_ratio"] = out["peak_speed_rad_s"] / w_out
    out["motor_load"] = max(out["motor_torque_ratio"], out["motor_speed_ratio"])
    out["fits_motor"] = 1.0 if out["motor_load"] <= 1.0 else 0.0
    target = commanded if target_speed is None else float(target_speed)
    shortfall = max(0.0, 1.0 - speed_tol - v / target) if target > 0 else 0.0
    out["design_cost_w"] = out["motor_power_w"] * (1.0 + penalty * shortfall)
    return out


def _nan_metrics() -> dict[str, float]:
    return {k: math.nan for k in METRICS}


_Outcome = tuple[dict[str, float], int, str, list[dict[str, str]]]


def _evaluate_one(job: tuple[dict[str, Any], dict[str, Any]]) -> _Outcome:
    """One point in a worker: ``(simulate kwargs, metric settings)`` -> ``(metrics, reason code, message, warnings)``.

    The run's warnings (the bearing limit, a step above the accuracy band) are recorded, not raised
    where nobody sees them (:func:`aquarom.errors.recorded_warnings`: per thread, so the chunks of a
    ``threads`` executor keep their own); the evaluator warns them in its caller.
    """
    kwargs, settings = job
    bearing = settings.pop("bearing", "report")
    res, caught = recorded_warnings(simulate, **kwargs)
    if not res.ok:
        r = res.reason if isinstance(res.reason, Reason) else Reason.MODEL_ERROR
        return _nan_metrics(), int(r), res.message or r.describe("simulation failed"), caught
    assert isinstance(res, QuadrupedResult)
    try:
        m = design_metrics(res, **settings)
    except RunTooShortError as exc:
        return _nan_metrics(), int(Reason.TOO_SHORT), str(exc), caught
    if bearing == "fail" and m["bearing_ratio"] > 1.0:
        b = res.bearing()
        msg = Reason.BEARING_LIMIT.describe(
            f"foot {b['foot']}'s load peaks at {b['peak_load_n'][b['foot']]:.4g} N, {b['ratio_max']:.2f} x the bearing "
            f"limit F_limit = {b['bearing_limit_n']:.4g} N of soil {b['soil']!r} (eq. 7)"
        )
        return _nan_metrics(), int(Reason.BEARING_LIMIT), msg, caught
    return m, int(Reason.SUCCESS), "", caught


def _reemit_points(
    records: list[dict[str, Any]], n: int, names: Mapping[str, tuple[str, ...]], warned: set[str]
) -> None:
    """Warn the points' recorded warnings in the caller: once per category, with the first point and a count.

    ``names`` maps ``gait``/``soil`` to the names their indices pick (shown instead of the index); a
    category in ``warned`` (already warned by this evaluator) is not warned again, and is added.
    """

    def text(category: str, recs: list[Any]) -> str:
        first = recs[0]
        point = ", ".join(f"{k}={names[k][int(v)]}" if k in names else f"{k}={v:g}" for k, v in first["point"].items())
        points = sorted({r["index"] for r in recs})
        more = (
            f" ({len(points)} of {n} points warned: {category.rpartition('.')[2]}; this evaluator warns it once, "
            "every point's warnings are in its result's info['warnings'])"
        )
        return f"design point {first['index']} ({point}){more}: {first['message']}"

    warn_once_per_category(records, warned, text, stacklevel=3)


# -- the batch evaluator ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class GaitDesign:
    """Batch evaluator of the multibody quadruped over the design variables (picklable).

    Parameters
    ----------
    base:
        The values of the variables a point does not give (:data:`DEFAULT_POINT` filled in):
        ``stride`` [m], ``lift`` [m], ``duty`` [-], ``speed`` [m/s], ``gait`` and ``soil`` by name, and
        optionally ``phase_lf`` ... [cycle].
    gaits:
        The gait types a ``gait`` index picks from (default all of :data:`aquarom.quadruped.gait.GAITS`).
    soils:
        The soil presets a ``soil`` index picks from (default all soil presets).
    params:
        The robot.
    cycles:
        Gait cycles measured after the ramp [-] (default 2).
    solver:
        The step options (default dt = 1 ms, implicit contact, 0.5 s settle).
    motor, gearbox:
        The actuator the design point is checked against (default the paper's 10 W motor behind 6^3).
    target_speed:
        The speed the design must reach [m/s] (default each point's commanded speed).
    speed_tol:
        Allowed speed shortfall before ``design_cost_w`` is penalised [-].
    bearing:
        ``"report"`` (default: the bearing ratio and margin are metrics) or ``"fail"`` (a point whose
        foot load exceeds the soil's bearing limit fails with ``bearing_limit``).
    workers:
        Worker processes per call [-] (1: in this process; a sweep's own executor parallelises chunks).

    Calling it with ``points`` (``{name: (n,) values}`` [SI unit of each variable]) returns a
    :class:`~aquarom.results.BatchResult` of :data:`METRICS`, a :class:`~aquarom.results.Reason` per point.
    """

    base: Mapping[str, Any] = field(default_factory=dict)
    gaits: tuple[str, ...] = field(default_factory=lambda: tuple(GAITS.names()))
    soils: tuple[str, ...] = field(default_factory=lambda: tuple(SOIL_PRESETS.names()))
    params: RobotParams = field(default_factory=RobotParams)
    cycles: int = 2
    solver: StepOptions = field(default_factory=StepOptions)
    motor: MotorParams = field(default_factory=lambda: MOTOR_PRESETS["bluerobotics-table4"])
    gearbox: GearboxParams = PAPER_GEARBOX
    target_speed: float | None = None
    speed_tol: float = 0.05
    bearing: str = "report"
    workers: int = 1
    #: warning categories already warned in this process (each once per evaluator: an optimisation
    #: calls it once per point; every warning stays in each result's ``info["warnings"]``)
    _warned: set[str] = field(default_factory=set, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        base = {**DEFAULT_POINT, **dict(self.base)}
        unknown = [k for k in base if k not in VARIABLES]
        if unknown:
            raise ParameterError(f"base: {unknown[0]!r} is not a design variable; variables: {', '.join(VARIABLES)}")
        for g in self.gaits:
            GAITS[g]  # an unknown gait type: ParameterError naming the known ones
        for s in self.soils:
            SOIL_PRESETS[s]
        object.__setattr__(self, "gaits", tuple(preset_key(g) for g in self.gaits))
        object.__setattr__(self, "soils", tuple(preset_key(s) for s in self.soils))
        for k in ("gait", "soil"):
            if isinstance(base[k], str):
                (GAITS if k == "gait" else SOIL_PRESETS)[base[k]]
                base[k] = preset_key(base[k])
            else:
                base[k] = self._name(k, base[k])
        for k, v in base.items():
            if k not in ("gait", "soil"):
                base[k] = check_value(k, v)
        object.__setattr__(self, "base", base)
        if isinstance(self.cycles, bool) or not isinstance(self.cycles, int) or self.cycles < 1:
            raise ParameterError(f"cycles = {self.cycles!r} is not valid: must be a whole number >= 1")
        if self.bearing not in ("report", "fail"):
            raise ParameterError(f"bearing = {self.bearing!r} is not valid: must be 'report' or 'fail'")
        if self.target_speed is not None:
            check_value("speed", self.target_speed)
        if not (math.isfinite(self.speed_tol) and 0 <= self.speed_tol < 1):
            raise ParameterError(f"speed_tol = {self.speed_tol!r} is not valid: must be in [0, 1)")
        if isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1:
            raise ParameterError(f"workers = {self.workers!r} is not valid: must be a whole number >= 1")

    def _name(self, kind: str, index: Any) -> str:
        names = self.gaits if kind == "gait" else self.soils
        v = float(index)
        if not (math.isfinite(v) and v.is_integer() and 0 <= v < len(names)):
            raise ParameterError(
                f"{kind} = {index!r} is not valid: must be an index 0..{len(names) - 1} into {', '.join(names)}"
            )
        return names[int(v)]

    @property
    def metrics(self) -> tuple[str, ...]:
        """The metric names this evaluator returns."""
        return METRICS

    def describe(self) -> dict[str, Any]:
        """What defines the numbers (a sweep's ``inputs``): model, base point, the categories, robot, step, actuator."""
        return {
            "model": MODEL_ID,
            "evaluator": "aquarom.quadruped.multibody.design.GaitDesign",
            "base": dict(self.base),
            "gaits": list(self.gaits),
            "soils": list(self.soils),
            "params": self.params.to_dict(),
            "cycles": int(self.cycles),
            "solver": self.solver.describe_solver(),
            "motor": self.motor.to_dict(),
            "gearbox": self.gearbox.to_dict(),
            "target_speed": self.target_speed,
            "speed_tol": self.speed_tol,
            "bearing": self.bearing,
        }

    def point_values(self, point: Mapping[str, Any]) -> dict[str, Any]:
        """The full, checked set of variables of one point (``gait``/``soil`` as names)."""
        vals = dict(self.base)
        for k, v in point.items():
            if k not in VARIABLES:
                raise ParameterError(f"{k!r} is not a design variable; variables: {', '.join(VARIABLES)}")
            vals[k] = self._name(k, v) if k in ("gait", "soil") else check_value(k, v)
        return vals

    def gait_of(self, point: Mapping[str, Any]) -> DesignGait:
        """The :class:`DesignGait` of one point (values in SI, ``gait``/``soil`` as indices or names)."""
        vals = self.point_values({k: v for k, v in point.items() if not isinstance(v, str)})
        for k in ("gait", "soil"):
            if isinstance(point.get(k), str):
                vals[k] = point[k]
        kw: dict[str, Any] = {}
        phases = [f"phase_{leg.lower()}" for leg in LEG_NAMES]
        if any(p in vals for p in phases):
            off = GAITS[vals["gait"]].as_dict()
            kw["offsets"] = tuple(float(vals.get(p, off[leg])) for p, leg in zip(phases, LEG_NAMES))
        return DesignGait.for_speed(
            vals["speed"], stride=vals["stride"], duty=vals["duty"], lift=vals["lift"], gait=vals["gait"], **kw
        )

    def run_kwargs(self, point: Mapping[str, Any]) -> dict[str, Any]:
        """The :func:`~.sim.simulate` keyword arguments of one point (what a single run of it is)."""
        vals = self.point_values({k: v for k, v in point.items() if not isinstance(v, str)})
        soil = point["soil"] if isinstance(point.get("soil"), str) else vals["soil"]
        return {
            "params": self.params,
            "gait": self.gait_of(point),
            "soil": soil,
            "cycles": int(self.cycles),
            "solver": self.solver,
        }

    def settings(self) -> dict[str, Any]:
        """The keywords of :func:`design_metrics` this evaluator uses."""
        return {
            "motor": self.motor,
            "gearbox": self.gearbox,
            "target_speed": self.target_speed,
            "speed_tol": self.speed_tol,
        }

    def __call__(self, points: Mapping[str, np.ndarray]) -> BatchResult:
        """Simulate every point: ``points`` maps variables to ``(n,)`` arrays [SI unit of each variable]."""
        names = list(points)
        n = len(points[names[0]]) if names else 0
        unknown = [k for k in names if k not in VARIABLES]
        if unknown:
            raise ParameterError(f"the evaluator got values for {unknown}, which are not design variables")
        metrics = {k: np.full(n, np.nan) for k in METRICS}
        reason = np.full(n, Reason.SUCCESS, np.int16)
        message = [""] * n
        jobs: list[tuple[int, tuple[dict[str, Any], dict[str, Any]]]] = []
        given: list[dict[str, float]] = []
        for i in range(n):
            point = {k: float(points[k][i]) for k in names}
            given.append(point)
            try:
                kw = self.run_kwargs(point)
            except ParameterError as exc:
                reason[i] = Reason.BAD_INPUT
                message[i] = Reason.BAD_INPUT.describe(f"invalid design point: {exc}")
                continue
            jobs.append((i, (kw, {**self.settings(), "bearing": self.bearing})))
        if self.workers > 1 and len(jobs) > 1:
            ctx = multiprocessing.get_context("forkserver")
            with cf.ProcessPoolExecutor(max_workers=min(self.workers, len(jobs)), mp_context=ctx) as pool:
                outs = list(pool.map(_evaluate_one, [j for _, j in jobs]))
        else:
            outs = [_evaluate_one(j) for _, j in jobs]
        caught: list[dict[str, Any]] = []
        for (i, _), (m, r, msg, ws) in zip(jobs, outs):
            for k in METRICS:
                metrics[k][i] = m[k]
            reason[i] = r
            message[i] = msg
            caught += [{"index": i, "point": given[i], **w} for w in ws]
        info: dict[str, Any] = {"model": MODEL_ID, "solver": self.solver.describe_solver(), "backend": "compiled"}
        if caught:
            info["warnings"] = caught
            if multiprocessing.parent_process() is None:  # in a worker process (a sweep's) nobody would see it
                _reemit_points(caught, n, {"gait": self.gaits, "soil": self.soils}, self._warned)
        return BatchResult(metrics, reason, tuple(message), metric_units=dict(METRIC_UNITS), info=info)


# -- the smallest motor for a speed, per soil -------------------------------------------------------------
#: the searched box of :func:`smallest_motor_search` [SI unit of each variable] (speed: multiples of the target)
SEARCH_BOUNDS: dict[str, tuple[float, float]] = {
    "stride": (0.04, 0.14),
    "duty": (0.5, 0.9),
    "lift": (0.005, 0.04),
    "speed": (1.0, 2.0),
}


def smallest_motor_search(
    target_speed: float = 0.2,
    *,
    soils: tuple[str, ...] | None = None,
    gaits: tuple[str, ...] = ("walk", "trot"),
    quick: bool = False,
    max_evals: int = 30,
    speed_tol: float = 0.05,
    progress: Any = None,
) -> list[dict[str, Any]]:
    """Per soil, the gait that needs the smallest motor while walking at ``target_speed``.

    The search: a coarse grid (stride 0.08 and 0.12 m, duty 0.6, lift 0.02 m, commanded speed 1.25 x
    the target, each gait type of ``gaits``; the quick mode stops here), then (full mode) Nelder-Mead on
    ``design_cost_w`` over stride, duty, lift and the commanded speed (:data:`SEARCH_BOUNDS`) from the
    grid's best point, with that point's gait type. A design *qualifies* when its achieved speed is at
    least ``(1 - speed_tol) target_speed``; among the evaluated qualifying designs the smallest
    ``motor_power_w`` wins. Every evaluation is a :class:`GaitDesign` point (2 measured cycles).

    Parameters
    ----------
    target_speed:
        The speed to reach [m/s].
    soils:
        Soil presets (default all).
    gaits:
        Gait types of the grid.
    quick:
        Grid only (a few runs per soil).
    max_evals:
        Nelder-Mead evaluations per soil [-] (full mode).
    speed_tol:
        Allowed shortfall of the achieved speed [-].
    progress:
        Called with a message per soil.

    Returns
    -------
    list of dict
        Per soil: ``soil``, ``evaluations``, ``qualified`` (bool), ``point`` (the winning variables, gait by
        name) and its ``metrics`` (or the fastest design's when none qualifies), ``fastest_m_s``.
    """
    out, caught = recorded_warnings(
        _smallest_motor_search, target_speed, soils, gaits, quick, max_evals, speed_tol, progress
    )
    by_category: dict[str, list[dict[str, str]]] = {}
    for rec in caught:
        by_category.setdefault(rec["category"], []).append(rec)
    for recs in by_category.values():  # once per category for the whole search (an evaluator per soil)
        _reemit(recs[:1], f"smallest_motor_search ({len(recs)} such warning(s) over the search; the first)")
    return out


def _smallest_motor_search(
    target_speed: float,
    soils: tuple[str, ...] | None,
    gaits: tuple[str, ...],
    quick: bool,
    max_evals: int,
    speed_tol: float,
    progress: Any,
) -> list[dict[str, Any]]:
    from ...optimize import optimize

    soils = tuple(soils or SOIL_PRESETS.names())
    out: list[dict[str, Any]] = []
    lo_v, hi_v = SEARCH_BOUNDS["speed"]
    for soil in soils:
        if progress is not None:
            progress(f"smallest motor for {target_speed:g} m/s on {soil}")
        ev = GaitDesign(
            base={"soil": soil, "lift": 0.02, "duty": 0.6},
            gaits=gaits,
            soils=(soil,),
            target_speed=target_speed,
            speed_tol=speed_tol,
        )
        st = np.array([0.08, 0.12] * len(gaits))
        gi = np.repeat(np.arange(len(gaits), dtype=float), 2)
        grid = {"stride": st, "gait": gi, "speed": np.full(st.size, 1.25 * target_speed)}
        res = ev(grid)
        rows: list[tuple[dict[str, Any], dict[str, float]]] = []
        n_failed = int(np.count_nonzero(~res.ok))
        for i in range(st.size):
            if res.ok[i]:
                rows.append(
                    (
                        {
                            "stride": st[i],
                            "duty": 0.6,
                            "lift": 0.02,
                            "speed": grid["speed"][i],
                            "gait": gaits[int(gi[i])],
                        },
                        {k: float(res.metrics[k][i]) for k in METRICS},
                    )
                )
        if not quick and rows:
            best_grid = min(rows, key=lambda r: r[1]["design_cost_w"])
            g = best_grid[0]["gait"]
            ev_g = GaitDesign(
                base={"soil": soil, "gait": g},
                gaits=(g,),
                soils=(soil,),
                target_speed=target_speed,
                speed_tol=speed_tol,
            )
            space = {
                k: (lo * target_speed, hi * target_speed) if k == "speed" else (lo, hi)
                for k, (lo, hi) in SEARCH_BOUNDS.items()
            }
            seen: list[Any] = []

            def recording(
                points: Mapping[str, np.ndarray], _ev: GaitDesign = ev_g, _g: str = g, _seen: list[Any] = seen
            ) -> BatchResult:
                r = _ev(points)
                for i in range(len(r)):
                    if not r.ok[i]:
                        _seen.append(None)
                    else:
                        _seen.append(
                            (
                                {**{k: float(v[i]) for k, v in points.items()}, "gait": _g},
                                {k: float(r.metrics[k][i]) for k in METRICS},
                            )
                        )
                return r

            x0 = {k: float(best_grid[0][k]) for k in SEARCH_BOUNDS}
            optimize(recording, space, "design_cost_w", direction="min", x0=x0, max_evals=max_evals, step=0.25)
            rows += [r for r in seen if r is not None]
            n_failed += sum(r is None for r in seen)
        ok = [r for r in rows if r[1]["speed_m_s"] >= (1 - speed_tol) * target_speed]
        fastest = max((r[1]["speed_m_s"] for r in rows), default=math.nan)
        if ok:
            point, m = min(ok, key=lambda r: r[1]["motor_power_w"])
        elif rows:
            point, m = max(rows, key=lambda r: r[1]["speed_m_s"])
        else:
            point, m = {}, _nan_metrics()
        out.append(
            {
                "soil": soil,
                "evaluations": len(rows) + n_failed,
                "failed": n_failed,
                "qualified": bool(ok),
                "point": {k: (v if isinstance(v, str) else float(v)) for k, v in point.items()},
                "metrics": m,
                "fastest_m_s": fastest,
            }
        )
    return out
