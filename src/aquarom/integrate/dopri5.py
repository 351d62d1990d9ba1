"""Dormand-Prince 5(4) with dense output, compiled with numba, restartable at breakpoints and events.

The method is the embedded Runge-Kutta pair of Dormand & Prince (1980) with the
step-size control (PI controller with Lund stabilisation) and the 4th-order
continuous extension of Hairer, Norsett & Wanner, *Solving Ordinary Differential
Equations I*, 2nd ed., sections II.4-II.6 (their ``DOPRI5`` code).

Use from compiled code
----------------------
The integrator is a set of small compiled helpers that a compiled driver loop
calls around its own vector field, so that the driver (and with it the vector
field) can be cached on disk by numba -- numba cannot cache a function that
receives another compiled function as an argument -- and so that the per-stage
overhead stays a few nanoseconds:

.. code-block:: python

    W, wf, wi = dopri5.workspace(n)
    dopri5.start(W, wf, wi, t0, t_end, y0, rtol, atol, h0, hmax, max_steps, max_abs)
    while True:
        task = dopri5.prepare(W, wf, wi, breakpoints)
        if task == dopri5.NEED_RHS:        # a fresh derivative (start, breakpoint, cut, first step)
            f(wf[dopri5.T_EVAL], W[dopri5.ARG], W[wi[dopri5.SLOT]])
        elif task == dopri5.STEP:          # the six stages of one trial step
            for s in range(1, 7):
                dopri5.stage(W, wf, wi, s)
                f(wf[dopri5.T_EVAL], W[dopri5.ARG], W[dopri5.K0 + s])
            if dopri5.finish(W, wf, wi):   # accepted: the step (T, T_NEW] awaits commit
                # optional: look for events on the dense output (dense_value) and
                # dopri5.cut(W, wf, wi, t_event, t_out, y_out) to end the step there
                dopri5.commit(W, wf, wi, t_out, y_out)
        else:
            break                          # FINISHED: wi[STATUS] says how
    status = wi[dopri5.STATUS]

``t_out`` (sorted times in ``[t0, t_end]``) and ``y_out`` (``(len(t_out), n)``)
receive the dense-output solution. :func:`solve` wraps this loop for any
compiled ``rhs(t, y, args, out)`` (compiled per process, not cached).

Breakpoints and events
----------------------
Breakpoints (kinks or jumps of the vector field in time, e.g. the corners of a
piecewise-linear gait) split ``[t0, t_end]`` into segments. The integrator lands
exactly on each breakpoint and restarts there with a fresh derivative, so the
error control never straddles a kink. Evaluations that fall exactly on a
breakpoint are moved a few ulps into the segment being integrated, and
``wf[T_PIECE]`` is the midpoint of the current segment: a vector field that is
piecewise smooth in time may select its piece from ``T_PIECE``. A kink in the
*state* (a switching surface) is handled by the caller as an event: it locates
the switching time on the dense output of an accepted step and :func:`cut`\\ s the
step there; the integration restarts at that time (``wi[RESTART] == 1``).

Status codes (``wi[STATUS]``): :data:`SUCCESS`, :data:`MAX_STEPS`,
:data:`STEP_UNDERFLOW`, :data:`NON_FINITE`, :data:`BLOW_UP` are the values of the
:class:`aquarom.results.Reason` members of the same names (``Reason(status)`` is the
failure cause); :func:`status_message` turns one into words ending with the remedy.

Every compiled function here goes through :func:`aquarom.integrate.numba_settings.kernel`
(no fastmath: a NaN or an overflow must stay visible to be reported).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..results import Reason
from .numba_settings import kernel

__all__ = [
    "workspace",
    "start",
    "prepare",
    "stage",
    "finish",
    "commit",
    "cut",
    "set_fresh_after_cut",
    "dense_value",
    "solve",
    "Dopri5Solution",
    "status_message",
    "NEED_RHS",
    "STEP",
    "FINISHED",
    "SUCCESS",
    "MAX_STEPS",
    "STEP_UNDERFLOW",
    "NON_FINITE",
    "BLOW_UP",
    "RUNNING",
]

# -- task codes returned by prepare ----------------------------------------------------
FINISHED = 0
NEED_RHS = 1
STEP = 2

# -- status codes: the values of aquarom.results.Reason --------------------------------
RUNNING = -1
SUCCESS = int(Reason.SUCCESS)
MAX_STEPS = int(Reason.MAX_STEPS)
STEP_UNDERFLOW = int(Reason.STEP_UNDERFLOW)
NON_FINITE = int(Reason.NON_FINITE)
BLOW_UP = int(Reason.BLOW_UP)

_STATUS_TEXT = {
    RUNNING: "integration did not finish",
    SUCCESS: "success",
    MAX_STEPS: "maximum number of steps exceeded",
    STEP_UNDERFLOW: "step size underflow",
    NON_FINITE: "non-finite state or derivative (NaN/inf)",
    BLOW_UP: "state blew up (|y| exceeded max_abs)",
}


def reason_of(code: int) -> Reason:
    """The :class:`~aquarom.results.Reason` of a status code (a run that did not finish: solver error)."""
    code = int(code)
    return Reason(code) if code in _STATUS_TEXT and code != RUNNING else Reason.SOLVER_ERROR


def status_message(code: int, t_reached: float | None = None, *, hint: bool = True) -> str:
    """What the status ``code`` [-] means, with the time reached ``t_reached`` [s] on failure and (``hint``) the
    remedy.

    ``status_message(MAX_STEPS, 1.2)`` is ``"maximum number of steps exceeded at t = 1.2 s. Raise
    the solver's max_steps, or loosen rtol/atol."``; ``status_message(SUCCESS)`` is ``"success"``.

    Parameters
    ----------
    code:
        A status code (:data:`SUCCESS`, :data:`MAX_STEPS`, ...).
    t_reached:
        Time the integration reached [s] (printed with the unit s), or None to leave it out.
    hint:
        End the message with the remedy.
    """
    code = int(code)
    text = _STATUS_TEXT.get(code, f"unknown status {code}")
    if code == SUCCESS:
        return text
    if t_reached is not None:
        text += f" at t = {t_reached:.6g} s"
    return reason_of(code).describe(text) if hint else text


# -- rows of the work array W (shape (N_ROWS, n)) ---------------------------------
Y = 0  # current state
YNEW = 1  # 5th-order solution of the trial step
ARG = 2  # argument of the requested f evaluation
K0 = 3  # k1 .. k7 in rows K0 .. K0 + 6
ATOL = 10  # absolute tolerance per component
R0 = 11  # dense-output coefficients rcont1 .. rcont5 in rows R0 .. R0 + 4
N_ROWS = 16

# -- float scalars wf ----------------------------------------------------------------
T = 0  # current time
H = 1  # current (trial) step size
T_END = 2
SEG_LO = 3
SEG_HI = 4
T_EVAL = 5  # time of the requested evaluation
T_PIECE = 6  # midpoint of the current breakpoint segment
RTOL = 7
HMAX = 8
FACOLD = 9
MAX_ABS = 10
HINIT_H = 11
T0 = 12
T_NEW = 13  # end of the accepted step awaiting commit
H_NEXT = 14  # proposed next step size
N_WF = 16

# -- int scalars wi --------------------------------------------------------------------
PHASE = 0
SLOT = 2  # row of W receiving the requested evaluation
BP_IDX = 3
OUT_IDX = 4
NSTEP = 5
NACCEPT = 6
NREJECT = 7
NFEV = 8
STATUS = 9
MAXSTEPS = 10
LAST = 11  # 1 when the trial step ends the segment
REJECTED = 12
NONFINITE_REJ = 13
LO_BP = 14  # 1 when the current segment starts at a breakpoint
HI_BP = 15  # 1 when the current segment ends at a breakpoint
FRESH_AFTER_CUT = 16  # 1: after an event's cut the first step is chosen afresh (hinit), 0: the proposed one
RESTART = 17  # why the last fresh derivative was requested: 0 start/breakpoint, 1 cut (event)
N_CUTS = 18  # number of steps cut at an event
PENDING = 19  # 1 while an accepted step awaits commit
N_WI = 20

# phases of prepare
_P_START_SEG = 0
_P_GOT_K0 = 1
_P_HINIT = 2
_P_STEP = 3
_P_DONE = 5

# -- Dormand-Prince coefficients ---------------------------------------------------------
C2, C3, C4, C5 = 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0
A21 = 1.0 / 5.0
A31, A32 = 3.0 / 40.0, 9.0 / 40.0
A41, A42, A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
A51, A52, A53, A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
A61, A62, A63, A64, A65 = 9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0
A71, A73, A74, A75, A76 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0
E1, E3, E4, E5, E6, E7 = 71.0 / 57600.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0
D1 = -12715105075.0 / 11282082432.0
D3 = 87487479700.0 / 32700410799.0
D4 = -10690763975.0 / 1880347072.0
D5 = 701980252875.0 / 199316789632.0
D6 = -1453857185.0 / 822651844.0
D7 = 69997945.0 / 29380423.0

_SAFE = 0.9
_FACC1 = 5.0  # 1 / fac1, fac1 = 0.2: at most a 5-fold decrease
_FACC2 = 0.1  # 1 / fac2, fac2 = 10: at most a 10-fold increase
_BETA = 0.04
_EXPO1 = 0.2 - _BETA * 0.75
_EPS = 2.220446049250313e-16

# the per-step helpers allocate nothing: compiled without numba's reference counting, which
# would otherwise add an atomic incref/decref of every array argument to every call
_leaf = kernel(_nrt=False, contract=True)


@kernel(contract=True)
def workspace(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Allocate the work arrays for a system of ``n`` states: ``(W, wf, wi)``."""
    W = np.zeros((N_ROWS, n))
    wf = np.zeros(N_WF)
    wi = np.zeros(N_WI, dtype=np.int64)
    return W, wf, wi


@_leaf
def start(
    W: np.ndarray,
    wf: np.ndarray,
    wi: np.ndarray,
    t0: float,
    t_end: float,
    y0: np.ndarray,
    rtol: float,
    atol: np.ndarray,
    h0: float,
    hmax: float,
    max_steps: int,
    max_abs: float,
) -> None:
    """Initialise an integration of ``y' = f(t, y)`` from ``(t0, y0)`` to ``t_end``.

    ``atol`` is an array of one absolute tolerance per state (``inf`` leaves a state
    out of the error control); ``h0 <= 0`` chooses the first step automatically
    (Hairer's ``hinit``); ``hmax <= 0`` means no limit; ``max_abs`` is the blow-up
    threshold on ``max |y_i|``.

    The integrator is unit-agnostic: times are in the problem's time unit (s for every aquarom
    model) and states in their own units.

    Parameters
    ----------
    W:
        The float work array of :func:`workspace`, ``(N_ROWS, n)``: state, trial solution, stages
        and dense-output coefficients [units of the state ``y``, and of ``y`` per unit time].
    wf:
        The float scalars of :func:`workspace` (times and step sizes [units of ``t``], tolerances
        [-]).
    wi:
        The integer scalars of :func:`workspace` (phase, counters, status) [-].
    t0, t_end:
        Start and end of the span [units of ``t``, s in aquarom's models].
    y0:
        Initial state, shape ``(n,)`` [units of the state].
    rtol:
        Relative tolerance [-].
    atol:
        Absolute tolerance per state [units of each state component].
    h0:
        First step [units of ``t``]; ``<= 0``: automatic.
    hmax:
        Largest step [units of ``t``]; ``<= 0``: no limit.
    max_steps:
        Step budget [-].
    max_abs:
        Blow-up threshold on ``max |y_i|`` [units of the state].
    """
    n = y0.size
    for i in range(n):
        W[Y, i] = y0[i]
        W[ATOL, i] = atol[i]
    for k in range(N_WF):
        wf[k] = 0.0
    for k in range(N_WI):
        wi[k] = 0
    wf[T] = t0
    wf[T0] = t0
    wf[T_END] = t_end
    wf[H] = h0
    wf[RTOL] = rtol
    wf[HMAX] = hmax if hmax > 0.0 else abs(t_end - t0)
    wf[FACOLD] = 1e-4
    wf[MAX_ABS] = max_abs
    wf[SEG_LO] = t0
    wf[SEG_HI] = t_end
    wi[PHASE] = _P_START_SEG
    wi[SLOT] = K0
    wi[STATUS] = RUNNING
    wi[MAXSTEPS] = max_steps


@_leaf
def set_fresh_after_cut(wi: np.ndarray, fresh: bool) -> None:
    """After :func:`start`: choose the first step after each event's :func:`cut` afresh (``fresh``), by
    Hairer's ``hinit`` from the new piece's derivative as at a start, instead of continuing with the step the
    controller proposed before the event (the default).

    The proposal was made for the field before the event; where the event changes the field sharply (a motor
    leaving its torque limit) it is often too long and rejected, and the steps after the rejection run close to
    the tolerance. Choosing afresh costs one evaluation per event and no rejection. On the swimmer
    environments' held setpoints (a motor-limit switch in most control periods; 8 swimmers, 300 periods,
    against rtol 1e-12) the largest centroid error fell 35x at rtol 1e-3, 24x at 1e-4, 2.4x at 1e-5 and not
    at all at 1e-6, for the same evaluations within 5 % (``benchmarks/envs_speed_swimmer.py`` prints the
    accuracy of the environments' default).

    Parameters
    ----------
    wi:
        The integer scalars of :func:`workspace` (phase, counters, status) [-].
    fresh:
        Choose the step after a cut afresh [-].
    """
    wi[FRESH_AFTER_CUT] = 1 if fresh else 0


@_leaf
def _nudge(t: float) -> float:
    # a few units in the last place: moves an evaluation off a breakpoint into the
    # piece being integrated (negligible for a smooth field)
    return 4.0 * _EPS * max(1.0, abs(t))


@_leaf
def _set_segment(wf: np.ndarray, wi: np.ndarray, bp: np.ndarray) -> None:
    """Choose the segment [t, next breakpoint or t_end] starting at wf[T]."""
    t = wf[T]
    k = wi[BP_IDX]
    tol = 4.0 * _EPS * max(1.0, abs(t))
    while k < bp.size and bp[k] <= t + tol:
        k += 1
    wi[BP_IDX] = k
    hi = wf[T_END]
    wi[HI_BP] = 0
    if k < bp.size and bp[k] < hi:
        hi = bp[k]
        wi[HI_BP] = 1
    wi[LO_BP] = 1 if (t > wf[T0] and wi[RESTART] == 0) else 0
    wf[SEG_LO] = t
    wf[SEG_HI] = hi
    wf[T_PIECE] = 0.5 * (t + hi)


@_leaf
def _fail(wf: np.ndarray, wi: np.ndarray, code: int) -> int:
    wi[STATUS] = code
    wi[PHASE] = _P_DONE
    wi[PENDING] = 0
    return FINISHED


@_leaf
def prepare(W: np.ndarray, wf: np.ndarray, wi: np.ndarray, bp: np.ndarray) -> int:
    """Set up the next trial step. Returns NEED_RHS (evaluate ``f(T_EVAL, W[ARG])`` into
    ``W[wi[SLOT]]`` and call again), STEP (run :func:`stage` 1..6) or FINISHED.

    Parameters
    ----------
    W:
        The float work array of :func:`workspace`, ``(N_ROWS, n)``: state, trial solution, stages
        and dense-output coefficients [units of the state ``y``, and of ``y`` per unit time].
    wf:
        The float scalars of :func:`workspace` (times and step sizes [units of ``t``], tolerances
        [-]).
    wi:
        The integer scalars of :func:`workspace` (phase, counters, status) [-].
    bp:
        Sorted breakpoints inside the span [units of ``t``]; the integrator lands on and restarts
        at each.
    """
    n = W.shape[1]
    while True:
        phase = wi[PHASE]
        if phase == _P_DONE:
            return FINISHED
        if phase == _P_START_SEG:
            _set_segment(wf, wi, bp)
            for i in range(n):
                W[ARG, i] = W[Y, i]
            wf[T_EVAL] = wf[T] + _nudge(wf[T]) if wi[LO_BP] == 1 else wf[T]
            wi[SLOT] = K0
            wi[PHASE] = _P_GOT_K0
            return NEED_RHS
        if phase == _P_GOT_K0:
            wi[NFEV] += 1
            for i in range(n):
                if not math.isfinite(W[K0, i]):
                    return _fail(wf, wi, NON_FINITE)
            if wf[H] <= 0.0:
                # Hairer's hinit, first half: an explicit Euler step of size h0
                dnf = 0.0
                dny = 0.0
                for i in range(n):
                    sk = W[ATOL, i] + wf[RTOL] * abs(W[Y, i])
                    dnf += (W[K0, i] / sk) ** 2
                    dny += (W[Y, i] / sk) ** 2
                h = 1e-6 if (dnf <= 1e-10 or dny <= 1e-10) else 0.01 * math.sqrt(dny / dnf)
                h = min(h, wf[HMAX], wf[SEG_HI] - wf[T])
                wf[HINIT_H] = h
                for i in range(n):
                    W[ARG, i] = W[Y, i] + h * W[K0, i]
                wf[T_EVAL] = wf[T] + h
                wi[SLOT] = K0 + 1
                wi[PHASE] = _P_HINIT
                return NEED_RHS
            wi[PHASE] = _P_STEP
            continue
        if phase == _P_HINIT:
            wi[NFEV] += 1
            h = wf[HINIT_H]
            der2 = 0.0
            dnf = 0.0
            for i in range(n):
                sk = W[ATOL, i] + wf[RTOL] * abs(W[Y, i])
                der2 += ((W[K0 + 1, i] - W[K0, i]) / sk) ** 2
                dnf += (W[K0, i] / sk) ** 2
            der12 = max(abs(math.sqrt(der2) / h), math.sqrt(dnf))
            if not math.isfinite(der12):
                h1 = h * 1e-3
            elif der12 <= 1e-15:
                h1 = max(1e-6, h * 1e-3)
            else:
                h1 = (0.01 / der12) ** 0.2
            wf[H] = min(100.0 * h, h1, wf[HMAX])
            wi[PHASE] = _P_STEP
            continue
        # _P_STEP: clip the step to the segment, check budgets
        t = wf[T]
        h = min(wf[H], wf[HMAX])
        seg_hi = wf[SEG_HI]
        if t + 1.01 * h >= seg_hi:
            h = seg_hi - t
            wi[LAST] = 1
        else:
            wi[LAST] = 0
        if h <= 16.0 * _EPS * max(1.0, abs(t)):
            return _fail(wf, wi, NON_FINITE if wi[NONFINITE_REJ] > 0 else STEP_UNDERFLOW)
        if wi[NSTEP] >= wi[MAXSTEPS]:
            return _fail(wf, wi, MAX_STEPS)
        wi[NSTEP] += 1
        wf[H] = h
        return STEP


@_leaf
def stage(W: np.ndarray, wf: np.ndarray, wi: np.ndarray, s: int) -> None:
    """Put the argument of stage ``s`` (1..6) of the trial step in ``W[ARG]`` and its time
    in ``wf[T_EVAL]`` (evaluate ``f`` into ``W[K0 + s]`` next); after stage 6 ``W[ARG]`` is
    the 5th-order solution ``W[YNEW]`` (its derivative is the FSAL ``k7``).

    Parameters
    ----------
    W:
        The float work array of :func:`workspace`, ``(N_ROWS, n)``: state, trial solution, stages
        and dense-output coefficients [units of the state ``y``, and of ``y`` per unit time].
    wf:
        The float scalars of :func:`workspace` (times and step sizes [units of ``t``], tolerances
        [-]).
    wi:
        The integer scalars of :func:`workspace` (phase, counters, status) [-].
    s:
        Stage number, 1 to 6 [-].
    """
    n = W.shape[1]
    t = wf[T]
    h = wf[H]
    if s == 1:
        for i in range(n):
            W[ARG, i] = W[Y, i] + h * A21 * W[K0, i]
        wf[T_EVAL] = t + C2 * h
    elif s == 2:
        for i in range(n):
            W[ARG, i] = W[Y, i] + h * (A31 * W[K0, i] + A32 * W[K0 + 1, i])
        wf[T_EVAL] = t + C3 * h
    elif s == 3:
        for i in range(n):
            W[ARG, i] = W[Y, i] + h * (A41 * W[K0, i] + A42 * W[K0 + 1, i] + A43 * W[K0 + 2, i])
        wf[T_EVAL] = t + C4 * h
    elif s == 4:
        for i in range(n):
            W[ARG, i] = W[Y, i] + h * (A51 * W[K0, i] + A52 * W[K0 + 1, i] + A53 * W[K0 + 2, i] + A54 * W[K0 + 3, i])
        wf[T_EVAL] = t + C5 * h
    else:
        if s == 5:
            for i in range(n):
                W[ARG, i] = W[Y, i] + h * (
                    A61 * W[K0, i] + A62 * W[K0 + 1, i] + A63 * W[K0 + 2, i] + A64 * W[K0 + 3, i] + A65 * W[K0 + 4, i]
                )
        else:
            for i in range(n):
                v = W[Y, i] + h * (
                    A71 * W[K0, i] + A73 * W[K0 + 2, i] + A74 * W[K0 + 3, i] + A75 * W[K0 + 4, i] + A76 * W[K0 + 5, i]
                )
                W[YNEW, i] = v
                W[ARG, i] = v
        if wi[LAST] == 1:
            hi = wf[SEG_HI]
            wf[T_EVAL] = hi - _nudge(hi) if wi[HI_BP] == 1 else hi
        else:
            wf[T_EVAL] = t + h


@_leaf
def finish(W: np.ndarray, wf: np.ndarray, wi: np.ndarray) -> bool:
    """Error estimate and step-size control of the trial step. True if it was accepted
    (then it awaits :func:`commit` or :func:`cut`), False if rejected (call :func:`prepare`).

    Parameters
    ----------
    W:
        The float work array of :func:`workspace`, ``(N_ROWS, n)``: state, trial solution, stages
        and dense-output coefficients [units of the state ``y``, and of ``y`` per unit time].
    wf:
        The float scalars of :func:`workspace` (times and step sizes [units of ``t``], tolerances
        [-]).
    wi:
        The integer scalars of :func:`workspace` (phase, counters, status) [-].
    """
    n = W.shape[1]
    wi[NFEV] += 6
    h = wf[H]
    t = wf[T]
    rtol = wf[RTOL]
    err = 0.0
    for i in range(n):
        ei = h * (
            E1 * W[K0, i]
            + E3 * W[K0 + 2, i]
            + E4 * W[K0 + 3, i]
            + E5 * W[K0 + 4, i]
            + E6 * W[K0 + 5, i]
            + E7 * W[K0 + 6, i]
        )
        sk = W[ATOL, i] + rtol * max(abs(W[Y, i]), abs(W[YNEW, i]))
        err += (ei / sk) ** 2
    err = math.sqrt(err / n)
    if not math.isfinite(err):
        # a trial step produced NaN/inf: shrink hard and retry
        wi[NONFINITE_REJ] += 1
        wi[NREJECT] += 1
        wi[REJECTED] = 1
        wf[H] = 0.2 * h
        wi[PHASE] = _P_STEP
        return False
    fac11 = err**_EXPO1
    if err > 1.0:
        hnew = h / min(_FACC1, fac11 / _SAFE)
        if wi[NACCEPT] >= 1:
            wi[NREJECT] += 1
        wi[REJECTED] = 1
        wf[H] = hnew
        wi[PHASE] = _P_STEP
        return False
    fac = fac11 / wf[FACOLD] ** _BETA
    fac = max(_FACC2, min(_FACC1, fac / _SAFE))
    hnew = h / fac
    wf[FACOLD] = max(err, 1e-4)
    wi[NACCEPT] += 1
    wi[NONFINITE_REJ] = 0
    if wi[REJECTED] == 1:
        hnew = min(hnew, h)
    wi[REJECTED] = 0
    # dense-output coefficients of the step
    for i in range(n):
        ydiff = W[YNEW, i] - W[Y, i]
        bspl = h * W[K0, i] - ydiff
        W[R0, i] = W[Y, i]
        W[R0 + 1, i] = ydiff
        W[R0 + 2, i] = bspl
        W[R0 + 3, i] = ydiff - h * W[K0 + 6, i] - bspl
        W[R0 + 4, i] = h * (
            D1 * W[K0, i]
            + D3 * W[K0 + 2, i]
            + D4 * W[K0 + 3, i]
            + D5 * W[K0 + 4, i]
            + D6 * W[K0 + 5, i]
            + D7 * W[K0 + 6, i]
        )
    wf[T_NEW] = wf[SEG_HI] if wi[LAST] == 1 else t + h
    wf[H_NEXT] = hnew
    wi[PENDING] = 1
    return True


@_leaf
def dense_value(W: np.ndarray, wf: np.ndarray, i: int, t: float) -> float:
    """Component ``i`` of the dense-output solution of the step awaiting commit, at ``t``.

    Parameters
    ----------
    W, wf:
        The work arrays of :func:`workspace` after an accepted step (state rows [units of the
        state], times [units of ``t``]).
    i:
        State component (index) [-].
    t:
        Time inside the pending step [units of ``t``, s in aquarom's models].
    """
    th = (t - wf[T]) / wf[H]
    th1 = 1.0 - th
    return W[R0, i] + th * (W[R0 + 1, i] + th1 * (W[R0 + 2, i] + th * (W[R0 + 3, i] + th1 * W[R0 + 4, i])))


@_leaf
def _write_outputs(
    W: np.ndarray, wf: np.ndarray, wi: np.ndarray, t_out: np.ndarray, y_out: np.ndarray, t_hi: float, exact_end: bool
) -> None:
    """Fill y_out rows for t_out in (T, t_hi] from the dense output of the pending step."""
    n = W.shape[1]
    j = wi[OUT_IDX]
    tol = 4.0 * _EPS * max(1.0, abs(t_hi))
    while j < t_out.size and t_out[j] <= t_hi + tol:
        tj = t_out[j]
        if exact_end and abs(tj - t_hi) <= tol:
            for i in range(n):
                y_out[j, i] = W[YNEW, i]
        else:
            th = (tj - wf[T]) / wf[H]
            th1 = 1.0 - th
            for i in range(n):
                y_out[j, i] = W[R0, i] + th * (
                    W[R0 + 1, i] + th1 * (W[R0 + 2, i] + th * (W[R0 + 3, i] + th1 * W[R0 + 4, i]))
                )
        j += 1
    wi[OUT_IDX] = j


@_leaf
def commit(W: np.ndarray, wf: np.ndarray, wi: np.ndarray, t_out: np.ndarray, y_out: np.ndarray) -> None:
    """Accept the pending step (no-op if there is none, e.g. after :func:`cut`).

    Parameters
    ----------
    W:
        The float work array of :func:`workspace`, ``(N_ROWS, n)``: state, trial solution, stages
        and dense-output coefficients [units of the state ``y``, and of ``y`` per unit time].
    wf:
        The float scalars of :func:`workspace` (times and step sizes [units of ``t``], tolerances
        [-]).
    wi:
        The integer scalars of :func:`workspace` (phase, counters, status) [-].
    t_out:
        Sorted output times [units of ``t``]; those inside the step are filled.
    y_out:
        Output ``(len(t_out), n)``: the dense-output solution at ``t_out`` [units of the state].
    """
    if wi[PENDING] == 0:
        return
    wi[PENDING] = 0
    n = W.shape[1]
    if wi[NACCEPT] == 1 and wi[OUT_IDX] == 0:
        _write_initial(W, wf, wi, t_out, y_out)
    t_new = wf[T_NEW]
    _write_outputs(W, wf, wi, t_out, y_out, t_new, True)
    big = 0.0
    for i in range(n):
        W[Y, i] = W[YNEW, i]
        W[K0, i] = W[K0 + 6, i]
        big = max(big, abs(W[Y, i]))
    wf[T] = t_new
    wf[H] = wf[H_NEXT]
    if not math.isfinite(big):
        _fail(wf, wi, NON_FINITE)
        return
    if big > wf[MAX_ABS]:
        _fail(wf, wi, BLOW_UP)
        return
    if wi[LAST] == 1:
        if wf[SEG_HI] >= wf[T_END]:
            wi[STATUS] = SUCCESS
            wi[PHASE] = _P_DONE
            return
        # breakpoint: restart with a fresh derivative on the next piece
        wi[RESTART] = 0
        wi[PHASE] = _P_START_SEG
        return
    wi[PHASE] = _P_STEP


@_leaf
def _write_initial(W: np.ndarray, wf: np.ndarray, wi: np.ndarray, t_out: np.ndarray, y_out: np.ndarray) -> None:
    n = W.shape[1]
    j = wi[OUT_IDX]
    tol = 4.0 * _EPS * max(1.0, abs(wf[T0]))
    while j < t_out.size and t_out[j] <= wf[T0] + tol:
        for i in range(n):
            y_out[j, i] = W[R0, i] if wf[T] == wf[T0] else W[Y, i]
        j += 1
    wi[OUT_IDX] = j


@_leaf
def cut(W: np.ndarray, wf: np.ndarray, wi: np.ndarray, t_cut: float, t_out: np.ndarray, y_out: np.ndarray) -> None:
    """Accept the pending step only up to ``t_cut`` in ``(T, T_NEW)`` and restart there
    (an event). A ``t_cut`` at or beyond ``T_NEW`` accepts the whole step.

    Parameters
    ----------
    W:
        The float work array of :func:`workspace`, ``(N_ROWS, n)``: state, trial solution, stages
        and dense-output coefficients [units of the state ``y``, and of ``y`` per unit time].
    wf:
        The float scalars of :func:`workspace` (times and step sizes [units of ``t``], tolerances
        [-]).
    wi:
        The integer scalars of :func:`workspace` (phase, counters, status) [-].
    t_cut:
        Time of the event [units of ``t``].
    t_out:
        Sorted output times [units of ``t``]; those up to ``t_cut`` are filled.
    y_out:
        Output ``(len(t_out), n)``: the dense-output solution at ``t_out`` [units of the state].
    """
    if wi[PENDING] == 0:
        return
    t = wf[T]
    if t_cut >= wf[T_NEW]:
        commit(W, wf, wi, t_out, y_out)
        return
    if t_cut <= t:
        t_cut = t + 1e-9 * (wf[T_NEW] - t)
    wi[PENDING] = 0
    n = W.shape[1]
    if wi[NACCEPT] == 1 and wi[OUT_IDX] == 0:
        _write_initial(W, wf, wi, t_out, y_out)
    _write_outputs(W, wf, wi, t_out, y_out, t_cut, False)
    big = 0.0
    for i in range(n):
        W[ARG, i] = dense_value(W, wf, i, t_cut)
    for i in range(n):
        W[Y, i] = W[ARG, i]
        big = max(big, abs(W[Y, i]))
    wf[T] = t_cut
    # continue with the step the controller proposed, or (set_fresh_after_cut) choose it afresh from
    # the new piece's derivative, as at a start (one more evaluation)
    wf[H] = 0.0 if wi[FRESH_AFTER_CUT] == 1 else wf[H_NEXT]
    wi[LAST] = 0
    wi[N_CUTS] += 1
    if not math.isfinite(big):
        _fail(wf, wi, NON_FINITE)
        return
    if big > wf[MAX_ABS]:
        _fail(wf, wi, BLOW_UP)
        return
    wi[RESTART] = 1
    wi[PHASE] = _P_START_SEG


# -- a generic Python-level driver ------------------------------------------------------


@dataclass(frozen=True)
class Dopri5Solution:
    """Result of :func:`solve`.

    Attributes
    ----------
    t: output times, shape ``(m,)``.
    y: solution at ``t``, shape ``(m, n)``; rows after a failure are NaN.
    status: one of the status codes (0 = success), the value of :attr:`reason`.
    message: the status in words, with the time reached and the remedy on failure.
    t_reached: last time the integrator reached.
    nfev, nstep, naccept, nreject: work counters.
    """

    t: np.ndarray
    y: np.ndarray
    status: int
    message: str
    t_reached: float
    nfev: int
    nstep: int
    naccept: int
    nreject: int
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """True when the integration reached the end of the span."""
        return self.status == SUCCESS

    @property
    def reason(self) -> Reason:
        """Why the integration ended (:attr:`Reason.SUCCESS` when it reached the end)."""
        return reason_of(self.status)


# receives a compiled function as an argument: numba cannot cache it (compiled once per process)
@kernel(cache=False, contract=True)
def _drive(rhs, t0, t_end, y0, args, bp, t_out, rtol, atol, h0, hmax, max_steps, max_abs):
    n = y0.size
    W, wf, wi = workspace(n)
    y_out = np.full((t_out.size, n), np.nan)
    start(W, wf, wi, t0, t_end, y0, rtol, atol, h0, hmax, max_steps, max_abs)
    while True:
        task = prepare(W, wf, wi, bp)
        if task == NEED_RHS:
            rhs(wf[T_EVAL], W[ARG], args, W[wi[SLOT]])
        elif task == STEP:
            for s in range(1, 7):
                stage(W, wf, wi, s)
                rhs(wf[T_EVAL], W[ARG], args, W[K0 + s])
            if finish(W, wf, wi):
                commit(W, wf, wi, t_out, y_out)
        else:
            break
    return y_out, wi.copy(), wf.copy()


def solve(
    rhs: Any,
    t_span: tuple[float, float],
    y0: Sequence[float] | np.ndarray,
    args: Sequence[float] | np.ndarray | None = None,
    *,
    t_eval: Sequence[float] | np.ndarray | None = None,
    breakpoints: Sequence[float] | np.ndarray = (),
    rtol: float = 1e-6,
    atol: float | np.ndarray = 1e-9,
    first_step: float = 0.0,
    max_step: float = 0.0,
    max_steps: int = 100_000,
    max_abs: float = 1e12,
) -> Dopri5Solution:
    """Integrate ``y' = rhs(t, y)`` with Dormand-Prince 5(4).

    Parameters
    ----------
    rhs:
        A numba-compiled function ``rhs(t, y, args, out)`` that writes ``dy/dt`` into ``out``.
    t_span:
        ``(t0, t_end)`` in the problem's time unit, ``t_end > t0``.
    y0:
        Initial state, shape ``(n,)`` [the problem's units].
    args:
        A float64 array passed to ``rhs`` unchanged [units as ``rhs`` reads them] (default: empty).
    t_eval:
        Sorted output times [the problem's time unit] in ``[t0, t_end]`` (default: ``[t0, t_end]``).
    breakpoints:
        Times where ``rhs`` is not smooth in ``t`` [time unit of ``t_span``]; the integrator stops
        and restarts there.
    rtol:
        Relative tolerance [-].
    atol:
        Absolute tolerance, scalar or one per state [units of the state].
    first_step, max_step:
        Initial and largest step [time unit of ``t_span``] (0 = automatic / unlimited).
    max_steps:
        Step budget; exceeding it fails the run.
    max_abs:
        A state component beyond this magnitude fails the run (blow-up) [units of the state].
    """
    t0, t_end = float(t_span[0]), float(t_span[1])
    if not t_end > t0:
        raise ValueError(f"t_span must satisfy t_end > t0, got {t_span}")
    y0 = np.ascontiguousarray(y0, dtype=float)
    n = y0.size
    args = np.zeros(0) if args is None else np.ascontiguousarray(args, dtype=float)
    t_out = np.array([t0, t_end]) if t_eval is None else np.ascontiguousarray(t_eval, dtype=float)
    if t_out.size and (t_out[0] < t0 or t_out[-1] > t_end or np.any(np.diff(t_out) < 0)):
        raise ValueError("t_eval must be sorted and inside t_span")
    bp = np.sort(np.asarray(breakpoints, dtype=float).ravel())
    bp = bp[(bp > t0) & (bp < t_end)]
    atol_arr = np.broadcast_to(np.asarray(atol, dtype=float), (n,)).copy()
    y_out, wi, wf = _drive(
        rhs,
        t0,
        t_end,
        y0,
        args,
        bp,
        t_out,
        float(rtol),
        atol_arr,
        float(first_step),
        float(max_step),
        int(max_steps),
        float(max_abs),
    )
    status = int(wi[STATUS])
    return Dopri5Solution(
        t=t_out,
        y=y_out,
        status=status,
        message=status_message(status, float(wf[T])),
        t_reached=float(wf[T]),
        nfev=int(wi[NFEV]),
        nstep=int(wi[NSTEP]),
        naccept=int(wi[NACCEPT]),
        nreject=int(wi[NREJECT]),
        info={"method": "dopri5", "rtol": float(rtol), "atol": atol_arr.tolist(), "breakpoints": bp.tolist()},
    )
