"""Joint PID loop and penetration model: fast paths against baselines of the same model in the same run.

* the compiled sampled-data PID loop (Table 6 Q1 setpoint, 2 cycles) vs ``backend="reference"`` (plain Python);
* the exact matrix-exponential penetration solution (firm mud, 3 s) vs scipy's Radau on the same ODE.

Run: python benchmarks/quadruped_control.py
"""

import numpy as np
from _timing import timed

from aquarom.quadruped import PAPER_DRIVE, TABLE6_SETPOINTS, simulate_joint, simulate_penetration

sp = TABLE6_SETPOINTS["q1"]
simulate_joint(PAPER_DRIVE, sp, gains="paper-q1", cycles=2)  # compile / load the cache
t_fast, _, r = timed(lambda: simulate_joint(PAPER_DRIVE, sp, gains="paper-q1", cycles=2), 9)
t_ref, _, ref = timed(lambda: simulate_joint(PAPER_DRIVE, sp, gains="paper-q1", cycles=2, backend="reference"), 3)
print(
    f"PID loop, {r.t.size} steps: compiled {t_fast * 1e3:8.2f} ms, reference (plain Python) {t_ref * 1e3:8.1f} ms, "
    f"ratio {t_ref / t_fast:6.1f} x, max |d theta| {np.max(np.abs(r['theta'] - ref['theta'])):.1e} rad"
)

t_e, _, re = timed(lambda: simulate_penetration(duration=3.0, dt=1e-3, solver="expm"), 5)
t_r, _, rr = timed(lambda: simulate_penetration(duration=3.0, dt=1e-3, solver="radau"), 3)
dev = np.max(np.abs(re["u"] - rr["u"])) / np.max(np.abs(re["u"]))
print(
    f"penetration 3 s (3001 outputs): expm {t_e * 1e3:8.1f} ms, Radau {t_r * 1e3:8.1f} ms, ratio {t_r / t_e:6.1f} x, "
    f"max rel. deviation {dev:.1e}"
)
