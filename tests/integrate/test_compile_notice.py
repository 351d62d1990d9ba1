"""The numba policy's compile notice: said once per process, only when a kernel is compiled (cold cache)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from aquarom.integrate import numba_settings as ns

SRC = Path(__file__).resolve().parents[2] / "src"
CHILD = (
    "from aquarom.aqua.catalog import example\n"
    "from aquarom.integrate import numba_settings as ns\n"
    "example(); example()\n"
    "print(ns.compiled_count())\n"
)


def _run(cache: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, env=env, timeout=600)


@pytest.mark.slow
def test_notice_once_on_a_cold_cache_and_never_on_a_warm_one(tmp_path):
    cold = _run(tmp_path)
    assert cold.returncode == 0, cold.stderr
    assert cold.stderr.count(ns.COMPILE_NOTICE) == 1
    assert int(cold.stdout.split()[-1]) > 0
    warm = _run(tmp_path)
    assert warm.returncode == 0, warm.stderr
    assert ns.COMPILE_NOTICE not in warm.stderr and int(warm.stdout.split()[-1]) == 0


def test_every_kernel_is_listed():
    before = len(ns.KERNELS)

    @ns.kernel
    def _twice(x: float) -> float:
        return 2.0 * x

    assert ns.KERNELS[-1] is _twice and len(ns.KERNELS) == before + 1
    ns.KERNELS.remove(_twice)
