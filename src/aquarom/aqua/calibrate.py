"""Reproducible calibration of the axis presets to the paper's reported behaviour.

The paper gives the model's structure and two constants (``tau = 0.3 s``,
``T = 1 ms``) but none of the tuned parameters ``I, C, K1, K2, T_sat`` (only
``M_off = -0.03`` for yaw). What it reports is behaviour: response times (Table I /
section III), maximum rates (section III, Fig. 3) and the yaw saturation. This
module derives parameter sets that reproduce that behaviour with ``tau`` and ``T``
fixed at the paper's values and ``I = 1 kg m^2`` (scale invariance, see
:mod:`aquarom.aqua.params`). Nothing here is hand-tuned: :func:`calibrate` is a
deterministic search, and ``python -m aquarom.aqua.calibrate`` rewrites
``presets.json`` from :data:`TARGETS`.

Parametrisation (``theta_m`` = surface angle at 100 %, ``r_max`` = target maximum rate)
    * ``c_eq`` -- damping at the maximum rate: ``C1 = (1 - q) c_eq``, ``C2 = q c_eq / r_max``
      (``q`` = quadratic share of the damping, 0 for the paper's linear model), so the
      damping moment at ``r_max`` is ``c_eq r_max`` whatever ``q``;
    * ``s = T_sat / (K1 theta_m)`` -- the torque limit relative to the holding moment at
      100 %. ``s >= 1`` keeps the steady rate linear up to 100 % (pitch and roll, Fig. 3);
      ``s = knee / 100`` puts the saturation knee at ``knee`` % (yaw: 75 %, section III);
    * ``kappa = K2 theta_m / (K1 tau^2)`` -- the initial transient moment of a 100 % step
      (``K2 (theta_m / tau)^2``) relative to the static moment ``K1 theta_m``.

    ``K1`` then follows from the maximum rate: ``K1 theta_m min(1, s) = c_eq r_max``.

Procedure, per preset
    1. for given ``(s, kappa)``, solve ``c_eq`` so that the response time (mean over
       ``response_commands``) equals the target exactly (bracketing + Brent);
    2. if ``s`` and ``kappa`` are free (pitch, roll): choose them to make the response
       time at the other tested commands (``spread_commands``: 25 and 50 %) as close to
       the same target as the model allows -- the paper reports one response time per
       axis -- by a grid search refined with Nelder-Mead, subject to ``s >= 1``;
    3. yaw: ``kappa = 0`` ("K2 will be very small", section V-F; an assumption) and
       ``s = 0.75`` (saturation over 75 %), so only ``c_eq`` is solved, for the *average*
       response time over 25/50/100 % of both signs ("an average response time of 1300 ms").

What this makes true by construction: the maximum rate, the response time at the
calibration command(s), the yaw knee and offset. Everything else (response time at
other commands, linearity, rates at other commands, fit quality) is a consequence
reported by :mod:`aquarom.aqua.reproduce`.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np

from ..errors import AquaromError, ParameterError
from ..jsonutil import write_json_atomic
from .characterization import characterize, step_responses
from .params import (
    DEFAULT_SURFACE_ANGLE_MAX,
    PAPER_PERIOD,
    PAPER_TAU,
    PRESETS,
    AxisModel,
    Body,
    CommandFilter,
    FlipperMoment,
)

__all__ = [
    "CalibrationTarget",
    "Calibration",
    "TARGETS",
    "build_model",
    "calibrate",
    "calibrate_all",
    "write_presets",
    "check_presets",
]


@dataclass(frozen=True)
class CalibrationTarget:
    """The reported behaviour one preset is calibrated to.

    Attributes
    ----------
    name: preset name.
    axis: ``pitch``, ``roll`` or ``yaw``.
    max_rate_deg_s: steady rate at 100 % [deg/s] (mean magnitude of +-100 % if there is an offset).
    response_time_s: response time target [s].
    response_commands_pct: commands whose mean response time must equal the target [%].
    both_signs: also average over the negative commands (matters only with an offset).
    spread_commands_pct: other commands where the response time should be close to the target.
    quadratic_share: ``q``, share of quadratic damping at the maximum rate (0 = paper's model).
    saturation_knee_pct: command where the steady rate saturates, or ``None`` (``s >= 1`` free).
    kappa: fixed transient ratio, or ``None`` (free).
    m_off: moment offset [N m] (with ``I = 1 kg m^2``).
    description, source: what the preset is and where each number comes from.
    """

    name: str
    axis: str
    max_rate_deg_s: float
    response_time_s: float
    response_commands_pct: tuple[float, ...] = (100.0,)
    both_signs: bool = False
    spread_commands_pct: tuple[float, ...] = (25.0, 50.0)
    quadratic_share: float = 0.0
    saturation_knee_pct: float | None = None
    kappa: float | None = None
    m_off: float = 0.0
    description: str = ""
    source: str = ""


_PAPER = "aqua-flipper-rotational-model.txt"

#: The presets and the behaviour each is calibrated to.
TARGETS: dict[str, CalibrationTarget] = {
    t.name: t
    for t in (
        CalibrationTarget(
            "pitch",
            "pitch",
            20.0,
            0.25,
            description="pitch axis; response time 250 ms (section III text reading), 20 deg/s maximum rate",
            source=f"{_PAPER}: section III ('pitch ... maximum rate ... 20 deg/s ... response time (250 ms)'); "
            "tau = 0.3 s, T = 1 ms (section II-B)",
        ),
        CalibrationTarget(
            "roll",
            "roll",
            95.0,
            0.20,
            description="roll axis; response time 200 ms (section III text reading), 95 deg/s maximum rate",
            source=f"{_PAPER}: section III ('roll ... maximum rates exceeding 90 deg/s and response time around "
            "200 ms'); 95 deg/s is our reading of 'exceeding 90'; tau = 0.3 s, T = 1 ms",
        ),
        CalibrationTarget(
            "yaw",
            "yaw",
            12.0,
            1.30,
            response_commands_pct=(25.0, 50.0, 100.0),
            both_signs=True,
            spread_commands_pct=(),
            saturation_knee_pct=75.0,
            kappa=0.0,
            m_off=-0.03,
            description="yaw axis; average response time 1300 ms over 25/50/100 %, 12 deg/s maximum rate, "
            "saturation over 75 %, moment offset -0.03",
            source=f"{_PAPER}: Table I and section III (1300 ms average, ~12 deg/s, saturation over 75 %), "
            "section V-F (K2 very small -> 0, M_off = -0.03); tau = 0.3 s, T = 1 ms",
        ),
        CalibrationTarget(
            "pitch-table1",
            "pitch",
            20.0,
            0.20,
            description="pitch axis with Table I's response time (200 ms) instead of the text's 250 ms",
            source=f"{_PAPER}: Table I (pitch 200 ms), section III (20 deg/s)",
        ),
        CalibrationTarget(
            "roll-table1",
            "roll",
            95.0,
            0.25,
            description="roll axis with Table I's response time (250 ms) instead of the text's 200 ms",
            source=f"{_PAPER}: Table I (roll 250 ms), section III (exceeding 90 deg/s)",
        ),
        CalibrationTarget(
            "pitch-quadratic",
            "pitch",
            20.0,
            0.25,
            quadratic_share=1.0,
            description="pitch axis with purely quadratic damping (C1 = 0), the extension of section VI; "
            "same targets as 'pitch'",
            source=f"{_PAPER}: sections III and VI ('the true nature of water damping is more squared than proportional')",
        ),
    )
}


def build_model(target: CalibrationTarget, c_eq: float, s: float, kappa: float) -> AxisModel:
    """The axis model of ``target`` for the calibration coordinates ``(c_eq, s, kappa)`` (module docstring):
    ``c_eq`` the damping at the maximum rate [N m s/rad, with the inertia set to 1 kg m^2], ``s`` the torque
    limit relative to the holding moment at 100 % [-], ``kappa`` the transient moment ratio [-]."""
    th = DEFAULT_SURFACE_ANGLE_MAX
    r_max = math.radians(target.max_rate_deg_s)
    q = target.quadratic_share
    k1 = c_eq * r_max / (th * min(1.0, s))
    return AxisModel(
        axis=target.axis,
        surface_angle_max=th,
        filter=CommandFilter(tau=PAPER_TAU, period=PAPER_PERIOD),
        flipper=FlipperMoment(k1=k1, k2=kappa * k1 * PAPER_TAU**2 / th, t_sat=s * k1 * th, m_off=target.m_off),
        body=Body(inertia=1.0, c1=(1.0 - q) * c_eq, c2=q * c_eq / r_max),
    )


def _commands(cmds: tuple[float, ...], both: bool) -> list[float]:
    return list(cmds) + ([-c for c in cmds] if both else [])


def _response_times(model: AxisModel, cmds: list[float]) -> np.ndarray:
    try:
        return np.array([r.response_time for r in step_responses(model, cmds)])
    except (AquaromError, ValueError):
        return np.full(len(cmds), math.inf)


def _solve_c_eq(target: CalibrationTarget, s: float, kappa: float) -> tuple[float, float] | None:
    """``c_eq`` [N m s/rad] giving the target mean response time, or ``None`` if out of reach."""
    cmds = _commands(target.response_commands_pct, target.both_signs)
    goal = target.response_time_s

    def f(c: float) -> float:
        return float(np.mean(_response_times(build_model(target, c, s, kappa), cmds))) - goal

    lo, hi = 0.2, 400.0
    c = min(max(math.log(10.0) / goal, lo), hi)
    fc = f(c)
    if not math.isfinite(fc):
        return None
    # response time falls as damping grows: walk until the sign changes
    fac = 1.35
    a, fa = c, fc
    for _ in range(40):
        b = a * fac if fa > 0 else a / fac
        if not lo <= b <= hi:
            return None
        fb = f(b)
        if not math.isfinite(fb):
            return None
        if (fa > 0) != (fb > 0):
            break
        a, fa = b, fb
    else:
        return None
    from scipy.optimize import brentq

    lo_, hi_ = sorted((a, b))
    root = float(cast(Any, brentq)(f, lo_, hi_, xtol=1e-9, rtol=1e-10, maxiter=200))
    err = f(root)
    if abs(err) > 5e-4:  # a jump of the response time (an overshoot crossing the band edge)
        return None
    return root, err


@dataclass(frozen=True)
class Calibration:
    """Result of :func:`calibrate`.

    Attributes
    ----------
    target: what was calibrated to.
    model: the calibrated axis model.
    c_eq, s, kappa: calibration coordinates (see the module docstring).
    objective: sum of squared relative response-time misses at ``spread_commands`` [-].
    achieved: characterisation of the model (steady rates, response times, knee, offset).
    evaluations: number of (s, kappa) points evaluated.
    """

    target: CalibrationTarget
    model: AxisModel
    c_eq: float
    s: float
    kappa: float
    objective: float
    achieved: dict[str, Any] = field(default_factory=dict)
    evaluations: int = 0

    def to_entry(self) -> dict[str, Any]:
        """The calibrated preset as a JSON-ready entry: the model's parameters, the targets and their
        source, the calibration's results (c_eq, s, kappa, objective, evaluations, fixed inputs) and
        what it achieved.
        """
        t = self.target
        return {
            "params": self.model.to_dict(),
            "description": t.description,
            "source": t.source,
            "targets": asdict(t),
            "calibration": {
                "c_eq": self.c_eq,
                "s": self.s,
                "kappa": self.kappa,
                "objective": self.objective,
                "evaluations": self.evaluations,
                "fixed": {
                    "tau": PAPER_TAU,
                    "period": PAPER_PERIOD,
                    "inertia": 1.0,
                    "surface_angle_max_deg": math.degrees(DEFAULT_SURFACE_ANGLE_MAX),
                },
            },
            "achieved": self.achieved,
        }


def _spread(target: CalibrationTarget, model: AxisModel) -> float:
    cmds = _commands(target.spread_commands_pct, target.both_signs)
    if not cmds:
        return 0.0
    t = _response_times(model, cmds)
    return float(np.sum((t / target.response_time_s - 1.0) ** 2))


def achieved(model: AxisModel) -> dict[str, Any]:
    """Steady rates and response times of ``model`` at +-25/50/75/100 % (deg/s, s)."""
    ch = characterize(model, curve=False)
    return {
        "steady_rate_deg_s": {f"{r.command_pct:g}": math.degrees(r.steady_rate) for r in ch.responses},
        "response_time_s": {f"{r.command_pct:g}": r.response_time for r in ch.responses},
        "max_rate_deg_s": math.degrees(ch.max_rate),
        "offset_rate_deg_s": math.degrees(ch.offset_rate),
        "saturation_command_pct": ch.saturation_command_pct,
    }


def calibrate(target: CalibrationTarget | str, *, quick: bool = False) -> Calibration:
    """Calibrate one preset (see the module docstring). Deterministic.

    ``quick`` uses a coarser grid (for tests); the stored presets use the full one.
    """
    if isinstance(target, str):
        if target not in TARGETS:
            raise ParameterError(f"unknown calibration target {target!r}; known: {', '.join(TARGETS)}")
        target = TARGETS[target]
    n_eval = 0
    if target.saturation_knee_pct is not None and target.kappa is not None:
        s, kappa = target.saturation_knee_pct / 100.0, target.kappa
        sol = _solve_c_eq(target, s, kappa)
        if sol is None:
            raise AquaromError(
                f"calibration of {target.name!r}: the response time {target.response_time_s} s is out of reach"
            )
        c_eq = sol[0]
        objective = _spread(target, build_model(target, c_eq, s, kappa))
        n_eval = 1
    else:
        if target.saturation_knee_pct is not None or target.kappa is not None:
            raise ParameterError(
                f"calibration target {target.name!r}: fix both saturation_knee_pct and kappa, or neither"
            )
        s_grid = (1.0, 1.1, 1.25, 1.5, 2.0, 3.0) if not quick else (1.0, 1.5)
        k_grid = np.geomspace(0.5, 60.0, 22 if not quick else 8)
        best = (math.inf, None)
        for s in s_grid:
            for k in k_grid:
                n_eval += 1
                sol = _solve_c_eq(target, s, float(k))
                if sol is None:
                    continue
                spread = _spread(target, build_model(target, sol[0], s, float(k)))
                if spread < best[0]:
                    best = (spread, (s, float(k), sol[0]))
        if best[1] is None:
            raise AquaromError(
                f"calibration of {target.name!r}: no (s, kappa) on the grid reaches the response time target"
            )
        from scipy.optimize import minimize

        cache: dict[tuple[float, float], tuple[float, float]] = {}

        def obj(x: np.ndarray) -> float:
            nonlocal n_eval
            s_, k_ = float(x[0]), float(math.exp(x[1]))
            key = (round(s_, 12), round(k_, 12))
            if key not in cache:
                n_eval += 1
                sol_ = _solve_c_eq(target, s_, k_)
                cache[key] = (
                    (math.inf, math.nan)
                    if sol_ is None
                    else (_spread(target, build_model(target, sol_[0], s_, k_)), sol_[0])
                )
            v = cache[key][0]
            return v if math.isfinite(v) else 1e3

        s0, k0, _ = best[1]
        res = minimize(
            obj,
            np.array([s0, math.log(k0)]),
            method="Nelder-Mead",
            bounds=[(1.0, 5.0), (math.log(0.2), math.log(200.0))],
            options={
                "xatol": 1e-4,
                "fatol": 1e-7,
                "maxfev": 60 if quick else 200,
                "initial_simplex": np.array(
                    [[s0, math.log(k0)], [min(s0 + 0.1, 5.0), math.log(k0)], [s0, math.log(k0) + 0.15]]
                ),
            },
        )
        s, kappa = float(res.x[0]), float(math.exp(res.x[1]))
        if obj(res.x) >= best[0]:
            s, kappa = best[1][0], best[1][1]
        sol = _solve_c_eq(target, s, kappa)
        assert sol is not None
        c_eq = sol[0]
        objective = _spread(target, build_model(target, c_eq, s, kappa))
    model = build_model(target, c_eq, s, kappa)
    return Calibration(target, model, c_eq, s, kappa, objective, achieved(model), n_eval)


def calibrate_all(names: Iterable[str] | None = None, *, quick: bool = False) -> dict[str, Calibration]:
    """Calibrate the presets ``names`` (default: all of :data:`TARGETS`)."""
    return {n: calibrate(TARGETS[n], quick=quick) for n in (names or TARGETS)}


def write_presets(path: str | Path | None = None) -> dict[str, Any]:
    """Re-derive every preset and write ``presets.json`` atomically; returns the document."""
    path = Path(path) if path else Path(__file__).with_name("presets.json")
    cals = calibrate_all()
    doc = {
        "generated_by": "python -m aquarom.aqua.calibrate",
        "note": "Calibrated to the paper's reported behaviour with tau = 0.3 s and T = 1 ms fixed; do not edit by hand.",
        "presets": {n: c.to_entry() for n, c in cals.items()},
    }
    write_json_atomic(path, doc)
    return doc


def check_presets(rel: float = 1e-3) -> list[str]:
    """Re-derive the presets and list differences from the stored ones beyond ``rel``.

    Parameters
    ----------
    rel:
        Relative tolerance [-] on each parameter value.
    """
    problems = []
    for name, cal in calibrate_all().items():
        stored = PRESETS[name]
        for row_new, row_old in zip(cal.model.describe(), stored.describe()):
            a, b = row_new["value"], row_old["value"]
            if isinstance(a, float) and isinstance(b, float) and not math.isclose(a, b, rel_tol=rel, abs_tol=1e-12):
                problems.append(f"{name}.{row_new['name']}: stored {b!r}, re-derived {a!r}")
    return problems


def main(argv: Sequence[str] | None = None) -> int:  # pragma: no cover - maintenance entry point
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--check" in argv:
        problems = check_presets()
        print("\n".join(problems) or "presets.json matches the calibration")
        return 1 if problems else 0
    doc = write_presets()
    for n, e in doc["presets"].items():
        a = e["achieved"]
        print(
            f"{n:16s} c_eq={e['calibration']['c_eq']:.4g} s={e['calibration']['s']:.4g} kappa={e['calibration']['kappa']:.4g} "
            f"max={a['max_rate_deg_s']:.3g} deg/s  t_resp={a['response_time_s']}"
        )
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
