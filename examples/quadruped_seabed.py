"""Seabed soil: contact forces of a foot sphere, the bearing limit, and the penetration model (Table 1).

Run: python examples/quadruped_seabed.py
"""

import warnings

import numpy as np

from aquarom.quadruped import (
    SOIL_PRESETS,
    PenetrationParams,
    SinusoidalLoad,
    check_bearing,
    contact_kernel,
    simulate_penetration,
    sphere_plane_force,
    table1_metrics,
)

for name in SOIL_PRESETS:  # firm-mud (paper) and literature presets
    soil = SOIL_PRESETS[name]
    # foot sphere (R = 31 mm) 1 mm into the soil, pressing in at 1 cm/s, slipping at 2 mm/s
    f = sphere_plane_force(np.array([0.0, 0.030]), np.array([0.002, -0.01]), soil)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        ratio = check_bearing(47.175, soil)  # one leg's load against F_limit = A_tip P_c
    print(f"{name:11s} force on foot {f.round(4)} N, load / F_limit = {ratio:.2f}", "(sinks)" if w else "")

kernel = contact_kernel()  # numba scalar twin for multibody loops
print("kernel:", kernel(1e-3, 0.01, 0.002, 0.0, *SOIL_PRESETS["soft-clay"].kernel_args()))

r = simulate_penetration(PenetrationParams.from_soil(SOIL_PRESETS["firm-mud"]), SinusoidalLoad(), duration=3.0)
print(table1_metrics(r))  # Table 1: velocity range, the paper's depth, the true integral
