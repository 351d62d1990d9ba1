"""Characterisation of the presets: Fig. 3 and Table I quantities, and the JSON view."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aquarom.aqua.characterization import characterize, response_time_curve, step_response
from aquarom.aqua.model import steady_state
from aquarom.aqua.params import PRESETS, preset
from aquarom.aqua.simulation import simulate
from aquarom.errors import ParameterError
from aquarom.metrics import step_metrics


def test_rows_match_an_independent_step_simulation():
    m = preset("roll")
    ch = characterize(m, [50.0], both_signs=False, curve=False)
    res = simulate(m, 50.0, duration=5.0)
    rss = steady_state(m, 50.0)["rate"]
    sm = step_metrics(res.t, res["rate"], band=0.1, initial=0.0, final=rss)
    assert ch.responses[0].response_time == pytest.approx(sm.response_time, abs=1e-12)
    assert ch.responses[0].steady_rate == pytest.approx(res["rate"][-1], rel=1e-6)


def test_yaw_characterisation():
    ch = characterize(preset("yaw"))
    assert ch.saturation_command_pct == pytest.approx(75.0)
    assert math.degrees(ch.offset_rate) < 0  # M_off < 0
    r = {x.command_pct: x for x in ch.responses}
    assert r[100.0].surface_limited and not r[50.0].surface_limited
    assert abs(r[100.0].steady_rate - r[75.0].steady_rate) < 1e-9
    # the offset makes negative commands faster in magnitude
    assert abs(r[-50.0].steady_rate) > abs(r[50.0].steady_rate)
    d = ch.to_dict()
    assert d["rows"][0]["command_pct"] == 25.0 and len(d["rows"]) == 8
    assert len(d["response_time_curve"]["command_pct"]) == 20


def test_response_time_depends_on_command_for_pitch():
    c, t = response_time_curve(preset("pitch"), [25.0, 50.0, 100.0])
    assert t[2] == pytest.approx(0.25, abs=1e-3)
    assert t[1] > 1.5 * t[2]  # the 50 % step overshoots and settles slowly


def test_bad_characterisation_input():
    with pytest.raises(ParameterError, match="0 % has no step"):
        step_response(preset("pitch"), 0.0)
    with pytest.raises(ParameterError, match="band"):
        characterize(preset("pitch"), band=1.5)
    with pytest.raises(ParameterError, match="no damping"):
        characterize(preset("pitch").replace(**{"body.c1": 0.0}))


@pytest.mark.parametrize("name", list(PRESETS))
def test_presets_are_symmetric_apart_from_offset(name):
    ch = characterize(PRESETS[name], curve=False)
    off = ch.offset_rate
    for c in (25.0, 50.0, 75.0, 100.0):
        assert ch.response(c).steady_rate - off == pytest.approx(-(ch.response(-c).steady_rate - off), rel=1e-9)
    assert np.isfinite([r.response_time for r in ch.responses]).all()


def test_overshoot_percent_is_a_deprecated_alias():
    from aquarom.errors import AquaromDeprecationWarning

    r = step_response(preset("pitch"), 50.0)
    with pytest.warns(AquaromDeprecationWarning, match="overshoot_pct"):
        assert r.overshoot_percent == r.overshoot_pct
    assert r.row()["overshoot_pct"] == r.overshoot_pct > 0  # the 50 % pitch step overshoots
