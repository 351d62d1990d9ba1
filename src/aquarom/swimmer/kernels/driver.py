"""The driver loop: integrate simulations of every model with the compiled Dormand-Prince 5(4).

:func:`run_batch_hybrid` / :func:`run_hybrid` integrate the hybrid SC+PF and Lighthill models
(:mod:`~.hybrid`) with the SC model's motor-limit events and metrics (they share its state).

:func:`run_batch` integrates any number of simulations of either model (slender cylinder or
potential flow) for any gait, reading the gait as data (a per-joint table, see
:mod:`aquarom.swimmer.gaits`), so that numba compiles it once and caches it on disk. The
single-simulation path calls it with one simulation and keeps the trajectory; the batch path
calls it from a thread pool (the GIL is released) over chunks of simulations.

Gait corners are breakpoints of the integrator (it restarts there); the motor limit switching
on and off is an event (:mod:`aquarom.swimmer.kernels.sc`).
"""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np

from ...integrate import dopri5 as dp
from ...integrate.numba_settings import kernel
from . import chain, common, hybrid, pf, sc, sc3
from .chain import alloc_ws
from .common import fast_pd_torque, gait_eval, leaf, motor_torque, segment_lines, torque_mode
from .hybrid import cp_offsets, heading_map, hybrid_rhs
from .layout import GAIT, INFO, KIND_BUEHLER, KIND_PPOLY, METRIC, MODEL_SC, MOTOR_NONE, PARAM, SOURCE_ID
from .pf import pf_rhs
from .sc import sc_locate_switch, sc_rhs, sc_set_modes
from .sc3 import sc_rhs3


@kernel(contract=True)
def built_from() -> int:
    """The :data:`~aquarom.swimmer.kernels.layout.SOURCE_ID` this module was compiled with."""
    return SOURCE_ID


@kernel(contract=True)
def _n_states(model: int, n_links: int) -> int:
    """State size: SC ``[q, qdot, W+, W, E_drag]`` = 2(N+2)+3; PF ``[x, y, theta]`` = 3."""
    return 2 * (n_links + 2) + 3 if model == MODEL_SC else 3


@kernel(contract=True)
def uniform_grid(t_end: float, n_out: int) -> np.ndarray:
    """``n_out`` equally spaced times [s] from 0 to ``t_end`` (the last exactly ``t_end``).

    Parameters
    ----------
    t_end:
        End of the simulation [s].
    n_out:
        Number of samples [-] (at least 2).
    """
    t = np.empty(n_out)
    for k in range(n_out):
        t[k] = t_end * k / (n_out - 1)
    t[n_out - 1] = t_end
    return t


@leaf
def initial_state(
    model: int, P: np.ndarray, G: np.ndarray, ppk: np.ndarray, ppc: np.ndarray, bp: np.ndarray, y0: np.ndarray
) -> None:
    """Start at the origin, heading 0, joints at the commanded angles, at rest.

    Parameters
    ----------
    model:
        Model code [-]: :data:`~.layout.MODEL_SC` or :data:`~.layout.MODEL_PF`.
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].
    G, ppk, ppc:
        The gait as data (see :func:`~.common.gait_eval`): joint table (SI), knot times [s], cubic
        coefficients [rad, rad/s, rad/s^2, rad/s^3].
    bp:
        The gait's breakpoints [s] (:func:`gait_breakpoints`).
    y0:
        Output: the initial state [SI: m, rad, m/s, rad/s, J], overwritten.
    """
    N = int(P[PARAM.n_links])
    for k in range(y0.size):
        y0[k] = 0.0
    if model == MODEL_SC:
        tp = 0.5 * (bp[0] if bp.size > 0 and bp[0] < 1e300 else 0.0)
        for j in range(N - 1):
            th, _, _ = gait_eval(G, ppk, ppc, j, 0.0, tp)
            y0[3 + j] = th


#: slots of the motor-limit events' state (:func:`motor_events_start`, :func:`motor_events`)
EV_LAST_CUT = 0  # time of the last cut [s]
EV_ZENO = 1  # cuts in a row at the same time [-]
EV_ON = 2  # 1 while the events are on, 0 once off [-]
N_EV = 3


@leaf
def motor_events_start(P: np.ndarray, ev: np.ndarray) -> None:
    """Reset the events' state ``ev`` (:data:`N_EV` slots): no cut yet, on unless the motor is unlimited.

    Parameters
    ----------
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].
    ev:
        Output: the events' state (last cut [s], zeno count [-], on flag [-]).
    """
    ev[EV_LAST_CUT] = -math.inf
    ev[EV_ZENO] = 0.0
    ev[EV_ON] = 1.0 if int(P[PARAM.motor]) != MOTOR_NONE else 0.0


@leaf
def sc_fresh_modes(
    W: np.ndarray,
    wf: np.ndarray,
    wi: np.ndarray,
    P: np.ndarray,
    G: np.ndarray,
    ppk: np.ndarray,
    ppc: np.ndarray,
    modes: np.ndarray,
    lines: np.ndarray,
) -> None:
    """On a fresh derivative at a start or breakpoint (not after a cut): find every joint's motor branch
    again and the segment's joint lines.

    Parameters
    ----------
    W, wf, wi:
        The integrator's work arrays, a derivative requested (state in SI, times [s], counters [-]).
    P, G, ppk, ppc:
        The parameters and the gait, as for :func:`~.sc.sc_set_modes` [SI].
    modes:
        Output: the motor branch of each joint [-].
    lines:
        Output: the segment's joint lines (:func:`~.common.segment_lines`; flag [-], intercept [rad],
        rate [rad/s]).
    """
    if wi[dp.SLOT] == dp.K0 and wi[dp.RESTART] == 0:
        sc_set_modes(wf[dp.T_EVAL], W, dp.ARG, P, G, ppk, ppc, wf[dp.T_PIECE], modes)
        segment_lines(G, wf[dp.T_PIECE], lines)


@leaf
def motor_events(
    P: np.ndarray,
    G: np.ndarray,
    ppk: np.ndarray,
    ppc: np.ndarray,
    lines: np.ndarray,
    modes: np.ndarray,
    next_mode: np.ndarray,
    roots: np.ndarray,
    ev: np.ndarray,
    W: np.ndarray,
    wf: np.ndarray,
    wi: np.ndarray,
    t_out: np.ndarray,
    y_out: np.ndarray,
) -> None:
    """The SC state's motor-limit events after an accepted step (before :func:`~aquarom.integrate.dopri5.commit`).

    A joint whose branch changed over the step has its switching time located on the dense output;
    the step is cut at the first one and the joints that switch there change branch. Fifty cuts in a
    row at the same time switch the events off (the kinks are then left to the step-size control).

    Parameters
    ----------
    P, G, ppk, ppc:
        The parameters and the gait, as for :func:`~.sc.sc_set_modes` [SI].
    lines:
        The segment's joint lines (:func:`~.common.segment_lines`; flag [-], intercept [rad], rate [rad/s]).
    modes:
        The motor branch of each joint [-], updated.
    next_mode:
        Scratch ``(max(N - 1, 1),)`` int64: the branch each joint switches to [-].
    roots:
        Scratch ``(max(N - 1, 1),)``: switching times [s].
    ev:
        The events' state (:func:`motor_events_start`; last cut [s], zeno count [-], on flag [-]), updated.
    W, wf, wi:
        The integrator's work arrays after an accepted step (state in SI, times [s], counters [-]).
    t_out:
        Sorted output times [s].
    y_out:
        Output ``(len(t_out), n_states)``: the state at ``t_out`` [SI: m, rad, m/s, rad/s, J].
    """
    if ev[EV_ON] == 0.0:
        return
    N = int(P[PARAM.n_links])
    n = N + 2
    t_new = wf[dp.T_NEW]
    t_star = math.inf
    n_changed = 0
    for j in range(N - 1):
        tpd = fast_pd_torque(P, G, ppk, ppc, lines, j, t_new, wf[dp.T_PIECE], W[dp.YNEW, 3 + j], W[dp.YNEW, n + 3 + j])
        m_new = torque_mode(P, tpd, W[dp.YNEW, n + 3 + j])
        roots[j] = math.inf
        if m_new != modes[j]:
            n_changed += 1
            roots[j] = sc_locate_switch(P, G, ppk, ppc, W, wf, j, n, modes[j], m_new)
            # a branch is always left towards the unsaturated one
            next_mode[j] = m_new if modes[j] == 0 else 0
            t_star = min(t_star, roots[j])
    if n_changed > 0:
        tol_same = 1e-10 * max(1.0, abs(t_star))
        if t_star < t_new:
            if t_star - ev[EV_LAST_CUT] <= tol_same:
                ev[EV_ZENO] += 1.0
            else:
                ev[EV_ZENO] = 0.0
            ev[EV_LAST_CUT] = t_star
            if ev[EV_ZENO] > 50.0:
                # switching without progress: leave the kinks to the step-size control
                ev[EV_ON] = 0.0
            dp.cut(W, wf, wi, t_star, t_out, y_out)
        for j in range(N - 1):
            if roots[j] <= t_star + tol_same:
                modes[j] = next_mode[j]


@leaf
def fill_info(info: np.ndarray, wf: np.ndarray, wi: np.ndarray) -> int:
    """Copy the integrator's counters into ``info`` (:data:`~.layout.INFO`); return its status code.

    Parameters
    ----------
    info:
        Output: time reached [s], counts [-].
    wf, wi:
        The integrator's work arrays at the end (times [s], counters [-]).
    """
    info[INFO.t_reached] = wf[dp.T]
    info[INFO.nfev] = wi[dp.NFEV]
    info[INFO.nstep] = wi[dp.NSTEP]
    info[INFO.naccept] = wi[dp.NACCEPT]
    info[INFO.nreject] = wi[dp.NREJECT]
    info[INFO.ncut] = wi[dp.N_CUTS]
    return wi[dp.STATUS]


@kernel(contract=True)
def run_one(
    model: int,
    P: np.ndarray,
    G: np.ndarray,
    ppk: np.ndarray,
    ppc: np.ndarray,
    t_end: float,
    bp: np.ndarray,
    t_out: np.ndarray,
    rtol: float,
    atol: float,
    h0: float,
    hmax: float,
    max_steps: int,
    max_abs: float,
    y_out: np.ndarray,
    info: np.ndarray,
) -> int:
    """Integrate one simulation; fill ``y_out`` at ``t_out``; return the status code.

    SC: the motor clip is handled as events -- between switches every joint stays on one
    branch of the clip (the vector field is smooth there), a step that crosses a switch is
    cut at the switching time (located on the dense output) and the integration restarts.

    Parameters
    ----------
    model:
        Model code [-]: :data:`~.layout.MODEL_SC` or :data:`~.layout.MODEL_PF`.
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].
    G, ppk, ppc:
        The gait as data (see :func:`~.common.gait_eval`): joint table (SI), knot times [s], cubic
        coefficients [rad, rad/s, rad/s^2, rad/s^3].
    t_end:
        End of the simulation [s].
    bp:
        The gait's breakpoints [s] (:func:`gait_breakpoints`).
    t_out:
        Sorted output times [s] in ``[0, t_end]``.
    rtol:
        Relative tolerance [-].
    atol:
        Absolute tolerance, the same for every state [each state's own SI unit: m, rad, m/s,
        rad/s, J]; the positive work is left out of the error control.
    h0:
        First step [s] (``<= 0``: chosen automatically).
    hmax:
        Largest step [s] (``<= 0``: no limit).
    max_steps:
        Step budget [-].
    max_abs:
        Blow-up threshold on ``max |y_i|`` [SI units of the state].
    y_out:
        Output ``(len(t_out), n_states)``: the state at ``t_out`` [SI: m, rad, m/s, rad/s, J].
    info:
        Output: the solver counters, :data:`~.layout.INFO` (time reached [s], counts).
    """
    ns = _n_states(model, int(P[PARAM.n_links]))
    y0 = np.zeros(ns)
    initial_state(model, P, G, ppk, ppc, bp, y0)
    modes_out = np.zeros(max(int(P[PARAM.n_links]) - 1, 1), dtype=np.int64)
    return run_from(
        model,
        P,
        G,
        ppk,
        ppc,
        0.0,
        y0,
        t_end,
        bp,
        t_out,
        rtol,
        atol,
        h0,
        hmax,
        max_steps,
        max_abs,
        y_out,
        info,
        modes_out,
    )


@kernel(contract=True)
def run_from(
    model: int,
    P: np.ndarray,
    G: np.ndarray,
    ppk: np.ndarray,
    ppc: np.ndarray,
    t0: float,
    y0: np.ndarray,
    t_end: float,
    bp: np.ndarray,
    t_out: np.ndarray,
    rtol: float,
    atol: float,
    h0: float,
    hmax: float,
    max_steps: int,
    max_abs: float,
    y_out: np.ndarray,
    info: np.ndarray,
    modes_out: np.ndarray,
) -> int:
    """:func:`run_one` from the state ``y0`` at time ``t0`` (not from rest at the origin at 0).

    The environments (:mod:`aquarom.envs`) step a swimmer one control period at a time with it;
    the motor-limit branches are found again from the state at ``t0`` (as at a breakpoint), so
    running ``[t0, t1]`` then ``[t1, t2]`` equals one run over ``[t0, t2]`` with a breakpoint at
    ``t1``.

    Parameters
    ----------
    model, P, G, ppk, ppc, t_end, bp, t_out, rtol, atol, h0, hmax, max_steps, max_abs, y_out, info:
        As for :func:`run_one` (SI; ``t_out`` within ``[t0, t_end]`` [s]).
    t0:
        Start time [s].
    y0:
        The state at ``t0``, read only [SI: m, rad, m/s, rad/s, J].
    modes_out:
        Output: each joint's motor-limit branch at the end [-] (0 free, -1/+1 on the lower/upper
        limit; SC only).
    """
    N = int(P[PARAM.n_links])
    ns = _n_states(model, N)
    W, wf, wi = dp.workspace(ns)
    S, M, Lf = alloc_ws(N)
    nj = max(N - 1, 1)
    return _run_from_ws(
        model,
        P,
        G,
        ppk,
        ppc,
        t0,
        y0,
        t_end,
        bp,
        t_out,
        rtol,
        atol,
        h0,
        hmax,
        max_steps,
        max_abs,
        y_out,
        info,
        modes_out,
        W,
        wf,
        wi,
        np.empty(ns),
        S,
        M,
        Lf,
        np.zeros(nj, dtype=np.int64),
        np.zeros((nj, 3)),
        np.zeros(nj, dtype=np.int64),
        np.zeros(nj),
        np.zeros(N_EV),
        False,
    )


@kernel(contract=True)
def _run_from_ws(
    model: int,
    P: np.ndarray,
    G: np.ndarray,
    ppk: np.ndarray,
    ppc: np.ndarray,
    t0: float,
    y0: np.ndarray,
    t_end: float,
    bp: np.ndarray,
    t_out: np.ndarray,
    rtol: float,
    atol: float,
    h0: float,
    hmax: float,
    max_steps: int,
    max_abs: float,
    y_out: np.ndarray,
    info: np.ndarray,
    modes_out: np.ndarray,
    W: np.ndarray,
    wf: np.ndarray,
    wi: np.ndarray,
    atol_arr: np.ndarray,
    S: np.ndarray,
    M: np.ndarray,
    Lf: np.ndarray,
    modes: np.ndarray,
    lines: np.ndarray,
    next_mode: np.ndarray,
    roots: np.ndarray,
    ev: np.ndarray,
    fresh_after_cut: bool,
) -> int:
    """:func:`run_from` in caller-owned work arrays (the environments' step reuses them).

    Every work array is (re)initialised here, so the result does not depend on what they held.

    Parameters
    ----------
    model, P, G, ppk, ppc, t0, y0, t_end, bp, t_out, rtol, atol, h0, hmax, max_steps, max_abs, y_out, info, modes_out:
        As for :func:`run_from` (SI).
    W, wf, wi:
        The integrator's work arrays (:func:`aquarom.integrate.dopri5.workspace` of ``n_states``)
        [units of the state, of time, and counters].
    atol_arr:
        Scratch ``(n_states,)``: the absolute tolerance per state [each state's own SI unit].
    S, M, Lf:
        The generic SC path's scratch (:func:`~.chain.alloc_ws`) [SI, mixed].
    modes, next_mode:
        Scratch ``(max(N - 1, 1),)`` int64: motor-limit branches [-].
    lines:
        Scratch ``(max(N - 1, 1), 3)``: the gait's segment lines (flag [-], intercept [rad], rate [rad/s]).
    roots:
        Scratch ``(max(N - 1, 1),)``: switching times [s].
    ev:
        Scratch ``(N_EV,)``: the motor-limit events' state (:func:`motor_events_start`; a time [s],
        a count [-], a flag [-]).
    fresh_after_cut:
        Choose the first step after each motor-limit switch afresh
        (:func:`aquarom.integrate.dopri5.set_fresh_after_cut`) [-]; :func:`run_from` continues.
    """
    N = int(P[PARAM.n_links])
    n = N + 2
    ns = _n_states(model, N)
    for k in range(ns):
        atol_arr[k] = atol
    S[:, :] = 0.0
    M[:, :] = 0.0
    Lf[:, :] = 0.0
    modes[:] = 0
    lines[:, :] = 0.0
    next_mode[:] = 0
    roots[:] = 0.0
    if model == MODEL_SC:
        # the positive work integrates a kinked power: kept out of the error control
        atol_arr[2 * n] = math.inf
        motor_events_start(P, ev)
        # the scalar three-link path has the default equations only (Kirchhoff, point drag)
        fast3 = (
            N == 3
            and P[PARAM.generic] == 0.0
            and P[PARAM.added_mass_form] == 0.0
            and P[PARAM.transverse_drag] == 0.0
            and P[PARAM.added_mass_origin] == 0.0
        )
        dp.start(W, wf, wi, t0, t_end, y0, rtol, atol_arr, h0, hmax, max_steps, max_abs)
        dp.set_fresh_after_cut(wi, fresh_after_cut)
        while True:
            task = dp.prepare(W, wf, wi, bp)
            if task == dp.NEED_RHS:
                sc_fresh_modes(W, wf, wi, P, G, ppk, ppc, modes, lines)
                if fast3:
                    sc_rhs3(wf[dp.T_EVAL], W, dp.ARG, wi[dp.SLOT], P, G, ppk, ppc, wf[dp.T_PIECE], modes, lines)
                else:
                    sc_rhs(wf[dp.T_EVAL], W, dp.ARG, wi[dp.SLOT], P, G, ppk, ppc, wf[dp.T_PIECE], S, M, Lf, modes)
            elif task == dp.STEP:
                for st in range(1, 7):
                    dp.stage(W, wf, wi, st)
                    if fast3:
                        sc_rhs3(wf[dp.T_EVAL], W, dp.ARG, dp.K0 + st, P, G, ppk, ppc, wf[dp.T_PIECE], modes, lines)
                    else:
                        sc_rhs(wf[dp.T_EVAL], W, dp.ARG, dp.K0 + st, P, G, ppk, ppc, wf[dp.T_PIECE], S, M, Lf, modes)
                if not dp.finish(W, wf, wi):
                    continue
                motor_events(P, G, ppk, ppc, lines, modes, next_mode, roots, ev, W, wf, wi, t_out, y_out)
                dp.commit(W, wf, wi, t_out, y_out)
            else:
                break
    else:
        dp.start(W, wf, wi, t0, t_end, y0, rtol, atol_arr, h0, hmax, max_steps, max_abs)
        while True:
            task = dp.prepare(W, wf, wi, bp)
            if task == dp.NEED_RHS:
                pf_rhs(wf[dp.T_EVAL], W, dp.ARG, wi[dp.SLOT], P, G, ppk, ppc, wf[dp.T_PIECE], S, M, Lf)
            elif task == dp.STEP:
                for st in range(1, 7):
                    dp.stage(W, wf, wi, st)
                    pf_rhs(wf[dp.T_EVAL], W, dp.ARG, dp.K0 + st, P, G, ppk, ppc, wf[dp.T_PIECE], S, M, Lf)
                if dp.finish(W, wf, wi):
                    dp.commit(W, wf, wi, t_out, y_out)
            else:
                break
    for j in range(min(N - 1, modes_out.size)):
        modes_out[j] = modes[j] if model == MODEL_SC else 0
    return fill_info(info, wf, wi)


@leaf
def piece_of(bp: np.ndarray, t: float, t_end: float, k: int) -> tuple[float, int]:
    """Midpoint [s] of the breakpoint segment that starts at or before ``t`` (pointer ``k`` advances).

    At a breakpoint the segment that *starts* there is chosen (right limit).

    Parameters
    ----------
    bp:
        Sorted breakpoints [s].
    t:
        Time [s].
    t_end:
        End of the simulation [s].
    k:
        Index into ``bp`` to search from; the advanced index is returned with the midpoint.
    """
    while k < bp.size and bp[k] <= t:
        k += 1
    lo = bp[k - 1] if k > 0 else 0.0
    hi = bp[k] if k < bp.size else t_end
    if hi > t_end or hi <= lo:
        hi = t_end if t_end > lo else lo + 1.0
    return 0.5 * (lo + hi), k


@kernel(contract=True)
def metrics(
    model: int,
    P: np.ndarray,
    G: np.ndarray,
    ppk: np.ndarray,
    ppc: np.ndarray,
    t_out: np.ndarray,
    y_out: np.ndarray,
    bp: np.ndarray,
    strokes: float,
    sps: int,
    out: np.ndarray,
) -> None:
    """Metrics of a finished simulation from its samples, into ``out`` (columns :data:`~.layout.METRIC`).

    Parameters
    ----------
    model:
        Model code [-]: :data:`~.layout.MODEL_SC` or :data:`~.layout.MODEL_PF`.
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].
    G, ppk, ppc:
        The gait as data (see :func:`~.common.gait_eval`): joint table (SI), knot times [s], cubic
        coefficients [rad, rad/s, rad/s^2, rad/s^3].
    t_out:
        Sample times [s], from 0 to the end of the run.
    y_out:
        The state at ``t_out`` [SI: m, rad, m/s, rad/s, J].
    bp:
        The gait's breakpoints [s].
    strokes:
        Number of strokes the run lasted [-] (may be fractional).
    sps:
        Samples per stroke [-].
    out:
        Output: one value per :data:`~.layout.METRIC` column [SI], each in the unit its name ends
        with (``_m``, ``_s``, ``_rad``, ``_j``, ...; the Reynolds number and cost of transport are
        dimensionless).
    """
    N = int(P[PARAM.n_links])
    n = N + 2
    m = t_out.size
    last = m - 1
    x1 = y_out[last, 0]
    y1 = y_out[last, 1]
    th1 = y_out[last, 2]
    t_end = t_out[last]
    disp = math.hypot(x1, y1)
    out[METRIC.forward_displacement_m] = x1
    out[METRIC.lateral_displacement_m] = y1
    out[METRIC.displacement_m] = disp
    out[METRIC.direction_rad] = math.atan2(y1, x1) if disp > 0.0 else 0.0
    out[METRIC.mean_speed_m_s] = disp / t_end
    k0 = last - sps
    if k0 >= 0:
        dx = x1 - y_out[k0, 0]
        dyy = y1 - y_out[k0, 1]
        out[METRIC.last_stroke_speed_m_s] = math.hypot(dx, dyy) / (t_end - t_out[k0])
    else:
        out[METRIC.last_stroke_speed_m_s] = math.nan
    out[METRIC.heading_change_rad] = th1 - y_out[0, 2]
    out[METRIC.heading_change_per_stroke_rad] = out[METRIC.heading_change_rad] / strokes
    out[METRIC.reynolds] = out[METRIC.mean_speed_m_s] * P[PARAM.total_length] / P[PARAM.kinematic_viscosity]
    out[METRIC.duration_s] = t_end
    if model == MODEL_SC:
        peak_tau = 0.0
        peak_pow = 0.0
        maxj = 0.0
        k = 0
        lines = np.zeros((max(N - 1, 1), 3))
        tp_last = -1.0
        for s in range(m):
            tp, k = piece_of(bp, t_out[s], t_end, k)
            if tp != tp_last:
                segment_lines(G, tp, lines)
                tp_last = tp
            pw = 0.0
            for j in range(N - 1):
                phi = y_out[s, 3 + j]
                phid = y_out[s, n + 3 + j]
                tj = motor_torque(fast_pd_torque(P, G, ppk, ppc, lines, j, t_out[s], tp, phi, phid), phid, P)
                peak_tau = max(peak_tau, abs(tj))
                p = tj * phid
                if p > 0.0:
                    pw += p
                maxj = max(maxj, abs(phi))
            peak_pow = max(peak_pow, pw)
        out[METRIC.peak_torque_n_m] = peak_tau
        out[METRIC.peak_power_w] = peak_pow
        out[METRIC.positive_work_j] = y_out[last, 2 * n]
        out[METRIC.net_work_j] = y_out[last, 2 * n + 1]
        out[METRIC.drag_dissipation_j] = y_out[last, 2 * n + 2]
        out[METRIC.cost_of_transport] = (
            out[METRIC.positive_work_j] / (P[PARAM.total_mass] * P[PARAM.gravity] * disp) if disp > 0.0 else math.inf
        )
        out[METRIC.max_joint_angle_rad] = maxj
    else:
        out[METRIC.peak_torque_n_m] = math.nan
        out[METRIC.peak_power_w] = math.nan
        out[METRIC.positive_work_j] = math.nan
        out[METRIC.net_work_j] = math.nan
        out[METRIC.drag_dissipation_j] = math.nan
        out[METRIC.cost_of_transport] = math.nan
        maxj = 0.0
        k = 0
        for s in range(m):
            tp, k = piece_of(bp, t_out[s], t_end, k)
            for j in range(N - 1):
                th, _, _ = gait_eval(G, ppk, ppc, j, t_out[s], tp)
                maxj = max(maxj, abs(th))
        out[METRIC.max_joint_angle_rad] = maxj


@kernel(contract=True)
def gait_breakpoints(G: np.ndarray, ppk: np.ndarray, t_end: float) -> np.ndarray:
    """Sorted times [s] in ``(0, t_end)`` where the gait's commanded rate jumps.

    The Buehler clock's two corners per stroke of every joint that moves, and the
    samples of a linearly interpolated trajectory; none for sinusoids and splines.
    (The compiled twin of :meth:`Gait.breakpoints`; tests compare the two.)

    Parameters
    ----------
    G:
        The gait's joint table (see :func:`~.common.gait_eval`) [mixed units, SI].
    ppk:
        Knot times of a piecewise-cubic gait [s].
    t_end:
        End of the simulation [s].
    """
    nj = G.shape[0]
    cap = 0
    for j in range(nj):
        kind = G[j, GAIT.kind]
        if kind == KIND_BUEHLER and G[j, GAIT.a] != G[j, GAIT.b]:
            cap += 2 * (int(t_end * G[j, GAIT.inv_period]) + 4)
        elif kind == KIND_PPOLY and G[j, GAIT.duty] == 1.0:
            nk = int(G[j, GAIT.n_knots])
            reps = int(t_end / G[j, GAIT.period]) + 2 if G[j, GAIT.periodic] == 1.0 else 1
            cap += nk * reps
    buf = np.empty(max(cap, 1))
    m = 0
    for j in range(nj):
        kind = G[j, GAIT.kind]
        if kind == KIND_BUEHLER and G[j, GAIT.a] != G[j, GAIT.b]:
            T = G[j, GAIT.period]
            shift = G[j, GAIT.shift]
            k0 = math.floor(shift) - 1
            for k in range(int(t_end * G[j, GAIT.inv_period]) + 4):
                base = (k0 + k - shift) * T
                for tb in (base, base + G[j, GAIT.duty] * T):
                    if 0.0 < tb < t_end:
                        buf[m] = tb
                        m += 1
        elif kind == KIND_PPOLY and G[j, GAIT.duty] == 1.0:
            nk = int(G[j, GAIT.n_knots])
            if G[j, GAIT.periodic] == 1.0:
                T = G[j, GAIT.period]
                for r in range(int(t_end / T) + 2):
                    for k in range(nk):
                        tb = ppk[k] + r * T
                        if 0.0 < tb < t_end:
                            buf[m] = tb
                            m += 1
            else:
                for k in range(nk):
                    tb = ppk[k]
                    if 0.0 < tb < t_end:
                        buf[m] = tb
                        m += 1
    srt = np.sort(buf[:m])
    out = np.empty(m)
    c = 0
    tol = 1e-12 * max(1.0, t_end)
    for k in range(m):
        if srt[k] >= t_end - tol or srt[k] <= tol:
            continue
        if c == 0 or srt[k] - out[c - 1] > tol:
            out[c] = srt[k]
            c += 1
    return out[:c].copy()


@kernel(contract=True)
def _batch_scratch(y_keep: np.ndarray, n_out_all: np.ndarray, lo: int, hi: int, ns: int) -> np.ndarray:
    """The batch's one output buffer when it keeps no trajectory (else empty): ``(max n_out, ns)``."""
    n_max = 1
    for i in range(lo, hi):
        n_max = max(n_max, n_out_all[i])
    return np.empty((0 if y_keep.shape[0] > 0 else n_max, ns))


@kernel(contract=True)
def _batch_outputs(
    y_keep: np.ndarray, scratch: np.ndarray, k: int, t_end: float, n_out: int
) -> tuple[np.ndarray, np.ndarray]:
    """The output times and samples of a batch's ``k``-th simulation (its kept trajectory, NaN, or the scratch)."""
    t_out = uniform_grid(t_end, n_out)
    if y_keep.shape[0] > 0:
        y_out = y_keep[k]
        for r in range(n_out):
            for c in range(y_out.shape[1]):
                y_out[r, c] = math.nan
        return t_out, y_out
    return t_out, scratch[:n_out]


@kernel(contract=True)
def run_batch(
    lo: int,
    hi: int,
    model: int,
    P_all: np.ndarray,
    G_all: np.ndarray,
    ppk_all: np.ndarray,
    ppc_all: np.ndarray,
    t_end_all: np.ndarray,
    n_out_all: np.ndarray,
    strokes_all: np.ndarray,
    sps: int,
    rtol: float,
    atol: float,
    h0: float,
    hmax: float,
    max_steps: int,
    max_abs: float,
    metrics_out: np.ndarray,
    status_out: np.ndarray,
    info_out: np.ndarray,
    y_keep: np.ndarray,
) -> None:
    """Simulations ``lo`` to ``hi - 1``: simulation ``i`` runs to ``t_end_all[i]`` with ``n_out_all[i]``
    output samples (``sps`` per stroke; ``strokes_all[i]`` strokes, maybe fractional).

    ``y_keep`` (``(k, n_out, n_states)``, k = 0 or hi-lo) keeps the trajectories, NaN after a
    failure; without it the samples go to one scratch buffer (the simulations share their number of
    links) that only the metrics of a successful run read.

    Parameters
    ----------
    lo, hi:
        The range of simulations to run (indices) [-].
    model:
        Model code [-]: :data:`~.layout.MODEL_SC` or :data:`~.layout.MODEL_PF`.
    P_all:
        One parameter vector :data:`~.layout.PARAM` per simulation [SI, each slot in its own unit].
    G_all, ppk_all, ppc_all:
        One gait per simulation (see :func:`~.common.gait_eval`): joint tables (SI), knot times [s],
        cubic coefficients [rad, rad/s, rad/s^2, rad/s^3].
    t_end_all:
        End of each simulation [s].
    n_out_all:
        Output samples of each simulation [-].
    strokes_all:
        Strokes of each simulation [-] (may be fractional).
    sps:
        Samples per stroke [-].
    rtol:
        Relative tolerance [-].
    atol:
        Absolute tolerance [each state's own SI unit: m, rad, m/s, rad/s, J].
    h0:
        First step [s] (``<= 0``: chosen automatically).
    hmax:
        Largest step [s] (``<= 0``: no limit).
    max_steps:
        Step budget per simulation [-].
    max_abs:
        Blow-up threshold on ``max |y_i|`` [SI units of the state].
    metrics_out:
        Output: one row of :data:`~.layout.METRIC` columns per simulation [SI, each in the unit its
        name ends with], NaN after a failure.
    status_out:
        Output: the status code of each simulation [-] (:class:`~aquarom.results.Reason` values).
    info_out:
        Output: one row of solver counters :data:`~.layout.INFO` per simulation (time reached [s],
        counts).
    y_keep:
        Output trajectories [SI: m, rad, m/s, rad/s, J], or an empty ``(0, ...)`` array to keep none.
    """
    ns = _n_states(model, int(P_all[lo, PARAM.n_links])) if hi > lo else 1
    scratch = _batch_scratch(y_keep, n_out_all, lo, hi, ns)
    for i in range(lo, hi):
        P = P_all[i]
        t_out, y_out = _batch_outputs(y_keep, scratch, i - lo, t_end_all[i], n_out_all[i])
        info = info_out[i]
        bp = gait_breakpoints(G_all[i], ppk_all[i], t_end_all[i])
        st = run_one(
            model,
            P,
            G_all[i],
            ppk_all[i],
            ppc_all[i],
            t_end_all[i],
            bp,
            t_out,
            rtol,
            atol,
            h0,
            hmax,
            max_steps,
            max_abs,
            y_out,
            info,
        )
        status_out[i] = st
        if st == dp.SUCCESS:
            metrics(model, P, G_all[i], ppk_all[i], ppc_all[i], t_out, y_out, bp, strokes_all[i], sps, metrics_out[i])
        else:
            metrics_out[i, :] = math.nan


@kernel(contract=True)
def step_batch(
    model: int,
    P_all: np.ndarray,
    G_all: np.ndarray,
    ppk_all: np.ndarray,
    ppc_all: np.ndarray,
    active: np.ndarray,
    t0_all: np.ndarray,
    dt: float,
    y_all: np.ndarray,
    rtol: float,
    atol: float,
    h0: float,
    hmax: float,
    max_steps: int,
    max_abs: float,
    status_out: np.ndarray,
    info_out: np.ndarray,
    modes_out: np.ndarray,
    fresh_after_cut: bool,
) -> None:
    """Advance each active simulation ``i`` from ``t0_all[i]`` by ``dt`` in place (the environments' step).

    Each simulation has its own input over the step (its gait ``G_all[i]``, ``ppk_all[i]``,
    ``ppc_all[i]``; one piece); the step is one :func:`run_from` with a breakpoint at both ends
    (:func:`_run_from_ws` in work arrays allocated once per call, not once per simulation).

    Parameters
    ----------
    model:
        Model code [-]: :data:`~.layout.MODEL_SC` or :data:`~.layout.MODEL_PF`.
    P_all:
        One parameter vector :data:`~.layout.PARAM` per simulation [SI, each slot in its own unit].
    G_all, ppk_all, ppc_all:
        One input per simulation (see :func:`~.common.gait_eval`): joint tables (SI), knot times [s],
        cubic coefficients [rad, rad/s, rad/s^2, rad/s^3].
    active:
        Which simulations to advance [-] (1 yes, 0 left as they are).
    t0_all:
        Start time of each simulation's step [s].
    dt:
        The step [s].
    y_all:
        The states, ``(n, n_states)``, overwritten with the states at ``t0 + dt`` [SI: m, rad, m/s,
        rad/s, J].
    rtol:
        Relative tolerance [-].
    atol:
        Absolute tolerance [each state's own SI unit: m, rad, m/s, rad/s, J].
    h0:
        First step [s] (``<= 0``: chosen automatically).
    hmax:
        Largest step [s] (``<= 0``: no limit).
    max_steps:
        Step budget per simulation and step [-].
    max_abs:
        Blow-up threshold on ``max |y_i|`` [SI units of the state].
    status_out:
        Output: the status code of each simulation [-] (:class:`~aquarom.results.Reason` values).
    info_out:
        Output: solver counters :data:`~.layout.INFO` per simulation (time reached [s], counts).
    modes_out:
        Output: each joint's motor-limit branch at the end of the step [-], ``(n, n_joints)``.
    fresh_after_cut:
        Choose the first step after each motor-limit switch afresh instead of continuing with the
        proposed one (:func:`aquarom.integrate.dopri5.set_fresh_after_cut`) [-].
    """
    ns = y_all.shape[1]
    N = int(P_all[0, PARAM.n_links]) if y_all.shape[0] > 0 else 3
    nj = max(N - 1, 1)
    y_out = np.empty((1, ns))
    t_out = np.empty(1)
    bp = np.empty(2)
    y0 = np.empty(ns)
    W, wf, wi = dp.workspace(ns)
    S, M, Lf = alloc_ws(N)
    atol_arr = np.empty(ns)
    modes = np.zeros(nj, dtype=np.int64)
    lines = np.zeros((nj, 3))
    next_mode = np.zeros(nj, dtype=np.int64)
    roots = np.zeros(nj)
    ev = np.zeros(N_EV)
    for i in range(y_all.shape[0]):
        if active[i] == 0:
            continue
        t0 = t0_all[i]
        t1 = t0 + dt
        t_out[0] = t1
        bp[0] = t0
        bp[1] = t1
        for k in range(ns):
            y0[k] = y_all[i, k]
        st = _run_from_ws(
            model,
            P_all[i],
            G_all[i],
            ppk_all[i],
            ppc_all[i],
            t0,
            y0,
            t1,
            bp,
            t_out,
            rtol,
            atol,
            h0,
            hmax,
            max_steps,
            max_abs,
            y_out,
            info_out[i],
            modes_out[i],
            W,
            wf,
            wi,
            atol_arr,
            S,
            M,
            Lf,
            modes,
            lines,
            next_mode,
            roots,
            ev,
            fresh_after_cut,
        )
        status_out[i] = st
        for k in range(ns):
            y_all[i, k] = y_out[0, k]


# ---------------------------------------------------------------------------------------------
# the hybrid SC+PF and Lighthill models (the SC state, joints and events; their own vector field)
# ---------------------------------------------------------------------------------------------


@kernel(contract=True)
def run_hybrid(
    P: np.ndarray,
    G: np.ndarray,
    ppk: np.ndarray,
    ppc: np.ndarray,
    Mc: np.ndarray,
    TF: np.ndarray,
    iu: np.ndarray,
    t_end: float,
    bp: np.ndarray,
    t_out: np.ndarray,
    rtol: float,
    atol: float,
    h0: float,
    hmax: float,
    max_steps: int,
    max_abs: float,
    y_out: np.ndarray,
    info: np.ndarray,
) -> int:
    """Integrate one hybrid or Lighthill simulation from rest (:func:`~.hybrid.hybrid_rhs`), with the SC
    model's motor-limit events; fill ``y_out`` at ``t_out``; return the status code.

    Parameters
    ----------
    P, G, ppk, ppc, t_end, bp, t_out, rtol, atol, h0, hmax, max_steps, max_abs, y_out, info:
        As for :func:`run_one` with the SC model (SI; tolerances [-] and [SI], steps [s], counts [-]).
    Mc, TF, iu:
        The constant link-frame mass [kg, kg m, kg m^2], the coupled added-mass table [the same, per
        rad and rad^2] and its entries' positions [-] (see :func:`~.hybrid.hybrid_rhs`).
    """
    N = int(P[PARAM.n_links])
    n = N + 2
    ns = _n_states(MODEL_SC, N)
    nj = max(N - 1, 1)
    y0 = np.zeros(ns)
    initial_state(MODEL_SC, P, G, ppk, ppc, bp, y0)
    W, wf, wi = dp.workspace(ns)
    atol_arr = np.full(ns, atol)
    atol_arr[2 * n] = math.inf  # the positive work integrates a kinked power
    C = heading_map(P)
    off = cp_offsets(P)
    modes = np.zeros(nj, dtype=np.int64)
    lines = np.zeros((nj, 3))
    next_mode = np.zeros(nj, dtype=np.int64)
    roots = np.zeros(nj)
    ev = np.empty(N_EV)
    motor_events_start(P, ev)
    dp.start(W, wf, wi, 0.0, t_end, y0, rtol, atol_arr, h0, hmax, max_steps, max_abs)
    while True:
        task = dp.prepare(W, wf, wi, bp)
        if task == dp.NEED_RHS:
            sc_fresh_modes(W, wf, wi, P, G, ppk, ppc, modes, lines)
            hybrid_rhs(wf[dp.T_EVAL], W, dp.ARG, wi[dp.SLOT], P, G, ppk, ppc, wf[dp.T_PIECE], modes, Mc, TF, iu, C, off)
        elif task == dp.STEP:
            for st in range(1, 7):
                dp.stage(W, wf, wi, st)
                hybrid_rhs(
                    wf[dp.T_EVAL], W, dp.ARG, dp.K0 + st, P, G, ppk, ppc, wf[dp.T_PIECE], modes, Mc, TF, iu, C, off
                )
            if not dp.finish(W, wf, wi):
                continue
            motor_events(P, G, ppk, ppc, lines, modes, next_mode, roots, ev, W, wf, wi, t_out, y_out)
            dp.commit(W, wf, wi, t_out, y_out)
        else:
            break
    return fill_info(info, wf, wi)


@kernel(contract=True)
def run_batch_hybrid(
    lo: int,
    hi: int,
    P_all: np.ndarray,
    G_all: np.ndarray,
    ppk_all: np.ndarray,
    ppc_all: np.ndarray,
    Mc_all: np.ndarray,
    TF: np.ndarray,
    iu: np.ndarray,
    t_end_all: np.ndarray,
    n_out_all: np.ndarray,
    strokes_all: np.ndarray,
    sps: int,
    rtol: float,
    atol: float,
    h0: float,
    hmax: float,
    max_steps: int,
    max_abs: float,
    metrics_out: np.ndarray,
    status_out: np.ndarray,
    info_out: np.ndarray,
    y_keep: np.ndarray,
) -> None:
    """:func:`run_batch` for the hybrid and Lighthill models (:func:`run_hybrid`; the SC metrics).

    Parameters
    ----------
    lo, hi, P_all, G_all, ppk_all, ppc_all, t_end_all, n_out_all, strokes_all, sps, rtol, atol, h0:
        As for :func:`run_batch` with the SC model (SI; indices and counts [-], times [s]).
    hmax, max_steps, max_abs, metrics_out, status_out, info_out, y_keep:
        As for :func:`run_batch` (SI; the largest step [s], counts [-], outputs in SI).
    Mc_all:
        One constant link-frame mass ``(3N, 3N)`` per simulation [kg, kg m, kg m^2].
    TF, iu:
        The coupled added-mass table the simulations share [kg, kg m, kg m^2, per rad and rad^2] and
        its entries' positions [-] (see :func:`~.hybrid.hybrid_rhs`).
    """
    ns = _n_states(MODEL_SC, int(P_all[lo, PARAM.n_links])) if hi > lo else 1
    scratch = _batch_scratch(y_keep, n_out_all, lo, hi, ns)
    for i in range(lo, hi):
        P = P_all[i]
        t_out, y_out = _batch_outputs(y_keep, scratch, i - lo, t_end_all[i], n_out_all[i])
        info = info_out[i]
        bp = gait_breakpoints(G_all[i], ppk_all[i], t_end_all[i])
        st = run_hybrid(
            P,
            G_all[i],
            ppk_all[i],
            ppc_all[i],
            Mc_all[i],
            TF,
            iu,
            t_end_all[i],
            bp,
            t_out,
            rtol,
            atol,
            h0,
            hmax,
            max_steps,
            max_abs,
            y_out,
            info,
        )
        status_out[i] = st
        if st == dp.SUCCESS:
            metrics(
                MODEL_SC, P, G_all[i], ppk_all[i], ppc_all[i], t_out, y_out, bp, strokes_all[i], sps, metrics_out[i]
            )
        else:
            metrics_out[i, :] = math.nan


# ---------------------------------------------------------------------------------------------
# the on-disk cache: discard what was compiled from other sources
# ---------------------------------------------------------------------------------------------

#: every module of compiled swimmer kernels, callees first
MODULES: tuple[ModuleType, ...] = (common, chain, sc, sc3, pf, hybrid)


def _all_modules() -> tuple[ModuleType, ...]:
    import sys

    return (*MODULES, sys.modules[__name__])


def stale_modules() -> list[str]:
    """The kernel modules whose compiled code (loaded from numba's cache) was built from other
    sources or layouts than the current ones (:data:`~aquarom.swimmer.kernels.layout.SOURCE_ID`)."""
    from . import layout

    return [m.__name__ for m in _all_modules() if m.built_from() != layout.SOURCE_ID]


def ensure_current() -> list[str]:
    """Discard the on-disk cache of every kernel module if any of them is stale; returns the stale ones.

    numba invalidates a cached function only when its own source file changes, not when a
    function it calls from another file, or a constant it imports, does. Called once before the
    first simulation; the flushed kernels are compiled again on first use (about a minute).
    """
    from numba.core.dispatcher import Dispatcher

    stale = stale_modules()
    if stale:
        for m in _all_modules():
            for obj in vars(m).values():
                if isinstance(obj, Dispatcher) and obj.py_func.__module__ == m.__name__:
                    obj._cache.flush()
                    if obj.signatures:
                        obj.recompile()
    return stale
