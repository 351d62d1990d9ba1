"""The hybrid SC+PF and Lighthill models in the compiled Dopri5 driver (aquarom.swimmer.kernels.hybrid):
the same results as the reference backend, batch equals single, the limits, what stays refused."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from aquarom.errors import ParameterError
from aquarom.integrate import Dopri5, ScipyIVP
from aquarom.swimmer import TRIDENT, simulate, simulate_batch
from aquarom.swimmer import hybrid as H
from aquarom.swimmer import hybrid_table as HT
from aquarom.swimmer import lighthill as LH
from aquarom.swimmer.gaits import BuehlerGait, SinusoidGait
from aquarom.swimmer.reference import strip_drag as strip_drag_numpy

FAST = TRIDENT.replace(pf_panels=12)
SHORT = SinusoidGait(theta_offset=0.2, theta_max=0.5, period=0.3)
#: both backends at the same tight tolerances (see test_compiled_equals_the_reference)
RTOL, ATOL = 1e-9, 1e-11
MODELS = ("hybrid", "lighthill")
QUANTITIES = (
    "forward_displacement_m",
    "lateral_displacement_m",
    "heading_change_rad",
    "net_work_j",
    "positive_work_j",
    "drag_dissipation_j",
    "peak_torque_n_m",
    "peak_power_w",
)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("gait", ["rowing", "sinusoid"])
def test_compiled_equals_the_reference(model, gait):
    """Two integrators of the same equations at rtol = 1e-9: each one's global error is about the number
    of steps (~1e3 per stroke) times the local tolerance, ~1e-6 of the state's scale, so the two agree
    within 2e-6 of each state's largest magnitude (measured: 1e-9 to 2e-8 at rtol 1e-10); the motor
    limit is an event on the compiled backend and a clip inside solve_ivp's steps on the reference
    (rowing saturates the motors), which the tolerance covers too. The positive work integrates a
    kinked power and is left out of the compiled error control (as for SC): its bound is 1e-4."""
    kw: dict[str, Any] = dict(model=model, strokes=1, samples_per_stroke=20)
    c = simulate(TRIDENT, gait, solver=Dopri5(rtol=RTOL, atol=ATOL), **kw)
    r = simulate(TRIDENT, gait, backend="reference", solver=ScipyIVP(rtol=RTOL, atol=ATOL), **kw)
    assert c.status == r.status == "success"
    assert c.info["backend"] == "compiled" and r.info["backend"] == "reference"
    assert c.states.shape == r.states.shape and c.state_names == r.state_names
    scale = np.maximum(np.max(np.abs(r.states), axis=0), 1e-3)
    bound = np.full(scale.size, 2e-6)
    bound[c.state_names.index("positive_work")] = 1e-4
    assert np.all(np.abs(c.states - r.states) <= bound * scale)
    assert c.metrics["displacement_m"] > 1e-3  # it swims
    for k in QUANTITIES:
        rel = 1e-4 if k == "positive_work_j" else 2e-5
        assert c.metrics[k] == pytest.approx(r.metrics[k], rel=rel, abs=1e-9), k
    assert sorted(c.outputs) == sorted(r.outputs) and "kinetic_energy" in c.outputs
    for k, v in c.outputs.items():
        assert np.all(np.abs(v - r.outputs[k]) <= 1e-4 * max(float(np.max(np.abs(r.outputs[k]))), 1e-6)), k


@pytest.mark.parametrize("model", MODELS)
def test_the_default_backend_is_the_compiled_one(model):
    r = simulate(FAST, SHORT, model=model, strokes=1, samples_per_stroke=10)
    assert r.status == "success" and r.info["backend"] == "compiled" and r.info["nfev"] > 0


@pytest.mark.parametrize("model", MODELS)
def test_batch_equals_single(model):
    """Mixed robots (for the hybrid: two added-mass tables) and gaits, in threads: each run's metrics
    are exactly those of :func:`simulate` with the same options."""
    params = [TRIDENT, FAST.replace(stiffness=2 * FAST.stiffness), TRIDENT.replace(motor_model="none"), FAST]
    gaits = ["rowing", SHORT, "sinusoid", BuehlerGait(theta_offset=0.1, theta_max=0.6, period=0.8, duty=0.3)]
    b = simulate_batch(params, gaits, model=model, strokes=1, samples_per_stroke=20, threads=2)
    assert b.info["backend"] == "compiled"
    for i, (p, g) in enumerate(zip(params, gaits)):
        s = simulate(p, g, model=model, strokes=1, samples_per_stroke=20)
        assert s.status == "success" and int(b.reason[i]) == int(s.reason)
        for k, v in s.metrics.items():
            assert b.metrics[k][i] == pytest.approx(v, rel=1e-12, abs=1e-15, nan_ok=True), (i, k)
        assert b.metrics["nfev"][i] == s.info["nfev"]


@pytest.mark.parametrize("model", MODELS)
def test_energy_balance_on_the_compiled_backend(model):
    """net_work = T(t) - T(0) + dissipation (drag, and Lighthill's wake) along a driven run."""
    r = simulate(FAST, SHORT, model=model, strokes=1, samples_per_stroke=10, solver=Dopri5(rtol=1e-9, atol=1e-11))
    assert r.status == "success"
    ke = r.outputs["kinetic_energy"]
    W, D = r.states[:, -2], r.states[:, -1]
    scale = float(np.max(np.abs(W)))
    assert scale > 1e-3 and D[-1] > 0
    assert np.max(np.abs(W - (ke - ke[0]) - D)) < 1e-6 * scale
    # the compiled kinetic energy output is the numpy one of the same states
    energy = H.hybrid_kinetic_energy if model == "hybrid" else LH.lighthill_kinetic_energy
    n = FAST.n_links + 2
    ke_np = np.array([energy(FAST, y[:n], y[n : 2 * n]) for y in r.states])
    assert np.allclose(ke, ke_np, rtol=1e-12, atol=1e-15) and np.max(ke) > 1e-3


def test_no_drag_conserves_momentum_on_the_compiled_backend():
    """The tabulated hybrid without drag, from rest: the world impulse stays zero (the PF limit)."""
    p = FAST.replace(drag_axial=0.0, drag_transverse=0.0)
    r = simulate(p, SHORT, model="hybrid", strokes=1, samples_per_stroke=10, solver=Dopri5(rtol=1e-9, atol=1e-11))
    assert r.status == "success"
    n = p.n_links + 2
    qd_scale = float(np.max(np.abs(r.states[:, n + 3 : 2 * n])))
    assert qd_scale > 0.1
    for y in r.states[::2]:
        Pw = H.hybrid_impulse(p, y[:n], y[n : 2 * n])
        assert np.max(np.abs(Pw)) < 1e-6 * np.max(np.abs(H.hybrid_mass_matrix(p, y[:n]))) * qd_scale
        A = H.hybrid_connection(p, y[:n])
        assert np.allclose(y[n : n + 3], -A @ y[n + 3 : 2 * n], atol=1e-6 * qd_scale)
    assert abs(r.metrics["drag_dissipation_j"]) < 1e-12


def test_decoupled_added_mass_is_the_sc_model_on_the_compiled_backend():
    p = TRIDENT.replace(added_mass_coupling="decoupled")
    g = SinusoidGait(period=0.5)
    kw: dict[str, Any] = dict(strokes=1, samples_per_stroke=10, solver=Dopri5(rtol=1e-9, atol=1e-11))
    h = simulate(p, g, model="hybrid", **kw)
    s = simulate(p, g, model="sc", **kw)
    assert h.status == s.status == "success"
    assert abs(s.metrics["forward_displacement_m"]) > 1e-3
    assert np.allclose(h.states, s.states, rtol=1e-6, atol=1e-8)
    for k in QUANTITIES:
        assert h.metrics[k] == pytest.approx(s.metrics[k], rel=1e-5, abs=1e-9), k


def test_driver_field_equals_the_reference_backends_compiled_field():
    """The driver's vector field (table and constants packed as arrays) equals hybrid_table's field
    (the one the reference backend integrates) at random states, for both models and drag laws."""
    from aquarom.swimmer.kernels import hybrid as KH
    from aquarom.swimmer.simulate import _Item, _pack

    for drag in ("point", "strip"):
        p = FAST.replace(transverse_drag=drag, motor_model="none")
        g = BuehlerGait(theta_offset=0.1, theta_max=0.6, period=0.8, duty=0.3)
        rng = np.random.default_rng(7)
        n = p.n_links + 2
        for model, ref in (("hybrid", HT.hybrid_rhs_compiled), ("lighthill", HT.lighthill_rhs_compiled)):
            pk = _pack(model, [_Item(p, g, 1.0, 1.0, 2)])
            assert pk.Mc is not None and pk.TF is not None and pk.iu is not None
            P = pk.P[0]
            for _ in range(3):
                y = np.concatenate([rng.normal(size=n) * 0.3, rng.normal(size=n) * 0.5, np.zeros(3)])
                W = np.zeros((2, y.size))
                W[0] = y
                modes = np.zeros(2, dtype=np.int64)
                for t, tp in ((0.05, 0.1), (0.5, 0.5)):
                    KH.hybrid_rhs(
                        t,
                        W,
                        0,
                        1,
                        P,
                        pk.G[0],
                        pk.ppk[0],
                        pk.ppc[0],
                        tp,
                        modes,
                        pk.Mc[0],
                        pk.TF,
                        pk.iu,
                        KH.heading_map(P),
                        KH.cp_offsets(P),
                    )
                    b = ref(t, y, p, g, tp)
                    assert np.max(np.abs(W[1] - b)) <= 1e-12 * np.max(np.abs(b)), (model, drag)


def test_the_shared_strip_drag_is_the_references():
    """The hybrid kernels' strip drag is the SC kernels' (kernels.common.strip_drag): the reference's
    loop, to rounding (D2: one compiled copy of the drag)."""
    from aquarom.swimmer.kernels.common import strip_drag

    rng = np.random.default_rng(11)
    for _ in range(50):
        w, om = rng.normal(size=2)
        a = np.array(strip_drag(float(w), float(om), 0.17, 0.9))
        b = np.array(strip_drag_numpy(float(w), float(om), 0.17, 0.9))
        assert np.allclose(a, b, rtol=1e-14, atol=0.0)


def test_what_the_compiled_path_cannot_honour_is_refused():
    panel = FAST.replace(hybrid_added_mass="panel")
    with pytest.raises(ParameterError, match=r"hybrid_added_mass = 'panel'.*backend='reference'"):
        simulate(panel, SHORT, model="hybrid", strokes=1)
    with pytest.raises(ParameterError, match=r"hybrid_added_mass = 'panel'.*backend='reference'"):
        simulate_batch([FAST, panel], SHORT, model="hybrid", strokes=1)
    with pytest.raises(ParameterError, match="initial_velocity"):
        simulate(FAST, SHORT, model="hybrid", strokes=1, initial_velocity=(0.05, 0.0, 0.0))
    with pytest.raises(ParameterError, match="n_links = 3"):
        simulate(TRIDENT.replace(n_links=5), SHORT, model="hybrid", strokes=1)
    # the panel path still runs on the reference backend; Lighthill and the decoupled hybrid need no table
    assert LH.lighthill_added_mass(TRIDENT.replace(n_links=5)).shape == (15, 15)
    r = simulate(TRIDENT.replace(n_links=5), SHORT, model="lighthill", strokes=1, samples_per_stroke=10)
    assert r.status == "success" and r.info["backend"] == "compiled"
