"""Batch API: the core BatchResult, equality with the single path (``BatchResult.from_results`` of
single runs), thread independence, failure isolation, the reference backend, the old spellings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aquarom.errors import AquaromDeprecationWarning, ParameterError
from aquarom.integrate import Dopri5, ScipyIVP
from aquarom.results import BatchResult, Reason
from aquarom.swimmer import GAITS, METRICS, TRIDENT, BuehlerGait, JointTrajectory, simulate, simulate_batch
from aquarom.swimmer.simulate import batch_metric_functions


def _gaits():
    rng = np.random.default_rng(7)
    out = []
    for _ in range(9):
        to = rng.uniform(0, 0.4)
        out.append(
            BuehlerGait(
                theta_offset=to,
                theta_max=rng.uniform(to + 0.1, 1.2),
                period=rng.uniform(0.6, 2.0),
                duty=rng.uniform(0.15, 0.85),
                phase=rng.uniform(-1, 1),
            )
        )
    out += [GAITS["sinusoid"], GAITS["z-turn"], "limping-turn"]
    out.append(
        JointTrajectory.from_function(
            lambda t: [0.4 * math.sin(2 * math.pi * t), 0.3 * math.cos(2 * math.pi * t)], period=1.0
        )
    )
    return out


@pytest.mark.parametrize("model", ["sc", "pf"])
def test_batch_equals_single_path_exactly(model):
    gaits = _gaits()
    params = [TRIDENT, TRIDENT.replace(coefficient_basis="per_link"), TRIDENT.replace(center_of_pressure=0.7)]
    plist = [params[i % 3] for i in range(len(gaits))]
    b = simulate_batch(plist, gaits, model=model, strokes=3, threads=2)
    assert len(b) == len(gaits) and b.ok.all()
    for k in METRICS:
        assert b.metrics[k].shape == (len(gaits),)
    for i, (p, g) in enumerate(zip(plist, gaits)):
        r = simulate(p, g, model=model, strokes=3)
        for k in METRICS:
            a, s = b.metrics[k][i], r.metrics[k]
            assert (a == s) or (math.isnan(a) and math.isnan(s)), (i, k, a, s)
        assert b.metrics["nfev"][i] == r.info["nfev"] and b.metrics["t_reached_s"][i] == r.info["t_reached"]


@pytest.mark.parametrize("model", ["sc", "pf"])
def test_batch_equals_from_results_of_single_runs(model):
    """The fast batch path against the slow one: BatchResult.from_results of single simulate() runs,
    failing runs (a step budget that half of the gaits exceed) included."""
    gaits = _gaits()[:6]
    steps = sorted(simulate(TRIDENT, g, model=model, strokes=3).info["nstep"] for g in gaits)
    opts = Dopri5(max_steps=steps[2])
    fast = simulate_batch(TRIDENT, gaits, model=model, strokes=3, solver=opts, threads=2)
    singles = [simulate(TRIDENT, g, model=model, strokes=3, solver=opts) for g in gaits]
    slow = BatchResult.from_results(singles, batch_metric_functions(), inputs=gaits)
    assert isinstance(fast, BatchResult) and fast.info["model"] == f"swimmer.{model}"
    assert fast.info["backend"] == "compiled" and fast.info["solver"] == opts.describe_solver()
    assert not fast.ok.all() and fast.ok.any()  # the budget does fail some of them
    np.testing.assert_array_equal(fast.reason, slow.reason)
    assert fast.message == tuple(r.message if not r.ok else "" for r in singles)
    for k in slow.metrics:
        np.testing.assert_array_equal(fast.metrics[k][fast.ok], slow.metrics[k][slow.ok], err_msg=k)
    # a failed run keeps its solver figures: where it stopped and what it cost
    for i in np.flatnonzero(~fast.ok):
        assert fast.metrics["t_reached_s"][i] == singles[i].info["t_reached"] < 3 * gaits[i].period
        assert fast.metrics["nfev"][i] == singles[i].info["nfev"]
        assert all(math.isnan(fast.metrics[k][i]) for k in METRICS)
    assert fast.params == tuple(r.params for r in singles) and fast.inputs == tuple(gaits)
    assert fast.unit("t_reached_s") == "s" and fast.unit("mean_speed_m_s") == "m/s"


def test_threads_do_not_change_results_and_mixed_link_counts():
    gaits = _gaits()[:8]
    params = [TRIDENT if i % 2 else TRIDENT.replace(n_links=4) for i in range(8)]
    g4 = [g if not isinstance(g, JointTrajectory) else GAITS["rowing"] for g in gaits]
    one = simulate_batch(params, g4, strokes=2, threads=1)
    two = simulate_batch(params, g4, strokes=2, threads=2)
    for k in METRICS:
        np.testing.assert_array_equal(one.metrics[k], two.metrics[k])
    # a 4-link swimmer is a different machine from a 3-link one
    assert (
        one.metrics["lateral_displacement_m"][0]
        != simulate(TRIDENT, g4[0], strokes=2).metrics["lateral_displacement_m"]
    )
    df = one.to_pandas()
    assert list(df.columns[: len(METRICS)]) == list(METRICS) and len(df) == 8


def test_one_failure_does_not_spoil_the_others():
    stiff = TRIDENT.replace(stiffness=1e7, damping=0.0, motor_model="none")  # needs far more steps
    b = simulate_batch([TRIDENT, stiff, TRIDENT], "rowing", strokes=2, solver=Dopri5(max_steps=3000))
    assert list(b.status) == ["success", "failed", "success"]
    assert "maximum number of steps" in b.message[1] and "t = " in b.message[1]
    assert b.reasons[1] is Reason.MAX_STEPS and Reason.MAX_STEPS.hint in b.message[1]
    assert b.failures() == {"max_steps": 1}
    assert all(math.isnan(b.metrics[k][1]) for k in METRICS)
    assert b.metrics["lateral_displacement_m"][0] == b.metrics["lateral_displacement_m"][2] != 0
    assert b.metrics["t_reached_s"][1] < 2 * 1.38


def test_batch_input_errors_name_the_simulation():
    with pytest.raises(ParameterError, match="params has 2 entries, expected 1 or 3"):
        simulate_batch([TRIDENT, TRIDENT], ["rowing", "sinusoid", "z-turn"])
    with pytest.raises(ParameterError, match="simulation 1: .*joint range"):
        simulate_batch([TRIDENT, TRIDENT.replace(joint_limit=0.5)], "rowing")
    with pytest.raises(ParameterError, match="unknown gait preset 'crawl'"):
        simulate_batch(TRIDENT, ["rowing", "crawl"])
    with pytest.raises(ParameterError, match="threads"):
        simulate_batch(TRIDENT, "rowing", threads=0)


def test_gait_array_broadcasts_and_validates():
    from aquarom.swimmer import gait_array

    periods = np.array([0.8, 1.0, 1.4])
    duties = np.array([[0.2], [0.5]])
    gs = gait_array(GAITS["rowing"], period=periods, duty=duties)
    assert len(gs) == 6 and gs[4].period == 1.0 and gs[4].duty == 0.5
    b = simulate_batch(TRIDENT, gs, strokes=2)
    speed = b.metrics["mean_speed_m_s"].reshape(2, 3)
    assert (
        speed[1, 2]
        == simulate(TRIDENT, GAITS["rowing"].replace(period=1.4, duty=0.5), strokes=2).metrics["mean_speed_m_s"]
    )
    ps = gait_array(TRIDENT, drag_transverse=[50.0, 100.0])
    assert [p.drag_transverse for p in ps] == [50.0, 100.0]
    with pytest.raises(ParameterError, match="gait_array entry 1 .*duty"):
        gait_array(GAITS["rowing"], duty=[0.5, 1.5])


def test_batch_duration_and_reference_backend():
    gaits = [GAITS["rowing"], GAITS["sinusoid"]]
    b = simulate_batch(TRIDENT, gaits, duration=[2 * 1.38, 2.5], samples_per_stroke=20)
    np.testing.assert_allclose(b.metrics["duration_s"], [2.76, 2.5], rtol=1e-15)
    one = simulate(TRIDENT, "sinusoid", duration=2.5, samples_per_stroke=20)
    assert b.metrics["mean_speed_m_s"][1] == one.metrics["mean_speed_m_s"]
    ref = simulate_batch(
        TRIDENT,
        gaits,
        strokes=1,
        samples_per_stroke=20,
        backend="reference",
        solver=ScipyIVP(method="DOP853", rtol=1e-10, atol=1e-12),
    )
    fast = simulate_batch(TRIDENT, gaits, strokes=1, samples_per_stroke=20, solver=Dopri5(rtol=1e-11, atol=1e-13))
    assert ref.info["backend"] == "reference" and ref.ok.all() and np.all(ref.metrics["nfev"] > 0)
    np.testing.assert_allclose(
        ref.metrics["lateral_displacement_m"], fast.metrics["lateral_displacement_m"], rtol=1e-6, atol=1e-9
    )
    with pytest.raises(ParameterError, match="one run length"):
        simulate_batch(TRIDENT, gaits, strokes=1, duration=2.0)


def test_batch_old_solver_keywords_warn_and_still_work():
    with pytest.warns(AquaromDeprecationWarning, match="max_steps"):
        old = simulate_batch(TRIDENT, ["rowing", "sinusoid"], strokes=2, max_steps=300, rtol=1e-7)
    new = simulate_batch(TRIDENT, ["rowing", "sinusoid"], strokes=2, solver=Dopri5(max_steps=300, rtol=1e-7))
    np.testing.assert_array_equal(old.reason, new.reason)
    for k in new.metrics:
        np.testing.assert_array_equal(old.metrics[k], new.metrics[k])
    assert old.info["solver"]["max_steps"] == 300


def test_swimmer_batch_result_is_the_core_class():
    import aquarom.swimmer as sw

    assert sw.BatchResult is BatchResult
