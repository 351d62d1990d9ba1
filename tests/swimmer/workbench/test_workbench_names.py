"""--vary / --param names: gait fields first, then robot parameters; degrees converted; unknown names listed."""

from __future__ import annotations

import math

import pytest

from aquarom.errors import ParameterError
from aquarom.swimmer import GAITS, TRIDENT
from aquarom.swimmer.workbench.model import parse_bounds, parse_point, resolve, valid_names


def test_gait_fields_then_robot_parameters():
    g = GAITS["rowing"]
    t = resolve("theta_max_deg", g, TRIDENT)
    assert (t.name, t.where, t.unit) == ("theta_max", "gait", "rad") and t.scale == pytest.approx(math.pi / 180)
    t = resolve("drag_transverse", g, TRIDENT)
    assert (t.name, t.where, t.unit) == ("drag_transverse", "params", "kg/m")
    assert resolve("params.stiffness", g, TRIDENT).where == "params"
    assert resolve("gait.duty", g, TRIDENT).name == "duty"


def test_unknown_names_list_the_valid_ones():
    with pytest.raises(ParameterError) as e:
        resolve("stroke_rate", GAITS["rowing"], TRIDENT)
    msg = str(e.value)
    assert "unknown parameter 'stroke_rate'" in msg and "theta_max_deg" in msg and "drag_transverse" in msg
    with pytest.raises(ParameterError, match="not an angle"):
        resolve("period_deg", GAITS["rowing"], TRIDENT)
    assert "duty" in valid_names(GAITS["rowing"], TRIDENT)


def test_bounds_and_points_in_si():
    space, targets = parse_bounds(["theta_max_deg=0:90", "period=0.25:5"], GAITS["rowing"], TRIDENT)
    assert space.upper[0] == pytest.approx(math.pi / 2) and space.lower[1] == 0.25
    assert parse_point(["theta_max_deg=39"], GAITS["rowing"], TRIDENT) == {"theta_max": pytest.approx(math.radians(39))}
    with pytest.raises(ParameterError, match="duty"):
        parse_bounds(["duty=0:0.5"], GAITS["rowing"], TRIDENT)  # duty must be > 0
