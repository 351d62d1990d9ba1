"""Invariants and analytic checks of the multibody simulation."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

pytest.importorskip("mujoco")

from aquarom.quadruped.fivebar import joint_torques
from aquarom.quadruped.multibody import LEG_NAMES, RobotParams, ServoParams, StepOptions, simulate
from aquarom.quadruped.soil import SOIL_PRESETS, SoilParams


def _settled(r, t0=4.0):
    return r.t >= t0


@pytest.mark.parametrize("soil", ["firm_mud", "soft_clay"])
def test_standing_normal_forces_carry_underwater_weight(standing_runs, soil):
    r = standing_runs[soil]
    w = _settled(r)
    W = RobotParams().underwater_weight()
    assert r.info["underwater_weight"] == pytest.approx(W)
    np.testing.assert_allclose(r["total_normal"][w], W, rtol=1e-4)
    # in air the robot would need 188.7 N: buoyancy is really there
    assert W < 0.6 * RobotParams().weight()


def test_standing_static_penetration_soft_clay(standing_runs):
    """Each foot sinks to its static penetration N_i / k of the linear law."""
    r = standing_runs["soft_clay"]
    k = SOIL_PRESETS["soft_clay"].stiffness
    w = _settled(r)
    pen = r.foot_array("penetration")[w]
    nrm = r.foot_array("normal")[w]
    np.testing.assert_allclose(pen, nrm / k, rtol=1e-4)
    assert np.all(pen < 0.0155)


def test_standing_creep_rate_paper_soil(standing_runs):
    """On the paper's firm mud (k = 0.62 N/m, c = 1.166e7 N s/m) each foot creeps at (N_i - k x_i) / c."""
    r = standing_runs["firm_mud"]
    soil = SOIL_PRESETS["firm_mud"]
    w = _settled(r)
    t = r.t[w]
    for L in LEG_NAMES:
        pen = r[f"{L}_penetration"][w]
        rate = np.polyfit(t, pen, 1)[0]
        n = r[f"{L}_normal"][w].mean()
        assert rate == pytest.approx((n - soil.stiffness * pen.mean()) / soil.damping, rel=2e-3)
    # static equilibrium would be tens of metres deep: the damper alone holds the robot up
    assert RobotParams().underwater_weight() / 4 / soil.stiffness > 10.0


def test_quasi_static_torques_equal_jacobian_transpose(still_gait):
    """Held still, each leg's servo torques equal tau = J^T F (F: the force the foot applies to the soil)."""
    # neutrally buoyant legs: their own weight puts no torque on the joints
    robot = RobotParams(link_density=1025.0, foot_density=1025.0)
    r = simulate(
        robot,
        still_gait,
        soil="soft_clay",
        duration=0.5,
        solver=StepOptions(dt=1e-3, log_dt=0.01, settle_time=4.0),
        ramp_time=0.0,
    )
    r.raise_for_status()
    k = -1
    q = r.joint_array("angle")[k].reshape(4, 2)
    tau = r.joint_array("torque")[k].reshape(4, 2)
    for i, L in enumerate(LEG_NAMES):
        # force on the foot (world x, z) -> force the foot applies: minus that, in leg-plane (x, y-up) coordinates
        f_on_foot = np.array([r[f"{L}_friction_x"][k], r[f"{L}_normal"][k]])
        expect = joint_torques(robot.leg, q[i], -f_on_foot)
        np.testing.assert_allclose(tau[i], expect, rtol=2e-3, atol=2e-3)
        assert np.max(np.abs(expect)) > 1.0  # a real load, not a trivially small one


def test_momentum_conserved_without_friction(walk_gait):
    """Friction off, drag off: no horizontal external force acts, so the robot's horizontal momentum is
    conserved up to the first-order integrator's O(dt) error (halving dt halves the drift)."""
    soil = SoilParams(stiffness=2e5, damping=80.0, mu_static=0.0, mu_kinetic=0.0, name="frictionless")
    drift = {}
    for dt in (1e-3, 5e-4):
        r = simulate("paper", walk_gait, soil=soil, duration=2.0, solver=StepOptions(dt=dt, log_dt=0.01))
        r.raise_for_status()
        drift[dt] = max(np.max(np.abs(r["momentum_x"])), np.max(np.abs(r["momentum_y"])))
    # scale: the legs' own momentum while they swing (1.4 kg of legs at ~0.3 m/s)
    scale = RobotParams().legs_mass() * 0.3
    assert drift[1e-3] < 1e-3 * scale
    assert 1.5 < drift[1e-3] / drift[5e-4] < 3.0
    # the feet do slide: without friction the robot cannot walk
    assert abs(r["x"][-1] - r["x"][0]) < 0.02


def test_momentum_changes_with_friction(walking_run):
    """Sanity for the check above: with friction the horizontal momentum does change."""
    assert np.max(np.abs(walking_run["momentum_x"])) > 0.05


def test_loop_closure_error_bounds(walk_gait, standing_runs):
    """Closure error (the two halves of E): < 1e-6 m standing, < 1e-4 m walking for dt = 0.5 to 2 ms."""
    assert standing_runs["soft_clay"].max_closure_error() < 1e-6
    errs = []
    for dt in (5e-4, 1e-3, 2e-3):
        r = simulate(
            "paper", walk_gait, soil="firm_mud", duration=2.5, solver=StepOptions(dt=dt, log_dt=max(dt, 0.005))
        )
        r.raise_for_status()
        errs.append(r.max_closure_error())
    assert max(errs) < 1e-4
    # the soft constraint's error shrinks with the step (its time constant is 2 dt)
    assert errs[0] < errs[2]


def test_implicit_matches_explicit_at_small_step(still_gait):
    """The implicit soil/servo solve at 1 ms agrees with the explicit law at a step inside its stability limit."""
    soil = SoilParams(
        stiffness=2e4, damping=30.0, mu_static=0.05, mu_kinetic=0.03, velocity_threshold=0.01, name="soft"
    )
    opts_e = StepOptions(dt=2e-5, contact="explicit", log_dt=0.01, settle_time=0.0)
    opts_i = StepOptions(dt=1e-3, log_dt=0.01, settle_time=0.0)
    re = simulate("paper", still_gait, soil=soil, duration=0.6, solver=opts_e, ramp_time=0.0)
    ri = simulate("paper", still_gait, soil=soil, duration=0.6, solver=opts_i, ramp_time=0.0)
    re.raise_for_status()
    ri.raise_for_status()
    # the drop onto the soil: trunk height and penetration histories agree to a small fraction of the sink
    sink = re["z"][0] - re["z"].min()
    assert sink > 1e-3
    np.testing.assert_allclose(ri["z"], re["z"], atol=0.05 * sink)
    np.testing.assert_allclose(ri["LF_penetration"], re["LF_penetration"], atol=0.05 * sink)


def _quat_to_mat(q):
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_drag_changes_momentum_by_its_impulse(walk_gait):
    """Fossen drag on, friction off: dP/dt of the whole robot is the drag force on the trunk (its impulse)."""
    from aquarom.quadruped.multibody import DragParams

    soil = SoilParams(stiffness=2e5, damping=80.0, mu_static=0.0, mu_kinetic=0.0, name="frictionless")
    drag = DragParams(enabled=True, lin=(20.0, 20.0, 20.0), quad=(200.0, 200.0, 200.0))
    r = simulate("paper", walk_gait, soil=soil, duration=1.5, drag=drag, solver=StepOptions(dt=1e-3, log_dt=1e-3))
    r.raise_for_status()
    lin, quad = np.array(drag.lin), np.array(drag.quad)
    f = np.zeros((r.t.size, 3))
    for k in range(r.t.size):
        R = _quat_to_mat(r.states[k, 3:7])
        vb = R.T @ r.states[k, 7:10]
        f[k] = R @ (-(lin + quad * np.abs(vb)) * vb)
    # semi-implicit Euler: P_{k+1} = P_k + h F(state_k)
    impulse = np.concatenate([[0.0], np.cumsum(f[:-1, 0]) * 1e-3])
    dP = r["momentum_x"] - r["momentum_x"][0]
    assert np.max(np.abs(dP)) > 1e-3  # the drag did act
    # equal up to the integrator's O(dt) momentum error (see the conservation test)
    np.testing.assert_allclose(dP, impulse, atol=2e-2 * np.max(np.abs(dP)))


@pytest.mark.filterwarnings("ignore::aquarom.errors.AquaromWarning")
def test_explicit_step_rule_separates_stable_from_chattering(walk_gait):
    """Explicit stick-slip friction: below the derived limit the run is smooth, well above it it chatters."""
    from aquarom.quadruped.multibody import build_model, check_step

    soil = SoilParams(stiffness=2e4, damping=30.0, mu_static=0.1, mu_kinetic=0.08, velocity_threshold=0.01, name="soft")
    robot = RobotParams()
    h = build_model(robot, ServoParams(), StepOptions(), walk_gait.stance_point())
    lim = check_step(h, robot, soil, StepOptions(dt=1e-6, contact="explicit"))
    assert lim["binding"] == "stick_friction"
    dt_lim = lim["limits_s"]["stick_friction"]
    # the rule is the damper formula 2 m v_th / (mu_s N) with N half the underwater weight
    m_t = lim["masses"]["foot_tangential"]
    assert dt_lim == pytest.approx(2 * m_t * 0.01 / (0.1 * robot.underwater_weight() / 2))

    def chatter(dt):
        r = simulate(
            "paper",
            walk_gait,
            soil=soil,
            duration=0.6,
            solver=StepOptions(dt=dt, contact="explicit", log_dt=dt, settle_time=0.3, check_step=False),
        )
        if not r.ok:
            return 1.0
        fx = r.foot_array("contact")
        f = np.stack([r[f"{L}_friction_x"] for L in LEG_NAMES], axis=1)
        both = (fx[1:] > 0) & (fx[:-1] > 0) & (np.abs(f[1:]) > 0.05) & (np.abs(f[:-1]) > 0.05)
        flips = np.sign(f[1:]) != np.sign(f[:-1])
        return float(np.sum(flips & both) / max(np.sum(both), 1))

    assert chatter(0.4 * dt_lim) < 0.01
    assert chatter(1.0 * dt_lim) < 0.01  # the limit is conservative (N = half the weight)
    assert chatter(4.0 * dt_lim) > 0.3


def test_step_accuracy_band(walk_gait):
    """Over the measured band (0.5 to 2 ms) the walking speed and the peak joint speed agree within the
    stated figures (DT_ACCURACY); above it the step warns with the figure, above the resolution limit
    simulate refuses, and no StepOptions goes above DT_LIMIT."""
    import warnings

    from aquarom.errors import AquaromWarning, ParameterError
    from aquarom.quadruped.multibody import DT_ACCURACY, DT_ACCURATE, DT_LIMIT, DT_VALIDATED

    speed, peak = {}, {}
    for dt in (DT_VALIDATED[0], 1e-3, DT_VALIDATED[1]):
        with warnings.catch_warnings():
            warnings.filterwarnings("error", message=".*accuracy band")  # inside the band: no accuracy warning
            r = simulate("paper", walk_gait, soil="soft-clay", cycles=2, solver=StepOptions(dt=dt, log_dt=0.005))
        r.raise_for_status()
        speed[dt], peak[dt] = r.walking_speed(), r.envelope().design_speed
    assert speed[1e-3] > 0.01  # it walks: the comparison is not between zeros
    band = DT_ACCURACY["band"]
    for dt in speed:
        assert speed[dt] == pytest.approx(speed[1e-3], rel=max(0.10, band["speed_pct"] / 100))
        assert peak[dt] == pytest.approx(peak[1e-3], rel=max(0.10, band["peak_joint_speed_pct"] / 100))
    with pytest.warns(AquaromWarning, match=r"above the accuracy band.*up to \d+%"):
        r = simulate("paper", walk_gait, soil="soft-clay", duration=0.1, solver=StepOptions(dt=1.5 * DT_ACCURATE))
    assert r.ok
    with pytest.raises(ParameterError, match=r"dt = 0.005 s is too large for this model: at most 0.00\d+ s.*pi sqrt"):
        simulate("paper", walk_gait, soil="soft-clay", duration=0.1, solver=StepOptions(dt=5e-3))
    with pytest.raises(ParameterError, match="dt"):
        StepOptions(dt=1.5 * DT_LIMIT, contact="explicit")
    assert StepOptions(dt=1.5 * DT_ACCURATE, contact="explicit", check_step=False).dt == 1.5 * DT_ACCURATE


def test_resolution_limit_is_half_the_fastest_natural_period(walk_gait):
    """The hard step limit is pi sqrt(m/k) of the servo mode or the soil spring, whichever is faster:
    the servo on the paper's robot (firm mud's k = 0.62 N/m is far slower), the spring on dense sand."""
    import math

    r = simulate("paper", walk_gait, soil="firm-mud", duration=0.05)
    lim = r.info["step_limits"]
    inertia = lim["masses"]["joint"]
    assert lim["resolution_element"] == "servo"
    assert lim["resolution_dt"] == pytest.approx(math.pi * math.sqrt(inertia / 2000.0), rel=1e-9)
    dense = simulate("paper", walk_gait, soil="dense-sand", duration=0.05).info["step_limits"]
    assert dense["resolution_element"] == "soil_spring"
    assert 1e-3 < dense["resolution_dt"] < lim["resolution_dt"]  # the default 1 ms still runs on dense sand


@pytest.mark.parametrize(
    "soil, solver, kw",
    [
        ("soft_clay", StepOptions(dt=1e-3, log_dt=0.005, settle_time=0.05), {}),
        # drag and a torque limit low enough to saturate: the kernels' other branches
        ("soft_clay", StepOptions(dt=1e-3, log_dt=0.005, settle_time=0.05), {"servo": ServoParams(torque_limit=3.0)}),
        ("firm_mud", StepOptions(dt=1e-3, log_dt=0.005, settle_time=0.05), {"drag": "on"}),
        (
            SoilParams(
                stiffness=2e4, damping=30.0, mu_static=0.05, mu_kinetic=0.03, velocity_threshold=0.01, name="soft"
            ),
            StepOptions(dt=2e-5, contact="explicit", log_dt=2e-4, settle_time=0.0),
            {},
        ),
    ],
    ids=["implicit", "saturated", "drag", "explicit"],
)
def test_reference_backend_agrees_with_compiled(walk_gait, soil, solver, kw: dict[str, Any]):
    """The plain-Python kernels (backend="reference") and the numba ones give the same run (no fastmath)."""
    from aquarom.quadruped.multibody import DragParams

    kw = dict(kw)
    if kw.get("drag") == "on":
        kw["drag"] = DragParams(enabled=True, lin=(20.0, 20.0, 20.0), quad=(200.0, 200.0, 200.0))
    duration = 0.15 if solver.contact == "implicit" else 0.004
    runs = {
        b: simulate("paper", walk_gait, soil=soil, duration=duration, solver=solver, backend=b, ramp_time=0.05, **kw)
        for b in ("compiled", "reference")
    }
    c, r = runs["compiled"], runs["reference"]
    assert c.ok and r.ok, (c.message, r.message)
    assert r.info["backend"] == "reference" and c.info["backend"] == "compiled"
    assert np.max(c["total_normal"]) > 10.0  # the soil carries the robot: a real load
    assert np.max(np.abs(c.joint_array("torque"))) > (1.0 if solver.contact == "implicit" else 0.01)
    if "servo" in kw:
        assert np.max(np.abs(c.joint_array("torque"))) == pytest.approx(3.0)  # saturated
    np.testing.assert_allclose(r.states, c.states, rtol=1e-10, atol=1e-12)
    for k in c.outputs:
        np.testing.assert_allclose(r[k], c[k], rtol=1e-10, atol=1e-9, err_msg=k)
