"""A fit's parameters and SSR do not depend on the BLAS thread count (bit for bit).

The case is the reproduction's linear+quadratic pitch fit (claim ``aqua.pitch.quadratic_one_set``,
the quadratic-damping robot's 30 s logs at 100 % and 50 %): its Levenberg-Marquardt stalls and SciPy's
trust-region finish takes SVDs of the tall Jacobian, whose last bits depended on how many threads
OpenBLAS ran them on (SSR 539.3 deg^2 on one thread, 563.6 deg^2 on two in the full run). The fit runs
in two subprocesses, ``OPENBLAS_NUM_THREADS=1`` and ``=2`` (and the loaded OpenBLAS libraries set to that
count, which the CPU affinity of ``taskset`` would otherwise cap), which must print the same bits.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[3] / "src"

SCRIPT = r"""
import json, os
from aquarom.aqua.logs import experiment_from_arrays
from aquarom.aqua.params import PRESETS
from aquarom.aqua.synth import synthesize
from aquarom.aqua.identify import fit
from aquarom.optimize.blas import _find, blas_libraries

def log(seed, level):
    df = synthesize(PRESETS["pitch-quadratic"], duration=30.0, level=level, kind="doublets", hold=(1.0, 2.0),
                    gap=(0.5, 1.5), rate_hz=100.0, seed=seed)
    return experiment_from_arrays(df.time_s, df.command_pct, df.angle_deg, df.rate_deg_s, name=f"q-{seed}")

# the thread count asked for, also where the CPU affinity (taskset) or a one-core machine would cap OpenBLAS at one
for _, set_threads in _find().values():
    set_threads(int(os.environ["OPENBLAS_NUM_THREADS"]))
threads = sorted(set(blas_libraries().values()))
start = PRESETS["pitch"].replace(**{"body.c1": 7.33, "flipper.k1": 6.12, "flipper.k2": 12.9,
                                    "flipper.t_sat": 2.57, "flipper.m_off": -0.0142})
r = fit([log(11, 100.0), log(12, 50.0)], start, damping="linear+quadratic", split_damping=False, multistart=False)
print(json.dumps({
    "threads": threads,
    "message": r.optimizer["message"],
    "ssr": float(r.ssr).hex(),
    "params": {p.name: float(p.value).hex() for p in r.estimates if p.free},
    "se": {p.name: float(p.se).hex() for p in r.estimates if p.free},
}))
"""


def _run(threads: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env["OPENBLAS_NUM_THREADS"] = str(threads)
    proc = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_the_quadratic_damping_fit_is_the_same_on_one_and_two_blas_threads():
    one, two = _run(1), _run(2)
    if not one["threads"]:
        pytest.skip("no OpenBLAS loaded (another BLAS): its thread count is not controlled")
    assert one["threads"] == [1] and two["threads"] == [2]
    # the case goes through SciPy's trust-region finish (the thread-dependent part before the fix)
    assert "scipy trf" in one["message"]
    assert set(one["params"]) == {"c1", "c2", "k1", "k2", "t_sat", "m_off"}
    assert two["ssr"] == one["ssr"], (float.fromhex(one["ssr"]), float.fromhex(two["ssr"]))
    assert two["params"] == one["params"]
    assert two["se"] == one["se"]
    assert two["message"] == one["message"]
