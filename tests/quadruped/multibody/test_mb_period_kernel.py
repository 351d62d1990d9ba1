"""The whole control period in one compiled call (``run_period``) against the Python reference path.

The reference is the same Stepper with the engine unbound (``_eng = None``: the steps from
Python, the period's reductions by numpy), and the previous release's fused path
(``stepper.PERIOD_KERNEL = False``); trajectories, observations and every PeriodResult field
must agree bit for bit, and the environment's rewards and ``info`` with them.
"""

from __future__ import annotations

import numpy as np
import pytest


def _walk(st, n_periods: int, *, python: bool = False):
    from aquarom.quadruped.multibody import GaitPolicy

    st.reset()
    if python:
        st._eng = None  # what the stepper does when the engine does not bind
    pol = GaitPolicy(control_period=st.control_period)
    obs = st.observation()
    rows = []
    for _ in range(n_periods):
        r = st.step(pol.act(obs))
        obs = st.observation()
        rows.append((r, obs.copy(), st.physics.data.qpos.copy(), st.physics.data.qvel.copy()))
        if r.reason.name != "SUCCESS":
            break
    return rows


def _assert_same(rows_a, rows_b):
    assert len(rows_a) == len(rows_b) > 0
    for (ra, oa, qa, va), (rb, ob, qb, vb) in zip(rows_a, rows_b, strict=True):
        assert ra.reason is rb.reason and ra.message == rb.message
        assert (ra.steps, ra.duration, ra.x_start, ra.x_end, ra.energy) == (
            rb.steps,
            rb.duration,
            rb.x_start,
            rb.x_end,
            rb.energy,
        )
        assert np.array_equal(ra.peak_normal, rb.peak_normal)
        assert np.array_equal(ra.peak_torque, rb.peak_torque)
        assert np.array_equal(oa, ob) and np.array_equal(qa, qb) and np.array_equal(va, vb)


@pytest.mark.parametrize(("solve", "dt"), [("sparse", 2e-3), ("dense", 2e-3), ("sparse", 1e-3)])
def test_period_kernel_equals_the_python_reference(monkeypatch, solve, dt):
    import aquarom.quadruped.multibody.sim as S
    from aquarom.quadruped.multibody import Stepper

    monkeypatch.setattr(S, "DEFAULT_SOLVE", solve)
    n = 25 if dt == 2e-3 else 12  # 1 ms: 160 work terms per period, numpy's pairwise split past 128
    fused = _walk(Stepper(dt=dt), n)
    ref = _walk(Stepper(dt=dt), n, python=True)
    _assert_same(fused, ref)
    assert any(r.energy > 0 for r, *_ in fused) and any(r.peak_normal.max() > 0 for r, *_ in fused)


def test_period_kernel_equals_the_previous_fused_path(monkeypatch):
    import aquarom.quadruped.multibody.stepper as M

    new = _walk(M.Stepper(dt=2e-3), 25)
    monkeypatch.setattr(M, "PERIOD_KERNEL", False)
    old = _walk(M.Stepper(dt=2e-3), 25)
    _assert_same(new, old)


def test_a_check_that_fires_ends_both_paths_alike():
    """A closure limit the walk crosses (1.5 um; it stands at 0.6 um): RUN_CHECK, worded by Python, alike."""
    from aquarom.quadruped.multibody import Stepper

    fused = _walk(Stepper(dt=2e-3, max_closure_error=1.5e-6), 40)
    ref = _walk(Stepper(dt=2e-3, max_closure_error=1.5e-6), 40, python=True)
    assert fused[-1][0].reason.name == "CONSTRAINT_VIOLATED"
    assert fused[-1][0].steps < 10  # stopped inside the period
    _assert_same(fused, ref)


@pytest.mark.parametrize("n", [0, 1, 7, 8, 9, 80, 127, 128, 129, 160, 255, 256, 1000, 4099])
def test_pairwise_sum_rounds_as_numpy(n):
    from aquarom.quadruped.multibody._kernels import _pairwise_sum

    rng = np.random.default_rng(n)
    a = np.abs(rng.standard_normal(n)) * 10.0 ** rng.uniform(-8, 4, n)
    assert _pairwise_sum(a, 0, n) == (a.sum() if n else 0.0)


def test_environment_rewards_and_info_unchanged():
    import gymnasium as gym

    import aquarom.envs  # noqa: F401
    from aquarom.quadruped.multibody import GaitPolicy

    out = []
    for python in (False, True):
        env = gym.make("aquarom/SeabedQuadruped-v0").unwrapped
        obs, _ = env.reset(seed=3)
        if python:
            env.stepper._eng = None
        pol = GaitPolicy(control_period=env.dt)
        run = []
        for _ in range(20):
            obs, rew, term, trunc, info = env.step(pol.act(obs))
            run.append((obs.copy(), rew, term, info))
        out.append(run)
        env.close()
    for (oa, ra, ta, ia), (ob, rb, tb, ib) in zip(*out, strict=True):
        assert np.array_equal(oa, ob) and ra == rb and ta == tb
        assert ia.keys() == ib.keys()
        for key in ia:
            assert np.array_equal(ia[key], ib[key]), key


def test_island_discovery_off_changes_nothing(monkeypatch, walk_gait):
    """``mjcf.DISABLE_ISLANDS`` (MuJoCo's mj_island skipped): the same walk bit for bit, the flag really set."""
    import mujoco

    import aquarom.quadruped.multibody.mjcf as J
    from aquarom.quadruped.multibody import RobotParams, ServoParams, StepOptions, build_model, simulate

    opts = StepOptions(dt=2e-3, log_dt=2e-3, settle_time=0.05)
    on = simulate("paper", walk_gait, soil="firm_mud", duration=0.4, solver=opts)
    h = build_model(RobotParams(), ServoParams(), opts, walk_gait.stance_point())
    assert h.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_ISLAND
    monkeypatch.setattr(J, "DISABLE_ISLANDS", False)
    h = build_model(RobotParams(), ServoParams(), opts, walk_gait.stance_point())
    assert not h.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_ISLAND
    off = simulate("paper", walk_gait, soil="firm_mud", duration=0.4, solver=opts)
    assert on.ok and off.ok and on.states.shape == off.states.shape
    assert np.array_equal(on.states, off.states)
    s_on, s_off = on.summary(), off.summary()
    for s in (s_on, s_off):
        s.pop("real_time_factor", None)  # a wall-clock figure
    assert s_on == s_off and s_on["peak_foot_load_n"] > 0
