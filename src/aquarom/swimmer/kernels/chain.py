"""Chain kinematics, mass matrix and generalised forces of an N-link chain (both models), compiled.

The equations are derived in :mod:`aquarom.swimmer.kernels` (the package docstring). The
generic path works for any number of links and every SC variant; the scratch array ``S``
holds one row per quantity (:data:`~aquarom.swimmer.kernels.layout.SROW`), one column per
link or generalised coordinate.
"""

from __future__ import annotations

import math

import numpy as np

from ...integrate.numba_settings import kernel
from .common import cp_offset, leaf, strip_drag
from .layout import N_SROWS, PARAM, SOURCE_ID, SROW


@kernel(contract=True)
def built_from() -> int:
    """The :data:`~aquarom.swimmer.kernels.layout.SOURCE_ID` this module was compiled with."""
    return SOURCE_ID


@kernel(contract=True)
def alloc_ws(N: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scratch arrays of one simulation: ``(S, M, Lfactor)``.

    Parameters
    ----------
    N:
        Number of links [-].
    """
    n = N + 2
    return np.zeros((N_SROWS, n)), np.zeros((n, n)), np.zeros((n, n))


@leaf
def chain(S: np.ndarray, P: np.ndarray) -> None:
    """Headings, their cos/sin, angular velocities, centroids, joints and the
    velocity-product centroid accelerations of every link (rows of ``S``), from the
    generalised coordinates in ``S[SROW.q]`` and velocities in ``S[SROW.qd]``.

    Generalised coordinates ``q = [x, y, theta_b, joint_1 .. joint_{N-1}]`` ((x, y) the base
    link's centroid, theta_b its heading); ``joint_j = theta_{j+1} - theta_j``.

    Parameters
    ----------
    S:
        Scratch rows :data:`~.layout.SROW`: reads ``q`` [m, m, rad, rad, ...] and ``qd`` [m/s,
        rad/s], writes headings [rad], angular velocities [rad/s], centroids and joints [m] and the
        velocity-product accelerations [m/s^2].
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].
    """
    N = int(P[PARAM.n_links])
    b = int(P[PARAM.base_link])
    hl = 0.5 * P[PARAM.link_length]
    S[SROW.th, b] = S[SROW.q, 2]
    S[SROW.om, b] = S[SROW.qd, 2]
    for i in range(b + 1, N):
        S[SROW.th, i] = S[SROW.th, i - 1] + S[SROW.q, 2 + i]
        S[SROW.om, i] = S[SROW.om, i - 1] + S[SROW.qd, 2 + i]
    for i in range(b - 1, -1, -1):
        S[SROW.th, i] = S[SROW.th, i + 1] - S[SROW.q, 3 + i]
        S[SROW.om, i] = S[SROW.om, i + 1] - S[SROW.qd, 3 + i]
    for i in range(N):
        S[SROW.ct, i] = math.cos(S[SROW.th, i])
        S[SROW.st, i] = math.sin(S[SROW.th, i])
    S[SROW.cx, b] = S[SROW.q, 0]
    S[SROW.cy, b] = S[SROW.q, 1]
    S[SROW.ax, b] = 0.0
    S[SROW.ay, b] = 0.0
    for i in range(b + 1, N):
        S[SROW.px, i - 1] = S[SROW.cx, i - 1] - hl * S[SROW.ct, i - 1]
        S[SROW.py, i - 1] = S[SROW.cy, i - 1] - hl * S[SROW.st, i - 1]
        S[SROW.cx, i] = S[SROW.px, i - 1] - hl * S[SROW.ct, i]
        S[SROW.cy, i] = S[SROW.py, i - 1] - hl * S[SROW.st, i]
        w1 = S[SROW.om, i - 1] * S[SROW.om, i - 1]
        w2 = S[SROW.om, i] * S[SROW.om, i]
        S[SROW.ax, i] = S[SROW.ax, i - 1] + hl * (w1 * S[SROW.ct, i - 1] + w2 * S[SROW.ct, i])
        S[SROW.ay, i] = S[SROW.ay, i - 1] + hl * (w1 * S[SROW.st, i - 1] + w2 * S[SROW.st, i])
    for i in range(b - 1, -1, -1):
        S[SROW.px, i] = S[SROW.cx, i + 1] + hl * S[SROW.ct, i + 1]
        S[SROW.py, i] = S[SROW.cy, i + 1] + hl * S[SROW.st, i + 1]
        S[SROW.cx, i] = S[SROW.px, i] + hl * S[SROW.ct, i]
        S[SROW.cy, i] = S[SROW.py, i] + hl * S[SROW.st, i]
        w1 = S[SROW.om, i + 1] * S[SROW.om, i + 1]
        w2 = S[SROW.om, i] * S[SROW.om, i]
        S[SROW.ax, i] = S[SROW.ax, i + 1] - hl * (w1 * S[SROW.ct, i + 1] + w2 * S[SROW.ct, i])
        S[SROW.ay, i] = S[SROW.ay, i + 1] - hl * (w1 * S[SROW.st, i + 1] + w2 * S[SROW.st, i])


@leaf
def link_jacobian(P: np.ndarray, S: np.ndarray, i: int) -> tuple[int, int]:
    """Link-frame Jacobian rows of link i (SROW.ju along, SROW.jn across, SROW.jw angular) on its
    active columns ``{0, 1, 2} U [3 + j0, 3 + j0 + cnt)``; returns ``(j0, cnt)``.

    Parameters
    ----------
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].
    S:
        Scratch rows :data:`~.layout.SROW` after :func:`chain`; the rows written hold the centroid
        velocity per generalised velocity, [-] in the x, y columns and [m] (m/s per rad/s) in the
        angle columns, and the angular velocity per generalised velocity ([-], 0 or +-1).
    i:
        Link index, 0-based from the head.
    """
    b = int(P[PARAM.base_link])
    c = S[SROW.ct, i]
    s = S[SROW.st, i]
    cx = S[SROW.cx, i]
    cy = S[SROW.cy, i]
    S[SROW.ju, 0] = c
    S[SROW.ju, 1] = s
    S[SROW.jn, 0] = -s
    S[SROW.jn, 1] = c
    S[SROW.jw, 0] = 0.0
    S[SROW.jw, 1] = 0.0
    # a rotation about a point p moves the centroid by S(r - p): along the link -n.(r - p),
    # across it e.(r - p)
    dx = cx - S[SROW.cx, b]
    dy = cy - S[SROW.cy, b]
    S[SROW.ju, 2] = s * dx - c * dy
    S[SROW.jn, 2] = c * dx + s * dy
    S[SROW.jw, 2] = 1.0
    if i > b:
        j0 = b
        cnt = i - b
        sg = 1.0
    else:
        j0 = i
        cnt = b - i
        sg = -1.0
    for j in range(j0, j0 + cnt):
        dx = cx - S[SROW.px, j]
        dy = cy - S[SROW.py, j]
        S[SROW.ju, 3 + j] = sg * (s * dx - c * dy)
        S[SROW.jn, 3 + j] = sg * (c * dx + s * dy)
        S[SROW.jw, 3 + j] = sg
    return j0, cnt


@leaf
def dynamics(S: np.ndarray, M: np.ndarray, P: np.ndarray, with_bias: bool) -> float:
    """Assemble the mass matrix ``M`` and ``Q - h`` (row SROW.rhs) without joint torques.

    Returns the drag dissipation [W]. ``with_bias=False`` assembles ``M`` only.

    Each link's inertia is one or two "parts", each a diagonal tensor in the link frame
    about a point of the link axis at offset ``a`` from the centroid: the body and its added
    mass together at the centroid (default), or, with the added mass referred to the outer
    links' inner joints (``PARAM.added_mass_origin``), the body at the centroid and the added mass at the joint.
    A part at ``p = c + a e`` moves with ``u_p = u``, ``w_p = w + a omega``, and its
    velocity-product acceleration is ``a0 - a omega^2 e``.

    Parameters
    ----------
    S:
        Scratch rows :data:`~.layout.SROW`: reads ``q`` and ``qd`` (SI: m, rad, m/s, rad/s), writes
        the kinematics and ``Q - h`` [N, N m] in row ``SROW.rhs``.
    M:
        Output: the mass matrix [kg, kg m, kg m^2 by block].
    P:
        The simulation's parameter vector :data:`~.layout.PARAM` [SI, each slot in its own unit].
    with_bias:
        Also assemble ``Q - h`` and the drag (otherwise ``M`` only).
    """
    chain(S, P)
    N = int(P[PARAM.n_links])
    b = int(P[PARAM.base_link])
    n = N + 2
    cf = P[PARAM.drag_axial]
    cl = P[PARAM.drag_transverse]
    paper_form = P[PARAM.added_mass_form] == 1.0
    strip = P[PARAM.transverse_drag] == 1.0
    amref = P[PARAM.added_mass_origin] == 1.0
    for r in range(n):
        S[SROW.rhs, r] = 0.0
        for cc in range(r, n):
            M[r, cc] = 0.0
    diss = 0.0
    for i in range(N):
        j0, cnt = link_jacobian(P, S, i)
        na = 3 + cnt
        u = 0.0
        w = 0.0
        for a in range(na):
            r = a if a < 3 else j0 + a
            u += S[SROW.ju, r] * S[SROW.qd, r]
            w += S[SROW.jn, r] * S[SROW.qd, r]
        c = S[SROW.ct, i]
        s = S[SROW.st, i]
        wz = S[SROW.om, i]
        a0u = c * S[SROW.ax, i] + s * S[SROW.ay, i]
        a0n = -s * S[SROW.ax, i] + c * S[SROW.ay, i]
        split = amref and i != b
        gu = 0.0
        gn = 0.0
        gw = 0.0
        for part in range(2 if split else 1):
            if split and part == 0:
                off_p, mu, mw, it = 0.0, P[PARAM.link_mass], P[PARAM.link_mass], P[PARAM.link_inertia]
            elif split:
                off_p = 0.5 * P[PARAM.link_length] if i > b else -0.5 * P[PARAM.link_length]
                mu, mw, it = (
                    P[PARAM.mass_axial] - P[PARAM.link_mass],
                    P[PARAM.mass_transverse] - P[PARAM.link_mass],
                    P[PARAM.inertia_rot] - P[PARAM.link_inertia],
                )
            else:
                off_p, mu, mw, it = 0.0, P[PARAM.mass_axial], P[PARAM.mass_transverse], P[PARAM.inertia_rot]
            for a in range(na):
                r = a if a < 3 else j0 + a
                ur = mu * S[SROW.ju, r]
                nr = mw * (S[SROW.jn, r] + off_p * S[SROW.jw, r])
                wr = it * S[SROW.jw, r]
                for bb in range(a, na):
                    cc = bb if bb < 3 else j0 + bb
                    M[r, cc] += (
                        ur * S[SROW.ju, cc] + nr * (S[SROW.jn, cc] + off_p * S[SROW.jw, cc]) + wr * S[SROW.jw, cc]
                    )
            if with_bias:
                wp = w + off_p * wz
                a0up = a0u - off_p * wz * wz
                # inertial terms: A a0 + w (mu - mw)(w e + u n), Munk moment (mw - mu) u w
                if paper_form:
                    # sec. III-B's printed F_A = -R M_a R^T p'': no dR/dt terms, no Munk moment
                    fu = mu * a0up
                    fn = mw * a0n
                    munk = 0.0
                else:
                    fu = mu * a0up + wz * (mu - mw) * wp
                    fn = mw * a0n + wz * (mu - mw) * u
                    munk = (mw - mu) * u * wp
                # the part's transverse row is JN + off_p JW: its normal force adds off_p * fn to the moment
                gu -= fu
                gn -= fn
                gw -= munk + off_p * fn
        if with_bias:
            au = abs(u)
            Fu = -cf * u * au
            if strip:
                Fn, Mn, dn = strip_drag(w, wz, P[PARAM.link_length], cl)
                diss += cf * au * au * au + dn
            else:
                off = cp_offset(P, i)
                wcp = w + off * wz
                aw = abs(wcp)
                Fn = -cl * wcp * aw
                Mn = Fn * off
                diss += cf * au * au * au + cl * aw * aw * aw
            gu += Fu
            gn += Fn
            gw += Mn
            for a in range(na):
                r = a if a < 3 else j0 + a
                S[SROW.rhs, r] += gu * S[SROW.ju, r] + gn * S[SROW.jn, r] + gw * S[SROW.jw, r]
    for r in range(n):
        for cc in range(r):
            M[r, cc] = M[cc, r]
    return diss
