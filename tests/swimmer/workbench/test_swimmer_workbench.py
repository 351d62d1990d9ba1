"""The workbench on the swimmer models: sweeps, optimisation, the simulated pool, comparison (CLI and API)."""

from __future__ import annotations

import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

sw = pytest.importorskip("aquarom.swimmer")
if not hasattr(sw, "simulate_batch"):
    pytest.skip("the swimmer models are not available yet", allow_module_level=True)

from aquarom.errors import AquaromDeprecationWarning  # noqa: E402
from aquarom.integrate import Dopri5  # noqa: E402
from aquarom.optimize import TrialStore  # noqa: E402
from aquarom.results import Reason  # noqa: E402
from aquarom.sweeps import open_dataset  # noqa: E402
from aquarom.swimmer.workbench import SimulatedPool, SwimEvaluator, resolve  # noqa: E402
from aquarom.swimmer.workbench.compare import compare_recording, model_recording  # noqa: E402
from aquarom.swimmer.workbench.mocap import load_recording, synthesize_recording  # noqa: E402

HERE = Path(__file__).parent
ROWING = sw.GAITS["rowing"]


def test_sweep_cli_matches_direct_simulations(wb, tmp_path):
    out = tmp_path / "s.nc"
    d = wb.json("sweep", "--vary", "period=0.5:2:4", "--vary", "theta_max_deg=20:60:3", "--strokes", "3", "--out", out)
    assert d["points"] == 12 and d["success"] + d["failed"] == 12
    ds = open_dataset(out)
    assert ds["theta_max"].attrs["units"] == "rad"
    np.testing.assert_allclose(ds["theta_max"].values, np.radians([20, 40, 60]))
    inputs = json.loads(ds.attrs["inputs_json"])
    assert inputs["strokes"] == 3 and inputs["model"] == "swimmer.sc" and inputs["solver"]["name"] == "dopri5"
    assert d["failures"] == {} and (ds["reason"].values == Reason.SUCCESS).all()
    assert ds["theta_max"].attrs["vary"] == "theta_max_deg=20:60:3"
    assert not (tmp_path / "s.nc.parts").exists()  # the chunk store is removed after success
    # the fast (batch) path against the slow path: simulate() at two points
    for i, j in ((0, 0), (3, 2)):
        g = ROWING.replace(period=float(ds.period[i]), theta_max=float(ds.theta_max[j]))
        r = sw.simulate(sw.TRIDENT, g, model="sc", strokes=3)
        assert float(ds["mean_speed_m_s"][i, j]) == pytest.approx(r.metrics["mean_speed_m_s"], rel=1e-9, abs=1e-12)


def test_invalid_combinations_are_failed_points_not_gaps():
    ev = SwimEvaluator(
        sw.GAITS["sinusoid"],
        sw.TRIDENT,
        (resolve("theta_offset_deg", sw.GAITS["sinusoid"], sw.TRIDENT),),
        model="sc",
        strokes=2,
    )
    b = ev({"theta_offset": np.radians([0.0, 80.0])})  # 80 + 39 deg > the 90 deg joint range
    m, ok, msg = b.metrics, b.ok, b.message
    assert ok.tolist() == [True, False] and "invalid parameters" in msg[1] and math.isnan(m["mean_speed_m_s"][1])
    assert b.reasons == (Reason.SUCCESS, Reason.BAD_INPUT) and b.failures() == {"bad_input": 1}
    assert b.info["model"] == "swimmer.sc" and b.info["solver"]["name"] == "dopri5"


def test_unpacking_the_old_evaluator_tuple_still_works_and_warns():
    ev = SwimEvaluator(ROWING, sw.TRIDENT, (resolve("period", ROWING, sw.TRIDENT),), model="sc", strokes=2)
    b = ev({"period": np.array([1.0, 2.0])})
    with pytest.warns(AquaromDeprecationWarning, match="unpacking SwimEvaluator"):
        m, ok, msg = b
    np.testing.assert_array_equal(m["mean_speed_m_s"], b.metrics["mean_speed_m_s"])
    assert ok.tolist() == [True, True] and msg == ["", ""]


def test_loose_solver_options_are_deprecated_for_a_solver_object():
    t = (resolve("period", ROWING, sw.TRIDENT),)
    with pytest.warns(AquaromDeprecationWarning, match="solver=Dopri5"):
        old = SwimEvaluator(ROWING, sw.TRIDENT, t, strokes=2, options={"rtol": 1e-8, "samples_per_stroke": 50})
    new = SwimEvaluator(ROWING, sw.TRIDENT, t, strokes=2, solver=Dopri5(rtol=1e-8), options={"samples_per_stroke": 50})
    assert old.solver == new.solver and dict(old.options) == {"samples_per_stroke": 50}
    assert old.describe() == new.describe() and new.describe()["solver"]["rtol"] == 1e-8
    pts = {"period": np.array([1.2])}
    np.testing.assert_array_equal(old(pts).metrics["mean_speed_m_s"], new(pts).metrics["mean_speed_m_s"])
    # the tolerance reaches the integrator: a looser one gives a (slightly) different number
    loose = SwimEvaluator(
        ROWING, sw.TRIDENT, t, strokes=2, solver=Dopri5(rtol=1e-3), options={"samples_per_stroke": 50}
    )
    assert loose(pts).metrics["mean_speed_m_s"][0] != new(pts).metrics["mean_speed_m_s"][0]


def test_sweep_cli_counts_failed_points_by_cause(wb, tmp_path):
    """A sinusoid whose offset + amplitude leaves the joint range is a bad_input point, counted and kept."""
    out = tmp_path / "sin.nc"
    d = wb.json("sweep", "--gait", "sinusoid", "--vary", "theta_offset_deg=0:80:3", "--strokes", "2", "--out", out)
    ds = open_dataset(out)
    bad = ds["reason"].values == Reason.BAD_INPUT
    assert bad.sum() >= 1 and not bad.all()
    assert d["failures"] == {"bad_input": int(bad.sum())} == json.loads(ds.attrs["failures_json"])
    assert all("invalid parameters" in m for m in ds["message"].values[bad])
    code, o, e = wb(
        "sweep", "--gait", "sinusoid", "--vary", "theta_offset_deg=0:80:3", "--strokes", "2", "--out", tmp_path / "b.nc"
    )
    assert code == 0 and f"bad_input: {int(bad.sum())}" in e


@pytest.mark.parametrize(
    "args, match",
    [
        (["--vary", "stroke_rate=1:2:3"], "unknown parameter 'stroke_rate'"),
        (["--vary", "period=2:1:3"], "inverted"),
        (["--vary", "duty=0.2:0.2:4"], "empty range"),
        (["--vary", "duty=0:0.5:3"], "duty"),
        (
            ["--vary", "period=0.5:5:40000", "--vary", "duty=0.15:0.85:40000", "--max-memory", "1G"],
            "1,600,000,000 points",
        ),
        (["--vary", "period=1:2:3", "--metric", "speed"], "not a swimmer metric"),
    ],
)
def test_sweep_bad_input_writes_nothing(wb, tmp_path, args, match):
    out = tmp_path / "bad.nc"
    code, o, e = wb("sweep", *args, "--out", out)
    assert code == 2 and match in e
    assert not out.exists() and not (tmp_path / "bad.nc.parts").exists()


def test_optimize_cli_on_the_model(wb, tmp_path):
    d = wb.json(
        "optimize",
        "--param",
        "period=0.5:3",
        "--param",
        "duty=0.15:0.85",
        "--metric",
        "mean_speed_m_s",
        "--strokes",
        "4",
        "--max-evals",
        "40",
        "--plot",
        tmp_path / "c.png",
    )
    x = d["x"]
    assert 0.5 <= x["period"] <= 3 and 0.15 <= x["duty"] <= 0.85 and d["n_evals"] <= 40
    r = sw.simulate(sw.TRIDENT, ROWING.replace(**x), model="sc", strokes=4)
    assert d["value"] == pytest.approx(r.metrics["mean_speed_m_s"], rel=1e-9)
    assert (tmp_path / "c.png").exists()


def test_simulated_pool_is_the_model_plus_seeded_noise():
    res = sw.simulate(sw.TRIDENT, ROWING.replace(period=2.0, duty=0.3), model="sc", strokes=10)  # 10 strokes = 20 s
    along_link = SimulatedPool(noise_m=0.0, axis_deg=0.0).run({"period": 2.0, "duty": 0.3}, trial=1)
    assert along_link["value"] == pytest.approx(res.metrics["forward_displacement_m"], rel=1e-6, abs=1e-9)
    # by default "forward" is where the rowing preset travels: for the preset itself that is all of its displacement
    ref = sw.simulate(sw.TRIDENT, ROWING, model="sc", strokes=15)
    r = SimulatedPool(noise_m=0.0).run({}, trial=1)
    assert r["value"] > 0
    dx, dy = (float(np.interp(20.0, ref.t, ref[k])) - ref[k][0] for k in ("x", "y"))
    assert r["value"] == pytest.approx(math.hypot(dx, dy), rel=1e-9)
    noisy = SimulatedPool(noise_m=0.01, seed=3)
    a, b = noisy.run({"period": 2.0}, trial=5), noisy.run({"period": 2.0}, trial=5)
    assert a["value"] == b["value"] and a["noise"] != 0


@pytest.mark.slow
def test_whole_pool_optimisation_through_the_cli_killed_and_resumed(wb, tmp_path):
    """About 36 rehearsal trials through the CLI, killed with SIGKILL mid-way and resumed: same history."""
    db, ref = tmp_path / "pool.db", tmp_path / "ref.db"
    for p in (db, ref):
        wb.json("trial", "new", "--store", p, "--max-trials", "36")
    common = ["--noise-m", "0.01", "--seed", "11", "--speed-factor", "0.3"]
    proc = subprocess.Popen(
        [
            sys.executable,
            str(HERE / "run_workbench_cli.py"),
            "trial",
            "rehearse",
            "--store",
            str(db),
            "--trials",
            "36",
            *common,
            "--json",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    deadline, told = time.time() + 120, 0
    while time.time() < deadline and proc.poll() is None:
        try:
            with sqlite3.connect(db, timeout=5) as c:
                told = c.execute("SELECT COUNT(*) FROM tells").fetchone()[0]
        except sqlite3.OperationalError:
            pass
        if told >= 10:
            break
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    with TrialStore(db) as st:
        s = st.status()
    assert 10 <= s["trials_told"] < 36
    rest = wb.json("trial", "rehearse", "--store", db, "--trials", "36", *common)
    assert rest["trials_told"] == 36
    wb.json("trial", "rehearse", "--store", ref, "--trials", "36", *common)
    with TrialStore(db) as a, TrialStore(ref) as b:
        ha, hb = a.history(), b.history()
    cols = ["trial", "kind", "theta_offset", "theta_max", "period", "duty", "value", "status"]
    pd.testing.assert_frame_equal(ha[cols], hb[cols])
    assert ha["best_so_far"].iloc[-1] > ha["value"].iloc[0]  # the optimisation improved on its first trial
    st = wb.json("trial", "status", "--store", db)
    assert st["trials_told"] == 36 and st["best"]["value"] == pytest.approx(ha["value"].max())


def test_compare_recovers_the_speed_ratio_of_a_synthetic_recording(wb, tmp_path):
    g = ROWING
    m = model_recording(sw.TRIDENT, g, model="sc", strokes=10)
    rec = synthesize_recording(
        m.t,
        m.x,
        m.y,
        m.yaw,
        rate_hz=300,
        scale=1 / 4.0,
        noise_m=3e-4,
        noise_deg=0.2,
        dropout_fraction=0.02,
        gaps=[(5.0, 0.03)],
        seed=2,
    )
    path = rec.save(tmp_path / "rowing.csv")
    cmp = compare_recording(load_recording(path), sw.TRIDENT, g, model="sc", skip=1)
    assert cmp.speed_ratio == pytest.approx(4.0, rel=0.05)
    assert cmp.fit["forward"]["shape_fit_percent"] > 90
    d = wb.json("compare", path, "--model", "sc", "--gait", "rowing", "--skip", "1", "--plot", tmp_path / "c.png")
    assert d["speed_ratio_model_over_robot"] == pytest.approx(cmp.speed_ratio)
    assert d["info"]["recording_report"]["n_dropouts"] == int((~rec.valid).sum())
    assert set(d["fit"]) == {"forward", "lateral", "yaw"} and (tmp_path / "c.png").exists()
    code, o, e = wb("compare", tmp_path / "missing.csv")
    assert code == 2 and "no such recording" in e


def test_sweep_cli_on_a_dask_cluster_resumes_a_local_run(wb, tmp_path):
    """--scheduler tcp://...: the Dask path through the CLI, resuming chunks stored by a local run."""
    distributed = pytest.importorskip("distributed")
    out, store = tmp_path / "d.zarr", tmp_path / "parts"
    args = [
        "sweep",
        "--vary",
        "period=0.5:2:4",
        "--vary",
        "duty=0.2:0.6:3",
        "--strokes",
        "2",
        "--chunk-size",
        "3",
        "--store",
        store,
        "--keep-store",
    ]
    local = wb.json(*args, "--out", tmp_path / "local.nc", "--executor", "serial")
    import shutil

    from aquarom.sweeps import ChunkStore

    cs = ChunkStore.load(store)
    for i in sorted(cs.done())[2:]:  # keep two chunks, as if the local run had been killed
        (store / "chunks" / f"c{i:07d}.npz").unlink()
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, protocol="tcp", dashboard_address=None
    ) as cluster:
        d = wb.json(*args, "--out", out, "--scheduler", cluster.scheduler_address)
    assert d["run"]["executor"] == "dask" and d["run"]["points_resumed"] == 6 and d["run"]["points_this_run"] == 6
    a, b = open_dataset(tmp_path / "local.nc"), open_dataset(out)
    np.testing.assert_array_equal(a["mean_speed_m_s"].values, b["mean_speed_m_s"].values)
    assert local["points"] == 12
    shutil.rmtree(store, ignore_errors=True)
