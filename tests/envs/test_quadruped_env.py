"""SeabedQuadruped-v0: the checker, seeding, hand-computed rewards, each termination, the IK gait policy, render."""

from __future__ import annotations

import os
import warnings

import numpy as np
import pytest

# headless: offscreen EGL unless a display or a backend was chosen (as aquarom's own import of mujoco does)
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

gymnasium = pytest.importorskip("gymnasium")
pytest.importorskip("mujoco")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import aquarom.envs  # noqa: E402,F401  (registers aquarom/...)
from aquarom.envs.quadruped import SeabedQuadrupedEnv  # noqa: E402
from aquarom.errors import ParameterError  # noqa: E402
from aquarom.quadruped.multibody import GaitPolicy  # noqa: E402
from aquarom.quadruped.multibody.stepper import OBS_SIZE, obs_slice  # noqa: E402


@pytest.fixture(scope="module")
def env():
    e = SeabedQuadrupedEnv(settle_time=0.1)
    yield e
    e.close()


def test_check_env_and_registration():
    e = gymnasium.make("aquarom/SeabedQuadruped-v0", settle_time=0.05)
    assert e.spec.max_episode_steps == 500
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the checker's note on the unbounded observation Box
        check_env(e.unwrapped, skip_render_check=True)
    assert e.observation_space.shape == (OBS_SIZE,) and e.action_space.shape == (8,)
    lo, hi = e.action_space.low, e.action_space.high
    q = e.unwrapped.stepper.q_stance
    assert np.allclose(hi - q, 0.5) and np.allclose(q - lo, 0.5)
    e.close()


def test_determinism_under_a_seed(env):
    rng = np.random.default_rng(0)
    acts = [env.unwrapped.stepper.q_stance + rng.uniform(-0.05, 0.05, 8) for _ in range(4)]

    def roll(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        rews = []
        for a in acts:
            o, r, *_ = env.step(a)
            out.append(o)
            rews.append(r)
        return np.array(out), np.array(rews)

    o1, r1 = roll(7)
    o2, r2 = roll(7)
    o3, _ = roll(8)
    assert np.array_equal(o1, o2) and np.array_equal(r1, r2)
    assert not np.array_equal(o1[0], o3[0])  # the reset noise follows the seed


def test_reward_by_hand(env):
    """reward = w_fwd * dx / T - w_cot * E / (W * max(|dx|, v_min T)), E = dt * sum |tau qd| from the log."""
    pol = GaitPolicy()
    obs, info = env.reset(seed=1)
    pol.reset()
    st = env.unwrapped.stepper
    W = st.robot.underwater_weight()
    T = st.control_period
    x0 = info["x_position"]
    for _ in range(30):
        obs, r, term, trunc, info = env.step(pol.act(obs))
        assert not term
        rec = st.recorder
        E = st.options.dt * float(np.abs(rec.tau[1:] * rec.qd[1:]).sum())
        dx = info["x_position"] - x0
        cot = E / (W * max(abs(dx), 0.01 * T))
        assert info["energy_j"] == pytest.approx(E, rel=1e-12)
        assert info["x_velocity"] == pytest.approx(dx / T, rel=1e-12)
        assert r == pytest.approx(1.0 * dx / T - 0.001 * cot, rel=1e-12, abs=1e-15)
        x0 = info["x_position"]


def test_reward_cost_floor_while_standing():
    """Holding the stance: |dx| below v_min T, so the CoT's distance is v_min T (no infinite CoT)."""
    # cot_min_speed 0.5 m/s: well above the creep of a robot still settling into the mud
    e = SeabedQuadrupedEnv(
        settle_time=0.3, cot_weight=1.0, forward_reward_weight=0.0, reset_noise_scale=0.0, cot_min_speed=0.5
    )
    e.reset(seed=0)
    _, r, term, _, info = e.step(e.stepper.q_stance)
    T = e.stepper.control_period
    dx = info["x_velocity"] * T
    assert not term and abs(dx) < 0.5 * T
    assert info["cot"] == pytest.approx(info["energy_j"] / (e.weight * 0.5 * T), rel=1e-12)
    assert r == pytest.approx(-info["cot"], rel=1e-12)


@pytest.mark.parametrize(
    "kwargs,reason",
    [
        ({"max_tilt_deg": 0.5}, "fell_over"),
        ({"max_closure_error": 1e-9}, "constraint_violated"),
        ({"bearing_limit_factor": 0.5}, "bearing_limit"),
    ],
)
def test_each_termination_reason(kwargs, reason):
    from aquarom.results import Reason

    e = SeabedQuadrupedEnv(settle_time=0.0, **kwargs)
    obs, _ = e.reset(seed=0)
    pol = GaitPolicy()
    pol.reset()
    for _ in range(200):
        obs, r, term, trunc, info = e.step(pol.act(obs))
        if term:
            break
    assert term and info["termination"] == reason
    assert Reason[reason.upper()].hint in info["message"]
    assert np.isfinite(r)


def test_foot_action_outside_workspace_terminates():
    e = SeabedQuadrupedEnv(settle_time=0.0, action_type="foot", foot_span=(0.6, 0.6))
    e.reset(seed=0)
    centre = np.tile(e.stepper.stance_point, 4)
    _, _, term, _, info = e.step(centre)  # the stance itself: fine
    assert not term
    _, _, term, _, info = e.step(e.action_space.high)
    assert term and info["termination"] == "left_workspace"


def test_truncation_at_the_time_limit():
    e = gymnasium.make("aquarom/SeabedQuadruped-v0", settle_time=0.0, max_episode_steps=3)
    e.reset(seed=0)
    flags = [e.step(e.unwrapped.stepper.q_stance)[3] for _ in range(3)]
    assert flags == [False, False, True]


def test_gait_policy_walks_forward(env):
    """The IK gait (the servo loop is the model's) walks forward and beats standing still."""
    pol = GaitPolicy(control_period=env.unwrapped.dt)

    def episode(policy, n=150):
        obs, info = env.reset(seed=3)
        x0 = info["x_position"]
        ret = 0.0
        for _ in range(n):
            obs, r, term, trunc, info = env.step(policy(obs))
            ret += r
            assert not term, info["message"]
        return info["x_position"] - x0, ret, obs

    pol.reset()
    dx, ret, obs = episode(pol.act)
    dx0, ret0, _ = episode(lambda o: env.unwrapped.stepper.q_stance)
    assert dx > 0.03  # 3 s: some 1-2 cm/s on firm mud with held setpoints
    assert abs(dx0) < 0.005 and ret > ret0
    assert obs[obs_slice("trunk_height")][0] > 0.2  # still standing


_RENDER = """
import json
import numpy as np
from aquarom.envs.quadruped import SeabedQuadrupedEnv
e = SeabedQuadrupedEnv(settle_time=0.0, render_mode="rgb_array", width=64, height=48)
e.reset(seed=0)
img = e.render()
e.close()
print(json.dumps({"shape": list(img.shape), "dtype": str(img.dtype), "std": float(img.std())}))
"""


def test_render_rgb_array():
    """MuJoCo's offscreen renderer in a fresh process (as ``tests/quadruped/multibody`` renders its video):
    in a full single-process suite run, offscreen GL on Mesa's software renderer once aborted the
    interpreter and once returned a blank frame, late in the run, while this test passes alone."""
    import json
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-c", _RENDER], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    img = json.loads(r.stdout.strip().splitlines()[-1])
    assert img["shape"] == [48, 64, 3] and img["dtype"] == "uint8" and img["std"] > 1.0
    assert SeabedQuadrupedEnv(settle_time=0.0).render() is None


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"action_type": "torque"}, "action_type"),
        ({"control_period": 0.0205}, "control_period"),
        ({"render_mode": "human"}, "render_mode"),
        ({"cot_weight": -1.0}, "cot_weight"),
    ],
)
def test_bad_arguments_are_refused(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        SeabedQuadrupedEnv(**kwargs)


def test_default_step_is_the_accuracy_bands_top_and_dt_stays_a_keyword():
    """The env's default model step is 2 ms (inside DT_ACCURATE); ``dt=1e-3`` halves it, same control period."""
    from aquarom.quadruped.multibody.params import DT_ACCURATE

    fast = SeabedQuadrupedEnv(settle_time=0.0)
    fine = SeabedQuadrupedEnv(settle_time=0.0, dt=1e-3)
    try:
        assert fast.stepper.options.dt == pytest.approx(2e-3) and fast.stepper.options.dt <= DT_ACCURATE
        assert fine.stepper.options.dt == pytest.approx(1e-3)
        assert fast.dt == fine.dt == pytest.approx(0.02)
        fast.reset(seed=0)
        fine.reset(seed=0)
        r_fast = fast.stepper.step(fast.stepper.q_stance)
        r_fine = fine.stepper.step(fine.stepper.q_stance)
        assert (r_fast.steps, r_fine.steps) == (10, 20)
        assert r_fast.duration == pytest.approx(r_fine.duration)
    finally:
        fast.close()
        fine.close()
