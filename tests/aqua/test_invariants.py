"""Symmetry, scale invariance, torque limit and steady state: properties the model must have."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aquarom.aqua.characterization import saturation_command
from aquarom.aqua.model import AxisState, flipper_moment, steady_state, surface_update
from aquarom.aqua.params import AxisModel, Body, FlipperMoment, preset
from aquarom.aqua.simulation import simulate, step_command

SEQ = np.r_[np.zeros(100), np.full(900, 80.0), np.full(700, -35.0), np.full(600, 100.0), np.zeros(1200)]


@pytest.mark.parametrize("name", ["pitch", "roll", "pitch-quadratic"])
def test_signed_transient_mirrors(name):
    m = preset(name).replace(**{"flipper.retraction_gain": 0.6})
    a = simulate(m, SEQ)
    b = simulate(m, -SEQ)
    assert np.max(np.abs(a["angle"] + b["angle"])) < 1e-12 * max(1.0, np.max(np.abs(a["angle"])))
    assert np.max(np.abs(a["moment"] + b["moment"])) < 1e-12 * np.max(np.abs(a["moment"]))


def test_offset_breaks_symmetry_only_through_the_offset():
    m = preset("yaw")
    a = simulate(m, SEQ)
    b = simulate(m.replace(**{"flipper.m_off": -m.flipper.m_off}), -SEQ)
    assert np.max(np.abs(a["angle"] + b["angle"])) < 1e-12 * np.max(np.abs(a["angle"]))


def test_literal_theta_dot_squared_is_not_odd():
    m = preset("pitch").replace(**{"flipper.transient": "literal", "flipper.saturation": "clip"})
    a = simulate(m, SEQ)
    b = simulate(m, -SEQ)
    asym = np.max(np.abs(a["angle"] + b["angle"])) / np.max(np.abs(a["angle"]))
    assert asym > 0.05  # the negative command is not the mirror image
    # taken literally the transient moment pushes the same way for both signs of the command:
    # right after a step to -100 % the body starts turning the wrong (positive) way
    up = simulate(m, step_command(100.0), duration=1.0)
    down = simulate(m, step_command(-100.0), duration=1.0)
    assert up["moment"][0] > 0 and down["moment"][0] > 0
    assert up["rate"][50] > 0 and down["rate"][50] > 0
    assert down["rate"][-1] < 0  # it turns round once the transient has decayed


def test_scaling_all_moment_parameters_leaves_the_response_unchanged():
    m = preset("yaw").replace(**{"body.c2": 0.7, "flipper.k2": 0.3})
    for f in (0.01, 3.7, 250.0):
        a = simulate(m, SEQ)
        b = simulate(m.scaled(f), SEQ)
        assert np.max(np.abs(a["angle"] - b["angle"])) < 1e-10 * np.max(np.abs(a["angle"]))
        assert m.scaled(f).normalised() == pytest.approx(m.normalised(), rel=1e-12)


@pytest.mark.parametrize("form", ["small_angle", "full"])
def test_feedback_limits_the_moment_and_slows_the_surface(form):
    m = preset("pitch").replace(**{"flipper.form": form, "flipper.t_sat": 0.6 * preset("pitch").flipper.t_sat})
    res = simulate(m, SEQ)
    t_sat = m.flipper.t_sat
    assert np.max(np.abs(res["moment"])) <= t_sat * (1 + 1e-12)
    # where the limit acts the moment is exactly +-T_sat and the surface lags its command
    sat = np.abs(np.abs(res["moment"]) - t_sat) < 1e-9 * t_sat
    assert sat.sum() > 100
    lag = np.abs(res["surface"]) < np.abs(res["surface_command"]) - 1e-9
    assert np.any(lag & sat)
    # the moment of the surface actually taken is the limit (the solve is exact)
    th = res["surface"]
    i = np.nonzero(sat)[0][:50]
    for k in i:
        assert abs(abs(flipper_moment(th[k], th[k - 1], m)) - t_sat) < 1e-9 * t_sat


def test_clip_reading_follows_the_filter():
    m = preset("pitch").replace(**{"flipper.saturation": "clip", "flipper.t_sat": 1.0})
    res = simulate(m, SEQ)
    assert np.max(np.abs(res["surface"] - res["surface_command"])) < 1e-15
    assert np.max(np.abs(res["moment"])) <= 1.0 + 1e-12


def test_surface_update_pushes_back_when_over_extended():
    m = AxisModel(flipper=FlipperMoment(k1=2.0, k2=1.0, t_sat=0.5))
    # at theta_prev = 0.4 the static moment 0.8 already exceeds T_sat: the motor is back-driven to K1 theta = T_sat-ish
    th, mom = surface_update(0.45, 0.4, m)
    assert th < 0.4 and mom == pytest.approx(0.5)
    assert flipper_moment(th, 0.4, m) == pytest.approx(0.5, rel=1e-12)


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"body.c2": 3.0},
        {"flipper.t_sat": 0.4},
        {"flipper.form": "full", "flipper.t_sat": 0.4},
        {"flipper.saturation": "clip", "flipper.t_sat": 0.4},
        {"flipper.m_off": -0.05},
        {"flipper.dead_band": 0.05},
        {"flipper.dead_band": 0.05, "flipper.t_sat": 0.4},
        {"flipper.dead_band": 0.05, "flipper.t_sat": 0.4, "flipper.form": "full"},
    ],
)
@pytest.mark.parametrize("u", [30.0, -100.0])
def test_steady_state_formula_matches_simulation(changes, u):
    m = AxisModel(flipper=FlipperMoment(k1=1.5, k2=0.8), body=Body(c1=2.5)).replace(**changes)
    res = simulate(m, u, duration=12.0)
    ss = steady_state(m, u)
    assert res["rate"][-1] == pytest.approx(ss["rate"], rel=1e-9, abs=1e-12)
    assert res["surface"][-1] == pytest.approx(ss["surface"], rel=1e-9, abs=1e-12)
    assert res["moment"][-1] == pytest.approx(ss["moment"], rel=1e-9, abs=1e-12)


def test_saturation_makes_the_steady_rate_flat_above_the_knee():
    m = preset("yaw")
    knee = saturation_command(m)
    assert knee == pytest.approx(75.0, abs=1e-6)
    r = [steady_state(m, c)["rate"] - steady_state(m, 0)["rate"] for c in (25, 50, 75, 90, 100)]
    assert r[1] == pytest.approx(2 * r[0], rel=1e-12) and r[2] == pytest.approx(3 * r[0], rel=1e-12)
    assert r[3] == pytest.approx(r[2], rel=1e-12) and r[4] == pytest.approx(r[2], rel=1e-12)


def test_retraction_gain_changes_only_the_return():
    base = preset("pitch")
    weak = base.replace(**{"flipper.retraction_gain": 0.3})
    cmd = step_command(0.0, at=1.5, before=60.0)  # hold 60 %, then back to zero
    a = simulate(base, cmd, duration=3.0, initial="steady")
    b = simulate(weak, cmd, duration=3.0, initial="steady")
    i = int(round(1.5 / base.filter.period))
    assert np.allclose(a["rate"][:i], b["rate"][:i])
    assert not np.allclose(a["rate"][i:], b["rate"][i:])
    # weaker retraction moment: the body keeps turning longer after the command returns to zero
    assert b["angle"][-1] > a["angle"][-1]


def test_initial_state_steady_has_no_transient():
    m = preset("roll")
    res = simulate(m, 40.0, duration=1.0, initial="steady")
    assert np.max(np.abs(res["rate"] - steady_state(m, 40.0)["rate"])) < 1e-12
    st = res.info["initial_state"]
    assert st["filter_pct"] == 40.0 and isinstance(AxisState(**st), AxisState)
    assert math.isclose(res["angle"][-1], steady_state(m, 40.0)["rate"] * (res.t[-1]), rel_tol=1e-9)


def test_dead_band_hides_small_commands():
    m = preset("pitch").replace(**{"flipper.dead_band": 0.05})
    inside = 100.0 * 0.049 / m.surface_angle_max  # surface angle just inside the band
    res = simulate(m, inside, duration=2.0)
    assert np.max(np.abs(res["rate"])) == 0.0 and np.max(np.abs(res["moment"])) == 0.0
    # outside it the static moment is K1 (theta - band)
    ss = steady_state(m, 50.0)
    assert ss["moment"] == pytest.approx(m.flipper.k1 * (0.5 * m.surface_angle_max - 0.05), rel=1e-12)
    knee = saturation_command(m.replace(**{"flipper.t_sat": 0.5 * m.flipper.k1 * m.surface_angle_max}))
    assert knee == pytest.approx(100.0 * (0.5 * m.surface_angle_max + 0.05) / m.surface_angle_max)
