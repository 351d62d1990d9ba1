"""Bad input is refused before any computation, naming the parameter; failed integrations are
failed results with the reason, never numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aquarom.errors import AquaromDeprecationWarning, IntegrationError, ParameterError
from aquarom.integrate import Dopri5, ScipyIVP
from aquarom.results import Reason
from aquarom.swimmer import GAITS, ROBOTS, TRIDENT, JointTrajectory, SwimmerParams, simulate


def test_table_one_preset():
    p = TRIDENT
    assert (p.link_mass, p.link_length, p.link_width) == (0.12, 0.18, 0.015)
    assert (p.stall_torque, p.no_load_speed, p.water_density) == (0.25496, 22.52, 997.0)
    assert (p.drag_transverse, p.drag_axial) == (135.5, 27.5)
    assert (p.added_mass_transverse, p.added_mass_axial, p.added_inertia) == (4.945, 2.27, 0.00766)
    assert (p.stiffness, p.damping) == (5.0, 0.25)
    assert p.total_mass == pytest.approx(0.36)  # "a 360 gram robot"
    assert p.per_link("drag_transverse") == pytest.approx(135.5 / 3)
    assert ROBOTS["trident-per-link"].per_link("drag_transverse") == 135.5


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("link_mass", 0.0, "SwimmerParams.link_mass = 0 kg is outside the valid range"),
        ("link_mass", -0.1, "link_mass"),
        ("link_length", 0.0, "link_length"),
        ("link_length", float("nan"), "link_length = nan m is not a finite number"),
        ("n_links", 1, "n_links"),
        ("n_links", 2.5, "n_links"),
        ("drag_transverse", -1.0, "drag_transverse"),
        ("stall_torque", 0.0, "stall_torque"),
        ("coefficient_basis", "mean", "coefficient_basis"),
        ("motor_model", "servo", "motor_model"),
        ("center_of_pressure", 1.5, "center_of_pressure"),
        ("pf_beta", 2.0, "pf_beta"),
    ],
)
def test_bad_params_are_refused(field, value, match):
    with pytest.raises(ParameterError, match=match):
        TRIDENT.replace(**{field: value})


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(strokes=0), "strokes"),
        (dict(strokes=2.5), "strokes"),
        (dict(duration=0.0), "duration"),
        (dict(duration=float("nan")), "duration"),
        (dict(strokes=2, duration=3.0), "give one run length, not strokes and duration"),
        (dict(model="cfd"), "model = 'cfd'"),
        (dict(samples_per_stroke=1), "samples_per_stroke"),
        (dict(solver="euler"), "solver = 'euler'"),
        (dict(solver=ScipyIVP()), "solver = 'scipy:RK45' is not supported here"),
        (dict(backend="reference", solver=Dopri5()), "solver = 'dopri5' is not supported here"),
        (dict(backend="gpu"), "backend = 'gpu' is not valid"),
        (dict(period=1.0), "period= is the stroke period of a gait given as a function"),
        (dict(gait="crawl"), "unknown gait preset 'crawl'"),
        (dict(gait=lambda t: [0.0, 0.0]), "needs period="),
        (dict(params=TRIDENT.replace(joint_limit=math.radians(30))), "beyond the joint range"),
        (dict(params="trident"), "must be a SwimmerParams"),
        (dict(gait=JointTrajectory.from_samples([0, 1, 2], np.zeros((3, 2))), strokes=3), "covers 2 s"),
    ],
)
def test_bad_simulation_requests_are_refused(kwargs, match):
    args = {"params": TRIDENT, "gait": "rowing", **kwargs}
    with pytest.raises(ParameterError, match=match):
        simulate(args.pop("params"), args.pop("gait"), **args)


@pytest.mark.parametrize(
    "options, match",
    [
        (lambda: Dopri5(rtol=0.0), "rtol"),
        (lambda: Dopri5(atol=-1.0), "atol"),
        (lambda: ScipyIVP(method="Euler"), "method"),
    ],
)
def test_bad_solver_options_are_refused(options, match):
    with pytest.raises(ParameterError, match=match):
        simulate(TRIDENT, "rowing", solver=options())


def test_step_budget_failure_is_a_failed_result():
    r = simulate(TRIDENT, "rowing", strokes=5, solver=Dopri5(max_steps=100))
    assert r.status == "failed" and not r.ok
    assert r.reason is Reason.MAX_STEPS and r.message.endswith(Reason.MAX_STEPS.hint)
    assert "maximum number of steps" in r.message and "at t = " in r.message
    assert all(math.isnan(v) for v in r.metrics.values())
    assert r.t.size < 5 * 100 + 1 and np.all(np.isfinite(r.states))
    with pytest.raises(IntegrationError, match="maximum number of steps"):
        r.raise_for_status()
    with pytest.raises(IntegrationError):
        r.stroke_profile()


def test_blow_up_failure():
    # an unstable joint loop (negative effective damping is impossible by validation, so make the
    # state bound tiny instead): the run stops with the reason and the time reached
    r = simulate(TRIDENT, "rowing", strokes=2, solver=Dopri5(max_abs=0.3))
    assert r.status == "failed" and "blew up" in r.message
    assert r.reason is Reason.BLOW_UP and Reason.BLOW_UP.hint in r.message
    assert r.info["t_reached"] < 2.76
    # the reference backend reports the same cause; it locates the crossing (an event), the compiled
    # path stops at the end of the step that crossed
    ref = simulate(TRIDENT, "rowing", strokes=2, backend="reference", solver=ScipyIVP(max_abs=0.3))
    assert ref.reason is Reason.BLOW_UP and "blew up" in ref.message and Reason.BLOW_UP.hint in ref.message
    assert 0 < ref.info["t_reached"] <= r.info["t_reached"]
    assert np.all(np.abs(ref.states) <= 0.3 + 1e-12)


def test_user_function_gait_runs_like_its_samples():
    f = lambda t: [0.5 * math.sin(2 * math.pi * t), 0.5 * math.sin(2 * math.pi * t + 1.0)]  # noqa: E731
    a = simulate(TRIDENT, f, period=1.0, strokes=2, model="pf")
    b = simulate(TRIDENT, GAITS["sinusoid"].replace(theta_max=0.5, phase=1.0), strokes=2, model="pf")
    assert a.metrics["forward_displacement_m"] == pytest.approx(b.metrics["forward_displacement_m"], rel=1e-6)


def test_result_records_what_was_run():
    r = simulate(SwimmerParams(), "rowing", strokes=2)
    assert r.info["model"] == "swimmer.sc" and r.info["solver"] == Dopri5().describe_solver()
    assert r.info["solver"]["name"] == "dopri5" and r.info["backend"] == "compiled"
    assert r.info["gait"]["kind"] == "buehler" and r.info["gait"]["duty"] == 0.22
    assert r.state_names[:5] == ("x", "y", "theta", "joint_1", "joint_2")
    df = r.to_pandas()
    assert "link_x[0]" in df.columns and df.attrs["params"]["link_mass"] == 0.12


def test_duration_runs_to_that_time():
    period = GAITS["sinusoid"].period
    r = simulate(TRIDENT, "sinusoid", model="pf", duration=2.5, samples_per_stroke=40)
    assert r.t[-1] == 2.5 and r.metrics["duration_s"] == 2.5 and r.strokes == pytest.approx(2.5 / period)
    assert np.allclose(np.diff(r.t), r.t[1])  # one grid, 40 samples a stroke
    assert r.t.size == 101
    # a duration of whole strokes is the same run as the strokes
    a = simulate(TRIDENT, "rowing", duration=2 * 1.38)
    b = simulate(TRIDENT, "rowing", strokes=2)
    np.testing.assert_array_equal(a.states, b.states)
    assert a.strokes == 2 and a.stroke_profile().shape == (2, 101, 2)
    with pytest.raises(ParameterError, match="whole strokes"):
        r.stroke_profile()


def test_default_run_is_ten_strokes():
    r = simulate(TRIDENT, "rowing", model="pf")
    assert r.strokes == 10 and r.t[-1] == pytest.approx(13.8)


def test_old_solver_keywords_warn_and_fold_into_the_options():
    with pytest.warns(AquaromDeprecationWarning, match=r"rtol=, atol=.*Dopri5\(rtol=\.\.\., atol=\.\.\.\)"):
        old = simulate(TRIDENT, "rowing", strokes=2, rtol=1e-8, atol=1e-11)
    new = simulate(TRIDENT, "rowing", strokes=2, solver=Dopri5(rtol=1e-8, atol=1e-11))
    np.testing.assert_array_equal(old.states, new.states)
    assert old.info["solver"] == new.info["solver"]
    with pytest.warns(AquaromDeprecationWarning, match="max_steps"):
        r = simulate(TRIDENT, "rowing", strokes=5, max_steps=100)
    assert r.reason is Reason.MAX_STEPS
    with pytest.warns(AquaromDeprecationWarning):
        with pytest.raises(ParameterError, match="rtol"):
            simulate(TRIDENT, "rowing", rtol=0.0)


def test_old_scipy_solver_string_warns_and_runs_the_reference():
    with pytest.warns(AquaromDeprecationWarning) as caught:
        old = simulate(TRIDENT, "sinusoid", model="pf", strokes=1, solver="scipy:DOP853", rtol=1e-9, atol=1e-11)
    texts = [str(w.message) for w in caught]
    assert any("backend='reference', solver=ScipyIVP(method='DOP853')" in t for t in texts)
    assert any("solver=ScipyIVP(rtol=..., atol=...)" in t for t in texts)
    assert all(w.filename == __file__ for w in caught)  # the warning points at the caller
    new = simulate(
        TRIDENT,
        "sinusoid",
        model="pf",
        strokes=1,
        backend="reference",
        solver=ScipyIVP(method="DOP853", rtol=1e-9, atol=1e-11),
    )
    assert old.info["backend"] == "reference" and old.info["solver"] == new.info["solver"]
    np.testing.assert_array_equal(old.states, new.states)


def test_old_models_module_warns_and_forwards():
    import aquarom.swimmer.models as old

    with pytest.warns(AquaromDeprecationWarning, match="aquarom.swimmer.simulate.simulate"):
        assert old.simulate is simulate
    with pytest.raises(AttributeError):
        _ = old.no_such_name
