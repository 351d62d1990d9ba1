"""The stride that makes Table 3's gait walk at the paper's 0.2 m/s, and what it costs the joints.

python examples/quadruped_multibody_speed_gait.py [--video gait.gif]
AQUAROM_EXAMPLE_SMALL=1 python examples/quadruped_multibody_speed_gait.py   (tests)
"""

from __future__ import annotations

import argparse
import os

from aquarom.quadruped.gait import TRAJECTORY_PRESETS
from aquarom.quadruped.multibody import QuadrupedGait, simulate, stride_amplitude_for_speed, write_video

ap = argparse.ArgumentParser()
ap.add_argument("--video", default=None, help="write a .gif of the gait")
args = ap.parse_args()
small = bool(os.environ.get("AQUAROM_EXAMPLE_SMALL"))

traj = TRAJECTORY_PRESETS["walk_demo"]
amp = stride_amplitude_for_speed(0.2, traj.frequency, duty=0.5)  # no-slip kinematics: 78.5 mm at 4 rad/s
gait = QuadrupedGait(traj, "walk", "speed_0.2").with_amplitude(amp_x=-amp)
cycles = 1 if small else 4
for soil in ("firm-mud", "soft-clay"):
    r = simulate("paper", gait, soil=soil, cycles=cycles)  # the ramp, then `cycles` whole gait cycles
    if not r.ok:
        print(soil, "failed:", r.message)
        continue
    d = r.envelope().design()
    print(
        f"{soil:10s} speed {r.walking_speed():.3f} m/s (target 0.2)  peak torque {d['torque_n_m']:.1f} N m "
        f"at {d['torque_joint']}  peak speed {d['speed_rad_s']:.3f} rad/s at {d['speed_joint']}"
    )
    if args.video and soil == "soft-clay":
        print(write_video(r, args.video))
