"""The small-angle model without saturation against the analytic solution of the linear ODE.

With T_sat = inf, linear damping and a step of the command from 0 to u at t = 0, the
continuous-time model is

    theta(t) = theta_u (1 - exp(-t / tau)),   theta_u = u/100 theta_max
    I r' + C r = K1 theta + K2 theta_dot|theta_dot| + M_off
             = K1 theta_u (1 - e^{-t/tau}) + K2 (theta_u/tau)^2 sgn(u) e^{-2t/tau} + M_off

whose solution is a sum of exponentials (below). The sampled-data model converges
to it at first order in T (the filter's one-sample lead, the backward difference).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aquarom.aqua.params import AxisModel, Body, CommandFilter, FlipperMoment
from aquarom.aqua.simulation import simulate


def analytic(t, u, model):
    f, b = model.flipper, model.body
    lam = b.c1 / b.inertia
    tau = model.filter.tau
    th = u / 100.0 * model.surface_angle_max
    A = (f.k1 * th + f.m_off) / b.inertia
    B = -f.k1 * th / b.inertia
    D = f.k2 * (th / tau) ** 2 * math.copysign(1.0, u) / b.inertia
    a1, a2 = 1.0 / tau, 2.0 / tau
    el = np.exp(-lam * t)
    rate = A * (1 - el) / lam + B * (np.exp(-a1 * t) - el) / (lam - a1) + D * (np.exp(-a2 * t) - el) / (lam - a2)
    i_el = (1 - el) / lam
    angle = (
        A * (t / lam - i_el / lam)
        + B * ((1 - np.exp(-a1 * t)) / a1 - i_el) / (lam - a1)
        + D * ((1 - np.exp(-a2 * t)) / a2 - i_el) / (lam - a2)
    )
    return angle, rate


def model_with(period):
    return AxisModel(
        filter=CommandFilter(tau=0.3, period=period),
        flipper=FlipperMoment(k1=4.0, k2=2.5, t_sat=math.inf, m_off=0.02),
        body=Body(inertia=1.3, c1=6.0),
    )


@pytest.mark.parametrize("u", [100.0, 50.0, -75.0])
def test_matches_linear_ode_and_converges_first_order(u):
    errs = []
    for period in (0.001, 0.0005, 0.00025):
        m = model_with(period)
        res = simulate(m, float(u), duration=3.0)
        a, r = analytic(res.t, u, m)
        scale = np.max(np.abs(r))
        e = np.max(np.abs(res["rate"] - r)) / scale
        errs.append(e)
        assert np.max(np.abs(res["angle"] - a)) < 0.01 * np.max(np.abs(a))
    assert errs[0] < 0.01  # 1 % of the peak rate at T = 1 ms
    # first order in T: halving T halves the error
    assert 0.4 < errs[1] / errs[0] < 0.6
    assert 0.4 < errs[2] / errs[1] < 0.6


def test_rk4_body_step_is_exact_for_a_held_moment():
    # K1 = K2 = 0: only M_off acts, constant; the body ODE r' = (M - C r)/I has r = M/C (1 - e^{-lam t})
    m = AxisModel(flipper=FlipperMoment(k1=0.0, m_off=0.7), body=Body(inertia=0.8, c1=3.0))
    res = simulate(m, 0.0, duration=2.0)
    lam = 3.0 / 0.8
    t = res.t
    r = 0.7 / 3.0 * (1 - np.exp(-lam * t))
    ang = 0.7 / 3.0 * (t - (1 - np.exp(-lam * t)) / lam)
    assert np.max(np.abs(res["rate"] - r)) < 1e-12
    assert np.max(np.abs(res["angle"] - ang)) < 1e-12
    # the explicit-Euler option converges at first order only
    e = simulate(m, 0.0, duration=2.0, solver="euler")
    err = np.max(np.abs(e["rate"] - r))
    assert 1e-5 < err < 1e-3
