"""A simulated pool: rehearse the hardware-in-the-loop procedure on a model.

:class:`SimulatedPool` plays the robot in the pool of section IV-B: it "runs" a
gait for ``duration_s`` (20 s) from rest in a model and returns the net forward
displacement as a person measuring by hand would: the model's value times
``speed_factor`` (the robot was 2.2-6.5 times slower than the SC model,
sec. IV-A), plus Gaussian measurement noise of ``noise_m``. "Forward" is the
pool's axis along which the robot was placed to swim: by default the direction
the base gait travels in the model over the trial (``axis_deg`` to set it). The noise of trial
``k`` is drawn from a generator seeded with ``(seed, k)``, so a rehearsal that
is killed and resumed measures exactly what an uninterrupted one would. A trial
that cannot be run reports its :class:`~aquarom.results.Reason` (``bad_input`` for a
gait outside its valid range, the simulation's own reason when it fails), which the
trial store records with the failure.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...errors import ParameterError
from ...integrate import Dopri5
from ...results import Reason
from .compare import pose_of
from .evaluators import model_id, short_model, simulate
from .model import base_gait, base_params

__all__ = ["SimulatedPool", "forward_displacement_at", "travel_axis"]


def forward_displacement_at(result: Any, t: float, axis: float = 0.0) -> float:
    """Net displacement at time ``t`` [m] along ``axis`` [rad, CCW from the middle link's initial heading]."""
    rec = pose_of(result)
    if t > rec.t[-1] + 1e-9:
        raise ParameterError(f"the simulation ends at {rec.t[-1]:g} s, before t = {t:g} s")
    x = np.interp(t, rec.t, rec.x) - rec.x[0]
    y = np.interp(t, rec.t, rec.y) - rec.y[0]
    h = rec.yaw[0] + axis
    return float(math.cos(h) * x + math.sin(h) * y)


@functools.lru_cache(maxsize=32)
def travel_axis(params: Any, gait: Any, model: str, duration_s: float, solver: Dopri5 | None = None) -> float:
    """Direction of travel [rad, CCW from the middle link's initial heading] of ``gait`` over ``duration_s`` from rest."""
    strokes = int(math.ceil(duration_s / gait.period - 1e-9))
    res = simulate(params, gait, model=model, strokes=strokes, solver=solver)
    if getattr(res, "status", "success") != "success":
        raise ParameterError(
            f"cannot find the direction of travel: the reference gait's simulation failed ({res.message})"
        )
    rec = pose_of(res)
    x = np.interp(duration_s, rec.t, rec.x) - rec.x[0]
    y = np.interp(duration_s, rec.t, rec.y) - rec.y[0]
    return float(math.atan2(y, x) - rec.yaw[0])


@dataclass(frozen=True)
class SimulatedPool:
    """A model plus measurement noise, standing in for the robot in the pool.

    Parameters
    ----------
    params: robot/fluid parameters (default Table I).
    gait: base gait whose fields the trial parameters override (default the rowing preset).
    model: ``"sc"`` or ``"pf"`` (or ``"swimmer.sc"``, ``"swimmer.pf"``).
    duration_s: how long each trial runs from rest [s] (20 s in the paper).
    noise_m: standard deviation of the hand measurement [m].
    speed_factor: robot displacement / model displacement [-] (1: the model itself).
    seed: seed of the measurement noise.
    axis_deg: the pool's "forward" direction [deg], counter-clockwise from the middle link's
        heading at the start (the robot is placed so that it swims along the pool); default:
        the direction the base gait travels in the model (a rowing Trident swims sideways to
        its middle link, about -90 deg in the SC model).
    options: more keywords for the swimmer's ``simulate`` (``samples_per_stroke``).
    solver: the integrator's options (:class:`~aquarom.integrate.Dopri5`).
    """

    params: Any = None
    gait: Any = "rowing"
    model: str = "sc"
    duration_s: float = 20.0
    noise_m: float = 0.01
    speed_factor: float = 1.0
    seed: int = 0
    axis_deg: float | None = None
    options: Mapping[str, Any] = field(default_factory=dict)
    solver: Dopri5 = field(default_factory=Dopri5)

    def __post_init__(self) -> None:
        short_model(self.model)
        if not self.duration_s > 0:
            raise ParameterError(f"duration_s = {self.duration_s} s must be positive")
        if self.noise_m < 0:
            raise ParameterError(f"noise_m = {self.noise_m} m must be >= 0")
        if not self.speed_factor > 0:
            raise ParameterError(f"speed_factor = {self.speed_factor} must be positive")

    def run(self, trial_params: Mapping[str, float], trial: int = 0) -> dict[str, Any]:
        """Run one trial: ``{"value", "model_value", "noise", "axis_deg", "status", "reason", "message", "model"}`` (value in m).

        ``trial_params`` maps each varied parameter to its value [SI unit of the parameter]; ``trial`` is the
        trial number [-] (seeds the trial's noise with the pool's seed). A failed trial has ``value`` None, ``status`` ``"failed"`` and its :class:`~aquarom.results.Reason`
        label in ``reason`` (``bad_input`` for an invalid gait, else the simulation's).
        """
        params = self.params if self.params is not None else base_params("trident")
        ref = base_gait(self.gait)
        axis = (
            math.radians(self.axis_deg)
            if self.axis_deg is not None
            else travel_axis(params, ref, self.model, float(self.duration_s), self.solver)
        )
        try:
            gait = ref.replace(**dict(trial_params))
        except ParameterError as exc:
            return _failed(Reason.BAD_INPUT, Reason.BAD_INPUT.describe(f"invalid gait: {exc}"), self.model)
        strokes = int(math.ceil(self.duration_s / gait.period - 1e-9))
        res = simulate(params, gait, model=self.model, strokes=strokes, solver=self.solver, **dict(self.options))
        if getattr(res, "status", "success") != "success":
            why = getattr(res, "reason", None)
            return _failed(
                why if isinstance(why, Reason) else Reason.MODEL_ERROR, str(getattr(res, "message", "")), self.model
            )
        d = forward_displacement_at(res, self.duration_s, axis)
        rng = np.random.default_rng([int(self.seed), int(trial)])
        noise = float(rng.normal(0.0, self.noise_m)) if self.noise_m > 0 else 0.0
        return {
            "value": d * self.speed_factor + noise,
            "model_value": d,
            "noise": noise,
            "axis_deg": math.degrees(axis),
            "status": "success",
            "reason": Reason.SUCCESS.label,
            "message": "",
            "model": model_id(self.model),
        }


def _failed(reason: Reason, message: str, model: str) -> dict[str, Any]:
    return {
        "value": None,
        "status": "failed",
        "reason": reason.label,
        "message": message or reason.describe("the simulated trial failed"),
        "model": model_id(model),
    }
