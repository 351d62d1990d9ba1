"""Subprocess driver for the kill -9 resume test: sweeps the toy model into a store."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import numpy as np  # noqa: E402
from toymodels import slow_logged_batch  # noqa: E402

from aquarom.sweeps import Sweep  # noqa: E402

store, executor = sys.argv[1], sys.argv[2]
sw = Sweep(
    {"a": np.linspace(-3, 3, 31), "b": np.linspace(-4, 0, 21)},
    evaluate=slow_logged_batch,
    metrics=["f", "g"],
    chunk_size=20,
)
ds = sw.run(store, executor=executor, workers=2)
print("done", int(ds.attrs["n_success"]), int(ds.attrs["n_failed"]))
