"""The multibody walker in Drake (#15): the same MJCF, ball-constraint loop closures, PD actuators, exported soil.

Skipped where pydrake (the ``contact`` extra) is not installed.
"""

from __future__ import annotations

import json
import subprocess
import sys
import warnings

import pytest

from aquarom.errors import ParameterError, PhysicalLimitWarning
from aquarom.quadruped.multibody import ROBOTS, ServoParams, StepOptions, gait_from_preset
from aquarom.quadruped.multibody.contact_export import (
    build_drake_walker,
    compare_walk,
    drake_contact,
    drake_mjcf,
    stand_in_drake,
    walk_in_drake,
)
from aquarom.quadruped.multibody.mjcf import build_mjcf

pytest.importorskip("pydrake")

#: the ball constraints' closure error bound [m] over a run: SAP holds them as near-rigid compliant
#: constraints; measured 0.7 um standing and 2.2-2.7 um walking at dt = 1 ms on four soils (the MuJoCo
#: model's own connect equalities: 1.0 um on the same walk), so 10 um leaves a factor of about 4 and is
#: still 1e-4 of the 0.15 m links
CLOSURE_BOUND = 1e-5


def test_drake_mjcf_strips_what_the_parser_does_not_read():
    xml = build_mjcf(ROBOTS["paper"], ServoParams(), StepOptions(), gait_from_preset().stance_point())
    out = drake_mjcf(xml)
    for gone in ("<equality>", "<connect", "<actuator>", "gravcomp=", "<site ", "<flag "):
        assert gone in xml and gone not in out
    # the bodies, joints and geoms stay
    assert out.count("<body ") == xml.count("<body ") and out.count("<joint ") == xml.count("<joint ")
    with pytest.raises(ParameterError, match="not the walker"):
        drake_mjcf("<mujoco/>")


def test_drake_walker_refuses_what_it_cannot_carry_over():
    rob, g = ROBOTS["paper"], gait_from_preset()
    with pytest.raises(ParameterError, match="ki"):
        build_drake_walker(rob, ServoParams(ki=1.0), StepOptions(), g, "soft-clay")
    hydro = rob.replace(**{"hydro.drag": True})
    with pytest.raises(ParameterError, match="hydro"):
        build_drake_walker(hydro, ServoParams(), StepOptions(), g, "soft-clay")
    with pytest.raises(ParameterError, match="cycles"):
        walk_in_drake("soft-clay", cycles=0)
    with pytest.raises(ParameterError, match="duration"):
        stand_in_drake("soft-clay", duration=-1.0)


@pytest.mark.parametrize("soil", ["soft-clay", "dense-sand"])
def test_drake_walker_stands_at_w_over_k(soil):
    """Standing 1 s on the exported contact: the net weight is the aquarom model's (gravcomp buoyancy carried
    over as applied forces), the feet carry it, and the mean penetration is W/(4K), K the pair's stiffness that
    Drake forms in series from the two geometries' 2K. Tolerance 2 %: the trunk's rocking mode is still settling
    after 1 s (measured 0.25 % on soft clay, 0.1 % on dense sand)."""
    rob = ROBOTS["paper"]
    r = stand_in_drake(soil, duration=1.0)
    assert r["net_weight_n"] == pytest.approx(rob.underwater_weight(), rel=1e-9)
    dc = drake_contact(soil, load=rob.underwater_weight() / 4)
    k1 = k2 = dc.geometry_properties()["point_contact_stiffness"]
    k_pair = k1 * k2 / (k1 + k2)
    assert k_pair == pytest.approx(r["stiffness_n_m"], rel=1e-12)
    expected = r["net_weight_n"] / (4 * k_pair)
    assert r["expected_penetration_m"] == pytest.approx(expected, rel=1e-12)
    assert float(r["penetration_m"].mean()) == pytest.approx(expected, rel=0.02)
    assert float(r["normal_n"].sum()) == pytest.approx(r["net_weight_n"], rel=0.02)
    assert (r["penetration_m"] > 0).all()
    assert r["max_closure_error_m"] < CLOSURE_BOUND


def test_drake_walk_moves_forward_like_aquarom_with_closed_loops():
    """One cycle of walk_demo on soft clay (after the stand and the ramp): Drake's walker moves forward, the same
    direction as aquarom's, within the model's own 31 % speed band (measured +8 %), carries the weight on its
    feet, and its ball constraints hold the five-bar loops closed."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PhysicalLimitWarning)
        rows = {r["engine"]: r for r in compare_walk("soft-clay", cycles=1, engines=("aquarom", "drake"))}
    aq, dk = rows["aquarom"], rows["drake"]
    assert "status" not in dk and "mujoco-native" not in rows
    assert aq["speed_m_s"] > 0 and dk["speed_m_s"] > 0
    assert dk["speed_m_s"] == pytest.approx(aq["speed_m_s"], rel=0.31)
    assert dk["mean_normal_n"] == pytest.approx(aq["mean_normal_n"], rel=0.3)
    assert dk["max_penetration_m"] == pytest.approx(aq["max_penetration_m"], rel=0.5)
    assert 0 < dk["duty_factor"] < 1
    assert dk["max_closure_error_m"] < CLOSURE_BOUND
    assert any("mu_dynamic" in n for n in dk["notes"])


def test_compare_walk_refuses_an_unknown_engine():
    with pytest.raises(ParameterError, match="engines"):
        compare_walk("soft-clay", cycles=1, engines=("aquarom", "bullet"))


def _cli(*args: str, cwd=None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "aquarom.cli", "quadruped", "export-contact", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
    )


@pytest.mark.parametrize(("args", "word"), [(["--cycles", "0"], "--cycles"), (["--dt", "0.5"], "dt")])
def test_compare_walk_cli_bad_input(tmp_path, args, word):
    r = _cli("--compare-walk", *args, "--out", "x.json", cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and word in lines[0]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_compare_walk_cli_prints_the_three_laws(tmp_path):
    out = tmp_path / "soil.sdf"
    r = _cli("--engine", "drake", "--compare-walk", "--cycles", "1", "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    rows = {row["engine"]: row for row in doc["walk"]}
    assert sorted(rows) == ["aquarom", "drake", "mujoco-native"]
    assert all(row["speed_m_s"] > 0 for row in rows.values())
    assert rows["drake"]["max_closure_error_m"] < CLOSURE_BOUND
    assert "<drake:point_contact_stiffness>" in out.read_text()
    assert "WARNING" not in r.stderr
    # the table form
    t = _cli("--compare-walk", "--cycles", "1")
    assert t.returncode == 0, t.stderr
    head = t.stdout.splitlines()[0].split()
    assert head[:2] == ["engine", "speed_m_s"] and "max_closure_error_m" in head
    assert [line.split()[0] for line in t.stdout.splitlines()[1:4]] == ["aquarom", "mujoco-native", "drake"]
