"""Gymnasium environments: steps per second, with Gymnasium's own environments measured in the same run.

Usage::

    PYTHONPATH=src .venv/bin/python benchmarks/envs_speed.py            # about a minute on 2 cores
    PYTHONPATH=src .venv/bin/python benchmarks/envs_speed.py --quick    # fewer repeats

Prints medians (of ``--repeats`` timed runs, after a warm-up run that compiles the kernels):

* ``aquarom/AquaAttitude-v0`` single environment (``gym.make``, with its wrappers), steps/s;
* the vector environment of 1024 (``gym.make_vec(..., vectorization_mode="vector_entry_point")``),
  environment steps/s (vector steps times 1024), against the issue's target of 1,000,000;
* ``aquarom/AquaAttitude3-v0`` (the three axes at once) single (unwrapped) and vector of 1024;
* the peer reference: Gymnasium ``Pendulum-v1`` single and a ``SyncVectorEnv`` of 8;
* the swimmer's part: ``TridentSwim-v0`` single and vector of 64 against Gymnasium's MuJoCo
  ``Swimmer-v5`` single and ``SyncVectorEnv`` of 8, both at 0.04 s of simulated time per step
  (``swimmer_part()`` of ``benchmarks/envs_speed_swimmer.py``, which also runs alone; its rows, the
  torque-action ones included, use the environment's default integrator, whose error against a
  rtol 1e-10 run over an episode, ``default_accuracy()``, is printed with them);
* ``aquarom/SeabedQuadruped-v0``: real-time factor of one environment (simulated time over wall
  time) stepped by the model-based ``GaitPolicy``, at dt = 2 ms (the default) and 1 ms, each with
  the previous release's per-period path (before: the fused steps, then numpy) and the current one
  (after: the whole period in one compiled call), alternating in this run, the two episodes' returns
  checked equal; MuJoCo's bare ``mj_step`` of the same model at 2 ms (the ceiling) in the same run
  (``benchmarks/_quadruped_env.py``); skipped with a message while that id is not registered.

The last lines check the issue's targets (#12): TridentSwim single >= Swimmer-v5 single, TridentSwim
vector of 64 >= 10x the Swimmer-v5 sync vector, AquaAttitude vector of 1024 >= 1,000,000 env steps/s,
SeabedQuadruped >= 50x real time.

Actions are drawn beforehand (the cost of sampling is not timed); episodes end and reset as they do.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import importlib.util  # noqa: E402
import json  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import gymnasium as gym  # noqa: E402
from _timing import timed  # noqa: E402

import aquarom.envs  # noqa: E402,F401 - registers aquarom/...

AQUA_TARGET = 1_000_000  # env steps/s for the vector of 1024 (issue #12)
QUADRUPED_ID = "aquarom/SeabedQuadruped-v0"
QUADRUPED_TARGET = 50.0  # real-time factor per environment (issue #12)


def single_steps_per_s(env: gym.Env, n: int, repeats: int) -> float:
    """Steps/s of a single environment over ``n`` steps (resetting when an episode ends)."""
    env.action_space.seed(0)
    acts = [env.action_space.sample() for _ in range(n)]

    def run() -> None:
        env.reset(seed=0)
        for a in acts:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()

    run()  # warm-up (compiles)
    med, _, _ = timed(run, repeats)
    return n / med


def vector_steps_per_s(vec: Any, n: int, repeats: int) -> float:
    """Environment steps/s of a vector environment over ``n`` vector steps (autoreset as it does)."""
    vec.action_space.seed(0)
    acts = [vec.action_space.sample() for _ in range(min(n, 64))]

    def run() -> None:
        vec.reset(seed=0)
        for i in range(n):
            vec.step(acts[i % len(acts)])

    run()
    med, _, _ = timed(run, repeats)
    return n * vec.num_envs / med


def aqua_part(repeats: int, quick: bool) -> dict[str, float]:
    """AquaAttitude-v0: single and vector of 1024."""
    n_single = 5_000 if quick else 20_000
    n_vec = 500 if quick else 2_000
    out = {
        "aqua_single_steps_per_s": single_steps_per_s(gym.make("aquarom/AquaAttitude-v0"), n_single, repeats),
        "aqua_single_unwrapped_steps_per_s": single_steps_per_s(
            gym.make("aquarom/AquaAttitude-v0").unwrapped, n_single, repeats
        ),
    }
    vec = gym.make_vec("aquarom/AquaAttitude-v0", num_envs=1024, vectorization_mode="vector_entry_point")
    out["aqua_vector1024_env_steps_per_s"] = vector_steps_per_s(vec, n_vec, repeats)
    noisy = gym.make_vec(
        "aquarom/AquaAttitude-v0",
        num_envs=1024,
        vectorization_mode="vector_entry_point",
        imu_noise=True,
        observe_filter=True,
    )
    out["aqua_vector1024_noise_env_steps_per_s"] = vector_steps_per_s(noisy, n_vec, repeats)
    out["aqua3_single_steps_per_s"] = single_steps_per_s(
        gym.make("aquarom/AquaAttitude3-v0").unwrapped, n_single, repeats
    )
    vec3 = gym.make_vec("aquarom/AquaAttitude3-v0", num_envs=1024, vectorization_mode="vector_entry_point")
    out["aqua3_vector1024_env_steps_per_s"] = vector_steps_per_s(vec3, n_vec, repeats)
    return out


def peer_part(repeats: int, quick: bool) -> dict[str, float]:
    """Gymnasium's Pendulum-v1: single and SyncVectorEnv of 8."""
    n = 5_000 if quick else 20_000
    out = {"pendulum_single_steps_per_s": single_steps_per_s(gym.make("Pendulum-v1"), n, repeats)}
    sync = gym.make_vec("Pendulum-v1", num_envs=8, vectorization_mode="sync")
    out["pendulum_sync8_env_steps_per_s"] = vector_steps_per_s(sync, n // 8, repeats)
    return out


def swimmer_part_if_present(repeats: int, quick: bool) -> dict[str, float]:
    """``swimmer_part(repeats, quick)`` of ``benchmarks/envs_speed_swimmer.py`` when it exists (the swimmer's own file)."""
    path = Path(__file__).with_name("envs_speed_swimmer.py")
    if not path.exists():
        return {}
    spec = importlib.util.spec_from_file_location("envs_speed_swimmer", path)
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = dict(mod.swimmer_part(repeats, quick))
    if hasattr(mod, "default_accuracy"):  # the env default's error against a tight solver
        out.update(mod.default_accuracy(steps=250 if quick else 1000))
    return out


def quadruped_part(repeats: int, quick: bool) -> dict[str, float]:
    """Real-time factor of one ``SeabedQuadruped-v0`` driven by ``GaitPolicy`` (empty while the id is not registered).

    At the default dt = 2 ms and at 1 ms, the previous release's per-period path ("before") and
    the current one ("after", the default) alternating in this run (``_quadruped_env.env_rates``),
    and MuJoCo's own stepping of the same model at 2 ms as the ceiling.
    """
    if QUADRUPED_ID not in gym.registry:
        print(f"{QUADRUPED_ID}: skipped (not registered in this checkout)")
        return {}
    from _quadruped_env import engine_ceiling, env_rates

    n = 100 if quick else 300
    out: dict[str, float] = {}
    for dt in (2e-3, 1e-3):
        r = env_rates(dt, n, repeats)
        if r["returns"]["before"] != r["returns"]["after"]:
            raise AssertionError(f"before/after episodes differ: {r['returns']}")
        for v in ("before", "after"):
            tag = f"{v}_{dt * 1e3:.0f}ms"
            out[f"quadruped_{tag}_steps_per_s"] = r[f"{v}_steps_per_s"]
            out[f"quadruped_{tag}_real_time_factor"] = r[f"{v}_rtf"]
    c = engine_ceiling(2e-3, repeats)
    out["quadruped_mujoco_only_2ms_real_time_factor"] = c["engine_after_rtf"]
    # the verdict's number: the default environment (dt = 2 ms, the current path)
    out["quadruped_single_steps_per_s"] = out["quadruped_after_2ms_steps_per_s"]
    out["quadruped_real_time_factor"] = out["quadruped_after_2ms_real_time_factor"]
    return out


def verdicts(res: dict[str, float]) -> list[str]:
    """One line per target of issue #12 that this run measured."""
    out = []

    def line(name: str, value: float, target: float, unit: str) -> None:
        out.append(
            f"{name}: {value:,.2f} {unit} {'meets' if value >= target else 'MISSES'} the target >= {target:,.2f}"
        )

    if "trident_single_steps_per_s" in res:
        line(
            "TridentSwim-v0 single / Swimmer-v5 single",
            res["trident_single_steps_per_s"] / res["swimmer_v5_single_steps_per_s"],
            1.0,
            "x",
        )
        line(
            "TridentSwim-v0 vector(64) / Swimmer-v5 SyncVectorEnv(8)",
            res["trident_vector64_env_steps_per_s"] / res["swimmer_v5_sync8_env_steps_per_s"],
            10.0,
            "x",
        )
    line("AquaAttitude-v0 vector(1024)", res["aqua_vector1024_env_steps_per_s"], AQUA_TARGET, "env steps/s")
    if "quadruped_real_time_factor" in res:
        line("SeabedQuadruped-v0 single", res["quadruped_real_time_factor"], QUADRUPED_TARGET, "x real time")
        for dt in ("2ms", "1ms"):
            a, b = res[f"quadruped_after_{dt}_real_time_factor"], res[f"quadruped_before_{dt}_real_time_factor"]
            out.append(f"SeabedQuadruped-v0 at {dt}: after / before {a / b:.2f}x ({b:.1f} -> {a:.1f} x real time)")
        c = res["quadruped_mujoco_only_2ms_real_time_factor"]
        out.append(
            f"SeabedQuadruped-v0 at 2ms / MuJoCo alone on the same model (walking state, {c:.1f} x real time): "
            f"{res['quadruped_real_time_factor'] / c:.2f}"
        )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "envs speed").splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps and repeats")
    ap.add_argument("--repeats", type=int, default=None, help="timed runs per case (median)")
    ap.add_argument("--json", action="store_true", help="print the numbers as JSON")
    args = ap.parse_args()
    repeats = args.repeats or (3 if args.quick else 7)
    res: dict[str, float] = {}
    res.update(aqua_part(repeats, args.quick))
    res.update(peer_part(repeats, args.quick))
    res.update(swimmer_part_if_present(repeats, args.quick))
    res.update(quadruped_part(repeats, args.quick))
    if args.json:
        print(json.dumps(res, indent=1))
        return
    for k, v in res.items():
        print(f"{k:45s} {v:14,.0f}" if abs(v) >= 100 else f"{k:45s} {v:14.4g}")
    print(f"medians of {repeats} repeats; steps/s are environment steps (vector steps x num_envs)")
    for v in verdicts(res):
        print(v)
    v = res["aqua_vector1024_env_steps_per_s"]
    print(
        f"AquaAttitude-v0 vector(1024) vs Pendulum-v1 SyncVectorEnv(8): {v / res['pendulum_sync8_env_steps_per_s']:.0f}x"
    )


if __name__ == "__main__":
    main()
