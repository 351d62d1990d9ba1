"""Rebuild the stores of aquarom 0.1 that the compatibility tests resume (run it with aquarom 0.1 on the path).

    PYTHONPATH=/path/to/aquarom-0.1/src python tests/sweeps/data/make_v1_fixtures.py

Writes, next to this file and in ``tests/optimize/data``:

* ``store_v1/``: a sweep chunk store of the bowl toy (``toymodels.bowl_batch``) over
  ``a = 3 .. -3`` (13 values, descending, so that the first chunks hold failed points) x
  ``b = -4 .. 0`` (6 values), chunks of 10 points, 3 of its 8 chunks finished;
* ``sweep_v1.nc``: the complete sweep of the same grid as a NetCDF file (``status``, no ``reason``);
* ``../../optimize/data/trials_v1.db``: a trial store with 6 told trials (one failed) and one open ask;
* ``../../optimize/data/journal_v1.jsonl``: the journal of a Nelder-Mead run on the bowl.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
from toymodels import bowl_batch  # noqa: E402

from aquarom.optimize import Space, TrialStore, optimize  # noqa: E402
from aquarom.sweeps import Sweep, save_dataset  # noqa: E402

AXES = {"a": np.linspace(3.0, -3.0, 13), "b": np.linspace(-4.0, 0.0, 6)}
SPACE = Space.from_bounds({"a": (-3.0, 3.0), "b": (-4.0, 0.0)})


def main() -> None:
    store = HERE / "store_v1"
    shutil.rmtree(store, ignore_errors=True)
    sweep = Sweep(AXES, evaluate=bowl_batch, metrics=["f", "g"], chunk_size=10, inputs={"model": "bowl"})
    sweep.run(store, executor="serial", max_chunks=3)
    save_dataset(sweep.run(executor="serial"), HERE / "sweep_v1.nc")

    opt = HERE.parent.parent / "optimize" / "data"
    opt.mkdir(parents=True, exist_ok=True)
    db = opt / "trials_v1.db"
    for suffix in ("", "-wal", "-shm"):
        Path(str(db) + suffix).unlink(missing_ok=True)
    with TrialStore.create(
        db, SPACE, objective="f", direction="max", step=0.25, xatol=0.01, fatol=0.0, max_trials=40
    ) as st:
        for k in range(6):
            a = st.ask()
            if k == 3:
                st.tell(ask_id=a.id, failed=True, notes="robot hit the wall")
            else:
                p = a.params
                st.tell(-((p["a"] - 1.0) ** 2 + 3 * (p["b"] + 2.0) ** 2), ask_id=a.id)
        st.ask()
        st._conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    for suffix in ("-wal", "-shm"):
        Path(str(db) + suffix).unlink(missing_ok=True)

    journal = opt / "journal_v1.jsonl"
    journal.unlink(missing_ok=True)

    def failing_bowl(points):
        m, ok, msg = bowl_batch({"a": points["a"], "b": points["b"]})
        bad = points["a"] < -2.0
        return {"f": np.where(bad, np.nan, m["f"])}, ok & ~bad, ["diverged" if x else y for x, y in zip(bad, msg)]

    optimize(
        failing_bowl, SPACE, "f", direction="min", x0={"a": -2.5, "b": -3.0}, step=0.2, max_evals=40, journal=journal
    )


if __name__ == "__main__":
    main()
