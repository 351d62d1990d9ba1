"""AQUA's simulate entry points refuse non-finite inputs and runs too large for memory before computing."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from aquarom.aqua import simulate, simulate_batch
from aquarom.errors import ParameterError


@pytest.mark.parametrize("v", [math.nan, math.inf, -math.inf])
def test_non_finite_inputs_are_refused_naming_the_parameter(v):
    with pytest.raises(ParameterError, match="^duration = "):
        simulate("pitch", 50.0, duration=v)
    with pytest.raises(ParameterError, match="^t0 = "):
        simulate("pitch", 50.0, duration=1.0, t0=v)
    with pytest.raises(ParameterError, match="^t0 = "):
        simulate_batch("pitch", np.zeros((1, 4)), t0=v)
    with pytest.raises(ParameterError, match=r"command\[1\] = "):
        simulate("pitch", [0.0, v, 1.0])


def test_a_batch_too_large_for_memory_is_refused_before_it_runs():
    t0 = time.perf_counter()
    cmds = np.broadcast_to(np.zeros(1), (4096, 5_000_000))  # a view: no memory behind it
    with pytest.raises(ParameterError, match=r"simulate_batch of 4096 runs x 5000000 steps would record about .*GiB"):
        simulate_batch("pitch", cmds)
    assert time.perf_counter() - t0 < 2.0


def test_the_step_cap_still_refuses_a_huge_duration():
    with pytest.raises(ParameterError, match="duration = 1e\\+09 s"):
        simulate("pitch", 50.0, duration=1e9)
