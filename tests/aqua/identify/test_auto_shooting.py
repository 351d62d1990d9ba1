"""``segment_s="auto"`` (opt-in; the default is single shooting): a drift test on the single-shooting residuals chooses multiple
shooting; the choice is recorded, honoured when given explicitly, and survives the JSON export. Also the
estimated drift terms (``drift=``) and the cheaper inner loop (the same fit as the checked models)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from aquarom.aqua.identify import export_model, fit, load_model
from aquarom.aqua.identify.driver import AUTO_SEGMENT_S, drift_test
from aquarom.aqua.identify.problem import with_values, with_values_fast
from aquarom.aqua.identify.residuals import Problem, drift_basis
from aquarom.aqua.params import preset
from aquarom.aqua.synth import ImuNoise
from aquarom.errors import ParameterError

from ..conftest import make_experiment

WHITE = ImuNoise(angle_noise=math.radians(0.1))
# a strong random-walk drift: 0.5 deg/s^0.5, about 1.6 deg after 10 s against 0.1 deg noise
DRIFT = ImuNoise(angle_noise=math.radians(0.1), angle_walk=math.radians(0.5))


def _fit(e, **kw):
    kw.setdefault("segment_s", "auto")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fit([e], preset("pitch"), multistart=False, **kw)


def test_the_default_is_single_shooting_even_where_the_drift_test_would_fire():
    """``"auto"`` is opt-in: its test also fires on model error, so the default fit is not switched."""
    e = make_experiment(preset("pitch"), 7, duration=10.0, noise=DRIFT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = fit([e], preset("pitch"), multistart=False)
    assert r.optimizer["shooting"]["mode"] == "single" and r.optimizer["shooting"]["chosen"] == "single"
    assert r.optimizer["shooting"]["drift_test"] is None and not r.shooting


def test_strong_drift_switches_to_multiple_shooting_and_the_choice_is_recorded_and_exported(tmp_path):
    m = preset("pitch")
    e = make_experiment(m, 7, duration=10.0, noise=DRIFT)
    auto = _fit(e)
    sh = auto.optimizer["shooting"]
    assert sh["mode"] == "auto" and sh["chosen"] == "multiple" and sh["segment_s"] == AUTO_SEGMENT_S
    assert sh["drift_test"]["drift"] and sh["drift_test"]["p"] < sh["drift_test"]["alpha"]
    assert auto.shooting["segment_s"] == AUTO_SEGMENT_S and auto.shooting["segments"] == 4
    assert any("drift test fired" in n for n in auto.notes)
    # the explicit values are honoured
    single = _fit(e, segment_s=None)
    assert single.optimizer["shooting"]["chosen"] == "single" and single.optimizer["shooting"]["drift_test"] is None
    assert not single.shooting
    # the multiple-shooting fit recovers the parameters (within 5 %)
    for n, v in (("c1", m.body.c1), ("k1", m.flipper.k1), ("t_sat", m.flipper.t_sat)):
        assert auto.estimate(n).value == pytest.approx(v, rel=0.05), n
    # the choice survives the JSON round trip
    path = export_model(auto, tmp_path / "m.json")
    back = load_model(path).fits["pitch"]
    assert back["shooting"]["chosen"] == "multiple" and back["shooting"]["mode"] == "auto"
    assert back["multiple_shooting_segment_s"] == AUTO_SEGMENT_S
    assert back["shooting"]["drift_test"]["p"] == pytest.approx(sh["drift_test"]["p"])


def test_white_noise_keeps_single_shooting_and_the_same_fit_as_before():
    m = preset("pitch")
    e = make_experiment(m, 8, duration=10.0, noise=WHITE)
    auto = _fit(e)
    sh = auto.optimizer["shooting"]
    assert sh["chosen"] == "single" and sh["drift_test"]["p"] >= sh["drift_test"]["alpha"]
    old = _fit(e, segment_s=None)
    for n in auto.free:
        assert auto.estimate(n).value == old.estimate(n).value
        assert auto.estimate(n).se == old.estimate(n).se
    for n in ("c1", "k1", "k2", "t_sat"):
        est = auto.estimate(n)
        assert (
            abs(est.value - {"c1": m.body.c1, "k1": m.flipper.k1, "k2": m.flipper.k2, "t_sat": m.flipper.t_sat}[n])
            < 5 * est.se
        )


def test_short_logs_stay_single_and_bad_values_are_refused():
    m = preset("pitch")
    e = make_experiment(m, 9, duration=4.0, noise=WHITE)
    r = _fit(e)
    assert r.optimizer["shooting"]["chosen"] == "single" and "no log" in r.optimizer["shooting"]["why"]
    with pytest.raises(ParameterError, match="segment_s"):
        _fit(e, segment_s="sometimes")
    with pytest.raises(ParameterError, match="drift"):
        _fit(e, drift="linear")
    with pytest.raises(ParameterError, match="one remedy"):
        _fit(e, drift=2.0, segment_s=2.0)


def test_drift_test_fires_on_a_slow_bias_not_on_short_memory_coloured_noise():
    rng = np.random.default_rng(3)
    n = 2000
    t = np.arange(n) * 0.01
    J = np.column_stack([np.sin(7 * t), np.cos(3 * t), np.ones(n)])  # a fit's columns, the constant among them
    ar = np.zeros(n)
    for i in range(1, n):
        ar[i] = 0.8 * ar[i - 1] + 0.06 * rng.standard_normal()
    fired = drift_test(J, ar, [0, n], [t], 2.5)
    assert not fired["drift"] and fired["dof"] == 8
    bias = 0.3 * np.sin(2 * math.pi * t / 20.0)  # a slow wander of 0.3 deg
    assert drift_test(J, ar + bias, [0, n], [t], 2.5)["drift"]


def test_drift_terms_have_exact_columns_and_are_recorded():
    m = preset("pitch")
    e = make_experiment(m, 10, duration=10.0, noise=DRIFT)
    B = drift_basis(e.t, 2.5)
    assert B.shape == (e.n, 4) and np.allclose(B[0], 0.0) and np.allclose(B.sum(axis=1)[e.t - e.t[0] >= 2.5], 1.0)
    prob = Problem(m, ["c1", "k1"], [e], "compiled", True, drift_s=2.5)
    x = np.r_[np.ones(2), e.angle[0], 0.0, np.full(4, 0.01)]
    J = prob.jacobian(x)
    assert np.allclose(J[:, prob.n_state :], np.degrees(B))
    r0 = prob.residuals(np.r_[x[:4], np.zeros(4)])
    assert np.allclose(prob.residuals(x) - r0, np.degrees(B @ np.full(4, 0.01)))
    r = _fit(e, drift=2.5, segment_s=None)
    d = r.optimizer["drift"]
    assert d["knot_s"] == 2.5 and d["knots"] == [4] and max(d["max_abs_drift_deg"]) > 0.1
    assert "drift_deg" in r.predictions[e.name]


def test_the_fast_model_copy_is_the_checked_one():
    m = preset("yaw")
    vals = {"c1": 3.0, "k1": 2.5, "k2": 0.4, "t_sat": 1.2, "m_off": -0.01}
    assert with_values_fast(m, vals) == with_values(m, vals)
    assert with_values_fast(m, vals).flipper.k1 == 2.5 and m.flipper.k1 != 2.5
    with pytest.raises(ParameterError):
        with_values_fast(m, {"c1": 1e9})
