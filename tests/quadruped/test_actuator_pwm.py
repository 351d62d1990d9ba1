"""Gearbox sizing arithmetic, planetary stage checks, motor tables and PWM maps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aquarom.errors import DataFormatError, ParameterError
from aquarom.quadruped.actuator import (
    BLUEROBOTICS_TABLE4,
    MOTOR_PRESETS,
    PAPER_GEARBOX,
    RPM,
    JointRequirement,
    MotorTable,
    PlanetaryStage,
    check_envelope,
    check_planetary,
    gearbox_output,
    planetary_for_ratio,
    size_gearbox,
)
from aquarom.quadruped.pwm import PAPER_PWM_MAP, PolynomialPWMMap, table_pwm_map

MOTOR = MOTOR_PRESETS["bluerobotics-table4"]


def test_gearbox_arithmetic():
    o = gearbox_output(MOTOR, PAPER_GEARBOX)
    assert o["ratio"] == 216
    assert o["speed_rpm"] == pytest.approx(1120 / 216)
    assert o["torque"] == pytest.approx(10.0 / (1120 / 216 * 2 * math.pi / 60))
    # power is conserved through a lossless gearbox, scaled by the efficiency otherwise
    assert o["torque"] * o["speed"] == pytest.approx(MOTOR.rated_power)
    g = PAPER_GEARBOX.replace(efficiency_per_stage=0.9)
    assert gearbox_output(MOTOR, g)["torque"] == pytest.approx(0.9**3 * o["torque"])


def test_sizing_finds_three_stages_for_the_paper_requirement():
    s = size_gearbox(JointRequirement(peak_torque=16.02, peak_speed=4.32 * RPM), MOTOR)
    assert s.feasible and s.gearbox.stages == 3
    lo, hi = s.ratio_window
    assert lo <= 216 <= hi
    assert lo == pytest.approx(16.02 * MOTOR.rated_speed / 10.0)
    assert hi == pytest.approx(1120 / 4.32)
    assert s.torque_margin == pytest.approx(s.output_torque / 16.02)
    # with 80 % per stage the same box no longer delivers 16.02 N m
    s2 = size_gearbox(JointRequirement(16.02, 4.32 * RPM), MOTOR, efficiency_per_stage=0.8)
    assert not s2.feasible
    # a requirement beyond the motor's power cannot be met by any ratio
    s3 = size_gearbox(JointRequirement(30.0, 1.0), MOTOR)
    assert not s3.feasible and s3.ratio_window[0] > s3.ratio_window[1]


def test_requirement_from_cycle_and_envelope():
    t = np.linspace(0, 2 * np.pi, 401)
    tau = 10 * np.sin(t)
    w = 0.3 * np.cos(t)
    r = JointRequirement.from_cycle(tau, w)
    assert r.peak_torque == pytest.approx(10, rel=1e-4) and r.peak_speed == pytest.approx(0.3)
    assert r.rms_torque == pytest.approx(10 / math.sqrt(2), rel=1e-2)
    assert r.peak_power == pytest.approx(1.5, rel=1e-3)
    env = check_envelope(tau, w, MOTOR, PAPER_GEARBOX)
    assert env["inside_fraction"] == 1.0
    env2 = check_envelope(2 * tau, w, MOTOR, PAPER_GEARBOX)
    assert env2["inside_fraction"] < 1.0 and env2["max_torque_ratio"] == pytest.approx(
        20 / gearbox_output(MOTOR, PAPER_GEARBOX)["torque"], rel=1e-4
    )


def test_table5_planetary_stage():
    c = check_planetary(PlanetaryStage())
    assert c["module_consistent"] and c["module_sun"] == pytest.approx(0.002)
    assert c["planet_teeth"] == 12 and c["coaxial_ok"] and c["equal_spacing_ok"]
    assert c["ratio_ring_fixed"] == 4.0  # not the 6 the paper states
    for sol in planetary_for_ratio(6.0):
        assert 1 + sol["ring"] / sol["sun"] == pytest.approx(6.0)
        assert sol["ring"] == sol["sun"] + 2 * sol["planet"] and (sol["sun"] + sol["ring"]) % 3 == 0
    assert planetary_for_ratio(6.0)[0] == {"sun": 12, "planet": 24, "ring": 60}
    with pytest.raises(ParameterError, match="ring_teeth"):
        PlanetaryStage(sun_teeth=40, ring_teeth=36)


def test_motor_table_file_and_errors(tmp_path):
    assert BLUEROBOTICS_TABLE4.rpm_signed.tolist() == pytest.approx([-1120, 0, 1090])
    bad = tmp_path / "bad.csv"
    bad.write_text("pwm_us,rpm\n1420,1120\n1500,abc\n")
    with pytest.raises(DataFormatError, match="'rpm'.*row 2"):
        MotorTable.load(bad)
    bad.write_text("pwm_us,speed\n1420,1120\n1500,0\n")
    with pytest.raises(DataFormatError, match="missing column"):
        MotorTable.load(bad)
    bad.write_text("pwm_us,rpm\n1500,300\n1600,1000\n")
    with pytest.raises(DataFormatError, match="neutral"):
        MotorTable.load(bad)


def test_paper_polynomial():
    assert PAPER_PWM_MAP.pwm(0.0) == pytest.approx(1501.0)
    assert PAPER_PWM_MAP.is_monotone()
    lo, hi = PAPER_PWM_MAP.speed_range()
    assert PAPER_PWM_MAP.pwm(lo) == pytest.approx(1100.0) and PAPER_PWM_MAP.pwm(hi) == pytest.approx(1900.0)
    w = np.linspace(lo, hi, 41)
    assert np.allclose(PAPER_PWM_MAP.speed(PAPER_PWM_MAP.pwm(w)), w, atol=1e-6)
    with pytest.raises(ParameterError, match="outside the polynomial map's range"):
        PAPER_PWM_MAP.pwm(5000 * RPM)


def test_table_map_monotone_dead_band_and_inverse():
    m = table_pwm_map()
    p = np.linspace(1420, 1580, 641)
    s = m.speed(p)
    assert np.all(np.diff(s) >= 0)
    assert np.all(s[np.abs(p - 1500) <= 25] == 0)
    assert m.speed([1420.0, 1580.0]).tolist() == pytest.approx([-1120 * RPM, 1090 * RPM])  # exact at the data
    w = np.linspace(-1120, 1090, 23) * RPM
    w = w[w != 0]
    assert np.allclose(m.speed(m.pwm(w)), w, atol=1e-6)
    assert m.pwm(0.0) == 1500.0
    with pytest.raises(ParameterError, match="refusing to extrapolate"):
        m.speed(1700.0)
    with pytest.raises(ParameterError, match="1500 rpm is beyond"):
        m.pwm(1500 * RPM)
    with pytest.raises(ParameterError, match="1000 us is outside the ESC's range"):
        m.speed(1000.0)
    me = table_pwm_map(extrapolate=True)
    assert me.speed(1900.0) > me.speed(1580.0)
    # a richer, smooth table is interpolated monotonically (PCHIP)
    pw = np.array([1100, 1200, 1300, 1400, 1470, 1500, 1530, 1600, 1700, 1800, 1900.0])
    rpm = np.array([3800, 3000, 2000, 900, 100, 0, 100, 1000, 2100, 3100, 3900.0])
    tab = MotorTable.from_frame(__import__("pandas").DataFrame({"pwm_us": pw, "rpm": rpm}))
    rich = table_pwm_map(tab, MOTOR.replace(rated_speed=3900 * RPM))
    s = rich.speed(np.linspace(1100, 1900, 801))
    assert np.all(np.diff(s) >= -1e-12)


def test_custom_polynomial_map_detects_non_monotone():
    m = PolynomialPWMMap(coefficients=(-1e-6, 0.0, 0.1, 1500.0))  # cubic with a fold inside the window
    assert not m.is_monotone()


def test_motor_preset_matches_the_table_file():
    from aquarom.quadruped import BLUEROBOTICS_TABLE4 as tab
    from aquarom.quadruped.actuator import MotorParams

    assert MotorParams.from_table(tab) == MOTOR
