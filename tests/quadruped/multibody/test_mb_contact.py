"""The soil force at the feet: law of record, compiled kernel, application as a Cartesian force."""

from __future__ import annotations

import numpy as np
import pytest

from aquarom.quadruped.fivebar import home_pose
from aquarom.quadruped.multibody import (
    RobotParams,
    ServoParams,
    StepOptions,
    build_model,
    foot_forces,
    plane_depth,
    resolve_soil,
)
from aquarom.quadruped.soil import SOIL_PRESETS, sphere_plane_force

mujoco = pytest.importorskip("mujoco")


@pytest.mark.parametrize("name", ["firm_mud", "soft_clay", "dense_sand"])
def test_foot_forces_match_soil_law(name):
    soil = SOIL_PRESETS[name]
    rng = np.random.default_rng(0)
    pos = np.column_stack([rng.normal(size=50), rng.normal(size=50), 0.031 + rng.uniform(-0.002, 0.001, 50)])
    vel = rng.normal(scale=2e-3, size=(50, 3))
    ours = foot_forces(soil, 0.031, pos, vel)
    ref = sphere_plane_force(pos, vel, soil, radius=0.031)
    np.testing.assert_allclose(ours["force"], ref, rtol=1e-12, atol=1e-12)
    assert np.all(ours["normal"] >= 0)
    assert np.array_equal(ours["contact"], pos[:, 2] < 0.031)


def test_resolve_soil_names():
    assert resolve_soil("firm-mud") is SOIL_PRESETS["firm_mud"]
    assert plane_depth(0.031) == pytest.approx(0.0155)
    with pytest.raises(Exception, match="unknown soil preset"):
        resolve_soil("quicksand")


def _kernel_inputs(soil, pos, vel, *, implicit=0.0):
    """The kernels' parameter vector and arrays for four feet at ``pos``, ``vel`` (nu = 20: 12 soil + 8 servos)."""
    from aquarom.quadruped.multibody._kernels import SOIL_FIELDS, KernelParams, LoopArrays

    nu, nq = 20, 30
    act_len = np.zeros(nu)
    act_vel = np.zeros(nu)
    act_len[:12] = pos.ravel()
    act_vel[:12] = vel.ravel()
    kp = KernelParams(
        **dict(zip(SOIL_FIELDS, soil.kernel_args())),
        radius=0.031,
        implicit=implicit,
        kp=100.0,
        kd=1.0,
        ki=0.0,
        ff=1.0,
        dt=1e-3,
        torque_limit=1e300,
        drag_on=0.0,
        **{f"{g}_{a}": 0.0 for g in ("lin", "quad", "ang_lin", "ang_quad") for a in "xyz"},
    )
    arrays = LoopArrays(
        qpos=np.zeros(nq),
        qvel=np.zeros(nq),
        act_len=act_len,
        act_vel=act_vel,
        act_force=np.zeros(nu),
        ctrl=np.zeros(nu),
        xfrc_trunk=np.zeros(6),
        xmat_trunk=np.eye(3).ravel(),
        moment=np.zeros(1),
        moment_rowadr=np.zeros(nu, dtype=np.int32),
        moment_rownnz=np.zeros(nu, dtype=np.int32),
        moment_colind=np.zeros(1, dtype=np.int32),
        mfull=np.zeros((nq, nq)),
        soil_act=np.arange(12, dtype=np.int64).reshape(4, 3),
        servo_act=np.arange(12, 20, dtype=np.int64).reshape(4, 2),
        active_qpos=np.zeros((4, 2), dtype=np.int64),
        active_dof=np.zeros((4, 2), dtype=np.int64),
        q_ref=np.zeros((1, 8)),
        qd_ref=np.zeros((1, 8)),
        integ=np.zeros(8),
        f_prev=np.zeros((4, 3)),
        in_contact=np.zeros(4, dtype=np.bool_),
        n_prev=np.zeros(4),
        tau=np.zeros(8),
        qpos_old=np.zeros(nq),
        m_csr=np.zeros(1),
        m_rowadr=np.zeros(nq, dtype=np.int32),
        m_rownnz=np.zeros(nq, dtype=np.int32),
        m_colind=np.zeros(1, dtype=np.int32),
        perm=np.arange(nq, dtype=np.int64),
        m_map=np.zeros((2, 0), dtype=np.int64),
        qfrc_constraint=np.zeros(nq),
        qacc_smooth=np.zeros(nq),
        qacc=np.zeros(nq),
    )
    return kp, arrays


@pytest.mark.parametrize("backend", ["compiled", "reference"])
def test_explicit_kernel_equals_law(backend):
    """The per-step kernel (explicit mode) writes exactly the soil law's force, compiled and plain Python alike."""
    from aquarom.quadruped.multibody import _kernels as K
    from aquarom.quadruped.multibody._kernels import step_kernels

    soil = SOIL_PRESETS["soft_clay"]
    rng = np.random.default_rng(1)
    pos = np.column_stack([rng.normal(size=4), rng.normal(size=4), 0.031 - rng.uniform(0, 1e-3, 4)])
    vel = rng.normal(scale=2e-3, size=(4, 3))
    kp, arrays = _kernel_inputs(soil, pos, vel)
    pre, _ = step_kernels(backend)
    pre(0, kp.pack(), tuple(arrays)[: K.N_PRE])
    ref = sphere_plane_force(pos, vel, soil, radius=0.031)
    np.testing.assert_allclose(arrays.ctrl[:12].reshape(4, 3), ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(arrays.f_prev, ref, rtol=1e-12, atol=1e-12)


def test_kernel_layout_is_read_by_name():
    """Each parameter lands where the kernels read it: the implicit predictor writes the spring force k * delta,
    so moving k in the layout (or reading another slot) would show."""
    from aquarom.quadruped.multibody import _kernels as K

    assert K.SOIL_FIELDS == K.KernelParams._fields[:10]
    assert len(SOIL_PRESETS["soft_clay"].kernel_args()) == len(K.SOIL_FIELDS)
    for layout, prefix in ((K.KernelParams, "P_"), (K.LoopArrays, "A_")):  # one constant per field, at its position
        consts = {
            k[len(prefix) :].lower(): v
            for k, v in vars(K).items()
            if k.startswith(prefix) and k[len(prefix) :].isupper()
        }
        assert consts == {name: i for i, name in enumerate(layout._fields)}
    soil = SOIL_PRESETS["soft_clay"]
    pos = np.tile([0.0, 0.0, 0.031 - 1e-3], (4, 1))
    kp, arrays = _kernel_inputs(soil, pos, np.zeros((4, 3)), implicit=1.0)
    arrays.q_ref[:] = 0.25
    K.pre_kernel(0, kp.pack(), tuple(arrays)[: K.N_PRE])
    np.testing.assert_allclose(arrays.ctrl[2:12:3], soil.stiffness * 1e-3, rtol=1e-12)  # predictor: spring only
    np.testing.assert_allclose(arrays.ctrl[12:], 0.25)  # servo setpoint (no feedforward at rest)
    np.testing.assert_allclose(arrays.integ, 0.25 * 1e-3)  # integral of the error over dt


def test_site_actuator_applies_cartesian_force():
    """The soil actuators apply J^T F at the foot centre: same generalized force as mj_applyFT."""
    robot = RobotParams()
    h = build_model(robot, ServoParams(), StepOptions(), home_pose(robot.leg))
    m = h.model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(2)
    d.qpos[:] = m.qpos0
    d.qpos[7:] += rng.normal(scale=0.01, size=m.nq - 7)
    F = rng.normal(size=3) * 10
    d.ctrl[:] = 0
    d.ctrl[h.soil_act[2]] = F
    m2 = m  # servos off: zero gain
    m2.actuator_gainprm[h.servo_act.ravel(), 0] = 0
    m2.actuator_biasprm[h.servo_act.ravel(), :3] = 0
    mujoco.mj_forward(m2, d)
    qfrc = np.zeros(m.nv)
    body = m.site_bodyid[h.foot_site[2]]
    mujoco.mj_applyFT(m, d, F, np.zeros(3), d.site_xpos[h.foot_site[2]].copy(), int(body), qfrc)
    np.testing.assert_allclose(d.qfrc_actuator, qfrc, atol=1e-10)
