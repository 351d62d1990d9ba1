"""Learning policies with CMA-ES on the vector environments, against the model-based baselines on held-out seeds.

Trains a linear policy (:class:`aquarom.envs.learn.LinearPolicy`, tanh-squashed to the action box)
on ``aquarom/AquaAttitude-v0`` (pitch axis, a reference drawn in +-0.5 rad at each reset) and on
``aquarom/TridentSwim-v0`` (slender-cylinder model; the policy gets a 1 s clock, the period of the
paper's sinusoid gait) for two tasks: swim forward, and turn to 0.3 rad and hold it. Then it
evaluates the learned policies and the baselines on the same held-out seeds: LQR and PID
(:mod:`aquarom.aqua.control`) for AQUA; the paper's open-loop gaits
(:class:`aquarom.swimmer.control.GaitPolicy`) and the heading controller
(:class:`aquarom.swimmer.control.HeadingController`) for Trident. The symmetric three-link swimmer
swims the other way with its joints' order swapped (the same motion turned by pi), so each sinusoid
is shown both ways. Each generation is stored under ``OUT_DIR`` (default ``learn_policies_out``):
run it again and it continues (or only re-evaluates) instead of starting over.

Run:  python examples/learn_policies.py [OUT_DIR] [--quick]   (or AQUAROM_EXAMPLE_QUICK=1: a few generations)
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import aquarom.envs  # noqa: F401 - registers aquarom/...
from aquarom.aqua.control import LQRController, PIDController
from aquarom.envs.learn import LinearPolicy, evaluate, train
from aquarom.swimmer.control import GaitPolicy, HeadingController

QUICK = "--quick" in sys.argv or bool(os.environ.get("AQUAROM_EXAMPLE_QUICK"))
args = [a for a in sys.argv[1:] if not a.startswith("--")]
OUT = Path(args[0] if args else "learn_policies_out")

AQUA = "aquarom/AquaAttitude-v0"
AQUA_KW = {"axis": "pitch", "reference": None}
TRIDENT = "aquarom/TridentSwim-v0"


class Swapped:
    """A Trident policy with the joints' order reversed (the symmetric swimmer's motion turned by pi)."""

    def __init__(self, inner: GaitPolicy) -> None:
        self.inner = inner

    def reset(self) -> None:
        self.inner.reset()

    def act(self, obs: Any) -> np.ndarray:
        return self.inner.act(obs)[::-1].copy()


def table(title: str, rows: list[tuple[str, Any]], metric_label: str, scale: float = 1.0) -> None:
    print(title)
    print(f"  {'policy':46s} {'return (mean +- std)':>24s}   {metric_label}")
    for name, e in rows:
        print(
            f"  {name:46s} {e.mean_return:11.3f} +- {e.std_return:9.3f}   "
            f"{scale * e.mean_metric:9.4f} +- {scale * e.std_metric:.4f}"
            + (f"   ({int(e.terminated.sum())} terminated)" if e.terminated.any() else "")
        )


def verdict(learned: Any, baselines: list[tuple[str, Any]], higher_metric_better: bool) -> None:
    for name, e in baselines:
        ret = "beats" if learned.mean_return > e.mean_return else "LOSES TO"
        better = learned.mean_metric > e.mean_metric if higher_metric_better else learned.mean_metric < e.mean_metric
        print(f"  learned {ret} {name} on the return; {'better' if better else 'WORSE'} on the task metric")


def main() -> None:
    results: dict[str, Any] = {"quick": QUICK}
    t_start = time.perf_counter()

    # --- AQUA: one axis tracking a drawn reference -------------------------------------------------
    gens, train_seeds, held = (3, range(4), range(1000, 1004)) if QUICK else (30, range(8), range(1000, 1016))
    steps = 1000 if QUICK else None  # None: the environment's 5000 steps (5 s at 1 ms)
    policy = LinearPolicy.for_env(AQUA, obs_scale=[0.1, 1.0, 0.1])  # angle [rad], rate [rad/s], reference [rad]
    t0 = time.perf_counter()
    res = train(
        AQUA, policy, budget=gens, seeds=train_seeds, env_kwargs=AQUA_KW, popsize=12, max_steps=steps, out=OUT / "aqua"
    )
    t_aqua = time.perf_counter() - t0
    model = gym.make(AQUA, **AQUA_KW).unwrapped.model
    rows = [
        (
            f"learned linear (CMA-ES, {res.generations} generations)",
            evaluate(res.policy, AQUA, held, env_kwargs=AQUA_KW, max_steps=steps),
        ),
        ("LQR (aquarom.aqua.control)", evaluate(LQRController(model), AQUA, held, env_kwargs=AQUA_KW, max_steps=steps)),
        ("PID (aquarom.aqua.control)", evaluate(PIDController(model), AQUA, held, env_kwargs=AQUA_KW, max_steps=steps)),
    ]
    n = rows[0][1].lengths.max()
    print(
        f"training: {res.n_episodes} episodes in {t_aqua:.1f} s ({res.resumed} generations resumed from {OUT / 'aqua'}); "
        f"objective {res.initial_objective:.2f} (zero policy) -> {res.best_objective:.2f}"
    )
    table(
        f"{AQUA} (pitch, reference in +-0.5 rad), {len(held)} held-out seeds {held.start}..{held.stop - 1}, {n} steps of 1 ms",
        rows,
        "RMS tracking error [rad]",
    )
    verdict(rows[0][1], rows[1:], higher_metric_better=False)
    results["aqua"] = {name: e.to_dict() for name, e in rows}

    # --- Trident: swim forward (+x) --------------------------------------------------------------
    gens, train_seeds, held = (3, range(2), range(1000, 1002)) if QUICK else (30, range(4), range(1000, 1008))
    train_steps, eval_steps = (100, 250) if QUICK else (250, None)  # None: the 1000 steps (40 s) of an episode
    policy = LinearPolicy.for_env(TRIDENT, obs_scale=[1, 1, 1, 0.1, 0.1, 1, 5, 5], clock_period=1.0)
    t0 = time.perf_counter()
    res = train(TRIDENT, policy, budget=gens, seeds=train_seeds, popsize=12, max_steps=train_steps, out=OUT / "trident")
    t_trident = time.perf_counter() - t0
    rows = [
        (
            f"learned linear + 1 s clock ({res.generations} generations)",
            evaluate(res.policy, TRIDENT, held, max_steps=eval_steps),
        )
    ]
    for gait in ("sinusoid", "sinusoid-0.5hz", "rowing"):
        rows.append((f"GaitPolicy {gait!r}", evaluate(GaitPolicy(gait), TRIDENT, held, max_steps=eval_steps)))
        if gait == "rowing":  # both joints alike: swapping them changes nothing
            continue
        rows.append(
            (
                f"GaitPolicy {gait!r}, joints swapped",
                evaluate(Swapped(GaitPolicy(gait)), TRIDENT, held, max_steps=eval_steps),
            )
        )
    n = rows[0][1].lengths.max()
    print()
    print(
        f"training: {res.n_episodes} episodes of {train_steps} steps in {t_trident:.1f} s ({res.resumed} generations "
        f"resumed); objective {res.initial_objective:.3f} (zero policy) -> {res.best_objective:.3f}"
    )
    table(
        f"{TRIDENT} (forward, SC), {len(held)} held-out seeds {held.start}..{held.stop - 1}, {n} steps of 0.04 s",
        rows,
        "forward speed [cm/s]",
        scale=100.0,
    )
    best = max(rows[1:], key=lambda r: r[1].mean_return)
    verdict(rows[0][1], [best], higher_metric_better=True)
    results["trident"] = {name: e.to_dict() for name, e in rows}

    # --- Trident: turn to and hold a heading of 0.3 rad -----------------------------------------------
    HEADING_KW = {"task": "heading", "target_heading": 0.3}
    gens, train_seeds, held = (3, range(2), range(1000, 1002)) if QUICK else (30, range(4), range(1000, 1008))
    # trained on the horizon it is evaluated on (1000 steps, 40 s): a policy trained on 20 s turned and then
    # drifted off the heading in the next 20 s (0.155 rad mean error on the held-out seeds, against 0.069)
    train_steps, eval_steps = (100, 250) if QUICK else (1000, None)
    policy = LinearPolicy.for_env(TRIDENT, obs_scale=[1, 1, 1, 0.1, 0.1, 1, 5, 5], clock_period=1.0)
    t0 = time.perf_counter()
    res = train(
        TRIDENT,
        policy,
        budget=gens,
        seeds=train_seeds,
        env_kwargs=HEADING_KW,
        popsize=12,
        max_steps=train_steps,
        out=OUT / "trident_heading",
    )
    t_heading = time.perf_counter() - t0
    rows = [
        (
            f"learned linear + 1 s clock ({res.generations} generations)",
            evaluate(res.policy, TRIDENT, held, env_kwargs=HEADING_KW, max_steps=eval_steps),
        ),
        (
            "HeadingController(0.3) (rowing + PI offset)",
            evaluate(HeadingController(0.3), TRIDENT, held, env_kwargs=HEADING_KW, max_steps=eval_steps),
        ),
        (
            "GaitPolicy 'rowing' (open loop)",
            evaluate(GaitPolicy("rowing"), TRIDENT, held, env_kwargs=HEADING_KW, max_steps=eval_steps),
        ),
    ]
    n = rows[0][1].lengths.max()
    print()
    print(
        f"training: {res.n_episodes} episodes of {train_steps} steps in {t_heading:.1f} s ({res.resumed} generations "
        f"resumed); objective {res.initial_objective:.3f} (zero policy) -> {res.best_objective:.3f}"
    )
    table(
        f"{TRIDENT} (heading 0.3 rad from 0, SC), {len(held)} held-out seeds {held.start}..{held.stop - 1}, {n} steps of 0.04 s",
        rows,
        "mean |heading error| [rad]",
    )
    verdict(rows[0][1], rows[1:2], higher_metric_better=False)
    results["trident_heading"] = {name: e.to_dict() for name, e in rows}

    results["seconds"] = round(time.perf_counter() - t_start, 1)
    (OUT / "results.json").write_text(json.dumps(results, indent=1), encoding="utf-8")
    print(f"\n{results['seconds']} s in all; numbers in {OUT / 'results.json'}")


if __name__ == "__main__":
    try:
        main()
    except KeyboardInterrupt:
        kept = len(list(OUT.glob("*/gen_*.npz")))
        print(
            f"interrupted: {kept} generations kept under {OUT}; run the same command again to continue", file=sys.stderr
        )
        sys.exit(130)
