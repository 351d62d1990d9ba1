"""TridentSwim-v0 against Gymnasium's Swimmer-v5 (MuJoCo), steps per second, measured in the same run.

Usage::

    .venv/bin/python benchmarks/envs_speed_swimmer.py            # about a minute on 2 cores
    .venv/bin/python benchmarks/envs_speed_swimmer.py --quick

Both at 0.04 s of simulated time per step (Swimmer-v5's ``dt``: frame_skip 4 x 0.01 s; TridentSwim's
default ``frame_dt``). TridentSwim (SC model, Table I, joint setpoints held over the step) is driven by
the rowing gait's setpoints (:class:`aquarom.swimmer.control.GaitPolicy`, precomputed), Swimmer-v5 by
uniform random actions (its usual load). Medians of several repeats (TridentSwim and Swimmer-v5
alternating, so that a change of load falls on both) of:

* a single environment (``env.step`` in a Python loop; no wrappers);
* ``TridentSwimVector`` of 64 (one compiled batch call per step; also with ``threads=2``, with the
  library's tighter ``Dopri5()`` and with ``action_type="torque"``) against
  ``gymnasium.vector.SyncVectorEnv`` of 8 ``Swimmer-v5``, in environment steps per second.

Every TridentSwim row runs the environment's default integrator (``aquarom.envs.swimmer.ENV_SOLVER``,
rtol 1e-3, the first step after a motor-limit switch chosen afresh) unless its label says otherwise; the
verdicts are those of the default. The accuracy of that default is printed too: the largest centroid and
heading error over an episode of noisy rowing setpoints against a rtol 1e-10 run of the same actions. The
previous default (rtol 1e-4, continuing with the proposed step after a switch) is measured beside it, for
speed and accuracy.

Targets (issue #12): single TridentSwim >= Swimmer-v5; vector of 64 >= 10x the synchronous Swimmer-v5 vector.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402
from _timing import timed  # noqa: E402

from aquarom.envs.swimmer import ENV_SOLVER, TridentSwimEnv, TridentSwimVector  # noqa: E402
from aquarom.integrate import Dopri5  # noqa: E402
from aquarom.swimmer.control import GaitPolicy  # noqa: E402


def gait_actions(n: int) -> np.ndarray:
    """``n`` rowing-gait setpoints [rad] at 0.04 s."""
    p = GaitPolicy("rowing", 2, 0.04, "hold")
    return np.array([p.act() for _ in range(n)])


def single_rate(env: object, actions: np.ndarray, repeats: int, seed: int = 0) -> float:
    """Median steps/s of ``env.step`` over ``actions`` (reset before each repeat, not timed)."""

    def run() -> None:
        step = env.step  # type: ignore[attr-defined]
        for a in actions:
            step(a)

    times = []
    for r in range(repeats):
        env.reset(seed=seed + r)  # type: ignore[attr-defined]
        med, _, _ = timed(run, 1)
        times.append(med)
    return len(actions) / float(np.median(times))


def vector_rate(venv: object, actions: np.ndarray, repeats: int, seed: int = 0) -> float:
    """Median environment steps/s (``num_envs`` per call) over ``actions`` ``(k, num_envs, nj)``."""

    def run() -> None:
        step = venv.step  # type: ignore[attr-defined]
        for a in actions:
            step(a)

    times = []
    for r in range(repeats):
        venv.reset(seed=seed + r)  # type: ignore[attr-defined]
        med, _, _ = timed(run, 1)
        times.append(med)
    return actions.shape[0] * actions.shape[1] / float(np.median(times))


def interleaved(runs: list, repeats: int) -> list[float]:
    """Median of ``repeats`` calls ``run(r)`` of each of ``runs``, the runs alternating within each repeat."""
    got: list[list[float]] = [[] for _ in runs]
    for r in range(repeats):
        for k, run in enumerate(runs):
            got[k].append(run(r))
    return [float(np.median(g)) for g in got]


def swimmer_part(repeats: int, quick: bool) -> dict[str, float]:
    """TridentSwim-v0 single and vector of 64 (also ``threads=2``), Swimmer-v5 single and ``SyncVectorEnv`` of 8.

    Returns environment steps/s under the keys ``trident_single_steps_per_s``,
    ``swimmer_v5_single_steps_per_s``, ``trident_vector64_env_steps_per_s``,
    ``trident_vector64_threads2_env_steps_per_s``, ``swimmer_v5_sync8_env_steps_per_s`` and the
    simulated time per step ``dt_s`` (the same for both).
    """
    steps, vsteps = (1000, 100) if quick else (3000, 300)
    rng = np.random.default_rng(0)

    trident = TridentSwimEnv()
    swimmer = gymnasium.make("Swimmer-v5").unwrapped
    assert abs(swimmer.dt - trident.dt) < 1e-12, (swimmer.dt, trident.dt)
    ta = gait_actions(steps)
    sa = rng.uniform(-1, 1, (steps, 2))
    single_rate(trident, ta[:50], 1)  # compile / warm
    single_rate(swimmer, sa[:50], 1)
    # repeats alternate between the two sides, so that a change of the machine's load during the
    # run falls on both (the ratio is the figure that matters)
    r_t, r_s = interleaved(
        [lambda r: single_rate(trident, ta, 1, r), lambda r: single_rate(swimmer, sa, 1, r)], repeats
    )

    tv = TridentSwimVector(64, max_episode_steps=None)
    sv = gymnasium.vector.SyncVectorEnv([lambda: gymnasium.make("Swimmer-v5") for _ in range(8)])
    tva = np.repeat(gait_actions(vsteps)[:, None, :], 64, axis=1) + rng.normal(0, 0.05, (vsteps, 64, 2))
    sva = rng.uniform(-1, 1, (vsteps * 4, 8, 2))
    vector_rate(tv, tva[:5], 1)
    vector_rate(sv, sva[:20], 1)
    r_tv, r_sv = interleaved([lambda r: vector_rate(tv, tva, 1, r), lambda r: vector_rate(sv, sva, 1, r)], repeats)
    tv2 = TridentSwimVector(64, max_episode_steps=None, threads=2)
    vector_rate(tv2, tva[:5], 1)
    r_tv2 = vector_rate(tv2, tva, repeats)
    tvp = TridentSwimVector(64, max_episode_steps=None, solver=PREVIOUS_SOLVER)
    tvp._c.fresh_after_cut = False  # the previous default: continue with the proposed step after a switch
    vector_rate(tvp, tva[:5], 1)
    r_tvp = vector_rate(tvp, tva, repeats)
    tv6 = TridentSwimVector(64, max_episode_steps=None, solver=Dopri5())
    vector_rate(tv6, tva[:5], 1)
    r_tv6 = vector_rate(tv6, tva, repeats)
    stall = TridentSwimEnv(action_type="torque").action_space.high
    tqa = np.clip(rng.normal(0, 0.5, (vsteps, 64, 2)) * stall, -stall, stall)
    tvq = TridentSwimVector(64, max_episode_steps=None, action_type="torque")
    vector_rate(tvq, tqa[:5], 1)
    r_tvq = vector_rate(tvq, tqa, repeats)
    tq = TridentSwimEnv(action_type="torque")
    single_rate(tq, tqa[:50, 0], 1)
    r_tq = single_rate(tq, np.repeat(tqa[:, 0], steps // vsteps, axis=0), repeats)
    return {
        "trident_vector64_previous_default_env_steps_per_s": r_tvp,
        "trident_single_torque_steps_per_s": r_tq,
        "trident_vector64_dopri5_rtol1e-6_env_steps_per_s": r_tv6,
        "trident_vector64_torque_env_steps_per_s": r_tvq,
        "dt_s": float(trident.dt),
        "trident_single_steps_per_s": r_t,
        "swimmer_v5_single_steps_per_s": r_s,
        "trident_vector64_env_steps_per_s": r_tv,
        "trident_vector64_threads2_env_steps_per_s": r_tv2,
        "swimmer_v5_sync8_env_steps_per_s": r_sv,
    }


#: The environments' default integrator before this release's: rtol 1e-4, and after a motor-limit switch the
#: step the controller proposed before it (``_c.fresh_after_cut = False``); measured beside the default.
PREVIOUS_SOLVER = Dopri5(rtol=1e-4, atol=1e-7)


def default_accuracy(n_envs: int = 8, steps: int = 1000, seed: int = 3) -> dict[str, float]:
    """The environment default's error against a rtol 1e-10 run of the same actions over one episode.

    ``n_envs`` swimmers (seeds ``seed + i``) under the rowing setpoints plus N(0, 0.05 rad) noise for
    ``steps`` steps (1000: ``Swimmer-v5``'s episode, 40 s). Returns the largest centroid error [m],
    heading error [rad] and joint-angle error [rad] over all steps and swimmers, and the mean net
    displacement [m] of the reference swimmers.
    """
    rng = np.random.default_rng(1)
    acts = np.repeat(gait_actions(steps)[:, None, :], n_envs, axis=1) + rng.normal(0, 0.05, (steps, n_envs, 2))

    def run(solver: Dopri5, fresh: bool = True) -> np.ndarray:
        v = TridentSwimVector(n_envs, max_episode_steps=None, solver=solver)
        v._c.fresh_after_cut = fresh
        v.reset(seed=seed)
        out = []
        for a in acts:
            v.step(a)
            out.append(v._c.y[:, :5].copy())
        return np.array(out)

    ref = run(Dopri5(rtol=1e-10, atol=1e-13))
    got = run(ENV_SOLVER)
    prev = run(PREVIOUS_SOLVER, fresh=False)
    return {
        "previous_max_position_error_m": float(np.hypot(*(prev[..., :2] - ref[..., :2]).transpose(2, 0, 1)).max()),
        "previous_max_heading_error_rad": float(np.abs(prev[..., 2] - ref[..., 2]).max()),
        "default_max_position_error_m": float(np.hypot(*(got[..., :2] - ref[..., :2]).transpose(2, 0, 1)).max()),
        "default_max_heading_error_rad": float(np.abs(got[..., 2] - ref[..., 2]).max()),
        "default_max_joint_error_rad": float(np.abs(got[..., 3:5] - ref[..., 3:5]).max()),
        "reference_net_displacement_m": float(np.hypot(ref[-1, :, 0], ref[-1, :, 1]).mean()),
    }


def print_swimmer(res: dict[str, float]) -> None:
    """Print the swimmer part's numbers, ratios and verdicts (``res`` from :func:`swimmer_part`)."""
    r_t, r_s = res["trident_single_steps_per_s"], res["swimmer_v5_single_steps_per_s"]
    r_tv, r_sv = res["trident_vector64_env_steps_per_s"], res["swimmer_v5_sync8_env_steps_per_s"]
    r_tv2 = res["trident_vector64_threads2_env_steps_per_s"]
    print(f"simulated time per step: {res['dt_s']} s (both)")
    print(f"single   TridentSwim-v0 (SC):   {r_t:10.0f} steps/s")
    print(
        f"single   Swimmer-v5:            {r_s:10.0f} steps/s   ratio {r_t / r_s:.2f} (target >= 1: "
        f"{'met' if r_t >= r_s else 'NOT met'})"
    )
    print(f"vector   TridentSwimVector x64: {r_tv:10.0f} env steps/s")
    print(
        f"vector   SyncVectorEnv x8 v5:   {r_sv:10.0f} env steps/s   ratio {r_tv / r_sv:.2f} (target >= 10: "
        f"{'met' if r_tv >= 10 * r_sv else 'NOT met'})"
    )
    print(f"vector   TridentSwimVector x64, threads=2: {r_tv2:10.0f} env steps/s   ratio {r_tv2 / r_sv:.2f}")
    rp = res["trident_vector64_previous_default_env_steps_per_s"]
    print(
        f"vector   TridentSwimVector x64, previous default (rtol 1e-4, continuing after a motor switch): {rp:10.0f} "
        f"env steps/s   ratio {rp / r_sv:.2f}; the default is {r_tv / rp:.2f}x as fast"
    )
    r6 = res["trident_vector64_dopri5_rtol1e-6_env_steps_per_s"]
    print(
        f"vector   TridentSwimVector x64, solver=Dopri5() (rtol 1e-6): {r6:10.0f} env steps/s   ratio {r6 / r_sv:.2f}"
    )
    rq = res["trident_vector64_torque_env_steps_per_s"]
    print(f"vector   TridentSwimVector x64, action_type='torque': {rq:10.0f} env steps/s   ratio {rq / r_sv:.2f}")
    r1q = res["trident_single_torque_steps_per_s"]
    print(f"single   TridentSwim-v0, action_type='torque': {r1q:10.0f} steps/s   ratio {r1q / r_s:.2f}")
    s = ENV_SOLVER
    print(f"TridentSwim rows: solver {type(s).__name__}(rtol={s.rtol:g}, atol={s.atol:g}) unless labelled")
    if "default_max_position_error_m" in res:
        print(
            f"accuracy of the default over {res.get('accuracy_steps', 1000):.0f} steps (vs rtol 1e-10): centroid "
            f"{res['default_max_position_error_m'] * 1e3:.3f} mm (net displacement {res['reference_net_displacement_m'] * 1e3:.0f} mm), "
            f"heading {res['default_max_heading_error_rad']:.2e} rad, joints {res['default_max_joint_error_rad']:.2e} rad"
        )
    if "previous_max_position_error_m" in res:
        print(
            f"accuracy of the previous default, same actions: centroid {res['previous_max_position_error_m'] * 1e3:.3f} mm, "
            f"heading {res['previous_max_heading_error_rad']:.2e} rad"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps and repeats")
    args = ap.parse_args()
    repeats = 3 if args.quick else 5
    res = swimmer_part(repeats, args.quick)
    steps = 250 if args.quick else 1000
    res.update(default_accuracy(steps=steps), accuracy_steps=float(steps))
    print_swimmer(res)
    print(f"medians of {repeats} repeats")


if __name__ == "__main__":
    main()
