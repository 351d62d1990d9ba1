"""Eq. (2), the command filter, against its closed-form step response."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aquarom.aqua.model import AxisState, filter_commands, pack, run_compiled, run_reference
from aquarom.aqua.params import AxisModel, CommandFilter, FlipperMoment


@pytest.mark.parametrize("tau, period", [(0.3, 0.001), (0.05, 0.002), (1.7, 0.0005)])
def test_step_response_closed_form(tau, period):
    # y(n) = a (x - y(n-1)) + y(n-1), y(-1) = 0, x = 1  =>  y(n) = 1 - (1 - a)^(n+1) = 1 - exp(-(n+1) T / tau)
    n = np.arange(3000)
    y = filter_commands(np.ones(n.size), tau=tau, period=period)
    exact = 1.0 - np.exp(-(n + 1) * period / tau)
    assert np.max(np.abs(y - exact)) < 1e-12
    assert CommandFilter(tau=tau, period=period).alpha == pytest.approx(1 - math.exp(-period / tau), rel=1e-14)


def test_kernel_filter_matches_closed_form_and_initial_state():
    model = AxisModel(flipper=FlipperMoment(k1=0.0))
    cmd = np.r_[np.full(700, 80.0), np.full(500, -30.0)]
    for out, *_ in (
        run_compiled(pack(model), cmd, AxisState(filter_pct=20.0)),
        run_reference(model, cmd, AxisState(filter_pct=20.0)),
    ):
        y = out[:, 0]
        a = model.filter.alpha
        n1 = np.arange(700)
        exact1 = 80.0 + (20.0 - 80.0) * (1 - a) ** (n1 + 1)
        assert np.max(np.abs(y[:700] - exact1)) < 1e-10
        n2 = np.arange(500)
        exact2 = -30.0 + (exact1[-1] + 30.0) * (1 - a) ** (n2 + 1)
        assert np.max(np.abs(y[700:] - exact2)) < 1e-10


def test_ninety_percent_time_is_tau_ln10():
    # the paper's filter reaches 90 % of a step after about tau ln 10 = 0.69 s
    y = filter_commands(np.ones(2000), tau=0.3, period=0.001)
    n90 = int(np.argmax(y >= 0.9))
    assert abs((n90 + 1) * 0.001 - 0.3 * math.log(10)) <= 0.001
