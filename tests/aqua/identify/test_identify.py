"""Identification: recovery of known parameters from noisy synthetic logs, uncertainty, model comparison."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aquarom.aqua.identify import compare_damping, fit, simulate_experiment
from aquarom.aqua.params import preset
from aquarom.aqua.synth import ImuNoise
from aquarom.errors import AquaromWarning, ParameterError

from ..conftest import make_experiment

TRUE = ("c1", "k1", "k2", "t_sat")


def _true(m, name):
    return {
        "c1": m.body.c1,
        "c2": m.body.c2,
        "k1": m.flipper.k1,
        "k2": m.flipper.k2,
        "t_sat": m.flipper.t_sat,
        "m_off": m.flipper.m_off,
    }[name]


def _off(m, f=1.25):
    return m.replace(
        **{
            "body.c1": m.body.c1 * f,
            "flipper.k1": m.flipper.k1 / f,
            "flipper.k2": m.flipper.k2 * f,
            "flipper.t_sat": m.flipper.t_sat * f,
            "flipper.m_off": 0.0,
        }
    )


def test_recovers_pitch_parameters_from_noisy_logs(pitch_logs):
    m, est, val = pitch_logs
    r = fit(est, _off(m), validate=val)
    assert r.ok
    for name in TRUE:
        e = r.estimate(name)
        truth = _true(m, name)
        # stated tolerance: 2 % of the true value, and the truth inside 4 standard errors
        assert e.value == pytest.approx(truth, rel=0.02), name
        assert abs(e.value - truth) < 4 * e.se + 1e-12, name
        assert e.ci_low < e.value < e.ci_high
    assert abs(r.estimate("m_off").value) < 4 * r.estimate("m_off").se + 1e-6
    # residuals at the noise level (0.3 deg white noise): fit and errors as the paper measures them
    assert r.sigma_deg == pytest.approx(0.3, rel=0.1)
    for mm in r.estimation + r.validation:
        assert mm.fit_pct > 95 and mm.max_error_deg < 1.6 and mm.max_error_pct_of_range < 5
    # the initial angle absorbs the 1 deg IMU bias
    assert r.estimation[0].angle0_deg == pytest.approx(1.0, abs=0.2)
    assert any("I is fixed" in n for n in r.notes)
    assert any("strongly correlated" in w and "c1-k1" in w for w in r.warnings)
    d = r.to_dict()
    assert [p["name"] for p in d["parameters"]][:3] == ["c1", "c2", "k1"]
    assert d["normalised"]["c1_over_i"] == pytest.approx(r.estimate("c1").value)


def test_recovers_yaw_knee_and_offset_from_a_start_without_saturation():
    m = preset("yaw")
    est = [make_experiment(m, s, lvl, duration=30.0, hold=(2.0, 4.0)) for s, lvl in ((5, 100.0), (6, 50.0))]
    start = m.replace(
        **{
            "flipper.k1": 0.8 * m.flipper.k1,
            "flipper.t_sat": 1.2 * m.flipper.t_sat,
            "flipper.m_off": 0.0,
            "body.c1": 1.1 * m.body.c1,
        }
    )
    r = fit(est, start, free=("c1", "k1", "t_sat", "m_off"))
    for name in ("c1", "k1", "t_sat", "m_off"):
        assert r.estimate(name).value == pytest.approx(_true(m, name), rel=0.03), name
    assert any("settled rates" in n for n in r.notes)


def test_rate_column_only_initial_rate_and_fixed_parameters(pitch_logs):
    m, est, _ = pitch_logs
    r = fit(est[:1], m, free=("k1",), fit_initial_rate=False)
    assert r.free == ("k1",)
    assert r.estimate("c1").free is False and r.estimate("c1").value == m.body.c1
    assert r.k == 1 + 1  # k1 and one initial angle
    assert r.estimate("k1").value == pytest.approx(m.flipper.k1, rel=0.01)


def test_undetermined_parameter_is_flagged():
    # a log in which the torque limit never acts cannot determine it: T_sat free -> flagged, SE infinite
    m = preset("pitch").replace(**{"flipper.t_sat": 50.0})
    est = [make_experiment(m, 9, 30.0)]
    with pytest.warns(AquaromWarning, match="not identifiable"):  # the multi-start's minima differ in t_sat
        r = fit(est, m, free=("c1", "k1", "t_sat"))
    assert not r.identifiable and all(x["differs_in"] == ["t_sat"] for x in r.minima)
    assert any("t_sat not determined" in w for w in r.warnings)
    assert r.estimate("t_sat").se == math.inf
    assert math.isfinite(r.estimate("k1").se) and r.estimate("k1").value == pytest.approx(m.flipper.k1, rel=0.03)


def test_reference_backend_and_scipy_solver_agree():
    m = preset("pitch")
    est = [make_experiment(m, 21, 100.0, duration=4.0)]
    a = fit(est, _off(m, 1.1), free=("c1", "k1"))
    b = fit(est, _off(m, 1.1), free=("c1", "k1"), backend="reference")
    c = fit(est, _off(m, 1.1), free=("c1", "k1"), solver="scipy")
    # the same optimum, to a small fraction of the statistical uncertainty
    for name in ("c1", "k1"):
        se = a.estimate(name).se
        assert abs(b.estimate(name).value - a.estimate(name).value) < 0.05 * se
        assert abs(c.estimate(name).value - a.estimate(name).value) < 0.2 * se
    assert c.ssr == pytest.approx(a.ssr, rel=1e-5) and b.ssr == pytest.approx(a.ssr, rel=1e-5)


def test_damping_comparison_picks_the_true_law():
    quad = preset("pitch-quadratic")
    lin = preset("pitch")
    noise = ImuNoise(angle_noise=math.radians(0.2))
    on_quad = compare_damping(
        [make_experiment(quad, 31, 100.0, noise=noise), make_experiment(quad, 32, 50.0, noise=noise)],
        lin,
        validate=[make_experiment(quad, 33, [50.0, 100.0], kind="levels", noise=noise)],
    )
    assert on_quad.preferred() == {
        "aic": "linear+quadratic",
        "bic": "linear+quadratic",
        "validation": "linear+quadratic",
    }
    assert on_quad.selected() == "linear+quadratic" and on_quad.selected_result() is on_quad.quadratic
    assert on_quad.quadratic.estimate("c2").value == pytest.approx(quad.body.c2, rel=0.05)
    on_lin = compare_damping(
        [make_experiment(lin, 34, 100.0, noise=noise), make_experiment(lin, 35, 50.0, noise=noise)], lin
    )
    assert on_lin.quadratic.ssr <= on_lin.linear.ssr * (1 + 1e-9)  # nested: never worse
    assert on_lin.preferred()["bic"] == "linear"  # but the extra parameter does not pay
    assert on_lin.selected() == "linear" and on_lin.selected_result() is on_lin.linear
    rows = on_quad.to_dict()["rows"]
    assert [x["damping"] for x in rows] == ["linear", "linear+quadratic"]


def test_simulate_experiment_replays_the_log(pitch_logs):
    m, est, _ = pitch_logs
    e = est[0]
    pred = simulate_experiment(m, e, angle0=math.radians(1.0))
    # model with the true parameters: error at the noise level
    assert np.std(np.degrees(pred - e.angle)) == pytest.approx(0.3, rel=0.15)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"free": ("inertia",)}, "inertia cannot be fitted"),
        ({"free": ("k9",)}, "unknown free parameter"),
        ({"bounds": {"k1": (5.0, 1.0)}}, r"bounds for k1 = \(5, 1\) N m/rad: low must be below high"),
        ({"bounds": {"k1": (100.0, 200.0)}}, r"starting value k1 = .* is outside its bounds \[100, 200\]"),
        ({"damping": "cubic"}, "damping = 'cubic' is not valid"),
        ({"starts": 0}, "starts = 0"),
    ],
)
def test_bad_fit_arguments(pitch_logs, kwargs, match):
    m, est, _ = pitch_logs
    with pytest.raises(ParameterError, match=match):
        fit(est, m, **kwargs)


def test_standard_errors_are_calibrated():
    # over 8 noisy data sets (fixed seeds) the truth's squared Mahalanobis distance from the estimate,
    # with the reported covariance, averages about the number of parameters (5): the SEs are neither
    # too small nor too large (a 2x error in the SEs would give a mean of 1.25 or 20)
    m = preset("pitch")
    truth = np.array([m.body.c1, m.flipper.k1, m.flipper.k2, m.flipper.t_sat, m.flipper.m_off])
    d2 = []
    for seed in range(8):
        est = [
            make_experiment(m, 100 + seed, 100.0, duration=20.0),
            make_experiment(m, 200 + seed, 50.0, duration=20.0),
        ]
        r = fit(est, m)
        se = np.array([r.estimate(n).se for n in r.free])
        dv = np.array([r.estimate(n).value for n in r.free]) - truth
        d2.append(float(dv @ np.linalg.solve(r.correlation * np.outer(se, se), dv)))
    assert 2.5 < np.mean(d2) < 9.0


def test_percent_names_are_deprecated_aliases():
    from aquarom.aqua.identify import LogMetrics
    from aquarom.errors import AquaromDeprecationWarning

    m = LogMetrics("log", "estimation", 97.5, 0.3, 1.1, 40.0, 2.75, 100, 1.0, 0.0, 0.1)
    with pytest.warns(AquaromDeprecationWarning, match="fit_pct"):
        assert m.fit_percent == m.fit_pct == 97.5
    with pytest.warns(AquaromDeprecationWarning, match="max_error_pct_of_range"):
        assert m.max_error_percent_of_range == m.max_error_pct_of_range == 2.75
    assert "fit_pct" in m.to_dict() and "fit_percent" not in m.to_dict()
