"""The swimmer's simulate refuses, before integrating, run lengths that are not numbers or would not fit in memory."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from aquarom.errors import ParameterError
from aquarom.swimmer import TRIDENT, simulate, simulate_batch


@pytest.mark.parametrize("model", ["sc", "pf"])
def test_a_million_strokes_is_refused_at_once_with_the_remedy(model):
    t0 = time.perf_counter()
    with pytest.raises(ParameterError, match=r"strokes = 1000000 .* would record about [\d.]+ GiB.*fewer strokes"):
        simulate(TRIDENT, "rowing", model=model, strokes=1_000_000)
    assert time.perf_counter() - t0 < 2.0  # from the estimate: nothing integrated


def test_a_long_duration_is_refused_too_and_fewer_samples_fit():
    with pytest.raises(ParameterError, match=r"duration = 10000000.0 s .*samples_per_stroke"):
        simulate(TRIDENT, "rowing", duration=1e7)
    r = simulate(TRIDENT, "rowing", strokes=3, samples_per_stroke=10)  # ordinary runs are untouched
    assert r.ok and r.t.size == 31


@pytest.mark.parametrize(
    "kw", [{"strokes": math.nan}, {"strokes": math.inf}, {"duration": -math.inf}, {"duration": math.nan}]
)
def test_non_finite_run_length_is_a_parameter_error_naming_it(kw):
    name = next(iter(kw))
    with pytest.raises(ParameterError, match=rf"^{name} = "):
        simulate(TRIDENT, "rowing", **kw)
    with pytest.raises(ParameterError, match=name):
        simulate_batch(TRIDENT, "rowing", **{name: [1.0, kw[name]]})


def test_a_gait_function_returning_nan_is_refused():
    with pytest.raises(ParameterError, match="not a finite number"):
        simulate(TRIDENT, lambda t: np.full(2, math.nan), strokes=1, period=1.0)
