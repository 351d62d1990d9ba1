"""Fitting the MuJoCo swimmer's ``fluidcoef`` to the SC model, and the missing added-mass acceleration.

:func:`fit_fluidcoef` (scipy least squares) matches the MuJoCo model of
:mod:`aquarom.swimmer.mujoco_model` to a model of :func:`aquarom.swimmer.simulate` (default the SC
model) over gait presets: forward and lateral speed, turn per stroke, RMS joint torque
(:data:`FIT_QUANTITIES`), or to a table of them. (A recording: :mod:`aquarom.swimmer.workbench.fluidcoef`.)
:func:`added_mass_effect` runs, per gait, the SC model with the MuJoCo ellipsoid's added mass, MuJoCo as is
(its added-mass acceleration not applied, MuJoCo issue #3452) and with that added mass in the bodies' inertia.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ParameterError
from .gaits import GAITS, Gait, as_gait
from .mujoco_model import (
    FLUIDCOEF_NAMES,
    MujocoFluid,
    _check_fluid,
    _check_params,
    ellipsoid_added_mass,
    pin_axes,
    simulate_mujoco,
)
from .params import TRIDENT, SwimmerParams

__all__ = [
    "FluidFit",
    "FIT_GAITS",
    "FIT_QUANTITIES",
    "SC_FIT_FLUIDCOEF",
    "fit_targets",
    "fit_fluidcoef",
    "least_squares_fluid",
    "check_fitted",
    "same_added_mass_params",
    "added_mass_effect",
]

#: ``fluidcoef`` fitted to the SC model of :data:`~aquarom.swimmer.TRIDENT` (``added_mass="fluid"``, the
#: link ellipsoid of :func:`fluid_ellipsoid`, :data:`FIT_GAITS`, 3 strokes each, 2 ms steps): the output of
#: ``fit_fluidcoef(TRIDENT, "sc", strokes=3, fluid=MujocoFluid.from_params(TRIDENT, kutta=1.0,
#: timestep=2e-3))`` (cost 160 -> 58, in 107 s on the shared machine), kept so that the report need not refit
SC_FIT_FLUIDCOEF: tuple[float, ...] = (2.565, 0.2265, 0.5334, 2.596, 0.0052)


#: the gait presets the SC fit uses by default (a sideways rower, an undulator, two turns)
FIT_GAITS: tuple[str, ...] = ("rowing", "sinusoid", "limping-turn", "z-turn")
#: the quantities each gait contributes to the SC fit, with the scale each residual is divided by
FIT_QUANTITIES: dict[str, float] = {
    "forward_speed_m_s": 0.01,
    "lateral_speed_m_s": 0.01,
    "turn_per_stroke_rad": 0.01,
    "rms_torque_n_m": 0.02,
}


def _quantities(res: Any) -> np.ndarray:
    """forward speed, lateral speed [m/s], turn per stroke [rad], RMS joint torque [N m] of a run."""
    m = res.metrics
    T = float(m["duration_s"])
    tau = np.asarray(res.outputs["joint_torque"])
    return np.array(
        [
            m["forward_displacement_m"] / T,
            m["lateral_displacement_m"] / T,
            m["heading_change_per_stroke_rad"],
            float(np.sqrt(np.mean(tau**2))),
        ]
    )


def fit_targets(
    params: SwimmerParams = TRIDENT,
    gaits: Sequence[Gait | str] = FIT_GAITS,
    *,
    strokes: int = 3,
    model: str = "sc",
    fluid: MujocoFluid | None = None,
) -> np.ndarray:
    """The fit quantities (:data:`FIT_QUANTITIES`, one row per gait) of a model over ``gaits``.

    Parameters
    ----------
    params:
        The swimmer.
    gaits:
        Gaits or preset names.
    strokes:
        Strokes per run [-], from rest.
    model:
        ``"sc"`` (or another model of :func:`~aquarom.swimmer.simulate`) or ``"mujoco"`` (then with ``fluid``).
    fluid:
        The MuJoCo fluid (``model="mujoco"`` only).
    """
    from .simulate import simulate as _simulate

    rows = []
    for g in gaits:
        if model == "mujoco":
            r = simulate_mujoco(params, g, fluid=fluid, strokes=strokes)
        else:
            r = _simulate(params, g, model=model, strokes=strokes)
        r.raise_for_status()
        rows.append(_quantities(r))
    return np.array(rows)


@dataclass(frozen=True)
class FluidFit:
    """The result of :func:`fit_fluidcoef`.

    Attributes
    ----------
    fluid:
        The fitted :class:`MujocoFluid`.
    fitted:
        Names of the coefficients that were fitted.
    target, achieved:
        What was matched and what the fitted model gives (same shape; for the SC fit one row per
        gait, columns :data:`FIT_QUANTITIES`; for a recording, the mean stroke's forward, lateral
        [m] and yaw [rad] profiles).
    cost:
        Half the sum of squared scaled residuals at the optimum [-].
    initial_cost:
        The same at the start [-].
    nfev:
        Model evaluations [-].
    info:
        What was fitted to (target kind, gaits, strokes).
    """

    fluid: MujocoFluid
    fitted: tuple[str, ...]
    target: np.ndarray
    achieved: np.ndarray
    cost: float
    initial_cost: float
    nfev: int
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def fluidcoef(self) -> tuple[float, float, float, float, float]:
        """The fitted five coefficients (MuJoCo's order) [-]."""
        return self.fluid.fluidcoef

    def to_dict(self) -> dict[str, Any]:
        """The fit as a JSON-ready dict."""
        return {
            "fluidcoef": dict(zip(FLUIDCOEF_NAMES, self.fluidcoef)),
            "fitted": list(self.fitted),
            "semi_axes_m": [self.fluid.semi_length, self.fluid.semi_width, self.fluid.semi_height],
            "added_mass": self.fluid.added_mass,
            "cost": self.cost,
            "initial_cost": self.initial_cost,
            "nfev": self.nfev,
            "target": np.asarray(self.target).tolist(),
            "achieved": np.asarray(self.achieved).tolist(),
            "info": self.info,
        }


def check_fitted(fit: Sequence[str]) -> tuple[str, ...]:
    """The names in ``fit`` as a tuple, refused unless distinct names of :data:`FLUIDCOEF_NAMES`.

    Parameters
    ----------
    fit:
        Coefficient names.
    """
    names = tuple(fit)
    bad = [n for n in names if n not in FLUIDCOEF_NAMES]
    if bad or not names or len(set(names)) != len(names):
        raise ParameterError(f"fit = {list(fit)!r} must name distinct coefficients among {', '.join(FLUIDCOEF_NAMES)}")
    return names


def least_squares_fluid(
    residual: Any, base: MujocoFluid, names: tuple[str, ...], upper: float, max_nfev: int
) -> tuple[MujocoFluid, float, float, int]:
    """Least squares (scipy, trust region in the box ``[0, upper]``) on the coefficients ``names`` of
    ``base``: returns the fitted fluid, the final and initial cost (half the sum of squared residuals
    [-]) and the evaluations [-].

    Parameters
    ----------
    residual:
        ``f(fluid) -> residual vector`` [-].
    base:
        The start and the fixed fields.
    names:
        The coefficients to fit.
    upper:
        Upper bound of every coefficient [-].
    max_nfev:
        Most evaluations [-].
    """
    from scipy.optimize import least_squares

    x0 = np.array([getattr(base, n) for n in names], dtype=float)
    x0 = np.clip(x0, 0.0, upper)

    def fluid_of(x: np.ndarray) -> MujocoFluid:
        return base.replace(**{n: float(v) for n, v in zip(names, np.clip(x, 0.0, upper))})

    r0 = residual(fluid_of(x0))
    sol = least_squares(
        lambda x: residual(fluid_of(x)),
        x0,
        bounds=(np.zeros(len(names)), np.full(len(names), upper)),
        diff_step=1e-3,
        x_scale=np.maximum(np.abs(x0), 0.1),
        max_nfev=max_nfev,
        xtol=1e-6,
        ftol=1e-8,
    )
    return fluid_of(sol.x), float(sol.cost), 0.5 * float(r0 @ r0), int(sol.nfev) + 1


def fit_fluidcoef(
    params: SwimmerParams = TRIDENT,
    target: Any = "sc",
    *,
    gaits: Sequence[Gait | str] = FIT_GAITS,
    strokes: int = 3,
    fluid: MujocoFluid | None = None,
    fit: Sequence[str] = FLUIDCOEF_NAMES,
    upper: float = 20.0,
    max_nfev: int = 60,
) -> FluidFit:
    """Fit the ``fluidcoef`` of the MuJoCo model (scipy least squares) to a model or to a table.

    ``target="sc"`` (or another model name of :func:`~aquarom.swimmer.simulate`): match, over
    ``gaits`` run ``strokes`` strokes from rest, the forward and lateral speed, the turn per stroke
    and the RMS joint torque (:data:`FIT_QUANTITIES`, each residual divided by its scale there).
    ``target`` an array of that shape: match it (e.g. :func:`fit_targets` of a MuJoCo model).
    (A recording: :func:`aquarom.swimmer.workbench.fluidcoef.fit_fluidcoef_to_recording`.)

    Parameters
    ----------
    params:
        The swimmer.
    target:
        A model name or an array ``(len(gaits), 4)``.
    gaits:
        Gaits or preset names.
    strokes:
        Strokes per run [-].
    fluid:
        The starting point and the fixed fields (default :meth:`MujocoFluid.from_params` with the
        Kutta lift 1, MuJoCo's default: the drag of an ellipsoid is along its velocity, so the
        lift carries all the drag anisotropy that propels the swimmer).
    fit:
        Which coefficients to fit (the others stay at ``fluid``'s).
    upper:
        Upper bound of every coefficient [-] (lower bound 0).
    max_nfev:
        Most least-squares evaluations [-].
    """
    params = _check_params(params)
    names = check_fitted(fit)
    if isinstance(strokes, bool) or not isinstance(strokes, (int, np.integer)) or strokes < 1:
        raise ParameterError(f"strokes = {strokes!r} must be an integer >= 1")
    if not (math.isfinite(upper) and upper > 0):
        raise ParameterError(f"upper = {upper!r} must be a finite number > 0")
    glist = [as_gait(g) for g in (gaits if not isinstance(gaits, (str, Gait)) else [gaits])]
    if not glist:
        raise ParameterError("gaits is empty")
    base = pin_axes(params, fluid if fluid is not None else MujocoFluid.from_params(params, kutta=1.0))
    scale = np.array(list(FIT_QUANTITIES.values()))
    if isinstance(target, str):
        from .simulate import _check_model

        _check_model(target)
        goal = fit_targets(params, glist, strokes=strokes, model=target)
        kind = f"model {target}"
    else:
        goal = np.asarray(target, dtype=float)
        kind = "array"
        if goal.shape != (len(glist), len(FIT_QUANTITIES)) or not np.all(np.isfinite(goal)):
            raise ParameterError(
                f"target has shape {goal.shape}; expected ({len(glist)}, {len(FIT_QUANTITIES)}) finite numbers "
                f"(one row per gait: {', '.join(FIT_QUANTITIES)})"
            )

    def residual(fl: MujocoFluid) -> np.ndarray:
        try:
            got = fit_targets(params, glist, strokes=strokes, model="mujoco", fluid=fl)
        except Exception:  # a coefficient set that blows up: a large residual, not a crash
            return np.full(goal.size, 1e3)
        return ((got - goal) / scale).ravel()

    fl, cost, c0, nfev = least_squares_fluid(residual, base, names, upper, max_nfev)
    achieved = fit_targets(params, glist, strokes=strokes, model="mujoco", fluid=fl)
    info = {"target": kind, "gaits": [g.describe_gait() for g in glist], "strokes": strokes}
    return FluidFit(fl, names, goal, achieved, cost, c0, nfev, info)


# ---------------------------------------------------------------------------------------------
# the missing added-mass acceleration (MuJoCo issue #3452)
# ---------------------------------------------------------------------------------------------


def same_added_mass_params(params: SwimmerParams, fluid: MujocoFluid | None = None) -> SwimmerParams:
    """``params`` with the SC added masses set to the MuJoCo link ellipsoid's (per link)."""
    fl = _check_fluid(fluid, params)
    am = ellipsoid_added_mass(params, fl.semi_axes(params))
    scale = params.n_links if params.coefficient_basis == "total" else 1
    return params.replace(
        added_mass_axial=scale * am["axial"],
        added_mass_transverse=scale * am["transverse"],
        added_inertia=am["rotational"],
    )


def added_mass_effect(
    params: SwimmerParams = TRIDENT,
    gaits: Sequence[Gait | str] = tuple(GAITS),
    *,
    fluid: MujocoFluid | None = None,
    strokes: int = 5,
) -> dict[str, Any]:
    """Per gait: speed and turn per stroke of the SC model with the MuJoCo ellipsoid's added mass,
    of the MuJoCo model as is (``added_mass="fluid"``: the acceleration terms missing) and with that
    added mass in the bodies' inertia (``"inertia"``), and the differences from SC.

    Parameters
    ----------
    params:
        The swimmer (its drag, joints and motor; the added masses are replaced by the ellipsoid's).
    gaits:
        Gaits or preset names.
    fluid:
        The MuJoCo fluid (default :meth:`MujocoFluid.from_params` with the Kutta lift 1).
    strokes:
        Strokes per run [-].
    """
    from .simulate import simulate as _simulate

    params = _check_params(params)
    fl = fluid if fluid is not None else MujocoFluid.from_params(params, kutta=1.0)
    fl = pin_axes(params, fl)
    same = same_added_mass_params(params, fl)
    rows = []
    for g in gaits:
        gg = as_gait(g)
        runs = {
            "sc": _simulate(same, gg, strokes=strokes),
            "mujoco_fluid": simulate_mujoco(same, gg, fluid=fl.replace(added_mass="fluid"), strokes=strokes),
            "mujoco_inertia": simulate_mujoco(same, gg, fluid=fl.replace(added_mass="inertia"), strokes=strokes),
        }
        row: dict[str, Any] = {"gait": g if isinstance(g, str) else gg.describe_gait()}
        for name, r in runs.items():
            r.raise_for_status()
            row[f"{name}_speed_m_s"] = float(r.metrics["mean_speed_m_s"])
            row[f"{name}_turn_per_stroke_rad"] = float(r.metrics["heading_change_per_stroke_rad"])
            row[f"{name}_positive_work_j"] = float(r.metrics["positive_work_j"])
        for name in ("mujoco_fluid", "mujoco_inertia"):
            row[f"{name}_speed_diff_m_s"] = row[f"{name}_speed_m_s"] - row["sc_speed_m_s"]
            row[f"{name}_turn_diff_rad"] = row[f"{name}_turn_per_stroke_rad"] - row["sc_turn_per_stroke_rad"]
        rows.append(row)
    am = ellipsoid_added_mass(params, fl.semi_axes(params))
    return {
        "rows": rows,
        "fluidcoef": dict(zip(FLUIDCOEF_NAMES, fl.fluidcoef)),
        "semi_axes_m": list(fl.semi_axes(params)),
        "added_mass_per_link": {
            "axial_kg": am["axial"],
            "transverse_kg": am["transverse"],
            "rotational_kg_m2": am["rotational"],
        },
        "strokes": strokes,
    }
