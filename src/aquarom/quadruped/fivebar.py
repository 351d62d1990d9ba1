"""Planar five-bar (2-DOF 5R) leg: geometry, inverse and forward kinematics,
Jacobian, singularities, workspace and static joint torques.

Paper: Pérez Bayas et al., "Method to Develop Legs for Underwater Robots"
(``shared/papers/underwater-quadruped-5r-legs.txt``), section 2.

The mechanism (derived here; the printed eqs. 1-6 contain typos, see
:func:`paper_printed_ik` and the reproduction notes)::

            A1 = (-L_B/2, 0)   O    A2 = (+L_B/2, 0)        y
             o-----------------+-----------------o           ^
              \\ q1 (crank L1)         (crank L1) / q2        |
               o B1                           B2 o           +--> x
                 \\ (coupler L2)   (coupler L2) /
                   ---------------o E ----------
                                 \\
                                  \\  foot extension L3 (rigid with coupler 1)
                                   o P (foot)

Leg frame: origin O at the middle of the base link A1-A2, x along the base
from A1 to A2, y up (the foot hangs at y < 0). Joint angle q_i is the angle of
crank i from the +x axis, counter-clockwise positive, in rad (q = 0: crank
pointing along +x). Both cranks have length L1 ("four links L_i = 150 mm, i = 1, 2":
two cranks L1 and two couplers L2), the couplers meet at the distal joint E,
and the foot P lies on coupler ``foot_link`` produced beyond E by L3, optionally
bent by ``foot_angle``:  P = E + L3 R(foot_angle) (E - B_k)/L2.

Assembly: ``knees`` selects the working mode of the two serial chains ("in":
both knees bend towards the middle of the leg, the mode the paper's eqs. 3-6
encode once their typos are fixed; "out": the mirror mode), ``assembly`` the
side of the line B1-B2 on which E lies ("down": below it, the leg's working
side).

Singularities. Writing r_i = E - B_i and n_i = (-sin q_i, cos q_i), the loop
closure gives  [r1^T; r2^T] dE = diag(L1 r1.n1, L1 r2.n2) dq.

* serial (type I, workspace boundary): r_i . n_i = 0, crank i and coupler i
  aligned (chain fully stretched or folded), or the foot map dP/dq loses rank;
* parallel (type II, the foot loses stiffness): r1 x r2 = 0, the couplers
  aligned: E can move with the actuators locked.

All lengths in m, angles in rad, forces in N, torques in N m.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..contract import check_number
from ..errors import ParameterError, WorkspaceError
from ..params import Params, PresetRegistry, param

__all__ = [
    "LegGeometry",
    "LEG_PRESETS",
    "PAPER_LEG",
    "LegPose",
    "Singularity",
    "Workspace",
    "forward_kinematics",
    "inverse_kinematics",
    "leg_pose",
    "jacobian",
    "singularity",
    "joint_torques",
    "foot_force_from_torques",
    "reachable",
    "nearest_reachable",
    "workspace",
    "home_pose",
    "paper_printed_ik",
    "to_paper_angles",
    "from_paper_angles",
    "DEFAULT_SINGULAR_TOL",
]

#: default tolerance on the normalised singularity measures (sines of the
#: crank/coupler and coupler/coupler angles): 1e-3 is 0.057 deg.
DEFAULT_SINGULAR_TOL = 1e-3


@dataclass(frozen=True)
class LegGeometry(Params):
    """Geometry of the planar 5R leg (lengths in m, angles in rad).

    See the module docstring for the frame and angle conventions.
    """

    base_length: float = param(0.38, unit="m", gt=0, doc="L_B: distance between the two active joints A1, A2")
    crank_length: float = param(0.15, unit="m", gt=0, doc="L1: length of each crank (proximal link) A_i-B_i")
    coupler_length: float = param(0.15, unit="m", gt=0, doc="L2: length of each coupler (distal link) B_i-E")
    foot_length: float = param(0.30, unit="m", ge=0, doc="L3: extension of coupler `foot_link` beyond E to the foot P")
    foot_angle: float = param(
        0.0,
        unit="rad",
        ge=-math.pi,
        le=math.pi,
        doc="bend of the foot extension relative to its coupler (0 = straight)",
    )
    foot_link: int = param(
        1, unit="-", ge=1, le=2, integer=True, doc="which coupler carries the foot extension (1 or 2)"
    )
    knees: str = param(
        "in", choices=("in", "out"), doc="working mode: both knees towards the leg's middle ('in') or away ('out')"
    )
    assembly: str = param("down", choices=("down", "up"), doc="assembly mode: E below ('down') or above the line B1-B2")
    foot_radius: float = param(0.031, unit="m", ge=0, doc="radius R of the spherical foot tip (contact model)")

    def __check_init__(self) -> None:
        reach = self.crank_length + self.coupler_length
        if 2 * reach <= self.base_length:
            raise ParameterError(
                f"LegGeometry: the links cannot close: 2 (crank_length + coupler_length) = {2 * reach:g} m "
                f"must exceed base_length = {self.base_length:g} m (each chain reaches at most {reach:g} m "
                f"and the two must meet at E)"
            )

    # -- derived -----------------------------------------------------------------
    @property
    def joints(self) -> np.ndarray:
        """Active joint positions A1, A2, shape (2, 2) [m]."""
        h = 0.5 * self.base_length
        return np.array([[-h, 0.0], [h, 0.0]])

    @property
    def knee_signs(self) -> tuple[int, int]:
        """Sign of cross(B_i - A_i, E - B_i) for chain 1 and chain 2 in the working mode."""
        return (-1, 1) if self.knees == "in" else (1, -1)

    @property
    def assembly_sign(self) -> int:
        """Sign of cross(B2 - B1, E - B1) in the assembly mode (-1: E below B1-B2 when B2 is right of B1)."""
        return -1 if self.assembly == "down" else 1

    @property
    def _foot_map(self) -> tuple[float, float]:
        """(rho, psi): P - B_k = rho R(psi) (E - B_k)."""
        s = self.foot_length / self.coupler_length
        z = 1.0 + s * complex(math.cos(self.foot_angle), math.sin(self.foot_angle))
        return abs(z), math.atan2(z.imag, z.real)


LEG_PRESETS: PresetRegistry[LegGeometry] = PresetRegistry("leg geometry")
PAPER_LEG = LEG_PRESETS.register(
    "paper",
    LegGeometry(),
    source="Pérez Bayas et al., section 2.1: L1 = L2 = 150 mm (four links), L3 = 300 mm, L_B = 380 mm, tip R = 31 mm",
    description=(
        "knees 'in' (the mode of the paper's eqs. 3-6 with their typos fixed); the foot on coupler 1 produced "
        "by L3 (our reading: the paper's design torque is at Q2, and with the foot on coupler 1 the foot load "
        "loads Q2 most); E below B1-B2"
    ),
)
LEG_PRESETS.register(
    "symmetric",
    LegGeometry(foot_length=0.0),
    source="the paper's link lengths with the foot at the distal joint E (L3 unused), a common 5R leg layout",
    description="the textbook symmetric five-bar: foot at E",
)


# -----------------------------------------------------------------------------
# helpers
# -----------------------------------------------------------------------------
def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _rot(v: np.ndarray, ang: float) -> np.ndarray:
    c, s = math.cos(ang), math.sin(ang)
    return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]], axis=-1)


def _as_points(p: Any, name: str = "point") -> np.ndarray:
    arr = np.asarray(p, dtype=float)
    if arr.shape[-1:] != (2,):
        raise ParameterError(f"{name} must have shape (..., 2) (x, y in m), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} contains NaN or inf: {arr.tolist() if arr.size <= 8 else '...'}")
    return arr


def _finite(v: Any, name: str) -> np.ndarray:
    arr = np.asarray(v, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} contains NaN or inf: {arr.tolist() if arr.size <= 8 else '...'} (must be finite)")
    return arr


def _circle_intersection(c1, r1, c2, r2, side):
    """Intersection of circles (c1, r1), (c2, r2) on the side ``side`` (+1/-1) of c1 -> c2.

    Returns (point, ok); where the circles do not meet, ok is False and the point
    is the nearest approach on the c1-c2 line (never NaN).
    """
    d = c2 - c1
    dist = np.linalg.norm(d, axis=-1)
    safe = np.where(dist > 0, dist, 1.0)
    a = (r1**2 - r2**2 + dist**2) / (2 * safe)
    h2 = r1**2 - a**2
    ok = (h2 >= -1e-12 * np.maximum(r1, r2) ** 2) & (dist > 0)  # round-off at tangency
    h = np.sqrt(np.clip(h2, 0.0, None))
    u = d / safe[..., None]
    perp = np.stack([-u[..., 1], u[..., 0]], axis=-1)
    pt = c1 + a[..., None] * u + (side * h)[..., None] * perp
    return pt, ok


# -----------------------------------------------------------------------------
# poses
# -----------------------------------------------------------------------------
@dataclass(frozen=True)
class LegPose:
    """All joint positions of a leg configuration (arrays of shape (..., 2), m).

    Attributes: ``q`` joint angles [rad] (..., 2); ``A1, A2`` active joints;
    ``B1, B2`` knees; ``E`` distal joint; ``P`` foot.
    """

    q: np.ndarray
    A1: np.ndarray
    A2: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    E: np.ndarray
    P: np.ndarray

    def to_dict(self) -> dict:
        """The pose as JSON-ready lists: joint angles ``q`` [rad] and the points ``A1, A2, B1, B2, E, P`` [m]."""
        return {k: np.asarray(getattr(self, k)).tolist() for k in ("q", "A1", "A2", "B1", "B2", "E", "P")}


def _pose_raw(geom: LegGeometry, q: np.ndarray):
    A = geom.joints
    L1, L2 = geom.crank_length, geom.coupler_length
    B1 = A[0] + L1 * np.stack([np.cos(q[..., 0]), np.sin(q[..., 0])], axis=-1)
    B2 = A[1] + L1 * np.stack([np.cos(q[..., 1]), np.sin(q[..., 1])], axis=-1)
    E, ok = _circle_intersection(B1, L2, B2, L2, geom.assembly_sign * np.ones(q.shape[:-1]))
    Bk = B1 if geom.foot_link == 1 else B2
    rho, psi = geom._foot_map
    P = Bk + rho * _rot(E - Bk, psi)
    return B1, B2, E, P, ok


def leg_pose(geom: LegGeometry, q: Any) -> LegPose:
    """Every joint of the leg at joint angles ``q`` (..., 2) [rad] (forward kinematics).

    Raises :class:`WorkspaceError` where the couplers cannot close (|B1 B2| > 2 L2).
    """
    q = _as_points(q, "q")
    B1, B2, E, P, ok = _pose_raw(geom, q)
    if not np.all(ok):
        bad = np.asarray(q)[~ok].reshape(-1, 2)[0]
        gap = float(np.linalg.norm(_pose_raw(geom, bad[None])[1] - _pose_raw(geom, bad[None])[0]))
        raise WorkspaceError(
            f"joint angles q = ({bad[0]:.6g}, {bad[1]:.6g}) rad cannot be assembled: the knees are "
            f"{gap:.4g} m apart, more than the two couplers' 2 L2 = {2 * geom.coupler_length:.4g} m",
            point=bad.tolist(),
        )
    A = geom.joints
    shape = q.shape
    return LegPose(
        q=q, A1=np.broadcast_to(A[0], shape).copy(), A2=np.broadcast_to(A[1], shape).copy(), B1=B1, B2=B2, E=E, P=P
    )


def forward_kinematics(geom: LegGeometry, q: Any) -> np.ndarray:
    """Foot position P (..., 2) [m] at joint angles ``q`` (..., 2) [rad]."""
    return leg_pose(geom, q).P


# -----------------------------------------------------------------------------
# inverse kinematics
# -----------------------------------------------------------------------------
def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def _ik_raw(geom: LegGeometry, p: np.ndarray):
    """IK without checks: (q, ok, pose parts). ``ok`` False where unreachable in this mode."""
    A = geom.joints
    L1, L2 = geom.crank_length, geom.coupler_length
    k = geom.foot_link - 1
    j = 1 - k
    sk = geom.knee_signs[k]
    sj = geom.knee_signs[j]
    rho, psi = geom._foot_map
    Ak, Aj = A[k], A[j]
    n = p.shape[:-1]
    # knee of the foot chain: |B_k - A_k| = L1, |P - B_k| = rho L2, elbow sign s_k
    best_B = np.zeros(p.shape)
    ok_k = np.zeros(n, dtype=bool)
    for side in (1.0, -1.0):
        B, ok = _circle_intersection(Ak, L1, p, rho * L2, side * np.ones(n))
        E = B + _rot(p - B, -psi) / rho
        sgn = np.sign(_cross(B - Ak, E - B))
        take = ok & (sgn == sk) & ~ok_k
        best_B = np.where(take[..., None], B, best_B)
        ok_k |= take
    Bk = best_B
    E = Bk + _rot(p - Bk, -psi) / rho
    qk = np.arctan2(Bk[..., 1] - Ak[1], Bk[..., 0] - Ak[0])
    # the other chain: two-link IK to E with elbow sign s_j (m = -s_j)
    d = E - Aj
    dist = np.linalg.norm(d, axis=-1)
    safe = np.where(dist > 0, dist, 1.0)
    cosa = (L1**2 + dist**2 - L2**2) / (2 * L1 * safe)
    ok_j = (np.abs(cosa) <= 1.0) & (dist > 0)
    alpha = np.arccos(np.clip(cosa, -1.0, 1.0))
    beta = np.arctan2(d[..., 1], d[..., 0])
    qj = beta - sj * alpha
    q = np.empty(p.shape)
    q[..., k] = qk
    q[..., j] = qj
    q = _wrap(q)
    # the assembly mode must match, else the pose exists only in the other mode
    B1, B2, E2, P2, ok_c = _pose_raw(geom, q)
    ok_a = ok_c & (np.linalg.norm(P2 - p, axis=-1) <= 1e-9 * max(1.0, float(np.max(np.abs(p), initial=1.0))) + 1e-12)
    return q, ok_k & ok_j & ok_a


@dataclass(frozen=True)
class Singularity:
    """Singularity measures of a configuration (arrays of shape (...)).

    Attributes
    ----------
    serial_1, serial_2:
        sin of the angle between crank i and coupler i (0: chain i stretched
        or folded, a serial / type I singularity on the workspace boundary) [-].
    parallel:
        sin of the angle between the two couplers (0: parallel / type II
        singularity, the foot loses stiffness) [-].
    foot:
        det(dP/dq) / (L1 rho)^2, the normalised determinant of the foot Jacobian [-]
        (rho = |1 + (L3/L2) exp(i foot_angle)|);
        0 where the foot loses a direction of motion.
    kind:
        "none", "serial" or "parallel" (the worst one within ``tol``); parallel wins.
    """

    serial_1: np.ndarray
    serial_2: np.ndarray
    parallel: np.ndarray
    foot: np.ndarray
    kind: np.ndarray

    def margin(self) -> np.ndarray:
        """The smallest of the absolute measures [-]."""
        return np.minimum.reduce(
            [np.abs(self.serial_1), np.abs(self.serial_2), np.abs(self.parallel), np.abs(self.foot)]
        )


def _singularity_raw(geom: LegGeometry, q: np.ndarray):
    A = geom.joints
    L1, L2 = geom.crank_length, geom.coupler_length
    B1, B2, E, P, ok = _pose_raw(geom, q)
    u1 = (B1 - A[0]) / L1
    u2 = (B2 - A[1]) / L1
    r1 = (E - B1) / L2
    r2 = (E - B2) / L2
    s1 = _cross(u1, r1)
    s2 = _cross(u2, r2)
    par = _cross(r1, r2)
    J = _jacobian_raw(geom, q, B1, B2, E)
    scale = L1 * geom._foot_map[0]
    foot = np.linalg.det(J) / scale**2 if J.size else np.zeros(q.shape[:-1])
    return s1, s2, par, foot, ok


def singularity(geom: LegGeometry, q: Any, *, tol: float = DEFAULT_SINGULAR_TOL) -> Singularity:
    """Singularity measures and classification at joint angles ``q`` (..., 2) [rad].

    Parameters
    ----------
    geom:
        The leg geometry.
    q:
        Crank angles (..., 2) [rad].
    tol:
        Least singularity measure counted as regular [-] (the measures are sines and a
        normalised determinant, see :class:`Singularity`).
    """
    tol = check_number("tol", tol, ge=0)
    q = _as_points(q, "q")
    leg_pose(geom, q)  # raises if it cannot be assembled
    s1, s2, par, foot, _ = _singularity_raw(geom, q)
    kind = np.where(
        np.abs(par) < tol,
        "parallel",
        np.where((np.abs(s1) < tol) | (np.abs(s2) < tol) | (np.abs(foot) < tol), "serial", "none"),
    )
    return Singularity(s1, s2, par, foot, kind)


def _jacobian_raw(geom, q, B1, B2, E):
    L1 = geom.crank_length
    n1 = np.stack([-np.sin(q[..., 0]), np.cos(q[..., 0])], axis=-1)
    n2 = np.stack([-np.sin(q[..., 1]), np.cos(q[..., 1])], axis=-1)
    r1 = E - B1
    r2 = E - B2
    # [r1^T; r2^T] dE = diag(L1 r1.n1, L1 r2.n2) dq
    b1 = L1 * np.sum(r1 * n1, axis=-1)
    b2 = L1 * np.sum(r2 * n2, axis=-1)
    det = _cross(r1, r2)
    safe = np.where(det != 0, det, np.inf)
    # inverse of M = 1/det [[r2y, -r1y], [-r2x, r1x]]
    Minv = (
        np.stack([np.stack([r2[..., 1], -r1[..., 1]], axis=-1), np.stack([-r2[..., 0], r1[..., 0]], axis=-1)], axis=-2)
        / safe[..., None, None]
    )
    JE = Minv * np.stack([b1, b2], axis=-1)[..., None, :]
    rho, psi = geom._foot_map
    c, s = math.cos(psi), math.sin(psi)
    R = np.array([[c, -s], [s, c]])
    # P = B_k + rho R (E - B_k):  dP = rho R dE + (I - rho R) dB_k
    k = geom.foot_link - 1
    nk = n1 if k == 0 else n2
    J = rho * np.einsum("ij,...jk->...ik", R, JE)
    dBk = L1 * nk  # column k only
    corr = dBk - rho * np.einsum("ij,...j->...i", R, dBk)
    J[..., :, k] = J[..., :, k] + corr
    return J


def jacobian(geom: LegGeometry, q: Any) -> np.ndarray:
    """Foot Jacobian dP/dq, shape (..., 2, 2) [m/rad] (rows x, y; columns q1, q2).

    At a parallel singularity the entries are infinite in the direction the foot
    can move with the actuators locked (use :func:`singularity` first).
    """
    q = _as_points(q, "q")
    pose = leg_pose(geom, q)
    return _jacobian_raw(geom, q, pose.B1, pose.B2, pose.E)


def reachable(geom: LegGeometry, p: Any, *, tol: float = DEFAULT_SINGULAR_TOL) -> np.ndarray:
    """Boolean mask (...): foot targets ``p`` (..., 2) [m] reachable in the leg's
    working and assembly mode, with every singularity measure above ``tol``.

    Parameters
    ----------
    geom:
        The leg geometry.
    p:
        Foot targets (..., 2) [m], leg plane.
    tol:
        Least singularity measure counted as regular [-] (the measures are sines and a
        normalised determinant, see :class:`Singularity`).
    """
    tol = check_number("tol", tol, ge=0)
    p = _as_points(p, "p")
    q, ok = _ik_raw(geom, p)
    s1, s2, par, foot, okc = _singularity_raw(geom, q)
    return ok & okc & (np.abs(s1) >= tol) & (np.abs(s2) >= tol) & (np.abs(par) >= tol) & (np.abs(foot) >= tol)


def inverse_kinematics(geom: LegGeometry, p: Any, *, tol: float = DEFAULT_SINGULAR_TOL) -> np.ndarray:
    """Joint angles q (..., 2) [rad] that put the foot at ``p`` (..., 2) [m].

    Raises :class:`~aquarom.errors.WorkspaceError` naming the first target that is
    outside the workspace of the leg's working/assembly mode, or within ``tol`` [-] (on the
    normalised singularity measures, sines of angles) of a singularity, and the nearest reachable,
    non-singular point. Never
    returns NaN.
    """
    tol = check_number("tol", tol, ge=0)
    p = _as_points(p, "p")
    q, ok = _ik_raw(geom, p)
    s1, s2, par, foot, okc = _singularity_raw(geom, q)
    good = ok & okc
    sing = good & ((np.abs(s1) < tol) | (np.abs(s2) < tol) | (np.abs(par) < tol) | (np.abs(foot) < tol))
    bad = ~good | sing
    if np.any(bad):
        flat = p.reshape(-1, 2)
        idx = int(np.nonzero(bad.reshape(-1))[0][0])
        target = flat[idx]
        near = nearest_reachable(geom, target, tol=tol)
        if good.reshape(-1)[idx]:
            which = "parallel" if abs(par.reshape(-1)[idx]) < tol else "serial"
            why = f"is on a {which} singularity (measure below tol = {tol:g})"
        else:
            why = f"is outside the workspace of the leg ({geom.knees!r} knees, {geom.assembly!r} assembly)"
        where = f" (target {idx} of {flat.shape[0]})" if flat.shape[0] > 1 else ""
        raise WorkspaceError(
            f"foot target ({target[0]:.6g}, {target[1]:.6g}) m{where} {why}; "
            f"nearest reachable point: ({near[0]:.6g}, {near[1]:.6g}) m, "
            f"{float(np.linalg.norm(near - target)):.4g} m away",
            point=target.tolist(),
            nearest=near.tolist(),
        )
    return q


# -----------------------------------------------------------------------------
# statics
# -----------------------------------------------------------------------------
def joint_torques(geom: LegGeometry, q: Any, force: Any) -> np.ndarray:
    """Actuator torques tau = J^T F [N m], shape (..., 2).

    ``force`` (..., 2) [N] is the force the foot applies to its surroundings (a
    foot pressing a load W onto the seabed applies F = (0, -W); the ground
    reaction on the foot is -F). tau is what the two actuators must deliver to
    hold it statically (principle of virtual work: tau . dq = F . dP).
    """
    F = _as_points(force, "force")
    J = jacobian(geom, q)
    return np.einsum("...ji,...j->...i", J, F)


def foot_force_from_torques(geom: LegGeometry, q: Any, tau: Any) -> np.ndarray:
    """Foot force F (..., 2) [N] produced by actuator torques ``tau`` (..., 2) [N m]: F = J^-T tau."""
    tau = _as_points(tau, "tau")
    J = jacobian(geom, q)
    return np.linalg.solve(np.swapaxes(J, -1, -2), tau[..., None])[..., 0]


# -----------------------------------------------------------------------------
# workspace
# -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Workspace:
    """Sampled workspace of a leg.

    Attributes
    ----------
    q1, q2: joint-angle grid axes [rad], shapes (n1,), (n2,).
    P: foot positions on the grid, (n1, n2, 2) [m] (zeros where ``valid`` is False).
    valid: (n1, n2) the configuration assembles in the leg's working and assembly mode.
    margin: (n1, n2) smallest singularity measure (0 on singular curves) [-].
    serial_points, parallel_points: foot positions on the serial and parallel
        singular curves of this working mode, (m, 2) [m]: sign changes of the
        measures between grid neighbours (linearly interpolated in q), and, for
        the parallel curve, the valid nodes next to the assembly limit; mapped
        through the forward kinematics.
    """

    geom: LegGeometry
    q1: np.ndarray
    q2: np.ndarray
    P: np.ndarray
    valid: np.ndarray
    margin: np.ndarray
    serial_points: np.ndarray
    parallel_points: np.ndarray

    @property
    def points(self) -> np.ndarray:
        """Reachable foot positions (m, 2) [m]."""
        return self.P[self.valid]

    def bounds(self) -> dict:
        """Bounding box of the reachable foot positions [m]."""
        pts = self.points
        return {
            "x_min": float(pts[:, 0].min()),
            "x_max": float(pts[:, 0].max()),
            "y_min": float(pts[:, 1].min()),
            "y_max": float(pts[:, 1].max()),
        }

    def area(self) -> float:
        """Area of the reachable foot region [m^2], from the Jacobian over valid grid cells."""
        J = jacobian(self.geom, np.stack(np.meshgrid(self.q1, self.q2, indexing="ij"), axis=-1)[self.valid])
        dq = (self.q1[1] - self.q1[0]) * (self.q2[1] - self.q2[0])
        return float(np.sum(np.abs(np.linalg.det(J))) * dq)

    def to_dict(self) -> dict:
        """A summary: the reachable region's bounds [m] and how many grid points are reachable."""
        return {"bounds": self.bounds(), "n_valid": int(self.valid.sum()), "n_grid": int(self.valid.size)}


def _edge_pairs(f: np.ndarray, qg: np.ndarray, ma: np.ndarray, mb: np.ndarray, sign_change: bool):
    """Points between grid neighbours (a, b) with masks ma at a and mb at b.

    With ``sign_change``, where f changes sign (linear interpolation in q);
    otherwise the q of node a (the valid side of an edge).
    """
    out = []
    for axis in (0, 1):
        sl_a = [slice(None)] * 2
        sl_b = [slice(None)] * 2
        sl_a[axis] = slice(0, -1)
        sl_b[axis] = slice(1, None)
        for A_, B_ in ((tuple(sl_a), tuple(sl_b)), (tuple(sl_b), tuple(sl_a))):
            m = ma[A_] & mb[B_]
            qa, qb = qg[A_][m], qg[B_][m]
            if sign_change:
                fa, fb = f[A_][m], f[B_][m]
                c = np.sign(fa) != np.sign(fb)
                t = (fa[c] / (fa[c] - fb[c]))[:, None]
                out.append(qa[c] + t * (qb[c] - qa[c]))
            else:
                out.append(qa)
    return np.concatenate(out) if out else np.zeros((0, 2))


@functools.lru_cache(maxsize=16)
def _workspace_cached(geom: LegGeometry, n: int) -> Workspace:
    q1 = np.linspace(-np.pi, np.pi, n)
    q2 = np.linspace(-np.pi, np.pi, n)
    qg = np.stack(np.meshgrid(q1, q2, indexing="ij"), axis=-1)
    B1, B2, E, P, ok = _pose_raw(geom, qg)
    k1, k2 = geom.knee_signs
    s1n, s2n, par, foot, _ = _singularity_raw(geom, qg)
    assembled = ok
    valid = assembled & (np.sign(s1n) == k1) & (np.sign(s2n) == k2)
    margin = np.minimum.reduce([np.abs(s1n), np.abs(s2n), np.abs(par), np.abs(foot)])
    # serial curves: a chain's elbow measure changes sign between a valid node and an assembled node of
    # another working mode (the boundary of this mode), or the foot determinant changes sign inside
    other = assembled & ~valid
    ser = np.concatenate(
        [
            _edge_pairs(s1n, qg, valid, other, True),
            _edge_pairs(s2n, qg, valid, other, True),
            _edge_pairs(foot, qg, valid, valid, True),
        ]
    )
    # parallel curve: the couplers align where the assembly limit |B1B2| = 2 L2 is reached, the edge between
    # valid and non-assembled nodes; or the coupler measure changes sign between valid nodes
    par_q = np.concatenate([_edge_pairs(par, qg, valid, ~assembled, False), _edge_pairs(par, qg, valid, valid, True)])

    def to_p(qs):
        if qs.size == 0:
            return np.zeros((0, 2))
        _, _, _, Pq, okq = _pose_raw(geom, qs)
        return Pq[okq]

    P = np.where(valid[..., None], P, 0.0)
    return Workspace(geom, q1, q2, P, valid, np.where(valid, margin, 0.0), to_p(ser), to_p(par_q))


def workspace(geom: LegGeometry, n: int = 241) -> Workspace:
    """Sample the workspace on an n x n grid of joint angles over [-pi, pi]^2 (cached)."""
    if not isinstance(n, (int, np.integer)) or n < 11:
        raise ParameterError(f"workspace grid size n = {n!r} must be an integer >= 11")
    return _workspace_cached(geom, int(n))


def nearest_reachable(geom: LegGeometry, p: Any, *, tol: float = DEFAULT_SINGULAR_TOL, n: int = 241) -> np.ndarray:
    """The reachable foot point (2,) [m] nearest to ``p`` (2,), with every singularity
    measure at least ``2 tol`` (so it passes :func:`inverse_kinematics`).

    Parameters
    ----------
    geom:
        The leg geometry.
    p:
        The target (2,) [m], leg plane.
    tol:
        Least singularity measure counted as regular [-] (the measures are sines and a
        normalised determinant, see :class:`Singularity`).
    n:
        Size of the workspace's n x n grid of joint angles searched [-] (:func:`workspace`).
    """
    tol = check_number("tol", tol, ge=0)
    p = _as_points(p, "p").reshape(2)
    if bool(reachable(geom, p, tol=tol)):
        return p.copy()
    ws = workspace(geom, n)
    keep = ws.valid & (ws.margin >= 4 * tol)
    pts = ws.P[keep]
    qs = np.stack(np.meshgrid(ws.q1, ws.q2, indexing="ij"), axis=-1)[keep]
    if pts.shape[0] == 0:  # pragma: no cover - degenerate geometry
        raise WorkspaceError(f"the leg has no non-singular workspace at tol = {tol:g}", point=p.tolist())
    d = np.linalg.norm(pts - p, axis=-1)
    best = pts[int(np.argmin(d))]
    best_d = float(d.min())
    step = float(ws.q1[1] - ws.q1[0])
    k1, k2 = geom.knee_signs
    # local refinement in joint space around the nearest grid nodes: shrinking windows of samples,
    # keeping only poses of this working mode with every singularity measure >= 2 tol
    for i in np.argsort(d)[:6]:
        qc, half = qs[i].copy(), 2.0 * step
        for _ in range(6):
            g = np.linspace(-half, half, 25)
            cand = qc + np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
            s1, s2, par, foot, ok = _singularity_raw(geom, cand)
            P = _pose_raw(geom, cand)[3]
            good = ok & (np.sign(s1) == k1) & (np.sign(s2) == k2)
            good &= np.minimum.reduce([np.abs(s1), np.abs(s2), np.abs(par), np.abs(foot)]) >= 2 * tol
            if not np.any(good):
                break
            dd = np.linalg.norm(P - p, axis=-1)
            dd[~good] = np.inf
            j = int(np.argmin(dd))
            qc = cand[j]
            if dd[j] < best_d:
                best, best_d = P[j], float(dd[j])
            half *= 0.3
    return np.asarray(best, dtype=float)


def home_pose(geom: LegGeometry, n: int = 721) -> np.ndarray:
    """A reference stance foot position (2,) [m] (our choice; the paper gives none).

    Among the symmetric poses (E on the leg's symmetry line x = 0) with both
    knees at or below the base line (cranks hanging, B_iy <= 0), the one whose
    foot Jacobian has the largest smallest singular value (best conditioned).
    Used as the origin of gait trajectories given as offsets ("about home").
    """
    return _home_pose_cached(geom, int(n)).copy()


@functools.lru_cache(maxsize=32)
def _home_pose_cached(geom: LegGeometry, n: int) -> np.ndarray:
    A = geom.joints
    L1, L2 = geom.crank_length, geom.coupler_length
    h = 0.5 * geom.base_length
    ymax = math.sqrt(max((L1 + L2) ** 2 - h**2, 0.0))
    ys = -np.linspace(0.0, ymax, n)[1:-1]
    e = np.stack([np.zeros_like(ys), ys], axis=-1)
    qs = []
    okc = np.ones(ys.size, dtype=bool)
    for i in range(2):
        d = e - A[i]
        dist = np.linalg.norm(d, axis=-1)
        c = (L1**2 + dist**2 - L2**2) / (2 * L1 * dist)
        okc &= np.abs(c) <= 1
        qs.append(np.arctan2(d[:, 1], d[:, 0]) - geom.knee_signs[i] * np.arccos(np.clip(c, -1, 1)))
    q = np.stack(qs, axis=-1)
    B1, B2, E, P, ok = _pose_raw(geom, q)
    ok &= okc & (np.linalg.norm(E - e, axis=-1) <= 1e-9) & (B1[:, 1] <= 1e-12) & (B2[:, 1] <= 1e-12)
    ok &= reachable(geom, P)
    if not np.any(ok):
        raise WorkspaceError("no reachable pose with hanging cranks on the leg's symmetry line")
    J = _jacobian_raw(geom, q[ok], B1[ok], B2[ok], E[ok])
    smin = np.linalg.svd(J, compute_uv=False)[:, -1]
    return P[ok][int(np.argmax(smin))]


# -----------------------------------------------------------------------------
# the paper's printed equations, for comparison
# -----------------------------------------------------------------------------
def paper_printed_ik(x: Any, y: Any, geom: LegGeometry = PAPER_LEG, *, variant: str = "printed") -> dict:
    """The paper's eqs. 1-6, evaluated as printed or with their typos fixed.

    ``variant="printed"``: eq. 1-2 (E = -0.7 P + L3 (0.517, -0.85)), eq. 3 with
    "2 +" in the denominator, eq. 4 with a plain atan, eq. 6 adding 180 (degrees)
    to an angle in rad; L0 = L_B/2 (the paper does not define L0).
    ``variant="corrected"``: eq. 3 with 2 L1 (law of cosines), eq. 4 as atan2,
    180 deg as pi; E is then taken as the foot itself (eqs. 1-2 skipped), so the
    result is the IK of a symmetric five-bar whose foot is at E, in the paper's
    angle convention Q = -q (mod 2 pi).

    Returns a dict of arrays ``E``, ``alpha`` (2,...), ``beta`` (2,...), ``Q`` (..., 2)
    in rad (the printed variant's Q2 keeps the "+180" literally), and ``valid``
    (acos argument within [-1, 1]); values where the acos argument is outside
    [-1, 1] are returned as NaN on purpose: that is what the printed equations give.
    """
    x = _finite(x, "x")
    y = _finite(y, "y")
    L1, L2, L3 = geom.crank_length, geom.coupler_length, geom.foot_length
    L0 = 0.5 * geom.base_length
    if variant == "printed":
        Ex = -0.7 * x + 0.517 * L3
        Ey = -0.7 * y - 0.85 * L3
    elif variant == "corrected":
        Ex, Ey = x, y
    else:
        raise ParameterError(f"variant = {variant!r} must be 'printed' or 'corrected'")
    out: dict[str, Any] = {"E": np.stack([Ex, Ey], axis=-1)}
    alphas, betas, valid = [], [], []
    for sgn in (1.0, -1.0):  # "E_x positive for alpha_1, beta_1 and negative for alpha_2, beta_2"
        ex = sgn * Ex
        d2 = (L0 + ex) ** 2 + Ey**2
        if variant == "printed":
            arg = (L1**2 + d2 - L2**2) / (2 + L1 * np.sqrt(d2))
            beta = np.arctan(Ey / (L0 + ex))
        else:
            arg = (L1**2 + d2 - L2**2) / (2 * L1 * np.sqrt(d2))
            beta = np.arctan2(Ey, L0 + ex)
        ok = np.abs(arg) <= 1
        with np.errstate(invalid="ignore"):
            alpha = np.arccos(arg)
        alphas.append(alpha)
        betas.append(beta)
        valid.append(ok)
    Q1 = -betas[0] - alphas[0]
    Q2 = betas[1] + alphas[1] + (180.0 if variant == "printed" else np.pi)
    out.update(alpha=np.stack(alphas), beta=np.stack(betas), Q=np.stack([Q1, Q2], axis=-1), valid=valid[0] & valid[1])
    return out


def to_paper_angles(q: Any) -> np.ndarray:
    """Our joint angles q (..., 2) [rad] -> the paper's Q1, Q2 (eqs. 5-6, corrected) [rad] in [0, 2 pi).

    The paper's angles are measured clockwise: Q_i = -q_i (mod 2 pi).
    """
    q = _finite(q, "q")
    return np.mod(-q, 2 * np.pi)


def from_paper_angles(Q: Any) -> np.ndarray:
    """The paper's Q1, Q2 [rad] -> our q (..., 2) [rad] in (-pi, pi]."""
    return _wrap(-_finite(Q, "Q"))
