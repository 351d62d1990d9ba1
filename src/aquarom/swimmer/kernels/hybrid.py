r"""The compiled vector fields of the hybrid SC+PF and Lighthill swimmers, for the kernels' Dopri5 driver.

Both models have the SC state ``[q, qd, W+, W, E]`` and the SC joints; their bodies and fluid are
a link-frame mass matrix :math:`M_n(r)` (``3N x 3N``) on the link velocities :math:`\nu = B(q)\dot q`,
and Lagrange's equations :math:`M\ddot q = Q - \dot M\dot q + \partial T/\partial q` with
:math:`M = B^TM_nB` (derived in :mod:`aquarom.swimmer.hybrid`):

* hybrid, coupled added mass: :math:`M_n = M_c + S\hat M_f(r)S`, the tabulated panel solution
  (:func:`hermite_eval` on the table, its exact shape derivatives);
* hybrid, decoupled added mass (the SC limit), and Lighthill: a constant :math:`M_n = M_c`;
  Lighthill adds the tail's wake force (``P[PARAM.wake_added_mass]`` per unit length).

The drag is SC's (:func:`~.common.strip_drag`, :func:`~.common.cp_offset`: the same compiled code
as the SC kernels). :func:`hybrid_rhs` is the driver's vector field; :func:`dynamics` and
:func:`hermite_eval` are also what :mod:`aquarom.swimmer.hybrid_table` calls for the reference
backend's fast field (:mod:`aquarom.swimmer.hybrid_kernels` re-exports them).
"""

from __future__ import annotations

import math

import numpy as np

from ...integrate.numba_settings import kernel
from .common import cp_offset, joint_torques, strip_drag
from .layout import PARAM, SOURCE_ID

_FD_Q = 1e-6  # central-difference step for dB/dq [rad], as aquarom.swimmer.hybrid._FD_Q


@kernel(contract=True)
def built_from() -> int:
    """The :data:`~aquarom.swimmer.kernels.layout.SOURCE_ID` this module was compiled with."""
    return SOURCE_ID


@kernel(contract=True)
def hermite_eval(
    lo: float,
    h: float,
    F: np.ndarray,
    Fx: np.ndarray,
    Fy: np.ndarray,
    Fxy: np.ndarray,
    r1: float,
    r2: float,
    val: np.ndarray,
    d1: np.ndarray,
    d2: np.ndarray,
) -> bool:
    """Bicubic Hermite interpolation of every entry of a table on a square grid.

    Parameters
    ----------
    lo:
        First grid value of both axes [rad].
    h:
        Grid spacing [rad].
    F, Fx, Fy, Fxy:
        Nodal values and derivatives of ``E`` entries on the grid ``lo + h k``, ``(n, n, E)``
        [entry unit, per rad, per rad^2].
    r1, r2:
        The point [rad].
    val, d1, d2:
        Outputs ``(E,)``: the values and the two partial derivatives [entry unit, per rad].

    Returns False (NaN written) outside the grid.
    """
    n = F.shape[0]
    E = F.shape[2]
    s = (r1 - lo) / h
    u = (r2 - lo) / h
    if not (s >= 0.0 and u >= 0.0 and s <= n - 1 and u <= n - 1):
        for e in range(E):
            val[e] = np.nan
            d1[e] = np.nan
            d2[e] = np.nan
        return False
    i = min(int(s), n - 2)
    j = min(int(u), n - 2)
    t = s - i
    v = u - j
    # Hermite basis and derivatives (in t)
    ha = np.empty(4)
    hb = np.empty(4)
    dha = np.empty(4)
    dhb = np.empty(4)
    t2, t3 = t * t, t * t * t
    v2, v3 = v * v, v * v * v
    ha[0] = 2 * t3 - 3 * t2 + 1
    ha[1] = -2 * t3 + 3 * t2
    ha[2] = (t3 - 2 * t2 + t) * h
    ha[3] = (t3 - t2) * h
    dha[0] = (6 * t2 - 6 * t) / h
    dha[1] = (-6 * t2 + 6 * t) / h
    dha[2] = 3 * t2 - 4 * t + 1
    dha[3] = 3 * t2 - 2 * t
    hb[0] = 2 * v3 - 3 * v2 + 1
    hb[1] = -2 * v3 + 3 * v2
    hb[2] = (v3 - 2 * v2 + v) * h
    hb[3] = (v3 - v2) * h
    dhb[0] = (6 * v2 - 6 * v) / h
    dhb[1] = (-6 * v2 + 6 * v) / h
    dhb[2] = 3 * v2 - 4 * v + 1
    dhb[3] = 3 * v2 - 2 * v
    for e in range(E):
        a = 0.0
        ax = 0.0
        ay = 0.0
        for ci in range(2):
            for cj in range(2):
                f0 = F[i + ci, j + cj, e]
                fx = Fx[i + ci, j + cj, e]
                fy = Fy[i + ci, j + cj, e]
                fxy = Fxy[i + ci, j + cj, e]
                a += f0 * ha[ci] * hb[cj] + fx * ha[2 + ci] * hb[cj] + fy * ha[ci] * hb[2 + cj]
                a += fxy * ha[2 + ci] * hb[2 + cj]
                ax += f0 * dha[ci] * hb[cj] + fx * dha[2 + ci] * hb[cj] + fy * dha[ci] * hb[2 + cj]
                ax += fxy * dha[2 + ci] * hb[2 + cj]
                ay += f0 * ha[ci] * dhb[cj] + fx * ha[2 + ci] * dhb[cj] + fy * ha[ci] * dhb[2 + cj]
                ay += fxy * ha[2 + ci] * dhb[2 + cj]
        val[e] = a
        d1[e] = ax
        d2[e] = ay
    return True


@kernel(contract=True, inline="always")
def _bmat(q: np.ndarray, C: np.ndarray, b: int, L: float, out: np.ndarray) -> None:
    """``nu = B(q) qd`` (rows ``(u_i, w_i, omega_i)`` per link), as :func:`aquarom.swimmer.hybrid._B`."""
    N = C.shape[0]
    n = N + 2
    th = np.empty(N)
    for i in range(N):
        a = q[2]
        for j in range(N - 1):
            a += C[i, j] * q[3 + j]
        th[i] = a
    vx = np.zeros(N)
    vy = np.zeros(N)
    om = np.zeros(N)
    for k in range(n):
        # column k: unit generalised velocity e_k
        for i in range(N):
            om[i] = (1.0 if k == 2 else 0.0) + (C[i, k - 3] if k >= 3 else 0.0)
            vx[i] = 0.0
            vy[i] = 0.0
        vx[b] = 1.0 if k == 0 else 0.0
        vy[b] = 1.0 if k == 1 else 0.0
        for i in range(b + 1, N):
            vx[i] = vx[i - 1] + 0.5 * L * (om[i - 1] * math.sin(th[i - 1]) + om[i] * math.sin(th[i]))
            vy[i] = vy[i - 1] - 0.5 * L * (om[i - 1] * math.cos(th[i - 1]) + om[i] * math.cos(th[i]))
        for i in range(b - 1, -1, -1):
            vx[i] = vx[i + 1] - 0.5 * L * (om[i + 1] * math.sin(th[i + 1]) + om[i] * math.sin(th[i]))
            vy[i] = vy[i + 1] + 0.5 * L * (om[i + 1] * math.cos(th[i + 1]) + om[i] * math.cos(th[i]))
        for i in range(N):
            c, s = math.cos(th[i]), math.sin(th[i])
            out[3 * i, k] = c * vx[i] + s * vy[i]
            out[3 * i + 1, k] = -s * vx[i] + c * vy[i]
            out[3 * i + 2, k] = om[i]


@kernel(contract=True)
def dynamics(
    q: np.ndarray,
    qd: np.ndarray,
    Q: np.ndarray,
    Mn: np.ndarray,
    dMn: np.ndarray,
    C: np.ndarray,
    b: int,
    L: float,
    cf: float,
    cl: float,
    off: np.ndarray,
    strip: bool,
    wake_m: float,
    qdd: np.ndarray,
) -> float:
    """Lagrange's equations of bodies and fluid, as :func:`aquarom.swimmer.hybrid._dynamics`.

    Parameters
    ----------
    q, qd:
        Generalised coordinates and velocities ``(N+2,)`` [m, rad; m/s, rad/s].
    Q:
        External generalised force (the joints) ``(N+2,)`` [N, N m].
    Mn:
        Link-frame mass of bodies and fluid ``(3N, 3N)`` [kg, kg m, kg m^2].
    dMn:
        Its derivatives along ``q``, ``(N+2, 3N, 3N)`` [the same per m or rad].
    C:
        The heading map ``(N, N-1)`` [-].
    b:
        The base link [-].
    L:
        Link length [m].
    cf, cl:
        Per-link axial and transverse drag coefficients [kg/m].
    off:
        Centre-of-pressure offsets ``(N,)`` [m].
    strip:
        Strip-theory transverse drag (else at the centre of pressure) [-].
    wake_m:
        Lighthill's added mass per unit length for the tail's wake force, 0 for none [kg/m].
    qdd:
        Output: the generalised accelerations ``(N+2,)`` [m/s^2, rad/s^2].

    Returns the dissipation (drag and wake) [W].
    """
    N = C.shape[0]
    n = N + 2
    m3 = 3 * N
    B = np.empty((m3, n))
    _bmat(q, C, b, L, B)
    dB = np.zeros((n, m3, n))
    Bp = np.empty((m3, n))
    Bm = np.empty((m3, n))
    qq = q.copy()
    for k in range(2, n):
        qq[k] = q[k] + _FD_Q
        _bmat(qq, C, b, L, Bp)
        qq[k] = q[k] - _FD_Q
        _bmat(qq, C, b, L, Bm)
        qq[k] = q[k]
        for i in range(m3):
            for j in range(n):
                dB[k, i, j] = (Bp[i, j] - Bm[i, j]) / (2 * _FD_Q)
    nu = B @ qd
    Bd = np.zeros((m3, n))
    Mnd = np.zeros((m3, m3))
    for k in range(n):
        Bd += qd[k] * dB[k]
        Mnd += qd[k] * dMn[k]
    M = B.T @ Mn @ B
    Mnu = Mn @ nu
    Md_qd = Bd.T @ Mnu + B.T @ (Mnd @ nu) + B.T @ (Mn @ (Bd @ qd))
    dT = np.empty(n)
    for k in range(n):
        dT[k] = np.dot(dB[k] @ qd, Mnu) + 0.5 * np.dot(nu, dMn[k] @ nu)
    # SC's drag (the SC kernels' own strip integral)
    f = np.zeros(m3)
    diss = 0.0
    for i in range(N):
        u, w, om = nu[3 * i], nu[3 * i + 1], nu[3 * i + 2]
        f[3 * i] = -cf * u * abs(u)
        diss += cf * abs(u) ** 3
        if strip:
            fs, ms, ds = strip_drag(w, om, L, cl)
            f[3 * i + 1] = fs
            f[3 * i + 2] = ms
            diss += ds
        else:
            wcp = w + off[i] * om
            fn = -cl * wcp * abs(wcp)
            f[3 * i + 1] = fn
            f[3 * i + 2] = off[i] * fn
            diss += cl * abs(wcp) ** 3
    if wake_m > 0.0:
        u, w, om = nu[m3 - 3], nu[m3 - 2], nu[m3 - 1]
        wt = w - 0.5 * L * om
        fn = -wake_m * wt * u
        f[m3 - 3] += 0.5 * wake_m * wt * wt
        f[m3 - 2] += fn
        f[m3 - 1] += -0.5 * L * fn
        diss += 0.5 * wake_m * wt * wt * u
    rhs = Q + B.T @ f - Md_qd + dT
    if not (np.all(np.isfinite(M)) and np.all(np.isfinite(rhs))):
        qdd[:] = np.nan  # numba's solve raises on a non-finite matrix: a failed run instead
        return math.nan
    qdd[:] = np.linalg.solve(M, rhs)
    return float(diss)


@kernel(contract=True)
def heading_map(P: np.ndarray) -> np.ndarray:
    """``theta_i = theta_b + sum_j C[i, j] joint_j``, ``(N, N-1)`` [-] (as the reference's ``_heading_map``).

    Parameters
    ----------
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].
    """
    N = int(P[PARAM.n_links])
    b = int(P[PARAM.base_link])
    C = np.zeros((N, N - 1))
    for i in range(N):
        for j in range(N - 1):
            if b <= j < i:
                C[i, j] = 1.0
            elif i <= j < b:
                C[i, j] = -1.0
    return C


@kernel(contract=True)
def cp_offsets(P: np.ndarray) -> np.ndarray:
    """Centre-of-pressure offsets of every link, ``(N,)`` [m] (:func:`~.common.cp_offset`).

    Parameters
    ----------
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].
    """
    N = int(P[PARAM.n_links])
    off = np.empty(N)
    for i in range(N):
        off[i] = cp_offset(P, i)
    return off


@kernel(contract=True)
def hybrid_rhs(
    t: float,
    W: np.ndarray,
    ri: int,
    ro: int,
    P: np.ndarray,
    G: np.ndarray,
    ppk: np.ndarray,
    ppc: np.ndarray,
    tp: float,
    modes: np.ndarray,
    Mc: np.ndarray,
    TF: np.ndarray,
    iu: np.ndarray,
    C: np.ndarray,
    off: np.ndarray,
) -> None:
    """The hybrid / Lighthill vector field: reads ``y = W[ri] = [q, qdot, W+, W, E]``, writes ``W[ro]``;
    joint ``j`` on motor branch ``modes[j]`` (as :func:`~.sc.sc_rhs`).

    Parameters
    ----------
    t, W, ri, ro, P, G, ppk, ppc, tp, modes:
        As for :func:`~.sc.sc_rhs`: time [s], the work array [SI] and its rows [-], the parameters
        [SI], the gait [SI], the piece's time [s] and the motor branches [-].
    Mc:
        The constant part of the link-frame mass of bodies and fluid ``(3N, 3N)`` [kg, kg m, kg m^2].
    TF:
        The scaled coupled added-mass table ``(4, n, n, E)`` [kg, kg m, kg m^2; per rad, rad^2]:
        values and derivatives :math:`f, f_1, f_2, f_{12}` of its ``E`` upper-triangle entries, used
        when ``P[PARAM.coupled_table] == 1`` (three links).
    iu:
        Row and column of each table entry in the ``3N x 3N`` matrix, ``(E, 2)`` [-].
    C:
        The heading map (:func:`heading_map`) [-].
    off:
        Centre-of-pressure offsets (:func:`cp_offsets`) [m].
    """
    N = int(P[PARAM.n_links])
    n = N + 2
    m3 = 3 * N
    q = np.empty(n)
    qd = np.empty(n)
    for k in range(n):
        q[k] = W[ri, k]
        qd[k] = W[ri, n + k]
    Mn = Mc.copy()
    dMn = np.zeros((n, m3, m3))
    if P[PARAM.coupled_table] != 0.0:
        E = TF.shape[3]
        val = np.empty(E)
        d1 = np.empty(E)
        d2 = np.empty(E)
        inside = hermite_eval(P[PARAM.table_lo], P[PARAM.table_h], TF[0], TF[1], TF[2], TF[3], q[3], q[4], val, d1, d2)
        if not inside:  # a joint angle outside the table: a non-finite state ends the run
            for k in range(2 * n + 3):
                W[ro, k] = math.nan
            return
        for e in range(E):
            i = iu[e, 0]
            j = iu[e, 1]
            Mn[i, j] += val[e]
            dMn[3, i, j] = d1[e]
            dMn[4, i, j] = d2[e]
            if i != j:
                Mn[j, i] += val[e]
                dMn[3, j, i] = d1[e]
                dMn[4, j, i] = d2[e]
    Q = np.zeros(n)
    wpos, wnet = joint_torques(P, G, ppk, ppc, modes, t, tp, q, qd, Q)
    qdd = np.empty(n)
    diss = dynamics(
        q,
        qd,
        Q,
        Mn,
        dMn,
        C,
        int(P[PARAM.base_link]),
        P[PARAM.link_length],
        P[PARAM.drag_axial],
        P[PARAM.drag_transverse],
        off,
        P[PARAM.transverse_drag] != 0.0,
        P[PARAM.wake_added_mass],
        qdd,
    )
    for k in range(n):
        W[ro, k] = qd[k]
        W[ro, n + k] = qdd[k]
    W[ro, 2 * n] = wpos
    W[ro, 2 * n + 1] = wnet
    W[ro, 2 * n + 2] = diss


@kernel(contract=True)
def kinetic_energies(
    P: np.ndarray, Mc: np.ndarray, TF: np.ndarray, iu: np.ndarray, Y: np.ndarray, out: np.ndarray
) -> None:
    """Kinetic energy of bodies and fluid ``T = nu^T M_n(r) nu / 2`` at every state row of ``Y`` (as
    :func:`aquarom.swimmer.hybrid.hybrid_kinetic_energy` and
    :func:`aquarom.swimmer.lighthill.lighthill_kinetic_energy`; NaN outside the table).

    Parameters
    ----------
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].
    Mc, TF, iu:
        The constant link-frame mass [kg, kg m, kg m^2], the coupled added-mass table [the same, per
        rad and rad^2] and its entries' positions [-] (see :func:`hybrid_rhs`).
    Y:
        States ``(m, 2(N+2) + 3)`` [SI: m, rad, m/s, rad/s, J].
    out:
        Output ``(m,)``: the kinetic energies [J].
    """
    N = int(P[PARAM.n_links])
    n = N + 2
    m3 = 3 * N
    C = heading_map(P)
    b = int(P[PARAM.base_link])
    L = P[PARAM.link_length]
    B = np.empty((m3, n))
    E = TF.shape[3]
    val = np.empty(E)
    d1 = np.empty(E)
    d2 = np.empty(E)
    q = np.empty(n)
    for s in range(Y.shape[0]):
        for k in range(n):
            q[k] = Y[s, k]
        Mn = Mc.copy()
        if P[PARAM.coupled_table] != 0.0:
            if not hermite_eval(
                P[PARAM.table_lo], P[PARAM.table_h], TF[0], TF[1], TF[2], TF[3], q[3], q[4], val, d1, d2
            ):
                out[s] = math.nan
                continue
            for e in range(E):
                i = iu[e, 0]
                j = iu[e, 1]
                Mn[i, j] += val[e]
                if i != j:
                    Mn[j, i] += val[e]
        _bmat(q, C, b, L, B)
        nu = B @ Y[s, n : 2 * n].copy()
        out[s] = 0.5 * np.dot(nu, Mn @ nu)
