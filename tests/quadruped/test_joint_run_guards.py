"""The joint loop's simulate refuses, before running, horizons too long to record."""

from __future__ import annotations

import time

import pytest

from aquarom.errors import ParameterError
from aquarom.quadruped import simulate_joint
from aquarom.quadruped.joint import SAMPLE_BYTES


def test_a_horizon_too_large_for_memory_is_refused_at_once():
    # 2e7 controller periods of 10 ms: under the 5e7-period cap, over the 2 GiB memory limit
    t0 = time.perf_counter()
    with pytest.raises(ParameterError, match=r"duration = 200000 .* would record about [\d.]+ GiB.*shorter"):
        simulate_joint("paper", "q1", duration=2e5)
    assert time.perf_counter() - t0 < 2.0
    assert 2e7 * SAMPLE_BYTES > 2 * 1024**3  # the figure the refusal rests on


def test_the_period_cap_and_ordinary_runs():
    with pytest.raises(ParameterError, match="at most 5e7"):
        simulate_joint("paper", "q1", duration=1e9)
    r = simulate_joint("paper", "q1", cycles=0.05)
    assert r.ok and r.t.size > 2
