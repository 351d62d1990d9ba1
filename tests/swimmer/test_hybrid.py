"""The hybrid SC+PF model (aquarom.swimmer.hybrid): panel method, energy balance, limits, symmetry."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from aquarom.errors import ParameterError
from aquarom.integrate import ScipyIVP
from aquarom.swimmer import TRIDENT, simulate
from aquarom.swimmer import hybrid as H
from aquarom.swimmer.gaits import SinusoidGait

FAST = TRIDENT.replace(pf_panels=12)
TIGHT = ScipyIVP(rtol=1e-8, atol=1e-10)
SHORT = SinusoidGait(theta_offset=0.2, theta_max=0.5, period=0.3)


def _run(params, gait=SHORT, **kw):
    return simulate(params, gait, model="hybrid", backend="reference", strokes=1, samples_per_stroke=10, **kw)


def test_panel_method_converges_to_the_isolated_ellipse():
    """One ellipse: the panel added masses tend to pi b^2, pi a^2, pi (a^2 - b^2)^2 / 8 (per unit density)."""
    errs = []
    for npan in (16, 32, 64):
        p = TRIDENT.replace(pf_panels=npan)
        e = p.pf_ellipse()
        a, b = e["a"], e["b"]
        exact = np.array([math.pi * b * b, math.pi * a * a, math.pi * (a * a - b * b) ** 2 / 8])
        errs.append(np.max(np.abs(H._isolated(p) / exact - 1)))
    assert errs[-1] < 0.03
    assert errs[2] < errs[0]


def test_coupled_mass_is_symmetric_positive_and_couples_the_links():
    r = np.array([0.6, -0.4])
    M = H.coupled_added_mass(FAST, r)
    assert M.shape == (9, 9)
    assert np.allclose(M, M.T)
    assert np.linalg.eigvalsh(M).min() > 0
    off = np.abs(M[:3, 3:]).max() / np.abs(np.diag(M)).max()
    assert off > 1e-3  # the links feel each other
    # the batched solution the dynamics use is the same matrix
    Mb = H._coupled_batch(FAST, np.stack([r, -r]))
    assert np.allclose(Mb[0], M, rtol=0, atol=1e-12 * np.abs(M).max())
    assert not np.allclose(Mb[1], M)


def test_far_apart_links_recover_the_decoupled_tensor():
    """Pivots far beyond the tips: the coupled matrix tends to the block-diagonal isolated one."""
    near = H.fluid_mass_matrix(FAST, np.array([0.3, 0.3]))
    far_p = FAST.replace(pf_epsilon=20.0)
    far = H.fluid_mass_matrix(far_p, np.array([0.3, 0.3]))
    dec = H.fluid_mass_matrix(far_p.replace(added_mass_coupling="decoupled"), np.array([0.3, 0.3]))
    assert np.max(np.abs(far - dec)) < 0.05 * np.max(
        np.abs(near - H.fluid_mass_matrix(FAST.replace(added_mass_coupling="decoupled"), np.array([0.3, 0.3])))
    )
    # the decoupled limit is SC's per-link added mass, exactly
    assert np.allclose(
        np.diag(dec)[:3],
        [FAST.per_link("added_mass_axial"), FAST.per_link("added_mass_transverse"), FAST.added_inertia],
    )


def test_energy_balance_holds_to_integrator_tolerance():
    """net_work = T(t) - T(0) + drag_dissipation along a driven, dragged, coupled run."""
    r = _run(FAST, solver=TIGHT)
    assert r.status == "success"
    ke = r.outputs["kinetic_energy"]
    W, D = r.states[:, -2], r.states[:, -1]
    scale = float(np.max(np.abs(W)))
    assert scale > 1e-3 and D[-1] > 0
    assert np.max(np.abs(W - (ke - ke[0]) - D)) < 1e-5 * scale


def test_no_drag_conserves_momentum_and_is_the_kinematic_reconstruction():
    """Without drag, from rest: world impulse stays zero and (x, y, theta)' = -A(r) r' (the PF model
    with this swimmer's coupled masses)."""
    p = FAST.replace(drag_axial=0.0, drag_transverse=0.0)
    r = _run(p, solver=TIGHT)
    assert r.status == "success"
    n = p.n_links + 2
    qd_scale = np.max(np.abs(r.states[:, n + 3 : 2 * n]))
    assert qd_scale > 0.1
    for y in r.states[::3]:
        q, qd = y[:n], y[n : 2 * n]
        Pw = H.hybrid_impulse(p, q, qd)
        M = H.hybrid_mass_matrix(p, q)
        assert np.max(np.abs(Pw)) < 1e-6 * np.max(np.abs(M)) * qd_scale
        A = H.hybrid_connection(p, q)
        assert np.allclose(qd[:3], -A @ qd[3:], atol=1e-6 * qd_scale)
    assert abs(r.metrics["drag_dissipation_j"]) < 1e-12


def test_decoupled_added_mass_is_the_sc_model():
    p = TRIDENT.replace(added_mass_coupling="decoupled")
    g = SinusoidGait(period=0.5)
    kw: dict[str, Any] = dict(backend="reference", strokes=1, samples_per_stroke=10, solver=TIGHT)
    h = simulate(p, g, model="hybrid", **kw)
    s = simulate(p, g, model="sc", **kw)
    assert h.status == s.status == "success"
    assert abs(s.metrics["forward_displacement_m"]) > 1e-3
    assert np.allclose(h.states, s.states, rtol=1e-5, atol=1e-7)
    assert np.allclose(h.outputs["kinetic_energy"], s.outputs["kinetic_energy"], rtol=1e-6, atol=1e-10)


def test_mirror_symmetry_of_the_vector_field():
    """The mirror (x, y, theta, r) -> (x, -y, -theta, -r) with the mirrored gait mirrors the vector field."""
    g = SHORT
    gm = SinusoidGait(theta_offset=-0.2, theta_max=-0.5, period=0.3)
    n = FAST.n_links + 2
    rng = np.random.default_rng(3)
    y = np.concatenate([rng.normal(size=n) * 0.3, rng.normal(size=n) * 0.5, np.zeros(3)])
    S = np.ones(2 * n + 3)
    S[[1, 2, 3, 4, n + 1, n + 2, n + 3, n + 4]] = -1.0
    f = H.hybrid_rhs_reference(0.07, y, FAST, g)
    fm = H.hybrid_rhs_reference(0.07, S * y, FAST, gm)
    assert np.allclose(fm, S * f, rtol=1e-7, atol=1e-9)
    assert np.max(np.abs(f[n : 2 * n])) > 1e-2


def test_bad_input_is_refused_before_computing():
    # the direct panel solution is numpy only: refused on the compiled (default) backend, naming the remedy
    with pytest.raises(ParameterError, match=r"hybrid_added_mass = 'panel'.*backend='reference'"):
        simulate(FAST.replace(hybrid_added_mass="panel"), "sinusoid", model="hybrid")
    with pytest.raises(ParameterError, match="added_mass_origin"):
        simulate(FAST.replace(added_mass_origin="inner_joint"), "sinusoid", model="hybrid")
    with pytest.raises(ParameterError, match="added_mass_origin"):
        simulate(FAST.replace(added_mass_origin="inner_joint"), "sinusoid", model="hybrid", backend="reference")
    with pytest.raises(ParameterError, match="pf_panels"):
        TRIDENT.replace(pf_panels=2)
    with pytest.raises(ParameterError, match="added_mass_coupling"):
        TRIDENT.replace(added_mass_coupling="partly")


def test_mirrored_gait_gives_the_mirrored_path():
    gm = SinusoidGait(theta_offset=-SHORT.theta_offset, theta_max=-SHORT.theta_max, period=SHORT.period)
    a = _run(FAST, solver=TIGHT)
    b = _run(FAST, gm, solver=TIGHT)
    assert abs(a.states[-1, 1]) > 1e-3  # a biased gait: the path is not symmetric by itself
    # to the integrator's (step sequences differ by rounding) and the panel solution's accuracy
    assert np.allclose(b.states[:, 0], a.states[:, 0], atol=2e-5)
    assert np.allclose(b.states[:, 1:5], -a.states[:, 1:5], atol=2e-5)
