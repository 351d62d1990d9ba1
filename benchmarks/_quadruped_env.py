"""Shared part of the quadruped benchmarks: ``SeabedQuadruped-v0`` before/after and MuJoCo's ceiling, one run.

* "before": the previous release's per-period path (``stepper.PERIOD_KERNEL = False``: the fused
  steps, then the setpoint change and the period's reductions in numpy; MuJoCo's island discovery
  on, ``mjcf.DISABLE_ISLANDS = False``);
* "after": the defaults (the whole period in one compiled call, ``run_period``; islands off).

Both walk the same episode bit for bit (``tests/quadruped/multibody/test_mb_period_kernel.py``).
The repeats alternate before/after so that a change of the machine's load hits both alike.
The ceiling: bare ``mj_step`` of the environment's own model at its ``dt``, from snapshots of
the walk (servos made passive, soil forces held; as ``quadruped_multibody_speed.py``), with the
islands on and off.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

ENV_ID = "aquarom/SeabedQuadruped-v0"
VARIANTS = ("before", "after")


def _make(variant: str, dt: float) -> Any:
    import gymnasium as gym

    import aquarom.envs  # noqa: F401  (registers aquarom/...)
    import aquarom.quadruped.multibody.mjcf as mjcf_mod

    mjcf_mod.DISABLE_ISLANDS = variant != "before"  # read when the model is built
    try:
        return gym.make(ENV_ID, dt=dt).unwrapped
    finally:
        mjcf_mod.DISABLE_ISLANDS = True


def env_rates(dt: float, n_steps: int, repeats: int) -> dict[str, Any]:
    """Median real-time factor and env steps/s of each variant over ``n_steps`` GaitPolicy steps (seed 0)."""
    import aquarom.quadruped.multibody.stepper as stepper_mod
    from aquarom.quadruped.multibody import GaitPolicy

    envs = {v: _make(v, dt) for v in VARIANTS}
    rates: dict[str, list[float]] = {v: [] for v in VARIANTS}
    returns: dict[str, float] = {}
    for rep in range(repeats + 1):  # the first round: warm-up (kernels loaded)
        for v in VARIANTS:
            env = envs[v]
            stepper_mod.PERIOD_KERNEL = v != "before"
            try:
                obs, _ = env.reset(seed=0)
                pol = GaitPolicy(control_period=float(env.dt))
                total, k = 0.0, 0
                t0 = time.perf_counter()
                while k < n_steps:
                    obs, rew, term, trunc, _ = env.step(pol.act(obs))
                    total += rew
                    k += 1
                    if term or trunc:
                        break
                wall = time.perf_counter() - t0
            finally:
                stepper_mod.PERIOD_KERNEL = True
            if rep > 0:
                rates[v].append(k / wall)
            returns[v] = total
    out: dict[str, Any] = {"returns": returns}
    for v in VARIANTS:
        sps = statistics.median(rates[v])
        out[f"{v}_steps_per_s"] = sps
        out[f"{v}_rtf"] = sps * float(envs[v].dt)
        envs[v].close()
    return out


def engine_ceiling(dt: float, repeats: int, duration: float = 2.0) -> dict[str, float]:
    """Real-time factor of bare ``mj_step`` of the environment's model at ``dt`` (walking state), islands on/off."""
    import mujoco

    from aquarom.quadruped.multibody import GaitPolicy

    out: dict[str, float] = {}
    for v in VARIANTS:
        env = _make(v, dt)
        obs, _ = env.reset(seed=0)
        pol = GaitPolicy(control_period=float(env.dt))
        ph = env.stepper.physics
        m, d = ph.model, ph.data
        snaps = []
        for i in range(60):
            obs, *_ = env.step(pol.act(obs))
            if i >= 20 and i % 4 == 0:
                s = mujoco.MjData(m)
                mujoco.mj_copyData(s, m, d)
                snaps.append(s)
        m.actuator_gainprm[ph.handle.servo_act.ravel(), 0] = 0.0
        m.actuator_biasprm[ph.handle.servo_act.ravel(), :3] = 0.0
        w = mujoco.MjData(m)
        vals = []
        for _ in range(repeats):
            tot, nst = 0.0, 0
            for _ in range(max(1, int(duration / (50 * dt * len(snaps))))):
                for s in snaps:
                    mujoco.mj_copyData(w, m, s)
                    t0 = time.perf_counter()
                    for _ in range(50):
                        mujoco.mj_step(m, w)
                    tot += time.perf_counter() - t0
                    nst += 50
            vals.append(nst * dt / tot)
        out[f"engine_{v}_rtf"] = statistics.median(vals)
        env.close()
    return out
