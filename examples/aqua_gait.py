"""Eq. (1): the six flipper angles of the middle-offset gait under a filtered pitch command.

.venv/bin/python examples/aqua_gait.py [--plot FILE]
"""

from __future__ import annotations

import math
import sys

import numpy as np

from aquarom.aqua import FLIPPERS, MiddleOffsetGait, filter_commands, flipper_angles

gait = MiddleOffsetGait()  # 30 deg amplitude, middle pair at phase pi; offsets per 100 % are assumptions
t = np.arange(0.0, 2.0, 0.001)
pitch = filter_commands(np.where(t >= 0.5, 100.0, 0.0), tau=0.3, period=0.001)  # eq. (2)
theta = flipper_angles(t, gait, pitch_pct=pitch)
for name, col in zip(FLIPPERS, theta.T):
    print(f"{name:13s} mean over the last two cycles {math.degrees(col[t >= 1.2].mean()):6.1f} deg")
if "--plot" in sys.argv:
    from aquarom.plotting import save_figure, subplots

    fig, ax = subplots(figsize=(8, 4))
    for name, col in zip(FLIPPERS, theta.T):
        ax.plot(t, np.degrees(col), lw=0.8, label=name)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("flipper angle [deg]")
    ax.legend(fontsize=7)
    save_figure(fig, sys.argv[sys.argv.index("--plot") + 1], dpi=100)
