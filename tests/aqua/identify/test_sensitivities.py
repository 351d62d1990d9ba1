"""The optimiser's Jacobian by forward sensitivities (``Problem.sensitivity_jacobian``, #14).

Checked against central differences on the presets and on models with the switches the flipper
has (torque limit by feedback or clipping, a dead band, a retraction gain other than 1), on
regularly sampled logs (the stride path) and on irregular ones (interpolation); the angle of the
sensitivity run is the plain run's; where they do not apply the Jacobian is finite differences;
and the fit with them recovers the truth as the finite-difference fit does (the same estimates
to a fraction of a standard error), also with drift and coloured noise.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from aquarom.aqua import kernel as K
from aquarom.aqua import model as _m
from aquarom.aqua.identify import fit
from aquarom.aqua.identify.problem import DEFAULT_FREE, get_value
from aquarom.aqua.identify.residuals import SENSITIVITY_PARAMS, Problem, initial_state_for
from aquarom.aqua.logs import experiment_from_arrays
from aquarom.aqua.params import preset
from aquarom.aqua.synth import ImuNoise
from aquarom.errors import AquaromWarning, ParameterError

from ..conftest import make_experiment

FREE = list(DEFAULT_FREE)


def _problem(model, exps, free=FREE, backend="compiled"):
    prob = Problem(model, list(free), exps, backend, True)
    prob.use_sensitivities = True
    prob.x_lo = np.full(prob.ng, 1e-9)  # keep the central differences of K2 = 0 off the negative side
    g = np.array([get_value(model, n) for n in free]) / prob.scale
    x = np.concatenate([g, [e.angle[0] for e in exps], [0.05 * (j + 1) for j in range(len(exps))]])
    return prob, x


def _col_errors(prob, x):
    Js = prob.sensitivity_jacobian(x)
    assert Js is not None
    Jc = prob.jacobian(x, central=True)
    return np.linalg.norm(Js - Jc, axis=0) / np.maximum(np.linalg.norm(Jc, axis=0), 1e-12)


def _irregular(exp, seed=0):
    rng = np.random.default_rng(seed)
    keep = np.sort(rng.choice(exp.n, size=exp.n * 2 // 3, replace=False))
    keep[0] = 0
    return experiment_from_arrays(
        exp.t[keep], exp.command_pct[keep], np.degrees(exp.angle[keep]), None, name=exp.name + "-irregular"
    )


def test_the_parameter_names_agree_with_the_kernel():
    assert SENSITIVITY_PARAMS == K.SENSITIVITY_PARAMS
    assert set(FREE) <= set(SENSITIVITY_PARAMS)


@pytest.mark.parametrize("axis", ["pitch", "roll", "yaw"])
def test_columns_match_central_differences_on_the_presets(axis):
    m = preset(axis)
    m = m.replace(**{"flipper.k2": max(m.flipper.k2, 0.5 * m.flipper.k1 * m.filter.tau**2 / m.surface_angle_max)})
    exps = [make_experiment(m, 3, 100.0, duration=6.0), make_experiment(m, 4, 50.0, duration=6.0)]
    prob, x = _problem(m, exps)
    assert prob.sensitivities
    err = _col_errors(prob, x)
    assert np.all(err < 1e-5), err


@pytest.mark.parametrize(
    "change",
    [
        {"flipper.saturation": "clip"},
        {"flipper.dead_band": math.radians(2.0)},
        {"flipper.retraction_gain": 0.6},
    ],
    ids=["clip", "dead-band", "retraction"],
)
def test_columns_match_central_differences_through_the_switches(change):
    m = preset("pitch").replace(**change)
    exp = make_experiment(m, 5, 100.0, duration=6.0)
    prob, x = _problem(m, [exp])
    sat = _m.run_compiled(_m.pack(m), prob.preps[0].cmd, initial_state_for(m, prob.preps[0], 0.0, 0.0))[0]
    assert np.any(np.abs(sat[:, 2]) >= m.flipper.t_sat * (1 - 1e-12))  # the limit acts in this log
    err = _col_errors(prob, x)
    assert np.all(err < 1e-4), err


def test_a_log_starting_at_full_command_moves_the_settled_surface():
    from aquarom.aqua.identify.residuals import simulate_experiment

    m = preset("pitch").replace(**{"flipper.t_sat": 2.0})  # below K1 theta_max: the limit holds the hold
    t = np.arange(0.0, 4.0, 0.01)
    cmd = np.where(t < 1.0, 100.0, np.where(t < 2.0, -100.0, 30.0))
    e0 = experiment_from_arrays(t, cmd, np.zeros_like(t), None, name="full-start")
    ang = np.degrees(simulate_experiment(m, e0, 0.0, 0.0)) + 0.05 * np.random.default_rng(1).standard_normal(t.size)
    exp = experiment_from_arrays(t, cmd, ang, None, name="full-start")
    prob, x = _problem(m, [exp])
    assert prob._dtheta0(m, prob.preps[0])[3] != 0.0  # the torque limit holds the settled surface
    assert np.all(_col_errors(prob, x) < 1e-5)


def test_irregular_sampling_interpolates_the_sensitivities():
    m = preset("pitch")
    exp = _irregular(make_experiment(m, 6, 100.0, duration=6.0, rate_hz=250.0))
    prob, x = _problem(m, [exp])
    assert prob.preps[0].stride == 0
    assert np.all(_col_errors(prob, x) < 1e-5)


def test_the_sensitivity_run_gives_the_plain_runs_angle():
    m = preset("roll")
    exp = make_experiment(m, 7, 100.0, duration=4.0)
    prep = Problem(m, FREE, [exp], "compiled", True).preps[0]
    init = initial_state_for(m, prep, 0.1, -0.2)
    n = prep.cmd.size
    out, S = np.empty(n), np.empty((n, 6))
    args = (prep.cmd, _m.pack(m), init.filter_pct, init.surface, init.angle, init.rate, np.zeros(6))
    done = K.run_sensitivities(*args, out, S, 0, np.zeros(6, np.int64), np.zeros(6), np.zeros((0, 6)), 0, 0)
    plain, _, done2 = _m.run_compiled(_m.pack(m), prep.cmd, init, record=False)
    assert done == done2 == n
    assert np.array_equal(out, plain[:, 0])
    # the strided output: every 3rd period's sensitivities, scaled, into the chosen columns of J
    J = np.zeros((n // 3, 4))
    colmap = np.array([0, -1, 1, -1, 2, 3])
    fac = np.array([2.0, 0.0, 3.0, 0.0, 4.0, 5.0])
    out2 = np.empty(n)
    assert K.run_sensitivities(*args, out2, np.zeros((0, 6)), 3, colmap, fac, J, 0, n // 3) == n
    assert np.array_equal(out2, out)
    expect = S[: 3 * (n // 3) : 3][:, [0, 2, 4, 5]] * np.array([2.0, 3.0, 4.0, 5.0])
    assert np.array_equal(J, expect)


@pytest.mark.parametrize(
    "how",
    ["reference backend", "c2 free", "full form", "differences asked"],
)
def test_finite_differences_where_the_sensitivities_do_not_apply(how):
    m = preset("pitch")
    free, backend = FREE, "compiled"
    if how == "reference backend":
        backend = "reference"
    elif how == "c2 free":
        free = [*FREE, "c2"]
        m = m.replace(**{"body.c2": 0.5})
    elif how == "full form":
        m = m.replace(**{"flipper.form": "full"})
    exp = make_experiment(m, 8, 100.0, duration=3.0)
    prob, x = _problem(m, [exp], free, backend)
    if how == "differences asked":
        prob.use_sensitivities = False
    if how == "full form":
        assert prob.sensitivities and prob.sensitivity_jacobian(x) is None  # the form is checked per call
    else:
        assert not prob.sensitivities
    n0 = prob.nfev
    J = prob.jacobian(x)
    assert prob.nfev - n0 >= prob.ng  # one run per free parameter at least: finite differences
    assert np.all(np.isfinite(J))


def test_fit_rejects_an_unknown_jacobian():
    m = preset("pitch")
    with pytest.raises(ParameterError, match="jacobian"):
        fit([make_experiment(m, 1, duration=3.0)], m, jacobian="exact")


def _compare(exps, start, truth, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AquaromWarning)
        rs = fit(exps, start, jacobian="sensitivities", **kw)
        rd = fit(exps, start, **kw)  # the single-axis default: finite differences
    assert rs.optimizer["jacobian"] == "sensitivities" and rd.optimizer["jacobian"] == "differences"
    assert rs.optimizer["nfev"] < rd.optimizer["nfev"]
    # the same minimum to the fit's tolerance: SSR within a residual variance, values within 0.5 SE
    assert abs(rs.ssr - rd.ssr) <= rd.sigma_deg**2, (rs.ssr, rd.ssr)
    for n in ("c1", "k1", "k2", "t_sat"):
        es, ed = rs.estimate(n), rd.estimate(n)
        assert abs(es.value - ed.value) <= 0.5 * ed.se, (n, es.value, ed.value, ed.se)
        t = get_value(truth, n)
        assert abs(es.value - t) <= 4 * es.se, (n, es.value, t, es.se)
    return rs, rd


def test_fit_with_sensitivities_recovers_the_truth_like_differences():
    m = preset("pitch")
    exps = [make_experiment(m, 11, 100.0), make_experiment(m, 12, 50.0)]
    start = m.replace(**{"body.c1": m.body.c1 * 1.2, "flipper.k1": m.flipper.k1 / 1.2, "flipper.k2": m.flipper.k2 * 2})
    _compare(exps, start, m)


def test_fit_with_sensitivities_under_drift_and_coloured_noise():
    m = preset("roll")
    noise = ImuNoise(angle_noise=math.radians(0.1), angle_ar1=0.8, angle_drift=math.radians(0.02))
    exps = [make_experiment(m, 21, 100.0, duration=20.0, noise=noise)]
    start = m.replace(**{"body.c1": m.body.c1 * 1.1, "flipper.k1": m.flipper.k1 / 1.1})
    rs, _ = _compare(exps, start, m, drift="auto")
    assert rs.optimizer["drift"]["knot_s"] is not None  # the drift terms' exact columns ride along


def test_fit_axes_defaults_to_sensitivities_and_fit_to_differences():
    from aquarom.aqua.identify import fit_axes
    from aquarom.aqua.recording import recording_from_frame
    from aquarom.aqua.synth import synthesize_recording

    models = {a: preset(a) for a in ("roll", "pitch")}
    rec = recording_from_frame(synthesize_recording(models, duration=4.0, rate_hz=100.0, seed=3), "two-axes")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AquaromWarning)
        res = fit_axes(rec, models, axes=("roll", "pitch"), multistart=False, check_map=False)
        single = fit([rec.experiment("roll")], models["roll"], multistart=False)
        same = fit_axes(rec, models, axes=("roll",), multistart=False, jacobian="differences", check_map=False)
    assert {res[a].optimizer["jacobian"] for a in res} == {"sensitivities"}
    assert res.options["jacobian"] == "sensitivities"
    assert single.optimizer["jacobian"] == "differences"
    assert same["roll"].estimate("k1").value == single.estimate("k1").value  # the same fit, to the last digit


def test_multistart_with_sensitivities_flags_its_wrong_minima():
    """The cases of ``test_multistart.py`` (from ``benchmarks/aqua_fit_multistart.py``): with the sensitivity
    Jacobian no case ends in a wrong minimum reported as identifiable, and every parameter lies within 4 SE."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "benchmarks"))
    from aqua_fit_multistart import CHECKED, case, wrong

    for seed in (*range(6), 15, 23):
        truth, start, exps, _ = case(seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AquaromWarning)
            r = fit(exps, start, jacobian="sensitivities")
        assert r.ok and r.optimizer["jacobian"] == "sensitivities", (seed, r.optimizer["message"])
        assert not wrong(r, truth) or not r.identifiable, f"case {seed}: a wrong minimum reported as identifiable"
        for n in CHECKED:
            e = r.estimate(n)
            assert abs(e.value - get_value(truth, n)) <= 4 * e.se or not r.identifiable, (seed, n, e.value, e.se)
