"""Everything a sweep or an optimisation carries to a worker unpickles and runs in a fresh interpreter (issue #17).

Each evaluator type of the library, and the chunk job a :class:`~aquarom.sweeps.Sweep` sends to
its workers, is pickled here, unpickled in a new ``python -c`` process whose path holds only the
library (no test directory, no CLI), called there, and its answer compared with the one computed
in this process.
"""

from __future__ import annotations

import math
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import aquarom
import aquarom.swimmer as sw
from aquarom.integrate import Dopri5
from aquarom.results import BatchResult
from aquarom.sweeps import Axis, Grid, Sweep, pointwise
from aquarom.swimmer.workbench import SwimEvaluator, resolve

SRC = Path(aquarom.__file__).resolve().parents[1]
ROWING = sw.GAITS["rowing"]

#: run in the fresh interpreter: unpickle, call, report what got imported
WORKER = r"""
import pickle, sys
with open(sys.argv[1], "rb") as fh:
    fn, arg = pickle.load(fh)
out = fn(arg)
loaded = sorted(m for m in sys.modules if m.startswith(("aquarom.cli", "tests", "conftest", "toymodels", "typer", "click"))
                or m == "aquarom.swimmer.workbench.cli")
with open(sys.argv[2], "wb") as fh:
    pickle.dump((out, loaded, sys.modules["aquarom"].__file__), fh)
"""


def run_fresh(tmp_path: Path, fn, arg):
    """``fn(arg)`` in a new interpreter with only the library on its path; returns ``(result, modules, aquarom file)``."""
    src, dst = tmp_path / "job.pkl", tmp_path / "out.pkl"
    src.write_bytes(pickle.dumps((fn, arg)))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONSTARTUP")}
    env["PYTHONPATH"] = str(SRC)
    r = subprocess.run(
        [sys.executable, "-c", WORKER, str(src), str(dst)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    return pickle.loads(dst.read_bytes())


def swim_period_duty(**kw):
    t = (resolve("period", ROWING, sw.TRIDENT), resolve("duty", ROWING, sw.TRIDENT))
    return SwimEvaluator(ROWING, sw.TRIDENT, t, strokes=2, threads=1, **kw)


def swim_angles_pf():
    g = sw.GAITS["rowing"]
    t = (resolve("theta_offset_deg", g, sw.TRIDENT), resolve("theta_max_deg", g, sw.TRIDENT))
    return SwimEvaluator(
        g,
        sw.TRIDENT,
        t,
        model="swimmer.pf",
        strokes=2,
        threads=1,
        axis=-math.pi / 2,
        solver=Dopri5(rtol=1e-7),
        options={"samples_per_stroke": 40},
    )


EVALUATORS = {
    "SwimEvaluator (sc)": (swim_period_duty, {"period": (0.5, 3.0), "duty": (0.15, 0.85)}),
    "SwimEvaluator (pf, axis, solver, options)": (
        swim_angles_pf,
        {"theta_offset": (0.0, 1.4), "theta_max": (0.1, 1.5)},
    ),
}


@pytest.mark.parametrize("name", list(EVALUATORS))
def test_sweep_chunk_job_runs_in_a_fresh_interpreter(tmp_path, name):
    make, bounds = EVALUATORS[name]
    ev = make()
    grid = Grid(tuple(Axis(k, np.linspace(lo, hi, 3)) for k, (lo, hi) in bounds.items()))
    sweep = Sweep(grid, evaluate=ev, metrics=list(ev.metrics), chunk_size=5)
    job = sweep.chunk_job()
    item = (1, 5, 9)  # the second chunk: points 5..8
    here = job(item)
    (i, there), loaded, where = run_fresh(tmp_path, job, item)
    assert Path(where).resolve().parent == (SRC / "aquarom").resolve()  # the library under test, nothing else
    assert loaded == []  # neither the CLI nor a test module was needed
    assert i == here[0] == 1
    for k in ev.metrics:
        np.testing.assert_array_equal(there.metrics[k], here[1].metrics[k])
    np.testing.assert_array_equal(there.reason, here[1].reason)
    assert there.message == here[1].message


@pytest.mark.parametrize("name", list(EVALUATORS))
def test_evaluator_itself_runs_in_a_fresh_interpreter(tmp_path, name):
    make, bounds = EVALUATORS[name]
    ev = make()
    points = {k: np.array([lo, hi]) for k, (lo, hi) in bounds.items()}
    here = ev(points)
    there, loaded, _ = run_fresh(tmp_path, ev, points)
    assert loaded == [] and isinstance(there, BatchResult)
    assert there.info["model"] == here.info["model"] and there.info["model"].startswith("swimmer.")
    for k in ev.metrics:
        np.testing.assert_array_equal(there.metrics[k], here.metrics[k])
    np.testing.assert_array_equal(there.reason, here.reason)


def test_pointwise_evaluator_runs_in_a_fresh_interpreter(tmp_path):
    ev = pointwise(dict, ["a", "missing"])  # any module-level function: here a builtin
    points = {"a": np.array([1.5, -2.0]), "b": np.array([0.0, 1.0])}
    there, loaded, _ = run_fresh(tmp_path, ev, points)
    assert loaded == []
    np.testing.assert_array_equal(there.metrics["a"], [1.5, -2.0])
    assert np.isnan(there.metrics["missing"]).all() and there.ok.all()


def test_the_optimizer_evaluator_of_the_cli_is_a_library_object():
    """What `aquarom swimmer sweep|optimize` hands to workers is the library's SwimEvaluator."""
    from aquarom.swimmer.workbench import evaluators

    ev = swim_period_duty()
    assert type(ev).__module__ == evaluators.__name__
    assert type(pickle.loads(pickle.dumps(ev))) is SwimEvaluator
