"""The generated MJCF: masses, buoyancy, kinematics against the five-bar model of record."""

from __future__ import annotations

import numpy as np
import pytest

from aquarom.errors import ParameterError
from aquarom.quadruped.fivebar import forward_kinematics, home_pose, inverse_kinematics, leg_pose
from aquarom.quadruped.multibody import (
    LEG_NAMES,
    Physics,
    RobotParams,
    ServoParams,
    StepOptions,
    build_mjcf,
    build_model,
    initial_state,
    resolve_soil,
)

mujoco = pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def handle():
    robot = RobotParams()
    return build_model(robot, ServoParams(), StepOptions(), home_pose(robot.leg))


def test_masses_and_underwater_weight(handle):
    robot = RobotParams()
    m = handle.model
    assert mujoco.mj_getTotalmass(m) == pytest.approx(robot.total_mass, rel=1e-10)
    # buoyancy as gravcomp: sum m (1 - gc) g is the underwater weight computed from the volumes
    w = float(np.sum(m.body_mass * (1 - m.body_gravcomp))) * robot.gravity
    assert w == pytest.approx(robot.underwater_weight(), rel=1e-10)
    # and it is the in-air weight less rho_w g V
    assert robot.underwater_weight() == pytest.approx(
        robot.weight() - robot.water_density * robot.gravity * robot.displaced_volume()
    )


def test_no_native_contact_and_closures(handle):
    m = handle.model
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert m.neq == 4 and all(m.eq_type == mujoco.mjtEq.mjEQ_CONNECT)
    assert m.nu == 8 + 12  # servos + soil force actuators
    assert m.nv == 6 + 16


def test_forward_kinematics_matches_fivebar(handle):
    """MuJoCo's tree kinematics (closed by the constraints) agrees with the closed-form five-bar FK."""
    robot = RobotParams()
    rng = np.random.default_rng(3)
    p0 = home_pose(robot.leg)
    targets = p0 + rng.uniform([-0.06, -0.03], [0.06, 0.04], size=(5, 4, 2))
    m = handle.model
    d = mujoco.MjData(m)
    for tgt in targets:
        q = inverse_kinematics(robot.leg, tgt)
        d.qpos[:] = initial_state(handle, robot, q, resolve_soil("soft_clay"))
        mujoco.mj_kinematics(m, d)
        closure = np.linalg.norm(d.site_xpos[handle.e1_site] - d.site_xpos[handle.e2_site], axis=1)
        assert np.all(closure < 1e-10)
        trunk = d.qpos[:3]
        for L, name in enumerate(LEG_NAMES):
            o = robot.hip(name, float(p0[0]))
            p = forward_kinematics(robot.leg, q[L])
            expect = trunk + o + np.array([p[0], 0.0, p[1]])
            np.testing.assert_allclose(d.site_xpos[handle.foot_site[L]], expect, atol=1e-10)
            np.testing.assert_allclose(p, tgt[L], atol=1e-9)


def test_positive_crank_angle_turns_towards_up(handle):
    """Angle convention: a hinge value increase turns the crank from +x towards +z (leg plane CCW)."""
    m = handle.model
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    mujoco.mj_kinematics(m, d)
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "LF_coupler1")
    before = d.xpos[b].copy()
    a = handle.active_qpos[0, 0]
    d.qpos[a] += 1e-4
    mujoco.mj_kinematics(m, d)
    geom = RobotParams().leg
    q0 = handle.pose["q"][0]
    L1 = geom.crank_length
    # the elbow B1 moves along the crank's CCW normal (-sin q, cos q) in (x, z)
    expect = 1e-4 * L1 * np.array([-np.sin(q0), 0.0, np.cos(q0)])
    np.testing.assert_allclose(d.xpos[b] - before, expect, atol=1e-9)


def test_stance_feet_are_centred():
    robot = RobotParams()
    p0 = home_pose(robot.leg)
    xs = [robot.hip(n, float(p0[0]))[0] + p0[0] for n in LEG_NAMES]
    np.testing.assert_allclose(sorted(xs), [-robot.hip_x, -robot.hip_x, robot.hip_x, robot.hip_x])


def test_mjcf_is_text_with_the_parameters():
    robot = RobotParams(trunk_length=0.9)
    xml = build_mjcf(robot, ServoParams(kp=1234.0), StepOptions(dt=5e-4), home_pose(robot.leg))
    assert 'timestep="0.0005"' in xml and 'gainprm="1234"' in xml and "0.45 " in xml
    assert xml.count("<connect ") == 4


def test_leg_pose_passive_angles_consistent(handle):
    """The assembled pose of the MJCF equals fivebar.leg_pose at the nominal angles."""
    robot = RobotParams()
    pose = leg_pose(robot.leg, handle.pose["q"])
    np.testing.assert_allclose(pose.E, handle.pose["E"], atol=1e-12)
    np.testing.assert_allclose(pose.P, handle.pose["P"], atol=1e-12)


def test_name_maps(handle):
    """Elements by MJCF name: the index arrays the loop uses are those of the named elements."""
    for L, leg in enumerate(LEG_NAMES):
        assert handle.id("actuator", f"{leg}_q1_servo") == handle.servo_act[L, 0]
        assert handle.id("actuator", f"{leg}_soil_z") == handle.soil_act[L, 2]
        assert handle.qpos_adr(f"{leg}_q2") == handle.active_qpos[L, 1]
        assert handle.dof_adr(f"{leg}_q1") == handle.active_dof[L, 0]
        assert handle.id("site", f"{leg}_foot") == handle.foot_site[L]
    assert handle.id("body", "trunk") == handle.trunk_body
    assert handle.names("actuator")[handle.servo_act[0, 1]] == "LF_q2_servo"
    with pytest.raises(ParameterError, match="no joint named 'LF_q9'"):
        handle.id("joint", "LF_q9")
    with pytest.raises(ParameterError, match="kind"):
        handle.id("tendon", "x")


def test_physics_stands_on_the_soil():
    """Physics.stand places the lowest foot at the static penetration of a quarter of the underwater weight."""
    robot = RobotParams()
    soil = resolve_soil("soft-clay")
    ph = Physics.from_params(robot, ServoParams(), StepOptions(), home_pose(robot.leg))
    assert ph.id("joint", "RH_p1") == ph.handle.id("joint", "RH_p1")
    q = np.tile(ph.handle.pose["q"], (4, 1))
    ph.stand(q, soil)
    pen = robot.leg.foot_radius - ph.data.site_xpos[ph.handle.foot_site, 2]
    np.testing.assert_allclose(pen, robot.underwater_weight() / 4 / soil.stiffness, rtol=1e-9)
    assert np.all(ph.closure_gaps() < 1e-10)
    assert ph.trunk_tilt_deg() == pytest.approx(0.0, abs=1e-6)
