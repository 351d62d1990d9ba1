"""AQUA quick start: simulate a step on each axis and characterise it like the paper (Fig. 3, Table I).

.venv/bin/python examples/aqua_quickstart.py [--plot DIR]
"""

from __future__ import annotations

import math
import sys

from aquarom.aqua import characterize, preset, simulate, step_command

plot_dir = sys.argv[sys.argv.index("--plot") + 1] if "--plot" in sys.argv else None

for axis in ("pitch", "roll", "yaw"):
    model = preset(axis)  # calibrated to the paper's reported behaviour, I = 1 kg m^2
    res = simulate(model, step_command(50.0, at=0.5), duration=4.0)  # 50 % step at t = 0.5 s
    print(
        f"{axis}: after 4 s at 50 % the body turned {math.degrees(res['angle'][-1]):.1f} deg, "
        f"rate {math.degrees(res['rate'][-1]):.2f} deg/s"
    )
    ch = characterize(model)
    for r in ch.responses:
        if r.command_pct > 0:
            print(
                f"   {r.command_pct:5.0f} %: steady {math.degrees(r.steady_rate):7.2f} deg/s, "
                f"response time {1000 * r.response_time:6.0f} ms"
            )
    if plot_dir:
        from pathlib import Path

        from aquarom.aqua.plots import plot_characterization, save

        save(plot_characterization(ch, model), Path(plot_dir) / f"aqua_{axis}.png")
