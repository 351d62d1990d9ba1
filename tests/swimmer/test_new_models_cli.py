"""The hybrid and Lighthill models through the CLI (subprocesses) and simulate_batch."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from aquarom.integrate import ScipyIVP
from aquarom.swimmer import TRIDENT, simulate, simulate_batch
from aquarom.swimmer.gaits import SinusoidGait

SRC = str(Path(__file__).resolve().parents[2] / "src")


def _cli(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run(
        [sys.executable, "-m", "aquarom.cli", *args], capture_output=True, text=True, env=env, timeout=600
    )


def test_cli_runs_the_hybrid_on_the_compiled_backend_by_default():
    p = _cli("swimmer", "simulate", "--model", "hybrid", "--gait", "sinusoid-2hz", "--strokes", "1", "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["status"] == "success" and d["backend"] == "compiled"
    assert d["metrics"]["drag_dissipation_j"] > 0


def test_cli_refuses_a_bad_backend_for_the_hybrid():
    p = _cli("swimmer", "simulate", "--model", "hybrid", "--backend", "gpu", "--strokes", "1")
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and "backend" in lines[0]
    assert "Traceback" not in p.stderr


def test_cli_runs_lighthill_on_the_reference_backend():
    p = _cli(
        "swimmer",
        "simulate",
        "--model",
        "lighthill",
        "--backend",
        "reference",
        "--gait",
        "sinusoid-2hz",
        "--strokes",
        "1",
        "--json",
    )
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["status"] == "success"
    assert d["metrics"]["drag_dissipation_j"] > 0


def test_batch_equals_single_for_the_reference_only_models():
    gaits = [SinusoidGait(period=0.5), SinusoidGait(theta_offset=0.2, period=0.5)]
    opts = ScipyIVP(rtol=1e-8, atol=1e-10)
    p = TRIDENT.replace(added_mass_coupling="decoupled")
    for model in ("lighthill", "hybrid"):
        b = simulate_batch(p, gaits, model=model, backend="reference", strokes=1, samples_per_stroke=10, solver=opts)
        for k, g in enumerate(gaits):
            s = simulate(p, g, model=model, backend="reference", strokes=1, samples_per_stroke=10, solver=opts)
            assert np.isclose(b.metrics["forward_displacement_m"][k], s.metrics["forward_displacement_m"], rtol=1e-12)
            assert np.isclose(b.metrics["positive_work_j"][k], s.metrics["positive_work_j"], rtol=1e-12)
        assert b.metrics["forward_displacement_m"][0] != b.metrics["forward_displacement_m"][1]
