"""Each multibody example runs (small sizes) and prints its numbers."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mujoco")

ROOT = Path(__file__).resolve().parents[3]
EXAMPLES = sorted((ROOT / "examples").glob("quadruped_multibody_*.py"))


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_runs(path):
    env = dict(os.environ, AQUAROM_EXAMPLE_SMALL="1", MPLBACKEND="Agg")
    p = subprocess.run([sys.executable, str(path)], capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "speed" in p.stdout


def test_there_are_examples():
    assert len(EXAMPLES) >= 2
