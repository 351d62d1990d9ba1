"""Drive the swimmer with your own joint trajectory: a function of time, or samples.

Run: python examples/swimmer_custom_gait.py
"""

from __future__ import annotations

import math
import sys

import numpy as np

from aquarom.swimmer import TRIDENT, JointTrajectory, simulate

STROKES = 2 if "--small" in sys.argv else 6
PERIOD = 1.2  # s


def travelling_wave(t: float) -> list[float]:
    """Joint angles [rad]: a wave running from head to tail, 35 and 25 deg."""
    w = 2 * math.pi / PERIOD
    return [math.radians(35) * math.sin(w * t), math.radians(25) * math.sin(w * t - math.pi / 2)]


# 1) a callable: sampled over one period and repeated (cubic spline)
r = simulate(TRIDENT, travelling_wave, period=PERIOD, model="pf", strokes=STROKES)
print(
    f"PF, callable gait: {100 * r.metrics['mean_speed_m_s']:.2f} cm/s, "
    f"direction {math.degrees(r.metrics['direction_rad']):.0f} deg"
)

# 2) samples, e.g. logged joint angles: here a triangle wave, linearly interpolated
t = np.linspace(0.0, PERIOD, 9)
angles = np.c_[np.interp(t, [0, 0.3, 0.9, 1.2], [0, 0.6, -0.6, 0]), np.interp(t, [0, 0.6, 1.2], [0.4, -0.4, 0.4])]
traj = JointTrajectory.from_samples(t, angles, interpolation="linear", periodic=True)
for model in ("sc", "pf"):
    r = simulate(TRIDENT, traj, model=model, strokes=STROKES)
    print(
        f"{model.upper()}, sampled gait: {100 * r.metrics['mean_speed_m_s']:.3f} cm/s, "
        f"heading {math.degrees(r.metrics['heading_change_per_stroke_rad']):+.2f} deg/stroke, "
        f"{len(r.info['breakpoints'])} breakpoints (every sample is a corner)"
    )
