"""Reproduction of section IV-B / Fig. 5: the SC model's parameter maps and the hardware optimum.

What the paper says (sec. IV-B, Fig. 5):

* the hardware Nelder-Mead optimum of the Buehler clock is theta_O = 9 deg,
  theta_max = 39 deg, tau_P = 1.38 s, duty = 22 % (the text's "0.22 %" read as 22 %,
  as in Table I), at 2.5 cm/s; it converged after 36 trials;
* two 2-D SC sweeps around it -- timing (period 0.25-5 s x duty 15-85 %) and
  angles (0 - pi/2 each) -- of the mean speed over 10 strokes from rest;
* "the hardware optimum was in the highest speed region of the timing sweep
  and the second highest speed region of the actuation angle sweep".

"Region" is not defined in the paper (Fig. 5 is a colour map). We define it
quantitatively: the successful points of a sweep are split into five *speed
bands* of equal count (quintiles of the mean forward speed); band 1 holds the
fastest 20 % of the grid, band 2 the next 20 %, and so on. The hardware
optimum's band is the band of its speed in the model (bilinear interpolation
on the sweep grid). Failed points are kept, counted by cause, drawn as failed, and
not used for the bands (the paper removed them as "outliers").

We also locate the SC model's own optimum (multi-start Nelder-Mead on the four
parameters, bounds of Fig. 5) and report its distance to the hardware optimum
parameter by parameter, the model's speed at both points, and the ratio of
the model's speed at the hardware optimum to the robot's 2.5 cm/s (sec. IV-A:
"the SC model over predicts swim speed by 2.2-6.5 times").

:data:`reproduce` is the :class:`~aquarom.claims.ClaimRegistry` of these claims (key
``swimmer.workbench``): one small function per claim, sharing the sweeps and the
optimisation through :meth:`Context.memo <aquarom.claims.Context.memo>`, plus the
section's figures and notes (:meth:`ClaimRegistry.material <aquarom.claims.ClaimRegistry.material>`).
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ... import refs
from ... import swimmer as sw
from ...claims import Assumption, Claim, ClaimRegistry, Context, Sensitivity, compare_exact, compare_range, sensitivity
from ...optimize import OptimizationResult, TrialStore, optimize
from ...plotting import subplots
from ...results import Reason
from ...sweeps import Axis, Grid, Sweep, failures, heatmap
from ..reproduce import COEFFICIENTS, DUTY, MOTOR, TABLE1
from .evaluators import SwimEvaluator
from .model import base_gait, base_params, paper_space, resolve
from .pool import SimulatedPool, travel_axis

__all__ = ["reproduce", "CLAIMS", "HW", "HW_SPEED"]

CLAIMS = ClaimRegistry(
    "swimmer.workbench", title="Trident: gait design workbench (Fig. 5, hardware optimum)", paper=refs.TRIDENT
)
#: the provider ``aquarom reproduce swimmer`` loads (``aquarom.swimmer.workbench.reproduce:reproduce``)
reproduce = CLAIMS

PAPER = refs.TRIDENT.file
HW = {"theta_offset": math.radians(9.0), "theta_max": math.radians(39.0), "period": 1.38, "duty": 0.22}
HW_SPEED = 0.025  # m/s, sec. IV-B
METRIC = "speed_along_axis_m_s"  # signed, along the hardware optimum's direction of travel
MAG = "mean_speed_m_s"
STROKES = 10


# -- shared computations (once per run, through ctx.memo) -----------------------------------------


def _band(values: np.ndarray, v: float, n_bands: int = 5) -> int:
    """1 = fastest band of ``n_bands`` equal-count bands of the finite ``values``."""
    finite = np.sort(values[np.isfinite(values)])
    frac_above = np.count_nonzero(finite > v) / finite.size
    return int(min(n_bands, math.floor(frac_above * n_bands) + 1))


def _good(ds: Any, metric: str) -> Any:
    return ds[metric].where(ds["reason"] == Reason.SUCCESS)


def _interp2(ds: Any, metric: str, x: str, y: str, px: float, py: float) -> float:
    return float(_good(ds, metric).interp({x: px, y: py}, method="linear"))


def _axis(ctx: Context) -> float:
    """The hardware optimum's direction of travel in the SC model [rad from the middle link's initial heading]."""
    return ctx.memo(
        "swimmer.workbench:axis",
        lambda: travel_axis(base_params("trident"), base_gait("rowing").replace(**HW), "sc", STROKES * HW["period"]),
    )


def _grid_n(ctx: Context) -> int:
    return 40 if ctx.quick else 100


@dataclass(frozen=True)
class _SweepResult:
    ds: Any
    seconds: float


def _sweep(ctx: Context, name: str, axes: dict[str, np.ndarray], fixed: dict[str, float]) -> _SweepResult:
    def run() -> _SweepResult:
        n = _grid_n(ctx)
        ctx.step(f"Fig. 5 {name} sweep {n} x {n}")
        axis = _axis(ctx)
        gait = base_gait("rowing").replace(**fixed)
        params = base_params("trident")
        targets = tuple(resolve(k, gait, params) for k in axes)
        grid = Grid(tuple(Axis(k, v, t.unit, t.spec.doc) for (k, v), t in zip(axes.items(), targets)))
        ev = SwimEvaluator(gait, params, targets, model="sc", strokes=STROKES, threads=1, axis=axis)
        sweep = Sweep(
            grid,
            evaluate=ev,
            metrics=[METRIC, MAG],
            metric_units={METRIC: "m/s", MAG: "m/s"},
            inputs={**ev.describe(), "axis_rad": axis},
            chunk_size=200,
        )
        t0 = time.perf_counter()
        ds = sweep.run(executor="threads")
        return _SweepResult(ds, time.perf_counter() - t0)

    return ctx.memo(f"swimmer.workbench:sweep:{name}", run)


def _timing(ctx: Context) -> _SweepResult:
    n = _grid_n(ctx)
    return _sweep(
        ctx,
        "timing",
        {"period": np.linspace(0.25, 5.0, n), "duty": np.linspace(0.15, 0.85, n)},
        {"theta_offset": HW["theta_offset"], "theta_max": HW["theta_max"]},
    )


def _angles(ctx: Context) -> _SweepResult:
    n = _grid_n(ctx)
    return _sweep(
        ctx,
        "angle",
        {"theta_offset": np.linspace(0.0, math.pi / 2, n), "theta_max": np.linspace(0.0, math.pi / 2, n)},
        {"period": HW["period"], "duty": HW["duty"]},
    )


@dataclass(frozen=True)
class _Optimum:
    opt: OptimizationResult
    v_hw: float  # the model's signed speed at the hardware optimum [m/s]


def _optimum(ctx: Context) -> _Optimum:
    def run() -> _Optimum:
        ctx.step("SC model optimum (multi-start Nelder-Mead)")
        gait, params, space = base_gait("rowing"), base_params("trident"), paper_space()
        targets = tuple(resolve(k, gait, params) for k in space.names)
        ev = SwimEvaluator(gait, params, targets, model="sc", strokes=STROKES, axis=_axis(ctx))
        opt = optimize(
            ev,
            space,
            METRIC,
            direction="max",
            method="nelder-mead",
            x0=HW,
            starts=4 if ctx.quick else 12,
            seed=1,
            max_evals=300 if ctx.quick else 600,
            step=0.1,
            xatol=2e-3,
            fatol=1e-6,
        )
        at_hw = ev({k: np.array([v]) for k, v in HW.items()})
        return _Optimum(opt, float(at_hw.metrics[METRIC][0]))

    return ctx.memo("swimmer.workbench:optimum", run)


_WHY_BAND = (
    "regions = 5 equal-count speed bands (quintiles) of the sweep's successful points; band 1 = fastest 20 %. "
    "The paper does not define its regions; quintiles are our quantitative reading of Fig. 5's colour levels. "
    "Speed = signed mean speed over 10 strokes from rest along the hardware optimum's direction of travel "
    "({axis:.1f} deg from the middle link's initial heading: the rowing robot swims sideways to it)."
)


def _why_band(ctx: Context) -> str:
    return _WHY_BAND.format(axis=math.degrees(_axis(ctx)))


def _faster(ds: Any, v: float) -> float:
    x = _good(ds, METRIC).values.ravel()
    x = x[np.isfinite(x)]
    return float(np.count_nonzero(x > v) / x.size) if x.size else math.nan


def _q_edges(ds: Any) -> list[float]:
    v = _good(ds, METRIC).values.ravel()
    v = v[np.isfinite(v)]
    return [float(x) for x in np.quantile(v, [0.2, 0.4, 0.6, 0.8])] if v.size else []


#: our definition of the paper's undefined "region" of Fig. 5
REGIONS = Assumption(
    "a 'region' of Fig. 5 is one of five equal-count speed bands (quintiles) of the signed speed along the "
    "hardware optimum's direction of travel",
    "module docstring of aquarom.swimmer.workbench.reproduce; docs/guides/workbench.md",
    ("bands of the speed magnitude", "three equal-count bands (tertiles)"),
)
HW_OPTIMUM = "sec. IV-B hardware optimum (theta_O 9 deg, theta_max 39 deg, period 1.38 s, duty 22 %)"


def _region_sensitivity(ds: Any, r: dict[str, Any], paper_band: int) -> list[Sensitivity]:
    """The verdict under the other readings of 'region' (:data:`REGIONS`)."""
    tert = _band(_good(ds, METRIC).values.ravel(), r["v"], 3)
    return [
        sensitivity(REGIONS.name, REGIONS.alternatives[0], agrees=r["band_mag"] == paper_band, our_value=r["band_mag"]),
        sensitivity(REGIONS.name, REGIONS.alternatives[1], agrees=tert == paper_band, our_value=tert),
    ]


def _region(ds: Any, x: str, y: str) -> dict[str, Any]:
    """The hardware optimum's speed, band (signed and by magnitude) and the fraction of the grid faster."""
    v_hw = _interp2(ds, METRIC, x, y, HW[x], HW[y])
    band = _band(_good(ds, METRIC).values.ravel(), v_hw)
    band_mag = _band(_good(ds, MAG).values.ravel(), _interp2(ds, MAG, x, y, HW[x], HW[y]))
    return {"v": v_hw, "band": band, "pct": _faster(ds, v_hw), "band_mag": band_mag}


# -- the claims ---------------------------------------------------------------------------------------


@CLAIMS.add(
    "trident.workbench.fig5.timing_region",
    tags=("sweep",),
    inputs=(TABLE1, HW_OPTIMUM, "Fig. 5 sweep ranges"),
    assumptions=(REGIONS, COEFFICIENTS, MOTOR, DUTY),
)
def timing_region(ctx: Context) -> Claim:
    """Sec. IV-B: the hardware optimum lies in the highest-speed region of the timing sweep."""
    timing = _timing(ctx).ds
    n = _grid_n(ctx)
    r = _region(timing, "period", "duty")
    why = _why_band(ctx)
    best_period = float(timing.period[int(_good(timing, METRIC).argmax(...)["period"])])
    return compare_exact(
        "trident.workbench.fig5.timing_region",
        paper=PAPER,
        where="Sec. IV-B, Fig. 5 (timing sweep)",
        claim="the hardware optimum lies in the highest-speed region of the SC model's timing sweep (period 0.25-5 s x duty 15-85 %)",
        paper_value=1,
        our_value=r["band"],
        if_differs=lambda: (
            f"in the SC model (Table I, 10 strokes from rest, {n}x{n} grid) the hardware optimum's speed along its direction of travel is "
            f"{100 * r['v']:.3g} cm/s, faster than {100 * (1 - r['pct']):.1f} % of the grid: speed band {r['band']} of 5 (quintile edges {[round(100 * e, 3) for e in _q_edges(timing)]} cm/s); "
            f"the model's fastest timing is at period {best_period:.3g} s"
        ),
        note=f"{why} The hardware optimum is faster than {100 * (1 - r['pct']):.1f} % of the grid.",
        sensitivity=_region_sensitivity(timing, r, 1),
        details={
            "speed_at_hw_optimum_m_s": r["v"],
            "band": r["band"],
            "fraction_of_grid_faster": r["pct"],
            "band_by_speed_magnitude": r["band_mag"],
            "quintile_edges_m_s": _q_edges(timing),
            "failed_points": int(timing.attrs["n_failed"]),
            "grid": [n, n],
        },
    )


@CLAIMS.add(
    "trident.workbench.fig5.angle_region",
    tags=("sweep",),
    inputs=(TABLE1, HW_OPTIMUM, "Fig. 5 sweep ranges"),
    assumptions=(REGIONS, COEFFICIENTS, MOTOR, DUTY),
)
def angle_region(ctx: Context) -> Claim:
    """Sec. IV-B: the hardware optimum lies in the second-highest speed region of the angle sweep."""
    angles = _angles(ctx).ds
    n = _grid_n(ctx)
    r = _region(angles, "theta_offset", "theta_max")
    why = _why_band(ctx)
    return compare_exact(
        "trident.workbench.fig5.angle_region",
        paper=PAPER,
        where="Sec. IV-B, Fig. 5 (angle sweep)",
        claim="the hardware optimum lies in the second-highest speed region of the SC model's angle sweep (theta_O, theta_max 0 - pi/2)",
        paper_value=2,
        our_value=r["band"],
        if_differs=lambda: (
            f"in the SC model the hardware optimum's speed along its direction of travel is {100 * r['v']:.3g} cm/s, faster than {100 * (1 - r['pct']):.1f} % of the grid: speed band {r['band']} of 5 "
            f"(quintile edges {[round(100 * e, 3) for e in _q_edges(angles)]} cm/s; {why})"
        ),
        note=f"{why} The hardware optimum is faster than {100 * (1 - r['pct']):.1f} % of the grid.",
        sensitivity=_region_sensitivity(angles, r, 2),
        details={
            "speed_at_hw_optimum_m_s": r["v"],
            "band": r["band"],
            "fraction_of_grid_faster": r["pct"],
            "band_by_speed_magnitude": r["band_mag"],
            "quintile_edges_m_s": _q_edges(angles),
            "failed_points": int(angles.attrs["n_failed"]),
            "grid": [n, n],
        },
    )


@CLAIMS.add(
    "trident.workbench.optimum.near_model_optimum",
    tags=("optimize",),
    inputs=(TABLE1, HW_OPTIMUM, "Fig. 5 bounds"),
    assumptions=(COEFFICIENTS, MOTOR, DUTY),
)
def near_model_optimum(ctx: Context) -> Claim:
    """Sec. IV-B and V: the hardware optimum is near-optimal in the SC model (within 20 % of its best speed)."""
    o = _optimum(ctx)
    opt, v_hw, v_opt = o.opt, o.v_hw, o.opt.value
    dist = {
        "theta_offset_deg": math.degrees(opt.x["theta_offset"] - HW["theta_offset"]),
        "theta_max_deg": math.degrees(opt.x["theta_max"] - HW["theta_max"]),
        "period_s": opt.x["period"] - HW["period"],
        "duty": opt.x["duty"] - HW["duty"],
    }
    ctx.add_table(
        "SC model optimum vs the hardware optimum (signed mean speed along the optimum's direction of travel, 10 strokes from rest)",
        ["", "theta_O [deg]", "theta_max [deg]", "period [s]", "duty [%]", "model speed [cm/s]"],
        [
            ["hardware optimum (paper)", 9.0, 39.0, 1.38, 22.0, round(100 * v_hw, 4)],
            [
                "SC model optimum (ours)",
                round(math.degrees(opt.x["theta_offset"]), 2),
                round(math.degrees(opt.x["theta_max"]), 2),
                round(opt.x["period"], 3),
                round(100 * opt.x["duty"], 2),
                round(100 * v_opt, 4),
            ],
            [
                "difference",
                round(dist["theta_offset_deg"], 2),
                round(dist["theta_max_deg"], 2),
                round(dist["period_s"], 3),
                round(100 * dist["duty"], 2),
                round(100 * (v_opt - v_hw), 4),
            ],
        ],
    )
    frac = v_hw / v_opt if v_opt > 0 else math.nan
    return compare_range(
        "trident.workbench.optimum.near_model_optimum",
        paper=PAPER,
        where="Sec. IV-B and V ('parameter variations of the SC model predict optimal performance')",
        claim="the hardware optimum is near-optimal in the SC model: its model speed is within 20 % of the model's best speed over Fig. 5's bounds",
        paper_value="near-optimal",
        our_value=frac,
        unit="-",
        low=0.8,
        high=1.0 + 1e-9,
        why_tolerance="a top-speed region, as a fraction of the model's maximum speed (our quantitative reading; the paper gives no number)",
        if_differs=lambda: (
            f"the SC model's optimum is at theta_O = {math.degrees(opt.x['theta_offset']):.3g} deg, theta_max = "
            f"{math.degrees(opt.x['theta_max']):.3g} deg, period = {opt.x['period']:.3g} s, duty = {100 * opt.x['duty']:.3g} % "
            f"at {100 * v_opt:.3g} cm/s; at the hardware optimum the model swims {100 * v_hw:.3g} cm/s ({100 * frac:.3g} % of it)"
        ),
        details={
            "model_optimum": opt.x,
            "model_optimum_speed_m_s": v_opt,
            "hardware_optimum_model_speed_m_s": v_hw,
            "difference": dist,
            "evaluations": opt.n_evals,
            "starts": len(opt.starts),
            "failed_evaluations": opt.failures(),
        },
    )


# -- the section's material: the pool rehearsal, figures, notes --------------------------------------


@dataclass(frozen=True)
class _Rehearsal:
    status: dict[str, Any]
    history: Any
    noise_m: float


def _rehearsal(ctx: Context) -> _Rehearsal:
    """The paper's pool procedure on the SC model: Nelder-Mead in the trial store, 20-s simulated trials with noise."""

    def run() -> _Rehearsal:
        ctx.step("hardware-in-the-loop rehearsal (simulated pool)")
        gait, params, space = base_gait("rowing"), base_params("trident"), paper_space()
        with tempfile.TemporaryDirectory() as d:
            st = TrialStore.create(
                Path(d) / "pool.db",
                space,
                objective="forward_displacement_m",
                objective_unit="m",
                direction="max",
                step=0.25,
                xatol=0.02,
                fatol=0.01,
                max_trials=60,
            )
            d_hw = abs(_optimum(ctx).v_hw) * 20.0
            noise = 0.05 * d_hw if d_hw > 0 else 0.01
            pool = SimulatedPool(gait=gait, params=params, model="sc", noise_m=noise, seed=7)
            while (a := st.ask()) is not None:
                r = pool.run(a.params, trial=a.id)
                if r["status"] == "success":
                    st.tell(r["value"], ask_id=a.id)
                else:
                    st.tell(ask_id=a.id, failed=True, reason=r["reason"], notes=r["message"][:200])
            out = _Rehearsal(st.status(), st.history(), noise)
            st.close()
        return out

    return ctx.memo("swimmer.workbench:rehearsal", run)


@CLAIMS.material
def section_material(ctx: Context) -> None:
    """The rehearsal, the robot presets' speeds, the Fig. 5 maps, the convergence plot and the notes."""
    timing, angles, o = _timing(ctx), _angles(ctx), _optimum(ctx)
    n = _grid_n(ctx)
    opt, v_hw = o.opt, o.v_hw
    gait = base_gait("rowing")
    per_robot = {}
    for rname in sw.ROBOTS:
        r = sw.simulate(sw.ROBOTS[rname], gait.replace(**HW), model="sc", strokes=STROKES)
        per_robot[rname] = float(r.metrics[MAG]) if r.ok else math.nan
    ctx.add_note(
        f"Model speed at the hardware optimum: {100 * v_hw:.3g} cm/s along its direction of travel, {v_hw / HW_SPEED:.3g} x the robot's "
        f"2.5 cm/s (robot presets, speed magnitude: "
        + ", ".join(f"{k}: {100 * v:.3g} cm/s" for k, v in per_robot.items())
        + "). The paper's 'SC over-predicts by 2.2-6.5 times' is the swimmer family's claim trident.sc.rowing.speed_vs_robot "
        "(same gait: Table I's default is the hardware optimum), not repeated here."
    )
    reh = _rehearsal(ctx)
    rs = reh.status
    ctx.add_note(
        f"Simulated pool rehearsal of the paper's procedure (Nelder-Mead on the 4 parameters, 20-s trials from rest in the SC "
        f"model, measured along the rowing gait's direction of travel with Gaussian noise of {100 * reh.noise_m:.2g} cm = 5 % of the "
        f"model's 20-s displacement at the hardware optimum (a hand measurement of the robot's 50 cm to about 2.5 cm), start at "
        f"the centre of the bounds, initial simplex 25 % of each range, stop when the simplex is within 2 % of each range and "
        f"1 cm in value or after 60 trials): {rs['trials_told']} trials ({rs['stop_reason']}); the paper's hardware run converged after 36. "
        f"Best trial #{rs['best']['trial']}: {100 * rs['best']['value']:.3g} cm at theta_O = "
        f"{math.degrees(rs['best']['params']['theta_offset']):.3g} deg, theta_max = {math.degrees(rs['best']['params']['theta_max']):.3g} deg, "
        f"period = {rs['best']['params']['period']:.3g} s, duty = {100 * rs['best']['params']['duty']:.3g} %."
    )
    space = paper_space()
    pts = [dict(r) for _, r in reh.history[list(space.names)].iterrows()]
    band_t = _region(timing.ds, "period", "duty")["band"]
    band_a = _region(angles.ds, "theta_offset", "theta_max")["band"]
    fig, axes = subplots(1, 2, figsize=(12, 4.6))
    deg = 180 / math.pi
    heatmap(
        timing.ds,
        METRIC,
        x="period",
        y="duty",
        ax=axes[0],
        scale={METRIC: 100.0, "duty": 100.0},
        labels={METRIC: "speed along the optimum's travel [cm/s]", "duty": "duty [%]", "period": "period [s]"},
        optimum=HW,
        optimum_label="hardware optimum",
        points=pts,
        points_label="rehearsal trials",
        extra_markers=[
            {"x": opt.x["period"], "y": opt.x["duty"], "marker": "P", "color": "w", "label": "SC optimum (4-D)"}
        ],
        title=f"timing sweep (theta_O 9, theta_max 39 deg); band {band_t}",
    )
    heatmap(
        angles.ds,
        METRIC,
        x="theta_offset",
        y="theta_max",
        ax=axes[1],
        scale={METRIC: 100.0, "theta_offset": deg, "theta_max": deg},
        labels={
            METRIC: "speed along the optimum's travel [cm/s]",
            "theta_offset": "theta_O [deg]",
            "theta_max": "theta_max [deg]",
        },
        optimum=HW,
        optimum_label="hardware optimum",
        points=pts,
        points_label="rehearsal trials",
        extra_markers=[
            {
                "x": opt.x["theta_offset"],
                "y": opt.x["theta_max"],
                "marker": "P",
                "color": "w",
                "label": "SC optimum (4-D)",
            }
        ],
        title=f"angle sweep (period 1.38 s, duty 22 %); band {band_a}",
    )
    n_failed_t, n_failed_a = int(timing.ds.attrs["n_failed"]), int(angles.ds.attrs["n_failed"])
    ctx.add_figure(
        fig,
        "trident_workbench_fig5",
        f"Fig. 5 reproduced: SC mean speed over 10 strokes from rest ({n}x{n} each); failed points drawn as failed (timing {n_failed_t}, angles {n_failed_a}); star: hardware optimum; plus: the SC model's 4-D optimum; dots: simulated-pool trials.",
    )
    fig2, ax2 = subplots(figsize=(6, 3.5))
    opt.plot_convergence(ax=ax2, title="SC model optimum: multi-start Nelder-Mead")
    ctx.add_figure(fig2, "trident_workbench_convergence", "Convergence of the model-based optimisation (all starts).")
    causes = dict(failures(timing.ds))
    for k, v in failures(angles.ds).items():
        causes[k] = causes.get(k, 0) + v
    ctx.add_note(
        f"Sweeps: {2 * n * n} SC simulations in {timing.seconds + angles.seconds:.1f} s; failed points are kept and drawn (timing: "
        f"{n_failed_t}, angles: {n_failed_a}{'; by cause: ' + ', '.join(f'{k} {v}' for k, v in causes.items()) if causes else ''}). "
        "Bounds of the 4-D optimisation: Fig. 5's ranges."
    )
    ctx.add_note(
        "Regions (our definition; the paper gives none): the successful points of each sweep are split into five "
        "equal-count speed bands (quintiles); band 1 is the fastest 20 % of the grid. The hardware optimum's speed in "
        "the model is interpolated bilinearly on the grid. 'duty = 0.22 %' in sec. IV-B is read as 22 % (Table I)."
    )
