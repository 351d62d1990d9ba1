"""Shared fixtures: short runs reused across tests (module-scoped to keep the suite fast)."""

from __future__ import annotations

import os

import pytest

# headless: offscreen EGL unless a display or a backend was chosen (as aquarom's own import does)
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

pytest.importorskip("mujoco")


@pytest.fixture(scope="session")
def still_gait():
    from aquarom.quadruped.gait import TRAJECTORY_PRESETS
    from aquarom.quadruped.multibody import QuadrupedGait

    tr = TRAJECTORY_PRESETS["table3_home"].replace(**{"x.amplitude": 0.0, "y.amplitude": 0.0})
    return QuadrupedGait(tr, "walk", "stand")


@pytest.fixture(scope="session")
def walk_gait():
    from aquarom.quadruped.multibody import gait_from_preset

    return gait_from_preset("walk_demo")


@pytest.fixture(scope="session")
def standing_runs(still_gait):
    """Standing 4 s (settle) + 1 s on the paper's firm mud and on soft clay."""
    from aquarom.quadruped.multibody import StepOptions, simulate

    out = {}
    for soil in ("firm_mud", "soft_clay"):
        r = simulate(
            "paper",
            still_gait,
            soil=soil,
            duration=1.0,
            solver=StepOptions(dt=1e-3, log_dt=0.01, settle_time=4.0),
            ramp_time=0.0,
        )
        r.raise_for_status()
        out[soil] = r
    return out


@pytest.fixture(scope="session")
def walking_run(walk_gait):
    """Walking on soft clay: settle 0.5 s, ramp one cycle, two analysed cycles."""
    from aquarom.quadruped.multibody import StepOptions, simulate

    T = walk_gait.period
    r = simulate("paper", walk_gait, soil="soft_clay", duration=3 * T + 0.02, solver=StepOptions(dt=1e-3, log_dt=0.005))
    r.raise_for_status()
    return r
