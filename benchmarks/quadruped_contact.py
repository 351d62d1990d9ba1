"""Seabed contact law: the numba scalar kernel (called from a compiled loop, as a multibody
step would) against the same law called from Python per contact, and the numpy batch version.

Run: python benchmarks/quadruped_contact.py [N_CONTACTS]
"""

import sys

import numba
import numpy as np
from _timing import timed

from aquarom.quadruped import SOIL_PRESETS, contact_force_py, contact_kernel, friction_force, normal_force

n = int(sys.argv[1]) if len(sys.argv) > 1 else 200_000
soil = SOIL_PRESETS["soft-clay"]
args = soil.kernel_args()
rng = np.random.default_rng(0)
pen = rng.uniform(-1e-3, 3e-3, n)
rate = rng.normal(scale=0.01, size=n)
vt = rng.normal(scale=2e-3, size=(n, 2))
kern = contact_kernel()


@numba.njit(cache=True)
def loop(pen, rate, vt, k, c, e, d, mus, muk, vth, ratio, law, damp):
    out = np.empty((pen.size, 3))
    for i in range(pen.size):
        out[i, 0], out[i, 1], out[i, 2] = kern(
            pen[i], rate[i], vt[i, 0], vt[i, 1], k, c, e, d, mus, muk, vth, ratio, law, damp
        )
    return out


def python_loop(m):
    return np.array([contact_force_py(pen[i], rate[i], vt[i, 0], vt[i, 1], *args) for i in range(m)])


def numpy_batch():
    fn = normal_force(pen, rate, soil)
    return fn, friction_force(vt, fn, soil)


loop(pen[:10], rate[:10], vt[:10], *args)  # compile / load cache
t_k, _, out = timed(lambda: loop(pen, rate, vt, *args), 9)
m = min(n, 50_000)
t_py, _, out_py = timed(lambda: python_loop(m), 3)
t_np, _, (fn, ft) = timed(numpy_batch, 9)
assert np.allclose(out[:m], out_py) and np.allclose(out[:, 0], fn) and np.allclose(out[:, 1:], ft)
print(f"numba kernel in a compiled loop : {t_k / n * 1e9:9.1f} ns/contact (median of 9, {n} contacts)")
print(
    f"same law called from Python     : {t_py / m * 1e9:9.1f} ns/contact (median of 3, {m} contacts)  ratio {t_py / m / (t_k / n):7.1f} x"
)
print(f"numpy batch (normal + friction) : {t_np / n * 1e9:9.1f} ns/contact (median of 9)  ratio {t_np / (t_k):7.1f} x")
