"""TridentSwim-v0's default integrator (``ENV_SOLVER``, rtol 1e-3): its documented accuracy, the fresh
step choice after a motor-limit switch that gives it, and the batch step's reused work arrays giving what
fresh ones give."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from aquarom.envs.swimmer import ENV_SOLVER, TridentSwimEnv, TridentSwimVector  # noqa: E402
from aquarom.integrate import Dopri5  # noqa: E402
from aquarom.swimmer.control import GaitPolicy  # noqa: E402

TIGHT = Dopri5(rtol=1e-10, atol=1e-13)


def _rowing(steps: int, n: int, seed: int) -> np.ndarray:
    p = GaitPolicy("rowing", 2, 0.04, "hold")
    a = np.array([p.act() for _ in range(steps)])
    return np.repeat(a[:, None, :], n, axis=1) + np.random.default_rng(seed).normal(0, 0.05, (steps, n, 2))


def _trajectory(solver: Dopri5 | None, acts: np.ndarray, seed: int) -> np.ndarray:
    v = TridentSwimVector(acts.shape[1], max_episode_steps=None, solver=solver)
    v.reset(seed=seed)
    out = []
    for a in acts:
        v.step(a)
        out.append(v._c.y[:, :5].copy())
    return np.array(out)


def test_default_solver_is_the_documented_one_and_a_given_one_is_used():
    assert TridentSwimEnv()._c.opts is ENV_SOLVER
    assert (ENV_SOLVER.rtol, ENV_SOLVER.atol) == (1e-3, 1e-7)
    assert TridentSwimVector(2, solver=Dopri5())._c.opts.rtol == 1e-6


def test_default_stays_within_the_documented_error_over_an_episode():
    """1000 steps (40 s) of noisy rowing: centroid within 0.25 mm, heading within 5e-4 rad of rtol 1e-10."""
    acts = _rowing(1000, 3, seed=1)
    ref = _trajectory(TIGHT, acts, seed=3)
    got = _trajectory(None, acts, seed=3)
    pos = np.hypot(got[..., 0] - ref[..., 0], got[..., 1] - ref[..., 1]).max()
    head = np.abs(got[..., 2] - ref[..., 2]).max()
    path = np.abs(np.diff(ref[..., 0], axis=0)).sum(axis=0).min()
    assert path > 0.05  # the swimmers do move (the bound is not met by standing still)
    assert pos < 2.5e-4, pos
    assert head < 5e-4, head
    # and the default differs from the tight run (it is a looser integration, not the same one)
    assert pos > 1e-7


def test_batch_step_with_reused_work_arrays_equals_fresh_single_runs():
    """Swimmers stepped in one batch (work arrays shared) equal each stepped alone, bit for bit."""
    acts = _rowing(30, 4, seed=2)
    vec = TridentSwimVector(4, max_episode_steps=None)
    vec.reset(seed=11)
    singles = [TridentSwimEnv() for _ in range(4)]
    for i, e in enumerate(singles):
        e.reset(seed=11 + i)
    for a in acts:
        vec.step(a)
        for i, e in enumerate(singles):
            e.step(a[i])
    for i, e in enumerate(singles):
        np.testing.assert_array_equal(vec._c.y[i], e.state)


def _run_core(fresh: bool, solver: Dopri5, acts: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    v = TridentSwimVector(acts.shape[1], max_episode_steps=None, solver=solver)
    v._c.fresh_after_cut = fresh
    v.reset(seed=seed)
    out, counts = [], np.zeros(6)
    for a in acts:
        v.step(a)
        out.append(v._c.y[:, :5].copy())
        counts += v._c.info.sum(axis=0)
    return np.array(out), counts / acts.shape[0] / acts.shape[1]


def test_choosing_the_step_afresh_after_a_motor_switch_is_more_accurate_at_the_same_cost():
    """The environments' restart after a motor-limit cut against continuing with the proposed step.

    On held rowing setpoints (a switch in most control periods) continuing is rejected after most
    switches; choosing afresh is not, and lands nearer the tight solution (measured: 21x, 5.9e-5 against
    1.3e-3) for about the same evaluations (one more per switch, one rejected step fewer: +5 %).
    """
    from aquarom.swimmer.kernels.layout import INFO

    acts = _rowing(250, 4, seed=5)
    ref, _ = _run_core(True, TIGHT, acts, seed=2)
    ref_c, _ = _run_core(False, TIGHT, acts, seed=2)
    assert np.abs(ref - ref_c).max() < 1e-7  # at a tight tolerance the two restarts agree
    errs, counts = {}, {}
    for fresh in (False, True):
        got, counts[fresh] = _run_core(fresh, ENV_SOLVER, acts, seed=2)
        errs[fresh] = np.abs(got - ref).max()
    assert counts[True][INFO.ncut] > 0.5  # switches in most periods (the case this is for)
    assert counts[False][INFO.nreject] > 0.3 and counts[True][INFO.nreject] < 0.05
    assert counts[True][INFO.nfev] < 1.10 * counts[False][INFO.nfev]
    assert errs[True] < 0.5 * errs[False], errs
