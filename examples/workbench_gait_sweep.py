"""Explore the rowing gait's timing in the SC model (Fig. 5), then optimise it and overlay the optimum.

Run:  python examples/workbench_gait_sweep.py [OUT_DIR]     (AQUAROM_EXAMPLE_QUICK=1: a 12 x 12 grid)
Same from the shell:
    aquarom swimmer sweep --vary period=0.25:5:100 --vary duty=0.15:0.85:100 --out timing.nc --plot timing.png
    aquarom swimmer optimize --metric mean_speed_m_s --sweep timing.nc --plot opt.png --json
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

import aquarom.swimmer as sw
from aquarom.integrate import Dopri5
from aquarom.jsonutil import write_json_atomic
from aquarom.optimize import Space, optimize
from aquarom.plotting import save_figure
from aquarom.sweeps import Axis, Grid, Sweep, failures, heatmap, save_dataset
from aquarom.swimmer.workbench import SwimEvaluator, resolve


def main(out: Path) -> dict:
    n = 12 if os.environ.get("AQUAROM_EXAMPLE_QUICK") else 60
    out.mkdir(parents=True, exist_ok=True)
    gait, params = sw.GAITS["rowing"], sw.TRIDENT
    targets = (resolve("period", gait, params), resolve("duty", gait, params))
    # the compiled batch, in threads; solver=: the integrator's options (these are its defaults)
    ev = SwimEvaluator(gait, params, targets, model="swimmer.sc", strokes=10, solver=Dopri5(rtol=1e-6, atol=1e-9))
    grid = Grid((Axis("period", np.linspace(0.25, 5.0, n), "s"), Axis("duty", np.linspace(0.15, 0.85, n), "-")))
    sweep = Sweep(
        grid,
        evaluate=ev,
        metrics=["mean_speed_m_s", "cost_of_transport"],
        metric_units={"mean_speed_m_s": "m/s"},
        inputs=ev.describe(),
    )
    ds = sweep.run(out / "timing.sweep")  # resumable: interrupt and re-run
    save_dataset(ds, out / "timing.nc")

    space = Space.from_bounds({"period": (0.25, 5.0), "duty": (0.15, 0.85)}, units={"period": "s"})
    best = optimize(ev, space, "mean_speed_m_s", direction="max", starts=3, seed=0, x0={"period": 1.38, "duty": 0.22})

    ax = heatmap(
        ds,
        "mean_speed_m_s",
        x="period",
        y="duty",
        scale={"mean_speed_m_s": 100, "duty": 100},
        labels={"mean_speed_m_s": "mean speed [cm/s]", "duty": "duty [%]"},
        optimum=best.x,
        optimum_label="SC optimum",
        extra_markers=[{"x": 1.38, "y": 0.22, "marker": "X", "color": "w", "label": "hardware optimum"}],
    )
    save_figure(ax.figure, out / "timing.png", dpi=110)
    summary = {
        "points": int(ds.attrs["n_points"]),
        "failed": int(ds.attrs["n_failed"]),
        "failures": failures(ds),
        "optimum": best.x,
        "speed_cm_s": 100 * best.value,
        "period_s": best.x["period"],
        "duty_percent": 100 * best.x["duty"],
    }
    print(summary)
    write_json_atomic(out / "summary.json", summary)
    return summary


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("workbench_sweep_out"))
