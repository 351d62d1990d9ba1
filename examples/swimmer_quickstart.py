"""Quick start: the Trident robot rowing and undulating under both fluid models.

Run: python examples/swimmer_quickstart.py [--plot out.png]
"""

from __future__ import annotations

import math
import sys

from aquarom.swimmer import GAITS, TRIDENT, simulate

STROKES = 3 if "--small" in sys.argv else 10

for gait in ("rowing", "sinusoid"):
    for model in ("sc", "pf"):
        r = simulate(TRIDENT, gait, model=model, strokes=STROKES)
        r.raise_for_status()
        m = r.metrics
        print(
            f"{gait:9s} {model.upper()}: {100 * m['mean_speed_m_s']:6.2f} cm/s, "
            f"forward {100 * m['forward_displacement_m']:7.2f} cm, lateral {100 * m['lateral_displacement_m']:7.2f} cm, "
            f"heading {math.degrees(m['heading_change_per_stroke_rad']):+6.2f} deg/stroke, "
            f"Re {m['reynolds']:.0f}"
        )

# change a parameter: a modified copy, validated
stiffer = TRIDENT.replace(stiffness=10.0, coefficient_basis="per_link")
r = simulate(stiffer, GAITS["rowing"].replace(duty=0.3), strokes=STROKES)
print(
    f"per-link coefficients, k = 10 N m/rad, duty 30 %: {100 * r.metrics['mean_speed_m_s']:.3f} cm/s, "
    f"peak torque {r.metrics['peak_torque_n_m']:.3f} N m, cost of transport {r.metrics['cost_of_transport']:.1f}"
)

if "--plot" in sys.argv:
    from aquarom.swimmer.plots import plot_result

    path = sys.argv[sys.argv.index("--plot") + 1]
    plot_result(simulate(TRIDENT, "limping-turn", strokes=STROKES), path)
    print(f"wrote {path}")
