"""Five-bar IK: the closed-form batch IK against a per-point numerical solve of the FK (scipy fsolve).

Prints medians over repeats and the speed ratio, measured in the same run.
Run: python benchmarks/quadruped_kinematics.py [N_POINTS]
"""

import sys

import numpy as np
from _timing import timed
from scipy.optimize import fsolve

from aquarom.quadruped import PAPER_LEG, forward_kinematics, inverse_kinematics, workspace
from aquarom.quadruped.fivebar import _pose_raw  # the FK without its error check, for the solver baseline

n = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
ws = workspace(PAPER_LEG, 121)
qg = np.stack(np.meshgrid(ws.q1, ws.q2, indexing="ij"), axis=-1)[ws.valid & (ws.margin > 0.05)]
rng = np.random.default_rng(0)
q_true = qg[rng.choice(len(qg), n)]
p = forward_kinematics(PAPER_LEG, q_true)


def baseline(points, q0):
    out = np.empty_like(points)
    for i, (pt, g) in enumerate(zip(points, q0)):

        def resid(q, pt=pt):
            *_, P, ok = _pose_raw(PAPER_LEG, q[None])
            return P[0] - pt if ok[0] else np.array([1.0, 1.0])

        out[i] = fsolve(resid, g, xtol=1e-12)
    return out


inverse_kinematics(PAPER_LEG, p[:10])  # warm-up
t_fast, _, q_fast = timed(lambda: inverse_kinematics(PAPER_LEG, p), 7)
m = min(n, 300)  # the baseline is slow: time it on a subset and scale per point
q0 = q_true[:m] + 0.02  # a good initial guess helps the baseline
t_base, _, q_base = timed(lambda: baseline(p[:m], q0), 3)
err = np.max(np.abs(np.angle(np.exp(1j * (q_fast[:m] - q_base)))), axis=-1)
agree = float(np.mean(err < 1e-8))
print(f"closed-form batch IK : {t_fast / n * 1e6:9.2f} us/point  (median of 7, {n} points)")
print(f"fsolve on the FK     : {t_base / m * 1e6:9.2f} us/point  (median of 3, {m} points)")
print(f"speed ratio          : {t_base / m / (t_fast / n):9.1f} x")
print(
    f"agreement |q_fast - q_fsolve| < 1e-8 rad on {100 * agree:.1f} % of the points "
    f"(median {np.median(err):.1e} rad; the rest: fsolve stopped elsewhere)"
)
