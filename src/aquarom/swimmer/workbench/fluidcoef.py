"""Fit the MuJoCo swimmer's ``fluidcoef`` to a pool recording, through the workbench's stroke comparison.

:func:`fit_fluidcoef_to_recording` cuts the recording into strokes by the gait clock
(:func:`~aquarom.swimmer.workbench.mocap.segment_strokes`, the cut of
:func:`~aquarom.swimmer.workbench.compare.compare_recording`), simulates the same gait in the MuJoCo
model (:mod:`aquarom.swimmer.mujoco_model`) for as many strokes from rest, cuts the model's middle-link
pose the same way, and fits the coefficients (scipy least squares) so the mean strokes match: forward
and lateral displacement (scaled by 1 cm) and yaw (by 0.01 rad) on the phase grid.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ...errors import ParameterError
from ..gaits import Gait, as_gait
from ..mujoco_fit import FluidFit, check_fitted, least_squares_fluid
from ..mujoco_model import FLUIDCOEF_NAMES, MujocoFluid, _check_params, pin_axes, simulate_mujoco
from ..params import TRIDENT, SwimmerParams
from .compare import pose_of
from .mocap import Recording, segment_strokes

__all__ = ["fit_fluidcoef_to_recording"]


def fit_fluidcoef_to_recording(
    rec: Recording,
    gait: Gait | str,
    params: SwimmerParams = TRIDENT,
    *,
    fluid: MujocoFluid | None = None,
    fit: Sequence[str] = FLUIDCOEF_NAMES,
    t0: float | None = None,
    phase_points: int = 51,
    upper: float = 20.0,
    max_nfev: int = 60,
) -> FluidFit:
    """Fit the MuJoCo model's ``fluidcoef`` to a recording of ``gait`` (see the module docstring).

    Parameters
    ----------
    rec:
        The recording (as loaded; it is cleaned, resampled at its nominal rate, here).
    gait:
        The gait that was run (a preset name or a gait).
    params:
        The swimmer.
    fluid:
        The start and the fixed fields (default :meth:`MujocoFluid.from_params` with the Kutta lift 1).
    fit:
        Which coefficients to fit.
    t0:
        When the gait clock started in the recording [s] (default its first sample).
    phase_points:
        Samples per stroke on the phase grid [-].
    upper:
        Upper bound of every coefficient [-].
    max_nfev:
        Most least-squares evaluations [-].
    """
    if not isinstance(rec, Recording):
        raise ParameterError(f"rec must be a Recording, got {type(rec).__name__}")
    params = _check_params(params)
    names = check_fitted(fit)
    if not (math.isfinite(upper) and upper > 0):
        raise ParameterError(f"upper = {upper!r} must be a finite number > 0")
    base = pin_axes(params, fluid if fluid is not None else MujocoFluid.from_params(params, kutta=1.0))
    return _fit_recording(params, rec, as_gait(gait), base, names, upper, max_nfev, t0, phase_points)


def _stroke_profiles(rec: Any, period: float, t0: float | None, n: int | None, pp: int) -> Any:
    return segment_strokes(rec, period, t0=t0, n_strokes=n, phase_points=pp, axis=0.0)


def _fit_recording(
    params: SwimmerParams,
    rec: Any,
    gait: Gait,
    base: MujocoFluid,
    names: tuple[str, ...],
    upper: float,
    max_nfev: int,
    t0: float | None,
    pp: int,
) -> FluidFit:
    clean = rec.resample(None)
    robot = _stroke_profiles(clean, gait.period, t0, None, pp)
    n = int(robot.index.max()) + 1
    goal = np.concatenate([robot.mean("forward"), robot.mean("lateral"), robot.mean("yaw")])
    scale = np.concatenate([np.full(pp, 0.01), np.full(pp, 0.01), np.full(pp, 0.01)])

    def profiles(fl: MujocoFluid) -> np.ndarray:
        res = simulate_mujoco(params, gait, fluid=fl, strokes=n)
        res.raise_for_status()
        mdl = _stroke_profiles(pose_of(res), gait.period, 0.0, n, pp).select(robot.index)
        return np.concatenate([mdl.mean("forward"), mdl.mean("lateral"), mdl.mean("yaw")])

    def residual(fl: MujocoFluid) -> np.ndarray:
        try:
            return (profiles(fl) - goal) / scale
        except Exception:
            return np.full(goal.size, 1e3)

    fl, cost, c0, nfev = least_squares_fluid(residual, base, names, upper, max_nfev)
    info = {"target": f"recording {rec.source}".strip(), "gaits": [gait.describe_gait()], "strokes": n}
    return FluidFit(fl, names, goal, profiles(fl), cost, c0, nfev, info)
