"""Compiled pieces of the hybrid and Lighthill swimmers (numba): the tabulated added mass and the
Lagrange dynamics ``qdd(q, qd, Q)``.

Imported by :mod:`aquarom.swimmer.hybrid_table` on first use, never with :mod:`aquarom.swimmer`.
Self-contained (it calls no other aquarom kernel, so numba's per-file cache cannot go stale).
The numpy twins these are tested against: :func:`aquarom.swimmer.hybrid_table.table_added_mass_numpy`
and :func:`aquarom.swimmer.hybrid._dynamics`.
"""

from __future__ import annotations

import math

import numpy as np

from ..integrate.numba_settings import kernel

__all__ = ["hermite_eval", "dynamics"]

_GL = 0.5 / math.sqrt(3.0)
_FD_Q = 1e-6  # as hybrid._FD_Q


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
    # drag
    f = np.zeros(m3)
    diss = 0.0
    for i in range(N):
        u, w, om = nu[3 * i], nu[3 * i + 1], nu[3 * i + 2]
        f[3 * i] = -cf * u * abs(u)
        diss += cf * abs(u) ** 3
        if strip:
            hh = 0.5 * L
            s0 = 0.0
            split = False
            if om != 0.0:
                s0 = -w / om
                split = -hh < s0 < hh
            fs = 0.0
            ms = 0.0
            ds = 0.0
            for piece in range(2 if split else 1):
                if split:
                    a0 = -hh if piece == 0 else s0
                    b0 = s0 if piece == 0 else hh
                else:
                    a0 = -hh
                    b0 = hh
                mid = 0.5 * (a0 + b0)
                ln = b0 - a0
                for sg in (-1.0, 1.0):
                    sk = mid + sg * _GL * ln
                    v = w + om * sk
                    av = abs(v)
                    fs -= 0.5 * ln * v * av
                    ms -= 0.5 * ln * sk * v * av
                    ds += 0.5 * ln * av * av * av
            kk = cl / L
            f[3 * i + 1] = kk * fs
            f[3 * i + 2] = kk * ms
            diss += kk * ds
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
    qdd[:] = np.linalg.solve(M, rhs)
    return float(diss)
