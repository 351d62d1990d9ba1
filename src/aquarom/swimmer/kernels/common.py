"""Compiled pieces both fluid models share: the gait as data, the motor-limited PD joint, drag
integrals, a small LDL^T solver.

"Leaf" functions (:data:`leaf`) allocate nothing; they are compiled without numba's
reference counting, which otherwise adds an atomic incref/decref of every array argument
on every call (they are called millions of times).
"""

from __future__ import annotations

import math

import numpy as np

from ...integrate.numba_settings import kernel
from .layout import GAIT, KIND_BUEHLER, KIND_SINUSOID, MOTOR_DC, MOTOR_SYMMETRIC, PARAM, SOURCE_ID

#: the policy of :func:`~aquarom.integrate.numba_settings.kernel`, without reference counting
leaf = kernel(_nrt=False, contract=True)


@kernel(contract=True)
def built_from() -> int:
    """The :data:`~aquarom.swimmer.kernels.layout.SOURCE_ID` this module was compiled with."""
    return SOURCE_ID


# ---------------------------------------------------------------------------------------------
# gait
# ---------------------------------------------------------------------------------------------


@leaf
def gait_eval(
    G: np.ndarray, ppk: np.ndarray, ppc: np.ndarray, j: int, t: float, tp: float
) -> tuple[float, float, float]:
    """Desired angle [rad], rate [rad/s], acceleration [rad/s^2] of joint ``j`` at ``t`` (piece chosen from ``tp``).

    Parameters
    ----------
    G:
        The gait's joint table, one row per joint, columns :data:`~.layout.GAIT` (angles [rad], rates
        [rad/s], period [s], duty and phase shift as fractions of a period [-]).
    ppk:
        Knot times of the piecewise-cubic gaits [s].
    ppc:
        Local cubic coefficients per joint row and piece, ``(rows, pieces, 4)``, of the angle [rad] in
        the time since the piece's knot [s] (units rad, rad/s, rad/s^2, rad/s^3).
    j:
        Joint index, 0-based from the head.
    t:
        Time [s].
    tp:
        Time [s] that selects the smooth piece (the midpoint of the integrator's current segment).
    """
    kind = G[j, GAIT.kind]
    if kind == KIND_SINUSOID:
        b = G[j, GAIT.b]
        w = G[j, GAIT.rate_1]
        arg = w * t + G[j, GAIT.c]
        s = math.sin(arg)
        return G[j, GAIT.a] + b * s, b * w * math.cos(arg), -b * w * w * s
    if kind == KIND_BUEHLER:
        T = G[j, GAIT.period]
        shift = G[j, GAIT.shift]
        sp = tp * G[j, GAIT.inv_period] + shift
        k = math.floor(sp)
        t0 = (k - shift) * T  # start of this stroke's power stroke
        if sp - k < G[j, GAIT.duty]:
            r = G[j, GAIT.rate_1]
            return G[j, GAIT.a] + r * (t - t0), r, 0.0
        r = G[j, GAIT.rate_2]
        return G[j, GAIT.b] + r * (t - t0 - G[j, GAIT.duty] * T), r, 0.0
    # piecewise cubic (spline or linear interpolation of samples): column a is the joint's row in
    # ppc, duty flags linear pieces
    jj = int(G[j, GAIT.a])
    T = G[j, GAIT.period]
    nk = int(G[j, GAIT.n_knots])
    tsel = tp if G[j, GAIT.duty] == 1.0 else t  # linear pieces: select by the segment; cubic: by t
    tt = t
    if G[j, GAIT.periodic] == 1.0:
        kk = math.floor(tsel / T)
        tt = t - kk * T
        tsel = tsel - kk * T
    lo = 0
    hi = nk - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if ppk[mid] <= tsel:
            lo = mid
        else:
            hi = mid
    dt = tt - ppk[lo]
    c0 = ppc[jj, lo, 0]
    c1 = ppc[jj, lo, 1]
    c2 = ppc[jj, lo, 2]
    c3 = ppc[jj, lo, 3]
    return c0 + dt * (c1 + dt * (c2 + dt * c3)), c1 + dt * (2.0 * c2 + 3.0 * c3 * dt), 2.0 * c2 + 6.0 * c3 * dt


@leaf
def segment_lines(G: np.ndarray, tp: float, lines: np.ndarray) -> None:
    """For the segment containing ``tp``: Buehler joints follow a straight line ``a + r t``;
    ``lines[j] = (1, a, r)`` then, ``(0, 0, 0)`` for joints that need :func:`gait_eval`.

    Parameters
    ----------
    G:
        The gait's joint table (see :func:`gait_eval`) [mixed units, SI].
    tp:
        Time [s] inside the segment (its midpoint).
    lines:
        Output ``(n_joints, 3)``: a flag [-], the intercept ``a`` [rad] and the rate ``r`` [rad/s].
    """
    for j in range(G.shape[0]):
        if G[j, GAIT.kind] == KIND_BUEHLER:
            T = G[j, GAIT.period]
            shift = G[j, GAIT.shift]
            sp = tp * G[j, GAIT.inv_period] + shift
            k = math.floor(sp)
            t0 = (k - shift) * T
            if sp - k < G[j, GAIT.duty]:
                r = G[j, GAIT.rate_1]
                a = G[j, GAIT.a] - r * t0
            else:
                r = G[j, GAIT.rate_2]
                a = G[j, GAIT.b] - r * (t0 + G[j, GAIT.duty] * T)
            lines[j, 0] = 1.0
            lines[j, 1] = a
            lines[j, 2] = r
        else:
            lines[j, 0] = 0.0
            lines[j, 1] = 0.0
            lines[j, 2] = 0.0


# ---------------------------------------------------------------------------------------------
# joints: PD law, motor limit
# ---------------------------------------------------------------------------------------------


@leaf
def motor_torque(tau_pd: float, w: float, P: np.ndarray) -> float:
    """Clip the PD torque to what the motor can give at joint speed ``w``.

    Parameters
    ----------
    tau_pd:
        The unlimited PD torque [N m].
    w:
        Joint speed [rad/s].
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].

    Returns the torque [N m].
    """
    mm = int(P[PARAM.motor])
    if mm == MOTOR_DC:
        ts = P[PARAM.stall_torque]
        r = w / P[PARAM.no_load_speed]
        hi = ts * (1.0 - r)
        lo = -ts * (1.0 + r)
        return min(max(tau_pd, lo), hi)
    if mm == MOTOR_SYMMETRIC:
        lim = max(0.0, P[PARAM.stall_torque] * (1.0 - abs(w) / P[PARAM.no_load_speed]))
        return min(max(tau_pd, -lim), lim)
    return tau_pd


@leaf
def motor_bounds(P: np.ndarray, w: float) -> tuple[float, float]:
    """Lowest and highest torque [N m] the motor can give at joint speed ``w``.

    Parameters
    ----------
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].
    w:
        Joint speed [rad/s].
    """
    mm = int(P[PARAM.motor])
    ts = P[PARAM.stall_torque]
    if mm == MOTOR_DC:
        r = w / P[PARAM.no_load_speed]
        return -ts * (1.0 + r), ts * (1.0 - r)
    if mm == MOTOR_SYMMETRIC:
        lim = max(0.0, ts * (1.0 - abs(w) / P[PARAM.no_load_speed]))
        return -lim, lim
    return -math.inf, math.inf


@leaf
def torque_mode(P: np.ndarray, tau_pd: float, w: float) -> int:
    """Branch of the motor clip: 0 unsaturated, +1 at the upper bound, -1 at the lower bound.

    Parameters
    ----------
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].
    tau_pd:
        The unlimited PD torque [N m].
    w:
        Joint speed [rad/s].
    """
    lo, hi = motor_bounds(P, w)
    if tau_pd > hi:
        return 1
    if tau_pd < lo:
        return -1
    return 0


@leaf
def mode_torque(P: np.ndarray, mode: int, tau_pd: float, w: float) -> float:
    """Torque [N m] on a given branch of the clip, extended smoothly beyond it (for the integrator).

    Parameters
    ----------
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].
    mode:
        Branch [-]: 0 unsaturated, +1 upper bound, -1 lower bound (:func:`torque_mode`).
    tau_pd:
        The unlimited PD torque [N m].
    w:
        Joint speed [rad/s].
    """
    if mode == 0:
        return tau_pd
    lo, hi = motor_bounds(P, w)
    return hi if mode > 0 else lo


@leaf
def pd_torque(
    P: np.ndarray, G: np.ndarray, ppk: np.ndarray, ppc: np.ndarray, j: int, t: float, tp: float, phi: float, phid: float
) -> float:
    """The unlimited PD torque [N m] of joint ``j`` at joint angle ``phi`` and rate ``phid``.

    With ``P[PARAM.torque_command] != 0`` (the environments' torque actions) the joint's command
    signal is the torque demand itself [N m] and is returned as it is; the motor limit applies
    to it downstream exactly as to the PD torque.

    Parameters
    ----------
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].
    G, ppk, ppc:
        The gait as data (see :func:`gait_eval`): joint table (SI), knot times [s], cubic
        coefficients [rad, rad/s, rad/s^2, rad/s^3].
    j:
        Joint index, 0-based from the head.
    t:
        Time [s].
    tp:
        Time [s] that selects the gait's smooth piece.
    phi:
        Joint angle [rad].
    phid:
        Joint rate [rad/s].
    """
    thd, thdd, _ = gait_eval(G, ppk, ppc, j, t, tp)
    if P[PARAM.torque_command] != 0.0:
        return thd  # torque mode: the command is the torque demand [N m]
    return -P[PARAM.stiffness] * (phi - thd) - P[PARAM.damping] * (phid - thdd)


@leaf
def joint_torques(
    P: np.ndarray,
    G: np.ndarray,
    ppk: np.ndarray,
    ppc: np.ndarray,
    modes: np.ndarray,
    t: float,
    tp: float,
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
) -> tuple[float, float]:
    """Add every joint's motor-limited PD torque on its branch to ``tau[3 + j]``; return the joints'
    positive and net power [W, W] (the SC vector fields' joints).

    Parameters
    ----------
    P, G, ppk, ppc, t, tp:
        The parameters, the gait and the times as for :func:`pd_torque` [SI; times in s].
    modes:
        Motor branch of each joint [-] (0 unsaturated, +-1 at a bound; :func:`torque_mode`).
    q, qd:
        The generalised coordinates and velocities ``(N + 2,)`` [m, rad; m/s, rad/s].
    tau:
        The generalised forces ``(N + 2,)`` [N, N m]; the joint torques [N m] are added to ``tau[3:]``.
    """
    wpos = 0.0
    wnet = 0.0
    for j in range(int(P[PARAM.n_links]) - 1):
        phid = qd[3 + j]
        tpd = pd_torque(P, G, ppk, ppc, j, t, tp, q[3 + j], phid)
        tj = mode_torque(P, modes[j], tpd, phid)
        tau[3 + j] += tj
        p = tj * phid
        wnet += p
        if p > 0.0:
            wpos += p
    return wpos, wnet


@leaf
def fast_pd_torque(
    P: np.ndarray,
    G: np.ndarray,
    ppk: np.ndarray,
    ppc: np.ndarray,
    lines: np.ndarray,
    j: int,
    t: float,
    tp: float,
    phi: float,
    phid: float,
) -> float:
    """:func:`pd_torque` [N m], reading a Buehler joint's command from :func:`segment_lines`.

    Parameters
    ----------
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].
    G, ppk, ppc:
        The gait as data (see :func:`gait_eval`): joint table (SI), knot times [s], cubic
        coefficients [rad, rad/s, rad/s^2, rad/s^3].
    lines:
        The segment's straight-line commands from :func:`segment_lines` (flag [-], intercept [rad],
        rate [rad/s]).
    j:
        Joint index, 0-based from the head.
    t:
        Time [s].
    tp:
        Time [s] that selects the gait's smooth piece.
    phi:
        Joint angle [rad].
    phid:
        Joint rate [rad/s].
    """
    if lines[j, 0] == 1.0:
        r = lines[j, 2]
        if P[PARAM.torque_command] != 0.0:
            return lines[j, 1] + r * t
        return -P[PARAM.stiffness] * (phi - (lines[j, 1] + r * t)) - P[PARAM.damping] * (phid - r)
    return pd_torque(P, G, ppk, ppc, j, t, tp, phi, phid)


# ---------------------------------------------------------------------------------------------
# drag
# ---------------------------------------------------------------------------------------------


@leaf
def cp_offset(P: np.ndarray, i: int) -> float:
    """Signed distance [m] from link i's centroid to its centre of pressure, along the link axis.

    Parameters
    ----------
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].
    i:
        Link index, 0-based from the head.
    """
    b = int(P[PARAM.base_link])
    f = P[PARAM.center_of_pressure]
    if i < b:
        return (f - 0.5) * P[PARAM.link_length]
    if i > b:
        return (0.5 - f) * P[PARAM.link_length]
    return 0.0


_GL = 0.5 / math.sqrt(3.0)  # 2-point Gauss-Legendre nodes at the centre +- _GL * length


@leaf
def strip_drag(w: float, om: float, length: float, c: float) -> tuple[float, float, float]:
    """Strip-theory transverse drag of a link: force, moment about the centroid, dissipation.

    ``-(c/L) int w(s)|w(s)| ds`` over ``s`` in [-L/2, L/2] with ``w(s) = w + om s``, split at the
    sign change and integrated exactly by 2-point Gauss-Legendre on each piece.

    Parameters
    ----------
    w:
        Transverse velocity of the centroid [m/s].
    om:
        Angular velocity of the link [rad/s].
    length:
        Link length L [m].
    c:
        Transverse drag coefficient of the whole link [kg/m].

    Returns the force [N], the moment [N m] and the dissipated power [W].
    """
    h = 0.5 * length
    s0 = 0.0
    split = False
    if om != 0.0:
        s0 = -w / om
        split = -h < s0 < h
    f = 0.0
    m = 0.0
    d = 0.0
    for piece in range(2 if split else 1):
        if split:
            a = -h if piece == 0 else s0
            b = s0 if piece == 0 else h
        else:
            a = -h
            b = h
        mid = 0.5 * (a + b)
        ln = b - a
        for sg in (-1.0, 1.0):
            sk = mid + sg * _GL * ln
            v = w + om * sk
            av = abs(v)
            f -= 0.5 * ln * v * av
            m -= 0.5 * ln * sk * v * av
            d += 0.5 * ln * av * av * av
    k = c / length
    return k * f, k * m, k * d


# ---------------------------------------------------------------------------------------------
# linear algebra
# ---------------------------------------------------------------------------------------------


@leaf
def ldl_solve(A: np.ndarray, L: np.ndarray, S: np.ndarray, rb: int, rx: int, m: int) -> bool:
    """Solve ``A[:m,:m] x = S[rb, :m]`` into ``S[rx]`` by LDL^T, for symmetric positive definite A.

    ``L`` is scratch: below the diagonal the unit factor L, above it L*D, on it 1/D.
    Returns False if A is not positive definite.

    Parameters
    ----------
    A:
        The matrix (the mass matrix, mixed SI units: kg, kg m, kg m^2).
    L:
        Scratch of A's shape [units of A].
    S:
        Scratch rows holding the right-hand side and the solution (the units of ``A x``).
    rb:
        Row of ``S`` holding the right-hand side (index) [-].
    rx:
        Row of ``S`` receiving the solution (index) [-].
    m:
        Size of the system [-].
    """
    for j in range(m):
        d = A[j, j]
        for k in range(j):
            d -= L[j, k] * L[k, j]
        if not (d > 0.0):
            return False
        inv = 1.0 / d
        L[j, j] = inv
        for i in range(j + 1, m):
            v = A[i, j]
            for k in range(j):
                v -= L[i, k] * L[k, j]
            L[j, i] = v
            L[i, j] = v * inv
    for i in range(m):
        acc = S[rb, i]
        for k in range(i):
            acc -= L[i, k] * S[rx, k]
        S[rx, i] = acc
    for i in range(m - 1, -1, -1):
        acc = S[rx, i] * L[i, i]
        for k in range(i + 1, m):
            acc -= L[k, i] * S[rx, k]
        S[rx, i] = acc
    return True
