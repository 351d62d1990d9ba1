"""Seabed variety: slopes, height maps and soil patches under the multibody quadruped (#15)."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

pytest.importorskip("mujoco")

from aquarom.errors import ParameterError
from aquarom.quadruped.multibody import LEG_NAMES, RobotParams, StepOptions, simulate
from aquarom.quadruped.multibody import sim as sim_mod
from aquarom.quadruped.multibody.terrain import HeightMap, Patch, Slope, Terrain, load_terrain
from aquarom.quadruped.soil import SOIL_PRESETS

W = RobotParams().underwater_weight()
STAND = StepOptions(dt=1e-3, log_dt=0.01, settle_time=4.0)


def _stand(gait, soil, terrain, duration=1.0, solver=STAND, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the bearing-limit warning of the stiff soils
        r = simulate("paper", gait, soil=soil, duration=duration, solver=solver, ramp_time=0.0, terrain=terrain, **kw)
    r.raise_for_status()
    return r


def _local(r, name):
    """``(n, 4)`` of a per-foot output."""
    return np.stack([r[f"{L}_{name}"] for L in LEG_NAMES], axis=1)


def _world_resultant(r, slope):
    """Sum of the foot forces in world axes, ``(n, 3)``, from the logged local components on a plane."""
    z, n = Terrain(slope).height_normal(0.0, 0.0)
    n = n.ravel()
    t1 = np.array([1.0, 0.0, 0.0]) - n[0] * n
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    ft1, ft2, fn = (_local(r, k).sum(axis=1) for k in ("friction_x", "friction_y", "normal"))
    return ft1[:, None] * t1 + ft2[:, None] * t2 + fn[:, None] * n


@pytest.fixture(scope="module")
def slope_runs(still_gait):
    a = math.radians(10.0)
    return {d: _stand(still_gait, "dense_sand", Terrain(Slope(a, d))) for d in (0.0, math.pi / 2, -math.pi / 2)}


def test_flat_terrain_is_bit_identical(still_gait):
    """Terrain(), a zero slope and no terrain run the same code: the same numbers, bit for bit."""
    opts = StepOptions(dt=1e-3, log_dt=0.01, settle_time=0.3)
    base = _stand(still_gait, "soft_clay", None, duration=0.2, solver=opts)
    for ter in (Terrain(), Terrain(Slope(0.0, 1.0))):
        r = _stand(still_gait, "soft_clay", ter, duration=0.2, solver=opts)
        np.testing.assert_array_equal(r.states, base.states)
        for k, v in base.outputs.items():
            np.testing.assert_array_equal(r.outputs[k], v, err_msg=k)
        assert "terrain" not in r.info


@pytest.mark.parametrize("direction", [0.0, math.pi / 2])
def test_slope_standing_forces_balance_the_weight(slope_runs, direction):
    """On a 10 deg slope, sticking: normal = W cos a, friction = W sin a, the resultant vertical and = W."""
    a = math.radians(10.0)
    r = slope_runs[direction]
    w = r.t >= 4.0
    fn = _local(r, "normal")[w].sum(axis=1).mean()
    ft = np.hypot(_local(r, "friction_x")[w].sum(axis=1).mean(), _local(r, "friction_y")[w].sum(axis=1).mean())
    assert fn == pytest.approx(W * math.cos(a), rel=5e-3)
    assert ft == pytest.approx(W * math.sin(a), rel=3e-2)
    F = _world_resultant(r, Slope(a, direction))[w].mean(axis=0)
    assert F[2] == pytest.approx(W, rel=5e-3)
    assert np.hypot(F[0], F[1]) < 0.01 * W
    assert _local(r, "stick")[w].all()  # every foot sticks: tan(10 deg) < mu_s of dense sand
    assert r.info["terrain"]["surface"]["angle"] == pytest.approx(a)


def test_lateral_slopes_mirror(slope_runs):
    """Slopes rising to +y and to -y: the left-right mirror image (y, friction_y, left/right feet swapped)."""
    p, m = slope_runs[math.pi / 2], slope_runs[-math.pi / 2]
    np.testing.assert_allclose(p["y"], -m["y"], atol=1e-9)
    np.testing.assert_allclose(p["x"], m["x"], atol=1e-9)
    for left, right in (("LF", "RF"), ("LH", "RH")):
        np.testing.assert_allclose(p[f"{left}_normal"], m[f"{right}_normal"], rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(p[f"{left}_friction_y"], -m[f"{right}_friction_y"], rtol=1e-6, atol=1e-6)
    assert np.ptp(p["y"]) > 1e-5  # a real lateral response, not a trivially zero one


def test_slides_beyond_the_friction_angle(still_gait):
    """tan(30 deg) > mu_s of soft clay: it slides at (W/m)(sin a - mu_k cos a), friction = mu_k N."""
    soil = SOIL_PRESETS["soft_clay"]
    a = math.radians(30.0)
    assert math.tan(a) > soil.mu_static
    opts = StepOptions(dt=1e-3, log_dt=0.01, settle_time=0.5)
    r = _stand(still_gait, "soft_clay", Terrain(Slope(a)), duration=1.0, solver=opts)
    w = r.t >= 0.7
    v_along = -(r["vx"] * math.cos(a) + r["vz"] * math.sin(a))  # down the slope (-x and -z)
    acc = np.polyfit(r.t[w], v_along[w], 1)[0]
    m = RobotParams().total_mass
    assert acc == pytest.approx(W / m * (math.sin(a) - soil.mu_kinetic * math.cos(a)), rel=0.05)
    fn = _local(r, "normal")[w].sum(axis=1)
    ft = -_local(r, "friction_x")[w].sum(axis=1)  # friction acts uphill (+t1)
    np.testing.assert_allclose(-ft, soil.mu_kinetic * fn, rtol=0.02)
    # 15 deg is inside the friction cone (tan 15 deg < mu_s): it holds
    s = _stand(still_gait, "soft_clay", Terrain(Slope(math.radians(15.0))), duration=1.0, solver=opts)
    assert abs(s["x"][-1] - s["x"][len(s.t) // 2]) < 5e-3
    assert abs(r["x"][-1] - r["x"][len(r.t) // 2]) > 0.2


def test_patch_boundary_each_foot_follows_its_soil(still_gait):
    """Front feet on soft clay (x >= 0), hind feet on dense sand: each foot sinks N_i / k of its own soil."""
    ter = Terrain(patches=(Patch("soft_clay", x_min=0.0),))
    r = _stand(still_gait, "dense_sand", ter)
    w = r.t >= 4.0
    x = _local(r, "foot_x")[w][0]
    assert (x[:2] > 0).all() and (x[2:] < 0).all()  # LF, RF in front of the boundary, LH, RH behind
    pen, nrm = _local(r, "penetration")[w], _local(r, "normal")[w]
    k = np.array([SOIL_PRESETS[s].stiffness for s in ("soft_clay", "soft_clay", "dense_sand", "dense_sand")])
    np.testing.assert_allclose(pen, nrm / k, rtol=1e-3)
    assert pen[:, :2].min() > 5 * pen[:, 2:].max()  # the soft side really is softer
    np.testing.assert_allclose(nrm.sum(axis=1), W, rtol=1e-3)


def test_whole_patch_static_penetration_is_w_over_k(still_gait):
    """A patch covering the floor replaces the run's soil: sum_i k x_i = W with k of the patch's soil."""
    r = _stand(still_gait, "dense_sand", Terrain(patches=(Patch("soft_clay"),)))
    w = r.t >= 4.0
    k = SOIL_PRESETS["soft_clay"].stiffness
    assert (_local(r, "penetration")[w] * k).sum(axis=1).mean() == pytest.approx(W, rel=1e-3)


def test_height_map_sampled_from_a_plane_is_the_slope(still_gait):
    a, d = math.radians(8.0), 0.3
    slope = Slope(a, d)
    sx, sy = slope.gradient()
    grid = np.linspace(-3.0, 3.0, 25)
    hm = HeightMap.from_function(grid, np.linspace(-2.0, 2.0, 17), lambda X, Y: sx * X + sy * Y)
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-2.9, 2.9, 50), rng.uniform(-1.9, 1.9, 50)
    z1, n1 = Terrain(slope).height_normal(x, y)
    z2, n2 = Terrain(hm).height_normal(x, y)
    np.testing.assert_allclose(z2, z1, atol=1e-12)
    np.testing.assert_allclose(n2, n1, atol=1e-12)
    opts = StepOptions(dt=1e-3, log_dt=0.01, settle_time=0.3)
    r1 = _stand(still_gait, "soft_clay", Terrain(slope), duration=0.3, solver=opts)
    r2 = _stand(still_gait, "soft_clay", Terrain(hm), duration=0.3, solver=opts)
    np.testing.assert_allclose(r2.states, r1.states, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(_local(r2, "normal"), _local(r1, "normal"), rtol=1e-5, atol=1e-5)


def test_python_loop_fused_loop_and_reference_agree_on_terrain(still_gait, monkeypatch):
    """On a slope with a patch: the fused and the per-step loop bit for bit; the interpreted kernels to rounding."""
    ter = Terrain(Slope(math.radians(12.0), 0.4), (Patch("soft_clay", x_min=0.0),))
    opts = StepOptions(dt=1e-3, log_dt=0.01, settle_time=0.1)
    fused = _stand(still_gait, "dense_sand", ter, duration=0.1, solver=opts)
    assert fused.info["loop"] == "fused"
    monkeypatch.setattr(sim_mod, "DEFAULT_LOOP", "python")
    py = _stand(still_gait, "dense_sand", ter, duration=0.1, solver=opts)
    assert py.info["loop"] == "python"
    np.testing.assert_array_equal(py.states, fused.states)
    ref = _stand(still_gait, "dense_sand", ter, duration=0.05, solver=opts, backend="reference")
    n = len(ref.t)
    np.testing.assert_allclose(ref.states, fused.states[:n], rtol=1e-9, atol=1e-12)


def test_explicit_contact_on_a_slope_matches_implicit(still_gait):
    """The explicit law (at the step's start, local frame) and the implicit one converge to the same motion."""
    ter = Terrain(Slope(math.radians(10.0), 0.5))
    out = {}
    for contact in ("explicit", "implicit"):
        opts = StepOptions(dt=5e-6, log_dt=1e-3, settle_time=0.0, contact=contact)
        out[contact] = _stand(still_gait, "soft_clay", ter, duration=0.02, solver=opts)
    e, i = out["explicit"], out["implicit"]
    assert np.ptp(i["z"]) > 1e-5  # it moves: the feet are loaded from the start
    np.testing.assert_allclose(e.states[:, :3], i.states[:, :3], atol=2e-6)
    np.testing.assert_allclose(_local(e, "normal")[-5:], _local(i, "normal")[-5:], rtol=2e-2, atol=0.2)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: Slope(float("nan")), "slope angle"),
        (lambda: Slope(math.radians(61.0)), "slope angle"),
        (lambda: Slope(0.1, float("inf")), "slope direction"),
        (lambda: HeightMap((0.0, 2.0, 1.0), (0.0, 1.0), ((0, 0), (0, 0), (0, 0))), "monotone"),
        (lambda: HeightMap((0.0, 1.0), (0.0, 1.0), ((0.0, 0.0),)), "shape"),
        (lambda: HeightMap((0.0, 1.0), (0.0, 1.0), ((0.0, 0.0), (5.0, 5.0))), "60 deg"),
        (lambda: Patch("lava"), "unknown soil"),
        (lambda: Patch("soft_clay", x_min=1.0, x_max=0.0), "x_min"),
        (lambda: Terrain(surface="steep"), "surface"),  # type: ignore[arg-type]
    ],
)
def test_bad_terrain_is_refused(make, match):
    with pytest.raises(ParameterError, match=match):
        make()


def test_simulate_refuses_a_non_terrain(still_gait):
    with pytest.raises(ParameterError, match="terrain"):
        simulate("paper", still_gait, duration=0.1, terrain="slope")  # type: ignore[arg-type]


def test_terrain_json_round_trip(tmp_path):
    ter = Terrain(Slope(0.2, 0.1), (Patch("silt", x_min=0.5, y_max=1.0),))
    p = tmp_path / "t.json"
    p.write_text(json.dumps(ter.to_dict()))
    back = load_terrain(p)
    assert back.surface == ter.surface
    assert back.patches[0].law == ter.patches[0].law and back.patches[0].x_min == 0.5
    p.write_text(json.dumps({"surface": {"type": "slope", "angle_deg": 15}}))
    assert load_terrain(p).surface.angle == pytest.approx(math.radians(15))  # type: ignore[union-attr]


def test_mjcf_ground_follows_the_terrain(still_gait):
    from aquarom.quadruped.multibody import ServoParams, build_mjcf, build_model

    robot, servo, opts = RobotParams(), ServoParams(), StepOptions()
    stance = still_gait.stance_point()
    flat = build_mjcf(robot, servo, opts, stance)
    assert flat == build_mjcf(robot, servo, opts, stance, terrain=Terrain())
    tilted = build_mjcf(robot, servo, opts, stance, terrain=Terrain(Slope(math.radians(20.0))))
    assert 'zaxis="' in tilted
    hm = HeightMap.from_function(np.linspace(-1, 1, 5), np.linspace(-1, 1, 4), lambda X, Y: 0.1 * X)
    h = build_model(robot, servo, opts, stance, terrain=Terrain(hm))
    assert h.model.nhfield == 1
    assert h.model.hfield_size[0][2] == pytest.approx(0.2)


@pytest.mark.parametrize(
    "args, match",
    [
        (["--slope-deg", "70"], "--slope-deg"),
        (["--slope-deg", "nan"], "--slope-deg"),
        (["--slope-deg", "5", "--terrain", "t.json"], "choose one"),
        (["--terrain", "missing.json"], "terrain file"),
    ],
)
def test_cli_bad_terrain(cli, args, match):
    code, out, err = cli("quadruped", "simulate", "--soil", "soft-clay", *args)
    assert code == 2
    assert match in err and "Traceback" not in err


def test_cli_terrain_file_bad_soil(cli, tmp_path):
    p = tmp_path / "t.json"
    p.write_text(json.dumps({"patches": [{"soil": "lava", "x_min": 0}]}))
    code, out, err = cli("quadruped", "simulate", "--terrain", str(p))
    assert code == 2 and "unknown soil" in err and "Traceback" not in err


def test_stepper_and_env_stand_on_a_slope():
    """The step-by-step API and SeabedQuadruped-v0 take the terrain: local normal forces carry W cos a."""
    from aquarom.quadruped.multibody import Stepper

    a = math.radians(10.0)
    ter = Terrain(Slope(a))
    st = Stepper("paper", "dense_sand", terrain=ter)
    st.reset(settle_time=2.0)
    o = st.observation()
    assert o[27:31].sum() == pytest.approx(W * math.cos(a), rel=3e-2)
    assert np.all(o[31:35] > 0)
    with pytest.raises(ParameterError, match="terrain"):
        Stepper("paper", "dense_sand", terrain="steep")
    gymnasium = pytest.importorskip("gymnasium")
    import aquarom.envs  # noqa: F401  (registers the environments)

    env = gymnasium.make("aquarom/SeabedQuadruped-v0", soil="dense_sand", terrain=ter)
    obs, _ = env.reset(seed=0)
    assert obs[27:31].sum() > 0.5 * W * math.cos(a)
    env.close()


def test_a_patch_soil_limits_the_explicit_step(still_gait):
    """The explicit step limit is checked on every patch's soil, not only the run's."""
    opts = StepOptions(dt=5e-6, log_dt=1e-3, settle_time=0.0, contact="explicit")
    ok = simulate("paper", still_gait, soil="soft_clay", duration=0.002, solver=opts, ramp_time=0.0)
    assert ok.ok
    ter = Terrain(patches=(Patch("dense_sand", x_min=0.0),))
    r = simulate("paper", still_gait, soil="soft_clay", duration=0.002, solver=opts, ramp_time=0.0, terrain=ter)
    assert not r.ok and r.reason.label == "step_too_large" and "dense_sand" in r.message


def test_cli_walks_on_a_slope_and_a_terrain_file(cli, tmp_path):
    xml = tmp_path / "m.xml"
    args = ("quadruped", "simulate", "--soil", "soft-clay", "--duration", "3.2")
    out = cli.json(*args, "--slope-deg", "5", "--save-xml", str(xml))
    assert out["terrain"]["surface"]["angle"] == pytest.approx(math.radians(5.0))
    assert out["summary"]["max_penetration_m"] > 0
    assert 'zaxis="' in xml.read_text()
    p = tmp_path / "floor.json"
    p.write_text(json.dumps({"patches": [{"soil": "dense-sand", "x_max": 0.0}]}))
    out = cli.json(*args, "--terrain", str(p))
    assert out["terrain"]["patches"][0]["soil"]["name"] == "dense_sand"
