"""The model comparison in the reproduction report (section ``swimmer.models``), beside the paper's
SC and PF claims: the comparison table over the gait presets, the disagreement maps over Fig. 5's
timing grid (a coarse grid in quick mode, a finer one otherwise) and one claim.

The paper compares its two models on the rowing stroke: the PF model, which conserves zero momentum,
predicts no net motion for the C-shaped rowing gait (sec. IV-B, ``trident.pf.rowing.no_net_motion``),
where the SC model (and the robot) swims. Over the whole Fig. 5 timing grid this is a disagreement
everywhere; the claim checks it on the grid (the paper gives no map: basis ``illustration``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ... import refs
from ...claims import Claim, ClaimRegistry, Context, compare_range
from ..params import TRIDENT
from ..reproduce import COEFFICIENTS, TABLE1
from .models_compare import (
    COMPARED_MODELS,
    QUANTITY_UNITS,
    SPEED_FLOOR,
    compare_models,
    disagreement_figure,
    disagreement_map,
)

__all__ = ["reproduce", "CLAIMS"]

CLAIMS = ClaimRegistry("swimmer.models", title="Trident: the swimmer models side by side", paper=refs.TRIDENT)
#: the provider ``aquarom reproduce swimmer`` loads
reproduce = CLAIMS

PAPER = refs.TRIDENT.file


def _grid(ctx: Context) -> tuple[int, int]:
    """``(points per axis, strokes)`` of the map: coarse in quick mode."""
    return (3, 1) if ctx.quick else (8, 2)


def _map(ctx: Context) -> Any:
    def run() -> Any:
        n, strokes = _grid(ctx)
        ctx.step(f"model disagreement map {n} x {n}, {len(COMPARED_MODELS)} models")
        return disagreement_map(TRIDENT, n=n, strokes=strokes)

    return ctx.memo("swimmer.models:map", run)


@CLAIMS.add(
    "trident.models.rowing_sc_pf_disagree",
    tags=("quick",),
    basis="illustration",
    inputs=(TABLE1, "Fig. 5 timing sweep ranges"),
    assumptions=(COEFFICIENTS,),
)
def rowing_sc_pf_disagree(ctx: Context) -> Claim:
    """SC swims where PF predicts no net motion, over the whole Fig. 5 timing grid of the rowing gait."""
    ds = _map(ctx)
    names = [str(m) for m in ds["model"].values]
    v_sc = np.abs(ds["speed_m_s"].values[names.index("sc")])
    v_pf = np.abs(ds["speed_m_s"].values[names.index("pf")])
    swims = np.isfinite(v_sc) & np.isfinite(v_pf) & (v_sc > SPEED_FLOOR)
    ratio = float(np.max(v_pf[swims] / v_sc[swims])) if np.any(swims) else math.nan
    i = [str(p) for p in ds["pair"].values].index("sc|pf")
    d = ds["speed_difference"].values[i]
    n, strokes = _grid(ctx)
    return compare_range(
        "trident.models.rowing_sc_pf_disagree",
        paper=PAPER,
        where="sec. IV-B (PF: no net motion for rowing) and Fig. 5 (the timing grid)",
        claim="on the rowing gait's timing grid the PF model predicts no net motion where the SC model swims "
        "(PF's speed a vanishing fraction of SC's)",
        paper_value="PF no net motion, SC swims",
        our_value=ratio,
        unit="-",
        low=0.0,
        high=0.01,
        why_tolerance="a reciprocal stroke moves the kinematic PF model by rounding only; 1 % of SC's speed is "
        "far above that and far below any swimming",
        if_differs=lambda: f"at some grid point PF's speed is {100 * ratio:.3g} % of SC's",
        note=f"{n} x {n} grid, {strokes} strokes from rest per point; SC swims faster than {SPEED_FLOOR * 1e3:g} mm/s "
        f"at {int(np.sum(swims))} of {swims.size} points; the relative SC/PF speed difference is "
        f"{float(np.nanmin(d)):.2f}-{float(np.nanmax(d)):.2f} over the grid; every pair's map is this section's figure",
        details={
            "grid": [n, n],
            "strokes": strokes,
            "max_pf_over_sc_speed": ratio,
            "points_sc_swims": int(np.sum(swims)),
            "relative_speed_difference_range": [float(np.nanmin(d)), float(np.nanmax(d))],
        },
        basis="illustration",
    )


@CLAIMS.material
def comparison_material(ctx: Context) -> None:
    """The comparison table over the gait presets and the disagreement figures."""
    ctx.step("model comparison table")
    strokes = 1 if ctx.quick else 3
    gaits = ["rowing", "sinusoid"] if ctx.quick else None
    cmp = ctx.memo("swimmer.models:table", lambda: compare_models(TRIDENT, gaits, strokes=strokes))
    cols = ["forward_speed_m_s", "lateral_drift_m_s", "turn_per_stroke_rad", "peak_torque_n_m", "cost_of_transport"]
    rows = []
    for r in cmp.rows:
        vals = [r[c] for c in cols]
        vals[2] = math.degrees(vals[2]) if math.isfinite(vals[2]) else vals[2]
        rows.append([r["gait"], r["model"], *vals])
    heads = [f"{c} [{QUANTITY_UNITS[c]}]" for c in cols]
    heads[2] = "turn_per_stroke_deg [deg]"
    ctx.add_table(
        f"The swimmer models on the gait presets ({strokes} strokes from rest)", ["gait", "model", *heads], rows
    )
    ds = _map(ctx)
    ctx.add_figure(
        disagreement_figure(ds, "speed"),
        "trident_models_speed_disagreement",
        "Relative speed difference of each model pair over Fig. 5's rowing timing grid.",
    )
    ctx.add_figure(
        disagreement_figure(ds, "turn"),
        "trident_models_turn_disagreement",
        "Relative turn-per-stroke difference of each model pair over Fig. 5's rowing timing grid.",
    )
