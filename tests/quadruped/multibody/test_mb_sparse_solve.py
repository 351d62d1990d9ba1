"""The sparse solve of the implicit soil/servo correction against the dense one it replaced.

The two solve the same linear systems (``H = M + Je^T D Je + servos``) by different arithmetic, so
they agree to rounding, not bit for bit: per step to 1e-10 relative in the state (measured: ~1e-12;
see the per-step test for the saturated servos and the stick-regime forces), and over a
3 s walk to 1e-6 relative in speed, cost of transport and peak foot force (measured: the states differ
by ~1e-12 relative after 3 s; the walk is not chaotic at this scale, the margin covers other CPUs and
BLAS-free reorderings of the sums).
"""

from __future__ import annotations

import numpy as np
import pytest


def _arrow_matrix(rng, legs=3, leg=4, trunk=6):
    """A random SPD matrix with the model's structure: dense leg blocks, a dense trunk, leg-trunk borders."""
    n = legs * leg + trunk
    B = np.zeros((n, n))
    for L in range(legs):
        s = slice(L * leg, (L + 1) * leg)
        B[s, s] = rng.normal(size=(leg, leg))
        B[n - trunk :, s] = rng.normal(size=(trunk, leg))
    B[n - trunk :, n - trunk :] = rng.normal(size=(trunk, trunk))
    H = B @ B.T + n * np.eye(n)
    # the borders of a leg touch its own block and the trunk only (as in the model)
    return H


def test_envelope_cholesky_equals_dense_factor_and_solves():
    from aquarom.quadruped.multibody import _kernels as K

    rng = np.random.default_rng(4)
    H = _arrow_matrix(rng)
    n = H.shape[0]
    Hp = np.tril(H).copy()
    fnz = np.zeros(n, dtype=np.int64)
    assert K._env_factor(Hp, fnz, n)
    L = np.tril(Hp)
    np.testing.assert_allclose(L, np.linalg.cholesky(H), rtol=1e-12, atol=1e-12)
    assert fnz[0] == 0 and fnz[4] == 4 and fnz[n - 1] == 0  # leg rows start at their block, trunk rows at 0
    b = np.zeros(n)
    b[5:7] = (1.0, -2.0)
    b[n - 3] = 0.5
    y = b.copy()
    K._env_forward(Hp, fnz, y, 4, n)
    np.testing.assert_allclose(y, np.linalg.solve(L, b), rtol=1e-12, atol=1e-14)
    # leg 1's block and the trunk only: legs 2, 3 stay exactly zero (what the correction's skips rely on)
    assert np.array_equal(np.flatnonzero(y), np.r_[5:8, n - 6 : n])
    K._env_backward(Hp, fnz, y, n)
    np.testing.assert_allclose(y, np.linalg.solve(H, b), rtol=1e-11, atol=1e-14)
    bad = np.tril(H - 2.0 * np.linalg.eigvalsh(H).max() * np.eye(n)).copy()
    assert not K._env_factor(bad, fnz, n)


def _row_by_row_factor(Hp, fnz, n):
    """The envelope Cholesky one row at a time (the factor's definition, plain Python)."""
    for i in range(n):
        fi = fnz[i]
        for j in range(fi, i):
            s = Hp[i, j]
            for k in range(max(fi, fnz[j]), j):
                s -= Hp[i, k] * Hp[j, k]
            Hp[i, j] = s / Hp[j, j]
        s = Hp[i, i]
        for k in range(fi, i):
            s -= Hp[i, k] * Hp[i, k]
        Hp[i, i] = np.sqrt(s)


@pytest.mark.parametrize("legs", [1, 3, 4])
def test_paired_rows_factor_is_the_row_by_row_factor_bit_for_bit(legs):
    """The factor takes two rows of the same envelope at once; every entry must keep its terms and their order."""
    from aquarom.quadruped.multibody import _kernels as K

    H = _arrow_matrix(np.random.default_rng(10 + legs), legs=legs, leg=4, trunk=7)  # odd trunk: a single row left
    n = H.shape[0]
    Hp = np.tril(H).copy()
    fnz = np.zeros(n, dtype=np.int64)
    assert K._env_factor(Hp, fnz, n)
    ref = np.tril(H).copy()
    _row_by_row_factor(ref, fnz, n)
    assert np.array_equal(Hp, ref)


def _stepper_after_walking(torque_limit=None):
    from aquarom.quadruped.multibody.stepper import Stepper

    s = Stepper("paper", "firm_mud", dt=1e-3)
    if torque_limit is not None:
        s._kparams = s._kparams._replace(torque_limit=torque_limit)
        s._fc = s._kparams.pack()
    s.reset(settle_time=0.1)
    return s


#: The loop state the correction writes (and reads): a test restores it before each correction.
_CORRECTED = ("qvel", "qpos", "f_prev", "in_contact", "n_prev", "tau")


@pytest.fixture(scope="module")
def stepped():
    """A stepper one control step off stance (+0.05 rad) and through its ``mj_step2`` stage (``Physics.step2``; and the dense inertia),
    the state before its correction; and ``restore()``, which puts back the state the correction changes.

    Module scope: the correction (compiled, reference, dense or sparse) writes only the arrays of
    ``_CORRECTED`` (MuJoCo's ``efc_J``/``efc_D`` and the inertia are read only), so a test that calls
    ``restore()`` before each correction starts from the same state whatever ran before it.
    """
    s = _stepper_after_walking()
    s.step(s.q_stance + 0.05)
    mj = s.physics.mujoco
    m, d = s.physics.model, s.physics.data
    a = s._arrays
    s.physics.step2(s._kparams.constraints)
    mj.mj_fullM(m, d, a.mfull)
    assert np.count_nonzero(a.act_len[a.soil_act[:, 2]] < s._kparams.radius) >= 2  # feet down: contact rows
    keep = {n: getattr(a, n).copy() for n in _CORRECTED}

    def restore():
        for n, v in keep.items():
            getattr(a, n)[...] = v

    return s, restore


def _post_both(s, backend="compiled"):
    """One correction from the same state with the dense and the sparse solve: (qvel, f_prev, tau) each."""
    from aquarom.quadruped.multibody._kernels import step_kernels

    mj = s.physics.mujoco
    m, d = s.physics.model, s.physics.data
    a = s._arrays
    s.physics.step2(s._kparams.constraints)
    mj.mj_fullM(m, d, a.mfull)
    keep = [x.copy() for x in (a.qvel, a.qpos, a.f_prev, a.in_contact, a.n_prev, a.tau)]
    out = {}
    for solve in (0.0, 1.0):
        for x, v in zip((a.qvel, a.qpos, a.f_prev, a.in_contact, a.n_prev, a.tau), keep):
            x[...] = v
        post = step_kernels(backend if solve else "compiled")[1]
        assert post(s._kparams._replace(solve=solve).pack(), s._packed, d.efc_J, d.efc_D, d.efc_aref, d.nefc)
        out[solve] = (a.qvel.copy(), a.f_prev.copy(), a.tau.copy())
    return out[0.0], out[1.0]


def _close(x, y, rel):
    scale = max(float(np.abs(x).max()), 1e-300)
    return float(np.abs(x - y).max()) <= rel * scale


@pytest.mark.parametrize("torque_limit,rel_state", [(None, 1e-10), (0.6, 1e-9)])
def test_sparse_step_equals_dense_step(torque_limit, rel_state):
    """Per step, from the same states (standing, then swinging setpoints): the velocities to 1e-10 relative.

    With every servo saturated (limit 0.6 N m) the legs lose the servo stiffness in ``H``, whose
    conditioning then amplifies rounding: 1e-9 (measured 2e-10; 1e-12 unsaturated). The forces (foot,
    servo) to 1e-7: in the stick regime they solve the contact system S = I - h diag(d) A with
    d ~ mu_s N / v_th, whose conditioning amplifies the rounding difference (measured 3e-9 saturated,
    1e-12 otherwise).
    """
    s = _stepper_after_walking(torque_limit)
    rng = np.random.default_rng(2)
    clamped = 0
    loaded = 0
    for k in range(6):
        s.step(s.q_stance + rng.normal(scale=0.03, size=8))
        dense, sparse = _post_both(s)
        for x, y, rel in zip(dense, sparse, (rel_state, 1e-7, 1e-7)):
            assert _close(x, y, rel), (k, np.abs(x - y).max())
        loaded += int(np.count_nonzero(dense[1][:, 2] > 0.0))
        if torque_limit is not None:
            clamped += int(np.sum(np.isclose(np.abs(dense[2]), torque_limit, rtol=0, atol=1e-12)))
        s.physics.mujoco.mj_step1(s.physics.model, s.physics.data)  # back to the loop's state between steps
        s._pre(0, s._fc, s._packed_pre)
    assert loaded >= 6  # feet on the ground: the contact rows were in the solve
    if torque_limit is not None:
        assert clamped > 0  # the saturated branch (the servo active set) was exercised


def test_sparse_reference_twin_equals_compiled(stepped):
    """The plain-Python twin of the sparse path agrees with the compiled one to rounding."""
    from aquarom.quadruped.multibody._kernels import step_kernels

    s, restore = stepped
    a, d = s._arrays, s.physics.data
    res = []
    for backend in ("compiled", "reference"):
        restore()
        assert step_kernels(backend)[1](s._fc, s._packed, d.efc_J, d.efc_D, d.efc_aref, d.nefc)
        res.append((a.qvel.copy(), a.f_prev.copy()))
    for x, y in zip(*res):
        assert _close(x, y, 1e-12)


def test_sparse_stepper_does_not_need_the_dense_inertia():
    """The sparse path never fills mj_fullM's buffer: the stepper walks with it left at zero."""
    s = _stepper_after_walking()
    r = s.step(s.q_stance + 0.05)
    assert r.reason.name == "SUCCESS" and r.steps == s.n_sub
    assert not s._arrays.mfull.any()


def _cot(r):
    """Cost of transport over the run: mechanical joint energy / (underwater weight x distance) [-]."""
    names = [f"{leg}_{j}" for leg in ("LF", "RF", "LH", "RH") for j in ("q1", "q2")]
    tau = np.column_stack([np.asarray(r.outputs[f"{n}_torque"]) for n in names])
    qd = np.column_stack([r[f"{n}_rate"] for n in names])
    energy = float(np.sum(np.abs(tau * qd)[1:]) * (r.t[1] - r.t[0]))
    return energy / (r.summary()["underwater_weight_n"] * float(r["x"][-1] - r["x"][0]))


@pytest.mark.filterwarnings("ignore::aquarom.errors.AquaromWarning")
def test_sparse_walk_equals_dense_walk(walk_gait, monkeypatch):
    """A 3.2 s walk on firm mud: speed, cost of transport and peak foot force to 1e-6, states to 1e-9."""
    import aquarom.quadruped.multibody.sim as S
    from aquarom.quadruped.multibody import StepOptions, simulate

    runs = {}
    for solve in ("dense", "sparse"):
        monkeypatch.setattr(S, "DEFAULT_SOLVE", solve)
        opts = StepOptions(dt=1e-3, log_dt=0.005, settle_time=0.2)
        runs[solve] = simulate("paper", walk_gait, soil="firm_mud", solver=opts, duration=3.2)
    a, b = runs["dense"], runs["sparse"]
    assert a.ok and b.ok and np.array_equal(a.t, b.t)
    assert not np.array_equal(a.states, b.states)  # different arithmetic: not bit for bit...
    assert _close(a.states, b.states, 1e-9)  # ...but the same trajectory
    assert a.walking_speed() > 0.01
    assert abs(a.walking_speed() - b.walking_speed()) <= 1e-6 * abs(a.walking_speed())
    assert abs(_cot(a) - _cot(b)) <= 1e-6 * abs(_cot(a))
    pa, pb = a.summary()["peak_foot_load_n"], b.summary()["peak_foot_load_n"]
    assert abs(pa - pb) <= 1e-6 * pa


def test_bad_solve_name_is_refused(walk_gait, monkeypatch):
    import aquarom.quadruped.multibody.sim as S
    from aquarom.errors import ParameterError
    from aquarom.quadruped.multibody import simulate

    monkeypatch.setattr(S, "DEFAULT_SOLVE", "cholmod")
    with pytest.raises(ParameterError, match="DEFAULT_SOLVE = 'cholmod'"):
        simulate("paper", walk_gait, soil="firm_mud", duration=0.1)


@pytest.mark.parametrize("solve", [1.0, 0.0])
def test_correction_reads_no_stale_workspace(stepped, solve):
    """The fused loop reuses one workspace: filled with NaN (ints -1, flags True) it gives the same step, bit for bit.

    The correction sets each scratch entry it reads in the same step (it zeroes only what it accumulates
    into); a read of a stale entry would carry the NaN (or the garbage index) into the result.
    """
    from aquarom.quadruped.multibody import _kernels as K

    s, restore = stepped
    a, d = s._arrays, s.physics.data
    fc = s._kparams._replace(solve=solve).pack()
    res = []
    for stale in (False, True):
        restore()
        W = K.post_workspace(a.qvel.shape[0], a.soil_act.shape[0], 2 * a.servo_act.shape[0])
        if stale:
            for w in W:
                w[...] = True if w.dtype == np.bool_ else (-1 if w.dtype.kind == "i" else np.nan)
        assert K._post_core(fc, s._packed, d.efc_J, d.efc_D, d.efc_aref, d.nefc, W)
        res.append(np.concatenate([a.qvel, a.f_prev.ravel(), a.tau, a.n_prev]))
    assert np.isfinite(res[0]).all() and np.array_equal(res[0], res[1])
