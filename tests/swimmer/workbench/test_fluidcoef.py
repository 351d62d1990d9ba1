"""Fitting the MuJoCo swimmer's fluidcoef to a recording (:mod:`aquarom.swimmer.workbench.fluidcoef`)."""

from __future__ import annotations

import numpy as np
import pytest

from aquarom.errors import ParameterError
from aquarom.swimmer import TRIDENT
from aquarom.swimmer import mujoco_model as mj
from aquarom.swimmer.workbench.fluidcoef import fit_fluidcoef_to_recording

FAST = dict(timestep=2e-3)


def test_fit_recovers_coefficients_from_a_synthetic_recording():
    from aquarom.swimmer.workbench.compare import pose_of
    from aquarom.swimmer.workbench.mocap import synthesize_recording

    truth = mj.MujocoFluid.from_params(TRIDENT, **FAST).replace(kutta=1.4)
    res = mj.simulate_mujoco(TRIDENT, "sinusoid", fluid=truth, strokes=2)
    pose = pose_of(res)
    rec = synthesize_recording(
        pose.t, pose.x, pose.y, pose.yaw, noise_m=0.0, noise_deg=0.0, dropout_fraction=0.0, origin=(0.0, 0.0, 0.0)
    )
    fit = fit_fluidcoef_to_recording(rec, "sinusoid", TRIDENT, fluid=truth.replace(kutta=0.6), fit=("kutta",))
    assert fit.fluid.kutta == pytest.approx(1.4, rel=0.03)
    assert fit.cost < fit.initial_cost


def test_recording_fit_refuses_bad_input():
    with pytest.raises(ParameterError, match="Recording"):
        fit_fluidcoef_to_recording("rec.csv", "sinusoid")  # type: ignore[arg-type]
    from aquarom.swimmer.workbench.mocap import Recording

    z = np.zeros(2)
    rec = Recording(np.array([0.0, 1.0]), z, z, z)
    with pytest.raises(ParameterError, match="fit ="):
        fit_fluidcoef_to_recording(rec, "sinusoid", fit=("lift",))
