"""Real-time factor of the quadruped multibody loop, soil law in the loop, on one core.

    python benchmarks/quadruped_multibody_speed.py [--repeats 5] [--duration 6]

Measures (medians over the repeats, all in this run, pinned to one CPU):

* aquarom: the full loop (MuJoCo step + compiled soil/servo kernels + implicit
  constrained correction + logging) walking on the paper's firm mud and on soft
  clay at dt = 1 ms, the default step, and on firm mud at dt = 2 ms (stable
  too: no explicit stiffness remains; results within ~10% of 1 ms). The default
  loop is the fused one (``sim.DEFAULT_LOOP = "fused"``: MuJoCo's C step functions
  called from compiled code, logging and checks compiled, Python once per ~1% of
  the run) with the sparse solve of the implicit correction (``sim.DEFAULT_SOLVE =
  "sparse"``: MuJoCo's sparse inertia, an envelope Cholesky in legs-first order), and
  the loop closures solved in that correction (``StepOptions.constraints = "correction"``:
  ``mj_step2`` stops before MuJoCo's constraint solver and integrator). "before" is the
  same run with ``constraints="engine"`` (``mj_step2`` whole: MuJoCo's Newton solver
  converges the closures first; the previous release), "after" the default, in
  alternating repeats; the script prints the median ratio of the pairs and the two
  walks' largest state difference (and the dense solve's, the reference arithmetic). "RTF"
  is of the whole ``simulate`` call (setup: the setpoint table's inverse kinematics, the
  model build, the result), "loop" of the stepping alone (``info["real_time_factor"]``);
* ``aquarom/SeabedQuadruped-v0``: the environment stepped by the IK gait policy
  (``GaitPolicy``), 20 ms control period, firm mud, at its default dt = 2 ms and
  at 1 ms: "before" the previous release's per-period path (``stepper.PERIOD_KERNEL =
  False``: the fused steps, then the setpoint change and the period's reductions in numpy;
  MuJoCo's island discovery on), "after" the current one (the whole period in one compiled
  call, ``_kernels.run_period``; islands off), alternating repeats in this run, the episodes'
  returns checked equal (``benchmarks/_quadruped_env.py``), and their ratio to MuJoCo's
  bare stepping of the same model at 2 ms;
* baseline "explicit": the same model with the soil force applied explicitly,
  at the largest step its stick-slip friction allows (the step-size rule), on
  soft clay (the paper's firm mud would need dt ~ 3e-8 s, not run);
* baseline "engine only": bare ``mj_step`` of the same model with no soil, the
  servos off (passive legs) and no Python work per step beyond the call (the
  floor of any loop over MuJoCo), idle (gravity off: the equality constraints
  already satisfied, no solver iteration) and in the walking state (snapshots of
  a walk, servos passive, soil forces held: the constraints loaded, as the loop
  sees them), with MuJoCo's constraint-island discovery on (the previous model) and off
  (``mjcf.DISABLE_ISLANDS``, the default now: one island only, the same run bit for bit).

Per-step cost by parts is not measured here: count it in instructions with valgrind's callgrind (a
count, not a time, so independent of the machine's load), walking on firm mud at dt = 1 ms, with the
numba kernels compiled for ``NUMBA_CPU_NAME=generic`` so that the cache also serves valgrind's CPU:
``valgrind --tool=callgrind python -c "...simulate('paper', gait_from_preset('walk_demo'),
soil='firm-mud', duration=1.0)"``, and read the inclusive counts per call of ``mj_step1``,
``mj_step2`` (MuJoCo), ``_post_core`` (aquarom's implicit soil/servo correction) and the fused
loop's own work. Such counts change with every MuJoCo release and every kernel change, so none is
quoted here; measure them at the version you study.

The ceiling is MuJoCo's own stepping of the same model ("engine only" below; the script prints its
walking-state / idle-legs ratio and the loop's ratio to both). On one core of the 2-core development
machine MuJoCo alone steps the idle model at 70x to 100x real time and the walking-state one at 52x to
75x, depending on the hour (2026-12-18; earlier sessions measured 47x idle in a loaded hour): the
absolute rates move with the machine's load, the ratios much less, so read the absolute 50x target
with the engine's rate of the same run beside it.

Real-time factor = simulated time / wall time (median; "best" = the fastest
repeat, the least disturbed by other load). The targets (issue #15): >= 50 at
dt = 1 ms on firm mud, and >= 0.5 of the engine-only rate.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--duration", type=float, default=6.0, help="walking time per run [s]")
    args = ap.parse_args()
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    except (AttributeError, OSError):
        pass

    import mujoco
    import numpy as np

    import aquarom.quadruped.multibody.sim as sim_mod
    from aquarom.quadruped.multibody import (
        RobotParams,
        ServoParams,
        StepOptions,
        build_model,
        check_step,
        gait_from_preset,
        resolve_soil,
        simulate,
    )

    gait = gait_from_preset("walk_demo")
    for solve in ("dense", "sparse"):  # compile / load the kernels
        sim_mod.DEFAULT_SOLVE = solve
        simulate("paper", gait, soil="soft-clay", duration=0.2)

    def rtf(soil, opts, duration, loop="fused", solve="sparse"):
        sim_mod.DEFAULT_LOOP = loop
        sim_mod.DEFAULT_SOLVE = solve
        vals, loops = [], []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            r = simulate("paper", gait, soil=soil, duration=duration, solver=opts)
            wall = time.perf_counter() - t0
            r.raise_for_status()
            vals.append((duration + opts.settle_time) / wall)
            loops.append(r.info["real_time_factor"])
        sim_mod.DEFAULT_LOOP = "fused"
        sim_mod.DEFAULT_SOLVE = "sparse"
        best[0] = max(vals)
        loop_rtf[0] = statistics.median(loops)
        return statistics.median(vals), r

    def rtf_ab(soil, variants, duration):
        """Alternating repeats of each (label, options) variant: {label: (median, best, loop median, result)}."""
        vals = {lb: [] for lb, _ in variants}
        loops = {lb: [] for lb, _ in variants}
        last = {}
        for rep in range(args.repeats):
            for lb, opts in variants if rep % 2 == 0 else variants[::-1]:
                t0 = time.perf_counter()
                r = simulate("paper", gait, soil=soil, duration=duration, solver=opts)
                wall = time.perf_counter() - t0
                r.raise_for_status()
                vals[lb].append((duration + opts.settle_time) / wall)
                loops[lb].append(r.info["real_time_factor"])
                last[lb] = r
        pair = [c / e for c, e in zip(loops[variants[1][0]], loops[variants[0][0]])]
        out = {
            lb: (statistics.median(vals[lb]), max(vals[lb]), statistics.median(loops[lb]), last[lb])
            for lb, _ in variants
        }
        return out, statistics.median(pair)

    def speed(r):
        return r.summary().get("walking_speed_m_s", float("nan"))

    rows = []
    best = [float("nan")]
    loop_rtf = [float("nan")]
    loops_col = {}
    pair_ratio = {}
    # before: MuJoCo's Newton solver converges the loop closures in mj_step2, then the correction (the
    # previous release); after: the correction solves them with the soil and the servos (the default)
    for soil, dt_ in (("firm_mud", 1e-3), ("soft_clay", 1e-3), ("firm_mud", 2e-3)):
        variants = [
            (f"before: constraints='engine', {soil}" + (", dt = 2 ms" if dt_ > 1e-3 else ""),
             StepOptions(dt=dt_, log_dt=0.01, constraints="engine")),
            (f"after: constraints='correction', {soil}" + (", dt = 2 ms" if dt_ > 1e-3 else ""),
             StepOptions(dt=dt_, log_dt=0.01)),
        ]  # fmt: skip
        res, pr = rtf_ab(soil, variants, args.duration)
        pair_ratio[(soil, dt_)] = pr
        for lb, (med, bst, lp, r) in res.items():
            rows.append((lb, dt_, med, speed(r), bst))
            loops_col[lb] = lp
        if (soil, dt_) == ("firm_mud", 1e-3):
            r_engine, r_after = res[variants[0][0]][3], res[variants[1][0]][3]
            v_before = res[variants[0][0]][0]
    scale = np.abs(r_engine.states).max()
    same_c = float(np.abs(r_after.states - r_engine.states).max() / scale)
    sim_mod.DEFAULT_SOLVE = "dense"  # the dense solve (the reference arithmetic): the same walk to rounding
    r_dense = simulate("paper", gait, soil="firm_mud", duration=args.duration, solver=StepOptions(dt=1e-3, log_dt=0.01))
    sim_mod.DEFAULT_SOLVE = "sparse"
    same = float(np.abs(r_after.states - r_dense.states).max() / np.abs(r_dense.states).max())

    # explicit soil force at its stability step (soft clay)
    h0 = build_model(RobotParams(), ServoParams(), StepOptions(), gait.stance_point())
    lim = check_step(
        h0, RobotParams(), resolve_soil("soft_clay"), StepOptions(contact="explicit", check_step=False, dt=1e-9)
    )["limits_s"]
    dt_e = 0.5 * min(lim["soil_spring"], lim["soil_damper"], lim["stick_friction"])
    opts_e = StepOptions(dt=dt_e, contact="explicit", log_dt=max(0.01, dt_e), settle_time=0.1)
    dur_e = 0.3
    v_e, r_e = rtf("soft_clay", opts_e, dur_e)
    rows.append(("baseline explicit soil force, soft_clay", dt_e, v_e, float("nan"), best[0]))

    # engine only: bare mj_step, no soil, no Python work per step beyond the call
    robot = RobotParams()
    h = build_model(robot, ServoParams(), StepOptions(dt=1e-3), gait.stance_point())
    m, d = h.model, mujoco.MjData(h.model)
    # passive legs (an explicit stiff servo would need a smaller step without our implicit correction)
    m.actuator_gainprm[h.servo_act.ravel(), 0] = 0.0
    m.actuator_biasprm[h.servo_act.ravel(), :3] = 0.0
    m.opt.gravity[:] = 0.0  # no soil to stand on: keep it from falling for ever (same per-step work)
    n = int(args.duration / 1e-3)
    vals = []
    for _ in range(args.repeats):
        mujoco.mj_resetData(m, d)
        t0 = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(m, d)
        vals.append(n * 1e-3 / (time.perf_counter() - t0))
    rows.append(("baseline engine only (mj_step, no soil)", 1e-3, statistics.median(vals), float("nan"), max(vals)))

    # engine only, walking state: the same model with the equality constraints loaded as in a walk
    # (snapshots of a GaitPolicy walk on firm mud, servos made passive as above -- stiff explicit
    # servos diverge at 1 ms without aquarom's implicit correction -- and the soil forces held),
    # bare mj_step in bursts of 50 steps from each snapshot (the copy not timed); MuJoCo's island
    # discovery on (before, the previous release's model) and off (after, mjcf.DISABLE_ISLANDS)
    from _quadruped_env import engine_ceiling, env_rates

    ceil = engine_ceiling(1e-3, args.repeats, duration=args.duration)
    rows.append(
        ("baseline engine only, walking, islands on", 1e-3, ceil["engine_before_rtf"], float("nan"), float("nan"))
    )
    rows.append(
        ("baseline engine only, walking state (mj_step)", 1e-3, ceil["engine_after_rtf"], float("nan"), float("nan"))
    )
    ceil2 = engine_ceiling(2e-3, args.repeats, duration=args.duration)

    # the environment, stepped by the model-based policy, at its default dt = 2 ms and at 1 ms: the
    # previous release's per-period path (before) and the current one (after), alternating
    env_rows = []
    for dt_env in (2e-3, 1e-3):
        r = env_rates(dt_env, int(args.duration / 0.02), args.repeats)
        same_return = r["returns"]["before"] == r["returns"]["after"]
        env_rows.append((dt_env, r, same_return))
        for v in ("before", "after"):
            rows.append(
                (
                    f"{v}: SeabedQuadruped-v0 + GaitPolicy, dt = {dt_env * 1e3:.0f} ms",
                    dt_env,
                    r[f"{v}_rtf"],
                    float("nan"),
                    float("nan"),
                )
            )

    print(f"quadruped multibody speed, {args.repeats} repeats, median real-time factor (1 core)")
    print(f"{'case':48s} {'dt [s]':>10s} {'RTF':>9s} {'loop':>8s} {'best':>7s} {'speed m/s':>10s}")
    for name, dt, v, spd, b in rows:
        lp = loops_col.get(name, float("nan"))
        print(f"{name:48s} {dt:10.3g} {v:9.2f} {lp:8.2f} {b:7.2f} {spd:10.4f}")
    ours = rows[1][2]  # after, firm mud, 1 ms (whole call)
    eng = next(r[2] for r in rows if r[0].startswith("baseline engine only (mj_step"))
    eng_walk = next(r[2] for r in rows if r[0].startswith("baseline engine only, walking"))
    for dt_env, r, same_return in env_rows:
        print(
            f"SeabedQuadruped-v0 dt = {dt_env * 1e3:.0f} ms: before {r['before_steps_per_s']:.0f} -> after "
            f"{r['after_steps_per_s']:.0f} env steps/s ({r['before_rtf']:.1f} -> {r['after_rtf']:.1f} x real time, "
            f"{r['after_rtf'] / r['before_rtf']:.2f}x); the episodes' returns {'equal' if same_return else 'DIFFER'}"
        )
    print(
        f"engine only, walking state, islands off / on: {ceil['engine_after_rtf'] / ceil['engine_before_rtf']:.3f} "
        f"at 1 ms, {ceil2['engine_after_rtf'] / ceil2['engine_before_rtf']:.3f} at 2 ms"
    )
    e2 = next(r for d_, r, _ in env_rows if d_ == 2e-3)
    print(
        f"SeabedQuadruped-v0 dt = 2 ms / MuJoCo alone on its model at 2 ms ({ceil2['engine_after_rtf']:.1f} x real "
        f"time): after {e2['after_rtf'] / ceil2['engine_after_rtf']:.2f}, before "
        f"{e2['before_rtf'] / ceil2['engine_before_rtf']:.2f}"
    )
    print(f"engine only: walking state / idle legs = {eng_walk / eng:.2f}")
    print(f"sparse vs dense solve (firm mud, 1 ms): largest state difference {same:.1e} of the largest state")
    print(
        f"constraints correction vs engine (firm mud, 1 ms): largest state difference {same_c:.1e} of the largest state"
    )
    print(f"ratio after / before (firm mud, 1 ms, whole call): {ours / v_before:.2f}x")
    for (soil, dt_), pr in pair_ratio.items():
        print(f"loop after / before, median of the alternating pairs ({soil}, {dt_ * 1e3:.0f} ms): {pr:.2f}x")
    print(f"ratio aquarom (firm mud, 1 ms) / explicit baseline: {ours / v_e:.1f}x")
    print(f"ratio aquarom (firm mud, 1 ms) / engine only: {ours / eng:.2f} (target >= 0.5)")
    print(f"ratio aquarom (firm mud, 1 ms) / engine only, walking state: {ours / eng_walk:.2f} (target >= 0.5)")
    loop = loops_col[rows[1][0]]  # the stepping alone (the issue's "soil and servo loop"), without the setup
    eng_walk_off = next(r[2] for r in rows if r[0].startswith("baseline engine only, walking state"))
    print(
        f"ratio aquarom loop (firm mud, 1 ms, stepping only) / engine only: {loop / eng:.2f}, walking state "
        f"(islands off, as the loop runs): {loop / eng_walk_off:.2f} (target >= 0.5)"
    )
    print(f"load during the run: {os.getloadavg()[0]:.1f} (1-minute average; rely on the ratios)")
    print(
        f"target >= 50x real time at dt = 1 ms, firm mud: {'met' if ours >= 50 else 'NOT met'} (median); "
        f"{'met' if rows[1][4] >= 50 else 'NOT met'} (best repeat); the loop alone "
        f"{'met' if loop >= 50 else 'NOT met'} ({loop:.1f} x, median)"
    )


if __name__ == "__main__":
    main()
