"""Pool recordings against the models, stroke by stroke (Figs. 4c, 4f, 6).

:func:`compare_recording` cleans a recording (gaps, dropouts), cuts it into
strokes by the gait clock, simulates the same gait in a model for the same
number of strokes from rest, cuts the model's middle-link pose the same way,
and compares the mean strokes channel by channel (forward and lateral
displacement, yaw) with the model/robot speed ratio.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...errors import ParameterError
from ...integrate import Dopri5
from .evaluators import model_id, simulate
from .mocap import Recording, StrokeComparison, compare_strokes, segment_strokes

__all__ = ["pose_of", "compare_recording", "model_recording"]

_X = ("x", "x_m", "x2")
_Y = ("y", "y_m", "y2")
_YAW = ("theta", "theta2", "heading", "yaw", "theta_2")


def pose_of(result: Any) -> Recording:
    """The middle link's pose ``(t, x, y, yaw)`` of a swimmer result as a :class:`Recording`."""
    if callable(getattr(result, "pose", None)):
        t, x, y, yaw = result.pose()
        return Recording(t, x, y, yaw, source=f"model {result.info.get('model', '')}".strip())
    names = tuple(getattr(result, "names", ())) or tuple(result.state_names)

    def pick(cands):
        for c in cands:
            if c in names:
                return np.asarray(result[c], float)
        raise ParameterError(
            f"the swimmer result has no middle-link pose signal among {cands}; signals: {', '.join(names)}"
        )

    return Recording(result.t, pick(_X), pick(_Y), pick(_YAW), source=f"model {result.info.get('model', '')}".strip())


def model_recording(
    params: Any, gait: Any, *, model: str = "sc", strokes: int = 10, solver: Dopri5 | None = None, **options: Any
) -> Recording:
    """Simulate ``strokes`` strokes from rest and return the middle link's pose.

    ``solver`` is the integrator's options (:class:`~aquarom.integrate.Dopri5`); ``options`` more
    keywords for the swimmer's ``simulate`` (``samples_per_stroke``).
    """
    res = simulate(params, gait, model=model, strokes=int(strokes), solver=solver, **options)
    if getattr(res, "status", "success") != "success":
        raise ParameterError(f"the {model_id(model)} simulation of this gait failed: {getattr(res, 'message', '')}")
    return pose_of(res)


def compare_recording(
    rec: Recording,
    params: Any,
    gait: Any,
    *,
    model: str = "sc",
    t0: float | None = None,
    strokes: int | None = None,
    skip: int = 0,
    max_gap_s: float = 0.1,
    rate_hz: float | None = None,
    phase_points: int = 101,
    axis: float | None = None,
    options: dict[str, Any] | None = None,
    solver: Dopri5 | None = None,
) -> StrokeComparison:
    """Compare a pool recording with a model's prediction of the same gait.

    Parameters
    ----------
    rec: the recording (as loaded; it is cleaned here).
    params, gait: the robot parameters and the gait that was run.
    model: ``"sc"`` or ``"pf"``.
    t0: when the gait clock started in the recording [s] (default its first sample).
    strokes: strokes to compare (default every complete stroke of the recording).
    skip: leave out the first ``skip`` strokes of both [-] (start-up transient).
    max_gap_s: fill gaps and dropouts up to this long [s].
    rate_hz: resampling rate (default the recording's nominal rate).
    phase_points: samples per stroke on the common phase grid [-].
    axis: forward axis [rad] CCW from the middle link's heading at each stroke's start;
        default: the model's mean direction of travel (the same axis for robot and model).
    options: more keywords for the swimmer's ``simulate`` (``samples_per_stroke``).
    solver: the integrator's options (:class:`~aquarom.integrate.Dopri5`).
    """
    if skip < 0:
        raise ParameterError(f"skip = {skip} must be >= 0")
    period = float(gait.period)
    clean = rec.resample(rate_hz, max_gap_s=max_gap_s)
    robot0 = segment_strokes(clean, period, t0=t0, n_strokes=strokes, phase_points=phase_points)
    n = int(robot0.index.max()) + 1 if robot0.n else 1
    mrec = model_recording(params, gait, model=model, strokes=n, solver=solver, **(options or {}))
    mdl0 = segment_strokes(mrec, period, t0=0.0, n_strokes=n, phase_points=phase_points)
    later = [k for k in mdl0.index if k >= skip] or list(mdl0.index)
    model_travel = mdl0.select(later).travel_direction()
    robot_travel = robot0.select([k for k in robot0.index if k >= skip] or list(robot0.index)).travel_direction()
    ax = model_travel if axis is None else float(axis)
    if not math.isfinite(ax):
        ax = 0.0
    robot = segment_strokes(clean, period, t0=t0, n_strokes=strokes, phase_points=phase_points, axis=ax)
    mdl = segment_strokes(mrec, period, t0=0.0, n_strokes=n, phase_points=phase_points, axis=ax)
    if skip:
        robot = robot.select([k for k in robot.index if k >= skip])
        mdl = mdl.select([k for k in mdl.index if k >= skip])
        if robot.n == 0:
            raise ParameterError(f"skip = {skip} leaves no stroke to compare")
    info = {
        "model": model_id(model),
        "gait": gait.describe_gait() if hasattr(gait, "describe_gait") else str(gait),
        "recording": rec.source,
        "recording_report": clean.quality.to_dict(),
        "skip": skip,
        "period_s": period,
        "axis_deg": math.degrees(ax),
        "axis_from": "the model's mean direction of travel" if axis is None else "given",
        "model_travel_direction_deg": math.degrees(model_travel),
        "robot_travel_direction_deg": math.degrees(robot_travel),
    }
    cmp = compare_strokes(robot, mdl, info)
    if not math.isfinite(cmp.speed_ratio):
        cmp.info["speed_ratio_note"] = "the robot's mean forward speed is zero: ratio undefined"
    return cmp
