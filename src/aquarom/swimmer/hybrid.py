r"""The hybrid SC+PF swimmer (``simulate(..., model="hybrid")``): its derivation and the plain numpy implementation.

The links carry the robot's body inertia (as in SC) and the fluid's kinetic energy is the
potential flow's, with the links **hydrodynamically coupled**: the 3N x 3N added-mass matrix
:math:`M_f(r)` of N ellipses in one unbounded ideal fluid (each link's motion moves the fluid
around every other link), computed by a boundary-element (constant source panel) solution of
the exterior Neumann problem (:func:`~aquarom.swimmer.hybrid.coupled_added_mass`). The joints are SC's motor-limited
PD joints, and SC's drag acts as generalised dissipative forces. The derivation is in the
docstring below and rendered in the modelling page of the docs.

Model
=====
Link-frame velocities :math:`\nu = (u_1, w_1, \omega_1, \dots, u_N, w_N, \omega_N)` (centroid
velocity along and across each link, its rate) are linear in the generalised velocities,
:math:`\nu = B(q)\dot q`; they are invariant under rigid motions of the plane, so the kinetic
energy of bodies and fluid

.. math:: T = \tfrac12 \nu^T \big(M_b + M_f(r)\big)\nu,\qquad M_b = \mathrm{diag}(m, m, I, \dots)

depends on the shape :math:`r = (\phi_1..\phi_{N-1})` and the velocities only. In body
coordinates (:math:`\xi` the central link's velocity in its own frame) it is
:math:`T = \tfrac12 (\xi, \dot r)^T \mathbb{M}(r) (\xi, \dot r)` with the reduced mass matrix
:math:`\mathbb{M} = \begin{pmatrix}\mathbb{M}_{\xi\xi} & \mathbb{M}_{\xi r}\\ \cdot & \mathbb{M}_{rr}\end{pmatrix}`,
and the Euler-Poincare (Kirchhoff) equations are, with :math:`p = \mathbb{M}_{\xi\xi}\xi + \mathbb{M}_{\xi r}\dot r`
the body-frame impulse :math:`(P_u, P_w, H)` and :math:`F_\xi` the body-frame drag,

.. math:: \dot P_u = \omega P_w + F_u,\quad \dot P_w = -\omega P_u + F_w,\quad
          \dot H = wP_u - uP_w + F_\omega,

.. math:: \tfrac{d}{dt}\big(\mathbb{M}_{r\xi}\xi + \mathbb{M}_{rr}\dot r\big)
          - \tfrac12 (\xi,\dot r)^T \tfrac{\partial\mathbb{M}}{\partial r}(\xi,\dot r) = \tau + F_r,

the terms :math:`\partial\mathbb{M}/\partial r` (the coupled added mass changes with the
shape) driving the swimming. The implementation integrates the equivalent Lagrange equations
in :math:`q = (x, y, \theta_b, r)`: :math:`M(q) = B^T(M_b + M_f)B`,
:math:`M\ddot q = Q - \dot M\dot q + \partial T/\partial q`, with :math:`\partial M_f/\partial r`
by central differences of the panel solution and :math:`\partial B/\partial q` by central
differences of the (smooth, trigonometric) velocity recursion.

Generalised forces: the joint torques :math:`Q_{\phi_j} = \tau_j` (SC's PD law and motor
limit) and SC's quadratic drag (eq. 1, at the centre of pressure, or strip theory), each link's
force and moment mapped through :math:`B`: :math:`Q_d = B^T f`, so the drag power is
:math:`\dot q^T Q_d = \nu^T f = -(C_{df}|u|^3 + C_{dL}|w_{cp}|^3) \le 0` (SC has no linear drag
terms). Energy balance: :math:`dT/dt = \sum_j\tau_j\dot\phi_j - P_{drag}`, i.e.
``net_work = T(t) - T(0) + drag_dissipation`` (tested). Without drag the world-frame impulse
(:func:`~aquarom.swimmer.hybrid.hybrid_impulse`) is conserved, and from rest the motion is the kinematic
reconstruction :math:`\xi_{world} = -A(r)\dot r` with :math:`A = M_{gg}^{-1}M_{gr}`
(:func:`~aquarom.swimmer.hybrid.hybrid_connection`) -- the PF model with this swimmer's (coupled) masses.

Added-mass scaling (a choice: the PF ellipses are 2-D, per unit depth, and their masses are not
Table I's). :math:`M_f = S\,\hat M_f(r)\,S` with :math:`\hat M_f` the panel solution for the
ellipses of :meth:`~aquarom.swimmer.SwimmerParams.pf_ellipse` and :math:`S` diagonal, chosen so that an isolated
link gets exactly SC's per-link added masses :math:`(m_{ff}, m_{LL}, m_{\theta\theta})`
(:math:`S^2` = target / the same discretisation's isolated-ellipse value). Hence
``added_mass_coupling="decoupled"`` (the coupling blocks off, each block the isolated
link's) **is the SC model** (centroid added-mass origin, Kirchhoff form; tested), and
far-apart links recover it continuously. Only ``added_mass_origin="centroid"`` and
``added_mass_form="kirchhoff"`` are meaningful for the hybrid (others are refused).

Tabulated or direct (``SwimmerParams.hybrid_added_mass``): by default (``"table"``, three links)
:math:`\hat M_f(r)` and its shape derivatives come from a bicubic table built once per geometry
(:mod:`aquarom.swimmer.hybrid_table`); :func:`~aquarom.swimmer.simulate` integrates it in the compiled
Dopri5 driver (``backend="compiled"``, the default: :mod:`aquarom.swimmer.kernels.hybrid`) or the
compiled vector field :func:`~aquarom.swimmer.hybrid_table.hybrid_rhs_compiled` under solve_ivp
(``backend="reference"``); ``"panel"`` solves the panels at every evaluation with the numpy field
below (the direct path the table is tested against; ``backend="reference"`` only).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ParameterError
from .gaits import Gait
from .params import SwimmerParams
from .reference import _cp_offsets, _desired, _headings, forward_kinematics, link_velocities, sample_torques, strip_drag

__all__ = [
    "coupled_added_mass",
    "fluid_mass_matrix",
    "hybrid_mass_matrix",
    "hybrid_kinetic_energy",
    "hybrid_impulse",
    "hybrid_connection",
    "hybrid_rhs_reference",
    "check_hybrid",
    "AddedMassTable",
    "added_mass_table",
    "table_added_mass",
    "table_added_mass_numpy",
    "table_range",
    "check_table",
    "TABLE_TOLERANCE",
]

_FD_Q = 1e-6  # central-difference step for dB/dq [rad, m]
_FD_R = 1e-5  # central-difference step for dM_f/dr [rad]


def check_hybrid(params: SwimmerParams, model: str = "hybrid") -> None:
    """Refuse parameters the hybrid (or Lighthill) model does not support (before any computation).

    Parameters
    ----------
    params:
        The swimmer.
    model:
        ``"hybrid"`` or ``"lighthill"`` (named in the message).
    """
    if params.added_mass_origin != "centroid":
        raise ParameterError(
            f"SwimmerParams.added_mass_origin = {params.added_mass_origin!r} is not supported by model='{model}' "
            "(its added mass is the fluid's about each link's centroid); use 'centroid'"
        )
    if params.added_mass_form != "kirchhoff":
        raise ParameterError(
            f"SwimmerParams.added_mass_form = {params.added_mass_form!r} is not supported by model='{model}' "
            "(it is energy-consistent by construction); use 'kirchhoff'"
        )
    if model == "hybrid":
        check_table(params)


# ---------------------------------------------------------------------------------------------
# the panel method
# ---------------------------------------------------------------------------------------------


def _panels(params: SwimmerParams, r: np.ndarray):
    """Panel end points of every ellipse, CCW, in the central link's frame: ``(P0, P1, link)``."""
    N, npan = params.n_links, params.pf_panels
    e = params.pf_ellipse()
    q = np.concatenate([np.zeros(3), np.asarray(r, dtype=float)])
    cx, cy, th = forward_kinematics(q, params)
    s = np.linspace(0.0, 2.0 * math.pi, npan + 1)
    ex, ey = e["a"] * np.cos(s), e["b"] * np.sin(s)
    c, sn = np.cos(th)[:, None], np.sin(th)[:, None]
    X = cx[:, None] + c * ex - sn * ey
    Y = cy[:, None] + sn * ex + c * ey
    P0 = np.stack([X[:, :-1], Y[:, :-1]], -1).reshape(-1, 2)
    P1 = np.stack([X[:, 1:], Y[:, 1:]], -1).reshape(-1, 2)
    link = np.repeat(np.arange(N), npan)
    return P0, P1, link, cx, cy, th


def _solve_panels(P0, P1, link, cx, cy, th, n_links: int) -> np.ndarray:
    """Added-mass matrix per unit fluid density on link-frame velocities (u_i, w_i, omega_i)."""
    mid = 0.5 * (P0 + P1)
    d = P1 - P0
    ln = np.hypot(d[:, 0], d[:, 1])
    t = d / ln[:, None]
    nrm = np.stack([t[:, 1], -t[:, 0]], -1)  # outward for CCW
    h = 0.5 * ln
    # collocation point i in the frame of panel j
    rx = mid[:, None, 0] - mid[None, :, 0]
    ry = mid[:, None, 1] - mid[None, :, 1]
    X = rx * t[None, :, 0] + ry * t[None, :, 1]
    Yl = rx * nrm[None, :, 0] + ry * nrm[None, :, 1]  # local Y along the panel's outward normal
    hj = h[None, :]
    aY = np.abs(Yl)

    def F(tt):
        return 0.5 * (tt * np.log(tt * tt + Yl * Yl + 1e-300) - 2.0 * tt + 2.0 * aY * np.arctan2(tt, aY))

    Phi = (F(hj - X) - F(-hj - X)) / (2.0 * math.pi)
    up = np.log(((X + hj) ** 2 + Yl**2) / ((X - hj) ** 2 + Yl**2 + 1e-300) + 1e-300) / (4.0 * math.pi)
    vp = (np.arctan2(Yl, X - hj) - np.arctan2(Yl, X + hj)) / (2.0 * math.pi)
    np.fill_diagonal(up, 0.0)
    np.fill_diagonal(vp, 0.5)
    # back to global, dotted with the collocation normal
    vx = up * t[None, :, 0] + vp * nrm[None, :, 0]
    vy = up * t[None, :, 1] + vp * nrm[None, :, 1]
    A = vx * nrm[:, None, 0] + vy * nrm[:, None, 1]
    # Neumann data of the 3N rigid modes
    n_modes = 3 * n_links
    b = np.zeros((mid.shape[0], n_modes))
    for i in range(n_links):
        sel = link == i
        e = np.array([math.cos(th[i]), math.sin(th[i])])
        nn = np.array([-e[1], e[0]])
        b[sel, 3 * i] = nrm[sel] @ e
        b[sel, 3 * i + 1] = nrm[sel] @ nn
        px, py = mid[sel, 0] - cx[i], mid[sel, 1] - cy[i]
        b[sel, 3 * i + 2] = nrm[sel, 0] * (-py) + nrm[sel, 1] * px
    sigma = np.linalg.solve(A, b)
    phi = Phi @ sigma
    M = -(phi * ln[:, None]).T @ b
    return 0.5 * (M + M.T)


def _coupled_batch(params: SwimmerParams, R: np.ndarray) -> np.ndarray:
    """:func:`coupled_added_mass` of ``K`` shapes at once: ``R`` ``(K, N-1)`` [rad] -> ``(K, 3N, 3N)``."""
    N, npan = params.n_links, params.pf_panels
    R = np.asarray(R, dtype=float)
    K = R.shape[0]
    e = params.pf_ellipse()
    q = np.concatenate([np.zeros((K, 3)), R], axis=1)
    cx, cy, th = forward_kinematics(q, params)  # (K, N)
    s = np.linspace(0.0, 2.0 * math.pi, npan + 1)
    ex, ey = e["a"] * np.cos(s), e["b"] * np.sin(s)
    c, sn = np.cos(th)[..., None], np.sin(th)[..., None]
    X = cx[..., None] + c * ex - sn * ey  # (K, N, npan+1)
    Y = cy[..., None] + sn * ex + c * ey
    P0 = np.stack([X[..., :-1], Y[..., :-1]], -1).reshape(K, -1, 2)
    P1 = np.stack([X[..., 1:], Y[..., 1:]], -1).reshape(K, -1, 2)
    mid = 0.5 * (P0 + P1)
    d = P1 - P0
    ln = np.hypot(d[..., 0], d[..., 1])  # (K, P)
    t = d / ln[..., None]
    nrm = np.stack([t[..., 1], -t[..., 0]], -1)
    h = 0.5 * ln
    rx = mid[:, :, None, 0] - mid[:, None, :, 0]
    ry = mid[:, :, None, 1] - mid[:, None, :, 1]
    X = rx * t[:, None, :, 0] + ry * t[:, None, :, 1]
    Yl = rx * nrm[:, None, :, 0] + ry * nrm[:, None, :, 1]
    hj = h[:, None, :]
    aY = np.abs(Yl)
    Y2 = Yl * Yl

    def F(tt):
        return 0.5 * (tt * np.log(tt * tt + Y2 + 1e-300) - 2.0 * tt + 2.0 * aY * np.arctan2(tt, aY))

    Phi = (F(hj - X) - F(-hj - X)) / (2.0 * math.pi)
    up = np.log(((X + hj) ** 2 + Y2) / ((X - hj) ** 2 + Y2 + 1e-300) + 1e-300) / (4.0 * math.pi)
    vp = (np.arctan2(Yl, X - hj) - np.arctan2(Yl, X + hj)) / (2.0 * math.pi)
    ii = np.arange(P0.shape[1])
    up[:, ii, ii] = 0.0
    vp[:, ii, ii] = 0.5
    A = (up * t[:, None, :, 0] + vp * nrm[:, None, :, 0]) * nrm[:, :, None, 0] + (
        up * t[:, None, :, 1] + vp * nrm[:, None, :, 1]
    ) * nrm[:, :, None, 1]
    b = np.zeros((K, P0.shape[1], 3 * N))
    for i in range(N):
        sl = slice(i * npan, (i + 1) * npan)
        ci, si = np.cos(th[:, i])[:, None], np.sin(th[:, i])[:, None]
        nx, ny = nrm[:, sl, 0], nrm[:, sl, 1]
        b[:, sl, 3 * i] = nx * ci + ny * si
        b[:, sl, 3 * i + 1] = -nx * si + ny * ci
        px, py = mid[:, sl, 0] - cx[:, i : i + 1], mid[:, sl, 1] - cy[:, i : i + 1]
        b[:, sl, 3 * i + 2] = -nx * py + ny * px
    sigma = np.linalg.solve(A, b)
    phi = Phi @ sigma
    M = -np.swapaxes(phi * ln[..., None], 1, 2) @ b
    return 0.5 * (M + np.swapaxes(M, 1, 2))


@functools.lru_cache(maxsize=64)
def _isolated(params: SwimmerParams) -> np.ndarray:
    """The panel solution's added masses (per unit density) of one isolated ellipse: ``(3,)``."""
    one = params.replace(n_links=2)
    P0, P1, link, cx, cy, th = _panels(one, np.zeros(1))
    sel = link == 0
    Mi = _solve_panels(P0[sel], P1[sel], link[sel], cx[:1], cy[:1], th[:1], 1)
    return np.diag(Mi).copy()


def _scale(params: SwimmerParams) -> np.ndarray:
    target = np.array(
        [params.per_link("added_mass_axial"), params.per_link("added_mass_transverse"), params.added_inertia]
    )
    return np.tile(np.sqrt(target / _isolated(params)), params.n_links)


def coupled_added_mass(params: SwimmerParams, r: np.ndarray) -> np.ndarray:
    """The hydrodynamically coupled added-mass matrix of N ellipses in one ideal fluid, per unit
    fluid density and depth [m^2, m^3, m^4 by block], on the link-frame velocities
    ``(u_1, w_1, omega_1, ..., u_N, w_N, omega_N)`` (about each centroid), shape ``(3N, 3N)``.

    Constant-source panels (``params.pf_panels`` per ellipse); the fluid kinetic energy is
    ``-(rho/2) \\oint phi dphi/dn ds``. Unscaled: for one ellipse it tends to
    ``pi b^2, pi a^2, pi (a^2 - b^2)^2 / 8`` as the panels are refined.

    Parameters
    ----------
    params:
        The swimmer (PF ellipse geometry, number of panels).
    r:
        Joint angles, shape ``(N-1,)`` [rad].
    """
    P0, P1, link, cx, cy, th = _panels(params, r)
    return _solve_panels(P0, P1, link, cx, cy, th, params.n_links)


def fluid_mass_matrix(params: SwimmerParams, r: np.ndarray) -> np.ndarray:
    """The hybrid's fluid added mass ``M_f(r)`` [kg, kg m, kg m^2 by block], ``(3N, 3N)``, on link-frame
    velocities: the coupled panel solution scaled so that an isolated link carries SC's
    ``(m_ff, m_LL, m_theta_theta)``; with ``added_mass_coupling="decoupled"`` just those, block-diagonal.

    Parameters
    ----------
    params:
        The swimmer.
    r:
        Joint angles, shape ``(N-1,)`` [rad].
    """
    S = _scale(params)
    if params.added_mass_coupling == "decoupled":
        return np.diag(S * S * np.tile(_isolated(params), params.n_links))
    if params.hybrid_added_mass == "table":
        return table_added_mass(params, np.asarray(r, dtype=float))[0]
    return S[:, None] * coupled_added_mass(params, r) * S[None, :]


def _B(q: np.ndarray, params: SwimmerParams) -> np.ndarray:
    """``nu = B(q) qd``: rows ``(u_i, w_i, omega_i)`` per link, ``(3N, N+2)``."""
    n = params.n_links + 2
    Q = np.broadcast_to(np.asarray(q, dtype=float), (n, n))
    vx, vy, om = link_velocities(Q, np.eye(n), params)  # (n, N): column k of B per link
    th = _headings(np.asarray(q, dtype=float), params)
    c, s = np.cos(th), np.sin(th)
    u = c * vx + s * vy
    w = -s * vx + c * vy
    return np.stack([u, w, om], -1).reshape(n, -1).T


def _body_diag(params: SwimmerParams) -> np.ndarray:
    return np.tile([params.link_mass, params.link_mass, params.link_inertia], params.n_links)


def hybrid_mass_matrix(params: SwimmerParams, q: np.ndarray) -> np.ndarray:
    """Mass matrix ``M(q) = B^T (M_b + M_f) B`` of bodies and fluid on ``q = (x, y, theta_b, r)``
    [kg, kg m, kg m^2 by block], ``(N+2, N+2)``.

    Parameters
    ----------
    params:
        The swimmer.
    q:
        Generalised coordinates, shape ``(N+2,)`` [m, m, rad, rad, ...].
    """
    q = np.asarray(q, dtype=float)
    B = _B(q, params)
    Mn = np.diag(_body_diag(params)) + fluid_mass_matrix(params, q[3:])
    return B.T @ Mn @ B


def hybrid_kinetic_energy(params: SwimmerParams, q: np.ndarray, qd: np.ndarray) -> float:
    """Kinetic energy of bodies and fluid [J].

    Parameters
    ----------
    params:
        The swimmer.
    q:
        Generalised coordinates, shape ``(N+2,)`` [m, m, rad, rad, ...].
    qd:
        Generalised velocities, shape ``(N+2,)`` [m/s, m/s, rad/s, rad/s, ...].
    """
    qd = np.asarray(qd, dtype=float)
    return float(0.5 * qd @ hybrid_mass_matrix(params, q) @ qd)


def hybrid_impulse(params: SwimmerParams, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """World-frame impulse of bodies and fluid ``[Px, Py, H]`` (H about the world origin), the momentum
    conjugate to ``(x, y)`` and to a rigid rotation about the origin [kg m/s, kg m/s, kg m^2/s].

    Parameters
    ----------
    params:
        The swimmer.
    q:
        Generalised coordinates, shape ``(N+2,)`` [m, m, rad, rad, ...].
    qd:
        Generalised velocities, shape ``(N+2,)`` [m/s, m/s, rad/s, rad/s, ...].
    """
    q = np.asarray(q, dtype=float)
    p = hybrid_mass_matrix(params, q) @ np.asarray(qd, dtype=float)
    # a rigid rotation about the origin: theta_b' = 1, (x, y)' = (-y, x)
    return np.array([p[0], p[1], p[2] - q[1] * p[0] + q[0] * p[1]])


def hybrid_connection(params: SwimmerParams, q: np.ndarray) -> np.ndarray:
    """The local connection in world coordinates, ``A = M_gg^-1 M_gr`` (``(x, y, theta)' = -A r'`` at zero
    momentum), shape ``(3, N-1)`` [m/rad, m/rad, -].

    Parameters
    ----------
    params:
        The swimmer.
    q:
        Generalised coordinates, shape ``(N+2,)`` [m, m, rad, rad, ...].
    """
    M = hybrid_mass_matrix(params, q)
    return np.linalg.solve(M[:3, :3], M[:3, 3:])


def _drag(params: SwimmerParams, nu: np.ndarray) -> tuple[np.ndarray, float]:
    """Link-frame drag forces ``f`` (on nu's rows, so that ``nu . f`` is the drag power) and the dissipation [W]."""
    N, L = params.n_links, params.link_length
    cf, cl = params.per_link("drag_axial"), params.per_link("drag_transverse")
    u, w, om = nu[0::3], nu[1::3], nu[2::3]
    f = np.zeros(3 * N)
    f[0::3] = -cf * u * np.abs(u)
    diss = float(np.sum(cf * np.abs(u) ** 3))
    if params.transverse_drag == "strip":
        for i in range(N):
            fn, mo, dn = strip_drag(float(w[i]), float(om[i]), L, cl)
            f[3 * i + 1] = fn
            f[3 * i + 2] = mo
            diss += dn
    else:
        off = _cp_offsets(params)
        wcp = w + off * om
        fn = -cl * wcp * np.abs(wcp)
        f[1::3] = fn
        f[2::3] = off * fn
        diss += float(np.sum(cl * np.abs(wcp) ** 3))
    return f, diss


def _dynamics(
    params: SwimmerParams, q: np.ndarray, qd: np.ndarray, Q_ext: np.ndarray, fluid=None, link_forces=None
) -> tuple[np.ndarray, float]:
    """``qdd`` from Lagrange's equations with the external generalised force ``Q_ext`` (joints);
    drag added here. ``fluid(params, r)`` replaces :func:`fluid_mass_matrix` by a shape-independent
    one; ``link_forces(params, nu)`` adds link-frame forces ``(f, dissipation)``.
    Returns ``(qdd, dissipation [W])``."""
    n = q.size
    r = q[3:]
    if fluid is None and params.added_mass_coupling != "decoupled":
        Mn = np.zeros((3 * params.n_links, 3 * params.n_links))  # set below, with its derivatives
    else:
        Mn = np.diag(_body_diag(params)) + (fluid_mass_matrix(params, r) if fluid is None else fluid(params, r))
    dMn = np.zeros((n, *Mn.shape))
    if fluid is None and params.added_mass_coupling != "decoupled" and params.hybrid_added_mass == "table":
        Mf, dMn[3:] = table_added_mass(params, r)
        Mn = np.diag(_body_diag(params)) + Mf
    elif fluid is None and params.added_mass_coupling != "decoupled":
        # M_f at r and r +- FD steps, in one batched panel solution
        E = _FD_R * np.eye(r.size)
        Mb = _coupled_batch(params, np.concatenate([r[None, :], r + E, r - E]))
        S = _scale(params)
        Mb = S[None, :, None] * Mb * S[None, None, :]
        Mn = np.diag(_body_diag(params)) + Mb[0]
        dMn[3:] = (Mb[1 : 1 + r.size] - Mb[1 + r.size :]) / (2 * _FD_R)
    B = _B(q, params)
    dB = np.zeros((n, *B.shape))
    for k in range(2, n):  # B does not depend on x, y
        e = np.zeros(n)
        e[k] = _FD_Q
        dB[k] = (_B(q + e, params) - _B(q - e, params)) / (2 * _FD_Q)
    nu = B @ qd
    Bd = np.tensordot(qd, dB, axes=1)
    Mnd = np.tensordot(qd, dMn, axes=1)
    M = B.T @ Mn @ B
    # d/dt(M) qd
    Md_qd = Bd.T @ (Mn @ nu) + B.T @ (Mnd @ nu) + B.T @ (Mn @ (Bd @ qd))
    # dT/dq_k = (dB_k qd) . Mn nu + 1/2 nu . dMn_k nu
    dT = np.einsum("kij,j->ki", dB, qd) @ (Mn @ nu) + 0.5 * np.einsum("i,kij,j->k", nu, dMn, nu)
    f, diss = _drag(params, nu)
    if link_forces is not None:
        f2, d2 = link_forces(params, nu)
        f = f + f2
        diss += d2
    Q = Q_ext + B.T @ f
    return np.linalg.solve(M, Q - Md_qd + dT), diss


def hybrid_rhs_reference(
    t: float, y: np.ndarray, params: SwimmerParams, gait: Gait, t_piece: float | None = None
) -> np.ndarray:
    """The hybrid vector field: ``y'`` for the SC-shaped state ``y = [q, qd, W+, W, E_drag]``.

    Parameters
    ----------
    t:
        Time [s].
    y:
        State ``[q, qd, W+, W, E_drag]``, length ``2(N+2) + 3`` [m, rad, m/s, rad/s, J].
    params:
        The swimmer.
    gait:
        The commanded gait.
    t_piece:
        Time [s] that selects the gait's smooth piece (default: ``t``).
    """
    N = params.n_links
    n = N + 2
    q, qd = y[:n], y[n : 2 * n]
    th_d, thd_d, _ = _desired(gait, t, N - 1, t if t_piece is None else t_piece)
    tau = sample_torques(params, th_d, thd_d, q[3:], qd[3:])
    Q = np.zeros(n)
    Q[3:] = tau
    qdd, diss = _dynamics(params, q, qd, Q)
    p = tau * qd[3:]
    return np.concatenate([qd, qdd, [np.sum(np.maximum(p, 0.0)), np.sum(p), diss]])


# ---------------------------------------------------------------------------------------------
# the tabulated coupled added mass (aquarom.swimmer.hybrid_table describes it)
# ---------------------------------------------------------------------------------------------

#: relative accuracy of the tabulated entries against the panel solution at the default grid, as
#: the largest error over the largest entry [-] (tests/swimmer/test_hybrid_table.py measures it)
TABLE_TOLERANCE = 1e-4

_MARGIN = 0.35  # rad beyond the joint limit that the table covers (overshoot of the PD joints)


@dataclass(frozen=True)
class AddedMassTable:
    """The tabulated unscaled coupled added mass of a three-link robot (per unit density and depth).

    Attributes
    ----------
    lo:
        First grid value of both joint angles [rad].
    h:
        Grid spacing [rad].
    F, Fx, Fy, Fxy:
        Nodal values and derivatives of the 45 upper-triangle entries, ``(n, n, 45)``
        [m^2, m^3, m^4 by block, per rad and rad^2 for the derivatives].
    iu:
        Row and column indices of the entries in the 9 x 9 matrix.
    seconds:
        Time it took to build [s].
    """

    lo: float
    h: float
    F: np.ndarray
    Fx: np.ndarray
    Fy: np.ndarray
    Fxy: np.ndarray
    iu: tuple[np.ndarray, np.ndarray]
    seconds: float

    @property
    def r_max(self) -> float:
        """The largest |joint angle| the table covers [rad]."""
        return -self.lo


def table_range(params: SwimmerParams) -> float:
    """The largest |joint angle| the added-mass table of ``params`` covers [rad].

    Parameters
    ----------
    params:
        The swimmer (its joint limit).
    """
    return min(math.pi, params.joint_limit + _MARGIN)


_CACHE: dict[tuple[Any, ...], AddedMassTable] = {}


def _key(params: SwimmerParams) -> tuple[Any, ...]:
    return (
        params.n_links,
        params.base_link,
        params.link_length,
        params.pf_alpha,
        params.pf_beta,
        params.pf_epsilon,
        params.pf_panels,
        params.joint_limit,
        params.hybrid_table_points,
    )


def check_table(params: SwimmerParams) -> None:
    """Refuse a tabulated hybrid the table cannot describe (before any computation).

    Parameters
    ----------
    params:
        The swimmer.
    """
    if params.hybrid_added_mass == "table" and params.added_mass_coupling == "coupled" and params.n_links != 3:
        raise ParameterError(
            f"SwimmerParams.hybrid_added_mass = 'table' needs n_links = 3 (a joint-angle grid in two "
            f"dimensions), got n_links = {params.n_links}; use hybrid_added_mass='panel' (the direct, slow path)"
        )


def added_mass_table(params: SwimmerParams) -> AddedMassTable:
    """The coupled added-mass table of ``params``'s geometry (built on first use, cached in the process).

    Parameters
    ----------
    params:
        The swimmer (three links; PF ellipse geometry, panels, joint limit, ``hybrid_table_points``).
    """
    import time

    from scipy.interpolate import RectBivariateSpline

    key = _key(params)
    if key in _CACHE:
        return _CACHE[key]
    if params.n_links != 3:
        check_table(params.replace(hybrid_added_mass="table", added_mass_coupling="coupled"))
    t0 = time.perf_counter()
    n = params.hybrid_table_points
    R = table_range(params)
    g = np.linspace(-R, R, n)
    G1, G2 = np.meshgrid(g, g, indexing="ij")
    shapes = np.stack([G1.ravel(), G2.ravel()], -1)
    M = np.concatenate([_coupled_batch(params, shapes[k : k + 64]) for k in range(0, shapes.shape[0], 64)])
    iu = np.triu_indices(9)
    vals = M[:, iu[0], iu[1]].reshape(n, n, -1)
    E = vals.shape[2]
    F = np.empty((n, n, E))
    Fx, Fy, Fxy = np.empty_like(F), np.empty_like(F), np.empty_like(F)
    for e in range(E):
        s = RectBivariateSpline(g, g, vals[:, :, e], kx=3, ky=3, s=0)
        F[:, :, e] = vals[:, :, e]
        Fx[:, :, e] = s(g, g, dx=1)
        Fy[:, :, e] = s(g, g, dy=1)
        Fxy[:, :, e] = s(g, g, dx=1, dy=1)
    table = AddedMassTable(float(g[0]), float(g[1] - g[0]), F, Fx, Fy, Fxy, iu, time.perf_counter() - t0)
    # positive definite at every cell centre
    mids = 0.5 * (g[:-1] + g[1:])
    for a in mids:
        for b in mids:
            Mh, _ = _unscaled(table, np.array([a, b]))
            w = np.linalg.eigvalsh(Mh)
            if not w[0] > 0:
                raise ParameterError(
                    f"the coupled added-mass table is not positive definite at joint angles ({a:.3f}, {b:.3f}) rad "
                    "(do the ellipses overlap there?); lower joint_limit (the table spans it + 0.35 rad), raise "
                    "hybrid_table_points or pf_panels, or use hybrid_added_mass='panel'"
                )
    _CACHE[key] = table
    return table


def _unscaled(table: AddedMassTable, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(M_hat (9, 9), dM_hat/dr (2, 9, 9))`` from the compiled Hermite kernel (NaN outside the table)."""
    from .hybrid_kernels import hermite_eval

    E = table.F.shape[2]
    val, d1, d2 = np.empty(E), np.empty(E), np.empty(E)
    hermite_eval(table.lo, table.h, table.F, table.Fx, table.Fy, table.Fxy, float(r[0]), float(r[1]), val, d1, d2)
    out = np.empty((3, 9, 9))
    i, j = table.iu
    for k, v in enumerate((val, d1, d2)):
        out[k, i, j] = v
        out[k, j, i] = v
    return out[0], out[1:]


def table_added_mass(params: SwimmerParams, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The hybrid's scaled fluid added mass from the table: ``M_f(r)`` ``(9, 9)`` [kg, kg m, kg m^2 by
    block] and ``dM_f/dr`` ``(2, 9, 9)`` [the same per rad]; NaN outside the table.

    Parameters
    ----------
    params:
        The swimmer (three links).
    r:
        Joint angles, shape ``(2,)`` [rad].
    """

    M, dM = _unscaled(added_mass_table(params), np.asarray(r, dtype=float))
    S = _scale(params)
    SS = S[:, None] * S[None, :]
    return M * SS, dM * SS[None]


def table_added_mass_numpy(params: SwimmerParams, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`table_added_mass` through scipy's spline objects (the independent check of the kernel).

    Parameters
    ----------
    params:
        The swimmer (three links).
    r:
        Joint angles, shape ``(2,)`` [rad].
    """
    from scipy.interpolate import RectBivariateSpline

    t = added_mass_table(params)
    n = t.F.shape[0]
    g = t.lo + t.h * np.arange(n)
    r = np.asarray(r, dtype=float)
    out = np.empty((3, 9, 9))
    for e, (i, j) in enumerate(zip(*t.iu)):
        s = RectBivariateSpline(g, g, t.F[:, :, e], kx=3, ky=3, s=0)
        for k, (dx, dy) in enumerate(((0, 0), (1, 0), (0, 1))):
            v = float(s(r[0], r[1], dx=dx, dy=dy)[0, 0])
            out[k, i, j] = out[k, j, i] = v
    S = _scale(params)
    SS = S[:, None] * S[None, :]
    return out[0] * SS, out[1:] * SS[None]
