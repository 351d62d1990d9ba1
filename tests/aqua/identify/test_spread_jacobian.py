"""The Jacobian at the estimates' spread (``spread_jacobian``, the bootstrap's default Jacobian)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aquarom.aqua.identify import fit
from aquarom.aqua.identify.bootstrap import block_bootstrap, spread_jacobian
from aquarom.aqua.params import preset
from aquarom.aqua.synth import ImuNoise
from aquarom.errors import ParameterError

from ..conftest import make_experiment

EPS = 1e-5  # the scale of the ripple, far below the estimate's spread


def _problem(seed: int = 3):
    """A model linear in its one parameter plus a fine ripple (a non-smooth residual at the 1e-5 scale),
    AR(1) 0.8 noise; the truth is x = 1."""
    rng = np.random.default_rng(seed)
    n = 2000
    t = np.linspace(0.0, 1.0, n)
    a = rng.standard_normal(n)
    e = np.empty(n)
    e[0] = a[0]
    for k in range(1, n):
        e[k] = 0.8 * e[k - 1] + 0.6 * a[k]
    y = t * 1.0 + 0.05 * e

    def resid(x: np.ndarray) -> np.ndarray:
        v = float(x[0])
        return t * (v + 0.3 * EPS * math.sin(v / EPS)) - y

    def jac(steps):
        h = 1e-8 if steps is None else float(steps[0])
        x0 = np.array([x_opt])
        return ((resid(x0 + h) - resid(x0 - h)) / (2 * h))[:, None]

    x_opt = 2 * math.pi * EPS * round(1.0 / (2 * math.pi * EPS))  # cos(x/EPS) = 1: the local slope is 1.3 t
    return t, resid, jac, np.array([x_opt])


def test_the_spread_jacobian_is_the_secant_over_the_estimates_spread_not_the_local_ripple():
    t, resid, jac, x = _problem()
    J_local = jac(None)
    assert np.allclose(J_local[:, 0], 1.3 * t, rtol=1e-3)  # the local slope is 30 % off
    J, steps, info = spread_jacobian(
        jac, x, resid(x), np.array([0, t.size]), np.ones(1), 1, resamples=200, seed=1, scheme="ar-sieve"
    )
    assert steps[0] > 100 * EPS and info["iterations"] >= 1
    ratio = float(J[:, 0] @ t / (t @ t))
    assert ratio == pytest.approx(1.0, abs=0.05), ratio  # the slope the estimate moves with
    # the bootstrap SE with the local slope is too small by the same 30 %
    se = [
        block_bootstrap(x, resid(x), Jx, np.array([0, t.size]), np.ones(1), 1, seed=2, scheme="ar-sieve")["se"][0]
        for Jx in (J_local, J)
    ]
    assert se[1] / se[0] == pytest.approx(1.3, rel=0.1)


def test_fit_bootstrap_uses_the_spread_jacobian_by_default_and_local_on_request():
    m = preset("pitch")
    e = [make_experiment(m, 1000, duration=6.0, noise=ImuNoise(angle_noise=math.radians(0.1), angle_ar1=0.8))]
    spread = fit(e, m, multistart=False, bootstrap=40)
    local = fit(e, m, multistart=False, bootstrap=40, bootstrap_jacobian="local")
    assert spread.bootstrap["scheme"] == "ar-sieve" and spread.bootstrap["jacobian"] == "spread"
    assert spread.bootstrap["spread_iterations"] >= 1 and local.bootstrap["jacobian"] == "local"
    assert any("estimates' spread" in n for n in spread.notes)
    assert not any("estimates' spread" in n for n in local.notes)
    # same fit, different intervals: the K1 column is not smooth, so its SE changes
    assert spread.estimate("k1").value == local.estimate("k1").value
    assert spread.estimate("k1").boot_se != local.estimate("k1").boot_se


def test_bootstrap_jacobian_is_checked_before_fitting():
    m = preset("pitch")
    with pytest.raises(ParameterError, match="bootstrap_jacobian = 'wide'.*'spread' or 'local'"):
        fit([make_experiment(m, 5, duration=2.0)], m, bootstrap=50, bootstrap_jacobian="wide")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"bootstrap_jacobian": "wide"}, "bootstrap_jacobian = 'wide'"),
        ({"bootstrap_scheme": "iid"}, "bootstrap_scheme = 'iid'"),
        ({"bootstrap": 5}, "bootstrap = 5"),
    ],
)
def test_bootstrap_options_are_refused_before_any_computation(monkeypatch, kwargs, match):
    import aquarom.aqua.identify.driver as driver

    def no_work(*args, **kw):
        raise AssertionError("starting values computed before the bootstrap options were checked")

    monkeypatch.setattr(driver, "starting_values", no_work)
    m = preset("pitch")
    with pytest.raises(ParameterError, match=match):
        fit([make_experiment(m, 5, duration=2.0)], m, **{"bootstrap": 50, **kwargs})
