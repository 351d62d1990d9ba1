"""The loop-closure constraints solved in the implicit correction (``StepOptions.constraints``).

With ``constraints="correction"`` (the default) the loop stops MuJoCo's ``mj_step2`` before its constraint
solver: the correction takes the unconstrained Euler step and solves the closures together with the soil and
the servos, in the one linear system whose matrix already holds their Hessian ``Je^T D Je``. MuJoCo's Newton
solver (``constraints="engine"``, the previous path) converges the same quadratic problem by its own
arithmetic, so the two are independent implementations of one step: they must agree to rounding. Measured
when this came in: the states of a 4 s walk on firm mud differ by 7.1e-11 of the largest state (the sparse
and the dense solve of the correction differ by as much); the bounds below leave an order of magnitude and
more for other CPUs and MuJoCo releases.
"""

from __future__ import annotations

import numpy as np
import pytest


def _walk(constraints, soil="firm_mud", duration=4.5, **kw):
    from aquarom.quadruped.multibody import StepOptions, gait_from_preset, simulate

    opts = StepOptions(dt=1e-3, settle_time=0.2, constraints=constraints, **kw)
    return simulate("paper", gait_from_preset("walk_demo"), soil=soil, duration=duration, solver=opts)


@pytest.mark.parametrize("soil", ["firm_mud", "soft_clay"])
def test_correction_and_mujocos_solver_give_the_same_walk(soil):
    a, b = _walk("engine", soil), _walk("correction", soil)
    assert a.ok and b.ok
    scale = np.abs(a.states).max()
    assert np.abs(a.states - b.states).max() <= 1e-9 * scale
    sa, sb = a.summary(), b.summary()
    for key in ("walking_speed_m_s", "peak_joint_torque_n_m", "peak_foot_load_n", "max_penetration_m"):
        assert sb[key] == pytest.approx(sa[key], rel=1e-8), key
    # the closures hold as tightly either way (the gap at each leg's closing joint)
    ca, cb = a.foot_array("closure"), b.foot_array("closure")
    assert ca.max() > 0.0
    assert np.abs(ca - cb).max() <= 1e-6 * ca.max()


def test_dense_solve_also_solves_the_closures(monkeypatch):
    """The dense solve (the reference arithmetic) with the closures in the correction: the same walk as the sparse."""
    import aquarom.quadruped.multibody.sim as S

    b = _walk("correction", duration=1.0)
    monkeypatch.setattr(S, "DEFAULT_SOLVE", "dense")
    a = _walk("correction", duration=1.0)
    assert a.ok and b.ok
    assert np.abs(a.states - b.states).max() <= 1e-9 * np.abs(a.states).max()


def test_the_closures_force_is_mujocos_at_the_unconstrained_step():
    """What the correction puts in its right-hand side is MuJoCo's own constraint force at ``qacc_smooth``.

    MuJoCo's CG solver with no iteration and no warm start stops at the unconstrained acceleration and reports
    the soft constraints' force there: computed on a copy of the same state, it must equal the correction's.
    """
    from aquarom.quadruped.multibody._kernels import step_kernels
    from aquarom.quadruped.multibody.stepper import Stepper

    s = Stepper("paper", "firm_mud", dt=1e-3)
    s.reset(settle_time=0.1)
    s.step(s.q_stance + 0.05)
    mj = s.physics.mujoco
    m, d = s.physics.model, s.physics.data
    ref = mj.MjData(m)
    mj.mj_copyData(ref, m, d)
    qvel0 = d.qvel.copy()
    s.physics.step2(1.0)
    assert np.array_equal(d.qacc, d.qacc_smooth)
    assert step_kernels("compiled")[1](s._fc, s._packed, d.efc_J, d.efc_D, d.efc_aref, d.nefc)
    mine = d.qfrc_constraint.copy()
    saved = (m.opt.solver, m.opt.iterations, m.opt.disableflags)
    m.opt.solver = int(mj.mjtSolver.mjSOL_CG)
    m.opt.iterations = 0
    m.opt.disableflags |= int(mj.mjtDisableBit.mjDSBL_WARMSTART)
    try:
        mj.mj_forward(m, ref)
    finally:
        m.opt.solver, m.opt.iterations, m.opt.disableflags = saved
    assert np.array_equal(ref.qacc, ref.qacc_smooth)  # MuJoCo stopped where the correction starts
    assert np.abs(mine).max() > 1.0  # the closures do load the unconstrained step
    np.testing.assert_allclose(mine, ref.qfrc_constraint, rtol=1e-9, atol=1e-9 * np.abs(mine).max())
    assert not np.array_equal(d.qvel, qvel0)  # (the correction stepped)


def test_engine_mode_leaves_mujocos_step_to_mujoco():
    """``constraints="engine"``: ``Physics.step2`` is ``mj_step2`` itself, time and all."""
    from aquarom.quadruped.multibody.stepper import Stepper

    s = Stepper("paper", "firm_mud", dt=1e-3)
    s.reset(settle_time=0.05)
    mj = s.physics.mujoco
    m, d = s.physics.model, s.physics.data
    ref = mj.MjData(m)
    mj.mj_copyData(ref, m, d)
    s.physics.step2(0.0)
    mj.mj_step2(m, ref)
    assert np.array_equal(d.qvel, ref.qvel) and np.array_equal(d.qacc, ref.qacc) and d.time == ref.time
    t0 = d.time
    s.physics.step2(1.0)
    assert d.time == pytest.approx(t0 + m.opt.timestep, abs=1e-15)  # the correction's stage advances time too


def test_option_is_validated():
    from aquarom.errors import ParameterError
    from aquarom.quadruped.multibody import StepOptions

    with pytest.raises(ParameterError, match="constraints"):
        StepOptions(constraints="newton")


@pytest.mark.parametrize("path", ["period_kernel", "python"])
def test_data_time_advances_one_step_per_step(path):
    """The compiled steps skip ``mj_step2``'s time update with the closures in the correction: the loop makes it up."""
    from aquarom.quadruped.multibody.stepper import Stepper

    s = Stepper("paper", "firm_mud", dt=1e-3)
    s.reset(settle_time=0.02)
    d = s.physics.data
    t0 = float(d.time)
    step = s.step if path == "period_kernel" else s._python_step
    r = step(s.q_stance)
    assert r.steps == s.n_sub > 1
    assert d.time == pytest.approx(t0 + r.steps * 1e-3, abs=1e-12)
