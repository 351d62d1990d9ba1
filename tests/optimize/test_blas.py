"""single_threaded_blas: every loaded OpenBLAS on one thread inside, the thread counts restored after.

Run in a subprocess with the OpenBLAS libraries set to two threads, so that there is something to restore
whatever the environment of the test run; nested and concurrent users (threads) keep the BLAS on one thread
until the last one leaves.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from aquarom.optimize.blas import blas_libraries, single_threaded_blas, with_single_threaded_blas

SRC = Path(__file__).resolve().parents[2] / "src"

SCRIPT = r"""
import json, threading
from aquarom.optimize.blas import _find, blas_libraries, single_threaded_blas

for _, set_threads in _find().values():  # two threads even where taskset or one core would cap them at one
    set_threads(2)

def counts():
    return sorted(set(blas_libraries().values()))

out = {"libraries": len(blas_libraries()), "before": counts()}
with single_threaded_blas():
    out["inside"] = counts()
    with single_threaded_blas():
        out["nested"] = counts()
    out["after_nested"] = counts()
out["after"] = counts()

# two threads: A enters, B enters, A leaves (B still inside: one thread), B leaves (restored)
a_in, b_in, a_out, b_go = (threading.Event() for _ in range(4))
seen = {}
def a():
    with single_threaded_blas():
        a_in.set(); b_in.wait()
    a_out.set()
def b():
    a_in.wait()
    with single_threaded_blas():
        b_in.set(); a_out.wait()
        seen["b_inside_after_a_left"] = counts()
ta, tb = threading.Thread(target=a), threading.Thread(target=b)
ta.start(); tb.start(); ta.join(); tb.join()
out.update(seen)
out["after_threads"] = counts()

try:
    with single_threaded_blas():
        raise KeyError("boom")
except KeyError:
    pass
out["after_exception"] = counts()
print(json.dumps(out))
"""


def test_one_thread_inside_and_restored_after():
    env = dict(os.environ, PYTHONPATH=str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env["OPENBLAS_NUM_THREADS"] = "2"
    proc = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    if out["libraries"] == 0:
        pytest.skip("no OpenBLAS loaded (another BLAS): nothing to control")
    before = out["before"]
    assert before == [2]
    assert out["inside"] == out["nested"] == out["after_nested"] == out["b_inside_after_a_left"] == [1]
    assert out["after"] == out["after_threads"] == out["after_exception"] == before


def test_the_decorator_keeps_the_function_and_runs_it_on_one_thread():
    def f(x: int) -> tuple[int, list[int]]:
        """Doc."""
        return 2 * x, sorted(set(blas_libraries().values()))

    g = with_single_threaded_blas(f)
    assert g.__doc__ == "Doc." and g.__name__ == "f" and g.__wrapped__ is f  # type: ignore[attr-defined]
    y, inside = g(3)
    assert y == 6
    assert inside in ([1], [])  # [] where the BLAS is not OpenBLAS
    with single_threaded_blas():
        assert set(blas_libraries().values()) <= {1}
