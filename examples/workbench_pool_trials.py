"""Hardware in the loop, rehearsed: ask a gait, run it (here: in a simulated pool), tell the result.

In the pool you would run each asked gait for 20 s from rest, measure the net
forward displacement and tell it, possibly over several days; the SQLite store
keeps every trial. The shell equivalent:

    aquarom swimmer trial new --store pool.db
    aquarom swimmer trial ask --store pool.db          # -> gait to run
    aquarom swimmer trial tell --store pool.db 0.41    # measured displacement [m]
    aquarom swimmer trial tell --store pool.db --reason fell_over   # or: it could not be measured, and why
    aquarom swimmer trial status --store pool.db --plot convergence.png
    aquarom swimmer trial export --store pool.db --out pool.csv

Run:  python examples/workbench_pool_trials.py [OUT_DIR]    (AQUAROM_EXAMPLE_QUICK=1: 12 trials)
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

from aquarom.jsonutil import write_json_atomic
from aquarom.optimize import TrialStore
from aquarom.swimmer.workbench import SimulatedPool, paper_space


def main(out: Path) -> dict:
    trials = 12 if os.environ.get("AQUAROM_EXAMPLE_QUICK") else 36
    out.mkdir(parents=True, exist_ok=True)
    db = out / "pool.db"
    store = (
        TrialStore(db)
        if db.exists()
        else TrialStore.create(
            db, paper_space(), objective="forward_displacement_m", objective_unit="m", direction="max", max_trials=60
        )
    )
    pool = SimulatedPool(noise_m=0.01, speed_factor=0.3, seed=1)  # the robot is ~3x slower than the SC model
    with store:
        for _ in range(trials):
            ask = store.ask()
            if ask is None:
                break
            r = pool.run(ask.params, trial=ask.id)  # <- in the pool: run the gait, measure
            if r["status"] == "success":
                store.tell(r["value"], ask_id=ask.id)
            else:
                store.tell(ask_id=ask.id, failed=True, reason=r["reason"], notes=r["message"])  # e.g. bad_input
        s = store.status()
        store.export_csv(out / "pool.csv")
    best = s["best"]
    view = {
        (f"{k}_deg" if k.startswith("theta") else k): (math.degrees(v) if k.startswith("theta") else v)
        for k, v in best["params"].items()
    }
    print(
        f"{s['trials_told']} trials ({s['trials_failed']} failed: {s['failures']}); best trial #{best['trial']}: {100 * best['value']:.1f} cm in 20 s at {view}"
    )
    write_json_atomic(out / "summary.json", s)
    return s


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("workbench_pool_out"))
