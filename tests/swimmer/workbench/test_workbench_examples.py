"""Every examples/workbench_*.py runs as a script (small sizes) and gives sensible output."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[3] / "examples"


def run(name, out: Path) -> dict:
    env = {**os.environ, "AQUAROM_EXAMPLE_QUICK": "1", "MPLBACKEND": "Agg"}
    r = subprocess.run(
        [sys.executable, str(EXAMPLES / f"{name}.py"), str(out)], env=env, capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads((out / "summary.json").read_text())


def needs_models():
    import aquarom.swimmer as sw

    if not hasattr(sw, "simulate_batch"):
        pytest.skip("the swimmer models are not available yet")


def test_toy_sweep_example(tmp_path):
    s = run("workbench_toy_sweep", tmp_path)
    assert s["points"] == 144 and s["failed"] > 0  # the toy's refused integrations are kept as failed
    assert s["nelder_mead"]["settling_time_s"] < 1.0 and (tmp_path / "toy_heatmap.png").exists()
    assert (tmp_path / "toy_sweep.nc").exists()


def test_gait_sweep_example(tmp_path):
    needs_models()
    s = run("workbench_gait_sweep", tmp_path)
    assert s["points"] == 144 and 0.25 <= s["period_s"] <= 5 and math.isfinite(s["speed_cm_s"])


def test_pool_trials_example(tmp_path):
    needs_models()
    s = run("workbench_pool_trials", tmp_path)
    assert s["trials_told"] == 12 and (tmp_path / "pool.csv").exists()


def test_mocap_example_and_shipped_recordings(tmp_path):
    needs_models()
    r = run("workbench_mocap_compare", tmp_path)
    assert math.isfinite(r["sc"]["speed_ratio"]) and (tmp_path / "strokes_pf.png").exists()
    # recordings made now from the current SC model at 1/4 speed give a model/robot speed ratio of 4
    import importlib.util

    spec = importlib.util.spec_from_file_location("wb_mocap_example", EXAMPLES / "workbench_mocap_compare.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    csv, vicon = mod.make_recordings(tmp_path / "data")
    import aquarom.swimmer as sw
    from aquarom.swimmer.workbench.compare import compare_recording
    from aquarom.swimmer.workbench.mocap import load_recording as load

    for path in (csv, vicon):
        cmp = compare_recording(load(path), sw.TRIDENT, sw.GAITS["rowing"], model="sc", skip=1)
        assert cmp.speed_ratio == pytest.approx(4.0, rel=0.05)
    from aquarom.swimmer.workbench.mocap import load_recording

    a = load_recording(EXAMPLES / "data" / "workbench_rowing_sc.csv")
    b = load_recording(EXAMPLES / "data" / "workbench_rowing_sc.vicon.csv")
    assert a.report.n_dropouts == b.report.n_dropouts > 0 and a.report.n_gaps == b.report.n_gaps == 1
