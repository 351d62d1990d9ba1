"""The SC comparison variants: strip-theory drag, the paper's printed added-mass force, and
the added mass referred to the outer links' inner joints.

Analytic strip integrals, the compiled kernels against the independent numpy Newton-Euler,
the energy balance (exact for Kirchhoff and strip drag, broken by the paper form by exactly
its documented defect), impulse conservation, and the isotropic limit where the two forms
coincide.
"""

from __future__ import annotations

import numpy as np
import pytest

from aquarom.errors import ParameterError
from aquarom.integrate import Dopri5, ScipyIVP
from aquarom.swimmer import TRIDENT, BuehlerGait, SinusoidGait, simulate
from aquarom.swimmer.kernels import common as compiled
from aquarom.swimmer.kernels.layout import N_PARAMS, PARAM, pack_params
from aquarom.swimmer.reference import impulse, kinetic_energy, paper_form_power, strip_drag

TIGHT = dict(solver=Dopri5(rtol=1e-10, atol=1e-12, max_steps=2_000_000))
L = TRIDENT.link_length


def _q_qd(r):
    n = r.params.n_links + 2
    return r.states[:, :n], r.states[:, n : 2 * n]


def _trapz(y, t):
    return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))])


# ------------------------------------------------------------------------------ strip integrals


@pytest.mark.parametrize("impl", [strip_drag, compiled.strip_drag], ids=["numpy", "compiled"])
def test_strip_drag_analytic_cases(impl):
    c, h = 45.0, 0.5 * L
    # translation: the point model's force, no moment
    f, m, d = impl(0.3, 0.0, L, c)
    assert f == pytest.approx(-c * 0.09) and m == pytest.approx(0.0, abs=1e-15) and d == pytest.approx(c * 0.027)
    # rotation about the centroid: no force, moment -(c/L) w|w| h^4/2, dissipation (c/L)|w|^3 h^4/2
    f, m, d = impl(0.0, -2.0, L, c)
    assert f == pytest.approx(0.0, abs=1e-15)
    assert m == pytest.approx((c / L) * 4.0 * h**4 / 2) and d == pytest.approx((c / L) * 8.0 * h**4 / 2)
    # rotation about the rear end at rate w: force -c w^2 L^2/3 (4/3 of the centroid value),
    # moment about the centroid -c w^2 L^3/12 (about the end -c w^2 L^3/4, twice the centroid model's)
    w = 1.7
    f, m, d = impl(w * h, w, L, c)
    assert f == pytest.approx(-c * w**2 * L**2 / 3) and f / (-c * (w * h) ** 2) == pytest.approx(4 / 3)
    assert m == pytest.approx(-c * w**2 * L**3 / 12)
    assert m + h * f == pytest.approx(2 * (-c * (w * h) ** 2) * h)
    assert d == pytest.approx(c * w**3 * L**3 / 4)


@pytest.mark.parametrize("impl", [strip_drag, compiled.strip_drag], ids=["numpy", "compiled"])
def test_strip_drag_matches_fine_quadrature(impl):
    """Exact piecewise Gauss-Legendre against a fine midpoint rule, sign changes inside the link included."""
    rng = np.random.default_rng(3)
    s = (np.arange(200_000) + 0.5) / 200_000 * L - 0.5 * L
    ds = L / s.size
    for _ in range(25):
        w, om, c = rng.normal(0, 0.2), rng.normal(0, 3.0), rng.uniform(1, 100)
        v = w + om * s
        f, m, d = impl(w, om, L, c)
        k = c / L
        np.testing.assert_allclose(
            [f, m, d],
            [-k * np.sum(v * np.abs(v)) * ds, -k * np.sum(s * v * np.abs(v)) * ds, k * np.sum(np.abs(v) ** 3) * ds],
            rtol=1e-6,
            atol=1e-12,
        )


def test_parameter_vector_layout():
    P = pack_params(
        TRIDENT.replace(added_mass_form="paper", transverse_drag="strip", added_mass_origin="inner_joint"), "sc"
    )
    assert P.shape == (N_PARAMS,)
    assert P[PARAM.added_mass_form] == 1.0 and P[PARAM.transverse_drag] == 1.0 and P[PARAM.added_mass_origin] == 1.0
    P = pack_params(TRIDENT, "sc")
    assert P[PARAM.added_mass_form] == 0.0 and P[PARAM.transverse_drag] == 0.0 and P[PARAM.added_mass_origin] == 0.0


def test_variant_options_are_validated():
    with pytest.raises(ParameterError, match="added_mass_form = 'munk' is not valid"):
        TRIDENT.replace(added_mass_form="munk")
    with pytest.raises(ParameterError, match="transverse_drag = 'tip'"):
        TRIDENT.replace(transverse_drag="tip")
    with pytest.raises(ParameterError, match="added_mass_origin = 'tip'"):
        TRIDENT.replace(added_mass_origin="tip")
    with pytest.raises(ParameterError, match="center_of_pressure = 0.75 is not used with transverse_drag = 'strip'"):
        TRIDENT.replace(transverse_drag="strip", center_of_pressure=0.75)


# ------------------------------------------------------------------------------ compiled vs numpy


@pytest.mark.parametrize(
    "params, gait",
    [
        (TRIDENT.replace(added_mass_form="paper"), "rowing"),
        (TRIDENT.replace(added_mass_form="paper", coefficient_basis="per_link"), "sinusoid"),
        (TRIDENT.replace(transverse_drag="strip"), "rowing"),
        (TRIDENT.replace(transverse_drag="strip", added_mass_form="paper", motor_model="symmetric"), "limping-turn"),
        (
            TRIDENT.replace(n_links=4, added_mass_form="paper", transverse_drag="strip"),
            BuehlerGait(theta_offset=0.1, theta_max=0.6, period=1.2, duty=0.3, phase=0.8),
        ),
        (TRIDENT.replace(added_mass_origin="inner_joint"), "rowing"),
        (TRIDENT.replace(added_mass_origin="inner_joint", added_mass_form="paper", center_of_pressure=0.8), "z-turn"),
        (
            TRIDENT.replace(n_links=5, added_mass_origin="inner_joint", coefficient_basis="per_link"),
            SinusoidGait(theta_max=0.5, period=1.1, phase=1.0),
        ),
    ],
)
def test_variants_compiled_agree_with_numpy_newton_euler(params, gait):
    """The variants run on the compiled generic path; the numpy Newton-Euler implements them independently."""
    a = simulate(params, gait, strokes=1, solver=Dopri5(rtol=1e-11, atol=1e-13))
    b = simulate(params, gait, strokes=1, backend="reference", solver=ScipyIVP(method="DOP853", rtol=1e-10, atol=1e-12))
    n = params.n_links + 2
    np.testing.assert_allclose(a.states[:, :n], b.states[:, :n], rtol=0, atol=1e-7)
    np.testing.assert_allclose(a.states[:, n : 2 * n], b.states[:, n : 2 * n], rtol=0, atol=2e-6)
    for k in ("lateral_displacement_m", "heading_change_rad", "net_work_j", "drag_dissipation_j"):
        assert a.metrics[k] == pytest.approx(b.metrics[k], rel=1e-6, abs=1e-9), k
    # and the variant really changes the motion
    base = simulate(TRIDENT.replace(n_links=params.n_links), gait, strokes=1, solver=Dopri5(rtol=1e-11, atol=1e-13))
    assert np.max(np.abs(base.states[:, :n] - a.states[:, :n])) > 1e-4


# ------------------------------------------------------------------------------ energy


def test_strip_drag_and_joint_referred_added_mass_balance_energy():
    for p, g in (
        (TRIDENT.replace(transverse_drag="strip"), "rowing"),
        (TRIDENT.replace(transverse_drag="strip", n_links=5), SinusoidGait(theta_max=0.5, period=1.1, phase=1.0)),
        (TRIDENT.replace(added_mass_origin="inner_joint"), "limping-turn"),
        (
            TRIDENT.replace(added_mass_origin="inner_joint", n_links=4, transverse_drag="strip"),
            BuehlerGait(theta_offset=0.1, theta_max=0.6, period=1.2, duty=0.3, phase=0.8),
        ),
    ):
        r = simulate(p, g, strokes=2, **TIGHT).raise_for_status()
        q, qd = _q_qd(r)
        T = kinetic_energy(p, q, qd)
        resid = r["net_work"] - (T - T[0]) - r["drag_dissipation"]
        assert np.max(np.abs(resid)) < 1e-7 * r["positive_work"][-1]


def test_joint_referred_added_mass_conserves_impulse_without_drag():
    """Referring the added mass to the inner joints is still Kirchhoff's (a momentum): without drag the
    impulse stays zero, and a link spun about its fixed joint carries just m_theta_theta of fluid inertia."""
    p = TRIDENT.replace(drag_axial=0.0, drag_transverse=0.0, added_mass_origin="inner_joint")
    r = simulate(p, "limping-turn", strokes=2, **TIGHT)
    q, qd = _q_qd(r)
    assert np.max(np.abs(impulse(p, q, qd))) < 1e-9
    assert np.ptp(r["theta"]) > 1e-2 and np.ptp(r["x"]) > 1e-3
    # kinetic energy of the head link alone turning at 1 rad/s about its (fixed) joint
    for origin, fluid in (
        ("centroid", p.added_inertia + p.per_link("added_mass_transverse") * (L / 2) ** 2),
        ("inner_joint", p.added_inertia),
    ):
        pp = p.replace(added_mass_origin=origin)
        qd1 = np.array([0.0, 0.0, 0.0, -1.0, 0.0])  # joint_1 = theta_c - theta_head: head turns at +1 rad/s
        T = float(kinetic_energy(pp, np.zeros(5), qd1))
        body = pp.link_inertia + pp.link_mass * (L / 2) ** 2
        assert T == pytest.approx(0.5 * (body + fluid), rel=1e-12)


@pytest.mark.parametrize("basis", ["total", "per_link"])
def test_paper_form_breaks_the_energy_balance_kirchhoff_keeps_it(basis):
    """Kirchhoff: net work = dT + drag dissipation to 1e-7 of the work done. The paper's printed
    force: the balance is off by exactly the integral of paper_form_power, which is more than 2 %
    of the net joint work over the rowing stroke (Table I)."""
    out = {}
    for form in ("kirchhoff", "paper"):
        p = TRIDENT.replace(added_mass_form=form, coefficient_basis=basis)
        r = simulate(p, "rowing", strokes=3, samples_per_stroke=2000, **TIGHT).raise_for_status()
        q, qd = _q_qd(r)
        T = kinetic_energy(p, q, qd)
        resid = (T - T[0]) + r["drag_dissipation"] - r["net_work"]
        out[form] = (resid, _trapz(paper_form_power(p, q, qd), r.t), r)
    resid_k, _, rk = out["kirchhoff"]
    resid_p, e_sp, rp = out["paper"]
    work = rp["net_work"][-1]
    assert np.max(np.abs(resid_k)) < 1e-7 * rk["positive_work"][-1]
    assert resid_p[-1] > 0.02 * work  # the paper form injects energy ...
    # ... exactly the documented defect (up to the trapezoidal rule on 2000 samples per stroke)
    np.testing.assert_allclose(resid_p, e_sp, rtol=0, atol=1e-5 * abs(resid_p[-1]) + 1e-12)


def test_paper_form_defect_at_the_joint_referred_point():
    """With the added mass about the inner joints the defect is taken at that point: the balance is off
    by the integral of paper_form_power there."""
    p = TRIDENT.replace(added_mass_form="paper", added_mass_origin="inner_joint")
    r = simulate(p, "rowing", strokes=2, samples_per_stroke=2000, **TIGHT).raise_for_status()
    q, qd = _q_qd(r)
    T = kinetic_energy(p, q, qd)
    resid = (T - T[0]) + r["drag_dissipation"] - r["net_work"]
    assert abs(resid[-1]) > 1e-3 * r["positive_work"][-1]
    np.testing.assert_allclose(resid, _trapz(paper_form_power(p, q, qd), r.t), rtol=0, atol=1e-5 * abs(resid).max())


@pytest.mark.parametrize("origin", ["centroid", "inner_joint"])
def test_paper_form_equals_kirchhoff_for_isotropic_added_mass(origin):
    """With m_ff = m_LL the added-mass tensor commutes with rotations: no dR/dt terms, no Munk
    moment, the two forms are the same equations; with Table I's anisotropy they are not."""
    iso = TRIDENT.replace(added_mass_axial=TRIDENT.added_mass_transverse, added_mass_origin=origin)
    a = simulate(iso, "limping-turn", strokes=2, **TIGHT)
    b = simulate(iso.replace(added_mass_form="paper"), "limping-turn", strokes=2, **TIGHT)
    keep = [k for k in range(a.states.shape[1]) if a.state_names[k] != "positive_work"]
    np.testing.assert_allclose(a.states[:, keep], b.states[:, keep], rtol=0, atol=1e-9)
    # the positive work integrates a kinked power outside the error control (and the two run on
    # different code paths: the three-link fast path and the generic one)
    np.testing.assert_allclose(a["positive_work"], b["positive_work"], rtol=1e-6, atol=1e-12)
    q, qd = _q_qd(a)
    assert np.max(np.abs(paper_form_power(iso, q, qd))) < 1e-15
    c = simulate(TRIDENT.replace(added_mass_form="paper", added_mass_origin=origin), "limping-turn", strokes=2, **TIGHT)
    d = simulate(TRIDENT.replace(added_mass_origin=origin), "limping-turn", strokes=2, **TIGHT)
    assert np.max(np.abs(c.states[:, :5] - d.states[:, :5])) > 1e-3


def test_paper_form_does_not_conserve_impulse_without_drag():
    """Without drag the Kirchhoff impulse stays zero (test_sc); the paper form's force is not the
    derivative of a momentum, so the impulse drifts, by sum_i int dA_i/dt v_i dt."""
    p = TRIDENT.replace(drag_axial=0.0, drag_transverse=0.0, added_mass_form="paper")
    r = simulate(p, "limping-turn", strokes=2, samples_per_stroke=2000, **TIGHT)
    q, qd = _q_qd(r)
    imp = impulse(p, q, qd)
    from aquarom.swimmer.reference import _headings, _inertias, link_velocities

    mu, mw, _ = _inertias(p, "sc")
    th = _headings(q, p)
    vx, vy, om = link_velocities(q, qd, p)
    c, s = np.cos(th), np.sin(th)
    u, w = c * vx + s * vy, -s * vx + c * vy
    scale = np.max(np.abs(mw * w))  # the largest transverse momentum of one link
    assert np.max(np.abs(imp[:, :2])) > 1e-2 * scale
    # the drift is sum_i om_i (S A_i - A_i S) v_i
    # (S A - A S) v = (mu - mw)(u n + w e)
    gx = om * (mu - mw) * (-u * s + w * c)
    gy = om * (mu - mw) * (u * c + w * s)
    np.testing.assert_allclose(imp[:, 0], _trapz(gx.sum(1), r.t), atol=1e-4 * scale)
    np.testing.assert_allclose(imp[:, 1], _trapz(gy.sum(1), r.t), atol=1e-4 * scale)
