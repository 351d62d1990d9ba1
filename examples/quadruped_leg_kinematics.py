"""Five-bar leg: IK/FK, torques from a foot load, a walking foot trajectory and the workspace figure.

Run: python examples/quadruped_leg_kinematics.py [OUT_DIR]
"""

import sys
from pathlib import Path

import numpy as np

from aquarom.errors import WorkspaceError
from aquarom.quadruped import (
    PAPER_LEG,
    TRAJECTORY_PRESETS,
    gait_trajectories,
    home_pose,
    inverse_kinematics,
    joint_torques,
    joint_trajectory,
    singularity,
    workspace,
)

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(".")
leg = PAPER_LEG  # the paper's 5R leg (section 2.1), our derived layout
foot = home_pose(leg)  # stance point, leg frame [m]
q = inverse_kinematics(leg, foot)  # crank angles [rad], from +x, counter-clockwise
tau = joint_torques(leg, q, [0.0, -47.175])  # holding one quarter of the robot's weight [N m]
print("home", foot.round(4), "q [deg]", np.degrees(q).round(2), "tau [N m]", tau.round(2), singularity(leg, q).kind)

try:  # Table 3's targets about the base origin: outside
    inverse_kinematics(leg, [-6.8e-4, -1.2e-3])
except WorkspaceError as e:
    print("Table 3 about O:", e)

walk = TRAJECTORY_PRESETS["walk-demo"]  # 80 mm stride about home at 4 rad/s
r = joint_trajectory(leg, walk)  # SimResult: q1, q2 and omega1, omega2
print("peak joint speeds [rad/s]", np.abs(r["omega1"]).max().round(3), np.abs(r["omega2"]).max().round(3))
print("walk offsets:", {k: round(v.delay, 3) for k, v in gait_trajectories(walk, "walk").items()})

from aquarom.quadruped.plotting import plot_workspace, save  # noqa: E402  (matplotlib only here)

save(
    plot_workspace(workspace(leg), targets={"home": foot, "walk": walk.position(walk.times())}),
    out / "quadruped_workspace.png",
)
