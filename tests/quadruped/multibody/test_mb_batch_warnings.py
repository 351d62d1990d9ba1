"""A run's warnings survive a worker process: simulate_batch and the design evaluator record them and warn
them again in the caller, naming the run (the paper's tip area puts every stance load above the soil's
bearing limit, so every walking run warns PhysicalLimitWarning)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from aquarom.errors import AquaromWarning, PhysicalLimitWarning
from aquarom.quadruped.multibody import StepOptions, simulate, simulate_batch
from aquarom.quadruped.multibody.design import GaitDesign

OPTS = StepOptions(dt=1e-3, log_dt=0.01, settle_time=0.2)


def _caught(fn, *args, **kwargs):
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        out = fn(*args, **kwargs)
    return out, w


@pytest.fixture(scope="module")
def single(walk_gait):
    return _caught(simulate, gait=walk_gait, duration=0.6, solver=OPTS, soil="firm_mud")


@pytest.mark.parametrize("workers", [2, 1])
def test_batch_warnings_reach_the_caller_from_worker_processes(walk_gait, single, workers):
    _, w_single = single
    expected = [str(x.message) for x in w_single if issubclass(x.category, PhysicalLimitWarning)]
    assert expected, "the single run should warn about the bearing limit"
    runs = [{"soil": "firm_mud"}, {"soil": "firm_mud", "duration": 0.4}]
    out, w = _caught(simulate_batch, runs, gait=walk_gait, duration=0.6, solver=OPTS, workers=workers)
    got = [x for x in w if issubclass(x.category, PhysicalLimitWarning)]
    # each run's warning once, prefixed with that run, from the worker's own text
    first = [str(x.message) for x in got if str(x.message).startswith("runs[0] (soil='firm_mud'): ")]
    assert first == [f"runs[0] (soil='firm_mud'): {m}" for m in expected]
    assert any(str(x.message).startswith("runs[1] (soil='firm_mud', duration=0.4): ") for x in got)
    assert all(x.filename == __file__ for x in got)  # pointed at the caller's line, not at batch.py
    # and the result carries them (JSON-able records)
    recs = out[0].info["warnings"]
    assert {"category": "aquarom.errors.PhysicalLimitWarning", "message": expected[0]} in recs
    assert np.array_equal(out[0].states, single[0].states)


def test_a_run_that_does_not_warn_carries_no_warnings(still_gait):
    out, w = _caught(
        simulate_batch, [{"soil": "firm_mud"}], gait=still_gait, duration=0.3, solver=OPTS, params="paper", workers=1
    )
    recs = out[0].info.get("warnings", [])
    assert len([x for x in w if issubclass(x.category, AquaromWarning)]) == len(recs)


def test_design_evaluator_warnings_reach_the_caller_from_worker_processes():
    ev = GaitDesign(base={"speed": 0.1}, soils=("firm-mud",), cycles=1, solver=StepOptions(settle_time=0.2), workers=2)
    res, w = _caught(ev, {"stride": np.array([0.06, 0.08])})
    assert res.ok.all(), res.message
    recs = [r for r in res.info["warnings"] if r["category"].endswith("PhysicalLimitWarning")]
    assert sorted({r["index"] for r in recs}) == [0, 1]
    assert recs[0]["point"] == {"stride": 0.06} and "bearing limit" in recs[0]["message"]
    got = [str(x.message) for x in w if issubclass(x.category, PhysicalLimitWarning)]
    assert len(got) == 1  # once per category, not once per point
    assert got[0].startswith("design point 0 (stride=0.06) (2 of 2 points warned")
    assert recs[0]["message"] in got[0]
    # an optimisation calls the evaluator once per point: the category is not warned again, still recorded
    res2, w2 = _caught(ev, {"stride": np.array([0.07])})
    assert not [x for x in w2 if issubclass(x.category, PhysicalLimitWarning)]
    assert any(r["category"].endswith("PhysicalLimitWarning") for r in res2.info["warnings"])


def test_the_smallest_motor_search_warns_each_category_once_over_its_evaluators():
    from aquarom.quadruped.multibody.design import smallest_motor_search

    rows, w = _caught(smallest_motor_search, 0.1, soils=("firm-mud", "soft-clay"), gaits=("walk",), quick=True)
    assert [r["soil"] for r in rows] == ["firm-mud", "soft-clay"] and all(r["evaluations"] == 2 for r in rows)
    got = [str(x.message) for x in w if issubclass(x.category, PhysicalLimitWarning)]
    assert len(got) == 1 and got[0].startswith("smallest_motor_search (2 such warning(s) over the search; the first)")


def _cli_sweep(tmp_path, points, executor, workers):
    """``aquarom quadruped sweep`` of ``points`` strides (0.06 to 0.08 m, 0.1 m/s, one cycle) in a subprocess,
    into ``tmp_path/<executor>.nc``; one chunk per point."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    src = str(Path(__file__).resolve().parents[3] / "src")
    env = {**os.environ, "NO_COLOR": "1"}
    env["PYTHONPATH"] = os.pathsep.join([src, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    args = ["quadruped", "sweep", "--vary", f"stride=0.06:0.08:{points}", "--set", "speed=0.1", "--cycles", "1"]
    args += ["--executor", executor, "--workers", str(workers), "--chunk-size", "1", "--out", f"{executor}.nc"]
    r = subprocess.run(
        [sys.executable, "-m", "aquarom.cli", *args], capture_output=True, text=True, env=env, cwd=tmp_path
    )
    assert r.returncode == 0, r.stderr
    return r


def test_an_evaluator_in_a_sweeps_worker_process_records_but_does_not_print(tmp_path):
    """In a sweep's worker process a warning would only reach that worker's stderr (raw, once per chunk): the
    evaluator records it in its result and prints nothing there; in the main process it warns once."""
    import re

    runs = {ex: _cli_sweep(tmp_path, 2, ex, 2).stderr for ex in ("processes", "serial")}
    # nothing raw from the workers: the sweep's summary shows the points' warnings (kept in OUT's 'warnings')
    lines = [ln for ln in runs["processes"].splitlines() if "warning" in ln.lower()]
    assert lines and all(re.match(r"warning: [12] of 2 points: PhysicalLimitWarning: ", ln) for ln in lines), lines
    assert not any(ln.startswith("warning: design point") for ln in lines)
    warned = [ln for ln in runs["serial"].splitlines() if ln.startswith("warning: design point 0 (stride=0.06)")]
    assert len(warned) == 1 and "bearing limit" in warned[0]


def test_a_threads_sweep_keeps_each_points_own_warnings(tmp_path):
    """The chunks of a ``threads`` executor record at once: each point keeps its own warning, as in a serial sweep
    (a ``warnings.catch_warnings`` recorder, not thread-safe, left two of these three points without theirs)."""
    from aquarom.sweeps import open_dataset

    texts = {}
    for executor in ("threads", "serial"):
        _cli_sweep(tmp_path, 3, executor, 3)
        texts[executor] = [str(v) for v in open_dataset(tmp_path / f"{executor}.nc")["warnings"].values]
    serial = texts["serial"]
    assert len(serial) == 3 and all(t.startswith("PhysicalLimitWarning: ") for t in serial), serial
    assert len(set(serial)) == 3  # each point's own load in its text
    assert texts["threads"] == serial
