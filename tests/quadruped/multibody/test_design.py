"""The multibody gait-design evaluator (issue #15): the gait it builds, its metrics, its failures, and that a
batch of points equals the single runs bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aquarom.errors import ParameterError
from aquarom.quadruped.actuator import MOTOR_PRESETS, PAPER_GEARBOX, RPM
from aquarom.quadruped.gait import GAITS
from aquarom.quadruped.multibody import StepOptions, simulate
from aquarom.quadruped.multibody.design import (
    METRICS,
    DesignGait,
    GaitDesign,
    check_value,
    design_metrics,
)
from aquarom.quadruped.multibody.params import LEG_NAMES
from aquarom.results import Reason

# short runs: 1 measured cycle, a 0.2 s settle (what the tests need, not what a design study uses)
FAST = StepOptions(settle_time=0.2)


def test_gait_stance_moves_back_at_the_commanded_speed_and_the_setpoints_are_c1():
    g = DesignGait.for_speed(0.1, stride=0.08, duty=0.6, lift=0.03, gait="trot")
    assert g.period == pytest.approx(0.08 / (0.6 * 0.1))
    assert g.speed == pytest.approx(0.1)
    assert g.offsets == tuple(GAITS["trot"].as_dict()[L] for L in LEG_NAMES)
    t = np.linspace(0.0, 2 * g.period, 40001)
    p = g.foot_positions(t)
    assert p.shape == (t.size, 4, 2)
    v = np.gradient(p[..., 0], t, axis=0)
    phi = np.mod(t[:, None] / g.period - np.asarray(g.offsets)[None, :], 1.0)
    inner = (phi > 0.02) & (phi < 0.58)  # inside the stance, away from its ends
    np.testing.assert_allclose(v[inner], -0.1, rtol=1e-6)  # the stance foot moves back at the body speed
    np.testing.assert_allclose(p[..., 1][phi < 0.6], g.centre_y)  # on the stance line
    assert p[..., 1].max() == pytest.approx(g.centre_y + 0.03, abs=1e-6)  # lifted by `lift`
    # no velocity step anywhere (C1): between two samples 67 us apart the foot velocity changes by less than
    # 1% of the stance speed (a step at lift-off or touch-down would be of the order of the stance speed itself)
    assert np.abs(np.diff(v, axis=0)).max() < 0.01 * 0.1
    assert np.abs(np.diff(np.gradient(p[..., 1], t, axis=0), axis=0)).max() < 0.01 * 0.1
    # the amplitude ramp: scale 0 is the stance point, for every leg
    np.testing.assert_allclose(g.foot_positions(t[:5], 0.0), np.broadcast_to(g.stance_point(), (5, 4, 2)))


@pytest.mark.parametrize(
    ("name", "value"),
    [("stride", math.nan), ("stride", -0.01), ("duty", -0.5), ("duty", 1.0), ("speed", 0.0), ("phase_lf", 1.0)],
)
def test_bad_design_values_are_refused_naming_the_variable_and_range(name, value):
    with pytest.raises(ParameterError, match=rf"{name} = .* is not valid: must be a finite number in"):
        check_value(name, value)


def test_unknown_soil_or_gait_is_refused_before_anything_runs():
    with pytest.raises(ParameterError, match="unknown soil"):
        GaitDesign(soils=("firm-mud", "mars"))
    with pytest.raises(ParameterError, match="unknown gait"):
        GaitDesign(base={"gait": "gallop"})
    with pytest.raises(ParameterError, match="duty"):
        GaitDesign(base={"duty": -0.5})


@pytest.fixture(scope="module")
def design():
    return GaitDesign(
        base={"speed": 0.1}, gaits=("walk", "trot"), soils=("firm-mud", "soft-clay"), cycles=1, solver=FAST
    )


@pytest.fixture(scope="module")
def batch(design):
    points = {
        "stride": np.array([0.06, 0.08, 0.10]),
        "duty": np.array([0.75, 0.6, 0.8]),
        "gait": np.array([0.0, 1.0, 0.0]),
        "soil": np.array([0.0, 1.0, 1.0]),
    }
    return points, design(points)


@pytest.mark.filterwarnings("ignore::aquarom.errors.PhysicalLimitWarning")
def test_the_batch_equals_the_single_runs_bit_for_bit(design, batch):
    points, res = batch
    assert res.ok.all(), res.message
    assert set(METRICS) <= set(res.metrics)
    for i in range(3):
        point = {k: float(v[i]) for k, v in points.items()}
        kw = design.run_kwargs(point)
        assert kw["soil"] == design.soils[int(points["soil"][i])]
        single = simulate(**kw)  # the public API, as a user runs the point
        m = design_metrics(single, **design.settings())
        for k in METRICS:
            assert res.metrics[k][i] == m[k] or (math.isnan(m[k]) and math.isnan(res.metrics[k][i])), k


def test_metrics_are_consistent_with_the_envelope_and_the_paper_motor(design, batch):
    _, res = batch
    m = {k: v[0] for k, v in res.metrics.items()}
    joints = [k for k in METRICS if k.endswith("_peak_torque_n_m") and k != "peak_torque_n_m"]
    assert len(joints) == 8
    assert m["peak_torque_n_m"] == max(m[k] for k in joints)
    assert m["peak_speed_rad_s"] == max(m[k.replace("torque_n_m", "speed_rad_s")] for k in joints)
    assert m["motor_power_w"] == pytest.approx(m["peak_torque_n_m"] * m["peak_speed_rad_s"])  # eta = 1
    motor = MOTOR_PRESETS["bluerobotics-table4"]
    w_out = 1120 * RPM / 216  # the paper: 1120 rpm through 6^3
    assert m["motor_speed_ratio"] == pytest.approx(m["peak_speed_rad_s"] / w_out)
    assert m["motor_torque_ratio"] == pytest.approx(m["peak_torque_n_m"] / (motor.rated_power / w_out))
    assert m["fits_motor"] == float(max(m["motor_speed_ratio"], m["motor_torque_ratio"]) <= 1)
    assert m["bearing_margin"] == pytest.approx(1 - m["bearing_ratio"])
    assert m["commanded_speed_m_s"] == pytest.approx(0.1)
    assert m["period_s"] == pytest.approx(0.06 / (0.75 * 0.1))
    assert 0 < m["cost_of_transport"] < math.inf if m["speed_m_s"] > 0 else m["cost_of_transport"] == math.inf
    assert m["max_closure_error_m"] < FAST.max_closure_error
    assert PAPER_GEARBOX.ratio == 216


def test_failed_points_carry_their_reason_not_a_number(design):
    res = design(
        {
            "stride": np.array([0.08, 0.45, 0.08]),
            "soil": np.array([0.0, 0.0, 5.0]),  # index 5: not a soil of the evaluator
        }
    )
    assert res.reason[0] == Reason.SUCCESS
    assert res.reason[1] == Reason.LEFT_WORKSPACE  # a 45 cm stride leaves the leg's workspace
    assert res.reason[2] == Reason.BAD_INPUT and "soil = 5.0" in res.message[2]
    for i in (1, 2):
        assert all(math.isnan(res.metrics[k][i]) for k in METRICS)
        assert res.message[i]
    strict = GaitDesign(base={"speed": 0.1}, cycles=1, solver=FAST, bearing="fail")
    r = strict({"stride": np.array([0.08])})  # the paper's tip area: every stance load is above F_limit
    assert r.reason[0] == Reason.BEARING_LIMIT
    assert "bearing limit" in r.message[0] and math.isnan(r.metrics["speed_m_s"][0])


def test_worker_processes_give_the_same_numbers(design, batch):
    points, res = batch
    par = GaitDesign(base={"speed": 0.1}, gaits=design.gaits, soils=design.soils, cycles=1, solver=FAST, workers=2)(
        points
    )
    for k in METRICS:
        np.testing.assert_array_equal(par.metrics[k], res.metrics[k])
    np.testing.assert_array_equal(par.reason, res.reason)
