"""Every quadruped example runs (against this checkout's ``src``)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize(
    "script,args",
    [
        ("quadruped_leg_kinematics.py", ["{tmp}"]),
        ("quadruped_seabed.py", []),
        ("quadruped_actuator_control.py", ["0.3"]),
    ],
)
def test_example_runs(script, args, tmp_path):
    argv = [a.format(tmp=tmp_path) for a in args]
    p = subprocess.run(
        [sys.executable, str(ROOT / "examples" / script), *argv],
        capture_output=True,
        text=True,
        timeout=300,
        env={"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin", "PYTHONPATH": str(ROOT / "src")},
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip()
    if script == "quadruped_leg_kinematics.py":
        assert (tmp_path / "quadruped_workspace.png").stat().st_size > 1000
        assert "outside the workspace" in p.stdout
