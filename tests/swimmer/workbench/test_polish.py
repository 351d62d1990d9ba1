"""An optimisation given a sweep never ends worse than the sweep, and the figure never calls a worse point "optimum".

The README's workbench scenario (rowing gait, period x duty, mean speed, Nelder-Mead from the
centre) on a coarse grid: the plain optimiser stops at a poor corner below the sweep's best;
:func:`aquarom.swimmer.workbench.optimize_from_sweep` (and ``aquarom swimmer optimize --sweep``)
starts from the sweep's best grid point too and ends at least as fast.
"""

from __future__ import annotations

import numpy as np
import pytest

import aquarom.swimmer as sw
from aquarom.errors import ParameterError
from aquarom.integrate import Dopri5
from aquarom.optimize import Space, optimize
from aquarom.sweeps import Axis, Grid, Sweep, best_point, save_dataset
from aquarom.swimmer.workbench import SwimEvaluator, optimize_from_sweep, resolve, sweep_start

BOUNDS = {"period": (0.25, 5.0), "duty": (0.15, 0.85)}
STROKES = 10


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    gait, robot = sw.GAITS["rowing"], sw.TRIDENT
    targets = (resolve("period", gait, robot), resolve("duty", gait, robot))
    ev = SwimEvaluator(gait, robot, targets, model="sc", strokes=STROKES, solver=Dopri5(rtol=1e-6))
    grid = Grid((Axis("period", np.linspace(0.25, 5, 8), "s"), Axis("duty", np.linspace(0.15, 0.85, 6))))
    d = tmp_path_factory.mktemp("polish")
    ds = Sweep(grid, evaluate=ev, metrics=["mean_speed_m_s"]).run(str(d / "timing.sweep"))
    path = d / "timing.nc"
    save_dataset(ds, str(path))
    return ev, ds, path


def test_best_point_is_the_grid_maximum(scenario):
    _, ds, _ = scenario
    x, v = best_point(ds, "mean_speed_m_s", "max")
    z = ds["mean_speed_m_s"].values
    assert v == pytest.approx(np.nanmax(np.where(ds["status"].values == 1, z, np.nan)))
    assert float(ds["mean_speed_m_s"].sel(period=x["period"], duty=x["duty"])) == v
    x_min, v_min = best_point(ds, "mean_speed_m_s", "min")
    assert v_min <= v and x_min != x
    with pytest.raises(ParameterError, match="metric 'nope'"):
        best_point(ds, "nope")


def test_optimize_from_sweep_ends_at_least_at_the_sweeps_best(scenario):
    ev, ds, _ = scenario
    space = Space.from_bounds(BOUNDS)
    _, v_sweep = best_point(ds, "mean_speed_m_s", "max")
    plain = optimize(ev, space, "mean_speed_m_s", direction="max")  # the README's call, from the centre
    assert plain.value < 0.5 * v_sweep  # the README's problem: a poor corner, the sweep knew better
    res = optimize_from_sweep(ev, space, "mean_speed_m_s", ds, direction="max")
    assert res.value >= v_sweep
    assert res.value >= plain.value
    assert res.info["sweep_best"]["value"] == v_sweep
    # the sweep's best is one of the starts: the run from it began at the grid point itself
    assert any(
        np.allclose([s["x0"][n] for n in space.names], [res.info["sweep_best"]["x"][n] for n in space.names])
        for s in res.starts
    )


def test_sweep_with_axes_outside_the_space_is_refused(scenario):
    _, ds, _ = scenario
    with pytest.raises(ParameterError, match="missing: duty"):
        sweep_start(ds, Space.from_bounds({"period": (0.25, 5.0)}), "mean_speed_m_s")


def test_heatmap_labels_a_worse_optimiser_point_honestly(scenario):
    from aquarom.sweeps import heatmap

    ev, ds, _ = scenario
    space = Space.from_bounds(BOUNDS)
    worse = optimize(ev, space, "mean_speed_m_s", direction="max", max_evals=3)  # stopped early: below the sweep
    _, v_sweep = best_point(ds, "mean_speed_m_s", "max")
    assert worse.value < v_sweep
    ax = heatmap(ds, "mean_speed_m_s", x="duty", y="period", optimum=worse)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(t.startswith("optimiser result (worse than the sweep best)") for t in labels)
    assert any(t.startswith("sweep best") for t in labels)
    assert not any(t.startswith("optimum") for t in labels)
    good = optimize_from_sweep(ev, space, "mean_speed_m_s", ds, direction="max")
    labels = [
        t.get_text() for t in heatmap(ds, "mean_speed_m_s", x="duty", y="period", optimum=good).get_legend().get_texts()
    ]
    assert any(t.startswith("optimum") for t in labels) and any(t.startswith("sweep best") for t in labels)


def test_cli_optimize_with_sweep_ends_at_least_at_the_sweeps_best(wb, scenario, tmp_path):
    _, ds, path = scenario
    _, v_sweep = best_point(ds, "mean_speed_m_s", "max")
    png = tmp_path / "opt.png"
    d = wb.json(
        "optimize",
        "--param",
        "period=0.25:5",
        "--param",
        "duty=0.15:0.85",
        "--metric",
        "mean_speed_m_s",
        "--strokes",
        str(STROKES),
        "--sweep",
        path,
        "--plot",
        png,
    )
    assert d["sweep_best"]["value"] == pytest.approx(v_sweep)
    assert d["value"] >= v_sweep * (1 - 1e-9) and png.exists()
