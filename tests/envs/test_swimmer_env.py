"""TridentSwim-v0 and its vector env: continuity, spaces, rewards, autoreset, seeding."""

from __future__ import annotations

import math

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from aquarom.envs import register_envs  # noqa: E402
from aquarom.envs.swimmer import TridentSwimEnv, TridentSwimVector  # noqa: E402
from aquarom.errors import ParameterError  # noqa: E402
from aquarom.integrate import Dopri5  # noqa: E402
from aquarom.swimmer import JointTrajectory, simulate  # noqa: E402
from aquarom.swimmer.control import GaitPolicy  # noqa: E402

TIGHT = Dopri5(rtol=1e-11, atol=1e-14)


def _roll(env, actions, joint_angles):
    env.reset(options={"joint_angles": joint_angles})
    for a in actions:
        env.step(a)
    return env.state


@pytest.mark.parametrize("model,gait", [("sc", "rowing"), ("pf", "sinusoid")])
def test_k_steps_equal_one_simulation_of_the_piecewise_linear_input(model, gait):
    """Stepping k times = one ``simulate`` of the same piecewise-linear setpoints (public path)."""
    p = GaitPolicy(gait, 2, 0.04, "linear")
    acts = [p.act() for _ in range(60)]
    u0 = p.initial_joint_angles()
    env = TridentSwimEnv(model=model, interpolation="linear", reset_noise_scale=0.0, solver=TIGHT)
    y = _roll(env, acts, u0)
    t = np.arange(61) * 0.04
    r = simulate(
        gait=JointTrajectory.from_samples(t, np.vstack([u0, acts]), interpolation="linear"),
        model=model,
        duration=float(t[-1]),
        solver=TIGHT,
    )
    assert r.ok
    ref = r.states[-1]
    keep = np.ones(ref.size, bool)
    if model == "sc":
        keep[2 * 5] = False  # positive work: a kinked integrand, outside the error control
    assert np.abs(ref[keep] - y[keep]).max() < 1e-9
    assert np.hypot(*y[:2]) > 1e-3  # it swam


def test_held_setpoints_equal_one_kernel_run_with_breakpoints():
    """The hold: k steps = one run of the kernel over the whole piecewise-constant input."""
    from aquarom.swimmer.kernels import driver
    from aquarom.swimmer.kernels.layout import MODEL_SC, N_INFO, pack_params
    from aquarom.swimmer.params import TRIDENT

    rng = np.random.default_rng(3)
    acts = rng.uniform(-0.8, 0.8, (25, 2))
    env = TridentSwimEnv(reset_noise_scale=0.0, solver=TIGHT)
    y = _roll(env, acts, np.zeros(2))
    k = len(acts)
    knots = np.arange(k + 1) * 0.04
    G = np.zeros((2, 12))
    G[:, 0] = 2.0
    G[:, 1] = [0, 1]
    G[:, 4] = 1.0
    G[:, 5] = 1.0
    G[:, 6] = k + 1
    G[:, 8] = 1.0
    ppc = np.zeros((2, k, 4))
    ppc[:, :, 0] = acts.T
    y_out = np.empty((1, 13))
    st = driver.run_from(
        MODEL_SC,
        pack_params(TRIDENT, "sc"),
        G,
        knots,
        ppc,
        0.0,
        np.zeros(13),
        knots[-1],
        knots,
        knots[-1:],
        TIGHT.rtol,
        TIGHT.atol,
        TIGHT.first_step,
        TIGHT.max_step,
        TIGHT.max_steps,
        TIGHT.max_abs,
        y_out,
        np.zeros(N_INFO),
        np.zeros(2, dtype=np.int64),
    )
    assert st == 0
    keep = np.ones(13, bool)
    keep[10] = False
    assert np.abs(y_out[0][keep] - y[keep]).max() < 1e-9
    assert abs(y[3] - acts[-1, 0]) < 0.5  # the joints follow the setpoints


VARIANTS = [
    dict(model="sc"),
    dict(model="pf"),
    dict(model="sc", interpolation="linear"),
    dict(model="sc", task="heading"),
    dict(model="pf", task="point"),
    dict(model="sc", task="point", exclude_current_positions_from_observation=False),
]


@pytest.mark.parametrize("kw", VARIANTS, ids=lambda kw: "-".join(str(v) for v in kw.values()))
def test_check_env(kw):
    check_env(TridentSwimEnv(**kw), skip_render_check=True)


def test_torque_action_on_the_kinematic_model_is_refused_with_a_remedy():
    with pytest.raises(ParameterError, match="model='sc'"):
        TridentSwimEnv(model="pf", action_type="torque")
    with pytest.raises(ParameterError, match="action_type"):
        TridentSwimEnv(action_type="force")


@pytest.mark.parametrize(
    "kw,name",
    [
        (dict(frame_dt=0.0), "frame_dt"),
        (dict(task="dance"), "task"),
        (dict(model="pf", interpolation="hold"), "linear"),
        (dict(model="xx"), "model"),
        (dict(ctrl_cost_weight=-1.0), "ctrl_cost_weight"),
    ],
)
def test_bad_arguments_are_refused(kw, name):
    with pytest.raises(ParameterError, match=name):
        TridentSwimEnv(**kw)


def test_spaces_and_observation_layout():
    env = TridentSwimEnv(exclude_current_positions_from_observation=False, reset_noise_scale=0.0)
    assert env.observation_space.shape == (10,)
    assert env.action_space.shape == (2,)
    assert np.allclose(env.action_space.high, math.pi / 2)
    env.reset(seed=0)
    o, _, _, _, info = env.step(np.array([0.5, -0.2]))
    s = env.state
    assert o[0] == info["x_position"] and o[1] == info["y_position"]
    assert np.array_equal(o, np.concatenate([s[:5], s[5:10]]))
    e2 = TridentSwimEnv(reset_noise_scale=0.0)
    assert e2.observation_space.shape == (8,)  # Swimmer-v5's size
    assert e2.dt == 0.04


def test_determinism_under_a_seed():
    def run(seed):
        env = TridentSwimEnv()
        o, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        obs = [o]
        for _ in range(20):
            obs.append(env.step(env.action_space.sample())[0])
        return np.array(obs)

    a, b, c = run(5), run(5), run(6)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_forward_reward_and_info_by_hand():
    env = TridentSwimEnv(reset_noise_scale=0.0)
    env.reset(seed=0)
    x0 = env.state[:2]
    a = np.array([0.7, 0.4])
    _, r, term, trunc, info = env.step(a)
    x1 = env.state[:2]
    vx, vy = (x1 - x0) / 0.04
    assert info["x_velocity"] == pytest.approx(vx, abs=1e-15)
    assert info["y_velocity"] == pytest.approx(vy, abs=1e-15)
    ctrl = 1e-4 * float(a @ a)
    assert info["reward_ctrl"] == pytest.approx(-ctrl, rel=1e-12)
    assert info["reward_forward"] == pytest.approx(vx, abs=1e-15)
    assert r == pytest.approx(vx - ctrl, abs=1e-15)
    assert info["distance_from_origin"] == pytest.approx(math.hypot(*x1))
    assert info["energy_j"] != 0.0 and math.isfinite(info["energy_j"])
    assert info["motor_limited"].shape == (2,) and info["reason"] == "success"
    assert not term and not trunc


def test_motor_limit_flag_is_raised_by_a_large_jump():
    env = TridentSwimEnv(reset_noise_scale=0.0, frame_dt=0.005)
    env.reset(seed=0)
    info = env.step(np.array([1.5, -1.5]))[4]
    # 5 N m/rad * 1.5 rad = 7.5 N m against a 0.255 N m stall torque
    assert info["motor_limited"].all()


def test_heading_and_point_rewards_and_termination_by_hand():
    env = TridentSwimEnv(task="heading", target_heading=1.0, reset_noise_scale=0.0)
    env.reset(seed=0)
    a = np.array([0.3, 0.1])
    _, r, _, _, info = env.step(a)
    th = env.state[2]
    assert r == pytest.approx(-abs(th - 1.0) - 1e-4 * float(a @ a), abs=1e-14)
    assert info["heading_error"] == pytest.approx(th - 1.0)

    env = TridentSwimEnv(task="point", target_point=(0.1, 0.05), reset_noise_scale=0.0)
    env.reset(seed=0)
    _, r, term, _, info = env.step(a)
    d0 = math.hypot(0.1, 0.05)
    d1 = math.hypot(env.state[0] - 0.1, env.state[1] - 0.05)
    assert r == pytest.approx((d0 - d1) / 0.04 - 1e-4 * float(a @ a), abs=1e-12)
    assert info["distance_to_target"] == pytest.approx(d1) and not term

    env = TridentSwimEnv(task="point", target_point=(0.001, 0.0), arrival_radius=0.01, reset_noise_scale=0.0)
    env.reset(seed=0)
    assert env.step(a)[2]  # arrived: terminated


def _singles_next_step(kw, seed, actions, max_episode_steps):
    """A loop of single envs with NEXT_STEP autoreset and TimeLimit truncation, by hand."""
    n = actions.shape[1]
    envs = [TridentSwimEnv(**kw) for _ in range(n)]
    obs = np.array([e.reset(seed=seed + i)[0] for i, e in enumerate(envs)])
    done = np.zeros(n, bool)
    steps = np.zeros(n, int)
    out = [(obs, None, None, None)]
    for a in actions:
        o_k, r_k, te_k, tr_k = [], [], [], []
        for i, e in enumerate(envs):
            if done[i]:
                o, _ = e.reset()
                r, te, tr = 0.0, False, False
                steps[i] = 0
            else:
                o, r, te, _, _ = e.step(a[i])
                steps[i] += 1
                tr = steps[i] >= max_episode_steps and not te
            done[i] = te or tr
            o_k.append(o)
            r_k.append(r)
            te_k.append(te)
            tr_k.append(tr)
        out.append((np.array(o_k), np.array(r_k), np.array(te_k), np.array(tr_k)))
    return out


def test_vector_equals_a_loop_of_singles_with_next_step_autoreset():
    kw = dict(task="point", target_point=(0.0, -0.01), arrival_radius=0.007)
    n, k, seed, mes = 4, 30, 11, 9
    actions = np.random.default_rng(0).uniform(-1.2, 1.2, (k, n, 2))
    ref = _singles_next_step(kw, seed, actions, mes)
    vec = TridentSwimVector(n, max_episode_steps=mes, **kw)
    assert vec.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.NEXT_STEP
    o, _ = vec.reset(seed=seed)
    assert np.array_equal(o, ref[0][0])
    n_term = n_trunc = 0
    for step, a in enumerate(actions, start=1):
        o, r, te, tr, info = vec.step(a)
        ro, rr, rte, rtr = ref[step]
        assert np.array_equal(o, ro), step
        assert np.array_equal(r, rr) and np.array_equal(te, rte) and np.array_equal(tr, rtr), step
        n_term += te.sum()
        n_trunc += tr.sum()
    assert n_term > 0 and n_trunc > 0  # both autoreset paths were exercised
    assert info["x_velocity"].shape == (n,) and info["motor_limited"].shape == (n, 2)


def test_registered_and_made_through_gymnasium():
    register_envs()
    register_envs()  # idempotent
    env = gymnasium.make("aquarom/TridentSwim-v0", model="pf")
    o, _ = env.reset(seed=0)
    assert o.shape == (8,)
    assert env.spec.max_episode_steps == 1000
    venv = gymnasium.make_vec("aquarom/TridentSwim-v0", num_envs=3, vectorization_mode="vector_entry_point")
    o, _ = venv.reset(seed=0)
    assert o.shape == (3, 8)
    assert isinstance(venv.unwrapped, TridentSwimVector)


def test_vector_threads_give_the_same_steps():
    acts = np.random.default_rng(2).uniform(-1.0, 1.0, (6, 5, 2))
    out = []
    for threads in (1, 2):
        v = TridentSwimVector(5, threads=threads)
        o, _ = v.reset(seed=4)
        for a in acts:
            o = v.step(a)[0]
        out.append(o)
    assert np.array_equal(out[0], out[1])
    with pytest.raises(ParameterError, match="threads"):
        TridentSwimVector(2, threads=0)


@pytest.mark.parametrize("kw", [dict(), dict(model="pf"), dict(action_type="torque"), dict(task="heading")])
def test_vector_returns_arrays_that_later_steps_do_not_change(kw):
    """What a step returns is the caller's: later steps and autoresets leave it as it was.

    (Found by a bit-for-bit comparison: the PF vector's ``info["x_velocity"]`` was a view of the
    environment's own velocity store, so the autoreset that followed a truncation zeroed it in the
    caller's hands.) The info values also equal the single environments' on the same seeds.
    """
    n, k, seed, mes = 3, 12, 5, 4
    vec = TridentSwimVector(n, max_episode_steps=mes, **kw)
    hi = vec.single_action_space.high
    actions = np.random.default_rng(3).uniform(-1.2, 1.2, (k, n, 2)) * hi
    singles = [TridentSwimEnv(**kw) for _ in range(n)]
    for i, e in enumerate(singles):
        e.reset(seed=seed + i)
    vec.reset(seed=seed)
    held, snapshots = [], []
    done = np.zeros(n, bool)
    steps = np.zeros(n, int)
    for a in actions:
        out = vec.step(a)
        o, r, te, tr, info = out
        arrays = [o, r, te, tr, *(np.asarray(v) for v in info.values())]
        held.append(arrays)
        snapshots.append([x.copy() for x in arrays])
        for i, e in enumerate(singles):
            if done[i]:
                e.reset()
                steps[i] = 0
                continue
            _, _, s_te, _, s_info = e.step(a[i])
            steps[i] += 1
            for key, v in info.items():
                assert np.array_equal(v[i], s_info[key]), key
            done[i] = s_te or steps[i] >= mes
    assert done.any() or steps.max() >= mes  # an autoreset happened
    for arrays, snaps in zip(held, snapshots):
        for x, s in zip(arrays, snaps):
            assert np.array_equal(x, s, equal_nan=True)
