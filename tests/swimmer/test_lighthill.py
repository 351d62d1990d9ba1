"""Lighthill's elongated-body theory (aquarom.swimmer.lighthill): energy and momentum balance, the SC
limit of its strip added mass, mirror symmetry."""

from __future__ import annotations

import numpy as np
import pytest

from aquarom.errors import ParameterError
from aquarom.integrate import ScipyIVP
from aquarom.swimmer import TRIDENT, simulate
from aquarom.swimmer import lighthill as LH
from aquarom.swimmer.gaits import SinusoidGait
from aquarom.swimmer.hybrid import _B, _dynamics
from aquarom.swimmer.reference import sc_rhs_reference

TIGHT = ScipyIVP(rtol=1e-9, atol=1e-11)
G = SinusoidGait(theta_offset=0.1, period=0.5)


def _run(params, sps=10):
    return simulate(params, G, model="lighthill", backend="reference", strokes=1, samples_per_stroke=sps, solver=TIGHT)


def test_energy_balance_with_the_wake():
    r = _run(TRIDENT)
    assert r.status == "success"
    ke = r.outputs["kinetic_energy"]
    W, D = r.states[:, -2], r.states[:, -1]
    scale = float(np.max(np.abs(W)))
    assert scale > 1e-3
    assert np.max(np.abs(W - (ke - ke[0]) - D)) < 1e-6 * scale


def test_momentum_balance_the_impulse_changes_by_the_wake_force():
    """No drag: d/dt (world impulse of bodies + strip added mass) = the wake force at the tail."""
    p = TRIDENT.replace(drag_axial=0.0, drag_transverse=0.0)
    r = _run(p, sps=400)
    assert r.status == "success"
    n = p.n_links + 2
    P, F = [], []
    for y in r.states:
        q, qd = y[:n], y[n : 2 * n]
        P.append(LH.lighthill_impulse(p, q, qd))
        f, _ = LH.lighthill_wake_force(p, _B(q, p) @ qd)
        th = q[2] + q[4]  # the tail link's heading: theta_b + phi_2
        e, nn = np.array([np.cos(th), np.sin(th)]), np.array([-np.sin(th), np.cos(th)])
        F.append(f[-3] * e + f[-2] * nn)
    P, F = np.array(P), np.array(F)
    impulse_of_force = np.concatenate([[[0.0, 0.0]], np.cumsum(0.5 * (F[1:] + F[:-1]) * np.diff(r.t)[:, None], 0)])
    scale = np.max(np.abs(P - P[0]))
    assert scale > 1e-4  # the wake does push
    assert np.max(np.abs((P - P[0]) - impulse_of_force)) < 2e-3 * scale


def test_without_the_wake_it_is_sc_with_strip_added_mass():
    """The reactive term -d/dt int m w n ds alone is SC with (0, m_LL, m_LL L^2/12) per link."""
    m = TRIDENT.per_link("added_mass_transverse")
    L = TRIDENT.link_length
    sc = TRIDENT.replace(added_mass_axial=0.0, added_inertia=m * L * L / 12)
    rng = np.random.default_rng(5)
    n = TRIDENT.n_links + 2
    for _ in range(3):
        y = np.concatenate([rng.normal(size=n) * 0.4, rng.normal(size=n) * 0.6, np.zeros(3)])
        f_sc = sc_rhs_reference(0.1, y, sc, G)
        Q = np.zeros(n)
        # the SC joint torques at this state
        from aquarom.swimmer.reference import _desired, sample_torques

        th_d, thd_d, _ = _desired(G, 0.1, n - 3, 0.1)
        Q[3:] = sample_torques(sc, th_d, thd_d, y[3:n], y[n + 3 : 2 * n])
        qdd, diss = _dynamics(TRIDENT, y[:n], y[n : 2 * n], Q, fluid=LH.lighthill_added_mass)
        assert np.allclose(qdd, f_sc[n : 2 * n], rtol=1e-6, atol=1e-8)
        assert np.isclose(diss, f_sc[-1], rtol=1e-9)


def test_mirror_symmetry_of_the_vector_field():
    gm = SinusoidGait(theta_offset=-0.1, theta_max=-G.theta_max, period=0.5)
    n = TRIDENT.n_links + 2
    rng = np.random.default_rng(8)
    y = np.concatenate([rng.normal(size=n) * 0.3, rng.normal(size=n) * 0.5, np.zeros(3)])
    S = np.ones(2 * n + 3)
    S[[1, 2, 3, 4, n + 1, n + 2, n + 3, n + 4]] = -1.0
    f = LH.lighthill_rhs_reference(0.2, y, TRIDENT, G)
    fm = LH.lighthill_rhs_reference(0.2, S * y, TRIDENT, gm)
    assert np.allclose(fm, S * f, rtol=1e-7, atol=1e-9)


def test_unsupported_options_are_refused_on_both_backends():
    for backend in ("compiled", "reference"):
        with pytest.raises(ParameterError, match="added_mass_form"):
            simulate(TRIDENT.replace(added_mass_form="paper"), "sinusoid", model="lighthill", backend=backend)
    with pytest.raises(ParameterError, match="initial_velocity"):
        simulate(TRIDENT, "sinusoid", model="lighthill", initial_velocity=(0.1, 0.0, 0.0))
