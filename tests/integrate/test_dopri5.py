"""The compiled Dormand-Prince 5(4) integrator: exactness, convergence, dense output,
breakpoints, events and failures, each against an analytic solution."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aquarom.integrate import dopri5 as dp
from aquarom.integrate.numba_settings import kernel
from aquarom.results import Reason

# the test vector fields are compiled like the library's, without the on-disk cache
jit = kernel(cache=False)


@jit
def quintic(t, y, a, out):
    out[0] = 5.0 * t**4 - 3.0 * t**2 + 1.0


@jit
def quartic(t, y, a, out):
    out[0] = 4.0 * t**3 - 3.0 * t**2 + 1.0


@jit
def oscillator(t, y, a, out):
    out[0] = y[1]
    out[1] = -a[0] * a[0] * y[0]


@jit
def piecewise(t, y, a, out):
    # slope 1 before t = 1, -2 after: a kink in time
    out[0] = 1.0 if t < 1.0 else -2.0


@jit
def riccati(t, y, a, out):
    out[0] = y[0] * y[0]  # y = 1/(1 - t): blows up at t = 1


@jit
def sqrt_field(t, y, a, out):
    out[0] = math.sqrt(1.0 - t)  # NaN beyond t = 1


def test_polynomial_quadrature_is_exact():
    # a 5th-order method integrates y' = degree-4 polynomial exactly at the steps, and its
    # 4th-order continuous extension reproduces a degree-4 solution between them
    sol = dp.solve(quintic, (0.0, 2.0), [0.0], rtol=1e-3, atol=1e-3)
    assert sol.success
    np.testing.assert_allclose(sol.y[-1, 0], 2.0**5 - 2.0**3 + 2.0, rtol=1e-13)
    t = np.linspace(0.0, 2.0, 17)
    sol = dp.solve(quartic, (0.0, 2.0), [0.0], t_eval=t, rtol=1e-3, atol=1e-3)
    np.testing.assert_allclose(sol.y[:, 0], t**4 - t**3 + t, rtol=1e-13, atol=1e-13)


def test_oscillator_converges_with_tolerance():
    w = 2.0
    t = np.linspace(0.0, 10.0, 201)
    errs, work = [], []
    for tol in (1e-4, 1e-6, 1e-8, 1e-10):
        sol = dp.solve(oscillator, (0.0, 10.0), [1.0, 0.0], [w], t_eval=t, rtol=tol, atol=tol)
        assert sol.success
        errs.append(np.max(np.abs(sol.y[:, 0] - np.cos(w * t))))
        work.append(sol.nfev)
    # the error follows the tolerance down (dense output included), the work grows
    for e0, e1 in zip(errs, errs[1:]):
        assert e1 < e0 / 20
    assert errs[-1] < 1e-8
    assert work == sorted(work)


def test_dense_output_matches_steps():
    # the same solution sampled densely or only at the end agrees at the end point
    sol_a = dp.solve(oscillator, (0.0, 7.3), [0.3, 0.7], [1.5], t_eval=np.linspace(0, 7.3, 1000), rtol=1e-9, atol=1e-12)
    sol_b = dp.solve(oscillator, (0.0, 7.3), [0.3, 0.7], [1.5], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(sol_a.y[-1], sol_b.y[-1], rtol=0, atol=1e-15)
    assert sol_a.nfev == sol_b.nfev  # output sampling does not change the steps


def test_breakpoint_restart_is_exact_and_cheaper():
    t = np.array([0.0, 0.5, 1.0, 1.5, 3.0])
    exact = np.where(t < 1.0, t, 1.0 - 2.0 * (t - 1.0))
    with_bp = dp.solve(piecewise, (0.0, 3.0), [0.0], t_eval=t, breakpoints=[1.0], rtol=1e-8, atol=1e-10)
    without = dp.solve(piecewise, (0.0, 3.0), [0.0], t_eval=t, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(with_bp.y[:, 0], exact, rtol=0, atol=1e-14)
    assert with_bp.nfev < without.nfev
    assert np.max(np.abs(without.y[:, 0] - exact)) > 1e-12  # the kink costs accuracy without the restart


def test_blow_up_fails_with_reason_and_time():
    sol = dp.solve(riccati, (0.0, 3.0), [1.0], max_abs=1e6)
    assert sol.status == dp.BLOW_UP and not sol.success and sol.reason is Reason.BLOW_UP
    assert "blew up" in sol.message and 0.99 < sol.t_reached < 1.0
    assert sol.message.endswith(Reason.BLOW_UP.hint)
    assert f"{sol.t_reached:.6g}" in sol.message


def test_nan_fails_with_reason():
    sol = dp.solve(sqrt_field, (0.0, 3.0), [0.0])
    assert sol.status == dp.NON_FINITE and sol.reason is Reason.NON_FINITE
    assert "NaN" in sol.message and abs(sol.t_reached - 1.0) < 1e-6


def test_step_budget():
    sol = dp.solve(oscillator, (0.0, 1000.0), [1.0, 0.0], [1.0], max_steps=50)
    assert sol.status == dp.MAX_STEPS and sol.nstep == 50 and sol.reason is Reason.MAX_STEPS
    assert "maximum number of steps" in sol.message and Reason.MAX_STEPS.hint in sol.message


@jit
def _cut_driver(t_cut, rtol):
    # y' = cos(t): integrate to 2 with an event at t_cut, after which the field changes to y' = 0
    W, wf, wi = dp.workspace(1)
    t_out = np.array([0.0, t_cut, 2.0])
    y_out = np.full((3, 1), np.nan)
    bp = np.full(1, np.inf)
    dp.start(W, wf, wi, 0.0, 2.0, np.zeros(1), rtol, np.full(1, 1e-12), 0.0, 0.0, 10000, 1e9)
    switched = False
    while True:
        task = dp.prepare(W, wf, wi, bp)
        if task == dp.NEED_RHS:
            W[wi[dp.SLOT], 0] = 0.0 if switched else math.cos(wf[dp.T_EVAL])
        elif task == dp.STEP:
            for s in range(1, 7):
                dp.stage(W, wf, wi, s)
                W[dp.K0 + s, 0] = 0.0 if switched else math.cos(wf[dp.T_EVAL])
            if dp.finish(W, wf, wi):
                if not switched and wf[dp.T_NEW] > t_cut:
                    dp.cut(W, wf, wi, t_cut, t_out, y_out)
                    switched = True
                dp.commit(W, wf, wi, t_out, y_out)
        else:
            break
    return y_out[:, 0], wi[dp.STATUS], wi[dp.N_CUTS]


def test_cut_at_event_restarts_there():
    y, status, ncut = _cut_driver(0.731, 1e-10)
    assert status == dp.SUCCESS and ncut == 1
    np.testing.assert_allclose(y, [0.0, math.sin(0.731), math.sin(0.731)], atol=1e-9)


def test_bad_span_is_refused():
    with pytest.raises(ValueError, match="t_end > t0"):
        dp.solve(oscillator, (1.0, 1.0), [1.0, 0.0], [1.0])


def test_status_codes_are_the_reasons():
    for code, reason in (
        (dp.SUCCESS, Reason.SUCCESS),
        (dp.MAX_STEPS, Reason.MAX_STEPS),
        (dp.STEP_UNDERFLOW, Reason.STEP_UNDERFLOW),
        (dp.NON_FINITE, Reason.NON_FINITE),
        (dp.BLOW_UP, Reason.BLOW_UP),
    ):
        assert code == int(reason) and dp.reason_of(code) is reason
    assert dp.reason_of(dp.RUNNING) is Reason.SOLVER_ERROR
    assert dp.status_message(dp.SUCCESS, 1.0) == "success"
    msg = dp.status_message(dp.STEP_UNDERFLOW, 1.25)
    assert msg.startswith("step size underflow at t = 1.25 s") and msg.endswith(Reason.STEP_UNDERFLOW.hint)
    assert dp.status_message(dp.STEP_UNDERFLOW, 1.25, hint=False) == "step size underflow at t = 1.25 s"


def test_every_compiled_function_follows_the_numba_policy():
    from numba.core.registry import CPUDispatcher

    from aquarom.integrate.numba_settings import JIT_OPTIONS

    found = [v for v in vars(dp).values() if isinstance(v, CPUDispatcher)]
    assert len(found) >= 10
    for f in found:
        # the policy: no fastmath, or fused multiply-add alone (NaN and inf stay meaningful)
        assert set(f.targetoptions.get("fastmath") or ()) <= {"contract"}, f
        assert f.targetoptions.get("nogil") and f.targetoptions.get("error_model") == JIT_OPTIONS["error_model"]
        if f is not dp._drive:  # it takes a compiled function as an argument: numba cannot cache it
            assert f._cache.__class__.__name__ == "FunctionCache", f


def test_contract_kernels_keep_nan_and_inf():
    """kernel(contract=True) (fused multiply-add) must not let LLVM assume away NaN or inf."""
    import math

    from aquarom.integrate.numba_settings import kernel

    @kernel(contract=True, cache=False)
    def detect(x: float, y: float) -> int:
        z = x * y + 1.0
        return 1 if z != z else (2 if abs(z) == math.inf else 0)

    assert detect(math.nan, 1.0) == 1
    assert detect(1e308, 10.0) == 2
    assert detect(2.0, 3.0) == 0
    with pytest.raises(ValueError, match="fastmath"):
        kernel(fastmath=True)
