"""The envelope at the motor through the gearbox and the motor catalogue (issue #15), against hand computations."""

from __future__ import annotations

import math

import pytest

from aquarom.params import PresetRegistry
from aquarom.quadruped.actuator import (
    RPM,
    GearboxParams,
    JointRequirement,
    MotorParams,
    catalogue_fit,
    motor_requirement,
)


def test_motor_requirement_through_a_lossy_gearbox_by_hand():
    req = JointRequirement(peak_torque=20.0, peak_speed=1.5, rms_torque=8.0)
    gb = GearboxParams(stage_ratio=5.0, stages=2, efficiency_per_stage=0.9)  # i = 25, eta = 0.81
    m = motor_requirement(req, gb)
    assert m["ratio"] == 25.0 and m["efficiency"] == pytest.approx(0.81)
    assert m["peak_torque_n_m"] == pytest.approx(20.0 / (25 * 0.81))
    assert m["rms_torque_n_m"] == pytest.approx(8.0 / (25 * 0.81))
    assert m["peak_speed_rad_s"] == pytest.approx(1.5 * 25)
    assert m["peak_speed_rpm"] == pytest.approx(1.5 * 25 * 60 / (2 * math.pi))
    # the power the motor must deliver at its rated point: the joint's T omega over the efficiency
    assert m["rated_power_w"] == pytest.approx(m["peak_torque_n_m"] * m["peak_speed_rad_s"])
    assert m["rated_power_w"] == pytest.approx(20.0 * 1.5 / 0.81)
    assert math.isnan(motor_requirement(JointRequirement(1.0, 1.0), gb)["rms_torque_n_m"])


def test_catalogue_fit_names_the_motors_that_meet_it():
    cat: PresetRegistry[MotorParams] = PresetRegistry("motor")
    cat.register("small", MotorParams(rated_speed=1120 * RPM, rated_power=10.0), source="test")
    cat.register("big", MotorParams(rated_speed=1120 * RPM, rated_power=40.0), source="test")
    req = JointRequirement(peak_torque=25.0, peak_speed=0.5)  # 12.5 W at the joint
    fit = {c["motor"]: c for c in catalogue_fit(req, motors=cat)}
    assert fit["small"]["feasible"] is False and fit["small"]["power_ratio"] == pytest.approx(10.0 / 12.5)
    assert fit["big"]["feasible"] is True and fit["big"]["power_ratio"] == pytest.approx(40.0 / 12.5)
    # 3 stages of 6: 1120 rpm / 216 = 0.543 rad/s >= 0.5, 40 W / 0.543 rad/s = 73.7 N m >= 25
    assert fit["big"]["stages"] == 3 and fit["big"]["ratio"] == 216
    w = 1120 * RPM / 216
    assert fit["big"]["speed_margin"] == pytest.approx(w / 0.5)
    assert fit["big"]["torque_margin"] == pytest.approx(40.0 / w / 25.0)
    assert fit["big"]["rated_power_w"] == 40.0 and fit["big"]["rated_speed_rpm"] == pytest.approx(1120)
