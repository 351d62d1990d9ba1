"""Walking on seabed variety: speed and cost of transport up and down slopes, across a soil boundary (#15).

An illustration of :class:`aquarom.quadruped.multibody.Terrain`, not a paper number: the paper
walks on level firm mud only. The ``walk_demo`` gait on soft clay, three analysed cycles after
the ramp, on slopes of -10 to +10 deg (uphill along the walking direction +x: positive), and
walking from dense sand onto a soft-clay patch. Cost of transport: the joints' positive
mechanical power over the analysed cycles divided by (underwater weight x walking speed) [-].
The loop's real-time factor on each terrain is printed next to the flat floor's, measured in
the same run (the terrain path's overhead).

Run: ``python benchmarks/quadruped_multibody_terrain.py`` (about a minute on one core).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from aquarom.quadruped.multibody import Patch, Slope, StepOptions, Terrain, gait_from_preset, simulate


def _cot(res) -> float:
    """Positive joint power over the analysed cycles / (W v) [-]."""
    w = res.t >= res.info["settle_time"] + res.info["ramp_time"]
    p = np.clip(res.joint_array("torque")[w] * res.joint_array("rate")[w], 0.0, None).sum(axis=1).mean()
    v = abs(res.walking_speed())
    return float(p / (res.info["underwater_weight"] * v)) if v > 0 else float("inf")


def main() -> None:
    gait = gait_from_preset("walk_demo")
    opts = StepOptions(dt=1e-3, log_dt=0.005)
    cases: list[tuple[str, str, Terrain | None]] = [("level", "soft-clay", None)]
    for deg in (-10.0, -5.0, 5.0, 10.0):
        a = math.radians(abs(deg))
        cases.append((f"slope {deg:+.0f} deg", "soft-clay", Terrain(Slope(a, 0.0 if deg > 0 else math.pi))))
    cases.append(("dense sand, level", "dense-sand", None))
    cases.append(
        ("dense sand -> soft clay at x = 0.1 m", "dense-sand", Terrain(patches=(Patch("soft-clay", x_min=0.1),)))
    )
    print(f"{'terrain':40s} {'speed m/s':>10s} {'CoT':>8s} {'peak torque N m':>16s} {'max pen mm':>11s} {'RTF':>6s}")
    for name, soil, ter in cases:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = simulate("paper", gait, soil=soil, cycles=3, solver=opts, terrain=ter)
        if not r.ok:
            print(f"{name:40s} failed: {r.reason.label}: {r.message[:80]}")
            continue
        s = r.summary()
        print(
            f"{name:40s} {s['walking_speed_m_s']:10.4f} {_cot(r):8.2f} {s['peak_joint_torque_n_m']:16.2f} "
            f"{1e3 * s['max_penetration_m']:11.3f} {s['real_time_factor']:6.1f}"
        )


if __name__ == "__main__":
    main()
