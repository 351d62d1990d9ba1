"""Every compiled swimmer driver on gaits that hit the motor limit.

The drivers share one implementation of the motor-limit events (:func:`~aquarom.swimmer.kernels.driver.motor_events`),
of the counters (:func:`~aquarom.swimmer.kernels.driver.fill_info`) and of the joints' torques
(:func:`~aquarom.swimmer.kernels.common.joint_torques`); they differ only in the vector field they call.
So the single-run drivers (``run_one``, ``run_from``, ``run_hybrid``) give the batch and stepping drivers'
(``run_batch``, ``step_batch``, ``run_batch_hybrid``) outputs bit for bit, and agree with the reference
backend (numpy and solve_ivp) at the tolerances of ``tests/swimmer/test_sc.py``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from aquarom.integrate import Dopri5, ScipyIVP
from aquarom.swimmer import TRIDENT, simulate
from aquarom.swimmer.gaits import BuehlerGait, SinusoidGait
from aquarom.swimmer.kernels.layout import INFO, METRIC, MODEL_CODES, N_INFO, N_METRICS, PARAM
from aquarom.swimmer.simulate import _driver, _horizon, _Item, _n_out, _pack, _resolve

K = _driver()
SPS = 30
#: gaits that drive Trident's motors into their limit (each run cuts steps at motor switches)
GAITS: dict[str, Any] = {
    "rowing": "rowing",
    "big_sinusoid": SinusoidGait(theta_offset=0.2, theta_max=1.2, period=0.3),
    "fast_buehler": BuehlerGait(theta_offset=0.0, theta_max=1.0, period=0.4, duty=0.5),
}
OPTS = Dopri5()


def _items(params: Any, gaits: list[Any], strokes: int = 1) -> list[_Item]:
    out = []
    for g in gaits:
        p, gait = _resolve(params, g)
        t_end, count = _horizon(strokes, None, gait.period)
        out.append(_Item(p, gait, t_end, count, _n_out(count, SPS)))
    return out


def _solver_args() -> tuple[Any, ...]:
    return (OPTS.rtol, OPTS.atol, OPTS.first_step, OPTS.max_step, OPTS.max_steps, OPTS.max_abs)


def _single(model: str, pk: Any, i: int) -> tuple[int, np.ndarray, np.ndarray]:
    """Simulation ``i`` of ``pk`` through the single-run driver (``run_one`` or ``run_hybrid``)."""
    t_out = K.uniform_grid(pk.t_end[i], int(pk.n_out[i]))
    bp = K.gait_breakpoints(pk.G[i], pk.ppk[i], pk.t_end[i])
    ns = 2 * (int(pk.P[i, PARAM.n_links]) + 2) + 3 if model != "pf" else 3
    y = np.full((t_out.size, ns), np.nan)
    info = np.zeros(N_INFO)
    if model in ("hybrid", "lighthill"):
        st = K.run_hybrid(
            pk.P[i],
            pk.G[i],
            pk.ppk[i],
            pk.ppc[i],
            pk.Mc[i],
            pk.TF,
            pk.iu,
            pk.t_end[i],
            bp,
            t_out,
            *_solver_args(),
            y,
            info,
        )
    else:
        st = K.run_one(
            MODEL_CODES[model], pk.P[i], pk.G[i], pk.ppk[i], pk.ppc[i], pk.t_end[i], bp, t_out, *_solver_args(), y, info
        )
    return st, y, info


def _batch(model: str, pk: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every simulation of ``pk`` through the batch driver, trajectories kept."""
    n = pk.P.shape[0]
    ns = 2 * (int(pk.P[0, PARAM.n_links]) + 2) + 3 if model != "pf" else 3
    metrics = np.full((n, N_METRICS), np.nan)
    status = np.full(n, -1, dtype=np.int64)
    info = np.zeros((n, N_INFO))
    y_keep = np.empty((n, int(pk.n_out[0]), ns))
    tail = (pk.t_end, pk.n_out, pk.strokes, SPS, *_solver_args(), metrics, status, info, y_keep)
    if model in ("hybrid", "lighthill"):
        K.run_batch_hybrid(0, n, pk.P, pk.G, pk.ppk, pk.ppc, pk.Mc, pk.TF, pk.iu, *tail)
    else:
        K.run_batch(0, n, MODEL_CODES[model], pk.P, pk.G, pk.ppk, pk.ppc, *tail)
    return status, y_keep, info, metrics


CASES = [
    ("sc", TRIDENT),  # the three-link fast path
    ("sc", TRIDENT.replace(n_links=5)),  # the generic N-link path
    ("sc", TRIDENT.replace(motor_model="symmetric")),
    ("pf", TRIDENT),
    ("hybrid", TRIDENT.replace(pf_panels=12)),
    ("lighthill", TRIDENT),
]


@pytest.mark.parametrize(("model", "params"), CASES, ids=["sc3", "sc5", "sc3-symmetric", "pf", "hybrid", "lighthill"])
def test_single_run_equals_batch_bit_for_bit(model, params):
    gaits = list(GAITS.values())
    pk = _pack(model, _items(params, gaits))
    status, y_keep, info, metrics = _batch(model, pk)
    for i in range(len(gaits)):
        st, y, inf = _single(model, pk, i)
        assert st == status[i] == 0
        assert np.all(np.isfinite(y)) and np.array_equal(y, y_keep[i])
        assert np.array_equal(inf, info[i])
        assert np.isfinite(metrics[i, METRIC.displacement_m])  # the metrics of a success (NaN before)
        if model != "pf":
            # the motor limit was hit: steps were cut at its switches
            assert inf[INFO.ncut] > 0
    # and what simulate returns is the same run
    r = simulate(params, gaits[0], model=model, strokes=1, samples_per_stroke=SPS)
    assert np.array_equal(r.states, y_keep[0])


def test_run_from_equals_step_batch_bit_for_bit():
    """The environments' step (``step_batch``, work arrays shared across simulations) from a mid-stroke state
    on the motor limit is ``run_from`` over the same step, bit for bit; stepping the rest of the stroke in
    pieces ends where the single run with those breakpoints ends (both from the same states)."""
    gaits = list(GAITS.values())
    pk = _pack("sc", _items(TRIDENT, gaits))
    status, y_keep, _, _ = _batch("sc", pk)
    assert np.all(status == 0)
    n = len(gaits)
    k = int(pk.n_out[0]) // 3
    t0 = np.array([K.uniform_grid(pk.t_end[i], int(pk.n_out[i]))[k] for i in range(n)])
    y = np.ascontiguousarray(y_keep[:, k, :])
    dt = 0.05
    mc = MODEL_CODES["sc"]
    y_steps = y.copy()
    st_out = np.full(n, -1, dtype=np.int64)
    info_out = np.zeros((n, N_INFO))
    modes_out = np.zeros((n, 2), dtype=np.int64)
    K.step_batch(
        mc,
        pk.P,
        pk.G,
        pk.ppk,
        pk.ppc,
        np.ones(n, dtype=np.int64),
        t0,
        dt,
        y_steps,
        *_solver_args(),
        st_out,
        info_out,
        modes_out,
        False,  # continuing after a motor switch, as run_from does
    )
    assert np.all(st_out == 0)
    for i in range(n):
        y_out = np.empty((1, y.shape[1]))
        info = np.zeros(N_INFO)
        modes = np.zeros(2, dtype=np.int64)
        bp = np.array([t0[i], t0[i] + dt])
        st = K.run_from(
            mc,
            pk.P[i],
            pk.G[i],
            pk.ppk[i],
            pk.ppc[i],
            t0[i],
            y[i],
            t0[i] + dt,
            bp,
            bp[1:],
            *_solver_args(),
            y_out,
            info,
            modes,
        )
        assert st == 0
        assert np.array_equal(y_out[0], y_steps[i]) and np.array_equal(info, info_out[i])
        assert np.array_equal(modes, modes_out[i])
    # some joint ends the step on the motor limit or the step was cut at a switch
    assert np.any(modes_out != 0) or np.any(info_out[:, INFO.ncut] > 0)
    # choosing the step afresh after a switch (the environments' choice) changes only the steps after a
    # cut: the simulations without one are the same bits, the others within the tolerance's reach (its
    # effect on accuracy: tests/envs/test_swimmer_env_solver.py)
    y_fresh = y.copy()
    info_fresh = np.zeros((n, N_INFO))
    K.step_batch(
        mc, pk.P, pk.G, pk.ppk, pk.ppc, np.ones(n, dtype=np.int64), t0, dt, y_fresh, *_solver_args(),
        st_out, info_fresh, modes_out, True,
    )  # fmt: skip
    assert np.all(st_out == 0)
    cut = info_out[:, INFO.ncut] > 0
    assert cut.any() and (~cut).any()
    assert np.array_equal(y_fresh[~cut], y_steps[~cut])
    np.testing.assert_allclose(y_fresh[cut, :10], y_steps[cut, :10], rtol=0, atol=1e-6)


def test_single_run_agrees_with_the_reference_backend():
    """``run_one`` (via :func:`simulate`) on a saturating gait against numpy Newton-Euler under DOP853, at
    ``tests/swimmer/test_sc.py``'s tolerances (solve_ivp does not locate the motor switches)."""
    g = GAITS["big_sinusoid"]
    a = simulate(TRIDENT, g, strokes=1, samples_per_stroke=SPS, solver=Dopri5(rtol=1e-11, atol=1e-13))
    b = simulate(
        TRIDENT,
        g,
        strokes=1,
        samples_per_stroke=SPS,
        backend="reference",
        solver=ScipyIVP(method="DOP853", rtol=1e-10, atol=1e-12),
    )
    assert a.info["ncut"] > 0  # the motor limit was hit
    np.testing.assert_allclose(a.states[:, :5], b.states[:, :5], rtol=0, atol=2e-8)
    np.testing.assert_allclose(a.states[:, 5:10], b.states[:, 5:10], rtol=0, atol=1e-6)
    assert a.metrics["net_work_j"] == pytest.approx(b.metrics["net_work_j"], rel=1e-6, abs=1e-9)
