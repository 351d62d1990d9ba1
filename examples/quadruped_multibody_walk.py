"""Walk the seabed quadruped on the paper's firm mud and read the joint requirements.

python examples/quadruped_multibody_walk.py            # 4 gait cycles
AQUAROM_EXAMPLE_SMALL=1 python examples/quadruped_multibody_walk.py   # 1 cycle (tests)
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from aquarom.quadruped.multibody import StepOptions, gait_from_preset, simulate

small = bool(os.environ.get("AQUAROM_EXAMPLE_SMALL"))
gait = gait_from_preset("walk_demo")  # Table 3's sine form, 80 mm stride, 40 mm lift
cycles = 1 if small else 4
# the paper robot ("paper" preset) on the paper's Table 2 soil; implicit contact, dt = 1 ms
res = simulate("paper", gait, soil="firm-mud", cycles=cycles, solver=StepOptions(dt=1e-3))
res.raise_for_status()  # a failed run says why (res.reason, res.message)

s = res.summary()
print(f"walking speed      {s['walking_speed_m_s']:.4f} m/s")
print(f"peak joint speed   {s['peak_joint_speed_rad_s']:.3f} rad/s")
print(f"peak joint torque  {s['peak_joint_torque_n_m']:.2f} N m")
print(f"max penetration    {s['max_penetration_m']:.2e} m  (soil plane depth R/2 = {s['plane_depth_m']} m)")
print(f"max closure error  {s['max_closure_error_m']:.1e} m,  real-time factor {s['real_time_factor']:.1f}")

env = res.envelope()
out = Path(tempfile.gettempdir()) / "quadruped_requirements.json"
env.to_json(out)
print("requirements:", out)
print("size the gearbox:", env.actuator_size_command())

df = res.to_pandas()  # one row per logged instant, SI units in df.attrs["units"]
print(df[["x", "vx", "LF_q2", "LF_q2_rate", "LF_q2_torque", "LF_normal", "LF_stick"]].describe().loc[["min", "max"]])
