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

from dataclasses import dataclass

import numpy as np

from .gaits import Gait
from .hybrid import (
    TABLE_TOLERANCE,
    AddedMassTable,
    _body_diag,
    _scale,
    _unscaled,
    added_mass_table,
    check_table,
    fluid_mass_matrix,
    table_added_mass,
    table_added_mass_numpy,
    table_range,
)
from .params import SwimmerParams
from .reference import _cp_offsets, _heading_map, sample_torques

__all__ = [
    "AddedMassTable",
    "added_mass_table",
    "table_added_mass",
    "table_added_mass_numpy",
    "hybrid_rhs_compiled",
    "lighthill_rhs_compiled",
    "kernel_arrays",
    "TABLE_TOLERANCE",
    "table_range",
    "check_table",
]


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


_CONSTS: dict[tuple[int, bool], tuple[SwimmerParams, _Consts]] = {}


def _consts(params: SwimmerParams, with_table: bool = True) -> _Consts:
    """The swimmer's constants for the compiled fields; ``with_table=False`` (Lighthill) builds no
    coupled added-mass table (Lighthill's strips do not interact, and need not be three links)."""
    hit = _CONSTS.get((id(params), with_table))
    if hit is not None and hit[0] is params:
        return hit[1]
    table = None
    if with_table and params.added_mass_coupling == "coupled" and params.hybrid_added_mass == "table":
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
    _CONSTS[(id(params), with_table)] = (params, c)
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
    c = _consts(params, with_table=False)  # the field needs the geometry only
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

    c = _consts(params, with_table=False)
    Mn = c.body + lighthill_added_mass(params)
    m = params.per_link("added_mass_transverse") / params.link_length
    return _field(params, gait, t, y, t if t_piece is None else t_piece, Mn, None, m)


#: the placeholder table of a model with a constant fluid mass (the kernels read no entry of it)
_NO_TABLE = (np.zeros((4, 2, 2, 1)), np.zeros((1, 2), dtype=np.int64))


def kernel_arrays(params: SwimmerParams, model: str) -> tuple[dict[str, float], np.ndarray, np.ndarray, np.ndarray]:
    """What the compiled driver needs of a hybrid or Lighthill swimmer besides the SC parameter vector:
    ``(slots, Mc, TF, iu)``.

    ``slots`` are the model's parameter-vector entries by name
    (:data:`~aquarom.swimmer.kernels.layout.PARAM`: ``wake_added_mass`` [kg/m], ``coupled_table`` [-],
    ``table_lo`` [rad], ``table_h`` [rad]); ``Mc`` ``(3N, 3N)`` the constant link-frame mass of bodies
    and fluid [kg, kg m, kg m^2] (the whole of it for Lighthill and the decoupled hybrid, the bodies
    for the coupled hybrid); ``TF`` ``(4, n, n, 45)`` the scaled coupled added-mass table (values and
    derivatives, as :func:`hybrid_rhs_compiled` uses it) [kg, kg m, kg m^2, per rad and rad^2] and ``iu``
    ``(45, 2)`` its entries' rows and columns [-]; a placeholder table when there is none.

    Parameters
    ----------
    params:
        The swimmer (the coupled hybrid: three links, ``hybrid_added_mass="table"``).
    model:
        ``"hybrid"`` or ``"lighthill"``.
    """
    c = _consts(params, with_table=model == "hybrid")
    slots = {"wake_added_mass": 0.0, "coupled_table": 0.0, "table_lo": 0.0, "table_h": 0.0}
    TF, iu = _NO_TABLE
    if model == "lighthill":
        from .lighthill import lighthill_added_mass

        Mc = c.body + lighthill_added_mass(params)
        slots["wake_added_mass"] = params.per_link("added_mass_transverse") / params.link_length
    elif c.table is None:
        if params.added_mass_coupling == "coupled":
            raise ValueError("the compiled hybrid needs hybrid_added_mass='table'")  # refused earlier, by simulate
        Mc = c.body + fluid_mass_matrix(params, np.zeros(params.n_joints))
    else:
        t = c.table
        Mc = c.body.copy()
        TF = np.ascontiguousarray(np.stack([t.F, t.Fx, t.Fy, t.Fxy]))
        iu = np.ascontiguousarray(np.stack([t.iu[0], t.iu[1]], -1).astype(np.int64))
        slots.update(coupled_table=1.0, table_lo=float(t.lo), table_h=float(t.h))
    return slots, np.ascontiguousarray(Mc, dtype=float), TF, iu
