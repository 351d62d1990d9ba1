"""M.S.D.F. penetration model (eq. 8, Fig. 4): analytic solutions, solver agreement, Table 1."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aquarom.errors import AquaromDeprecationWarning, ParameterError
from aquarom.integrate import ScipyIVP
from aquarom.quadruped.penetration import (
    PAPER_LOAD,
    PAPER_PENETRATION,
    PenetrationParams,
    SinusoidalLoad,
    penetration_volume,
    simulate_penetration,
    soil_mass,
    steady_velocity_amplitude,
    table1_metrics,
)
from aquarom.quadruped.soil import SOIL_PRESETS

CLAY = PenetrationParams.from_soil(SOIL_PRESETS["soft-clay"], friction="none")


def test_step_response_matches_closed_form():
    p = CLAY.replace(mass=0.5)
    W = 47.175
    load = SinusoidalLoad(bias=W, amplitude=0.0)
    r = simulate_penetration(p, load, duration=0.05, dt=1e-5)
    m, c, k = p.mass, p.damping, p.stiffness
    wn = math.sqrt(k / m)
    z = c / (2 * math.sqrt(k * m))
    assert z < 1  # underdamped case
    wd = wn * math.sqrt(1 - z * z)
    t = r.t
    u = W / k * (1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z) * np.sin(wd * t)))
    assert np.max(np.abs(r["u"] - u)) < 1e-9 * W / k


def test_steady_sinusoid_amplitude_matches_frequency_response():
    p = CLAY.replace(mass=0.5)
    load = SinusoidalLoad(bias=0.0, amplitude=2.0, frequency=300.0)
    r = simulate_penetration(p, load, duration=0.4, dt=2e-5)
    late = r.t > 0.3  # transient e^{-zeta wn t} gone
    amp = 0.5 * np.ptp(r["v"][late])
    assert amp == pytest.approx(steady_velocity_amplitude(p, load), rel=1e-3)


@pytest.mark.parametrize("params", [PAPER_PENETRATION, CLAY.replace(mass=0.2)], ids=["firm-mud", "soft-clay"])
def test_exact_solution_agrees_with_implicit_solvers(params):
    load = SinusoidalLoad(bias=47.175, amplitude=1.0, frequency=4.0, phase=0.3)
    ref = simulate_penetration(params, load, duration=0.2, dt=1e-3, x0=(1e-6, 0.0), solver="expm")
    for method in ("Radau", "LSODA"):
        r = simulate_penetration(
            params, load, duration=0.2, dt=1e-3, x0=(1e-6, 0.0), solver=ScipyIVP(method=method, rtol=1e-9, atol=1e-18)
        )
        assert r.info["backend"] == "reference" and r.info["solver"]["name"] == f"scipy:{method}"
        assert r.ok, r.message
        scale = np.max(np.abs(ref["u"]))
        assert np.max(np.abs(r["u"] - ref["u"])) < 1e-6 * scale


def test_paper_model_velocity_range_follows_from_damping():
    r = simulate_penetration(duration=3.0, dt=1e-3)
    m = table1_metrics(r)
    g = 1 - PAPER_PENETRATION.mu
    # damping-dominated: udot ~ (1 - mu) F(t) / c
    assert m.v_range == pytest.approx(2 * g * PAPER_LOAD.amplitude / PAPER_PENETRATION.damping, rel=1e-4)
    assert m.mean_velocity == pytest.approx(g * PAPER_LOAD.bias / PAPER_PENETRATION.damping, rel=1e-3)
    assert m.t_between == pytest.approx(math.pi / PAPER_LOAD.frequency, abs=2e-3)
    # the integral of the velocity is not the paper's v_range x 1.5 s
    w = r.t >= m.window[0]
    assert m.depth_integral == pytest.approx(np.trapezoid(r["v"][w], r.t[w]), rel=1e-6)
    assert m.depth_integral > 20 * m.depth_paper_method


def test_coulomb_friction_holds_a_load_below_mu_n():
    p = CLAY.replace(friction="coulomb", mu=0.62, normal_force=47.175, stiffness=0.0, damping=1.0)
    load = SinusoidalLoad(bias=20.0, amplitude=0.0)  # 20 N < mu N = 29.2 N
    r = simulate_penetration(p, load, duration=0.5, dt=1e-3, solver=ScipyIVP(method="Radau", rtol=1e-10, atol=1e-12))
    assert r.ok
    assert np.max(np.abs(r["v"])) <= p.velocity_threshold


def test_mass_and_bad_input():
    assert penetration_volume(0.031) == pytest.approx(4 * 0.031**3)
    assert soil_mass(1580.0) == pytest.approx(1580 * 4 * 0.031**3)
    with pytest.raises(ParameterError, match="expm"):
        simulate_penetration(PAPER_PENETRATION.replace(friction="coulomb"))
    with pytest.raises(ParameterError, match="damping"):
        PAPER_PENETRATION.replace(damping=-1.0)
    with pytest.raises(ParameterError, match="solver"):
        simulate_penetration(solver="euler")
    with pytest.raises(ParameterError, match="stiff"):
        simulate_penetration(solver=ScipyIVP(method="RK45"))
    with pytest.raises(ParameterError, match="duration = -1"):
        simulate_penetration(duration=-1.0)


def test_old_keywords_still_work_and_warn():
    load = SinusoidalLoad(bias=47.175, amplitude=1.0, frequency=4.0)
    new = simulate_penetration(
        CLAY, load, duration=0.1, dt=1e-3, solver=ScipyIVP(method="Radau", rtol=1e-9, atol=1e-18)
    )
    with pytest.warns(AquaromDeprecationWarning) as rec:
        old = simulate_penetration(CLAY, load, t_end=0.1, dt=1e-3, solver="radau", rtol=1e-9)
    assert {"t_end=" in str(w.message) for w in rec} == {True, False} and all(w.filename == __file__ for w in rec)
    np.testing.assert_array_equal(old.states, new.states)
    assert simulate_penetration(duration=0.2).info["model"] == "quadruped.penetration"


def test_the_papers_load_exceeds_the_bearing_limit_and_warns():
    """The paper's W_leg + F_e (48.2 N peak) on firm mud's F_limit = A_tip P_c = 26.2 N (eq. 7): 1.84 x."""
    import warnings

    from aquarom.errors import PhysicalLimitWarning
    from aquarom.quadruped.penetration import PAPER_LOAD, PAPER_PENETRATION, SinusoidalLoad, simulate_penetration
    from aquarom.quadruped.soil import FIRM_MUD, SOIL_PRESETS, TIP_AREA

    assert PAPER_PENETRATION.bearing_limit == pytest.approx(TIP_AREA * FIRM_MUD.bearing_pressure)
    with pytest.warns(
        PhysicalLimitWarning, match=r"peaks at 48.1\d N, above the bearing limit F_limit = 26.2 N of soil 'firm_mud'"
    ):
        r = simulate_penetration(duration=2.0, dt=1e-3)
    peak = float(np.max(r["force"]))
    assert r.info["bearing_limit_ratio_max"] == pytest.approx(peak / PAPER_PENETRATION.bearing_limit)
    assert peak == pytest.approx(PAPER_LOAD.bias + PAPER_LOAD.amplitude, rel=1e-4)
    light = SinusoidalLoad(bias=10.0, amplitude=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", PhysicalLimitWarning)
        r2 = simulate_penetration(PAPER_PENETRATION, light, duration=1.0)
    assert r2.info["bearing_limit_ratio_max"] < 1
    # another soil's limit comes with it
    clay = PAPER_PENETRATION.from_soil(SOIL_PRESETS["soft-clay"])
    assert clay.soil_name == "soft_clay" and clay.bearing_limit > 60
