"""The slender-cylinder vector field of the three-link swimmer, written out in scalar form.

The fast path of the default equations (Kirchhoff added mass at the centroids, drag at the
centres of pressure) for N = 3: the same equations as the generic
:func:`aquarom.swimmer.kernels.sc.sc_rhs`, unrolled, with the 5x5 system solved through
the structure of its mass matrix (the head's and tail's joint columns never meet). It is
tested against the generic path (``tests/swimmer/test_sc.py``) and kept because it pays:
``benchmarks/swimmer_speed.py`` measured it 3.2x faster than the generic path on the Table I
rowing run (kernel alone, 0.76 against 2.45 ms) and 3.4x on 300 random Buehler gaits (0.23
against 0.76 s, one thread; 2 shared cores, load 3). It stays only while that ratio is at
least 1.3x.
"""

from __future__ import annotations

import math

import numpy as np

from ...integrate.numba_settings import kernel
from .common import fast_pd_torque, leaf, mode_torque
from .layout import PARAM, SOURCE_ID


@kernel(contract=True)
def built_from() -> int:
    """The :data:`~aquarom.swimmer.kernels.layout.SOURCE_ID` this module was compiled with."""
    return SOURCE_ID


@leaf
def solve3link(
    m00: float,
    m01: float,
    m02: float,
    m03: float,
    m04: float,
    m11: float,
    m12: float,
    m13: float,
    m14: float,
    m22: float,
    m23: float,
    m24: float,
    m33: float,
    m44: float,
    b0: float,
    b1: float,
    b2: float,
    b3: float,
    b4: float,
) -> tuple[float, float, float, float, float, bool]:
    """Solve the 5x5 SPD system of the three-link swimmer whose joint block is diagonal (m34 = 0).

    The joint accelerations are eliminated (Schur complement on the 3x3 group block), which is
    solved by its adjugate: three divisions, two of them independent.

    The system is ``M qdd = b`` in the generalised coordinates ``q = [x, y, theta, joint_1,
    joint_2]``; returns ``qdd`` ([m/s^2, m/s^2, rad/s^2, rad/s^2, rad/s^2]) and False when ``M`` is
    not positive definite.

    Parameters
    ----------
    m00, m01, m11:
        Mass-matrix entries of the translations [kg].
    m02, m03, m04, m12, m13, m14:
        Translation-rotation coupling entries [kg m].
    m22, m23, m24, m33, m44:
        Rotational entries [kg m^2].
    b0, b1:
        Right-hand side of the translations, Q - h [N].
    b2, b3, b4:
        Right-hand side of the heading and the two joints [N m].
    """
    if not (m33 > 0.0 and m44 > 0.0):
        return 0.0, 0.0, 0.0, 0.0, 0.0, False
    i3 = 1.0 / m33
    i4 = 1.0 / m44
    # S = A - B D^-1 B^T, r = b_g - B D^-1 b_r
    s00 = m00 - m03 * m03 * i3 - m04 * m04 * i4
    s01 = m01 - m03 * m13 * i3 - m04 * m14 * i4
    s02 = m02 - m03 * m23 * i3 - m04 * m24 * i4
    s11 = m11 - m13 * m13 * i3 - m14 * m14 * i4
    s12 = m12 - m13 * m23 * i3 - m14 * m24 * i4
    s22 = m22 - m23 * m23 * i3 - m24 * m24 * i4
    c3 = b3 * i3
    c4 = b4 * i4
    r0 = b0 - m03 * c3 - m04 * c4
    r1 = b1 - m13 * c3 - m14 * c4
    r2 = b2 - m23 * c3 - m24 * c4
    a00 = s11 * s22 - s12 * s12
    a01 = s02 * s12 - s01 * s22
    a02 = s01 * s12 - s02 * s11
    a11 = s00 * s22 - s02 * s02
    a12 = s01 * s02 - s00 * s12
    a22 = s00 * s11 - s01 * s01
    det = s00 * a00 + s01 * a01 + s02 * a02
    if not (det > 0.0 and a00 > 0.0 and s00 > 0.0):
        return 0.0, 0.0, 0.0, 0.0, 0.0, False
    idet = 1.0 / det
    x0 = (a00 * r0 + a01 * r1 + a02 * r2) * idet
    x1 = (a01 * r0 + a11 * r1 + a12 * r2) * idet
    x2 = (a02 * r0 + a12 * r1 + a22 * r2) * idet
    x3 = c3 - (m03 * x0 + m13 * x1 + m23 * x2) * i3
    x4 = c4 - (m04 * x0 + m14 * x1 + m24 * x2) * i4
    return x0, x1, x2, x3, x4, True


@leaf
def sc_rhs3(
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
    lines: np.ndarray,
) -> None:
    """The slender-cylinder vector field for three links in scalar form (the fast path).

    The same equations as :func:`aquarom.swimmer.kernels.sc.sc_rhs` (Lagrange with Kirchhoff added mass,
    drag at the centres of pressure, motor-limited PD joints), written out for
    N = 3 with the central link as base: link 0 (head) has heading theta - joint_1,
    link 2 (tail) theta + joint_2. Tested against the generic path.

    Parameters
    ----------
    t, W, ri, ro, P, G, ppk, ppc, tp, modes:
        As for :func:`~.sc.sc_rhs`: time [s], the work array [SI] and its rows [-], the parameters
        [SI], the gait [SI], the piece's time [s] and the motor branches [-].
    lines:
        The segment's straight-line joint commands from :func:`~.common.segment_lines` (flag [-],
        intercept [rad], rate [rad/s]).
    """
    mu = P[PARAM.mass_axial]
    mw = P[PARAM.mass_transverse]
    it = P[PARAM.inertia_rot]
    h = 0.5 * P[PARAM.link_length]
    cf = P[PARAM.drag_axial]
    cl = P[PARAM.drag_transverse]
    f = P[PARAM.center_of_pressure]
    off0 = (f - 0.5) * P[PARAM.link_length]
    off2 = (0.5 - f) * P[PARAM.link_length]
    th = W[ri, 2]
    p1 = W[ri, 3]
    p2 = W[ri, 4]
    vx = W[ri, 5]
    vy = W[ri, 6]
    om = W[ri, 7]
    pd1 = W[ri, 8]
    pd2 = W[ri, 9]
    c1 = math.cos(th)
    s1 = math.sin(th)
    c0 = math.cos(th - p1)
    s0 = math.sin(th - p1)
    c2 = math.cos(th + p2)
    s2 = math.sin(th + p2)
    cp1 = c1 * c0 + s1 * s0  # cos(joint_1)
    sp1 = s1 * c0 - c1 * s0  # sin(joint_1)
    cp2 = c2 * c1 + s2 * s1  # cos(joint_2)
    sp2 = s2 * c1 - c2 * s1  # sin(joint_2)
    w0z = om - pd1
    w2z = om + pd2
    # link-frame Jacobians (columns x, y, theta, joint): U along the link, N across it
    u1x, u1y = c1, s1
    n1x, n1y = -s1, c1
    u0x, u0y, u0t = c0, s0, -h * sp1
    n0x, n0y, n0t, n0j = -s0, c0, h * (1.0 + cp1), -h
    u2x, u2y, u2t = c2, s2, -h * sp2
    n2x, n2y, n2t, n2j = -s2, c2, -h * (1.0 + cp2), -h
    # link-frame velocities
    uu1 = u1x * vx + u1y * vy
    ww1 = n1x * vx + n1y * vy
    uu0 = u0x * vx + u0y * vy + u0t * om
    ww0 = n0x * vx + n0y * vy + n0t * om + n0j * pd1
    uu2 = u2x * vx + u2y * vy + u2t * om
    ww2 = n2x * vx + n2y * vy + n2t * om + n2j * pd2
    # mass matrix (upper triangle); the joint columns of the head and tail never meet: m34 = 0
    m00 = mu * (u0x * u0x + u1x * u1x + u2x * u2x) + mw * (n0x * n0x + n1x * n1x + n2x * n2x)
    m01 = mu * (u0x * u0y + u1x * u1y + u2x * u2y) + mw * (n0x * n0y + n1x * n1y + n2x * n2y)
    m11 = mu * (u0y * u0y + u1y * u1y + u2y * u2y) + mw * (n0y * n0y + n1y * n1y + n2y * n2y)
    m02 = mu * (u0x * u0t + u2x * u2t) + mw * (n0x * n0t + n2x * n2t)
    m12 = mu * (u0y * u0t + u2y * u2t) + mw * (n0y * n0t + n2y * n2t)
    m22 = mu * (u0t * u0t + u2t * u2t) + mw * (n0t * n0t + n2t * n2t) + 3.0 * it
    m03 = mw * n0x * n0j
    m13 = mw * n0y * n0j
    m23 = mw * n0t * n0j - it
    m33 = mw * n0j * n0j + it
    m04 = mw * n2x * n2j
    m14 = mw * n2y * n2j
    m24 = mw * n2t * n2j + it
    m44 = mw * n2j * n2j + it
    # velocity-product accelerations in the link frames
    w1s = om * om
    a0u0 = -h * (w1s * cp1 + w0z * w0z)
    a0n0 = -h * w1s * sp1
    a0u2 = h * (w1s * cp2 + w2z * w2z)
    a0n2 = -h * w1s * sp2
    dmu = mu - mw
    # link 1 (no velocity-product acceleration, centre of pressure at the centroid)
    fu = om * dmu * ww1
    fn = om * dmu * uu1
    au = abs(uu1)
    aw = abs(ww1)
    gu1 = -cf * uu1 * au - fu
    gn1 = -cl * ww1 * aw - fn
    gw1 = dmu * uu1 * ww1
    diss = cf * au * au * au + cl * aw * aw * aw
    # link 0
    fu = mu * a0u0 + w0z * dmu * ww0
    fn = mw * a0n0 + w0z * dmu * uu0
    wcp = ww0 + off0 * w0z
    au = abs(uu0)
    aw = abs(wcp)
    Fn = -cl * wcp * aw
    gu0 = -cf * uu0 * au - fu
    gn0 = Fn - fn
    gw0 = Fn * off0 + dmu * uu0 * ww0
    diss += cf * au * au * au + cl * aw * aw * aw
    # link 2
    fu = mu * a0u2 + w2z * dmu * ww2
    fn = mw * a0n2 + w2z * dmu * uu2
    wcp = ww2 + off2 * w2z
    au = abs(uu2)
    aw = abs(wcp)
    Fn = -cl * wcp * aw
    gu2 = -cf * uu2 * au - fu
    gn2 = Fn - fn
    gw2 = Fn * off2 + dmu * uu2 * ww2
    diss += cf * au * au * au + cl * aw * aw * aw
    # joint torques
    tpd = fast_pd_torque(P, G, ppk, ppc, lines, 0, t, tp, p1, pd1)
    tau1 = mode_torque(P, modes[0], tpd, pd1)
    tpd = fast_pd_torque(P, G, ppk, ppc, lines, 1, t, tp, p2, pd2)
    tau2 = mode_torque(P, modes[1], tpd, pd2)
    # generalised forces Q - h
    b0 = gu0 * u0x + gn0 * n0x + gu1 * u1x + gn1 * n1x + gu2 * u2x + gn2 * n2x
    b1 = gu0 * u0y + gn0 * n0y + gu1 * u1y + gn1 * n1y + gu2 * u2y + gn2 * n2y
    b2 = gu0 * u0t + gn0 * n0t + gw0 + gw1 + gu2 * u2t + gn2 * n2t + gw2
    b3 = gn0 * n0j - gw0 + tau1
    b4 = gn2 * n2j + gw2 + tau2
    x0, x1, x2, x3, x4, ok = solve3link(
        m00, m01, m02, m03, m04, m11, m12, m13, m14, m22, m23, m24, m33, m44, b0, b1, b2, b3, b4
    )
    W[ro, 0] = vx
    W[ro, 1] = vy
    W[ro, 2] = om
    W[ro, 3] = pd1
    W[ro, 4] = pd2
    if ok:
        W[ro, 5] = x0
        W[ro, 6] = x1
        W[ro, 7] = x2
        W[ro, 8] = x3
        W[ro, 9] = x4
    else:
        for k in range(5, 10):
            W[ro, k] = math.nan
    p = tau1 * pd1
    q = tau2 * pd2
    W[ro, 10] = max(p, 0.0) + max(q, 0.0)
    W[ro, 11] = p + q
    W[ro, 12] = diss
