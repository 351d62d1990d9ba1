"""Per-step kernels of the multibody loop: compiled (numba), and their plain-Python twins.

The soil law is the seabed-legs model's scalar kernel
(:func:`aquarom.quadruped.soil.contact_kernel`; its plain-Python original
:func:`~aquarom.quadruped.soil.contact_force_py` in the reference twins), called
here for the explicit force and for the friction coefficient of the implicit
linearisation.

Two layouts, each declared once (a :class:`~typing.NamedTuple`) and read by name
on both sides:

* :class:`KernelParams` -- every number the kernels read, packed into one float64
  vector (:meth:`KernelParams.pack`); the kernels index it with the ``P_<FIELD>``
  constants, each the position of its field by name (``P_KP = _fields.index("kp")``);
* :class:`LoopArrays` -- the arrays the kernels read and write (MuJoCo data views,
  the model's index maps, the setpoint table, the loop's state); the loop passes
  them as one plain tuple (``tuple(arrays)``; the pre-step kernel gets its leading
  :data:`N_PRE` fields, all it reads) and the kernels take each by its
  ``A_<FIELD>`` constant.

Plain tuples indexed by module-level integer constants keep numba's call cost
and its on-disk cache (a NamedTuple argument costs about 2.5x the call
overhead, measured); keeping the layouts in this file keeps the cache honest
(numba invalidates a cached kernel when this file changes, not when another
module does).

The fused loop (:func:`run_fused`) goes one level
further: it calls MuJoCo's C functions (``mj_step1``, ``mj_step2`` or, with the closures solved in the
correction, its stages before the solver, ``mj_fullM``, ``mj_integratePos``, ``mj_subtreeVel``) by
address from compiled code (the small
``intrinsic`` calls below; the addresses and ``mjData`` offsets come from
:func:`~._engine.engine_table`), so that a whole stretch of steps, with the logging and the
termination checks, is one call: the same calls in the same order as the Python loop,
the same results bit for bit (``mj_fullM`` only with the dense solve, ``KernelParams.solve`` = 0).
:func:`post_kernel` allocates its scratch arrays per call;
the fused loop allocates them once (:func:`post_workspace`) and calls :func:`_post_core`.

:func:`step_kernels` hands out ``(pre, post)`` for a backend: ``"compiled"``
(numba, :func:`aquarom.integrate.numba_settings.kernel`) or ``"reference"``
(the same source run by the Python interpreter, the soil law included: about
50x slower, agreeing with the compiled kernels to rounding).
"""

from __future__ import annotations

import functools
import math
import types
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from llvmlite import ir
from numba import types as nbt
from numba.extending import intrinsic
from numba.np.numpy_support import carray as _carray

from ...integrate.numba_settings import kernel
from ..soil import contact_force_py, contact_kernel

__all__ = [
    "KernelParams",
    "LoopArrays",
    "SOIL_FIELDS",
    "PRE_FIELDS",
    "N_PRE",
    "step_kernels",
    "pre_kernel",
    "post_kernel",
    "run_fused",
    "run_period",
    "N_SUMMARY",
    "height_normal",
    "soil_at",
    "contact_frame",
    "soil_row",
    "terrain_frames",
    "pack_terrain",
]

_ck = contact_kernel()


class KernelParams(NamedTuple):
    """Every number the per-step kernels read [SI], in the order of the packed vector."""

    # the soil law, in the order of SoilParams.kernel_args()
    k: float  #: spring stiffness [N/m] (or N/m^e)
    c: float  #: damping [N s/m]
    e: float  #: exponent of the nonlinear law [-]
    d: float  #: full-damping depth of the nonlinear law [m]
    mu_s: float  #: static friction coefficient [-]
    mu_k: float  #: kinetic friction coefficient [-]
    v_th: float  #: stick-slip velocity threshold [m/s]
    ratio: float  #: mu reaches mu_k at ratio * v_th [-]
    law: float  #: 0 linear, 1 nonlinear
    damp: float  #: 0 damping only pressing in, 1 both ways
    # the foot, the contact integration, the servos
    radius: float  #: foot sphere radius [m]
    implicit: float  #: 1 implicit soil force, 0 explicit
    kp: float  #: servo proportional gain [N m/rad]
    kd: float  #: servo derivative gain [N m s/rad]
    ki: float  #: servo integral gain [N m/(rad s)]
    ff: float  #: velocity feedforward fraction [-]
    dt: float  #: time step [s]
    torque_limit: float  #: servo saturation [N m] (1e300: none)
    # Fossen drag of the trunk, trunk frame: F = -(lin + quad |v|) v per axis
    drag_on: float  #: 1 drag applied, 0 none
    lin_x: float  #: [N s/m]
    lin_y: float
    lin_z: float
    quad_x: float  #: [N s^2/m^2]
    quad_y: float
    quad_z: float
    ang_lin_x: float  #: [N m s/rad]
    ang_lin_y: float
    ang_lin_z: float
    ang_quad_x: float  #: [N m s^2/rad^2]
    ang_quad_y: float
    ang_quad_z: float
    #: the implicit correction's linear solve: 1 "sparse" (the default: MuJoCo's sparse inertia,
    #: a structure-exploiting Cholesky, :func:`_env_factor`), 0 "dense" (``mj_fullM`` and a dense
    #: Cholesky, the previous path, kept selectable: ``sim.DEFAULT_SOLVE``) [-]
    solve: float = 1.0
    #: who solves the loop-closure constraints (``StepOptions.constraints``): 1 "correction" (the
    #: default: the loop skips MuJoCo's constraint solver and integrator, ``mj_fwdConstraint`` and
    #: ``mj_Euler``, and the correction takes the unconstrained step ``qvel += h qacc_smooth`` and solves
    #: the closures with the soil and the servos in one linear system, the closures' force at that step
    #: in its right-hand side), 0 "engine" (``mj_step2``: MuJoCo's Newton solver converges them first,
    #: then the correction: the previous path, bit for bit) [-]
    constraints: float = 1.0

    def pack(self, terrain: Any = None) -> np.ndarray:
        """The float64 vector the kernels read: the fields in order, then the packed ``terrain``.

        ``terrain``: a :class:`~.terrain.Terrain` (``None``: flat; see :func:`pack_terrain`).
        """
        return pack_terrain(np.array(self, dtype=np.float64), terrain)


class LoopArrays(NamedTuple):
    """The arrays the per-step kernels read and write, in the order of the packed tuple.

    The fields up to ``qpos_old`` (:data:`PRE_FIELDS`) are all :func:`pre_kernel` reads: it gets
    that prefix of the tuple (fewer arrays to unbox every step); :func:`post_kernel` gets all.
    """

    # -- read by both kernels (the prefix pre_kernel gets)
    # MuJoCo data (views into MjData, updated in place by the engine)
    qpos: np.ndarray  #: (nq,)
    qvel: np.ndarray  #: (nv,)
    act_len: np.ndarray  #: (nu,) actuator lengths (soil actuators: foot centre, world)
    act_vel: np.ndarray  #: (nu,)
    ctrl: np.ndarray  #: (nu,) written: soil forces and servo setpoints
    xfrc_trunk: np.ndarray  #: (6,) written: drag wrench on the trunk (world)
    xmat_trunk: np.ndarray  #: (9,) trunk orientation
    # the model's index maps (ModelHandle)
    soil_act: np.ndarray  #: (4, 3) int64
    servo_act: np.ndarray  #: (4, 2) int64
    active_qpos: np.ndarray  #: (4, 2) int64
    # the controller's setpoint table and integrator
    q_ref: np.ndarray  #: (n_steps + 1, 8) [rad]
    qd_ref: np.ndarray  #: (n_steps + 1, 8) [rad/s]
    integ: np.ndarray  #: (8,) integral of the tracking error [rad s]
    # loop state carried from step to step
    f_prev: np.ndarray  #: (4, 3) foot forces applied over the last step [N]
    in_contact: np.ndarray  #: (4,) bool
    qpos_old: np.ndarray  #: (nq,) the step's start configuration
    # -- read by post_kernel only
    act_force: np.ndarray  #: (nu,)
    moment: np.ndarray  #: actuator moment arms (sparse rows)
    moment_rowadr: np.ndarray
    moment_rownnz: np.ndarray
    moment_colind: np.ndarray
    mfull: np.ndarray  #: (nv, nv) the dense inertia, filled by mj_fullM before post
    active_dof: np.ndarray  #: (4, 2) int64
    n_prev: np.ndarray  #: (4,) last normal forces [N]
    tau: np.ndarray  #: (8,) servo torques applied over the last step [N m]
    # the sparse solve (``solve`` = 1): MuJoCo's inertia in its own sparse layout, and the elimination order
    m_csr: np.ndarray  #: (nM,) ``d.M``: the lower triangle of the inertia, rows by ``M_rowadr`` (CSR)
    m_rowadr: np.ndarray  #: (nv,) ``m.M_rowadr``
    m_rownnz: np.ndarray  #: (nv,) ``m.M_rownnz``
    m_colind: np.ndarray  #: (nM,) ``m.M_colind``
    perm: np.ndarray  #: (nv,) int64 elimination order: the legs' dofs first, the trunk's last
    #: (2, nM) int64: where each CSR entry of ``d.M`` lands, in ``m_csr``'s order: row 0 its flat position
    #: ``max(pa, pb) * nv + min(pa, pb)`` in the lower triangle of the permuted inertia (``pa``, ``pb`` the
    #: positions of its row and column in ``perm``), row 1 its index in ``m_csr``
    #: (:func:`~.physics.m_csr_map`; the model's fixed pattern)
    m_map: np.ndarray
    #: (nv,) ``d.qfrc_constraint`` [N, N m]: with ``constraints`` = 1 written by the correction, the
    #: closures' force at the unconstrained step (what MuJoCo's solver would start from)
    qfrc_constraint: np.ndarray
    qacc_smooth: np.ndarray  #: (nv,) ``d.qacc_smooth``: the unconstrained acceleration [m/s^2, rad/s^2]
    qacc: np.ndarray  #: (nv,) ``d.qacc``: with ``constraints`` = 1 the loop sets it to ``qacc_smooth``


#: the leading fields of :class:`LoopArrays` that :func:`pre_kernel` reads (it is passed ``tuple(arrays)[:N_PRE]``)
PRE_FIELDS: tuple[str, ...] = LoopArrays._fields[: LoopArrays._fields.index("act_force")]
N_PRE = len(PRE_FIELDS)


#: where the packed terrain starts in the kernels' parameter vector (:meth:`KernelParams.pack`)
N_FC = len(KernelParams._fields)

#: the soil law's part of :class:`KernelParams` (the order of ``SoilParams.kernel_args()``)
SOIL_FIELDS: tuple[str, ...] = KernelParams._fields[: KernelParams._fields.index("radius")]


def _p(name: str) -> int:
    return KernelParams._fields.index(name)


def _a(name: str) -> int:
    return LoopArrays._fields.index(name)


P_K, P_C, P_E, P_D = _p("k"), _p("c"), _p("e"), _p("d")
P_MU_S, P_MU_K, P_V_TH, P_RATIO, P_LAW, P_DAMP = _p("mu_s"), _p("mu_k"), _p("v_th"), _p("ratio"), _p("law"), _p("damp")
P_RADIUS, P_IMPLICIT, P_KP, P_KD, P_KI, P_FF, P_DT = (
    _p("radius"),
    _p("implicit"),
    _p("kp"),
    _p("kd"),
    _p("ki"),
    _p("ff"),
    _p("dt"),
)
P_TORQUE_LIMIT, P_DRAG_ON, P_SOLVE, P_CONSTRAINTS = _p("torque_limit"), _p("drag_on"), _p("solve"), _p("constraints")
P_LIN_X, P_LIN_Y, P_LIN_Z = _p("lin_x"), _p("lin_y"), _p("lin_z")
P_QUAD_X, P_QUAD_Y, P_QUAD_Z = _p("quad_x"), _p("quad_y"), _p("quad_z")
P_ANG_LIN_X, P_ANG_LIN_Y, P_ANG_LIN_Z = _p("ang_lin_x"), _p("ang_lin_y"), _p("ang_lin_z")
P_ANG_QUAD_X, P_ANG_QUAD_Y, P_ANG_QUAD_Z = _p("ang_quad_x"), _p("ang_quad_y"), _p("ang_quad_z")

A_QPOS, A_QVEL, A_ACT_LEN, A_ACT_VEL, A_ACT_FORCE, A_CTRL = (
    _a("qpos"),
    _a("qvel"),
    _a("act_len"),
    _a("act_vel"),
    _a("act_force"),
    _a("ctrl"),
)
A_XFRC_TRUNK, A_XMAT_TRUNK = _a("xfrc_trunk"), _a("xmat_trunk")
A_MOMENT, A_MOMENT_ROWADR, A_MOMENT_ROWNNZ, A_MOMENT_COLIND, A_MFULL = (
    _a("moment"),
    _a("moment_rowadr"),
    _a("moment_rownnz"),
    _a("moment_colind"),
    _a("mfull"),
)
A_SOIL_ACT, A_SERVO_ACT, A_ACTIVE_QPOS, A_ACTIVE_DOF = (
    _a("soil_act"),
    _a("servo_act"),
    _a("active_qpos"),
    _a("active_dof"),
)
A_Q_REF, A_QD_REF, A_INTEG = _a("q_ref"), _a("qd_ref"), _a("integ")
A_M_CSR, A_M_ROWADR, A_M_ROWNNZ, A_M_COLIND, A_PERM, A_M_MAP = (
    _a("m_csr"),
    _a("m_rowadr"),
    _a("m_rownnz"),
    _a("m_colind"),
    _a("perm"),
    _a("m_map"),
)
A_QFRC_CONSTRAINT, A_QACC_SMOOTH, A_QACC = _a("qfrc_constraint"), _a("qacc_smooth"), _a("qacc")
A_F_PREV, A_IN_CONTACT, A_N_PREV, A_TAU, A_QPOS_OLD = (
    _a("f_prev"),
    _a("in_contact"),
    _a("n_prev"),
    _a("tau"),
    _a("qpos_old"),
)


# -- the terrain (layout: :func:`pack_terrain`) -------------------------------------------------
#: layout of the packed terrain vector (after :class:`KernelParams`), see :func:`pack_terrain`
T_KIND, T_NSOIL, T_NPATCH, T_OFF_GEOM, T_OFF_ROWS, T_ROW_LEN = range(6)
T_HEAD = 6
KIND_FLAT, KIND_PLANE, KIND_GRID = 0.0, 1.0, 2.0


def pack_terrain(base: np.ndarray, terrain: Any) -> np.ndarray:
    """The kernels' parameter vector: ``base`` followed by the packed terrain.

    Layout after ``base`` (float64): ``kind`` (0 flat, 1 plane, 2 grid), ``n_soil``, ``n_patch``,
    the offsets of the geometry and of the soil rows, the row length; the patches (``x_min,
    x_max, y_min, y_max, soil index`` each); the geometry (plane: ``dz/dx, dz/dy, n``; grid:
    ``nx, ny, x..., y..., z...`` row-major); the soil rows (``base`` with its leading soil fields
    replaced by each patch's ``SoilParams.kernel_args()``; row 0 is ``base``).

    Parameters
    ----------
    base : numpy.ndarray
        The kernels' :class:`~._kernels.KernelParams` vector [SI].
    terrain : Terrain or None
        The terrain (:class:`~.terrain.Terrain`; ``None``: flat).
    """
    base = np.asarray(base, dtype=np.float64)
    patches = []
    patch_list = () if terrain is None else tuple(terrain.patches)
    for i, p in enumerate(patch_list):
        patches += [p.x_min, p.x_max, p.y_min, p.y_max, float(i + 1)]
    surf = None if terrain is None else terrain.surface
    is_slope = hasattr(surf, "gradient")  # a Slope (a HeightMap has x, y, z)
    if surf is None or (is_slope and surf.angle == 0.0):
        kind, geom = KIND_FLAT, []
    elif is_slope:
        sx, sy = surf.gradient()
        nrm = math.sqrt(1.0 + sx * sx + sy * sy)
        kind, geom = KIND_PLANE, [sx, sy, -sx / nrm, -sy / nrm, 1.0 / nrm]
    else:
        kind = KIND_GRID
        geom = [float(len(surf.x)), float(len(surf.y)), *surf.x, *surf.y, *np.asarray(surf.z).ravel()]
    rows = [base]
    for p in patch_list:
        r = base.copy()
        args = np.array(p.law.kernel_args(), dtype=np.float64)
        n = min(args.size, r.size)
        r[:n] = args[:n]
        rows.append(r)
    off_geom = T_HEAD + len(patches)
    off_rows = off_geom + len(geom)
    head = [kind, float(len(rows)), float(len(patch_list)), float(off_geom), float(off_rows), float(base.size)]
    return np.concatenate([base, np.array(head + patches + geom, dtype=np.float64), *rows])


@kernel
def _grid_index(ter, o, n, v):
    """Cell of ``v`` on the regular axis ``ter[o : o + n]`` and its fraction, clamped to the grid."""
    x0 = ter[o]
    hx = ter[o + 1] - x0
    u = (v - x0) / hx
    if u <= 0.0:
        return 0, 0.0, 0.0
    if u >= n - 1.0:
        return n - 2, 1.0, 0.0
    i = int(u)
    if i > n - 2:
        i = n - 2
    return i, u - i, 1.0 / hx


@kernel
def height_normal(ter: np.ndarray, x: float, y: float) -> tuple[float, float, float, float]:
    """Height ``z`` [m] and unit normal ``(nx, ny, nz)`` of the packed terrain ``ter`` at ``(x, y)`` [m]."""
    kind = ter[T_KIND]
    if kind == KIND_FLAT:
        return 0.0, 0.0, 0.0, 1.0
    o = int(ter[T_OFF_GEOM])
    if kind == KIND_PLANE:
        return ter[o] * x + ter[o + 1] * y, ter[o + 2], ter[o + 3], ter[o + 4]
    nx = int(ter[o])
    ny = int(ter[o + 1])
    ox = o + 2
    oy = ox + nx
    oz = oy + ny
    i, u, ix = _grid_index(ter, ox, nx, x)
    j, v, iy = _grid_index(ter, oy, ny, y)
    z00 = ter[oz + i * ny + j]
    z01 = ter[oz + i * ny + j + 1]
    z10 = ter[oz + (i + 1) * ny + j]
    z11 = ter[oz + (i + 1) * ny + j + 1]
    z = (1.0 - u) * (1.0 - v) * z00 + u * (1.0 - v) * z10 + (1.0 - u) * v * z01 + u * v * z11
    gx = ((1.0 - v) * (z10 - z00) + v * (z11 - z01)) * ix
    gy = ((1.0 - u) * (z01 - z00) + u * (z11 - z10)) * iy
    nrm = np.sqrt(1.0 + gx * gx + gy * gy)
    return z, -gx / nrm, -gy / nrm, 1.0 / nrm


@kernel
def soil_at(ter: np.ndarray, x: float, y: float) -> int:
    """Soil index at ``(x, y)`` [m]: the first patch containing it (its index + 1), else 0."""
    for p in range(int(ter[T_NPATCH])):
        b = T_HEAD + 5 * p
        if ter[b] <= x < ter[b + 1] and ter[b + 2] <= y < ter[b + 3]:
            return int(ter[b + 4])
    return 0


@kernel
def contact_frame(ter: np.ndarray, x: float, y: float, z: float) -> tuple[float, int, Any, Any, Any]:
    """At a foot centre ``(x, y, z)`` [m]: its normal distance to the surface [m], the soil index,
    and the local axes ``t1``, ``t2``, ``n`` (3-tuples, world frame)."""
    h, nx, ny, nz = height_normal(ter, x, y)
    s = soil_at(ter, x, y)
    gap = (z - h) * nz
    w = np.sqrt(1.0 - nx * nx)
    t1 = ((1.0 - nx * nx) / w, -nx * ny / w, -nx * nz / w)
    t2 = (ny * t1[2] - nz * t1[1], nz * t1[0] - nx * t1[2], nx * t1[1] - ny * t1[0])
    return gap, s, t1, t2, (nx, ny, nz)


@kernel
def soil_row(fc: np.ndarray, ter_offset: int, s: int) -> np.ndarray:
    """Soil row ``s`` of a packed vector ``fc`` whose terrain starts at ``ter_offset`` (a view)."""
    ter = fc[ter_offset:]
    o = ter_offset + int(ter[T_OFF_ROWS]) + s * int(ter[T_ROW_LEN])
    return fc[o : o + int(ter[T_ROW_LEN])]


@kernel
def terrain_frames(ter: np.ndarray, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`contact_frame` at each point of ``pos`` (``(m, 3)``): gaps ``(m,)``, soil indices, frames ``(m, 3, 3)``."""
    m = pos.shape[0]
    gap = np.empty(m)
    soil = np.empty(m, dtype=np.int64)
    frame = np.empty((m, 3, 3))
    for i in range(m):
        g, s, t1, t2, n = contact_frame(ter, pos[i, 0], pos[i, 1], pos[i, 2])
        gap[i] = g
        soil[i] = s
        for a in range(3):
            frame[i, 0, a] = t1[a]
            frame[i, 1, a] = t2[a]
            frame[i, 2, a] = n[a]
    return gap, soil, frame


@kernel
def _mu(s, fc):
    """Friction coefficient of the soil law at slip speed s (>0) [-]."""
    fn, ft1, ft2 = _ck(
        1.0, 0.0, s, 0.0, 1.0, 0.0, 1.0, fc[P_D], fc[P_MU_S], fc[P_MU_K], fc[P_V_TH], fc[P_RATIO], 0.0, 0.0
    )
    return -ft1


@kernel
def _spring(delta, fc):
    """Spring part of the normal force and its slope d/d(delta) at penetration delta > 0."""
    k = fc[P_K]
    if fc[P_LAW] == 0.0:
        return k * delta, k
    e = fc[P_E]
    return k * delta**e, k * e * delta ** (e - 1.0)


@kernel
def _damping(delta, fc):
    """Damping coefficient of the normal law at penetration delta [N s/m]."""
    c = fc[P_C]
    if fc[P_LAW] == 0.0:
        return c
    u = delta / fc[P_D]
    if u > 1.0:
        u = 1.0
    return c * u * u * (3.0 - 2.0 * u)


@kernel
def _terrain_on(fc):
    """True unless the terrain is today's flat floor with one soil (the original code path)."""
    return fc[N_FC + T_KIND] != 0.0 or fc[N_FC + T_NPATCH] != 0.0


@kernel
def _foot_delta(fc, ton, act_len, soil_act, f):
    """Penetration of foot ``f`` [m]: along the local normal on a terrain, ``R - z`` on the flat floor."""
    if not ton:
        return fc[P_RADIUS] - act_len[soil_act[f, 2]]
    gap = contact_frame(fc[N_FC:], act_len[soil_act[f, 0]], act_len[soil_act[f, 1]], act_len[soil_act[f, 2]])[0]
    return fc[P_RADIUS] - gap


@kernel
def _foot_soil(fc, ton, act_len, soil_act, f):
    """The parameter row of the soil under foot ``f`` (``fc`` itself on the flat one-soil floor)."""
    if not ton:
        return fc
    return soil_row(fc, N_FC, soil_at(fc[N_FC:], act_len[soil_act[f, 0]], act_len[soil_act[f, 1]]))


@kernel
def _to_local(fc, act_len, soil_act, f, v, o, stride):
    """World components ``v[o], v[o + stride], v[o + 2 stride]`` to the local (t1, t2, n) of foot ``f``, in place."""
    _, _, t1, t2, n = contact_frame(
        fc[N_FC:], act_len[soil_act[f, 0]], act_len[soil_act[f, 1]], act_len[soil_act[f, 2]]
    )
    x = v[o]
    y = v[o + stride]
    z = v[o + 2 * stride]
    v[o] = t1[0] * x + t1[1] * y + t1[2] * z
    v[o + stride] = t2[0] * x + t2[1] * y + t2[2] * z
    v[o + 2 * stride] = n[0] * x + n[1] * y + n[2] * z


@kernel
def _rows_to_local(fc, act_len, soil_act, f, J, r):
    """Rows ``J[r : r + 3]`` (foot ``f``'s world axes) to its local axes (t1, t2, n), in place."""
    _, _, t1, t2, n = contact_frame(
        fc[N_FC:], act_len[soil_act[f, 0]], act_len[soil_act[f, 1]], act_len[soil_act[f, 2]]
    )
    for a in range(J.shape[1]):
        x = J[r, a]
        y = J[r + 1, a]
        z = J[r + 2, a]
        J[r, a] = t1[0] * x + t1[1] * y + t1[2] * z
        J[r + 1, a] = t2[0] * x + t2[1] * y + t2[2] * z
        J[r + 2, a] = n[0] * x + n[1] * y + n[2] * z


@kernel
def _to_world(fc, act_len, soil_act, f, v):
    """Local (t1, t2, n) components ``v[0:3]`` of foot ``f`` to world axes, in place."""
    _, _, t1, t2, n = contact_frame(
        fc[N_FC:], act_len[soil_act[f, 0]], act_len[soil_act[f, 1]], act_len[soil_act[f, 2]]
    )
    a = v[0]
    b = v[1]
    c = v[2]
    for ax in range(3):
        v[ax] = t1[ax] * a + t2[ax] * b + n[ax] * c


@kernel
def _pre_feet_terrain(fc, arrays):
    """:func:`pre_kernel`'s soil part on a terrain: the law in each foot's local frame, forces in world axes."""
    act_len = arrays[A_ACT_LEN]
    act_vel = arrays[A_ACT_VEL]
    ctrl = arrays[A_CTRL]
    soil_act = arrays[A_SOIL_ACT]
    f_prev = arrays[A_F_PREV]
    in_contact_prev = arrays[A_IN_CONTACT]
    implicit = fc[P_IMPLICIT] > 0.5
    v = np.empty(3)
    for f in range(soil_act.shape[0]):
        ax = soil_act[f, 0]
        ay = soil_act[f, 1]
        az = soil_act[f, 2]
        delta = _foot_delta(fc, True, act_len, soil_act, f)
        if delta <= 0.0:
            ctrl[ax] = 0.0
            ctrl[ay] = 0.0
            ctrl[az] = 0.0
            continue
        fs = _foot_soil(fc, True, act_len, soil_act, f)
        if implicit and in_contact_prev[f]:
            ctrl[ax] = f_prev[f, 0]
            ctrl[ay] = f_prev[f, 1]
            ctrl[az] = f_prev[f, 2]
            continue
        if implicit:
            v[0] = 0.0
            v[1] = 0.0
            v[2] = _spring(delta, fs)[0]
        else:
            v[0] = act_vel[ax]
            v[1] = act_vel[ay]
            v[2] = act_vel[az]
            _to_local(fc, act_len, soil_act, f, v, 0, 1)
            fn, ft1, ft2 = _ck(
                delta, -v[2], v[0], v[1], fs[P_K], fs[P_C], fs[P_E], fs[P_D], fs[P_MU_S], fs[P_MU_K],
                fs[P_V_TH], fs[P_RATIO], fs[P_LAW], fs[P_DAMP],
            )  # fmt: skip
            v[0] = ft1
            v[1] = ft2
            v[2] = fn
        _to_world(fc, act_len, soil_act, f, v)
        ctrl[ax] = v[0]
        ctrl[ay] = v[1]
        ctrl[az] = v[2]
        if not implicit:
            f_prev[f, 0] = v[0]
            f_prev[f, 1] = v[1]
            f_prev[f, 2] = v[2]


@kernel
def pre_kernel(i: int, fc: np.ndarray, arrays: tuple[Any, ...]) -> None:
    """Inputs of step ``i``: soil force predictor at the feet, servo commands, trunk drag.

    ``arrays``: the leading :data:`N_PRE` entries of the packed :class:`LoopArrays`.

    Explicit contact: the soil law at the step's start. Implicit contact: a
    predictor (last step's force if the foot was in contact, else the spring
    force), corrected after the step by :func:`post_kernel`.
    """
    qpos = arrays[A_QPOS]
    qvel = arrays[A_QVEL]
    act_len = arrays[A_ACT_LEN]
    act_vel = arrays[A_ACT_VEL]
    ctrl = arrays[A_CTRL]
    soil_act = arrays[A_SOIL_ACT]
    servo_act = arrays[A_SERVO_ACT]
    active_qpos = arrays[A_ACTIVE_QPOS]
    qref = arrays[A_Q_REF]
    qdref = arrays[A_QD_REF]
    integ = arrays[A_INTEG]
    f_prev = arrays[A_F_PREV]
    in_contact_prev = arrays[A_IN_CONTACT]
    qpos_old = arrays[A_QPOS_OLD]
    R = fc[P_RADIUS]
    implicit = fc[P_IMPLICIT] > 0.5
    kp = fc[P_KP]
    kd = fc[P_KD]
    ki = fc[P_KI]
    ff = fc[P_FF]
    dt = fc[P_DT]
    ton = _terrain_on(fc)
    if ton:
        _pre_feet_terrain(fc, arrays)
    for f in range(0 if ton else soil_act.shape[0]):
        ax = soil_act[f, 0]
        ay = soil_act[f, 1]
        az = soil_act[f, 2]
        delta = R - act_len[az]
        if delta <= 0.0:
            ctrl[ax] = 0.0
            ctrl[ay] = 0.0
            ctrl[az] = 0.0
            continue
        if implicit:
            if in_contact_prev[f]:
                ctrl[ax] = f_prev[f, 0]
                ctrl[ay] = f_prev[f, 1]
                ctrl[az] = f_prev[f, 2]
            else:
                ctrl[ax] = 0.0
                ctrl[ay] = 0.0
                ctrl[az] = _spring(delta, fc)[0]
            continue
        fn, ftx, fty = _ck(
            delta,
            -act_vel[az],
            act_vel[ax],
            act_vel[ay],
            fc[P_K],
            fc[P_C],
            fc[P_E],
            fc[P_D],
            fc[P_MU_S],
            fc[P_MU_K],
            fc[P_V_TH],
            fc[P_RATIO],
            fc[P_LAW],
            fc[P_DAMP],
        )
        ctrl[ax] = ftx
        ctrl[ay] = fty
        ctrl[az] = fn
        f_prev[f, 0] = ftx
        f_prev[f, 1] = fty
        f_prev[f, 2] = fn
    # servos
    for L in range(servo_act.shape[0]):
        for j in range(2):
            col = 2 * L + j
            e = qref[i, col] - qpos[active_qpos[L, j]]
            integ[col] += e * dt
            u = qref[i, col] + ff * (kd / kp) * qdref[i, col]
            if ki > 0.0:
                u += (ki / kp) * integ[col]
            ctrl[servo_act[L, j]] = u
    # Fossen drag on the trunk (free joint: qvel[0:3] world linear, qvel[3:6] body angular)
    if fc[P_DRAG_ON] > 0.5:
        xmat = arrays[A_XMAT_TRUNK]
        xfrc = arrays[A_XFRC_TRUNK]
        vb0 = xmat[0] * qvel[0] + xmat[3] * qvel[1] + xmat[6] * qvel[2]
        vb1 = xmat[1] * qvel[0] + xmat[4] * qvel[1] + xmat[7] * qvel[2]
        vb2 = xmat[2] * qvel[0] + xmat[5] * qvel[1] + xmat[8] * qvel[2]
        f0 = -(fc[P_LIN_X] + fc[P_QUAD_X] * abs(vb0)) * vb0
        f1 = -(fc[P_LIN_Y] + fc[P_QUAD_Y] * abs(vb1)) * vb1
        f2 = -(fc[P_LIN_Z] + fc[P_QUAD_Z] * abs(vb2)) * vb2
        w0 = qvel[3]
        w1 = qvel[4]
        w2 = qvel[5]
        m0 = -(fc[P_ANG_LIN_X] + fc[P_ANG_QUAD_X] * abs(w0)) * w0
        m1 = -(fc[P_ANG_LIN_Y] + fc[P_ANG_QUAD_Y] * abs(w1)) * w1
        m2 = -(fc[P_ANG_LIN_Z] + fc[P_ANG_QUAD_Z] * abs(w2)) * w2
        xfrc[0] = xmat[0] * f0 + xmat[1] * f1 + xmat[2] * f2
        xfrc[1] = xmat[3] * f0 + xmat[4] * f1 + xmat[5] * f2
        xfrc[2] = xmat[6] * f0 + xmat[7] * f1 + xmat[8] * f2
        xfrc[3] = xmat[0] * m0 + xmat[1] * m1 + xmat[2] * m2
        xfrc[4] = xmat[3] * m0 + xmat[4] * m1 + xmat[5] * m2
        xfrc[5] = xmat[6] * m0 + xmat[7] * m1 + xmat[8] * m2
    # the step's start configuration, for the post-step position update
    for a in range(qpos.shape[0]):
        qpos_old[a] = qpos[a]


@kernel
def _chol_rows_inplace(H, U, Bt, n, m):
    """Solve H x = b for the m rows b of Bt (H SPD n x n) by Cholesky.

    H is overwritten by its factor L (lower), U receives L^T; Bt's rows become
    the solutions. Row-major loops throughout (contiguous inner products).
    """
    for j in range(n):
        sjj = H[j, j]
        for k in range(j):
            sjj -= H[j, k] * H[j, k]
        if sjj <= 0.0:
            return False
        ljj = np.sqrt(sjj)
        H[j, j] = ljj
        for i in range(j + 1, n):
            sij = H[i, j]
            for k in range(j):
                sij -= H[i, k] * H[j, k]
            H[i, j] = sij / ljj
    for i in range(n):
        for k in range(n):
            U[i, k] = H[k, i] if k >= i else 0.0
    for c in range(m):
        for i in range(n):
            x = Bt[c, i]
            for k in range(i):
                x -= H[i, k] * Bt[c, k]
            Bt[c, i] = x / H[i, i]
        for i in range(n - 1, -1, -1):
            x = Bt[c, i]
            for k in range(i + 1, n):
                x -= U[i, k] * Bt[c, k]
            Bt[c, i] = x / U[i, i]
    return True


@kernel
def _gauss_solve(S, r, n):
    """Solve S x = r (n x n, partial pivoting); S and r are overwritten, x returned in r."""
    for k in range(n):
        p = k
        big = abs(S[k, k])
        for i in range(k + 1, n):
            if abs(S[i, k]) > big:
                big = abs(S[i, k])
                p = i
        if p != k:
            for j in range(n):
                t = S[k, j]
                S[k, j] = S[p, j]
                S[p, j] = t
            t = r[k]
            r[k] = r[p]
            r[p] = t
        piv = S[k, k]
        for i in range(k + 1, n):
            fct = S[i, k] / piv
            if fct != 0.0:
                for j in range(k, n):
                    S[i, j] -= fct * S[k, j]
                r[i] -= fct * r[k]
    for i in range(n - 1, -1, -1):
        x = r[i]
        for j in range(i + 1, n):
            x -= S[i, j] * r[j]
        r[i] = x / S[i, i]


# -- the sparse solve ----------------------------------------------------------------------------
# The correction solves with H = M + Je^T D Je + diag(h (kd + h kp)) on the free servos' joints (nv = 22:
# the trunk's free joint, 6 dofs, and four legs of two 2-dof branches). Its structure: M is MuJoCo's
# kinematic-tree matrix (a dof couples with its ancestors only); each leg's loop-closure rows (3 per leg)
# couple that leg's 4 dofs with each other and, through rounding-size terms, the trunk's rotation; the
# servo terms are diagonal. Ordered legs first, trunk last (``perm``), H is block "arrow" shaped: four
# dense 4x4 leg blocks, a dense 6x6 trunk block, and the leg-trunk borders. A Cholesky factor H = L L^T in
# that order has no fill outside the rows' envelopes (row i's entries from its first nonzero ``fnz[i]``
# to the diagonal: a leg row spans its own leg only, a trunk row everything), so the envelope
# ("profile") Cholesky below computes exactly the dense factor's nonzeros: about 0.9 k multiply-adds
# instead of nv^3/6 = 1.8 k.
#
# Why not MuJoCo's own factor of M (``qLD``, ``mj_solveM``) with a Woodbury update: the low-rank part
# U^T C U has rank 20 here (12 closure rows, 8 servo joints) on nv = 22, so
# H^-1 = M^-1 - M^-1 U^T (C^-1 + U M^-1 U^T)^-1 U M^-1 costs 20 extra sparse solves for M^-1 U^T, a
# 20 x 20 capacitance matrix and its factor (about 12 k multiply-adds) per step before any right-hand
# side is solved: more than refactoring H (the servo active set changes it, too). The envelope factor
# of the same H is the cheaper exact route; MuJoCo's sparse M (``d.M``, CSR, lower triangle) is read
# directly, so ``mj_fullM`` is not called.
#
# What the correction needs from H^-1 is small: the contact response A = Jr H^-1 Jr^T (nr x nr), the
# servo correction H^-1 b_s and, at the end, H^-1 Jr^T rhs. With H = L L^T, A = Y^T Y with the columns
# of Y = L^-1 Jr^T: forward substitutions only, from the rows' first nonzero on (a foot's row lives on
# its leg and the trunk), and the two full vectors by one forward + backward solve each (the dense path
# solves nr + 1 right-hand sides forward and backward: 13 of them with four feet down).
#
# Layout, measured (same-process A/B on 60 states captured along a walk, ``_post_core`` 13 % faster at
# the same arithmetic): the scratch is used as whole C-contiguous workspace arrays, not 2-D slices (numba
# types a slice ``W[k][:nr, :nv]`` as non-contiguous, and every access then pays for the strides); Y is
# held transposed (``Yt[position, row]``) so that the nr substitutions advance together, independent sums
# in place of one dependent chain per row; MuJoCo's CSR entries of M land through the model's map
# (``LoopArrays.m_map``: a flat pass, no branch per entry). Each sum keeps its terms and their order, so the results
# are the same bit for bit (only exact zeros are added or skipped).
@kernel
def _env_factor(Hp, fnz, n):
    """In place envelope Cholesky of the (permuted) SPD matrix whose lower triangle is in ``Hp``.

    ``fnz[i]`` receives row i's first nonzero column; the factor L (lower, its envelope) overwrites
    ``Hp``'s lower triangle. Returns False if a pivot is not positive.
    """
    for i in range(n):
        f = i
        for j in range(i):
            if Hp[i, j] != 0.0:
                f = j
                break
        fnz[i] = f
    i = 0
    while i < n:
        fi = fnz[i]
        pair = i + 1 < n and fnz[i + 1] == fi
        b = i + 1
        if pair:
            # two rows with the same envelope at once: their sums are independent (two chains, not one);
            # each entry takes the same terms in the same order as row by row
            for j in range(fi, i):
                sa = Hp[i, j]
                sb = Hp[b, j]
                k0 = fi if fi > fnz[j] else fnz[j]
                for k in range(k0, j):
                    ljk = Hp[j, k]
                    sa -= Hp[i, k] * ljk
                    sb -= Hp[b, k] * ljk
                Hp[i, j] = sa / Hp[j, j]
                Hp[b, j] = sb / Hp[j, j]
        else:
            for j in range(fi, i):
                s = Hp[i, j]
                k0 = fi if fi > fnz[j] else fnz[j]
                for k in range(k0, j):
                    s -= Hp[i, k] * Hp[j, k]
                Hp[i, j] = s / Hp[j, j]
        if not _env_pivot(Hp, i, fi):
            return False
        if pair:  # row b's last column (row i's, just finished), then its pivot
            s = Hp[b, i]
            for k in range(fi, i):
                s -= Hp[b, k] * Hp[i, k]
            Hp[b, i] = s / Hp[i, i]
            if not _env_pivot(Hp, b, fi):
                return False
            i += 2
        else:
            i += 1
    return True


@kernel
def _env_pivot(Hp, i, f):
    """Row i's pivot of the envelope factor (its entries from column ``f`` on done): False if not positive."""
    s = Hp[i, i]
    for k in range(f, i):
        s -= Hp[i, k] * Hp[i, k]
    if not s > 0.0:
        return False
    Hp[i, i] = np.sqrt(s)
    return True


@kernel
def _env_forward(Lp, fnz, y, s0, n):
    """y <- L^-1 y for the envelope factor of :func:`_env_factor`, y zero before index ``s0``."""
    for i in range(s0, n):
        x = y[i]
        k0 = fnz[i] if fnz[i] > s0 else s0
        for k in range(k0, i):
            x -= Lp[i, k] * y[k]
        y[i] = x / Lp[i, i]


@kernel
def _env_backward(Lp, fnz, y, n):
    """y <- L^-T y for the envelope factor of :func:`_env_factor`."""
    for i in range(n - 1, -1, -1):
        xi = y[i] / Lp[i, i]
        y[i] = xi
        for k in range(fnz[i], i):
            y[k] -= Lp[i, k] * xi


@kernel
def _closure_force(efc_J, base, nzj, nn, a0, dr, aref, out):
    """``out += J^T f`` for one closure row (``efc_J[base:]``, nonzeros ``nzj[:nn]``), ``f = -dr (J a0 - aref)``."""
    acc = 0.0
    for ia in range(nn):
        acc += efc_J[base + nzj[ia]] * a0[nzj[ia]]
    fr = -dr * (acc - aref)
    for ia in range(nn):
        out[nzj[ia]] += efc_J[base + nzj[ia]] * fr


@kernel
def _post_core(fc, arrays, efc_J, efc_D, efc_aref, nefc, W):
    """:func:`post_kernel` on the preallocated workspace ``W`` (:func:`post_workspace`)."""
    Mfull = arrays[A_MFULL]
    mom = arrays[A_MOMENT]
    mom_rowadr = arrays[A_MOMENT_ROWADR]
    mom_rownnz = arrays[A_MOMENT_ROWNNZ]
    mom_colind = arrays[A_MOMENT_COLIND]
    soil_act = arrays[A_SOIL_ACT]
    servo_act = arrays[A_SERVO_ACT]
    active_dof = arrays[A_ACTIVE_DOF]
    active_qpos = arrays[A_ACTIVE_QPOS]
    ctrl = arrays[A_CTRL]
    act_len = arrays[A_ACT_LEN]
    act_vel = arrays[A_ACT_VEL]
    act_force = arrays[A_ACT_FORCE]
    qvel = arrays[A_QVEL]
    qpos = arrays[A_QPOS]
    qpos_old = arrays[A_QPOS_OLD]
    f_prev = arrays[A_F_PREV]
    in_contact_prev = arrays[A_IN_CONTACT]
    n_prev = arrays[A_N_PREV]
    tau_out = arrays[A_TAU]
    qfrc_c = arrays[A_QFRC_CONSTRAINT]
    own = fc[P_CONSTRAINTS] > 0.5  # the closures solved here (the engine stopped before its solver)
    kp = fc[P_KP]
    kd = fc[P_KD]
    h = fc[P_DT]
    implicit = fc[P_IMPLICIT] > 0.5
    lim = fc[P_TORQUE_LIMIT]
    both = fc[P_DAMP] > 0.5
    nv = qvel.shape[0]
    nf = soil_act.shape[0]
    ns = servo_act.shape[0] * 2
    qacc_s = arrays[A_QACC_SMOOTH]
    if own:
        # the engine's step without its constraint solver: Euler's velocity update with the unconstrained
        # acceleration (mj_Euler's arithmetic); the closures' force there, Je^T f with f = -D (Je a0 - aref)
        # (MuJoCo's soft equality law; its solver would start from this force), is summed below, row by
        # row over each closure row's nonzeros, where H0 takes the same rows
        for a in range(nv):
            qvel[a] += h * qacc_s[a]
            qfrc_c[a] = 0.0
    contact = W[0][:nf]
    contact[:] = False
    ton = _terrain_on(fc)
    for f in range(nf):
        if _foot_delta(fc, ton, act_len, soil_act, f) > 0.0:
            contact[f] = True
    # contact rows (implicit mode)
    rid = W[1][: 3 * nf]
    rid[:] = 0
    nr = 0
    if implicit:
        for f in range(nf):
            if contact[f]:
                for ax in range(3):
                    rid[nr] = 3 * f + ax
                    nr += 1
    Jr = W[2]  # (whole rows: contiguous; rows nr.. are not read)
    Jr[:nr, :] = 0.0  # (row nr is not read)
    nzc = W[3][:nr]
    nzc[:] = 0
    nzi = W[4]  # (only the first nzc[r] entries of a row are read): each row's nonzero columns, ascending
    ordered = not ton  # the flat floor's rows are MuJoCo's moment rows: their nonzeros come listed
    for r in range(nr):
        act = soil_act[rid[r] // 3, rid[r] % 3]
        adr = mom_rowadr[act]
        prev = -1
        for q in range(mom_rownnz[act]):
            col = mom_colind[adr + q]
            Jr[r, col] = mom[adr + q]
            if col <= prev:
                ordered = False  # (not ascending: the scan below finds them)
            prev = col
            if mom[adr + q] != 0.0:
                nzi[r, nzc[r]] = col
                nzc[r] += 1
    for r in range(0, nr if ton else 0, 3):  # a terrain: the rows along the foot's local axes
        _rows_to_local(fc, act_len, soil_act, rid[r] // 3, Jr, r)
    if not ordered:
        nzc[:] = 0
        for r in range(nr):
            for a in range(nv):
                if Jr[r, a] != 0.0:
                    nzi[r, nzc[r]] = a
                    nzc[r] += 1
    # constrained inertia M + Je^T D Je (without the servos), kept for re-use
    H0 = W[5]
    nzj = W[6]  # the row's nonzero columns, ascending (the same sums as a dense pass)
    sparse = fc[P_SOLVE] > 0.5
    ip = W[31]  # sparse: dof -> position in the elimination order
    if sparse:
        # lower triangle of P H0 P^T, from MuJoCo's sparse M (CSR rows of the lower triangle)
        perm = arrays[A_PERM]
        m_csr = arrays[A_M_CSR]
        m_map = arrays[A_M_MAP]
        for p in range(nv):
            ip[perm[p]] = p
        # each CSR entry to its place in the lower triangle through the model's fixed map: one flat pass,
        # the same adds in the same order as row by row
        H0[:, :] = 0.0
        H0f = H0.reshape(nv * nv)
        for u in range(m_map.shape[1]):
            H0f[m_map[0, u]] += m_csr[m_map[1, u]]
        pj = W[34]  # the row's nonzero columns' positions in the elimination order
        for r in range(nefc):
            dr = efc_D[r]
            base = r * nv
            nn = 0
            for p in range(nv):  # in elimination order: pj ascending, so the lower triangle is ib <= ia
                a = perm[p]
                if efc_J[base + a] != 0.0:
                    nzj[nn] = a
                    pj[nn] = p
                    nn += 1
            for ia in range(nn):
                pa = pj[ia]
                dja = dr * efc_J[base + nzj[ia]]
                for ib in range(ia + 1):
                    H0[pa, pj[ib]] += dja * efc_J[base + nzj[ib]]
            if own:
                _closure_force(efc_J, base, nzj, nn, qacc_s, dr, efc_aref[r], qfrc_c)
    else:
        H0[:, :] = Mfull
        for r in range(nefc):
            dr = efc_D[r]
            base = r * nv
            nn = 0
            for a in range(nv):
                if efc_J[base + a] != 0.0:
                    nzj[nn] = a
                    nn += 1
            for ia in range(nn):
                a = nzj[ia]
                dja = dr * efc_J[base + a]
                for ib in range(nn):
                    b = nzj[ib]
                    H0[a, b] += dja * efc_J[base + b]
            if own:
                _closure_force(efc_J, base, nzj, nn, qacc_s, dr, efc_aref[r], qfrc_c)
    # servo terms: tau = a_s + d_s v_new, explicit F0_s, predicted rate
    a_s = W[7][:ns]
    d_s = W[8][:ns]
    F0s = W[9][:ns]
    dofs = W[10][:ns]
    for L in range(servo_act.shape[0]):
        for j in range(2):
            c = 2 * L + j
            dofs[c] = active_dof[L, j]
            F0s[c] = act_force[servo_act[L, j]]
            a_s[c] = kp * (ctrl[servo_act[L, j]] - qpos_old[active_qpos[L, j]])
            d_s[c] = -(kd + h * kp)
    clamped = W[11][:ns]
    clamped[:] = 0
    # contact law pieces (independent of the servo active set)
    F0 = W[12][:nr]
    vold = W[13][:nr]
    aa = W[14][:nr]
    dd = W[15][:nr]
    aa[:] = 0.0  # (F0, vold: set below; dd: its normal entries set in the active-set loop before use)
    for r in range(nr):
        act = soil_act[rid[r] // 3, rid[r] % 3]
        F0[r] = ctrl[act]
        vold[r] = act_vel[act]
    for r in range(0, nr if ton else 0, 3):
        _to_local(fc, act_len, soil_act, rid[r] // 3, F0, r, 1)
        _to_local(fc, act_len, soil_act, rid[r] // 3, vold, r, 1)
    nc = nr // 3
    damper = W[16][:nc]
    apart = W[17][:nc]
    cdamp = W[18][:nc]
    kspring = W[19][:nc]
    apart[:] = False  # (damper, cdamp, kspring: set below for every contact)
    for cidx in range(nc):
        f = rid[3 * cidx] // 3
        delta = _foot_delta(fc, ton, act_len, soil_act, f)
        fcs = _foot_soil(fc, ton, act_len, soil_act, f)
        damper[cidx] = both or vold[3 * cidx + 2] < 0.0
        fs, ks = _spring(delta, fcs)
        cdamp[cidx] = _damping(delta, fcs)
        kspring[cidx] = ks
        nrm = n_prev[f] if in_contact_prev[f] else fs
        vx = vold[3 * cidx]
        vy = vold[3 * cidx + 1]
        sp = np.sqrt(vx * vx + vy * vy)
        if sp > 1e-12:
            bt = -_mu(sp, fcs) * nrm / sp
        else:
            bt = -fcs[P_MU_S] * nrm / fcs[P_V_TH]
        dd[3 * cidx] = bt
        dd[3 * cidx + 1] = bt
        aa[3 * cidx + 2] = fs
    H = W[20]
    U = W[21]
    Gt = W[22][: nr + 1, :nv]  # rows 0..nr-1: H^-1 J_r^T; row nr: the servo correction
    A = W[23]  # (whole arrays, the leading nr x nr used: contiguous rows)
    S = W[24]
    qend = W[25]
    vpred = W[26][:nr]
    rhs = W[27][:nr]
    vnew = W[28][:nr]
    ws = W[29]
    fnz = W[30]
    Yt = W[32]  # sparse: Y = L^-1 Jr^T (permuted), column r for contact row r (whole rows: contiguous)
    sv = W[33]  # sparse: a full right-hand side, permuted
    for _outer in range(4):
        # H = H0 + h (kd + h kp) on the free servos' joints
        if sparse:
            H[:, :] = H0  # (the factor reads the lower triangle)
            for c in range(ns):
                if clamped[c] == 0:
                    H[ip[dofs[c]], ip[dofs[c]]] -= h * d_s[c]
            if not _env_factor(H, fnz, nv):
                return False
            # servo correction h H^-1 J_s^T (r_s + d_s v_pred_s), r_s = a_s - F0_s (clamped: limit - F0_s); with
            # the closures solved here, also h H^-1 qfrc_c: the step so far is unconstrained, and the closures'
            # force there is minus the gradient of their quadratic cost, so one linear solve with H (which
            # holds their Hessian Je^T D Je) lands on the constrained step (Newton's first step, exact here)
            if own:
                for a in range(nv):
                    sv[ip[a]] = h * qfrc_c[a]
            else:
                sv[:] = 0.0
            for c in range(ns):
                if clamped[c] == 0:
                    sv[ip[dofs[c]]] += h * (a_s[c] - F0s[c] + d_s[c] * qvel[dofs[c]])
                else:
                    sv[ip[dofs[c]]] += h * (clamped[c] * lim - F0s[c])
            _env_forward(H, fnz, sv, 0, nv)
            _env_backward(H, fnz, sv, nv)
            for a in range(nv):
                ws[a] = qvel[a] + sv[ip[a]]
            # the contact response A = Jr H^-1 Jr^T = Y^T Y, Y = L^-1 Jr^T (forward substitutions only), all
            # nr columns at once: at each position i the nr sums advance together, each over ascending k as a
            # single forward substitution would take them (so the same numbers: the terms a row's own
            # substitution skips are exact zeros here), independent of each other instead of one chain
            s0 = nv
            for r in range(nr):
                for t in range(nzc[r]):
                    pa = ip[nzi[r, t]]
                    if pa < s0:
                        s0 = pa
            for a in range(s0, nv):
                for r in range(nr):
                    Yt[a, r] = 0.0
            for r in range(nr):
                for t in range(nzc[r]):
                    Yt[ip[nzi[r, t]], r] = Jr[r, nzi[r, t]]
            for i in range(s0, nv):
                k0 = fnz[i] if fnz[i] > s0 else s0
                for k in range(k0, i):
                    lik = H[i, k]
                    for r in range(nr):
                        Yt[i, r] -= lik * Yt[k, r]
                dii = H[i, i]
                for r in range(nr):
                    Yt[i, r] = Yt[i, r] / dii
            # A = Y^T Y, the lower triangle summed over ascending positions, then mirrored
            for r in range(nr):
                for q in range(r + 1):
                    A[r, q] = 0.0
            for k in range(s0, nv):
                for r in range(nr):
                    ykr = Yt[k, r]
                    if ykr != 0.0:  # (a zero product would leave the sums as they are: skipped)
                        for q in range(r + 1):
                            A[r, q] += ykr * Yt[k, q]
            for r in range(nr):
                acc = 0.0
                for t in range(nzc[r]):
                    acc += Jr[r, nzi[r, t]] * ws[nzi[r, t]]
                vpred[r] = acc
                for q in range(r):
                    A[q, r] = A[r, q]
        else:
            H[:, :] = H0
            for c in range(ns):
                if clamped[c] == 0:
                    H[dofs[c], dofs[c]] -= h * d_s[c]
            # servo correction h H^-1 J_s^T (r_s + d_s v_pred_s), r_s = a_s - F0_s (clamped: limit - F0_s)
            Gt[:nr, :] = Jr[:nr, :]
            if own:  # (the closures' force at the unconstrained step, as in the sparse branch)
                for a in range(nv):
                    Gt[nr, a] = h * qfrc_c[a]
            else:
                Gt[nr, :] = 0.0
            for c in range(ns):
                if clamped[c] == 0:
                    Gt[nr, dofs[c]] += h * (a_s[c] - F0s[c] + d_s[c] * qvel[dofs[c]])
                else:
                    Gt[nr, dofs[c]] += h * (clamped[c] * lim - F0s[c])
            if not _chol_rows_inplace(H, U, Gt, nv, nr + 1):
                return False
            # predicted velocities with the servo correction, and the contact response
            for a in range(nv):
                ws[a] = qvel[a] + Gt[nr, a]
            for r in range(nr):
                acc = 0.0
                for t in range(nzc[r]):
                    acc += Jr[r, nzi[r, t]] * ws[nzi[r, t]]
                vpred[r] = acc
                for q in range(nr):
                    acc = 0.0
                    for t in range(nzc[r]):
                        a = nzi[r, t]
                        acc += Jr[r, a] * Gt[q, a]
                    A[r, q] = acc
        for _it in range(10):
            for cidx in range(nc):
                if apart[cidx]:
                    dd[3 * cidx] = 0.0
                    dd[3 * cidx + 1] = 0.0
                    dd[3 * cidx + 2] = 0.0
                    aa[3 * cidx + 2] = 0.0
                else:
                    # spring at the end-of-step penetration (delta - h vz): implicit too
                    dd[3 * cidx + 2] = -h * kspring[cidx] - (cdamp[cidx] if damper[cidx] else 0.0)
            for r in range(nr):
                for q in range(nr):
                    S[r, q] = -h * dd[r] * A[r, q]
                S[r, r] += 1.0
                rhs[r] = aa[r] - F0[r] + dd[r] * vpred[r]
            _gauss_solve(S, rhs, nr)
            changed = False
            for r in range(2, nr, 3):  # the normal rows only: the active sets read their velocities alone
                acc = 0.0
                for q in range(nr):
                    acc += A[r, q] * rhs[q]
                vnew[r] = vpred[r] + h * acc
            for cidx in range(nc):
                vz = vnew[3 * cidx + 2]
                fz = F0[3 * cidx + 2] + rhs[3 * cidx + 2]
                if not apart[cidx] and fz < 0.0:
                    apart[cidx] = True  # the soil cannot pull: the foot separates this step
                    changed = True
                elif both or apart[cidx]:
                    continue
                elif damper[cidx] and vz > 0.0:
                    damper[cidx] = False
                    changed = True
                elif (not damper[cidx]) and vz < 0.0 and cdamp[cidx] > 0.0:
                    damper[cidx] = True
                    changed = True
            if not changed:
                break
        # end velocities and the servo torques
        if sparse:
            # qend = ws + h H^-1 Jr^T rhs: one more solve
            sv[:] = 0.0
            for r in range(nr):
                for t in range(nzc[r]):
                    a = nzi[r, t]
                    sv[ip[a]] += rhs[r] * Jr[r, a]
            _env_forward(H, fnz, sv, 0, nv)
            _env_backward(H, fnz, sv, nv)
            for a in range(nv):
                qend[a] = ws[a] + h * sv[ip[a]]
        else:
            for a in range(nv):
                acc = ws[a]
                for r in range(nr):
                    acc += h * rhs[r] * Gt[r, a]
                qend[a] = acc
        sat = False
        for c in range(ns):
            if clamped[c] == 0:
                tau = a_s[c] + d_s[c] * qend[dofs[c]]
                if tau > lim:
                    clamped[c] = 1
                    sat = True
                elif tau < -lim:
                    clamped[c] = -1
                    sat = True
        if not sat:
            break
    for a in range(nv):
        qvel[a] = qend[a]
    for a in range(qpos.shape[0]):
        qpos[a] = qpos_old[a]  # the caller integrates the positions with the corrected velocity
    for c in range(ns):
        if clamped[c] == 0:
            tau_out[c] = a_s[c] + d_s[c] * qvel[dofs[c]]
        else:
            tau_out[c] = clamped[c] * lim
    if implicit:
        for f in range(nf):
            in_contact_prev[f] = contact[f]
            f_prev[f, 0] = 0.0
            f_prev[f, 1] = 0.0
            f_prev[f, 2] = 0.0
        for r in range(nr):
            f = rid[r] // 3
            f_prev[f, rid[r] % 3] = F0[r] + rhs[r]
        for f in range(nf):
            n_prev[f] = f_prev[f, 2]
            if ton and contact[f]:
                _to_world(fc, act_len, soil_act, f, f_prev[f])
    return True


@kernel
def post_workspace(nv, nf, ns):
    """The scratch arrays of :func:`post_kernel` for ``nv`` dofs, ``nf`` feet and ``ns`` servos (allocated once)."""
    nr = 3 * nf
    return (
        np.zeros(nf, dtype=np.bool_),
        np.zeros(nr, dtype=np.int64),
        np.zeros((nr + 1, nv)),
        np.zeros(nr, dtype=np.int64),
        np.zeros((nr, nv), dtype=np.int64),
        np.zeros((nv, nv)),
        np.zeros(nv, dtype=np.int64),
        np.zeros(ns),
        np.zeros(ns),
        np.zeros(ns),
        np.zeros(ns, dtype=np.int64),
        np.zeros(ns, dtype=np.int64),
        np.zeros(nr),
        np.zeros(nr),
        np.zeros(nr),
        np.zeros(nr),
        np.zeros(nf, dtype=np.bool_),
        np.zeros(nf, dtype=np.bool_),
        np.zeros(nf),
        np.zeros(nf),
        np.zeros((nv, nv)),
        np.zeros((nv, nv)),
        np.zeros((nr + 1, nv)),
        np.zeros((nr, nr)),
        np.zeros((nr, nr)),
        np.zeros(nv),
        np.zeros(nr),
        np.zeros(nr),
        np.zeros(nr),
        np.zeros(nv),
        np.zeros(nv, dtype=np.int64),
        np.zeros(nv, dtype=np.int64),
        np.zeros((nv, nr)),
        np.zeros(nv),
        np.zeros(nv, dtype=np.int64),
    )


@kernel
def post_kernel(
    fc: np.ndarray, arrays: tuple[Any, ...], efc_J: np.ndarray, efc_D: np.ndarray, efc_aref: np.ndarray, nefc: int
) -> bool:
    """Linearly implicit correction of the stiff force elements after the engine's step.

    The engine (semi-implicit Euler) stepped with explicit forces F0: the soil
    predictor at the feet (``ctrl`` of the soil actuators) and the servo torques
    at the step's start (``act_force``). The velocity response to changes dF of
    these element forces is linear, with the loop-closure constraints (soft,
    regulariser D = 1/R; rows ``efc_J``, ``efc_D`` of this step) included:
    ``dqvel = h (M + Je^T D Je)^-1 J^T dF``, J the elements' rows (foot Jacobians
    in world axes; unit rows of the active joints). The final forces obey each
    element's law at the step's *end*:

    * servos ``kp (u - q - h qd) - kd qd`` at the end velocity, saturated at the
      torque limit. Being linear, they are folded into the inertia:
      ``H = M + Je^T D Je + h (kd + h kp)`` on the active joints (an active set
      takes a saturated servo out);
    * soil normal ``f_spring(delta - h vz) + c max(-vz, 0)`` (spring linearised,
      damper active only while pressing in unless the soil's damping mode is
      "both"; an active set, which also lets a foot separate rather than pull);
    * soil friction: the law's secant slope times the end velocity, with the
      last step's normal force (exact in the stick regime).

    Solves the (3 n_contact)-row contact system, updates ``qvel`` in place and
    ``f_prev`` (applied foot forces), ``tau`` (applied servo torques).
    Returns False if the effective inertia was not positive definite.

    The solves with ``H``: ``fc[P_SOLVE]`` 1 (sparse, the default) builds ``H`` from MuJoCo's
    sparse inertia ``d.M`` in the legs-first order ``perm`` and factors it by its envelope
    (:func:`_env_factor`; the derivation above it); 0 (dense) reads ``mfull`` (``mj_fullM``)
    and solves every right-hand side with a dense Cholesky, the previous path.

    Who solves the closures: ``fc[P_CONSTRAINTS]`` 1 ("correction", the default) expects the engine
    stopped before its constraint solver (``mj_fwdActuation``, ``mj_fwdAcceleration``: ``qvel`` still
    the step's start velocity); the kernel takes the unconstrained Euler step ``qvel += h qacc_smooth``,
    puts the closures' force there (``-Je^T D (Je qacc_smooth - efc_aref)``, into ``qfrc_constraint``)
    into the right-hand side of its solve with ``H``, which already holds their Hessian, so the same
    system now also solves the closures. 0 ("engine") expects ``mj_step2`` done (MuJoCo's solver
    converged the closures, ``efc_aref`` unread).
    """
    W = post_workspace(arrays[A_QVEL].shape[0], arrays[A_SOIL_ACT].shape[0], 2 * arrays[A_SERVO_ACT].shape[0])
    return _post_core(fc, arrays, efc_J, efc_D, efc_aref, nefc, W)


# -- the fused loop: MuJoCo's C functions called by address from compiled code ------------------
# (the table of addresses and mjData offsets: :func:`~._engine.engine_table`, fields ENGINE_FIELDS)
E_STEP1, E_STEP2, E_FULLM, E_INTPOS, E_MODEL, E_DATA, E_OFF_EFC_J, E_OFF_EFC_D, E_OFF_NEFC = range(9)
E_SUBTREEVEL, E_OFF_WARNING = 9, 10
E_FWDACTUATION, E_FWDACCELERATION, E_SENSORACC, E_CHECKACC, E_OFF_EFC_AREF = 11, 12, 13, 14, 15
#: MuJoCo's mjWARN_BADQACC (mjtWarning), the warning the termination checks read
WARN_BADQACC = 5
#: the recorder's arrays as :func:`run_fused` takes them (a tuple, by these positions), see ``sim.Recorder``
R_TRUNK, R_Q, R_QD, R_TAU, R_FOOT_POS, R_FOOT_VEL, R_CLOSURE, R_FORCE, R_MOMENTUM = range(9)
R_SUBTREE_LINVEL, R_SITE_XPOS, R_E1, R_E2 = 9, 10, 11, 12
#: the limits vector of :func:`run_fused`: cos(max tilt), max_abs^2, max_closure_error, total mass
L_COS_TILT, L_MAX_ABS2, L_MAX_CLOSURE, L_MASS = range(4)
#: what :func:`run_fused` stopped on (``out[2]``)
RUN_DONE, RUN_CHECK, RUN_POST_FAILED, RUN_CHUNK = 0, 1, 2, 3

_I8P = ir.IntType(8).as_pointer()
_F64P = ir.DoubleType().as_pointer()


def _call_md_typer(typingctx, fn, m, d):
    """``fn(m, d)``: a C ``void f(const mjModel*, mjData*)`` at address ``fn``."""

    def codegen(context, builder, sig, args):
        fnty = ir.FunctionType(ir.VoidType(), [_I8P, _I8P])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(f, [builder.inttoptr(args[1], _I8P), builder.inttoptr(args[2], _I8P)])
        return context.get_dummy_value()

    return nbt.void(nbt.int64, nbt.int64, nbt.int64), codegen


_call_md: Any = intrinsic(_call_md_typer)


def _call_mdp_typer(typingctx, fn, m, d, p):
    """``fn(m, d, p)``: a C ``void f(const mjModel*, const mjData*, mjtNum*)`` (mj_fullM)."""

    def codegen(context, builder, sig, args):
        fnty = ir.FunctionType(ir.VoidType(), [_I8P, _I8P, _F64P])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        ptrs = [builder.inttoptr(args[1], _I8P), builder.inttoptr(args[2], _I8P), builder.inttoptr(args[3], _F64P)]
        builder.call(f, ptrs)
        return context.get_dummy_value()

    return nbt.void(nbt.int64, nbt.int64, nbt.int64, nbt.int64), codegen


_call_mdp: Any = intrinsic(_call_mdp_typer)


def _call_mppd_typer(typingctx, fn, m, a, b, x):
    """``fn(m, a, b, x)``: a C ``void f(const mjModel*, mjtNum*, const mjtNum*, mjtNum)`` (mj_integratePos)."""

    def codegen(context, builder, sig, args):
        fnty = ir.FunctionType(ir.VoidType(), [_I8P, _F64P, _F64P, ir.DoubleType()])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        ptrs = [builder.inttoptr(args[1], _I8P), builder.inttoptr(args[2], _F64P), builder.inttoptr(args[3], _F64P)]
        builder.call(f, [*ptrs, args[4]])
        return context.get_dummy_value()

    return nbt.void(nbt.int64, nbt.int64, nbt.int64, nbt.int64, nbt.float64), codegen


_call_mppd: Any = intrinsic(_call_mppd_typer)


def _load_i32_typer(typingctx, addr):
    """The C ``int`` at address ``addr``."""

    def codegen(context, builder, sig, args):
        p = builder.inttoptr(args[0], ir.IntType(32).as_pointer())
        return builder.sext(builder.load(p), ir.IntType(64))

    return nbt.int64(nbt.int64), codegen


_load_i32: Any = intrinsic(_load_i32_typer)


def _load_ptr_typer(typingctx, addr):
    """The pointer stored at address ``addr``, as an integer."""

    def codegen(context, builder, sig, args):
        p = builder.inttoptr(args[0], ir.IntType(64).as_pointer())
        return builder.load(p)

    return nbt.int64(nbt.int64), codegen


_load_ptr: Any = intrinsic(_load_ptr_typer)


def _f64_ptr_typer(typingctx, addr):
    """Address ``addr`` as a ``double*`` (for :func:`numba.carray`)."""

    def codegen(context, builder, sig, args):
        return builder.inttoptr(args[0], _F64P)

    return nbt.CPointer(nbt.float64)(nbt.int64), codegen


_f64_ptr: Any = intrinsic(_f64_ptr_typer)


@kernel
def _record(k, arrays, rec, eng, mass):
    """Log sample ``k`` (what ``sim.Recorder.record`` does, the same arithmetic)."""
    _call_md(eng[E_SUBTREEVEL], eng[E_MODEL], eng[E_DATA])
    qpos = arrays[A_QPOS]
    qvel = arrays[A_QVEL]
    act_len = arrays[A_ACT_LEN]
    act_vel = arrays[A_ACT_VEL]
    soil_act = arrays[A_SOIL_ACT]
    active_qpos = arrays[A_ACTIVE_QPOS]
    active_dof = arrays[A_ACTIVE_DOF]
    f_prev = arrays[A_F_PREV]
    tau = arrays[A_TAU]
    trunk = rec[R_TRUNK]
    for a in range(7):
        trunk[k, a] = qpos[a]
    for a in range(6):
        trunk[k, 7 + a] = qvel[a]
    for L in range(active_qpos.shape[0]):
        for j in range(2):
            rec[R_Q][k, 2 * L + j] = qpos[active_qpos[L, j]]
            rec[R_QD][k, 2 * L + j] = qvel[active_dof[L, j]]
    for c in range(tau.shape[0]):
        rec[R_TAU][k, c] = tau[c]
    for f in range(soil_act.shape[0]):
        for ax in range(3):
            rec[R_FOOT_POS][k, f, ax] = act_len[soil_act[f, ax]]
            rec[R_FOOT_VEL][k, f, ax] = act_vel[soil_act[f, ax]]
            rec[R_FORCE][k, f, ax] = f_prev[f, ax]
    sub = rec[R_SUBTREE_LINVEL]
    for ax in range(3):
        rec[R_MOMENTUM][k, ax] = sub[0, ax] * mass
    x = rec[R_SITE_XPOS]
    e1 = rec[R_E1]
    e2 = rec[R_E2]
    for f in range(e1.shape[0]):
        acc = 0.0
        for ax in range(3):
            g = x[e1[f], ax] - x[e2[f], ax]
            acc += g * g
        rec[R_CLOSURE][k, f] = np.sqrt(acc)


@kernel
def _should_stop(k, arrays, rec, eng, lim):
    """True if ``sim.Termination.check`` would stop the run at sample ``k`` (to rounding at a limit)."""
    if _load_i32(eng[E_DATA] + eng[E_OFF_WARNING] + 8 * WARN_BADQACC + 4) != 0:
        return True
    qpos = arrays[A_QPOS]
    qvel = arrays[A_QVEL]
    f_prev = arrays[A_F_PREV]
    qq = 0.0
    for a in range(qpos.shape[0]):
        qq += qpos[a] * qpos[a]
    ff = 0.0
    for f in range(f_prev.shape[0]):
        for ax in range(3):
            ff += f_prev[f, ax] * f_prev[f, ax]
    if not (np.isfinite(qq) and np.isfinite(ff)):
        return True
    vv = 0.0
    for a in range(qvel.shape[0]):
        vv += qvel[a] * qvel[a]
    if not vv <= lim[L_MAX_ABS2]:
        return True
    qx = qpos[4]
    qy = qpos[5]
    if 1.0 - 2.0 * (qx * qx + qy * qy) < lim[L_COS_TILT]:
        return True
    cl = rec[R_CLOSURE]
    for f in range(cl.shape[1]):
        if cl[k, f] > lim[L_MAX_CLOSURE]:
            return True
    return False


@kernel
def run_fused(
    i: int,
    k: int,
    i_stop: int,
    n_steps: int,
    log_every: int,
    resume: bool,
    fc: np.ndarray,
    arrays: tuple[Any, ...],
    arrays_pre: tuple[Any, ...],
    eng: np.ndarray,
    rec: tuple[Any, ...],
    lim: np.ndarray,
    out: np.ndarray,
) -> None:
    """The loop of ``sim.run_loop`` from step ``i`` (``mj_step1`` and :func:`pre_kernel` of it done), compiled.

    At each logged instant (``i % log_every == 0``) it logs sample ``k`` into the recorder's arrays
    ``rec`` (:func:`_record`) and evaluates the termination checks (:func:`_should_stop`, the
    limits ``lim``); between them it steps: ``mj_step2`` (``constraints`` = 1: only its stages before
    the constraint solver, ``mj_fwdActuation`` and ``mj_fwdAcceleration``, then ``qacc = qacc_smooth``,
    ``mj_sensorAcc`` and ``mj_checkAcc``), ``mj_fullM`` (dense solve only), :func:`post_kernel`,
    ``mj_integratePos``, then ``mj_step1`` and :func:`pre_kernel` of the next step. It returns, with
    ``out = (i, k, what)``, when the run is done (``RUN_DONE``), a check fired at sample ``k - 1``
    (``RUN_CHECK``: the caller words the reason, and calls again with ``resume=True`` if it
    disagrees), :func:`post_kernel` failed at step ``i`` (``RUN_POST_FAILED``), or the next logged
    instant is at or past ``i_stop`` (``RUN_CHUNK``, that sample not yet logged: the caller's
    chance to report progress and take Ctrl-C).
    """
    m = eng[E_MODEL]
    d = eng[E_DATA]
    mfull = arrays[A_MFULL]
    qpos = arrays[A_QPOS]
    qvel = arrays[A_QVEL]
    nv = qvel.shape[0]
    h = fc[P_DT]
    mass = lim[L_MASS]
    p_mfull = mfull.ctypes.data
    p_qpos = qpos.ctypes.data
    p_qvel = qvel.ctypes.data
    W = post_workspace(nv, arrays[A_SOIL_ACT].shape[0], 2 * arrays[A_SERVO_ACT].shape[0])
    sparse = fc[P_SOLVE] > 0.5  # the sparse solve reads MuJoCo's sparse M: no mj_fullM
    own = fc[P_CONSTRAINTS] > 0.5  # the correction solves the closures: no mj_fwdConstraint, no mj_Euler
    qacc = arrays[A_QACC]
    qacc_s = arrays[A_QACC_SMOOTH]
    first = True
    while True:
        if i % log_every == 0 and not (first and resume):
            if (not first) and i >= i_stop:
                out[0] = i
                out[1] = k
                out[2] = RUN_CHUNK
                return
            _record(k, arrays, rec, eng, mass)
            k += 1
            if _should_stop(k - 1, arrays, rec, eng, lim):
                out[0] = i
                out[1] = k
                out[2] = RUN_CHECK
                return
        first = False
        if i == n_steps:
            out[0] = i
            out[1] = k
            out[2] = RUN_DONE
            return
        if own:  # mj_step2 up to the constraint solver (:func:`post_kernel` takes it from there)
            _call_md(eng[E_FWDACTUATION], m, d)
            _call_md(eng[E_FWDACCELERATION], m, d)
            for a in range(nv):
                qacc[a] = qacc_s[a]
            _call_md(eng[E_SENSORACC], m, d)
            _call_md(eng[E_CHECKACC], m, d)
        else:
            _call_md(eng[E_STEP2], m, d)
        if not sparse:
            _call_mdp(eng[E_FULLM], m, d, p_mfull)
        nefc = _load_i32(d + eng[E_OFF_NEFC])
        efc_J = _carray(_f64_ptr(_load_ptr(d + eng[E_OFF_EFC_J])), nefc * nv)
        efc_D = _carray(_f64_ptr(_load_ptr(d + eng[E_OFF_EFC_D])), nefc)
        efc_aref = _carray(_f64_ptr(_load_ptr(d + eng[E_OFF_EFC_AREF])), nefc)
        if not _post_core(fc, arrays, efc_J, efc_D, efc_aref, nefc, W):
            out[0] = i
            out[1] = k
            out[2] = RUN_POST_FAILED
            return
        _call_mppd(eng[E_INTPOS], m, p_qpos, p_qvel, h)
        _call_md(eng[E_STEP1], m, d)
        pre_kernel(i + 1, fc, arrays_pre)
        i += 1


#: the period summary :func:`run_period` writes (``summary``), by these positions: the trunk's x at
#: the period's start and end [m], the joint work ``dt * sum |tau qd|`` [J], the peak soil normal
#: force of each foot (4) [N] and the peak ``|tau|`` of each joint (8) [N m]
S_X_START, S_X_END, S_ENERGY, S_PEAK_NORMAL, S_PEAK_TORQUE = 0, 1, 2, 3, 7
N_SUMMARY = 15


@kernel
def _pairwise_block(a, lo, n):
    """``a[lo:lo + n].sum()`` for ``n <= 128``: numpy's pairwise-summation leaf (8 accumulators)."""
    if n < 8:
        res = -0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r = np.empty(8)
    for j in range(8):
        r[j] = a[lo + j]
    i = 8
    while i < n - (n % 8):
        for j in range(8):
            r[j] += a[lo + i + j]
        i += 8
    res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@kernel
def _pairwise_sum(a, lo, n):
    """``a[lo:lo + n].sum()`` with numpy's pairwise summation (the same blocks, the same rounding).

    numpy halves a run longer than 128 (at a multiple of 8) and adds the halves' sums; this walks
    that tree with an explicit stack (a recursive kernel does not survive numba's on-disk cache).
    """
    if n <= 128:
        return _pairwise_block(a, lo, n)
    f_lo = np.empty(64, dtype=np.int64)
    f_n = np.empty(64, dtype=np.int64)
    f_phase = np.empty(64, dtype=np.int64)
    vals = np.empty(64)
    sp = 1
    vsp = 0
    f_lo[0] = lo
    f_n[0] = n
    f_phase[0] = 0
    while sp > 0:
        t = sp - 1
        m = f_n[t]
        if m <= 128:
            vals[vsp] = _pairwise_block(a, f_lo[t], m)
            vsp += 1
            sp -= 1
            continue
        n2 = m // 2
        n2 -= n2 % 8
        if f_phase[t] == 0:  # the left half first
            f_phase[t] = 1
            f_lo[sp] = f_lo[t]
            f_n[sp] = n2
            f_phase[sp] = 0
            sp += 1
        elif f_phase[t] == 1:  # then the right half
            f_phase[t] = 2
            f_lo[sp] = f_lo[t] + n2
            f_n[sp] = m - n2
            f_phase[sp] = 0
            sp += 1
        else:  # both done: their sum
            vals[vsp - 2] = vals[vsp - 2] + vals[vsp - 1]
            vsp -= 1
            sp -= 1
    return vals[0]


@kernel
def _period_summary(k, dt, rec, summary):
    """The reductions ``Stepper.step`` made with numpy over samples ``1 .. k - 1``, the same arithmetic."""
    tau = rec[R_TAU]
    qd = rec[R_QD]
    force = rec[R_FORCE]
    nj = tau.shape[1]
    nf = force.shape[1]
    ns = k - 1
    power = np.empty(max(ns, 0) * nj)
    for s in range(ns):
        for j in range(nj):
            power[s * nj + j] = abs(tau[1 + s, j] * qd[1 + s, j])
    summary[S_ENERGY] = (0.0 + _pairwise_sum(power, 0, power.shape[0])) * dt
    for f in range(nf):  # the maximum as numpy takes it (a NaN sticks)
        m = 0.0
        if ns > 0:
            m = force[1, f, 2]
            for s in range(2, k):
                v = force[s, f, 2]
                if v > m or v != v:
                    m = v
        summary[S_PEAK_NORMAL + f] = m
    for j in range(nj):
        m = 0.0
        if ns > 0:
            m = abs(tau[1, j])
            for s in range(2, k):
                v = abs(tau[s, j])
                if v > m or v != v:
                    m = v
        summary[S_PEAK_TORQUE + j] = m


@kernel
def run_period(start, q_set, i, k, n, resume, fc, arrays, arrays_pre, eng, rec, lim, out, summary):
    """One control period of ``Stepper.step`` in one call: the setpoint change, :func:`run_fused`, the summary.

    ``start`` (a fresh period, ``i = k = 0``): the integral of the last :func:`pre_kernel` call is
    undone (it ran at the previous period's end with the old setpoint ``q_ref``), ``q_set`` (8,)
    [rad] becomes the setpoint of every row of ``q_ref``, :func:`pre_kernel` remakes step 0's
    inputs and ``summary[S_X_START]`` takes the trunk's x. Then :func:`run_fused` over the period's
    ``n`` steps from step ``i``, sample ``k`` (``resume``: after a check the caller overruled), and
    ``summary`` (:data:`N_SUMMARY`) gets the period's reductions over the samples logged so far
    (``out = (i, k, what)`` as :func:`run_fused`'s).
    """
    qpos = arrays[A_QPOS]
    if start:
        integ = arrays[A_INTEG]
        qref = arrays[A_Q_REF]
        active_qpos = arrays[A_ACTIVE_QPOS]
        dt = fc[P_DT]
        for L in range(active_qpos.shape[0]):
            for j in range(2):
                c = 2 * L + j
                integ[c] -= (qref[0, c] - qpos[active_qpos[L, j]]) * dt
        for r in range(qref.shape[0]):
            for c in range(qref.shape[1]):
                qref[r, c] = q_set[c]
        pre_kernel(0, fc, arrays_pre)
        summary[S_X_START] = qpos[0]
    run_fused(i, k, n + 1, n, 1, resume, fc, arrays, arrays_pre, eng, rec, lim, out)
    summary[S_X_END] = qpos[0]
    _period_summary(out[1], fc[P_DT], rec, summary)


#: every compiled function of this module (the reference twins replace each of them)
_KERNELS: tuple[str, ...] = (
    "_grid_index",
    "height_normal",
    "soil_at",
    "contact_frame",
    "soil_row",
    "terrain_frames",
    "_mu",
    "_spring",
    "_damping",
    "_terrain_on",
    "_foot_delta",
    "_foot_soil",
    "_to_local",
    "_rows_to_local",
    "_to_world",
    "_pre_feet_terrain",
    "pre_kernel",
    "_chol_rows_inplace",
    "_gauss_solve",
    "_env_factor",
    "_env_pivot",
    "_env_forward",
    "_env_backward",
    "_closure_force",
    "_post_core",
    "post_workspace",
    "post_kernel",
)

StepKernel = Callable[..., Any]


@functools.cache
def step_kernels(backend: str = "compiled") -> tuple[StepKernel, StepKernel]:
    """The per-step kernels ``(pre, post)`` of ``backend``.

    ``"compiled"``: the numba kernels (compiled on first use, cached on disk).
    ``"reference"``: the same functions run by the interpreter, calling each other and the
    soil law's plain-Python original (:func:`aquarom.quadruped.soil.contact_force_py`):
    no compiled code in the loop besides MuJoCo itself.
    """
    if backend == "compiled":
        return pre_kernel, post_kernel
    if backend != "reference":
        raise ValueError(f"unknown kernel backend {backend!r}")
    namespace: dict[str, Any] = dict(globals())
    namespace["_ck"] = contact_force_py
    for name in _KERNELS:
        code = globals()[name].py_func.__code__
        namespace[name] = types.FunctionType(code, namespace, name)
    return namespace["pre_kernel"], namespace["post_kernel"]
