"""The bounded Levenberg-Marquardt of aquarom.optimize.least_squares, on problems with known answers."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares as scipy_least_squares

from aquarom.errors import ParameterError
from aquarom.optimize import LeastSquaresResult, levenberg_marquardt
from aquarom.optimize.least_squares import (
    CHI2,
    GTOL,
    MAX_NFEV,
    forward_difference_jacobian,
    normal_equations,
)


def _linear_problem(noise: float, seed: int = 0):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(200, 4)) * np.array([1.0, 10.0, 0.1, 3.0])  # badly scaled columns
    x_true = np.array([1.5, -0.2, 30.0, 0.7])
    b = A @ x_true + noise * rng.normal(size=200)
    return A, b, x_true


def test_exact_recovery_on_a_linear_problem():
    A, b, x_true = _linear_problem(noise=0.0)
    res = levenberg_marquardt(lambda x: A @ x - b, np.zeros(4), lambda x: A, ftol=1e-15, xtol=1e-15, gtol=1e-15)
    assert isinstance(res, LeastSquaresResult) and res.success
    np.testing.assert_allclose(res.x, x_true, rtol=1e-10, atol=1e-12)
    assert res.cost < 1e-18
    assert res.nit <= 10  # damped Gauss-Newton on a linear problem: a handful of iterations


def test_linear_least_squares_with_noise_equals_the_normal_equations_solution():
    A, b, _ = _linear_problem(noise=0.5)
    x_ls = np.linalg.lstsq(A, b, rcond=None)[0]
    res = levenberg_marquardt(
        lambda x: A @ x - b, np.ones(4), lambda x: A, ftol=1e-14, xtol=1e-14, gtol=1e-14, chi2_tol=0.0
    )
    np.testing.assert_allclose(res.x, x_ls, rtol=1e-8)
    np.testing.assert_allclose(res.fun, A @ res.x - b)
    assert res.cost == pytest.approx(0.5 * np.sum((A @ x_ls - b) ** 2), rel=1e-12)


def _decay(seed: int = 3):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 4.0, 400)
    y = 2.5 * np.exp(-1.3 * t) + 0.4 + 0.02 * rng.normal(size=t.size)

    def fun(p):
        return p[0] * np.exp(-p[1] * t) + p[2] - y

    def jac(p):
        e = np.exp(-p[1] * t)
        return np.column_stack([e, -p[0] * t * e, np.ones_like(t)])

    return fun, jac


@pytest.mark.parametrize("analytic", [True, False])
def test_agrees_with_scipy_on_a_nonlinear_problem(analytic):
    fun, jac = _decay()
    x0 = np.array([1.0, 0.5, 0.0])
    ours = levenberg_marquardt(fun, x0, jac if analytic else None, ftol=1e-12, xtol=1e-12, gtol=1e-12, chi2_tol=0.0)
    ref = scipy_least_squares(fun, x0, jac=jac, method="trf", ftol=1e-14, xtol=1e-14, gtol=1e-14)
    assert ours.success
    np.testing.assert_allclose(ours.x, ref.x, rtol=1e-6)
    assert ours.cost == pytest.approx(ref.cost, rel=1e-9)


def test_rosenbrock_as_residuals():
    def fun(x):
        return np.array([10.0 * (x[1] - x[0] ** 2), 1.0 - x[0]])

    def jac(x):
        return np.array([[-20.0 * x[0], 10.0], [-1.0, 0.0]])

    res = levenberg_marquardt(fun, [-1.2, 1.0], jac, ftol=1e-15, xtol=1e-15, gtol=1e-15)
    np.testing.assert_allclose(res.x, [1.0, 1.0], atol=1e-7)
    assert res.cost < 1e-14


def test_bounds_hold_and_match_scipy():
    fun, jac = _decay()
    # the unconstrained optimum has p[1] ~ 1.3; cap it at 1.0 and floor the offset at 0.5
    lo, hi = np.array([-10.0, 0.0, 0.5]), np.array([10.0, 1.0, 10.0])
    ours = levenberg_marquardt(
        fun, [1.0, 0.5, 0.6], jac, bounds=(lo, hi), ftol=1e-12, xtol=1e-12, gtol=1e-12, chi2_tol=0.0
    )
    ref = scipy_least_squares(
        fun, [1.0, 0.5, 0.6], jac=jac, bounds=(lo, hi), method="trf", ftol=1e-14, xtol=1e-14, gtol=1e-14
    )
    assert np.all(ours.x >= lo) and np.all(ours.x <= hi)
    assert ours.x[1] == pytest.approx(1.0, abs=1e-12)  # the cap is active
    assert ours.x[2] == pytest.approx(0.5, abs=1e-12)  # and so is the floor (a slower decay wants a lower offset)
    assert ours.active_mask.tolist() == [0, 1, -1]
    np.testing.assert_allclose(ours.x, ref.x, rtol=1e-6, atol=1e-8)
    assert ours.cost == pytest.approx(ref.cost, rel=1e-8)
    # a start outside the box is brought inside before the first evaluation
    seen = []
    out = levenberg_marquardt(lambda p: (seen.append(p.copy()), fun(p))[1], [5.0, 9.0, -3.0], jac, bounds=(lo, hi))
    assert np.all(seen[0] >= lo) and np.all(seen[0] <= hi) and np.all(out.x <= hi)


def test_stopping_rules():
    fun, jac = _decay()
    out = levenberg_marquardt(fun, [1.0, 0.5, 0.0], jac, max_nfev=2)
    assert out.status == MAX_NFEV and not out.success and out.nfev == 2
    # the statistical criterion stops early, within a small fraction of a standard error of the optimum
    quick = levenberg_marquardt(fun, [1.0, 0.5, 0.0], jac, ftol=1e-15, xtol=1e-15, gtol=1e-15, chi2_tol=0.01)
    full = levenberg_marquardt(fun, [1.0, 0.5, 0.0], jac, ftol=1e-15, xtol=1e-15, gtol=1e-15, chi2_tol=0.0)
    assert quick.status == CHI2 and quick.nfev <= full.nfev
    r = full.fun
    J = jac(full.x)
    cov = np.linalg.inv(J.T @ J) * (r @ r) / (r.size - 3)
    assert np.all(np.abs(quick.x - full.x) < 0.3 * np.sqrt(np.diag(cov)))
    # at the optimum already: the gradient test stops at once
    again = levenberg_marquardt(fun, full.x, jac, gtol=1e-6)
    assert again.status == GTOL and again.nfev == 1


def test_bad_arguments_are_refused():
    fun, jac = _decay()
    with pytest.raises(ParameterError, match=r"bounds for x\[1\] = \(2, 1\)"):
        levenberg_marquardt(fun, [1.0, 1.5, 0.0], jac, bounds=([0, 2, 0], [5, 1, 5]))
    with pytest.raises(ParameterError, match="jac"):
        levenberg_marquardt(fun, [1.0, 1.5, 0.0], lambda x: np.zeros((3, 3)))
    with pytest.raises(ParameterError, match="finite"):
        levenberg_marquardt(fun, [np.nan, 1.5, 0.0], jac)
    with pytest.raises(ParameterError, match="max_nfev"):
        levenberg_marquardt(fun, [1.0, 1.5, 0.0], jac, max_nfev=0)


def test_normal_equations_compiled_and_blas_agree():
    rng = np.random.default_rng(1)
    J = rng.normal(size=(5000, 6))
    J[:, 2] = 0.0  # zero columns are skipped by the compiled pass
    r = rng.normal(size=5000)
    A, g, c = normal_equations(J, r)
    A2, g2, c2 = normal_equations(J, r, compiled=False)
    np.testing.assert_allclose(A, A2, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(g, g2, rtol=1e-12, atol=1e-9)
    assert c == pytest.approx(c2, rel=1e-13)
    assert np.array_equal(A, A.T)


def test_forward_difference_jacobian_stays_inside_the_box():
    fun, jac = _decay()
    x = np.array([2.0, 1.0, 0.5])
    hi = np.array([10.0, 1.0, 10.0])  # x[1] on its upper bound: the step goes backwards
    calls = []

    def f(p):
        calls.append(p.copy())
        return fun(p)

    J = forward_difference_jacobian(f, x, fun(x), np.full(3, -10.0), hi)
    np.testing.assert_allclose(J, jac(x), rtol=1e-5, atol=1e-6)
    assert all(np.all(p <= hi) for p in calls)
