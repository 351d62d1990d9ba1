"""The sweep driver: executors agree, failures are kept, stores resume, output files explain themselves."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from aquarom.errors import ParameterError, StoreError
from aquarom.results import Reason
from aquarom.sweeps import ChunkStore, Sweep, SweepInterrupted, counts, heatmap, open_dataset, pointwise, save_dataset

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from toymodels import bowl, bowl_batch  # noqa: E402

AXES = {"a": np.linspace(-3, 3, 31), "b": np.linspace(-4, 0, 21)}


def exact(ds):
    A, B = np.meshgrid(ds["a"].values, ds["b"].values, indexing="ij")
    bad = (A > 2.5) & (B > -1)
    return np.where(bad, np.nan, (A - 1) ** 2 + 3 * (B + 2) ** 2), bad


@pytest.mark.parametrize("executor", ["serial", "threads", "processes"])
def test_every_executor_gives_the_closed_form(executor):
    sw = Sweep(AXES, evaluate=pointwise(bowl, ["f", "g"]), metrics=["f", "g"], chunk_size=50)
    ds = sw.run(executor=executor, workers=2)
    f, bad = exact(ds)
    np.testing.assert_allclose(ds["f"].values, f, rtol=0, atol=1e-12)
    # failed points are kept, never dropped: status 2, NaN metric, the reason
    assert (ds["status"].values == 2).sum() == bad.sum() > 0
    assert np.all(np.isnan(ds["f"].values[bad]))
    assert all("blew up" in m for m in ds["message"].values[bad])
    assert ds.attrs["n_failed"] == bad.sum() and ds.attrs["n_pending"] == 0


def test_pointwise_and_batch_agree():
    a = Sweep(AXES, evaluate=pointwise(bowl, ["f", "g"]), metrics=["f", "g"]).run()
    b = Sweep(AXES, evaluate=bowl_batch, metrics=["f", "g"], chunk_size=17).run(executor="threads")
    np.testing.assert_array_equal(a["status"].values, b["status"].values)
    np.testing.assert_allclose(a["g"].values, b["g"].values, equal_nan=True)


def test_store_resumes_and_recomputes_nothing(tmp_path):
    calls = []

    def counting(points):
        calls.append(len(points["a"]))
        return bowl_batch(points)

    store = tmp_path / "s"
    sw = Sweep(AXES, evaluate=counting, metrics=["f", "g"], chunk_size=100, inputs={"model": "bowl"})
    part = sw.run(store, max_chunks=3, executor="serial")
    assert counts(part) == {"pending": 651 - 300, "success": 300, "failed": 0}  # the first 300 points have a <= 0.
    assert len(ChunkStore.load(store).done()) == 3
    calls.clear()
    ds = sw.run(store)
    assert sum(calls) == 651 - 300  # only the pending points were evaluated
    f, _ = exact(ds)
    np.testing.assert_allclose(ds["f"].values, f, equal_nan=True)
    calls.clear()
    sw.run(store)  # a complete store: nothing to do
    assert calls == []


def test_different_grid_in_the_same_store_is_refused(tmp_path):
    store = tmp_path / "s"
    Sweep(AXES, evaluate=bowl_batch, metrics=["f", "g"]).run(store, max_chunks=1)
    other = {"a": np.linspace(-3, 3, 11), "b": AXES["b"]}
    with pytest.raises(StoreError) as e:
        Sweep(other, evaluate=bowl_batch, metrics=["f", "g"]).run(store)
    assert "different sweep" in str(e.value) and "axis 'a'" in str(e.value) and "31 values" in str(e.value)
    with pytest.raises(StoreError, match="inputs differ in model"):
        Sweep(AXES, evaluate=bowl_batch, metrics=["f", "g"], inputs={"model": "pf"}).run(store)


def test_too_large_grid_is_refused_before_anything_is_written(tmp_path):
    store = tmp_path / "never"
    sw = Sweep({"a": np.arange(20000.0), "b": np.arange(20000.0)}, evaluate=bowl_batch, metrics=["f", "g"])
    with pytest.raises(ParameterError, match="400,000,000 points"):
        sw.run(store, memory_limit=1 << 30)
    assert not store.exists()


def test_evaluator_errors_are_reported_and_finished_chunks_kept(tmp_path):
    n = {"calls": 0}

    def flaky(points):
        n["calls"] += 1
        if n["calls"] == 3:
            raise RuntimeError("bug in the model")
        return bowl_batch(points)

    store = tmp_path / "s"
    with pytest.raises(Exception, match="bug in the model"):
        Sweep(AXES, evaluate=flaky, metrics=["f", "g"], chunk_size=100).run(store, executor="serial")
    assert len(ChunkStore.load(store).done()) == 2


def test_contract_violations_are_clear():
    def wrong(points):
        return {"f": np.zeros(3)}, np.ones(3, bool), [""] * 3

    with pytest.raises(Exception, match="did not return metric"):
        Sweep(AXES, evaluate=wrong, metrics=["f", "g"]).run()


def test_keyboard_interrupt_keeps_finished_chunks(tmp_path):
    n = {"calls": 0}

    def interrupted(points):
        n["calls"] += 1
        if n["calls"] == 4:
            raise KeyboardInterrupt
        return bowl_batch(points)

    store = tmp_path / "s"
    with pytest.raises(SweepInterrupted) as e:
        Sweep(AXES, evaluate=interrupted, metrics=["f", "g"], chunk_size=50).run(store, executor="serial")
    assert e.value.done == 150 and "resume" in str(e.value)
    assert len(ChunkStore.load(store).done()) == 3


def test_progress_reports_done_failed_and_eta():
    seen = []
    Sweep(AXES, evaluate=bowl_batch, metrics=["f", "g"], chunk_size=100).run(progress=seen.append)
    assert seen[0].done == 0 and seen[-1].done == 651 and seen[-1].total == 651
    n_bad = int(((AXES["a"][:, None] > 2.5) & (AXES["b"][None, :] > -1)).sum())
    assert n_bad == 3 * 5  # a in {2.6, 2.8, 3.0} x b in {-0.8, ..., 0}
    assert seen[-1].failed == n_bad
    assert all(s2.done >= s1.done for s1, s2 in zip(seen, seen[1:]))
    assert np.isfinite(seen[1].eta) and seen[-1].eta == 0


def test_kill_minus_9_then_resume(tmp_path):
    """A sweep killed with SIGKILL mid-way resumes; no stored chunk is recomputed."""
    store = tmp_path / "s"
    log = tmp_path / "log.txt"
    env = {**os.environ, "TOY_LOG": str(log), "TOY_SLEEP": "0.15"}
    script = str(HERE / "run_toy_sweep.py")
    p = subprocess.Popen(
        [sys.executable, script, str(store), "serial"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    deadline = time.time() + 60
    while time.time() < deadline:
        if (store / "chunks").exists() and len(list((store / "chunks").glob("c*.npz"))) >= 5:
            break
        time.sleep(0.02)
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    stored = ChunkStore.load(store).done()
    assert 5 <= len(stored) < 33
    first_run = log.read_text().splitlines()
    log.write_text("")
    r = subprocess.run(
        [sys.executable, script, str(store), "threads"],
        env={**env, "TOY_SLEEP": "0"},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    second_run = log.read_text().splitlines()
    cs = ChunkStore.load(store)
    ranges = cs.chunk_ranges()
    pts = cs.grid.points()
    stored_starts = {(repr(pts["a"][ranges[i][0]]), repr(pts["b"][ranges[i][0]])) for i in stored}
    second_starts = {tuple(line.split()[:2]) for line in second_run}
    assert not stored_starts & second_starts  # nothing stored was recomputed
    assert len(second_run) == len(ranges) - len(stored)
    assert len(first_run) >= len(stored)
    m, reason, _ = cs.assemble()
    assert (reason != Reason.NOT_RUN).all()  # every point computed (none pending)


@pytest.mark.parametrize("suffix", [".nc", ".zarr"])
def test_saved_file_explains_itself(tmp_path, suffix):
    sw = Sweep(
        AXES,
        evaluate=bowl_batch,
        metrics=["f", "g"],
        metric_units={"f": "m"},
        units={"a": "s"},
        inputs={"model": "bowl", "strokes": 10},
    )
    ds = sw.run()
    path = save_dataset(ds, tmp_path / f"out{suffix}")
    back = open_dataset(path)
    np.testing.assert_array_equal(back["status"].values, ds["status"].values)
    np.testing.assert_allclose(back["f"].values, ds["f"].values, equal_nan=True)
    assert back["f"].attrs["units"] == "m" and back["a"].attrs["units"] == "s"
    assert json.loads(back.attrs["inputs_json"]) == {"model": "bowl", "strokes": 10}
    assert back["status"].attrs["flag_meanings"] == "pending success failed"
    assert "blew up" in str(back["message"].values.ravel()[-1])
    assert back.attrs["n_failed"] == ds.attrs["n_failed"]


def test_heatmap_draws_failed_points():
    ds = Sweep(AXES, evaluate=bowl_batch, metrics=["f", "g"]).run()
    ax = heatmap(ds, "f", x="a", y="b", optimum={"a": 1.0, "b": -2.0})
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert f"failed ({ds.attrs['n_failed']})" in labels
    # the failed cells are painted (a second mesh), not left blank
    assert len(ax.collections) >= 2
    with pytest.raises(ParameterError, match="not a sweep axis"):
        heatmap(ds, "f", x="a", y="c")
    with pytest.raises(ParameterError, match="metrics: f, g"):
        heatmap(ds, "h", x="a", y="b")
    assert ax.figure.canvas.manager is None  # a plain Figure (aquarom.plotting), not one of pyplot's


def test_auto_executor_is_processes_for_python_points_and_threads_for_batches():
    a = Sweep(AXES, evaluate=pointwise(bowl, ["f", "g"]), metrics=["f", "g"], chunk_size=200).run(workers=2)
    b = Sweep(AXES, evaluate=bowl_batch, metrics=["f", "g"], chunk_size=200).run(workers=2)
    assert json.loads(a.attrs["run_json"])["executor"] == "processes"
    assert json.loads(b.attrs["run_json"])["executor"] == "threads"
    np.testing.assert_allclose(a["f"].values, b["f"].values, equal_nan=True)
