"""The slender-cylinder vector field on the generic N-link path, and the motor-limit events.

The motor clip is piecewise smooth in the state: between switches every joint stays on one
branch (unsaturated, at the upper or at the lower bound) and the vector field is smooth. The
driver keeps the branch of every joint in ``modes``, and after each accepted step locates a
switch on the dense output (:func:`sc_locate_switch`), cuts the step there and restarts.
"""

from __future__ import annotations

import math

import numpy as np

from ...integrate import dopri5 as dp
from ...integrate.numba_settings import kernel
from .chain import dynamics
from .common import joint_torques, ldl_solve, leaf, motor_bounds, pd_torque, torque_mode
from .layout import PARAM, SOURCE_ID, SROW


@kernel(contract=True)
def built_from() -> int:
    """The :data:`~aquarom.swimmer.kernels.layout.SOURCE_ID` this module was compiled with."""
    return SOURCE_ID


@leaf
def sc_rhs(
    t: float,
    W: np.ndarray,
    ri: int,
    ro: int,
    P: np.ndarray,
    G: np.ndarray,
    ppk: np.ndarray,
    ppc: np.ndarray,
    tp: float,
    S: np.ndarray,
    M: np.ndarray,
    Lf: np.ndarray,
    modes: np.ndarray,
) -> None:
    """Slender-cylinder model: reads ``y = W[ri] = [q, qdot, W+, W, E_drag]``, writes ``W[ro]``;
    joint ``j`` on motor branch ``modes[j]``.

    Parameters
    ----------
    t:
        Time [s].
    W:
        The integrator's work array: row ``ri`` holds the state [SI: m, rad, m/s, rad/s, J], row
        ``ro`` receives its time derivative (the same units per s).
    ri, ro:
        Rows of ``W`` read and written (indices) [-].
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].
    G, ppk, ppc:
        The gait as data (see :func:`~.common.gait_eval`): joint table (SI), knot times [s], cubic
        coefficients [rad, rad/s, rad/s^2, rad/s^3].
    tp:
        Time [s] that selects the gait's smooth piece (the integrator's segment midpoint).
    S:
        Scratch rows :data:`~.layout.SROW` (SI: headings [rad], positions [m], velocities, ...).
    M:
        Scratch for the mass matrix [kg, kg m, kg m^2 by block].
    Lf:
        Scratch for its LDL^T factor (shape of ``M``) [entries in the units of ``M``: kg, kg m, kg m^2].
    modes:
        Motor branch of each joint [-] (0 unsaturated, +-1 at a bound; :func:`~.common.torque_mode`).
    """
    N = int(P[PARAM.n_links])
    n = N + 2
    for k in range(n):
        S[SROW.q, k] = W[ri, k]
        S[SROW.qd, k] = W[ri, n + k]
    diss = dynamics(S, M, P, True)
    wpos, wnet = joint_torques(P, G, ppk, ppc, modes, t, tp, S[SROW.q], S[SROW.qd], S[SROW.rhs])
    ok = ldl_solve(M, Lf, S, SROW.rhs, SROW.qdd, n)
    for k in range(n):
        W[ro, k] = S[SROW.qd, k]
        W[ro, n + k] = S[SROW.qdd, k] if ok else math.nan
    W[ro, 2 * n] = wpos
    W[ro, 2 * n + 1] = wnet
    W[ro, 2 * n + 2] = diss


@leaf
def sc_set_modes(
    t: float,
    W: np.ndarray,
    ri: int,
    P: np.ndarray,
    G: np.ndarray,
    ppk: np.ndarray,
    ppc: np.ndarray,
    tp: float,
    modes: np.ndarray,
) -> None:
    """Motor branch of every joint at state ``W[ri]``.

    Parameters
    ----------
    t:
        Time [s].
    W:
        The integrator's work array; row ``ri`` holds the state [SI: m, rad, m/s, rad/s, J].
    ri:
        Row of ``W`` read (index) [-].
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].
    G, ppk, ppc:
        The gait as data (see :func:`~.common.gait_eval`): joint table (SI), knot times [s], cubic
        coefficients [rad, rad/s, rad/s^2, rad/s^3].
    tp:
        Time [s] that selects the gait's smooth piece (the integrator's segment midpoint).
    modes:
        Output: the motor branch of each joint [-] (0 unsaturated, +-1 at a bound).
    """
    N = int(P[PARAM.n_links])
    n = N + 2
    for j in range(N - 1):
        tpd = pd_torque(P, G, ppk, ppc, j, t, tp, W[ri, 3 + j], W[ri, n + 3 + j])
        modes[j] = torque_mode(P, tpd, W[ri, n + 3 + j])


@leaf
def _switch_fn(
    P: np.ndarray,
    G: np.ndarray,
    ppk: np.ndarray,
    ppc: np.ndarray,
    W: np.ndarray,
    wf: np.ndarray,
    j: int,
    n: int,
    t: float,
    use_hi: bool,
) -> float:
    tp = wf[dp.T_PIECE]
    phi = dp.dense_value(W, wf, 3 + j, t)
    phid = dp.dense_value(W, wf, n + 3 + j, t)
    tpd = pd_torque(P, G, ppk, ppc, j, t, tp, phi, phid)
    lo, hi = motor_bounds(P, phid)
    return tpd - hi if use_hi else tpd - lo


@leaf
def sc_locate_switch(
    P: np.ndarray,
    G: np.ndarray,
    ppk: np.ndarray,
    ppc: np.ndarray,
    W: np.ndarray,
    wf: np.ndarray,
    j: int,
    n: int,
    m_old: int,
    m_new: int,
) -> float:
    """Time [s] in (T, T_NEW] where joint j leaves branch m_old (Illinois method on the dense output).

    Parameters
    ----------
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].
    G, ppk, ppc:
        The gait as data (see :func:`~.common.gait_eval`): joint table (SI), knot times [s], cubic
        coefficients [rad, rad/s, rad/s^2, rad/s^3].
    W, wf:
        The integrator's work arrays after an accepted step (its dense output; state in SI, times
        [s]).
    j:
        Joint index, 0-based from the head.
    n:
        Number of generalised coordinates, N + 2 [-].
    m_old, m_new:
        The joint's motor branch [-] at the start and at the end of the step (0, +1 or -1).
    """
    use_hi = m_old == 1 or (m_old == 0 and m_new == 1)
    a = wf[dp.T]
    b = wf[dp.T_NEW]
    ga = _switch_fn(P, G, ppk, ppc, W, wf, j, n, a, use_hi)
    gb = _switch_fn(P, G, ppk, ppc, W, wf, j, n, b, use_hi)
    if ga == 0.0 or ga * gb > 0.0:
        # no clean bracket (the branch was already left at the step's start): switch at once
        return a
    side = 0
    tol = 1e-13 * max(1.0, abs(b))
    for _ in range(80):
        if b - a <= tol:
            break
        c = b - gb * (b - a) / (gb - ga)
        if not (a < c < b):
            c = 0.5 * (a + b)
        gc = _switch_fn(P, G, ppk, ppc, W, wf, j, n, c, use_hi)
        if gc * gb > 0.0:
            b = c
            gb = gc
            if side == -1:
                ga *= 0.5
            side = -1
        elif gc * ga > 0.0:
            a = c
            ga = gc
            if side == 1:
                gb *= 0.5
            side = 1
        else:
            return c
    return b
