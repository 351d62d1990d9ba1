"""The fixed-step helpers of aquarom.integrate.fixed_step against the exact solution of the damped body."""

from __future__ import annotations

import math

import pytest

from aquarom.integrate import fixed_step as fs

LAM, A = 3.0, 2.0  # v' = A - LAM v, phi' = v, from rest


def exact(t: float) -> tuple[float, float]:
    v = A / LAM * (1.0 - math.exp(-LAM * t))
    phi = A / LAM * (t - (1.0 - math.exp(-LAM * t)) / LAM)
    return phi, v


def integrate(
    method: int, n: int, t_end: float = 1.0, q: float = 0.0, closed_form: bool = False
) -> tuple[float, float]:
    h = t_end / n
    p1, p2 = fs.rk4_linear_gains(LAM, h)
    return fs.damped_steps(0.0, 0.0, A, LAM, q, h, method, n, closed_form, p1, p2)


def test_method_codes():
    assert fs.METHODS[fs.RK4] == "rk4" and fs.METHODS[fs.EULER] == "euler"
    assert fs.method_code("euler") == fs.EULER
    with pytest.raises(ValueError, match="unknown fixed-step method 'rk2'"):
        fs.method_code("rk2")


def test_closed_form_rk4_equals_the_four_stages():
    for h in (1e-3, 0.05, 0.2):
        p1, p2 = fs.rk4_linear_gains(LAM, h)
        a = fs.damped_linear_step(0.3, -1.2, A, LAM, h, p1, p2)
        b = fs.damped_rk4_step(0.3, -1.2, A, LAM, 0.0, h)
        assert a == pytest.approx(b, rel=1e-13, abs=1e-15)
        assert fs.damped_step(0.3, -1.2, A, LAM, 0.0, h, fs.RK4, True, p1, p2) == a


@pytest.mark.parametrize("method, order", [(fs.RK4, 4), (fs.EULER, 1)])
def test_convergence_order(method, order):
    phi_e, v_e = exact(1.0)
    errs = [abs(integrate(method, n)[1] - v_e) for n in (20, 40, 80)]
    for coarse, fine in zip(errs, errs[1:]):
        assert coarse / fine == pytest.approx(2.0**order, rel=0.15)
    assert abs(integrate(method, 80)[0] - phi_e) < (1e-7 if method == fs.RK4 else 1e-2)


def test_substeps_loop_equals_repeated_single_steps():
    h = 0.01
    p1, p2 = fs.rk4_linear_gains(LAM, h)
    phi, v = 0.0, 0.5
    for _ in range(7):
        phi, v = fs.damped_step(phi, v, A, LAM, 0.4, h, fs.RK4, False, p1, p2)
    assert fs.damped_steps(0.0, 0.5, A, LAM, 0.4, h, fs.RK4, 7, False, p1, p2) == (phi, v)


def test_quadratic_damping_reaches_its_steady_rate():
    # v' = A - q v|v| settles at sqrt(A / q)
    q = 0.5
    phi, v = fs.damped_steps(0.0, 0.0, A, 0.0, q, 1e-3, fs.RK4, 20000, False, 0.0, 0.0)
    assert v == pytest.approx(math.sqrt(A / q), rel=1e-9)
