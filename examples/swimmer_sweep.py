"""A parameter sweep with the batch API: rowing speed over period x duty (cf. Fig. 5).

Run: python examples/swimmer_sweep.py
"""

from __future__ import annotations

import sys
import time

import numpy as np

from aquarom.swimmer import GAITS, TRIDENT, simulate_batch

n = 4 if "--small" in sys.argv else 20
periods = np.linspace(0.5, 3.0, n)
duties = np.linspace(0.15, 0.85, n)
base = GAITS["rowing"]
gaits = [base.replace(period=p, duty=d) for p in periods for d in duties]

simulate_batch(TRIDENT, gaits[:1], strokes=1)  # the first call loads the compiled kernel (numba cache)
t0 = time.perf_counter()
res = simulate_batch(TRIDENT, gaits, strokes=10)  # one compiled kernel, all cores
dt = time.perf_counter() - t0
speed = res.metrics["mean_speed_m_s"].reshape(n, n)  # (period, duty)
print(f"{len(gaits)} simulations in {dt:.2f} s ({len(gaits) / dt:.0f}/s), {int(res.ok.sum())} succeeded")
i, j = np.unravel_index(np.nanargmax(speed), speed.shape)
print(f"fastest: period {periods[i]:.2f} s, duty {duties[j]:.2f}: {100 * speed[i, j]:.3f} cm/s")
print(
    f"Table I optimum (1.38 s, 0.22): "
    f"{100 * simulate_batch(TRIDENT, [base], strokes=10).metrics['mean_speed_m_s'][0]:.3f} cm/s"
)
