"""The tabulated hybrid added mass and the compiled hybrid/Lighthill vector fields (aquarom.swimmer.hybrid_table)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from aquarom.errors import ParameterError
from aquarom.integrate import ScipyIVP
from aquarom.swimmer import TRIDENT, simulate
from aquarom.swimmer import hybrid as H
from aquarom.swimmer import hybrid_table as HT
from aquarom.swimmer import lighthill as LH
from aquarom.swimmer.gaits import BuehlerGait, SinusoidGait

FAST = TRIDENT.replace(pf_panels=12)
SHORT = SinusoidGait(theta_offset=0.2, theta_max=0.5, period=0.3)
TIGHT = ScipyIVP(rtol=1e-8, atol=1e-10)


def _direct(params, r):
    S = H._scale(params)
    return S[:, None] * H.coupled_added_mass(params, r) * S[None, :]


def test_table_matches_the_panel_solution_and_its_derivative():
    """At random shapes inside the joint range: entries within TABLE_TOLERANCE of the largest entry,
    shape derivatives within 1 % of the largest derivative (against central differences of the panels)."""
    rng = np.random.default_rng(7)
    worst = dworst = 0.0
    for r in rng.uniform(-FAST.joint_limit, FAST.joint_limit, size=(6, 2)):
        M, dM = HT.table_added_mass(FAST, r)
        Md = _direct(FAST, r)
        worst = max(worst, float(np.max(np.abs(M - Md)) / np.max(np.abs(Md))))
        e = 1e-5
        for k in range(2):
            dr = np.zeros(2)
            dr[k] = e
            fd = (_direct(FAST, r + dr) - _direct(FAST, r - dr)) / (2 * e)
            dworst = max(dworst, float(np.max(np.abs(dM[k] - fd)) / np.max(np.abs(fd))))
    assert worst < HT.TABLE_TOLERANCE
    assert dworst < 1e-2
    # and the error is not zero: the table is an interpolant, not the panel solution itself
    assert worst > 0


def test_table_is_symmetric_positive_definite_and_mirror_symmetric():
    rng = np.random.default_rng(2)
    # mirror y -> -y: link-frame (u, w, omega) -> (u, -w, -omega)
    D = np.diag(np.tile([1.0, -1.0, -1.0], 3))
    for r in rng.uniform(-1.5, 1.5, size=(5, 2)):
        M, dM = HT.table_added_mass(FAST, r)
        assert np.array_equal(M, M.T)
        assert np.all(np.linalg.eigvalsh(M) > 0)
        Mm, dMm = HT.table_added_mass(FAST, -r)
        assert np.allclose(Mm, D @ M @ D, rtol=0, atol=1e-9 * np.max(np.abs(M)))
        assert np.allclose(dMm, -(D @ dM @ D), rtol=0, atol=1e-7 * np.max(np.abs(dM)))


def test_compiled_hermite_kernel_equals_the_scipy_spline():
    for r in ([0.3, -0.2], [1.2, 0.9], [-1.7, 0.05]):
        M, dM = HT.table_added_mass(FAST, np.array(r))
        Mn, dMn = HT.table_added_mass_numpy(FAST, np.array(r))
        assert np.allclose(M, Mn, rtol=0, atol=1e-11 * np.max(np.abs(M)))
        assert np.allclose(dM, dMn, rtol=0, atol=1e-9 * np.max(np.abs(dM)))


def test_outside_the_table_is_nan_not_a_number():
    r = np.array([HT.table_range(FAST) + 0.1, 0.0])
    M, dM = HT.table_added_mass(FAST, r)
    assert np.all(np.isnan(M)) and np.all(np.isnan(dM))


@pytest.mark.parametrize("drag", ["point", "strip"])
def test_compiled_fields_equal_the_numpy_fields(drag):
    """Same table, same state: the compiled hybrid and Lighthill fields equal the numpy ones."""
    p = FAST.replace(transverse_drag=drag)
    rng = np.random.default_rng(5)
    n = p.n_links + 2
    g = BuehlerGait(theta_offset=0.1, theta_max=0.6, period=0.8, duty=0.3)
    for _ in range(3):
        y = np.concatenate([rng.normal(size=n) * 0.3, rng.normal(size=n) * 0.5, np.zeros(3)])
        for t in (0.05, 0.5):
            a = H.hybrid_rhs_reference(t, y, p, g)
            b = HT.hybrid_rhs_compiled(t, y, p, g)
            assert np.max(np.abs(a - b)) < 1e-8 * np.max(np.abs(a))
            a = LH.lighthill_rhs_reference(t, y, p, g)
            b = HT.lighthill_rhs_compiled(t, y, p, g)
            assert np.max(np.abs(a - b)) < 1e-8 * np.max(np.abs(a))


def test_tabulated_stroke_matches_the_direct_panel_stroke():
    """One stroke, tabulated vs direct panels (selectable): displacement and heading within 0.1 %
    of the displacement, joint work within 0.1 %, and both energy-consistent."""
    kw: dict[str, Any] = dict(model="hybrid", backend="reference", strokes=1, samples_per_stroke=10, solver=TIGHT)
    tab = simulate(FAST, SHORT, **kw)
    direct = simulate(FAST.replace(hybrid_added_mass="panel"), SHORT, **kw)
    assert tab.status == direct.status == "success"
    d = direct.metrics["displacement_m"]
    assert d > 1e-3
    for k in ("forward_displacement_m", "lateral_displacement_m"):
        assert abs(tab.metrics[k] - direct.metrics[k]) < 1e-3 * d
    assert abs(tab.metrics["heading_change_rad"] - direct.metrics["heading_change_rad"]) < 1e-3
    w = direct.metrics["positive_work_j"]
    assert abs(tab.metrics["positive_work_j"] - w) < 1e-3 * w
    for r in (tab, direct):
        ke = r.outputs["kinetic_energy"]
        W, D = r.states[:, -2], r.states[:, -1]
        assert np.max(np.abs(W - (ke - ke[0]) - D)) < 1e-5 * float(np.max(np.abs(W)))
    assert tab.info["seconds"] < direct.info["seconds"]


def test_tabulated_model_without_drag_conserves_momentum():
    """The interpolant's derivative is exact, so the tabulated model is Lagrangian: no drag, zero impulse."""
    p = FAST.replace(drag_axial=0.0, drag_transverse=0.0)
    r = simulate(p, SHORT, model="hybrid", backend="reference", strokes=1, samples_per_stroke=10, solver=TIGHT)
    assert r.status == "success"
    n = p.n_links + 2
    qd_scale = float(np.max(np.abs(r.states[:, n + 3 : 2 * n])))
    assert qd_scale > 0.1
    for y in r.states[::2]:
        Pw = H.hybrid_impulse(p, y[:n], y[n : 2 * n])
        assert np.max(np.abs(Pw)) < 1e-6 * np.max(np.abs(H.hybrid_mass_matrix(p, y[:n]))) * qd_scale


def test_a_table_needs_three_links():
    with pytest.raises(ParameterError, match="hybrid_added_mass"):
        simulate(TRIDENT.replace(n_links=4), SHORT, model="hybrid", backend="reference", strokes=1)
    with pytest.raises(ParameterError, match="hybrid_added_mass"):
        TRIDENT.replace(hybrid_added_mass="bicubic")
