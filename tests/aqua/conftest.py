"""Shared fixtures of the AQUA tests: small synthetic experiments, built once per session."""

from __future__ import annotations

import pytest

from aquarom.aqua.logs import experiment_from_arrays
from aquarom.aqua.params import preset
from aquarom.aqua.synth import synthesize


def make_experiment(
    model, seed, level=100.0, duration=12.0, rate_hz=100.0, kind="doublets", hold=(1.0, 2.0), noise=None
):
    df = synthesize(
        model, duration=duration, level=level, kind=kind, hold=hold, rate_hz=rate_hz, noise=noise, seed=seed
    )
    return experiment_from_arrays(df.time_s, df.command_pct, df.angle_deg, df.rate_deg_s, name=f"{model.axis}-{seed}")


@pytest.fixture(scope="session")
def pitch_logs():
    """Two estimation logs (100 % and 50 %) and one validation log of the pitch preset, 100 Hz, IMU noise."""
    m = preset("pitch")
    est = [make_experiment(m, 1, 100.0), make_experiment(m, 2, 50.0)]
    val = [make_experiment(m, 3, [50.0, 100.0], kind="levels")]
    return m, est, val
