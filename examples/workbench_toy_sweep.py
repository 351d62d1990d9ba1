"""The workbench is model-agnostic: sweep, map and optimise a toy model (no swimmer involved).

The "model" is a damped oscillator's step response, settled by a numerical
integration: metrics are its overshoot and its 5 % settling time over a grid of
stiffness x damping; points where the integration is refused (too stiff for the
step size) are *failed points*, kept with their reason (``model_error``: the model
raised) and drawn as failed. Then Nelder-Mead and CMA-ES minimise the settling time,
and the optimum is drawn on the heat map.

Run:  python examples/workbench_toy_sweep.py [OUT_DIR]     (AQUAROM_EXAMPLE_QUICK=1 for a small grid)
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from aquarom.jsonutil import write_json_atomic
from aquarom.metrics import step_metrics
from aquarom.optimize import Space, optimize
from aquarom.plotting import save_figure
from aquarom.sweeps import Sweep, failures, heatmap, pointwise, save_dataset


def oscillator(stiffness, damping):
    """Unit mass, unit step force: x'' + c x' + k x = 1, explicit Euler at 1 ms for 10 s."""
    dt = 1e-3
    if stiffness * dt**2 > 4e-3:  # a pretend stability limit of the toy integrator
        raise FloatingPointError(f"step too large for k = {stiffness:g} N/m")
    n = 10000
    x = v = 0.0
    xs = np.empty(n)
    for i in range(n):
        a = 1.0 - damping * v - stiffness * x
        v += a * dt
        x += v * dt
        xs[i] = x
    t = np.arange(1, n + 1) * dt
    m = step_metrics(t, xs, band=0.05, initial=0.0, final=1.0 / stiffness)
    return {"settling_time_s": m.response_time, "overshoot_percent": m.overshoot_percent}


def main(out: Path) -> dict:
    quick = bool(os.environ.get("AQUAROM_EXAMPLE_QUICK"))
    n = 12 if quick else 40
    out.mkdir(parents=True, exist_ok=True)
    metrics = ["settling_time_s", "overshoot_percent"]
    sweep = Sweep(
        {"stiffness": np.linspace(1.0, 5000.0, n), "damping": np.linspace(0.2, 20.0, n)},
        evaluate=pointwise(oscillator, metrics),
        metrics=metrics,
        metric_units={"settling_time_s": "s", "overshoot_percent": "%"},
        units={"stiffness": "N/m", "damping": "N s/m"},
        inputs={"model": "toy damped oscillator", "dt": 1e-3},
        chunk_size=50,
    )
    # a resumable store: interrupt this script and run it again, finished chunks are kept
    ds = sweep.run(out / "toy.sweep", executor="processes", workers=2)
    save_dataset(ds, out / "toy_sweep.nc")
    space = Space.from_bounds({"stiffness": (1.0, 5000.0), "damping": (0.2, 20.0)})
    nm = optimize(
        pointwise(oscillator, metrics),
        space,
        "settling_time_s",
        direction="min",
        x0={"stiffness": 100.0, "damping": 5.0},
        step=0.05,
    )
    cm = optimize(
        pointwise(oscillator, metrics),
        space,
        "settling_time_s",
        direction="min",
        method="cma-es",
        max_evals=60 if quick else 300,
        seed=1,
    )
    ax = heatmap(
        ds,
        "settling_time_s",
        x="damping",
        y="stiffness",
        optimum=cm.x,
        optimum_label="CMA-ES optimum",
        extra_markers=[{"x": nm.x["damping"], "y": nm.x["stiffness"], "marker": "P", "label": "Nelder-Mead optimum"}],
    )
    save_figure(ax.figure, out / "toy_heatmap.png", dpi=110)
    summary = {
        "points": int(ds.attrs["n_points"]),
        "failed": int(ds.attrs["n_failed"]),
        "failures": failures(ds),  # by cause: {"model_error": ...}
        "nelder_mead": {"x": nm.x, "settling_time_s": nm.value, "evals": nm.n_evals},
        "cma_es": {"x": cm.x, "settling_time_s": cm.value, "evals": cm.n_evals},
    }
    print(summary)
    write_json_atomic(out / "summary.json", summary)
    return summary


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("workbench_toy_out"))
