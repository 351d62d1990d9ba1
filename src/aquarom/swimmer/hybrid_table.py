r"""The hybrid's coupled added mass, tabulated once per geometry, and the compiled vector fields.

The coupled added-mass matrix :math:`\hat M_f(r)` of :func:`~aquarom.swimmer.hybrid.coupled_added_mass`
depends on the shape only (the joint angles, in the central link's frame). For the three-link
robot it is tabulated on a square joint-angle grid (``SwimmerParams.hybrid_table_points`` per axis
over :math:`\pm r_{max}`, :math:`r_{max}` = the joint limit + 0.35 rad, capped at pi) with one
batched panel solution per grid point, and each of the 45 distinct entries of the symmetric 9 x 9
matrix is interpolated by a bicubic spline (scipy's ``RectBivariateSpline``, not-a-knot, through
the nodes). On each grid cell a bicubic spline is one bicubic polynomial, so it is evaluated
exactly from the nodal values and derivatives ``(f, f_1, f_2, f_12)`` by bicubic Hermite
interpolation in a compiled kernel (:func:`~aquarom.swimmer.hybrid_kernels.hermite_eval`).

Properties (tested):

* symmetric by construction (the upper triangle is interpolated and mirrored);
* ``dM_f/dr`` is the exact derivative of the interpolant, so the tabulated model is itself a
  Lagrangian system: energy balance and, without drag, momentum conservation hold to the
  integrator's tolerance, not to the table's;
* mirror-symmetric: the grid is symmetric about r = 0 and the panel solution is mirror-exact;
* positive definite: checked at every cell centre when the table is built (refused otherwise);
* against the direct panel solution: entries within :data:`TABLE_TOLERANCE` of the largest entry
  (measured in the tests at random shapes), strokes within the tests' stated tolerance.

A joint angle outside the table ends the run as a failed result (non-finite state) whose message
names the table; ``hybrid_added_mass="panel"`` is the direct path (slow: a panel solution per
right-hand side evaluation), and the only one for robots of more than three links.

The tables are cached per geometry in the process (:func:`added_mass_table`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ParameterError
from .gaits import Gait
from .params import SwimmerParams
from .reference import _cp_offsets, _heading_map, sample_torques

__all__ = [
    "AddedMassTable",
    "added_mass_table",
    "table_added_mass",
    "table_added_mass_numpy",
    "hybrid_rhs_compiled",
    "lighthill_rhs_compiled",
    "TABLE_TOLERANCE",
    "table_range",
]

#: relative accuracy of the tabulated entries against the panel solution at the default grid, as
#: the largest error over the largest entry [-] (tests/swimmer/test_hybrid_table.py measures it)
TABLE_TOLERANCE = 2e-3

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

    from .hybrid import _coupled_batch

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
                    f"(the ellipses overlap?); use fewer panels' spacing issues: raise pf_panels or use "
                    "hybrid_added_mass='panel'"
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
    from .hybrid import _scale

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

    from .hybrid import _scale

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


@dataclass(frozen=True)
class _Consts:
    C: np.ndarray
    b: int
    L: float
    cf: float
    cl: float
    off: np.ndarray
    strip: bool
    body: np.ndarray
    table: AddedMassTable | None  # scaled to M_f's units (None: no coupled table)


_CONSTS: dict[int, tuple[SwimmerParams, _Consts]] = {}


def _consts(params: SwimmerParams) -> _Consts:
    hit = _CONSTS.get(id(params))
    if hit is not None and hit[0] is params:
        return hit[1]
    from .hybrid import _body_diag, _scale

    table = None
    if params.added_mass_coupling == "coupled" and params.hybrid_added_mass == "table":
        t = added_mass_table(params)
        S = _scale(params)
        SS = (S[:, None] * S[None, :])[t.iu]
        table = AddedMassTable(t.lo, t.h, t.F * SS, t.Fx * SS, t.Fy * SS, t.Fxy * SS, t.iu, t.seconds)
    c = _Consts(
        np.ascontiguousarray(_heading_map(params.n_links, params.base_link)),
        int(params.base_link),
        float(params.link_length),
        float(params.per_link("drag_axial")),
        float(params.per_link("drag_transverse")),
        np.ascontiguousarray(_cp_offsets(params)),
        params.transverse_drag == "strip",
        np.diag(_body_diag(params)),
        table,
    )
    if len(_CONSTS) > 256:
        _CONSTS.clear()
    _CONSTS[id(params)] = (params, c)
    return c


_GAITS: dict[int, tuple[Gait, np.ndarray, np.ndarray, np.ndarray]] = {}


def _desired_fast(gait: Gait, t: float, nj: int, t_piece: float) -> tuple[np.ndarray, np.ndarray]:
    """Desired joint angles and rates from the compiled gait evaluation (the SC kernels' own)."""
    from .kernels.common import gait_eval

    hit = _GAITS.get(id(gait))
    if hit is None or hit[0] is not gait or hit[1].shape[0] != nj:
        k, c = gait.pp_arrays(nj)
        hit = (gait, np.ascontiguousarray(gait.joint_table(nj)), np.ascontiguousarray(k), np.ascontiguousarray(c))
        if len(_GAITS) > 256:
            _GAITS.clear()
        _GAITS[id(gait)] = hit
    th, thd = np.empty(nj), np.empty(nj)
    for j in range(nj):
        th[j], thd[j], _ = gait_eval(hit[1], hit[2], hit[3], j, t, t_piece)
    return th, thd


def _field(params: SwimmerParams, gait: Gait, t: float, y: np.ndarray, t_piece: float, Mn, dMr, wake_m: float):
    from .hybrid_kernels import dynamics

    N = params.n_links
    n = N + 2
    q, qd = y[:n], y[n : 2 * n]
    th_d, thd_d = _desired_fast(gait, t, N - 1, t_piece)
    tau = sample_torques(params, th_d, thd_d, q[3:], qd[3:])
    Q = np.zeros(n)
    Q[3:] = tau
    c = _consts(params)
    dMn = np.zeros((n, 3 * N, 3 * N))
    if dMr is not None:
        dMn[3:] = dMr
    qdd = np.empty(n)
    diss = dynamics(
        np.ascontiguousarray(q),
        np.ascontiguousarray(qd),
        Q,
        Mn,
        dMn,
        c.C,
        c.b,
        c.L,
        c.cf,
        c.cl,
        c.off,
        c.strip,
        wake_m,
        qdd,
    )
    p = tau * qd[3:]
    return np.concatenate([qd, qdd, [np.sum(np.maximum(p, 0.0)), np.sum(p), diss]])


def hybrid_rhs_compiled(
    t: float, y: np.ndarray, params: SwimmerParams, gait: Gait, t_piece: float | None = None
) -> np.ndarray:
    """The hybrid vector field with the tabulated added mass and the compiled dynamics (the fast path of
    :func:`aquarom.swimmer.hybrid.hybrid_rhs_reference`, same state and arguments).

    Parameters
    ----------
    t:
        Time [s].
    y:
        State ``[q, qd, W+, W, E_drag]``, length ``2(N+2) + 3`` [m, rad, m/s, rad/s, J].
    params:
        The swimmer (three links, ``hybrid_added_mass="table"``; or decoupled added mass).
    gait:
        The commanded gait.
    t_piece:
        Time [s] that selects the gait's smooth piece (default: ``t``).
    """
    from .hybrid import fluid_mass_matrix

    c = _consts(params)
    if c.table is None:
        Mn, dMr = c.body + fluid_mass_matrix(params, y[3 : params.n_links + 2]), None
    else:
        Mf, dMr = _unscaled(c.table, y[3:5])
        Mn = c.body + Mf
    return _field(params, gait, t, y, t if t_piece is None else t_piece, Mn, dMr, 0.0)


def lighthill_rhs_compiled(
    t: float, y: np.ndarray, params: SwimmerParams, gait: Gait, t_piece: float | None = None
) -> np.ndarray:
    """The Lighthill vector field with the compiled dynamics (the fast path of
    :func:`aquarom.swimmer.lighthill.lighthill_rhs_reference`, same state and arguments).

    Parameters
    ----------
    t:
        Time [s].
    y:
        State ``[q, qd, W+, W, E_fluid]``, length ``2(N+2) + 3`` [m, rad, m/s, rad/s, J].
    params:
        The swimmer.
    gait:
        The commanded gait.
    t_piece:
        Time [s] that selects the gait's smooth piece (default: ``t``).
    """
    from .lighthill import lighthill_added_mass

    c = _consts(params)
    Mn = c.body + lighthill_added_mass(params)
    m = params.per_link("added_mass_transverse") / params.link_length
    return _field(params, gait, t, y, t if t_piece is None else t_piece, Mn, None, m)
