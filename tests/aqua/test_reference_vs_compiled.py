"""The Numba kernel against the plain-Python reference step, for every model option."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aquarom.aqua.model import AxisState, pack, run_compiled, run_reference
from aquarom.aqua.params import AxisModel, Body, FlipperMoment
from aquarom.aqua.simulation import simulate
from aquarom.errors import ParameterError
from aquarom.integrate import FixedStep
from aquarom.results import BatchResult, Reason

CMD = np.r_[np.zeros(50), np.full(600, 100.0), np.full(400, -60.0), np.full(300, 25.0), np.zeros(400)]


def _model(form, sat, trans, c2, rho, band=0.0):
    return AxisModel(
        flipper=FlipperMoment(
            k1=3.0,
            k2=4.0,
            t_sat=1.1,
            m_off=-0.05,
            retraction_gain=rho,
            thrust_fraction=0.3,
            form=form,
            saturation=sat,
            transient=trans,
            dead_band=band,
        ),
        body=Body(inertia=0.9, c1=5.0, c2=c2),
    )


CASES = [
    c
    for c in itertools.product(
        ("small_angle", "full"),
        ("feedback", "clip"),
        ("signed", "literal"),
        (0.0, 2.0),
        (1.0, 0.5),
        ("rk4", "euler"),
        (0.0, 0.03),
    )
    if not (c[2] == "literal" and c[1] == "feedback")
]


@pytest.mark.parametrize("form, sat, trans, c2, rho, solver, band", CASES)
def test_agree(form, sat, trans, c2, rho, solver, band):
    m = _model(form, sat, trans, c2, rho, band)
    init = AxisState(10.0, 0.05, 0.2, -0.1)
    a, sa, na = run_reference(m, CMD, init, solver)
    b, sb, nb = run_compiled(pack(m, solver), CMD, init)
    assert na == nb == CMD.size
    scale = np.max(np.abs(a), axis=0) + 1e-12
    # the full form's torque-limited angle is solved by Brent (reference) and bisection (kernel) to ~1e-15 rad;
    # a step whose moment lies within ~1e-11 of T_sat may then take the other branch, hence 1e-9
    assert np.max(np.abs(a - b) / scale) < 1e-9
    assert np.allclose(sa, sb, rtol=1e-9, atol=1e-12)


@settings(max_examples=25, deadline=None)
@given(
    cmd=st.lists(st.floats(-100, 100), min_size=3, max_size=12),
    k2=st.floats(0.0, 20.0),
    t_sat=st.floats(0.05, 5.0),
    c1=st.floats(0.5, 30.0),
    band=st.sampled_from([0.0, 0.01, 0.1]),
)
def test_agree_random(cmd, k2, t_sat, c1, band):
    m = AxisModel(flipper=FlipperMoment(k1=2.0, k2=k2, t_sat=t_sat, dead_band=band), body=Body(c1=c1))
    seq = np.repeat(np.asarray(cmd), 120)
    a = simulate(m, seq, backend="reference")
    b = simulate(m, seq)
    assert np.allclose(a.states, b.states, rtol=1e-10, atol=1e-12)
    assert np.allclose(a["moment"], b["moment"], rtol=1e-10, atol=1e-12)


def test_failed_run_is_reported_not_hidden():
    # undamped body, huge offset: the rate grows without bound and the run is a failed SimResult
    m = AxisModel(flipper=FlipperMoment(k1=0.0, m_off=1e6), body=Body(c1=0.0))
    res = simulate(m, 0.0, duration=30.0)
    assert res.status == "failed" and res.reason is Reason.BLOW_UP and "max_abs = 1e+06" in res.message
    assert Reason.BLOW_UP.hint in res.message
    assert res.t.size < 30000
    # the rate reached the bound during the step from the last recorded time: t_n + T, v = 1e6 t
    assert res.t[-1] + m.filter.period == pytest.approx(1.0, abs=1.5 * m.filter.period)
    with pytest.raises(Exception, match="failed"):
        res.raise_for_status()
    assert not math.isnan(res["angle"][-1])
    assert res["moment"].shape == res.t.shape  # the outputs are kept up to the failure too
    # the reference backend fails at the same step, for the same reason
    ref = simulate(m, 0.0, duration=30.0, backend="reference")
    assert ref.reason is Reason.BLOW_UP and ref.t.size == res.t.size and ref.message == res.message
    # a larger bound lets the run go further: now the angle 1e6/2 t^2 reaches 1e7 first, at t = sqrt(20) s
    far = simulate(m, 0.0, duration=30.0, solver=FixedStep(max_abs=1e7))
    assert far.reason is Reason.BLOW_UP and far.t[-1] + m.filter.period == pytest.approx(math.sqrt(20.0), abs=2e-3)


def test_non_finite_state_is_its_own_reason():
    # a finite but absurd initial rate with quadratic damping: v|v| overflows to inf, then NaN
    m = AxisModel(body=Body(c1=1.0, c2=1.0))
    for backend in ("compiled", "reference"):
        res = simulate(m, 0.0, duration=1.0, initial={"rate": 1e200}, backend=backend, solver=FixedStep(max_abs=1e300))
        assert res.reason is Reason.NON_FINITE, backend
        assert "non-finite" in res.message and Reason.NON_FINITE.hint in res.message
        assert res.t.size == 1


def test_batch_rows_equal_single_runs():
    from aquarom.aqua.params import preset
    from aquarom.aqua.simulation import simulate_batch

    m = preset("roll")
    cmds = np.stack([CMD, -0.5 * CMD, np.roll(CMD, 200)])
    models = [m, m.replace(**{"body.c1": 4.0}), m.replace(**{"flipper.k2": 0.0})]
    b = simulate_batch(models, cmds)
    assert b["angle"].shape == (3, CMD.size) and b.ok.all()
    for i in range(3):
        r = simulate(models[i], cmds[i])
        assert np.array_equal(b["angle"][i], r["angle"]) and np.array_equal(b["moment"][i], r["moment"])


SIGNALS = ("angle", "rate", "filter_pct", "surface", "moment")


@pytest.mark.parametrize("backend", ["compiled", "reference"])
def test_fast_batch_equals_batch_of_single_runs(backend):
    from aquarom.aqua.params import preset
    from aquarom.aqua.simulation import simulate_batch

    m = preset("pitch")
    blow = AxisModel(flipper=FlipperMoment(k1=0.0, m_off=1e6), body=Body(c1=0.0))  # fails after ~1 s
    models = [m, blow, m.replace(**{"body.c2": 2.0}), blow]
    n = 1500
    cmds = np.stack([CMD[:n], np.zeros(n), -CMD[:n], np.full(n, 30.0)])
    solver = FixedStep(method="euler", substeps=2)
    fast = simulate_batch(models, cmds, solver=solver, backend=backend, t0=0.25)
    slow = BatchResult.from_results(
        [simulate(mm, c, solver=solver, backend=backend, t0=0.25) for mm, c in zip(models, cmds)], signals=SIGNALS
    )
    assert isinstance(fast, BatchResult)
    np.testing.assert_array_equal(fast.t, slow.t)
    np.testing.assert_array_equal(fast.reason, slow.reason)
    assert fast.failures() == slow.failures() == {"blow_up": 2}
    assert fast.message == slow.message and all(Reason.BLOW_UP.hint in fast.message[i] for i in (1, 3))
    for name in SIGNALS:
        assert fast.unit(name) == slow.unit(name)
        for i in np.flatnonzero(fast.ok):  # whole rows of the good runs
            np.testing.assert_array_equal(fast[name][i], slow[name][i])
        for i in np.flatnonzero(~fast.ok):  # a failed run: the single run's samples, then NaN
            single = simulate(models[i], cmds[i], solver=solver, backend=backend, t0=0.25)
            k = single.t.size
            np.testing.assert_array_equal(fast[name][i, :k], single[name])
            assert np.isnan(fast[name][i, k:]).all()
    for key in ("model", "solver", "backend"):
        assert fast.info[key] == slow.info[key]
    assert fast.info["model"] == "aqua.axis" and fast.params == tuple(models)


def test_old_argument_orders_warn_and_still_work():
    from aquarom.aqua.params import preset
    from aquarom.aqua.simulation import simulate_batch
    from aquarom.errors import AquaromDeprecationWarning

    m = preset("pitch")
    new = simulate(m, CMD)
    with pytest.warns(AquaromDeprecationWarning, match=r"simulate\(command, model"):
        old = simulate(CMD, m)
    with pytest.warns(AquaromDeprecationWarning, match="model="):
        kw = simulate(CMD, model=m)
    np.testing.assert_array_equal(old.states, new.states)
    np.testing.assert_array_equal(kw.states, new.states)
    with pytest.warns(AquaromDeprecationWarning, match=r"simulate_batch\(commands, model"):
        ob = simulate_batch(CMD[None, :], m)
    np.testing.assert_array_equal(ob["angle"][0], new["angle"])
    init = AxisState()
    with pytest.warns(AquaromDeprecationWarning, match="run_reference"):
        a = run_reference(CMD[:100], m, init)
    with pytest.warns(AquaromDeprecationWarning, match="run_compiled"):
        b = run_compiled(CMD[:100], pack(m), init)
    np.testing.assert_array_equal(a[0], run_reference(m, CMD[:100], init)[0])
    np.testing.assert_array_equal(b[0], run_compiled(pack(m), CMD[:100], init)[0])
    import aquarom.aqua as aqua

    with pytest.warns(AquaromDeprecationWarning, match="aquarom.results.BatchResult"):
        assert aqua.BatchResult is BatchResult


def test_solver_options_and_info():
    from aquarom.aqua.params import preset

    m = preset("pitch-quadratic")
    res = simulate(m, 50.0, duration=0.5)
    assert res.info["model"] == "aqua.axis" and res.info["backend"] == "compiled"
    assert (
        res.info["solver"]
        == FixedStep().describe_solver()
        == {"name": "rk4", "method": "rk4", "substeps": 1, "max_abs": 1e6}
    )
    assert simulate("pitch-quadratic", 50.0, duration=0.5).params == m  # a preset name is accepted
    euler = simulate(m, 50.0, duration=0.5, solver="euler")
    assert euler.info["solver"]["method"] == "euler"
    # substeps: RK4 with 4 substeps is closer to a fine Euler reference than 1 step is (quadratic damping: no closed form)
    fine = simulate(m, 50.0, duration=0.5, solver=FixedStep(method="rk4", substeps=64))
    sub = simulate(m, 50.0, duration=0.5, solver=FixedStep(substeps=4), backend="reference")
    sub_c = simulate(m, 50.0, duration=0.5, solver=FixedStep(substeps=4))
    assert np.allclose(sub.states, sub_c.states, rtol=1e-12, atol=1e-15)
    e1 = np.max(np.abs(res["rate"] - fine["rate"]))
    e4 = np.max(np.abs(sub_c["rate"] - fine["rate"]))
    assert 0 < e4 < e1
    with pytest.raises(ParameterError, match="solver = 'dopri5' is not supported"):
        simulate(m, 50.0, duration=0.5, solver="dopri5")
