"""Potential-flow model: geometric-phase properties, the numpy impulse implementation, scaling,
and its consistency with the SC dynamics in the limit of no drag and stiff joints."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aquarom.integrate import Dopri5, ScipyIVP
from aquarom.swimmer import GAITS, TRIDENT, JointTrajectory, SinusoidGait, SwimmerParams, simulate


def test_ellipse_added_masses():
    # circle: added mass = displaced mass in every direction, no rotational added mass
    p = TRIDENT.replace(pf_beta=1.0)
    e = p.pf_ellipse()
    assert e["added_axial"] == pytest.approx(e["added_transverse"])
    assert e["added_transverse"] == pytest.approx(e["mass"])  # neutrally buoyant circle
    assert e["added_rotational"] == pytest.approx(0.0, abs=1e-18)
    # flat-plate limit: pi rho a^2 across, pi rho a^4 / 8 in rotation
    e = TRIDENT.replace(pf_beta=1e-9).pf_ellipse()
    a = e["a"]
    assert e["added_transverse"] == pytest.approx(math.pi * 997 * a * a)
    assert e["added_rotational"] == pytest.approx(math.pi * 997 * a**4 / 8, rel=1e-8)
    assert e["added_axial"] < 1e-12
    # geometry: pivots one link length apart
    assert 2 * (TRIDENT.pf_alpha + TRIDENT.pf_epsilon) * TRIDENT.pf_length_scale == pytest.approx(0.18)


def test_reciprocal_gait_gives_no_net_motion():
    r = simulate(TRIDENT, "rowing", model="pf", strokes=5, solver=Dopri5(rtol=1e-11, atol=1e-14))
    assert np.ptp(r["y"]) > 1e-3  # it does slide back and forth ...
    assert abs(r.metrics["displacement_m"]) < 1e-9 * np.ptp(r["y"])  # ... but returns (to the tolerance)
    assert abs(r.metrics["heading_change_rad"]) < 1e-12
    assert np.max(np.abs(r["x"])) < 1e-12  # ... across its central link only


def test_reversed_stroke_undoes_the_motion():
    f = lambda t: [0.6 * math.sin(2 * math.pi * t), 0.5 * math.sin(2 * math.pi * t + 1.2)]  # noqa: E731
    fwd = JointTrajectory.from_function(f, period=1.0)
    rev = JointTrajectory.from_function(lambda t: f(-t), period=1.0)
    a = simulate(TRIDENT, fwd, model="pf", strokes=1, solver=Dopri5(rtol=1e-11, atol=1e-13))
    b = simulate(TRIDENT, rev, model="pf", strokes=1, solver=Dopri5(rtol=1e-11, atol=1e-13))
    dx, dy, dth = a["x"][-1], a["y"][-1], a["theta"][-1]
    # the reversed loop's holonomy is the inverse group element
    c, s = math.cos(dth), math.sin(dth)
    inv = (-(c * dx + s * dy), -(-s * dx + c * dy), -dth)
    np.testing.assert_allclose([b["x"][-1], b["y"][-1], b["theta"][-1]], inv, atol=1e-8)
    assert math.hypot(dx, dy) > 1e-2


def test_compiled_agrees_with_numpy_impulse_formulation():
    for g in ("sinusoid", "limping-turn", "biased-sinusoid"):
        a = simulate(TRIDENT, g, model="pf", strokes=2, solver=Dopri5(rtol=1e-11, atol=1e-13))
        b = simulate(
            TRIDENT,
            g,
            model="pf",
            strokes=2,
            backend="reference",
            solver=ScipyIVP(method="DOP853", rtol=1e-11, atol=1e-13),
        )
        np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-9)


def test_scaling_laws():
    g = GAITS["sinusoid"]
    a = simulate(TRIDENT, g, model="pf", strokes=2)
    b = simulate(TRIDENT.replace(link_length=0.36, link_width=0.03), g, model="pf", strokes=2)
    assert b.metrics["displacement_m"] == pytest.approx(2 * a.metrics["displacement_m"], rel=1e-6)
    c = simulate(TRIDENT, g.replace(period=0.25), model="pf", strokes=2)
    assert c.metrics["displacement_m"] == pytest.approx(a.metrics["displacement_m"], rel=1e-6)
    assert c.metrics["mean_speed_m_s"] == pytest.approx(4 * a.metrics["mean_speed_m_s"], rel=1e-6)
    # density ratio and water density only matter through mass ratios
    d = simulate(TRIDENT.replace(water_density=500.0), g, model="pf", strokes=2)
    assert d.metrics["displacement_m"] == pytest.approx(a.metrics["displacement_m"], rel=1e-9)
    # swapping the sign of the phase reverses the swimming direction along the body axis
    e = simulate(TRIDENT, g.replace(phase=-g.phase), model="pf", strokes=2)
    assert e.metrics["forward_displacement_m"] == pytest.approx(-a.metrics["forward_displacement_m"], rel=1e-6)
    assert abs(a.metrics["forward_displacement_m"]) > 3 * abs(a.metrics["lateral_displacement_m"])


def test_sc_without_drag_and_with_stiff_joints_tends_to_pf():
    """With no drag the SC model also keeps zero momentum; with the PF ellipses' inertia and joints
    that track the gait closely it must reproduce the PF reconstruction."""
    e = TRIDENT.pf_ellipse()
    m, inertia, L = e["mass"], e["inertia"], TRIDENT.link_length
    k = 400.0
    i_joint = (m + e["added_transverse"]) * (L / 2) ** 2 + inertia + e["added_rotational"]
    sc = SwimmerParams(
        link_mass=m,
        link_inertia_factor=inertia / (m * L * L),
        coefficient_basis="per_link",
        added_mass_axial=e["added_axial"],
        added_mass_transverse=e["added_transverse"],
        added_inertia=e["added_rotational"],
        drag_axial=0.0,
        drag_transverse=0.0,
        stiffness=k,
        damping=2 * math.sqrt(k * i_joint),
        motor_model="none",
    )
    g = SinusoidGait(theta_max=0.5, period=2.0, phase=math.pi / 2)
    pf = simulate(TRIDENT, g, model="pf", strokes=3, solver=Dopri5(rtol=1e-10, atol=1e-12))
    s = simulate(sc, g, model="sc", strokes=3, solver=Dopri5(rtol=1e-10, atol=1e-12))
    err = max(np.max(np.abs(s["x"] - pf["x"])), np.max(np.abs(s["y"] - pf["y"])))
    assert err < 0.02 * np.ptp(pf["x"])
    tracking = np.max(np.abs(s["joint_1"] - s["joint_angle_desired"][:, 0]))
    assert tracking < 0.05  # the residual is the joints' tracking error
