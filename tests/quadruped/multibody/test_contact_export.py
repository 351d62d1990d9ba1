"""The soil law exported to MuJoCo's native contact and Drake's point contact (#15).

The exported parameters are checked in the engines themselves: a block of weight W on the
exported contact rests at the static penetration W/K, oscillates with the designed damping
ratio, and slides with the exported friction; bad input is one clear error.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from aquarom.errors import ParameterError
from aquarom.quadruped.multibody.contact_export import (
    DRAKE_LIMITATIONS,
    MUJOCO_LIMITATIONS,
    compare_rig,
    compare_walk,
    contact_mass,
    drake_contact,
    export_contact,
    format_table,
    linearised_law,
    mujoco_contact,
    native_contact_mjcf,
)
from aquarom.quadruped.soil import SOIL_PRESETS, SoilParams

mujoco = pytest.importorskip("mujoco")

G = 9.81
R = 0.031


def _block(mass: float, soil, *, dt: float, z0: float, mu_pair=None, drag: float = 0.0, seconds: float = 1.0):
    """A block with one sphere foot on slide joints over the soil plane, on the exported contact; returns
    ``(contact, heights (n,), x speed at the end)``."""

    def xml(pair: str, opt: str) -> str:
        return (
            '<mujoco><compiler inertiafromgeom="false"/>'
            f'<option timestep="{dt}" integrator="Euler" {opt}/>'
            '<default><geom contype="0" conaffinity="0"/></default><worldbody>'
            '<geom name="soil" type="plane" size="1 1 .1"/>'
            f'<body name="b" pos="0 0 {R}"><joint type="slide" axis="1 0 0"/><joint type="slide" axis="0 0 1"/>'
            f'<inertial pos="0 0 0" mass="{mass}" diaginertia="1 1 1"/>'
            f'<geom name="foot" type="sphere" size="{R}"/></body></worldbody>'
            f"<contact>{pair}</contact></mujoco>"
        )

    probe = mujoco.MjModel.from_xml_string(xml("", ""))
    c = mujoco_contact(soil, load=mass * G, mass=contact_mass(probe, "foot"), dt=dt)
    m = mujoco.MjModel.from_xml_string(xml(c.pair_xml("soil", "foot"), c.option_attrs()))
    d = mujoco.MjData(m)
    d.qpos[1] = z0
    n = int(round(seconds / dt))
    z = np.empty(n)
    for i in range(n):
        d.qfrc_applied[0] = drag
        mujoco.mj_step(m, d)
        z[i] = d.qpos[1]
    return c, z, float(d.qvel[0])


@pytest.mark.parametrize(("mass", "soil"), [(2.0, "soft-clay"), (10.0, "dense-sand"), (0.5, "silt")])
def test_mujoco_block_rests_at_w_over_k(mass, soil):
    law = SOIL_PRESETS[soil]
    c, z, _ = _block(mass, soil, dt=2e-4, z0=0.0, seconds=1.0)
    pen = -z[-1]
    assert c.stiffness == pytest.approx(law.stiffness)
    assert pen == pytest.approx(mass * G / law.stiffness, rel=0.01)
    assert c.notes == ()


def test_mujoco_block_damping_ratio_as_designed():
    # a linear spring-damper both ways: the block released below its rest point rings down at zeta
    law = SoilParams(stiffness=2e5, damping=150.0, damping_mode="both", name="ring")
    mass = 2.0
    x0 = mass * G / law.stiffness
    dt = 2e-5
    _, z, _ = _block(mass, law, dt=dt, z0=-1.5 * x0, seconds=0.1)
    e = -z - x0  # deviation from rest
    peaks = [i for i in range(1, len(e) - 1) if e[i] > e[i - 1] and e[i] >= e[i + 1] and e[i] > 0]
    assert len(peaks) >= 3
    delta = math.log(e[peaks[0]] / e[peaks[1]])
    zeta = delta / math.sqrt(4 * math.pi**2 + delta**2)
    designed = law.damping / (2 * math.sqrt(law.stiffness * mass))
    assert zeta == pytest.approx(designed, rel=0.03)
    omega = 2 * math.pi / ((peaks[1] - peaks[0]) * dt) / math.sqrt(1 - zeta**2)
    assert omega == pytest.approx(math.sqrt(law.stiffness / mass), rel=0.02)  # the apparent mass is m / (1 - d)


def test_mujoco_friction_carried_and_sliding_rate():
    law = SOIL_PRESETS["soft-clay"]
    mass = 2.0
    w = mass * G
    c, _, v = _block(mass, law, dt=2e-4, z0=-w / law.stiffness, drag=1.5 * law.mu_static * w, seconds=0.5)
    assert c.friction[0] == pytest.approx(law.mu_kinetic)
    assert mujoco_contact(law, load=w, mass=mass, friction="static").friction[0] == pytest.approx(law.mu_static)
    assert v == pytest.approx((1.5 * law.mu_static - law.mu_kinetic) * G * 0.5, rel=0.02)


def test_mujoco_export_caps_the_firm_mud_damper_and_says_so():
    c = mujoco_contact("firm-mud", load=26.5, mass=0.5, dt=1e-3)
    assert -c.solref[1] == pytest.approx(1e3)  # b capped at 1/dt
    assert any("damping capped" in n for n in c.notes)
    assert any("deeper" in n for n in c.notes)
    assert any("static friction" in n for n in MUJOCO_LIMITATIONS)
    assert any("bearing limit" in n for n in MUJOCO_LIMITATIONS)


def test_linearised_law_is_the_secant_of_the_nonlinear_law():
    law = SoilParams(stiffness=1e6, force_law="nonlinear", exponent=1.5, name="hertz")
    K, C, x0 = linearised_law(law, 20.0)
    assert K * x0 == pytest.approx(20.0)
    assert law.stiffness * x0**1.5 == pytest.approx(20.0)
    assert C == law.damping


@pytest.mark.parametrize(
    ("call", "word"),
    [
        (lambda: mujoco_contact("soft-clay", load=-1.0, mass=1.0), "load"),
        (lambda: mujoco_contact("soft-clay", load=10.0, mass=0.0), "mass"),
        (lambda: mujoco_contact("soft-clay", load=10.0, mass=1.0, impedance=0.9), "impedance"),
        (lambda: mujoco_contact("soft-clay", load=10.0, mass=1.0, dt=float("nan")), "dt"),
        (lambda: mujoco_contact("soft-clay", load=10.0, mass=1.0, friction="sticky"), "friction"),
        (lambda: drake_contact("soft-clay", load=0.0), "load"),
        (lambda: drake_contact(SoilParams(stiffness=0.0), load=1.0), "stiffness"),
        (lambda: export_contact("bullet", "soft-clay"), "engine"),
        (lambda: export_contact("mujoco", "soft-clay", fmt="urdf"), "fmt"),
        (lambda: compare_rig("soft-clay", engines=("ode",)), "engines"),
        (lambda: compare_walk("soft-clay", cycles=0), "cycles"),
    ],
)
def test_bad_input_is_one_clear_error(call, word):
    with pytest.raises(ParameterError, match=word):
        call()


def test_native_contact_mjcf_enables_only_the_foot_pairs():
    from aquarom.quadruped.multibody import ROBOTS, ServoParams, StepOptions, build_model, gait_from_preset

    h = build_model(ROBOTS["paper"], ServoParams(), StepOptions(), gait_from_preset().stance_point())
    feet = {
        f"{L}_foot": mujoco_contact("soft-clay", load=26.0, mass=contact_mass(h.model, f"{L}_foot"))
        for L in "LF RF LH RH".split()
    }
    m = mujoco.MjModel.from_xml_string(native_contact_mjcf(h.xml, feet))
    assert m.npair == 4
    assert not (m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT)
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    assert (m.nbody, m.nu, m.neq) == (h.model.nbody, h.model.nu, h.model.neq)  # the same index maps
    with pytest.raises(ParameterError, match="contacts"):
        native_contact_mjcf(h.xml, {})


def test_rig_side_by_side_mujoco_matches_the_law_where_it_can():
    rows = {r["engine"]: r for r in compare_rig("soft-clay", engines=("aquarom", "mujoco"))}
    exp, aq, mj = rows["expected"], rows["aquarom"], rows["mujoco"]
    assert mj["penetration_m"] == pytest.approx(exp["penetration_m"], rel=0.01)
    assert mj["normal_n"] == pytest.approx(exp["normal_n"], rel=0.01)
    assert aq["penetration_m"] == pytest.approx(exp["penetration_m"], rel=0.05)
    assert mj["slide_speed_m_s"] == pytest.approx(exp["slide_speed_m_s"], rel=0.02)
    assert aq["slide_speed_m_s"] == pytest.approx(exp["slide_speed_m_s"], rel=0.02)
    # the creep below mu N: aquarom's stick slope, which the exported impratio reproduces on the rig
    assert aq["creep_speed_m_s"] == pytest.approx(exp["creep_speed_m_s"], rel=0.05)
    assert mj["creep_speed_m_s"] == pytest.approx(exp["creep_speed_m_s"], rel=0.05)
    text = format_table(list(rows.values()))
    assert "penetration_m" in text and "mujoco" in text


def test_export_contact_cli_writes_mjcf_that_compiles(tmp_path):
    out = tmp_path / "soil.xml"
    env_run = subprocess.run(
        [
            sys.executable,
            "-m",
            "aquarom.cli",
            "quadruped",
            "export-contact",
            "--engine",
            "mujoco",
            "--soil",
            "silt",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert env_run.returncode == 0, env_run.stderr
    text = out.read_text()
    assert text.count("<pair ") == 4 and 'solref="-' in text
    from aquarom.quadruped.multibody import ROBOTS, ServoParams, StepOptions, build_model, gait_from_preset

    h = build_model(ROBOTS["paper"], ServoParams(), StepOptions(), gait_from_preset().stance_point())
    body = text[text.index("<contact>") :]
    xml = h.xml.replace('    <flag contact="disable"/>\n', "").replace("  <actuator>", body + "  <actuator>", 1)
    assert mujoco.MjModel.from_xml_string(xml).npair == 4


@pytest.mark.parametrize(
    ("args", "word"),
    [
        (["--engine", "bullet"], "--engine"),
        (["--soil", "mud"], "mud"),
        (["--load", "-1"], "--load"),
        (["--engine", "mujoco", "--out", "x.urdf"], "urdf"),
        (["--out", "x.txt"], "--out"),
    ],
)
def test_export_contact_cli_bad_input(tmp_path, args, word):
    r = subprocess.run(
        [sys.executable, "-m", "aquarom.cli", "quadruped", "export-contact", *args],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and word in lines[0]
    assert "Traceback" not in r.stderr
    assert list(tmp_path.iterdir()) == []


# -- Drake --------------------------------------------------------------------------------------
def test_drake_parameters_and_snippets():
    law = SOIL_PRESETS["soft-clay"]
    dc = drake_contact(law, load=25.0)
    assert dc.point_contact_stiffness == pytest.approx(law.stiffness)
    assert dc.hunt_crossley_dissipation * dc.point_contact_stiffness * dc.penetration == pytest.approx(law.damping)
    assert (dc.mu_static, dc.mu_dynamic) == (law.mu_static, law.mu_kinetic)
    assert dc.geometry_properties()["point_contact_stiffness"] == pytest.approx(2 * law.stiffness)
    assert "<drake:mu_static>" in dc.sdf() and 'value="' in dc.urdf()
    data = json.loads(export_contact("drake", law, load=25.0, fmt="json"))
    assert data["point_contact_stiffness"] == pytest.approx(law.stiffness)
    assert any("mu_dynamic only" in n for n in DRAKE_LIMITATIONS)


@pytest.mark.parametrize("soil", ["soft-clay", "dense-sand"])
def test_drake_block_from_the_sdf_snippet_rests_at_w_over_k(soil):
    pytest.importorskip("pydrake")
    from pydrake.geometry import AddContactMaterial, HalfSpace, ProximityProperties
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    law = SOIL_PRESETS[soil]
    mass = 3.0
    dc = drake_contact(law, load=mass * G)
    sdf = (
        '<?xml version="1.0"?><sdf version="1.7" xmlns:drake="http://drake.mit.edu"><model name="block">'
        f'<link name="b"><inertial><mass>{mass}</mass><inertia><ixx>1</ixx><iyy>1</iyy><izz>1</izz>'
        "<ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia></inertial>"
        f'<collision name="foot"><geometry><sphere><radius>{R}</radius></sphere></geometry>{dc.sdf()}</collision>'
        "</link></model></sdf>"
    )
    builder = DiagramBuilder()
    cfg = MultibodyPlantConfig(time_step=1e-3, contact_model="point", discrete_contact_approximation="lagged")
    plant, _ = AddMultibodyPlant(cfg, builder)
    Parser(plant).AddModelsFromString(sdf, "sdf")
    gp = dc.geometry_properties()
    props = ProximityProperties()
    AddContactMaterial(
        dissipation=gp["hunt_crossley_dissipation"],
        point_stiffness=gp["point_contact_stiffness"],
        friction=CoulombFriction(gp["mu_static"], gp["mu_dynamic"]),
        properties=props,
    )
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), HalfSpace(), "soil", props)
    plant.Finalize()
    sim = Simulator(builder.Build())
    pc = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    body = plant.GetBodyByName("b")
    plant.SetFreeBodyPose(pc, body, RigidTransform([0.0, 0.0, R]))  # pyright: ignore[reportArgumentType, reportCallIssue]  (pydrake stubs want float64 ndarrays)
    sim.AdvanceTo(1.0)
    pen = R - plant.EvalBodyPoseInWorld(pc, body).translation()[2]
    assert pen == pytest.approx(mass * G / law.stiffness, rel=0.01)


def test_rig_side_by_side_drake():
    pytest.importorskip("pydrake")
    rows = {r["engine"]: r for r in compare_rig("soft-clay", engines=("drake",))}
    exp, dk = rows["expected"], rows["drake"]
    assert dk["penetration_m"] == pytest.approx(exp["penetration_m"], rel=0.01)
    assert dk["normal_n"] == pytest.approx(exp["normal_n"], rel=0.01)
    assert dk["slide_speed_m_s"] == pytest.approx(exp["slide_speed_m_s"], rel=0.02)
    # Drake's regularised friction creeps at its own rate (slope mu_dynamic N / v_s, not mu_s N / v_th)
    assert dk["creep_speed_m_s"] > exp["creep_speed_m_s"]


# -- the walk -----------------------------------------------------------------------------------
@pytest.mark.slow
def test_walk_side_by_side_on_soft_clay():
    import warnings

    from aquarom.errors import PhysicalLimitWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PhysicalLimitWarning)
        rows = {r["engine"]: r for r in compare_walk("soft-clay", cycles=1)}
    aq, mj = rows["aquarom"], rows["mujoco-native"]
    assert "status" not in mj
    # both walk forward, carry the robot's weight on the feet, and sink about as deep
    assert aq["speed_m_s"] > 0 and mj["speed_m_s"] > 0
    assert mj["mean_normal_n"] == pytest.approx(aq["mean_normal_n"], rel=0.3)
    assert mj["max_penetration_m"] == pytest.approx(aq["max_penetration_m"], rel=0.5)
    assert 0 < mj["duty_factor"] <= 1


def test_export_contact_cli_json(cli):
    data = cli.json("quadruped", "export-contact", "--engine", "mujoco", "--soil", "soft-clay", "--load", "30")
    feet = {k: v for k, v in data["contact"].items() if k.endswith("_foot")}
    assert sorted(feet) == ["LF_foot", "LH_foot", "RF_foot", "RH_foot"]
    law = SOIL_PRESETS["soft-clay"]
    for c in feet.values():
        assert c["load"] == 30.0 and c["stiffness"] == pytest.approx(law.stiffness)
        assert c["solref"][0] < 0 and c["solref"][1] < 0
        assert c["friction"][0] == pytest.approx(law.mu_kinetic)
    assert data["contact"]["limitations"] == list(MUJOCO_LIMITATIONS)


def test_contacts_sharing_a_body_tighten_the_caps():
    one = mujoco_contact("firm-mud", load=26.5, mass=19.0, dt=1e-3)
    four = mujoco_contact("firm-mud", load=26.5, mass=19.0, dt=1e-3, shared=4)
    assert -four.solref[1] == pytest.approx(-one.solref[1] / 4)
    with pytest.raises(ParameterError, match="shared"):
        mujoco_contact("firm-mud", load=26.5, mass=19.0, shared=0)


@pytest.mark.parametrize(
    ("native_speed", "drake_speed", "status", "named"),
    [
        (0.05, None, "illustrated", None),
        (0.09, None, "differs", "MuJoCo native walks at 0.09"),
        (0.05, 0.058, "illustrated", None),
        (0.05, 0.10, "differs", "Drake walks at 0.1"),
        (0.09, 0.058, "differs", "MuJoCo native walks at 0.09"),
    ],
)
def test_the_native_contact_claim_explains_a_difference(
    tmp_path, monkeypatch, native_speed, drake_speed, status, named
):
    """Within the 31 % band the claim is illustrated; outside it (as the full report's 4-cycle MuJoCo walk
    measured: 0.050 vs 0.068 m/s) it differs with its explanation, never an error. The farthest of the
    exported engines that ran decides (Drake's row is absent where pydrake is not installed)."""
    from aquarom.claims import Context
    from aquarom.quadruped.multibody import contact_export as ce
    from aquarom.quadruped.multibody import reproduce as rep

    walk_row = {"mean_normal_n": 46.0, "peak_normal_n": 150.0, "max_penetration_m": 7e-4, "slip_speed_m_s": 1e-3}
    rows = [
        {"engine": "aquarom", "speed_m_s": 0.06, **walk_row},
        {"engine": "mujoco-native", "speed_m_s": native_speed, **walk_row},
    ]
    if drake_speed is not None:
        rows.append({"engine": "drake", "speed_m_s": drake_speed, "max_closure_error_m": 2e-6, **walk_row})
    monkeypatch.setattr(ce, "compare_walk", lambda *a, **k: rows)
    entry = rep.reproduce.entry_for("quadruped.mb.native_contact")
    claim = entry.func(Context(tmp_path, quick=True))
    assert claim.status == status
    if status == "differs":
        assert "outside the 31 % band" in claim.explanation and named in claim.explanation
    if drake_speed is not None:
        assert "Drake: speed" in claim.explanation
