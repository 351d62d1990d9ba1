"""The reproduction claim of issue #15: the gait needing the smallest motor for 0.2 m/s on each soil preset,
and whether the paper's 10 W motor can drive any of them (quick mode: the coarse grid)."""

from __future__ import annotations

import math

import pytest

from aquarom.quadruped.actuator import MOTOR_PRESETS, PAPER_GEARBOX, gearbox_output
from aquarom.quadruped.soil import SOIL_PRESETS


@pytest.mark.filterwarnings("ignore::aquarom.errors.PhysicalLimitWarning")
def test_smallest_motor_claim_per_soil_with_a_derived_verdict(tmp_path):
    from aquarom.claims import Context
    from aquarom.quadruped.multibody.reproduce import reproduce

    sec = reproduce.run(Context(tmp_path, quick=True), only=["quadruped.mb.design.smallest_motor"])
    assert not sec.errors, sec.errors
    (c,) = sec.claims
    found = c.details["search"]
    assert [f["soil"] for f in found] == SOIL_PRESETS.names()  # every soil preset
    qualified = [f for f in found if f["qualified"]]
    for f in qualified:  # a winner walks at the target speed (5% tolerance) and its power is T omega
        m = f["metrics"]
        assert m["speed_m_s"] >= 0.95 * 0.2
        assert m["motor_power_w"] == pytest.approx(m["peak_torque_n_m"] * m["peak_speed_rad_s"])
        assert f["point"]["gait"] in ("walk", "trot")
    ours = min((f["metrics"]["motor_power_w"] for f in qualified), default=math.nan)
    assert c.our_value == ours or (math.isnan(ours) and math.isnan(c.our_value))
    # the verdict follows from the number: the paper's 10 W rated point
    assert c.status == ("reproduced" if ours <= 10.0 else "differs")
    if c.status == "differs":
        assert c.explanation and f"{ours:.0f} W" in c.explanation
    # 'fits the paper's motor' is the gearbox check by hand: 1120 rpm / 216 and 10 W / that speed
    gb = gearbox_output(MOTOR_PRESETS["bluerobotics-table4"], PAPER_GEARBOX)
    for f in qualified:
        m = f["metrics"]
        fits = m["peak_torque_n_m"] <= gb["torque"] and m["peak_speed_rad_s"] <= gb["speed"]
        assert (f["soil"] in c.details["fits_paper_motor"]) is fits
    (table,) = sec.tables
    assert len(table["rows"]) == len(found) and "rated power needed W" in table["columns"]
