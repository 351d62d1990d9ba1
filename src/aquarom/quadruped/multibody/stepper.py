"""The multibody loop a control period at a time: :class:`Stepper`, for closed-loop control and environments.

:func:`~.sim.simulate` runs a whole gait known in advance. A controller (or a reinforcement
learning agent) decides the joint setpoints as it goes: :class:`Stepper` keeps the model, its
state and the loop's state between calls, and :meth:`Stepper.step` holds eight joint setpoints
[rad] for one control period of ``control_period / dt`` steps, with the same per-step work as
:func:`~.sim.simulate` (MuJoCo, the implicit soil and servo forces, the termination checks at
every step; the fused compiled loop, :func:`~._kernels.run_fused`, when the engine binds). The
servos track the held setpoint with zero rate reference.

:meth:`Stepper.step` returns a :class:`PeriodResult`: the state at the period's end, what
happened over it (joint work, peak foot loads, displacement) and, when a check fired, the
:class:`~aquarom.results.Reason` and its message. :data:`OBS_FIELDS` is the observation
layout :meth:`Stepper.observation` builds (the one ``aquarom/SeabedQuadruped-v0`` uses).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import ParameterError, WorkspaceError
from ...results import Reason
from ..fivebar import inverse_kinematics
from ..soil import TIP_AREA, SoilParams
from .contact import DEFAULT_SOIL, resolve_soil
from .controller import ServoController
from .params import ROBOTS, DragParams, RobotParams, ServoParams, StepOptions
from .physics import Physics
from .setpoints import gait_from_preset

__all__ = ["Stepper", "PeriodResult", "OBS_FIELDS", "OBS_SIZE", "obs_slice", "PERIOD_KERNEL"]

#: :meth:`Stepper.step` makes a whole period in one compiled call (:func:`~._kernels.run_period`:
#: the setpoint change, the fused steps and the period's reductions). False: the previous
#: release's path (the fused steps, the setpoint change and the reductions in numpy), kept for
#: the before/after benchmarks; both give the same numbers bit for bit (tested).
PERIOD_KERNEL = True

#: the observation :meth:`Stepper.observation` builds: (name, size, unit), in order
OBS_FIELDS: tuple[tuple[str, int, str], ...] = (
    ("trunk_height", 1, "m"),  # trunk centre height above the soil plane
    ("trunk_quat", 4, "-"),  # trunk orientation (w, x, y, z), world frame
    ("trunk_linvel", 3, "m/s"),  # trunk linear velocity, world frame
    ("trunk_angvel", 3, "rad/s"),  # trunk angular velocity, trunk frame
    ("joint_angle", 8, "rad"),  # active joints, JOINT_NAMES order
    ("joint_rate", 8, "rad/s"),
    ("foot_force", 4, "N"),  # soil normal force at each foot, LEG_NAMES order
    ("foot_penetration", 4, "m"),  # sphere foot's depth below the soil plane (0: not touching)
)
OBS_SIZE = sum(n for _, n, _ in OBS_FIELDS)


def obs_slice(name: str) -> slice:
    """The slice of the observation vector holding field ``name`` of :data:`OBS_FIELDS`."""
    start = 0
    for field, n, _ in OBS_FIELDS:
        if field == name:
            return slice(start, start + n)
        start += n
    raise KeyError(name)


@dataclass
class PeriodResult:
    """What one :meth:`Stepper.step` did.

    Attributes
    ----------
    reason: ``Reason.SUCCESS`` or why the run must stop (``FELL_OVER``, ``CONSTRAINT_VIOLATED``,
        ``BLOW_UP``); message: what happened (with the remedy).
    steps: steps made [-]; duration: simulated time [s].
    x_start, x_end: trunk x position at the period's start and end [m].
    energy: joint work magnitude over the period, ``dt * sum |tau qd|`` over steps and joints [J].
    peak_normal: ``(4,)`` largest soil normal force of each foot over the period [N].
    peak_torque: ``(8,)`` largest ``|tau|`` per joint over the period [N m].
    """

    reason: Reason
    message: str
    steps: int
    duration: float
    x_start: float
    x_end: float
    energy: float
    peak_normal: np.ndarray
    peak_torque: np.ndarray


class Stepper:
    """The multibody quadruped advanced one control period at a time (setpoints held).

    Parameters
    ----------
    params:
        The robot, a :class:`~.params.RobotParams` or a preset name (``"paper"``).
    soil:
        A :class:`~aquarom.quadruped.soil.SoilParams` or a preset name (``"firm_mud"``).
    dt:
        Step [s] (as :class:`~.params.StepOptions`; default 1 ms).
    control_period:
        Time the setpoints are held per :meth:`step` [s], a whole number of steps (default 20 ms).
    servo, drag:
        The servos and the trunk drag (defaults as :func:`~.sim.simulate`).
    stance_point:
        The foot point in the leg plane the model is assembled at and the robot starts from [m]
        (default: the ``walk_demo`` gait's).
    max_tilt_deg:
        Trunk tilt that ends the run (``FELL_OVER``) [deg].
    max_closure_error:
        Loop-closure gap that ends the run (``CONSTRAINT_VIOLATED``) [m].
    terrain:
        The floor, a :class:`~.terrain.Terrain` (default: flat). On a terrain the observation's
        foot forces and penetrations are along each foot's local normal.
    """

    def __init__(
        self,
        params: RobotParams | str = "paper",
        soil: SoilParams | str = DEFAULT_SOIL,
        *,
        dt: float = 1e-3,
        control_period: float = 0.02,
        servo: ServoParams | None = None,
        drag: DragParams | None = None,
        stance_point: Any = None,
        max_tilt_deg: float = 45.0,
        max_closure_error: float = 1e-3,
        terrain: Any = None,
    ) -> None:
        from ._kernels import N_PRE, LoopArrays, step_kernels
        from .sim import Recorder, Termination, _kernel_params
        from .terrain import Terrain

        robot = ROBOTS[params] if isinstance(params, str) else params
        if not isinstance(robot, RobotParams):
            raise ParameterError(f"params = {params!r} is not valid: must be a RobotParams or a robot preset name")
        self.robot = robot
        self.law = resolve_soil(soil)
        if terrain is not None and not isinstance(terrain, Terrain):
            raise ParameterError(f"terrain = {terrain!r} is not valid: must be a Terrain")
        self.terrain = None if terrain is None or terrain.is_flat else terrain
        if self.terrain is not None:
            self.terrain.check_soil(self.law)
        self.options = StepOptions(
            dt=dt, log_dt=dt, settle_time=0.0, max_tilt_deg=max_tilt_deg, max_closure_error=max_closure_error
        )
        if not (isinstance(control_period, (int, float)) and math.isfinite(control_period) and control_period > 0):
            raise ParameterError(f"control_period = {control_period!r} s must be a finite number > 0")
        n_sub = int(round(control_period / dt))
        if n_sub < 1 or abs(n_sub * dt - control_period) > 1e-9 * max(1.0, control_period):
            raise ParameterError(
                f"control_period = {control_period!r} s must be a whole number of steps dt = {dt:g} s (>= 1)"
            )
        self.n_sub = n_sub
        self.control_period = n_sub * dt
        self.servo = servo or ServoParams()
        self.drag = drag or DragParams()
        stance = np.asarray(gait_from_preset("walk_demo").stance_point() if stance_point is None else stance_point)
        if stance.shape != (2,) or not np.all(np.isfinite(stance)):
            raise ParameterError(f"stance_point = {stance_point!r} is not valid: must be 2 finite numbers [m]")
        self.stance_point = stance.astype(float)
        try:
            self.physics = Physics.from_params(robot, self.servo, self.options, self.stance_point, self.terrain)
            q_ik = np.asarray(inverse_kinematics(robot.leg, np.tile(self.stance_point, (4, 1))), dtype=float)
        except WorkspaceError as exc:
            raise ParameterError(f"stance_point = {stance.tolist()} is outside the leg's workspace: {exc}") from None
        table = np.tile(q_ik.reshape(1, 8), (n_sub + 1, 1))
        self.controller = ServoController(self.servo, table, np.zeros_like(table), np.zeros((n_sub + 1, 4, 2)))
        self.controller.on_branch(np.tile(self.physics.handle.pose["q"], 4))
        #: the crank angles of the stance point, on the model's branch [rad] (8,)
        self.q_stance = self.controller.q_ref[0].copy()
        ph = self.physics
        m = ph.model
        self._kparams = _kernel_params(self.law, robot, self.controller, self.drag, self.options)
        self._fc = self._kparams.pack(self.terrain)
        self._arrays = LoopArrays(
            **ph.kernel_views(),
            **self.controller.kernel_arrays(),
            f_prev=np.zeros((4, 3)),
            in_contact=np.zeros(4, dtype=np.bool_),
            n_prev=np.zeros(4),
            tau=np.zeros(8),
            qpos_old=np.zeros(m.nq),
        )
        self._packed = tuple(self._arrays)
        self._packed_pre = self._packed[:N_PRE]
        self._pre, self._post = step_kernels("compiled")
        self.recorder = Recorder(n_sub + 1, ph)
        self._stop = Termination(ph, self.options)
        self._eng: Any = None
        self._rec: Any = None
        self._lim = np.array([self._stop.cos_tilt, self._stop._max_abs2, max_closure_error, ph.mass])
        self._state = np.zeros(3, dtype=np.int64)
        from ._kernels import N_SUMMARY, run_period

        self._summary = np.zeros(N_SUMMARY)  # what run_period reduces a period to (S_* positions)
        self._run_period = run_period
        h = ph.handle
        #: the observation's gathers, flattened once: active qpos, active dofs, the feet's z actuators
        self._obs_index = (h.active_qpos.ravel().copy(), h.active_dof.ravel().copy(), h.soil_act[:, 2].copy())
        self.bearing_limit = TIP_AREA * float(self.law.bearing_pressure)  #: F_limit (eq. 7) [N]
        self.time = 0.0
        self._set = self.q_stance.copy()

    # -- state -------------------------------------------------------------------------
    def reset(self, q_start: np.ndarray | None = None, settle_time: float = 0.3) -> None:
        """Stand the robot at crank angles ``q_start`` (8,) [rad] (default: the stance) and hold them ``settle_time`` [s].

        Parameters
        ----------
        q_start:
            Start crank angles on the model's branch [rad], shape ``(8,)``.
        settle_time:
            Standing time before control starts [s] (rounded to whole control periods).
        """
        mj = self.physics.mujoco
        ph = self.physics
        q0 = self.q_stance.copy() if q_start is None else np.asarray(q_start, dtype=float).reshape(8)
        mj.mj_resetData(ph.model, ph.data)
        a = self._arrays
        for arr in (a.integ, a.f_prev, a.n_prev, a.tau, a.qpos_old, a.xfrc_trunk):
            arr[...] = 0.0
        a.in_contact[:] = False
        ph.stand(q0.reshape(4, 2), self.law, terrain=self.terrain)
        if self._eng is None:
            from ._engine import engine_table

            self._eng = engine_table(ph)
            self._rec = self.recorder.fused_arrays()
        self._set = q0.copy()
        a.q_ref[:] = q0
        mj.mj_step1(ph.model, ph.data)
        self._pre(0, self._fc, self._packed_pre)
        self.time = 0.0
        for _ in range(int(round(settle_time / self.control_period))):
            r = self.step(q0)
            if r.reason is not Reason.SUCCESS:
                raise RuntimeError(f"the robot did not stand still at the start: {r.message}")
        self.time = 0.0

    def step(self, q_set: np.ndarray) -> PeriodResult:
        """Hold the crank setpoints ``q_set`` (8,) [rad] for one control period.

        Parameters
        ----------
        q_set:
            Active-joint setpoints on the model's branch [rad], :data:`~.params.JOINT_NAMES` order.
        """
        q_set = np.asarray(q_set, dtype=float).reshape(8)
        if self._eng is None:  # the engine did not bind: the same steps from Python
            return self._python_step(q_set)
        if not PERIOD_KERNEL:
            return self._fused_numpy_step(q_set)
        from ._kernels import RUN_CHECK, RUN_POST_FAILED, S_PEAK_NORMAL, S_PEAK_TORQUE, S_X_END, S_X_START

        dt = self.options.dt
        n = self.n_sub
        out = self._state
        summary = self._summary
        reason, message = Reason.SUCCESS, ""
        # the period's start (setpoint change, step 0's inputs remade), its steps and their summary: one call
        self._run_period(
            True, q_set, 0, 0, n, False, self._fc, self._packed, self._packed_pre, self._eng, self._rec, self._lim,
            out, summary,
        )  # fmt: skip
        self._set = q_set.copy()
        while True:
            what = out[2]
            if what == RUN_POST_FAILED:
                i = int(out[0])
                reason = Reason.BLOW_UP
                message = Reason.BLOW_UP.describe(
                    f"the effective inertia lost positive definiteness at t = {self.time + i * dt:.4g} s"
                )
            elif what == RUN_CHECK:
                i, k = int(out[0]), int(out[1])
                why = self._stop.check(self.time + i * dt, i, self._arrays.f_prev, self.recorder.closure[k - 1])
                if why is None:
                    self._run_period(
                        False, q_set, i, k, n, True, self._fc, self._packed, self._packed_pre, self._eng, self._rec,
                        self._lim, out, summary,
                    )  # fmt: skip
                    continue
                reason, message = why[0], why[0].describe(why[1])
            break
        i = int(out[0])
        self.time += i * dt
        self.physics.advance_time(i, self._kparams.constraints)
        return PeriodResult(
            reason=reason,
            message=message,
            steps=i,
            duration=i * dt,
            x_start=float(summary[S_X_START]),
            x_end=float(summary[S_X_END]),
            energy=float(summary[2]),
            peak_normal=summary[S_PEAK_NORMAL : S_PEAK_NORMAL + 4].copy(),
            peak_torque=summary[S_PEAK_TORQUE : S_PEAK_TORQUE + 8].copy(),
        )

    def _fused_numpy_step(self, q_set: np.ndarray) -> PeriodResult:
        """:meth:`step` as the previous release made it (:data:`PERIOD_KERNEL` False): the fused steps, the rest in numpy."""
        from ._kernels import RUN_CHECK, RUN_POST_FAILED, run_fused

        a = self._arrays
        ph = self.physics
        dt = self.options.dt
        qpos = a.qpos
        q_act = qpos[ph.handle.active_qpos.ravel()]
        a.integ[:] -= (self._set - q_act) * dt
        a.q_ref[:] = q_set
        self._set = q_set.copy()
        self._pre(0, self._fc, self._packed_pre)
        x0 = float(qpos[0])
        n = self.n_sub
        reason, message = Reason.SUCCESS, ""
        i, k = 0, 0
        resume = False
        while True:
            run_fused(
                i, k, n + 1, n, 1, resume, self._fc, self._packed, self._packed_pre, self._eng, self._rec,
                self._lim, self._state,
            )  # fmt: skip
            i, k, what = (int(v) for v in self._state)
            if what == RUN_POST_FAILED:
                reason = Reason.BLOW_UP
                message = Reason.BLOW_UP.describe(
                    f"the effective inertia lost positive definiteness at t = {self.time + i * dt:.4g} s"
                )
            elif what == RUN_CHECK:
                why = self._stop.check(self.time + i * dt, i, a.f_prev, self.recorder.closure[k - 1])
                if why is None:
                    resume = True
                    continue
                reason, message = why[0], why[0].describe(why[1])
            break
        ph.advance_time(i, self._kparams.constraints)
        return self._numpy_result(i, k, reason, message, x0)

    def _python_step(self, q_set: np.ndarray) -> PeriodResult:
        """:meth:`step` from Python (the fallback of the fused period, the reference the tests hold it to)."""
        a = self._arrays
        ph = self.physics
        dt = self.options.dt
        qpos = a.qpos
        # the period's start: the setpoint changes, so the last step's start inputs are made again
        # (pre_kernel ran at the end of the previous period with the old setpoint: undo its integral)
        q_act = qpos[ph.handle.active_qpos.ravel()]
        a.integ[:] -= (self._set - q_act) * dt
        a.q_ref[:] = q_set
        self._set = q_set.copy()
        self._pre(0, self._fc, self._packed_pre)
        x0 = float(qpos[0])
        i, k, reason, message = self._python_period(self.n_sub)
        return self._numpy_result(i, k, reason, message, x0)

    def _numpy_result(self, i: int, k: int, reason: Reason, message: str, x0: float) -> PeriodResult:
        """The period's :class:`PeriodResult` from the recorder's samples ``1 .. k - 1``, reduced by numpy."""
        dt = self.options.dt
        qpos = self._arrays.qpos
        rec = self.recorder
        sl = slice(1, k)  # samples 1..: the steps of this period (sample 0 is the period's start)
        power = np.abs(rec.tau[sl] * rec.qd[sl])
        self.time += i * dt
        return PeriodResult(
            reason=reason,
            message=message,
            steps=i,
            duration=i * dt,
            x_start=x0,
            x_end=float(qpos[0]),
            energy=float(power.sum() * dt),
            peak_normal=rec.force[sl, :, 2].max(axis=0) if k > 1 else np.zeros(4),
            peak_torque=np.abs(rec.tau[sl]).max(axis=0) if k > 1 else np.zeros(8),
        )

    def _python_period(self, n: int) -> tuple[int, int, Reason, str]:
        """One period stepped from Python (the fallback of the fused loop; the same calls)."""
        mj = self.physics.mujoco
        m, d = self.physics.model, self.physics.data
        a = self._arrays
        dt = self.options.dt
        k = 0
        for i in range(n + 1):
            if i > 0:
                self.physics.step2(self._kparams.constraints)
                if self._kparams.solve < 0.5:  # the dense solve's matrix (the sparse one reads d.M)
                    mj.mj_fullM(m, d, a.mfull)
                if not self._post(self._fc, self._packed, d.efc_J, d.efc_D, d.efc_aref, d.nefc):
                    msg = f"the effective inertia lost positive definiteness at t = {self.time + i * dt:.4g} s"
                    return i - 1, k, Reason.BLOW_UP, Reason.BLOW_UP.describe(msg)
                mj.mj_integratePos(m, a.qpos, a.qvel, dt)
                mj.mj_step1(m, d)
                self._pre(i, self._fc, self._packed_pre)
            self.recorder.record(k, a.f_prev, a.tau)
            k += 1
            why = self._stop.check(self.time + i * dt, i, a.f_prev, self.recorder.closure[k - 1])
            if why is not None:
                return i, k, why[0], why[0].describe(why[1])
        return n, k, Reason.SUCCESS, ""

    # -- observation ---------------------------------------------------------------------
    def observation(self, out: np.ndarray | None = None) -> np.ndarray:
        """The current state as the :data:`OBS_FIELDS` vector (float64, :data:`OBS_SIZE`).

        Parameters
        ----------
        out:
            Array to fill, shape ``(OBS_SIZE,)`` (default: a new one) [SI units of OBS_FIELDS].
        """
        a = self._arrays
        h = self.physics.handle
        o = np.empty(OBS_SIZE) if out is None else out
        qpos, qvel = a.qpos, a.qvel
        o[0] = qpos[2]
        o[1:5] = qpos[3:7]
        o[5:11] = qvel[:6]
        o[11:19] = qpos[self._obs_index[0]]
        o[19:27] = qvel[self._obs_index[1]]
        if self.terrain is None:
            o[27:31] = a.f_prev[:, 2]
            o[31:35] = np.maximum(self.robot.leg.foot_radius - a.act_len[self._obs_index[2]], 0.0)
            return o
        from ._kernels import terrain_frames

        gap, _, frame = terrain_frames(self._fc[len(self._kparams) :], np.ascontiguousarray(a.act_len[h.soil_act]))
        o[27:31] = np.einsum("fj,fj->f", frame[:, 2, :], a.f_prev)
        o[31:35] = np.maximum(self.robot.leg.foot_radius - gap, 0.0)
        return o

    def tilt_deg(self) -> float:
        """The trunk's tilt from level [deg]."""
        return self.physics.trunk_tilt_deg()
