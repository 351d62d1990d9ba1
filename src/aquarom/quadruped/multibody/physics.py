"""The physics handle: the compiled MuJoCo model, its state, and the elements by name.

In the manner of dm_control's ``Physics`` (model + data + named access), kept
apart from the controller (:mod:`.controller`: servo setpoints and gains) and the
loop (:mod:`.sim`: stepping, logging, termination). :class:`Physics` owns the
``MjModel`` built from the parameter objects (:func:`~.mjcf.build_model`), one
``MjData``, the name maps of :class:`~.mjcf.ModelHandle`, and the few
model-level operations the loop and the tests need: placing the robot on the
soil (:meth:`Physics.stand`), the loop-closure gaps, the trunk's tilt, and the
views the compiled kernels work on (:meth:`Physics.kernel_arrays`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..fivebar import leg_pose
from ..soil import SoilParams, static_penetration
from ._mujoco import mujoco_module
from .contact import plane_depth
from .mjcf import ModelHandle, build_model
from .params import RobotParams, ServoParams, StepOptions

__all__ = ["Physics", "initial_state"]


def initial_state(
    handle: ModelHandle, robot: RobotParams, q_active: np.ndarray, soil: SoilParams, *, sink: bool = True
) -> np.ndarray:
    """qpos: the trunk level above the soil with the legs at crank angles ``q_active`` (4, 2) [rad].

    The passive joints follow from the leg's kinematics; the trunk is placed so
    that the lowest foot sits at the static penetration of an equal share of the
    underwater weight (when that is shallower than the plane depth R/2), else
    just touching.
    """
    m = handle.model
    qpos = m.qpos0.copy()
    lowest = np.inf
    for L in range(4):
        pose = leg_pose(robot.leg, q_active[L])
        phi1 = np.arctan2(*(pose.E - pose.B1)[::-1])
        phi2 = np.arctan2(*(pose.E - pose.B2)[::-1])
        qpos[handle.active_qpos[L, 0]] = q_active[L, 0]
        qpos[handle.active_qpos[L, 1]] = q_active[L, 1]
        qpos[handle.passive_qpos[L, 0]] = _near(phi1 - q_active[L, 0], m.qpos0[handle.passive_qpos[L, 0]])
        qpos[handle.passive_qpos[L, 1]] = _near(phi2 - q_active[L, 1], m.qpos0[handle.passive_qpos[L, 1]])
        lowest = min(lowest, robot.hip_z + float(pose.P[1]))  # trunk level: O at hip_z
    delta0 = 0.0
    if sink:
        d = static_penetration(max(robot.underwater_weight(), 0.0) / 4.0, soil)
        if d < plane_depth(robot.leg.foot_radius):
            delta0 = d
    qpos[2] = robot.leg.foot_radius - delta0 - lowest
    qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
    return qpos


def _near(angle: float, ref: float) -> float:
    """``angle`` shifted by whole turns to lie within pi of ``ref``."""
    return angle + 2 * np.pi * np.round((ref - angle) / (2 * np.pi))


class Physics:
    """The compiled model with its state: ``model`` (``MjModel``), ``data`` (``MjData``), ``handle`` (name maps).

    Build one with :meth:`from_params`; elements are found by name through :meth:`id`
    (``physics.id("actuator", "LF_q1_servo")``), :meth:`qpos_adr` and :meth:`dof_adr`.
    """

    def __init__(self, handle: ModelHandle, robot: RobotParams) -> None:
        mujoco = mujoco_module()
        self.mujoco = mujoco
        self.handle = handle
        self.robot = robot
        self.model: Any = handle.model
        self.data: Any = mujoco.MjData(handle.model)
        self.mass = float(self.model.body_subtreemass[0])

    @classmethod
    def from_params(
        cls, robot: RobotParams, servo: ServoParams, options: StepOptions, stance_point: Any, terrain: Any = None
    ) -> Physics:
        """Build the MJCF model of ``robot`` assembled with every foot at the leg-plane point ``stance_point`` [m].

        ``terrain`` (a :class:`~.terrain.Terrain`, default flat) is the ground the model draws.
        Raises :class:`~aquarom.errors.WorkspaceError` if the stance point is outside the leg's workspace.
        """
        if terrain is None or terrain.is_flat:
            return cls(build_model(robot, servo, options, stance_point), robot)
        return cls(build_model(robot, servo, options, stance_point, terrain=terrain), robot)

    # -- names -------------------------------------------------------------------
    def id(self, kind: str, name: str) -> int:
        """Index of the element ``name`` of ``kind`` (``body``, ``joint``, ``actuator``, ``site``, ...)."""
        return self.handle.id(kind, name)

    def qpos_adr(self, joint: str) -> int:
        """qpos address of ``joint``."""
        return self.handle.qpos_adr(joint)

    def dof_adr(self, joint: str) -> int:
        """qvel address of ``joint``."""
        return self.handle.dof_adr(joint)

    @property
    def time(self) -> float:
        """Simulation time of ``data`` [s]."""
        return float(self.data.time)

    # -- state -------------------------------------------------------------------
    def stand(self, q_active: np.ndarray, soil: SoilParams, terrain: Any = None) -> None:
        """Place the robot with crank angles ``q_active`` (4, 2) [rad] on ``soil`` (see :func:`initial_state`).

        On a ``terrain`` (:class:`~.terrain.Terrain`) that is not flat, the trunk is tilted onto
        the surface normal below it and raised or lowered so that the deepest foot (along the local
        normal) sits at the same static penetration as on the flat floor.
        """
        self.data.qpos[:] = initial_state(self.handle, self.robot, q_active, soil)
        self.mujoco.mj_forward(self.model, self.data)
        if terrain is None or terrain.is_flat:
            return
        flat_gap = float(np.min(self.data.actuator_length[self.handle.soil_act[:, 2]]))
        # tilt the trunk's z axis onto the surface normal below the trunk
        _, n = terrain.height_normal(float(self.data.qpos[0]), float(self.data.qpos[1]))
        n = n.ravel()
        s = math.hypot(n[0], n[1])
        if s > 0.0:
            half = 0.5 * math.atan2(s, n[2])
            self.data.qpos[3:7] = (math.cos(half), -math.sin(half) * n[1] / s, math.sin(half) * n[0] / s, 0.0)
        for _ in range(3):  # the lowest foot's normal gap back to its flat value (exact for a plane)
            self.mujoco.mj_forward(self.model, self.data)
            feet = self.data.actuator_length[self.handle.soil_act]
            z, n = terrain.height_normal(feet[:, 0], feet[:, 1])
            gap = (feet[:, 2] - z) * n[:, 2]
            f = int(np.argmin(gap))
            self.data.qpos[2] += (flat_gap - gap[f]) / n[f, 2]
        self.mujoco.mj_forward(self.model, self.data)

    def closure_gaps(self) -> np.ndarray:
        """``(4,)`` distance [m] between the two halves of each leg's closing joint E (after kinematics)."""
        x = self.data.site_xpos
        return np.linalg.norm(x[self.handle.e1_site] - x[self.handle.e2_site], axis=1)

    def trunk_tilt_cos(self) -> float:
        """Cosine of the angle between the trunk's z axis and the world's (1 level, 0 on its side)."""
        q = self.data.qpos
        return float(1.0 - 2.0 * (q[4] ** 2 + q[5] ** 2))

    def trunk_tilt_deg(self) -> float:
        """The trunk's tilt from level [deg]."""
        return math.degrees(math.acos(min(1.0, max(-1.0, self.trunk_tilt_cos()))))

    def kernel_views(self) -> dict[str, np.ndarray]:
        """The engine's part of the kernels' :class:`~._kernels.LoopArrays`, by field name.

        Views into ``data`` (fixed buffers, updated in place by the engine: ``d.M`` the sparse
        inertia the sparse solve reads), the dense-inertia buffer ``mfull`` (the dense solve's),
        the model's index maps and the sparse solve's elimination order ``perm``.
        """
        d, h, m = self.data, self.handle, self.model
        perm = np.concatenate(
            [np.flatnonzero(m.dof_bodyid != h.trunk_body), np.flatnonzero(m.dof_bodyid == h.trunk_body)]
        ).astype(np.int64)
        return {
            "qpos": d.qpos,
            "qvel": d.qvel,
            "act_len": d.actuator_length,
            "act_vel": d.actuator_velocity,
            "act_force": d.actuator_force,
            "ctrl": d.ctrl,
            "xfrc_trunk": d.xfrc_applied[h.trunk_body],
            "xmat_trunk": d.xmat[h.trunk_body],
            "moment": d.actuator_moment,
            "moment_rowadr": d.moment_rowadr,
            "moment_rownnz": d.moment_rownnz,
            "moment_colind": d.moment_colind,
            "mfull": np.zeros((m.nv, m.nv)),
            "soil_act": h.soil_act,
            "servo_act": h.servo_act,
            "active_qpos": h.active_qpos,
            "active_dof": h.active_dof,
            "m_csr": d.M,
            "m_rowadr": m.M_rowadr,
            "m_rownnz": m.M_rownnz,
            "m_colind": m.M_colind,
            # the sparse solve's elimination order: every other body's dofs first, the trunk's last
            "perm": perm,
            "m_map": m_csr_map(m.M_rowadr, m.M_rownnz, m.M_colind, perm),
            "qfrc_constraint": d.qfrc_constraint,
            "qacc_smooth": d.qacc_smooth,
            "qacc": d.qacc,
        }

    def step2(self, constraints: float) -> None:
        """``mj_step2`` as the loop's correction expects it.

        constraints: ``KernelParams.constraints`` [-], 1 "correction" or 0 "engine".

        0 ("engine"): ``mj_step2`` itself (MuJoCo's solver converges the loop closures, Euler steps).
        1 ("correction"): only its stages before the constraint solver, ``mj_fwdActuation`` and
        ``mj_fwdAcceleration``, then ``qacc = qacc_smooth``, ``mj_sensorAcc`` and ``mj_checkAcc``
        (MuJoCo's checks, on the unconstrained acceleration), and ``data.time`` advanced by one step:
        the correction takes the Euler step and solves the closures (:func:`~._kernels.post_kernel`), so
        MuJoCo's solver and integrator would be work done twice. After such a step ``data.qfrc_constraint``
        holds the closures' force at the unconstrained step (what the correction starts from), not the
        force of the constrained step, and ``data.efc_force`` is not updated.
        """
        mujoco, m, d = self.mujoco, self.model, self.data
        if constraints > 0.5:
            mujoco.mj_fwdActuation(m, d)
            mujoco.mj_fwdAcceleration(m, d)
            d.qacc[:] = d.qacc_smooth
            mujoco.mj_sensorAcc(m, d)
            mujoco.mj_checkAcc(m, d)
            d.time += m.opt.timestep
        else:
            mujoco.mj_step2(m, d)

    def advance_time(self, steps: int, constraints: float) -> None:
        """After ``steps`` compiled steps [-]: the time update of :meth:`step2` (``constraints`` [-] as there).

        The compiled loop runs :meth:`step2`'s stages by address, without its ``data.time`` update when the
        correction solves the closures (``constraints`` 1; ``mj_step2`` keeps time itself otherwise).
        """
        if constraints > 0.5:
            self.data.time += steps * self.model.opt.timestep


def m_csr_map(rowadr: np.ndarray, rownnz: np.ndarray, colind: np.ndarray, perm: np.ndarray) -> np.ndarray:
    """Where each entry of MuJoCo's sparse inertia lands in the lower triangle of the permuted dense one.

    ``rowadr``, ``rownnz``, ``colind`` are the model's CSR layout of ``d.M`` (``m.M_rowadr``, ...) and
    ``perm`` the elimination order (``perm[p]`` the dof at position ``p``). Returns ``(2, nM)`` int64 in
    the CSR's row-by-row order: row 0 the flat position ``max(pa, pb) * nv + min(pa, pb)`` (``pa``, ``pb``
    the positions of the entry's row and column), row 1 the entry's index in ``d.M``; the soil/servo
    correction adds ``d.M`` through it in one flat pass (:class:`~._kernels.LoopArrays` ``m_map``).
    """
    nv = int(perm.shape[0])
    ip = np.empty(nv, dtype=np.int64)
    ip[np.asarray(perm, dtype=np.int64)] = np.arange(nv)
    rows = np.repeat(np.arange(nv), np.asarray(rownnz, dtype=np.int64))
    src = np.concatenate([np.arange(a, a + n) for a, n in zip(np.asarray(rowadr), np.asarray(rownnz))] or [[]])
    src = src.astype(np.int64)
    pa, pb = ip[rows], ip[np.asarray(colind, dtype=np.int64)[src]]
    return np.stack([np.maximum(pa, pb) * nv + np.minimum(pa, pb), src]).astype(np.int64)
