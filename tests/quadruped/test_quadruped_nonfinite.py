"""NaN and inf refused by every public numeric function of aquarom.quadruped, naming the parameter.

Table-driven: each row is (label, the parameter's name, a call that puts the value ``v`` into
that one argument); every row runs with nan, inf and -inf and must raise ParameterError whose
message names the parameter (and says what is valid), before anything is computed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aquarom.errors import ParameterError
from aquarom.quadruped import actuator, fivebar, gait, joint, penetration, soil
from aquarom.quadruped.multibody import StepOptions, gait_from_preset, simulate
from aquarom.quadruped.multibody.setpoints import stride_amplitude_for_speed
from aquarom.quadruped.pwm import PAPER_PWM_MAP, table_pwm_map

S = soil.FIRM_MUD
LEG = fivebar.PAPER_LEG
Q0 = fivebar.inverse_kinematics(LEG, fivebar.home_pose(LEG))
P0 = fivebar.home_pose(LEG)
MOTOR = actuator.MOTOR_PRESETS["bluerobotics-table4"]
GEARBOX = actuator.PAPER_GEARBOX
REQ = actuator.JointRequirement(10.0, 0.4)
TRAJ = gait.TRAJECTORY_PRESETS["table3-home"]
WALK = gait_from_preset("walk_demo")


def _pen_result():
    return penetration.simulate_penetration(duration=0.1, dt=1e-3)


def _joint_result():
    return joint.simulate_joint("paper", "q1", cycles=0.1)


def _traj_result():
    return gait.joint_trajectory(LEG, TRAJ.about(P0), TRAJ.times(0.2))


CASES = [
    # soil contact, friction, bearing
    ("normal_force", "penetration", lambda v: soil.normal_force(v, 0.0, S)),
    ("normal_force", "penetration_rate", lambda v: soil.normal_force(1e-3, v, S)),
    ("friction_coefficient", "speed", lambda v: soil.friction_coefficient(v, S)),
    ("friction_force", "tangential_velocity", lambda v: soil.friction_force([v, 0.0], 10.0, S)),
    ("friction_force", "normal", lambda v: soil.friction_force([0.1, 0.0], v, S)),
    ("friction_force_1d", "velocity", lambda v: soil.friction_force_1d(v, 10.0, S)),
    ("friction_force_1d", "normal", lambda v: soil.friction_force_1d(0.1, v, S)),
    ("contact_force", "penetration", lambda v: soil.contact_force(v, 0.0, [0.1, 0.0], S)),
    ("contact_force", "tangential_velocity", lambda v: soil.contact_force(1e-3, 0.0, [v, 0.0], S)),
    ("sphere_plane_force", "center", lambda v: soil.sphere_plane_force([0.0, v], [0.0, 0.0], S)),
    ("sphere_plane_force", "velocity", lambda v: soil.sphere_plane_force([0.0, 0.01], [v, 0.0], S)),
    ("sphere_plane_force", "radius", lambda v: soil.sphere_plane_force([0.0, 0.01], [0.0, 0.0], S, radius=v)),
    ("sphere_plane_force", "plane", lambda v: soil.sphere_plane_force([0.0, 0.01], [0.0, 0.0], S, plane=v)),
    ("static_penetration", "load", lambda v: soil.static_penetration(v, S)),
    ("bearing_limit", "area", lambda v: soil.bearing_limit(v, 1e3)),
    ("bearing_limit", "pressure", lambda v: soil.bearing_limit(1e-3, v)),
    ("check_bearing", "load", lambda v: soil.check_bearing(v, S)),
    ("check_bearing", "area", lambda v: soil.check_bearing(10.0, S, area=v)),
    ("bearing_capacity_clay", "undrained_shear_strength", lambda v: soil.bearing_capacity_clay(v)),
    ("bearing_capacity_clay", "nc", lambda v: soil.bearing_capacity_clay(1e4, nc=v)),
    ("bearing_capacity_sand", "friction_angle", lambda v: soil.bearing_capacity_sand(v, 1e4, 0.03)),
    ("bearing_capacity_sand", "buoyant_unit_weight", lambda v: soil.bearing_capacity_sand(0.5, v, 0.03)),
    ("bearing_capacity_sand", "diameter", lambda v: soil.bearing_capacity_sand(0.5, 1e4, v)),
    ("halfspace_stiffness", "young", lambda v: soil.halfspace_stiffness(v, 0.3, 0.01)),
    ("halfspace_stiffness", "poisson", lambda v: soil.halfspace_stiffness(1e6, v, 0.01)),
    ("halfspace_stiffness", "radius", lambda v: soil.halfspace_stiffness(1e6, 0.3, v)),
    ("halfspace_damping", "density", lambda v: soil.halfspace_damping(1e6, 0.3, v, 0.01)),
    (
        "soil_from_elastic",
        "friction_angle",
        lambda v: soil.soil_from_elastic(
            "x", young=1e6, poisson=0.3, density=1800.0, friction_angle=v, bearing_pressure=1e4
        ),
    ),
    (
        "soil_from_elastic",
        "young",
        lambda v: soil.soil_from_elastic(
            "x", young=v, poisson=0.3, density=1800.0, friction_angle=0.5, bearing_pressure=1e4
        ),
    ),
    ("smooth_step", "x", lambda v: soil.smooth_step(v, 0.0, 1.0)),
    ("smooth_step", "x1", lambda v: soil.smooth_step(0.5, 0.0, v)),
    # penetration model
    ("penetration_volume", "radius", lambda v: penetration.penetration_volume(v)),
    ("soil_mass", "density", lambda v: penetration.soil_mass(v)),
    ("soil_mass", "radius", lambda v: penetration.soil_mass(1580.0, v)),
    ("simulate_penetration", "duration", lambda v: penetration.simulate_penetration(duration=v)),
    ("simulate_penetration", "dt", lambda v: penetration.simulate_penetration(duration=0.1, dt=v)),
    ("simulate_penetration", "x0", lambda v: penetration.simulate_penetration(duration=0.1, x0=(v, 0.0))),
    ("SinusoidalLoad", "bias", lambda v: penetration.SinusoidalLoad(bias=v)),
    ("PenetrationParams", "mass", lambda v: penetration.PenetrationParams(mass=v)),
    ("table1_metrics", "t0", lambda v: penetration.table1_metrics(_pen_result(), t0=v)),
    ("table1_metrics", "dt_published", lambda v: penetration.table1_metrics(_pen_result(), dt_published=v)),
    # actuator and PWM map
    ("PolynomialPWMMap.pwm", "speed", lambda v: PAPER_PWM_MAP.pwm(v)),
    ("PolynomialPWMMap.speed", "PWM", lambda v: PAPER_PWM_MAP.speed(v)),
    ("TablePWMMap.pwm", "speed", lambda v: table_pwm_map().pwm(v)),
    ("TablePWMMap.speed", "PWM", lambda v: table_pwm_map().speed(v)),
    ("MotorParams.check_speed", "motor speed", lambda v: MOTOR.check_speed([0.0, v])),
    ("MotorParams.check_pwm", "PWM", lambda v: MOTOR.check_pwm([1500.0, v])),
    ("MotorParams", "rated_speed", lambda v: actuator.MotorParams(rated_speed=v)),
    ("GearboxParams", "stage_ratio", lambda v: actuator.GearboxParams(stage_ratio=v)),
    ("JointRequirement", "peak_torque", lambda v: actuator.JointRequirement(v, 1.0)),
    ("JointRequirement", "peak_speed", lambda v: actuator.JointRequirement(1.0, v)),
    ("JointRequirement.from_cycle", "torque", lambda v: actuator.JointRequirement.from_cycle([v, 1.0], [1.0, 1.0])),
    ("check_envelope", "torque", lambda v: actuator.check_envelope([v], [0.1], MOTOR, GEARBOX)),
    ("check_envelope", "speed", lambda v: actuator.check_envelope([1.0], [v], MOTOR, GEARBOX)),
    ("size_gearbox", "stage_ratio", lambda v: actuator.size_gearbox(REQ, MOTOR, stage_ratio=v)),
    ("size_gearbox", "efficiency_per_stage", lambda v: actuator.size_gearbox(REQ, MOTOR, efficiency_per_stage=v)),
    ("planetary_for_ratio", "ratio", lambda v: actuator.planetary_for_ratio(v)),
    ("check_planetary", "tol", lambda v: actuator.check_planetary(tol=v)),
    # five-bar kinematics and IK
    ("forward_kinematics", "q", lambda v: fivebar.forward_kinematics(LEG, [v, Q0[1]])),
    ("leg_pose", "q", lambda v: fivebar.leg_pose(LEG, [Q0[0], v])),
    ("singularity", "q", lambda v: fivebar.singularity(LEG, [v, Q0[1]])),
    ("singularity", "tol", lambda v: fivebar.singularity(LEG, Q0, tol=v)),
    ("jacobian", "q", lambda v: fivebar.jacobian(LEG, [v, Q0[1]])),
    ("reachable", "p", lambda v: fivebar.reachable(LEG, [v, P0[1]])),
    ("inverse_kinematics", "p", lambda v: fivebar.inverse_kinematics(LEG, [P0[0], v])),
    ("inverse_kinematics", "tol", lambda v: fivebar.inverse_kinematics(LEG, P0, tol=v)),
    ("joint_torques", "force", lambda v: fivebar.joint_torques(LEG, Q0, [v, 0.0])),
    ("joint_torques", "q", lambda v: fivebar.joint_torques(LEG, [v, Q0[1]], [0.0, -10.0])),
    ("foot_force_from_torques", "tau", lambda v: fivebar.foot_force_from_torques(LEG, Q0, [v, 0.0])),
    ("nearest_reachable", "p", lambda v: fivebar.nearest_reachable(LEG, [v, 0.0])),
    ("paper_printed_ik", "x", lambda v: fivebar.paper_printed_ik(v, -0.3)),
    ("paper_printed_ik", "y", lambda v: fivebar.paper_printed_ik(0.0, v)),
    ("to_paper_angles", "q", lambda v: fivebar.to_paper_angles([v, 0.0])),
    ("from_paper_angles", "Q", lambda v: fivebar.from_paper_angles([v, 0.0])),
    ("LegGeometry", "crank_length", lambda v: fivebar.LegGeometry(crank_length=v)),
    # gait
    ("SineSignal.value", "t", lambda v: gait.SineSignal().value([0.0, v])),
    ("SineSignal.rate", "t", lambda v: gait.SineSignal().rate(v)),
    ("SineSignal.accel", "t", lambda v: gait.SineSignal().accel(v)),
    ("SineSignal", "amplitude", lambda v: gait.SineSignal(amplitude=v)),
    ("FootTrajectory.position", "t", lambda v: TRAJ.position(v)),
    ("FootTrajectory.velocity", "t", lambda v: TRAJ.velocity(v)),
    ("FootTrajectory.acceleration", "t", lambda v: TRAJ.acceleration(v)),
    ("FootTrajectory.times", "cycles", lambda v: TRAJ.times(v)),
    ("FootTrajectory.times", "dt", lambda v: TRAJ.times(1.0, dt=v)),
    ("FootTrajectory.about", "origin", lambda v: TRAJ.about([v, 0.0])),
    ("FootTrajectory.scaled", "factor", lambda v: TRAJ.scaled(v)),
    ("check_trajectory", "t", lambda v: gait.check_trajectory(LEG, TRAJ.about(P0), [0.0, v])),
    ("joint_trajectory", "t", lambda v: gait.joint_trajectory(LEG, TRAJ.about(P0), [0.0, v])),
    ("stance_torques", "foot_load", lambda v: gait.stance_torques(LEG, _traj_result(), v)),
    ("stance_torques", "stance_below", lambda v: gait.stance_torques(LEG, _traj_result(), 10.0, stance_below=v)),
    # joint loop
    ("LinearPWMMap.speed", "pwm_us", lambda v: joint.LinearPWMMap(slope=1.0).speed(v)),
    ("LinearPWMMap.pwm", "speed", lambda v: joint.LinearPWMMap(slope=1.0).pwm(v)),
    ("JointSetpoint.value", "t", lambda v: joint.JointSetpoint().value(v)),
    ("JointSetpoint.rate", "t", lambda v: joint.JointSetpoint().rate(v)),
    ("PIDGains", "kp", lambda v: joint.PIDGains(kp=v)),
    ("simulate_joint", "duration", lambda v: joint.simulate_joint("paper", "q1", duration=v)),
    ("simulate_joint", "cycles", lambda v: joint.simulate_joint("paper", "q1", cycles=v)),
    ("tracking_mse", "skip_cycles", lambda v: joint.tracking_mse(_joint_result(), skip_cycles=v, period=1.0)),
    ("tracking_mse", "period", lambda v: joint.tracking_mse(_joint_result(), skip_cycles=1.0, period=v)),
    ("tune_pid", "cycles", lambda v: joint.tune_pid("paper", "q1", cycles=v)),
    # multibody inputs
    ("multibody.simulate", "duration", lambda v: simulate("paper", WALK, duration=v)),
    ("multibody.simulate", "cycles", lambda v: simulate("paper", WALK, cycles=v)),
    ("multibody.simulate", "ramp_time", lambda v: simulate("paper", WALK, duration=4.0, ramp_time=v)),
    ("StepOptions", "dt", lambda v: StepOptions(dt=v)),
    ("StepOptions", "log_dt", lambda v: StepOptions(log_dt=v)),
    ("stride_amplitude_for_speed", "speed", lambda v: stride_amplitude_for_speed(v, 4.0, 0.5)),
    ("stride_amplitude_for_speed", "omega", lambda v: stride_amplitude_for_speed(0.1, v, 0.5)),
    ("QuadrupedGait.with_amplitude", "amp_x", lambda v: WALK.with_amplitude(amp_x=v)),
    ("QuadrupedGait.foot_positions", "t", lambda v: WALK.foot_positions(np.array([0.0, v]))),
]


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize("label, name, call", CASES, ids=[f"{c[0]}-{c[1]}" for c in CASES])
def test_non_finite_input_is_refused_naming_the_parameter(label, name, call, value):
    with pytest.raises(ParameterError) as exc:
        call(value)
    msg = str(exc.value)
    assert name.lower() in msg.lower(), f"{label}: the message does not name {name!r}: {msg}"


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: soil.static_penetration(-1.0, S), "load"),
        (lambda: soil.check_bearing([10.0, -1.0], S), "load"),
        (lambda: soil.friction_force_1d(0.1, -5.0, S), "normal"),
        (lambda: penetration.simulate_penetration(duration=0.1, dt=-1e-3), "dt"),
        (lambda: actuator.size_gearbox(REQ, MOTOR, efficiency_per_stage=1.5), "efficiency_per_stage"),
        (lambda: gait.stance_torques(LEG, _traj_result(), -10.0), "foot_load"),
    ],
)
def test_meaningless_negative_input_is_refused(call, name):
    """Negative loads, normal forces and steps mean nothing: refused, with the valid range."""
    with pytest.raises(ParameterError, match=name) as exc:
        call()
    assert ">" in str(exc.value) or "in [" in str(exc.value) or "valid" in str(exc.value)


def test_a_finite_input_still_computes():
    """The guards do not refuse the ordinary values the rows above perturb."""
    assert soil.normal_force(1e-3, 0.0, S) > 0
    assert PAPER_PWM_MAP.pwm(0.0) == pytest.approx(1501.0)
    assert np.all(np.isfinite(fivebar.forward_kinematics(LEG, Q0)))
    assert soil.check_bearing([1.0, 2.0], S) < 1
