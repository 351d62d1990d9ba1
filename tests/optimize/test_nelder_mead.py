"""Bounded ask/tell Nelder-Mead: identical to scipy's, bounds by projection, replay, shrink."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize, rosen

from aquarom.errors import ParameterError, StoreError
from aquarom.optimize import NelderMead, initial_simplex


def rosen_box(u):
    return rosen(4.0 * np.asarray(u) - 1.5)  # minimum at u = 0.625 in every coordinate


def run(nm, f):
    pts = []
    while (u := nm.ask()) is not None:
        pts.append(u)
        nm.tell(f(u))
    return np.array(pts)


@pytest.mark.parametrize("x0, step", [([0.3, 0.8, 0.5], 0.2), ([0.95, 0.05], 0.1), ([0.5, 0.5, 0.5, 0.5], 0.25)])
def test_same_evaluations_as_scipy(x0, step):
    """An independent implementation (scipy's bounded Nelder-Mead) asks exactly the same points."""
    x0 = np.asarray(x0)
    sim = initial_simplex(x0, step)
    calls = []
    r = minimize(
        lambda u: (calls.append(u.copy()), rosen_box(u))[1],
        x0,
        method="Nelder-Mead",
        bounds=[(0, 1)] * x0.size,
        options={"initial_simplex": sim, "xatol": 1e-6, "fatol": 1e-9, "maxfev": 3000},
    )
    mine = run(NelderMead(simplex=sim, xatol=1e-6, fatol=1e-9, max_evals=3000), rosen_box)
    assert len(mine) == len(calls) == r.nfev
    np.testing.assert_array_equal(mine, np.array(calls))


def test_bounds_are_respected_and_a_boundary_optimum_is_found():
    f = lambda u: (u[0] - 1.4) ** 2 + (u[1] - 0.3) ** 2  # noqa: E731 - unconstrained optimum outside the box
    nm = NelderMead([0.5, 0.5], step=0.2, xatol=1e-7, fatol=1e-12, max_evals=500)
    pts = run(nm, f)
    assert pts.min() >= 0 and pts.max() <= 1
    x, v = nm.best
    np.testing.assert_allclose(x, [1.0, 0.3], atol=1e-5)
    assert nm.stop_reason == "converged"


def test_shrink_asks_d_points_and_replay_rebuilds_the_state():
    # a bowl with fine deterministic ripples (like measurement noise) makes contractions fail: shrinks
    f = lambda u: float(np.sum((u - 0.4) ** 2) + 0.05 * np.sin(400 * u[0]) * np.cos(300 * u[1] + 200 * u[2]))  # noqa: E731
    nm = NelderMead([0.2, 0.7, 0.9], step=0.3, xatol=1e-6, fatol=1e-9, max_evals=400)
    run(nm, f)
    kinds = [k for _, _, k in nm.history]
    assert "shrink" in kinds
    # shrinks come in runs of d = 3 evaluations
    runs, n = [], 0
    for k in kinds + ["end"]:
        if k == "shrink":
            n += 1
        elif n:
            runs.append(n)
            n = 0
    assert runs and all(r % 3 == 0 for r in runs)
    rebuilt = NelderMead.replay(
        [(x, v) for x, v, _ in nm.history], x0=[0.2, 0.7, 0.9], step=0.3, xatol=1e-6, fatol=1e-9, max_evals=400
    )
    s1, f1 = nm.simplex()
    s2, f2 = rebuilt.simplex()
    np.testing.assert_array_equal(s1, s2)
    np.testing.assert_array_equal(f1, f2)
    assert rebuilt.stop_reason == nm.stop_reason and rebuilt.n_evals == nm.n_evals


def test_replay_refuses_a_history_it_would_not_produce():
    nm = NelderMead([0.5, 0.5], step=0.1)
    hist = []
    for _ in range(6):
        u = nm.ask()
        hist.append((u, float(np.sum(u**2))))
        nm.tell(hist[-1][1])
    hist[4] = (hist[4][0] + 0.01, hist[4][1])
    with pytest.raises(StoreError, match="entry 5"):
        NelderMead.replay(hist, x0=[0.5, 0.5], step=0.1)


def test_failed_evaluations_are_worst():
    nm = NelderMead([0.5, 0.5], step=0.2, max_evals=60)
    while (u := nm.ask()) is not None:
        nm.tell(np.nan if u[0] > 0.6 else (u[0] - 0.55) ** 2 + (u[1] - 0.5) ** 2)
    x, v = nm.best
    assert x[0] <= 0.6 and np.isfinite(v)


def test_bad_settings():
    with pytest.raises(ParameterError, match="step"):
        NelderMead([0.5, 0.5], step=0.0)
    with pytest.raises(ParameterError, match="unit box"):
        NelderMead([1.5, 0.5])
    with pytest.raises(ParameterError, match="shape"):
        NelderMead(simplex=np.zeros((2, 2)))
