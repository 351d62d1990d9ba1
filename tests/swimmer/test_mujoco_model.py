"""The MuJoCo ellipsoid-fluid model of the swimmer (:mod:`aquarom.swimmer.mujoco_model`)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any, cast

import mujoco
import numpy as np
import pytest

from aquarom.errors import ParameterError
from aquarom.integrate import Dopri5, ScipyIVP
from aquarom.swimmer import GAITS, TRIDENT, simulate
from aquarom.swimmer import mujoco_fit as mf
from aquarom.swimmer import mujoco_model as mj
from aquarom.swimmer.kinematics import chain_outputs

SRC = str(Path(__file__).resolve().parents[2] / "src")
FAST = dict(timestep=2e-3)


def _cli(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run(
        [sys.executable, "-m", "aquarom.cli", *args], capture_output=True, text=True, env=env, timeout=600
    )


@pytest.mark.parametrize("n_links", [3, 4])
def test_mjcf_masses_and_inertias_are_the_params(n_links):
    p = TRIDENT.replace(n_links=n_links, link_mass=0.2, link_inertia_factor=0.1)
    model = mj.build_model(p, mj.MujocoFluid.from_params(p))
    links = [model.body(f"link_{i + 1}") for i in range(n_links)]
    assert np.allclose([b.mass[0] for b in links], 0.2)
    assert np.allclose([b.inertia[2] for b in links], 0.1 * 0.2 * p.link_length**2)
    assert np.isclose(sum(b.mass[0] for b in links), p.total_mass)
    # the actuators are the PD gains with the motor's stall torque as force range
    assert np.allclose(model.actuator_gainprm[:, 0], p.stiffness)
    assert np.allclose(model.actuator_biasprm[:, 1], -p.stiffness)
    assert np.allclose(model.actuator_forcerange, [[-p.stall_torque, p.stall_torque]] * (n_links - 1))
    # with the added mass moved into the inertia, the bodies carry it and the fluid model none
    fl = mj.MujocoFluid.from_params(p).replace(added_mass="inertia")
    am = mj.ellipsoid_added_mass(p, fl.semi_axes(p))
    heavy = mj.build_model(p, fl)
    assert np.isclose(heavy.body("link_1").mass[0], 0.2 + 0.5 * (am["axial"] + am["transverse"]))
    assert np.allclose(np.asarray(heavy.geom_fluid).reshape(heavy.ngeom, -1)[:, 6:12], 0.0)


def test_the_ellipsoid_carries_table_one_added_mass_across_and_in_rotation():
    a, b, c = mj.fluid_ellipsoid(TRIDENT)
    am = mj.ellipsoid_added_mass(TRIDENT, (a, b, c))
    assert np.isclose(am["transverse"], TRIDENT.per_link("added_mass_transverse"), rtol=1e-4)
    assert np.isclose(am["rotational"], TRIDENT.added_inertia, rtol=1e-4)
    assert b == pytest.approx(TRIDENT.link_width / 2)
    assert am["axial"] < am["transverse"]  # a thin ellipsoid: far below Table I's m_ff


def test_chain_kinematics_match_aquarom_and_the_motor_envelope_holds():
    fl = mj.MujocoFluid.from_params(TRIDENT, kutta=1.0, **FAST)
    r = mj.simulate_mujoco(TRIDENT, "limping-turn", fluid=fl, strokes=1, samples_per_stroke=20)
    r.raise_for_status()
    assert r.info["model"] == "swimmer.mujoco"
    # replay the states in MuJoCo: its link centroids are aquarom's chain kinematics of the same states
    model = mj.build_model(TRIDENT, fl)
    data = mujoco.MjData(model)
    lay = mj._layout(model, 3)
    n = TRIDENT.n_links + 2
    q = r.states[:, :n]
    ch = chain_outputs(TRIDENT, q)
    for k in range(0, len(r.t), 5):
        data.qpos[lay.qpos] = q[k]
        mujoco.mj_kinematics(model, data)
        for i in range(3):
            xi = data.body(f"link_{i + 1}").xipos
            assert np.allclose(xi[:2], [ch["link_x"][k, i], ch["link_y"][k, i]], atol=1e-9)
    # the actuator + joint damping give exactly the DC-motor envelope at every sample
    tau = r.outputs["joint_torque"]
    w = r.states[:, n + 3 : 2 * n]
    ts, wnl = TRIDENT.stall_torque, TRIDENT.no_load_speed
    assert np.all(tau <= ts * (1 - w / wnl) + 1e-9) and np.all(tau >= -ts * (1 + w / wnl) - 1e-9)


def _momentum_drift(dt: float) -> tuple[float, float, float]:
    """Largest centre-of-mass speed [m/s] and angular momentum [kg m^2/s] of the free chain with no fluid,
    from rest, under joint motion (RK4 at step ``dt``), and the largest joint rate [rad/s]."""
    fl = mj.MujocoFluid(
        blunt=0, slender=0, angular=0, kutta=0, magnus=0, added_mass="none", timestep=dt, integrator="RK4"
    )
    model = mj.build_model(TRIDENT, fl)
    data = mujoco.MjData(model)
    lay = mj._layout(model, 3)
    data.qpos[lay.qpos[3:]] = [0.3, -0.2]
    mujoco.mj_forward(model, data)
    base = model.body("link_2").id
    lin = ang = rate = 0.0
    for step in range(int(round(1.5 / dt))):
        t = step * dt
        data.ctrl[:] = [0.6 * np.sin(2 * np.pi * t), 0.6 * np.cos(2 * np.pi * t)]
        mujoco.mj_step(model, data)
        mujoco.mj_forward(model, data)
        mujoco.mj_subtreeVel(model, data)
        lin = max(lin, float(np.max(np.abs(data.subtree_linvel[base]))))
        ang = max(ang, abs(float(data.subtree_angmom[base][2])))
        rate = max(rate, float(np.max(np.abs(data.qvel[lay.qvel[3:]]))))
    return lin, ang, rate


def test_zero_fluid_conserves_the_momentum_of_the_free_chain():
    # the chain starts at rest: its momentum stays zero, to the integrator's error, which converges
    lin1, ang1, rate = _momentum_drift(1e-3)
    lin2, ang2, _ = _momentum_drift(5e-4)
    assert rate > 1.0  # the joints did move (link speeds ~0.1 m/s)
    assert lin2 < 1e-6 and ang2 < 1e-8
    assert lin1 / lin2 > 8 and ang1 / ang2 > 8  # RK4: high order
    p = TRIDENT
    fl = mj.MujocoFluid(
        blunt=0, slender=0, angular=0, kutta=0, magnus=0, added_mass="none", integrator="RK4", timestep=5e-4
    )
    # through simulate_mujoco: the chain's centre of mass (equal links) stays put
    r = mj.simulate_mujoco(p, "sinusoid", fluid=fl, strokes=1, samples_per_stroke=20)
    assert np.max(np.abs(r.outputs["com_x"] - r.outputs["com_x"][0])) < 1e-5
    assert np.max(np.abs(r.outputs["com_y"] - r.outputs["com_y"][0])) < 1e-5
    assert abs(r.metrics["drag_dissipation_j"]) < 1e-12
    # with the fluid on, the fluid dissipates (its added-mass velocity terms do no work)
    r2 = mj.simulate_mujoco(p, "sinusoid", fluid=mj.MujocoFluid.from_params(p, kutta=1.0, **FAST), strokes=1)
    assert r2.metrics["drag_dissipation_j"] > 0


@pytest.mark.parametrize("gait", ["sinusoid", "limping-turn"])
def test_mirrored_gait_gives_the_mirrored_path(gait):
    fl = mj.MujocoFluid.from_params(TRIDENT, kutta=1.5, magnus=0.5, angular=0.3, **FAST)
    g = GAITS[gait]
    a = mj.simulate_mujoco(TRIDENT, g, fluid=fl, strokes=2, samples_per_stroke=25)
    b = mj.simulate_mujoco(TRIDENT, g.mirrored(), fluid=fl, strokes=2, samples_per_stroke=25)
    assert np.max(np.abs(a["y"])) > 1e-4 or np.max(np.abs(a["theta"])) > 1e-3  # something to mirror
    assert np.allclose(a["x"], b["x"], atol=1e-9)
    assert np.allclose(a["y"], -b["y"], atol=1e-9)
    assert np.allclose(a["theta"], -b["theta"], atol=1e-9)


def test_fit_recovers_known_coefficients_from_the_mujoco_model_itself():
    truth = mj.MujocoFluid.from_params(TRIDENT, **FAST).replace(blunt=1.2, kutta=1.6)
    gaits = ["sinusoid", "limping-turn"]
    target = mf.fit_targets(TRIDENT, gaits, strokes=1, model="mujoco", fluid=truth)
    start = truth.replace(blunt=2.0, kutta=0.8)
    fit = mf.fit_fluidcoef(TRIDENT, target, gaits=gaits, strokes=1, fluid=start, fit=("blunt", "kutta"))
    assert fit.initial_cost > 100 * fit.cost
    assert fit.fluid.blunt == pytest.approx(1.2, rel=0.02)
    assert fit.fluid.kutta == pytest.approx(1.6, rel=0.02)
    assert fit.fluid.slender == truth.slender  # not fitted: kept


def test_simulate_dispatches_model_mujoco_under_the_contract():
    r = simulate(TRIDENT, "rowing", model="mujoco", strokes=1, samples_per_stroke=10)
    assert r.status == "success" and r.info["model"] == "swimmer.mujoco"
    assert r.state_names == simulate(TRIDENT, "rowing", strokes=1, samples_per_stroke=10).state_names
    assert set(r.metrics) >= {"mean_speed_m_s", "heading_change_per_stroke_rad", "peak_torque_n_m"}
    assert np.all(np.isfinite(list(r.metrics.values())))
    cases: list[tuple[dict[str, Any], str]] = [
        (dict(backend="reference", solver=ScipyIVP()), "MuJoCo is the only"),
        (dict(solver=Dopri5(rtol=1e-8)), "own integrator"),
    ]
    for bad, match in cases:
        with pytest.raises(ParameterError, match=match):
            simulate(TRIDENT, "rowing", model="mujoco", strokes=1, **bad)


def test_bad_input_is_refused_before_any_computation(tmp_path):
    with pytest.raises(ParameterError, match="timestep"):
        mj.MujocoFluid(timestep=0.5)
    with pytest.raises(ParameterError, match="blunt"):
        mj.MujocoFluid(blunt=-1)
    with pytest.raises(ParameterError, match="semi-axes"):
        mj.MujocoFluid(semi_length=0.1)
    with pytest.raises(ParameterError, match="symmetric"):
        mj.build_mjcf(TRIDENT.replace(motor_model="symmetric"))
    with pytest.raises(ParameterError, match="fluid must be"):
        mj.simulate_mujoco(TRIDENT, "rowing", fluid=cast(Any, "water"))
    with pytest.raises(ParameterError, match="fit ="):
        mf.fit_fluidcoef(TRIDENT, "sc", fit=("drag",))
    with pytest.raises(ParameterError, match="shape"):
        mf.fit_fluidcoef(TRIDENT, np.zeros((1, 4)), gaits=["rowing", "sinusoid"])
    with pytest.raises(ParameterError, match="cannot be exported"):
        mj.export_mjcf(tmp_path / "a.xml", TRIDENT, mj.MujocoFluid.from_params(TRIDENT, added_mass="inertia"))
    with pytest.raises(ParameterError, match="strokes"):
        mj.simulate_mujoco(TRIDENT, "rowing", strokes=0)
    assert not list(tmp_path.iterdir())


def test_export_mjcf_cli_writes_a_file_mujoco_loads(tmp_path):
    out = tmp_path / "trident.xml"
    p = _cli("swimmer", "export-mjcf", "--out", str(out), "--fluidcoef", "1,0.3,0,1.2,0", "--json")
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    assert doc["fluidcoef"]["kutta"] == 1.2
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.nu == 2 and model.nbody == 4
    assert np.allclose(np.asarray(model.geom_fluid).reshape(model.ngeom, -1)[:, 1:6], [1, 0.3, 0, 1.2, 0])
    # the exported file runs the same as the model built in Python
    fl = mj.MujocoFluid.from_params(TRIDENT, timestep=2e-3).with_fluidcoef([1, 0.3, 0, 1.2, 0])
    assert np.allclose(np.asarray(mj.build_model(TRIDENT, fl).geom_fluid), np.asarray(model.geom_fluid))


@pytest.mark.parametrize(
    "args, needle",
    [
        (("--fluidcoef", "1,2"), "--fluidcoef"),
        (("--fit", "pf"), "--fit"),
        (("--strokes", "0"), "--strokes"),
        (("--set", "robot.motor_model=symmetric"), "symmetric"),
    ],
)
def test_export_mjcf_cli_bad_input(tmp_path, args, needle):
    out = tmp_path / "x.xml"
    p = _cli("swimmer", "export-mjcf", "--out", str(out), *args)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and needle in lines[0], p.stderr
    assert not out.exists()


def test_batch_of_model_mujoco_equals_single_runs():
    from aquarom.swimmer import simulate_batch

    b = simulate_batch(TRIDENT, ["rowing", "limping-turn"], model="mujoco", strokes=1, samples_per_stroke=10)
    for k, g in enumerate(["rowing", "limping-turn"]):
        r = simulate(TRIDENT, g, model="mujoco", strokes=1, samples_per_stroke=10)
        assert b.metrics["mean_speed_m_s"][k] == r.metrics["mean_speed_m_s"]
        assert b.metrics["heading_change_per_stroke_rad"][k] == r.metrics["heading_change_per_stroke_rad"]
    assert b.info["model"] == "swimmer.mujoco"


def test_export_mjcf_cli_fits_to_the_sc_model(tmp_path):
    out = tmp_path / "fitted.xml"
    p = _cli(
        "swimmer", "export-mjcf", "--out", str(out), "--fit", "sc", "--gait", "limping-turn", "--strokes", "1", "--json"
    )
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    fit = doc["fit_result"]
    assert fit["cost"] <= fit["initial_cost"] and fit["nfev"] >= 2
    model = mujoco.MjModel.from_xml_path(str(out))
    written = np.asarray(model.geom_fluid).reshape(model.ngeom, -1)[0, 1:6]
    assert np.allclose(written, list(doc["fluidcoef"].values()))
