"""Random restarts of the joint fit on random synthetic logs, and a log the fit cannot identify from.

The cases are those of ``benchmarks/aqua_fit_multistart.py`` (seeds 0-5, 15 and 23; that script runs
more and prints the rates): a true model drawn around a preset (C1, K1, K2, T_sat each
scaled by 0.6-1.6), two noisy 12 s logs, a start from the preset with K2 off by 0.1-10x.
Stated rate: with the multi-start, at least 75 % of the (case, parameter) pairs lie inside
their 95 % interval (a case's parameters are strongly correlated, so a case counts nearly
as one draw: 6 or more of 8 cases inside has probability 0.99), every parameter lies within
4 standard errors, and no case ends in a wrong minimum (a parameter > 5 SE and > 5 % from
the truth) without being flagged as not identifiable. (With a single start 2 of these 8
cases end in a wrong minimum.)
"""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import pytest

from aquarom.aqua.identify import fit
from aquarom.aqua.identify.multistart import near_equal_minima, structured_starts
from aquarom.aqua.identify.problem import get_value
from aquarom.aqua.params import preset
from aquarom.errors import AquaromWarning

from ..conftest import make_experiment

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "benchmarks"))
from aqua_fit_multistart import CHECKED, case, wrong  # noqa: E402

SEEDS = (*range(6), 15, 23)  # 15 and 23: wrong minima from the single start


@pytest.fixture(scope="module")
def multi_fits():
    out = []
    for seed in SEEDS:
        truth, start, exps, _ = case(seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AquaromWarning)
            out.append((seed, truth, fit(exps, start)))
    return out


def test_multistart_recovers_the_truth_within_its_intervals(multi_fits):
    inside = total = 0
    for seed, truth, r in multi_fits:
        assert r.ok, (seed, r.optimizer["message"])
        assert r.identifiable or r.minima, seed  # flagged results say why
        assert not wrong(r, truth) or not r.identifiable, f"case {seed}: a wrong minimum reported as identifiable"
        for n in CHECKED:
            e = r.estimate(n)
            t = get_value(truth, n)
            inside += e.ci_low <= t <= e.ci_high
            total += 1
            assert abs(e.value - t) <= 4 * e.se or not r.identifiable, (seed, n, e.value, t, e.se)
    assert inside >= 0.75 * total, f"{inside}/{total} inside their 95 % intervals"


def test_single_start_lands_in_a_wrong_minimum_that_the_multistart_escapes(multi_fits):
    truth, start, exps, _ = case(23)  # a yaw case whose starting K2 is 16x the kappa = 1 value
    single = fit(exps, start, multistart=False)
    assert wrong(single, truth) and single.ok  # converged, "successful", tight intervals, wrong
    multi = next(r for s, _, r in multi_fits if s == 23)
    assert not wrong(multi, truth) and single.ssr - multi.ssr > 100 * multi.sigma_deg**2  # far beyond the noise
    assert multi.optimizer["multistart"]["best_start"] != "chosen start"
    assert any("multi-start" in n for n in multi.notes)


def test_structured_starts_include_k2_zero_and_a_linear_damping_start():
    import numpy as np

    m = preset("pitch").replace(**{"body.c2": 0.5, "body.c1": 4.0})
    free = ["c1", "k1", "k2", "t_sat", "m_off", "c2"]
    scale = np.ones(len(free))
    g0 = np.array([get_value(m, n) for n in free])
    lo, hi = np.zeros(len(free)) - 10, np.full(len(free), 1e6)
    exps = [make_experiment(preset("pitch"), 1, duration=4.0)]
    starts = {s.label: s.g for s in structured_starts(g0, free, scale, lo, hi, m, exps)}
    assert starts["K2 = 0"][free.index("k2")] == 0.0
    lin = starts["linear damping (C2 = 0)"]
    assert lin[free.index("c2")] == 0.0 and lin[free.index("c1")] > g0[free.index("c1")]
    kappa = starts["kappa = 8"][free.index("k2")] * m.surface_angle_max / (m.flipper.k1 * m.filter.tau**2)
    assert kappa == pytest.approx(8.0)


def test_near_equal_minima_rule():
    import numpy as np

    free = ["k1", "t_sat"]
    best = np.array([5.0, 2.0])
    se = np.array([0.05, 0.02])
    s2 = 0.1
    tol = near_equal_minima(best, 100.0, se, s2, free, [])[0]
    assert tol == pytest.approx(5.991 * s2, rel=1e-3)  # chi2_0.95 with 2 degrees of freedom
    rivals = [
        ("far, as good", np.array([5.0, 3.0]), 100.0 + 0.5 * tol, True),  # distinct, within the noise: a rival
        ("far, clearly worse", np.array([5.0, 3.0]), 100.0 + 2 * tol, True),  # distinct but worse: not a rival
        ("near", np.array([5.01, 2.01]), 100.0, True),  # the same minimum
        ("not converged", np.array([6.0, 3.0]), 100.0, False),
    ]
    _, found = near_equal_minima(best, 100.0, se, s2, free, rivals)
    assert [f["start"] for f in found] == ["far, as good"] and found[0]["differs_in"] == ["t_sat"]


def test_a_log_that_never_saturates_is_flagged_not_identifiable():
    m = preset("pitch")
    small = [make_experiment(m, 41, 20.0, duration=8.0)]  # 20 %: the torque limit never acts
    with pytest.warns(AquaromWarning, match="not identifiable") as rec:
        r = fit(small, m, free=("c1", "k1", "t_sat"))
    assert not r.identifiable and r.minima
    assert all("t_sat" in x["differs_in"] for x in r.minima)
    msg = str(rec[0].message)
    assert "larger-amplitude" in msg and "t_sat" in msg
    assert any("not identifiable" in w for w in r.warnings)
    assert r.to_dict()["identifiable"] is False and r.to_dict()["minima"]
    # the same robot with a 100 % and a 50 % log: the limit acts, the fit is identifiable and right
    big = [make_experiment(m, 42, 100.0, duration=8.0), make_experiment(m, 43, 50.0, duration=8.0)]
    with warnings.catch_warnings():
        warnings.simplefilter("error", AquaromWarning)
        ok = fit(big, m, free=("c1", "k1", "t_sat"))
    assert ok.identifiable and not ok.minima
    assert ok.estimate("t_sat").value == pytest.approx(m.flipper.t_sat, rel=0.05)
    assert math.isfinite(ok.estimate("t_sat").se)


def test_a_1khz_recording_whose_single_start_is_wrong_gets_the_global_fit_cheaply():
    """The yaw axis of the three-axis benchmark recording (``benchmarks/aqua_fit_axes.py``; 12 s here):
    its single start converges to a minimum with 1.7x the sum of squares of the one the ``kappa = 8``
    start finds. The default multi-start finds it, and the polishes of starts that do not win stay on
    their budget (``POLISH_NFEV``, no trust-region finish): fewer than 6x the single start's evaluations
    (the trust-region finish of one losing polish once took 20x on the 30 s pitch axis)."""
    from aqua_fit_axes import start_model

    from aquarom.aqua.recording import recording_from_frame
    from aquarom.aqua.synth import synthesize_recording

    models = {a: preset(a) for a in ("roll", "pitch", "yaw")}
    rec = recording_from_frame(synthesize_recording(models, duration=12.0, rate_hz=1000.0, seed=11), "bench")
    for axis in ("yaw", "pitch"):
        e, s = rec.experiment(axis), start_model(models[axis])
        # single shooting in both (the wrong minimum's systematic residuals fire the drift test of
        # segment_s="auto", whose multiple-shooting refit is not what this test is about)
        single = fit([e], s, multistart=False, segment_s=None)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AquaromWarning)
            multi = fit([e], s, segment_s=None)
        assert multi.ssr <= single.ssr * (1 + 1e-9)
        assert multi.optimizer["nfev"] < 6 * single.optimizer["nfev"], (axis, multi.optimizer["nfev"])
        if axis == "yaw":
            assert single.ssr > 1.5 * multi.ssr  # a wrong minimum, far beyond the noise
            assert multi.optimizer["multistart"]["best_start"] != "chosen start"
            truth = models["yaw"]
            assert multi.estimate("k1").value == pytest.approx(truth.flipper.k1, rel=0.1)
            assert abs(multi.estimate("k1").value - truth.flipper.k1) <= 4 * multi.estimate("k1").se
