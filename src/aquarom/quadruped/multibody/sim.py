"""The simulation: MuJoCo multibody + aquarom's soil law at the feet + joint servos.

Three parts, in the manner of dm_control's Physics / Task / Environment:

* :class:`~.physics.Physics` -- the compiled model, its data and the elements by name;
* :class:`~.controller.ServoController` -- the servo setpoints (the gait's inverse
  kinematics on the step grid) and gains;
* the loop here (:func:`run_loop`): stepping, logging (:class:`Recorder`) and
  termination (:class:`Termination`); :func:`simulate` ties them together.

Per step (``dt``): ``mj_step1`` (kinematics and velocities), the pre-step kernel
(soil force predictor at each foot, servo commands from the setpoint table,
optional trunk drag), ``mj_step2`` (dynamics with the loop-closure constraints,
semi-implicit Euler), then the post-step kernel: the linearly implicit correction
of the soil and servo forces with the constrained velocity response, and the
position update with the corrected velocity. The state is logged every ``log_dt``
right after ``mj_step1``; the logged foot forces and servo torques are those
applied over the step that ended at that instant (implicit Euler: the forces of
the end state). The termination checks run at the logged instants.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...contract import check_backend, check_horizon, check_memory, deprecated
from ...errors import AquaromWarning, ParameterError, PhysicalLimitWarning, WorkspaceError
from ...integrate.options import SolverOptions, solver_options
from ...results import Reason
from ..soil import SoilParams
from ._mujoco import mujoco_module
from .contact import DEFAULT_SOIL, foot_forces, plane_depth, resolve_soil
from .controller import ServoController
from .params import DT_ACCURACY, DT_ACCURATE, LEG_NAMES, ROBOTS, DragParams, RobotParams, ServoParams, StepOptions
from .physics import Physics, initial_state
from .results import QuadrupedResult, state_layout
from .stepsize import check_step
from .terrain import Terrain, terrain_foot_forces

__all__ = ["simulate", "initial_state", "run_loop", "Recorder", "Termination", "LoopOutcome", "MODEL_ID"]

#: ``info["model"]`` of every result
MODEL_ID = "quadruped.multibody"

#: the loop :func:`run_loop` uses when not told: ``"fused"`` (compiled steps between the logged
#: instants) or ``"python"`` (a return to Python every step; the benchmark's "before")
DEFAULT_LOOP = "fused"
#: the implicit correction's linear solve: ``"sparse"`` (MuJoCo's sparse inertia ``d.M`` and an
#: envelope Cholesky in the legs-first order, no ``mj_fullM``; agrees with the dense solve to about
#: 1e-12 relative per step) or ``"dense"`` (``mj_fullM`` and a dense Cholesky with every right-hand
#: side solved: the previous path, bit for bit). Read when a run or a stepper is set up.
DEFAULT_SOLVE = "sparse"

#: solver shorthands: the contact integration with the default step
_SOLVER_SHORTHANDS = {"implicit": StepOptions(), "explicit": StepOptions(contact="explicit")}


def simulate(
    params: RobotParams | str = "paper",
    gait: Any = None,
    *,
    soil: SoilParams | str = DEFAULT_SOIL,
    duration: float | None = None,
    cycles: int | None = None,
    solver: StepOptions | str | None = None,
    backend: str = "compiled",
    servo: ServoParams | None = None,
    drag: DragParams | None = None,
    ramp_time: float | None = None,
    ik: Callable[..., Any] | None = None,
    progress: Callable[[float], None] | None = None,
    robot: RobotParams | None = None,
    options: StepOptions | None = None,
    terrain: Terrain | None = None,
) -> QuadrupedResult:
    """Simulate the quadruped ``params`` walking ``gait`` on ``soil``.

    Parameters
    ----------
    params:
        The robot: a :class:`~.params.RobotParams` or a preset name of :data:`~.params.ROBOTS`
        (``"paper"``, the default).
    gait:
        Foot trajectories: an object with ``foot_positions(t[, scale]) -> (n, 4, 2)``
        [m] in each leg's plane and ``period`` [s] (e.g. :class:`~.setpoints.QuadrupedGait`,
        :func:`~.setpoints.gait_from_preset`).
    soil:
        The seabed-legs model's :class:`~aquarom.quadruped.soil.SoilParams`, or a
        preset name (``"firm-mud"``: the paper's Table 2, the default; ``"soft-clay"``, ...).
    duration, cycles:
        The run length, one of them: ``duration`` walking time [s] after
        ``solver.settle_time`` of standing; or ``cycles``, whole gait cycles after the
        amplitude ramp (what the walking speed and the envelope are computed over).
    solver:
        The step options, :class:`~.params.StepOptions` (default: dt = 1 ms, implicit
        contact); ``"implicit"`` / ``"explicit"`` are shorthands for the default step.
        A step above :data:`~.params.DT_ACCURATE` (2 ms) warns with the measured error
        (:data:`~.params.DT_ACCURACY`); one above the model's resolution limit (half the
        natural period of the servo mode or the soil spring,
        :func:`~.stepsize.resolution_limit`) raises :class:`~aquarom.errors.ParameterError`.
    backend:
        ``"compiled"`` (numba kernels) or ``"reference"`` (the same kernels run by the
        Python interpreter, about 50x slower: the check of the compiled ones).
    servo, drag:
        The servos (default: PD, kp = 2000 N m/rad, kd = 20 N m s/rad) and the trunk's
        Fossen drag (default: off).
    ramp_time:
        Amplitude ramp at the gait's start [s] (default: one gait period).
    ik:
        Inverse kinematics ``ik(geometry, p (..., 2)) -> (..., 2)`` (default: the
        model's own five-bar IK).
    progress:
        Called with the fraction done [-], about 100 times (the first call: the loop has started).
    robot, options:
        Deprecated spellings of ``params`` and ``solver`` (as is the old call
        ``simulate(gait, soil, duration=..., robot=..., options=...)``): they warn.
    terrain:
        The floor, a :class:`~.terrain.Terrain`: a :class:`~.terrain.Slope` or
        :class:`~.terrain.HeightMap` surface and soil :class:`~.terrain.Patch` es (default:
        the flat plane ``z = 0``, all ``soil``). The robot starts on it (trunk tilted with a
        slope); the logged penetration and normal force are along the local normal.

    Returns
    -------
    QuadrupedResult
        ``status="failed"`` with a :class:`~aquarom.results.Reason` (and its hint in the
        message) if the gait leaves the workspace (``left_workspace``), the explicit
        contact's step is too large (``step_too_large``), the integration blows up
        (``blow_up``), the robot falls over (``fell_over``) or a loop closure drifts
        (``constraint_violated``). Ctrl-C (``KeyboardInterrupt``) during the loop ends the
        run with ``reason = interrupted``, keeping every sample logged so far. After the run,
        a foot load above the soil's bearing limit (eq. 7) warns
        (:class:`~aquarom.errors.PhysicalLimitWarning`; ``summary()["bearing_limit_ratio_max"]``).
        Bad arguments raise :class:`~aquarom.errors.ParameterError` before anything is
        computed, among them a run whose recorded arrays would exceed
        :data:`aquarom.contract.MEMORY_LIMIT` (2 GiB; estimated from the horizon, ``dt`` and
        ``log_dt``) and one shorter than ``log_dt``.
    """
    params, gait, soil, solver = _legacy_call(params, gait, soil, solver, robot, options)
    check_backend(backend)
    robot_p = _robot(params)
    opts = _step_options(solver)
    if gait is None or not callable(getattr(gait, "foot_positions", None)):
        raise ParameterError(
            f"gait = {gait!r} is not valid: must have foot_positions(t) (e.g. gait_from_preset('walk_demo'))"
        )
    law = resolve_soil(soil)
    if terrain is not None and not isinstance(terrain, Terrain):
        raise ParameterError(
            f"terrain = {terrain!r} is not valid: must be a Terrain (aquarom.quadruped.multibody.Terrain)"
        )
    ground = terrain if terrain is not None else Terrain()
    ground.check_soil(law)
    period = float(getattr(gait, "period", 1.0))
    ramp = period if ramp_time is None else float(ramp_time)
    if not (ramp >= 0 and math.isfinite(ramp)):
        raise ParameterError(f"ramp_time = {ramp_time!r} s must be a finite number >= 0")
    name, value = check_horizon(duration=duration, cycles=cycles, integer={"cycles": True})
    walk = value if name == "duration" else ramp + value * period + opts.log_dt
    _check_run_size(name, value, walk, opts)
    return _simulate(
        robot_p,
        gait,
        law,
        walk,
        opts,
        backend,
        servo or ServoParams(),
        drag or DragParams(),
        ramp,
        period,
        ik,
        progress,
        ground,
    )


#: estimated bytes per step of the step-grid tables (time grid, joint setpoints and rates, foot targets,
#: with the inverse kinematics' temporaries) and per logged sample (the recorder, the result's states and
#: outputs, the soil-law re-evaluation): what :func:`simulate` checks against the memory limit
STEP_BYTES = 400
SAMPLE_BYTES = 2048


def _check_run_size(name: str, value: float, walk: float, opts: StepOptions) -> None:
    """Refuse, before anything is built, a run too short to log or too large to record."""
    if walk < opts.log_dt:
        raise ParameterError(
            f"{name} = {value:g} is too short: the walking time {walk:g} s must be at least one logging "
            f"interval log_dt = {opts.log_dt:g} s"
        )
    n_steps = (opts.settle_time + walk) / opts.dt
    n_samples = n_steps / max(1, round(opts.log_dt / opts.dt))
    check_memory(
        n_steps * STEP_BYTES + n_samples * SAMPLE_BYTES,
        what=f"{name} = {value:g} ({n_steps:.3g} steps of dt = {opts.dt:g} s, {n_samples:.3g} samples)",
        remedy="give a shorter duration (or fewer cycles), or a larger solver log_dt for fewer samples",
    )


def _legacy_call(
    params: Any, gait: Any, soil: Any, solver: Any, robot: RobotParams | None, options: StepOptions | None
) -> tuple[Any, Any, Any, Any]:
    """The arguments of the old call shape ``simulate(gait, soil, *, robot=, options=)`` in the new places (warning)."""
    if not isinstance(params, (RobotParams, str)) and callable(getattr(params, "foot_positions", None)):
        deprecated("simulate(gait, soil, ...)", "simulate(params, gait, soil=..., solver=...)", stacklevel=5)
        if gait is not None:
            if isinstance(soil, SoilParams) or soil != DEFAULT_SOIL:
                raise ParameterError("the soil is given twice (second argument and soil=)")
            soil = gait
        params, gait = "paper", params
    if robot is not None:
        deprecated("simulate(..., robot=...)", "simulate(robot, gait, ...)", stacklevel=5)
        if not (isinstance(params, str) and params == "paper"):
            raise ParameterError("the robot is given twice (params and robot=)")
        params = robot
    if options is not None:
        deprecated("simulate(..., options=...)", "simulate(..., solver=StepOptions(...))", stacklevel=5)
        if solver is not None:
            raise ParameterError("the step options are given twice (solver= and options=)")
        solver = options
    return params, gait, soil, solver


def _robot(params: Any) -> RobotParams:
    if isinstance(params, RobotParams):
        return params
    if isinstance(params, str):
        return ROBOTS[params]
    raise ParameterError(
        f"params = {params!r} is not valid: must be a RobotParams or a robot preset ({', '.join(ROBOTS.names())})"
    )


def _step_options(solver: Any) -> StepOptions:
    if isinstance(solver, str) and solver in _SOLVER_SHORTHANDS:
        return _SOLVER_SHORTHANDS[solver]
    if solver is None or isinstance(solver, (SolverOptions, str)):
        opts = solver_options(solver, default=StepOptions(), allowed=[StepOptions])
        assert isinstance(opts, StepOptions)
        return opts
    raise ParameterError(f"solver = {solver!r} is not valid: must be StepOptions(...), 'implicit' or 'explicit'")


def _simulate(
    robot: RobotParams,
    gait: Any,
    law: SoilParams,
    duration: float,
    options: StepOptions,
    backend: str,
    servo: ServoParams,
    drag: DragParams,
    ramp: float,
    period: float,
    ik: Callable[..., Any] | None,
    progress: Callable[[float], None] | None,
    terrain: Terrain | None = None,
) -> QuadrupedResult:
    terrain = Terrain() if terrain is None else terrain
    mujoco = mujoco_module()
    depth = plane_depth(robot.leg.foot_radius)
    dt = options.dt
    n_steps = int(round((options.settle_time + duration) / dt))
    log_every = max(1, int(round(options.log_dt / dt)))
    t_grid = np.arange(n_steps + 1) * dt
    names, units = state_layout()
    info: dict[str, Any] = {
        "model": MODEL_ID,
        "solver": options.describe_solver(),
        "backend": backend,
        "description": "quadruped multibody (MuJoCo) + aquarom soil law",
        "engine": f"mujoco {mujoco.__version__}",
        "integrator": "semi-implicit Euler + linearly implicit soil and servo forces",
        "contact": options.contact,
        "dt": dt,
        "log_dt": log_every * dt,
        "settle_time": options.settle_time,
        "ramp_time": ramp,
        "duration": duration,
        "gait": gait.to_dict() if hasattr(gait, "to_dict") else repr(gait),
        "gait_period": period,
        "soil": {**law.to_dict(), "plane_depth": depth},
        "servo": servo.to_dict(),
        "drag": drag.to_dict(),
        "underwater_weight": robot.underwater_weight(),
    }
    if not terrain.is_flat:
        info["terrain"] = terrain.to_dict()

    def fail(msg: str, reason: Reason) -> QuadrupedResult:
        res = QuadrupedResult.failed(msg, state_names=names, state_units=units, params=robot, info=info, reason=reason)
        assert isinstance(res, QuadrupedResult)
        return res

    # the controller first: a gait outside the workspace is a failed run before anything is built
    try:
        controller = ServoController.from_gait(
            gait, robot.leg, servo, t_grid, settle_time=options.settle_time, ramp_time=ramp, ik=ik
        )
    except WorkspaceError as exc:
        return fail(f"gait leaves the leg's workspace: {exc}", Reason.LEFT_WORKSPACE)
    stance = gait.stance_point() if hasattr(gait, "stance_point") else controller.feet[0, 0]
    info["stance_point"] = [float(stance[0]), float(stance[1])]
    try:
        physics = Physics.from_params(robot, servo, options, stance, terrain=terrain)
    except WorkspaceError as exc:
        return fail(f"the gait's stance point is outside the leg's workspace: {exc}", Reason.LEFT_WORKSPACE)
    controller.on_branch(np.tile(physics.handle.pose["q"], 4))
    limit = check_step(physics.handle, robot, law, options)
    info["step_limits"] = limit
    if limit.get("refused"):
        return fail(limit["refused"], Reason.STEP_TOO_LARGE)
    _check_accuracy(dt, limit, law, options)
    for patch in terrain.patches:  # each patch's soil limits the step as the run's own does
        limit_p = check_step(physics.handle, robot, patch.law, options)
        if limit_p.get("refused"):
            return fail(f"on the patch of soil {patch.law.name!r}: {limit_p['refused']}", Reason.STEP_TOO_LARGE)
        _check_accuracy(dt, limit_p, patch.law, options)

    physics.stand(controller.start, law, terrain=terrain)
    out = run_loop(
        physics,
        controller,
        _kernel_params(law, robot, controller, drag, options),
        options,
        n_steps=n_steps,
        log_every=log_every,
        backend=backend,
        progress=progress,
        terrain=terrain,
    )
    info["wall_time_s"] = out.wall_time
    info["steps"] = out.steps
    info["loop"] = out.loop
    info["real_time_factor"] = out.steps * dt / out.wall_time if out.wall_time > 0 else float("inf")
    k = out.samples
    t = t_grid[::log_every][:k]
    res = out.recorder.to_result(t, k, law, robot, info, q_ref=controller.q_ref[::log_every][:k], terrain=terrain)
    if out.reason is not Reason.SUCCESS:
        return dataclasses.replace(res, status="failed", reason=out.reason, message=out.reason.describe(out.message))
    b = res.bearing()
    if b["ratio_max"] > 1:
        warnings.warn(
            f"foot {b['foot']}'s load peaks at {b['peak_load_n'][b['foot']]:.4g} N, {b['ratio_max']:.2f} x the bearing "
            f"limit F_limit = {b['bearing_limit_n']:.4g} N of soil {b['soil']!r} (eq. 7, the paper's tip area): "
            "the soil would deform irrecoverably, which the elastic soil law does not describe",
            PhysicalLimitWarning,
            stacklevel=3,
        )
    pen = res.max_penetration()
    if pen > depth:
        warnings.warn(
            f"a foot sank {pen:.4g} m, deeper than the soil plane depth R/2 = {depth:.4g} m: "
            "the sphere-plane contact is outside its validity",
            PhysicalLimitWarning,
            stacklevel=3,
        )
    return res


def _check_accuracy(dt: float, limit: dict[str, Any], law: SoilParams, options: StepOptions) -> None:
    """Refuse a step above the model's resolution limit; warn above the measured accuracy band."""
    res_dt, element = float(limit["resolution_dt"]), str(limit["resolution_element"])
    what = "the servo on the joint inertia" if element == "servo" else f"the soil spring of {law.name!r}"
    if dt > res_dt:
        msg = (
            f"dt = {dt:g} s is too large for this model: at most {res_dt:.3g} s, half the natural period "
            f"pi sqrt(m/k) of its fastest mode ({what}); a larger step no longer resolves it "
            f"(measured at 5 ms: the peak joint speed {DT_ACCURACY['above']['peak_joint_speed_pct']:.0f}% off). "
            f"Use dt <= {DT_ACCURATE:g} s (the accuracy band)"
        )
        if options.check_step:
            raise ParameterError(msg)
        warnings.warn(msg, AquaromWarning, stacklevel=4)
    elif dt > DT_ACCURATE:
        band, above = DT_ACCURACY["band"], DT_ACCURACY["above"]
        warnings.warn(
            f"dt = {dt:g} s is above the accuracy band dt <= {DT_ACCURATE:g} s (there the walking speed stays "
            f"within {band['speed_pct']:.0f}%, the peak joint torque within {band['peak_torque_pct']:.0f}% and the peak "
            f"joint speed within {band['peak_joint_speed_pct']:.0f}% of a 0.25 ms reference); measured at 3 and 5 ms: "
            f"walking speed up to {above['speed_pct']:.0f}%, peak torque up to {above['peak_torque_pct']:.0f}%, peak "
            f"joint speed up to {above['peak_joint_speed_pct']:.0f}% off",
            AquaromWarning,
            stacklevel=4,
        )


def _kernel_params(
    law: SoilParams, robot: RobotParams, controller: ServoController, drag: DragParams, options: StepOptions
) -> Any:
    """The :class:`~._kernels.KernelParams` of a run, every number by its name."""
    from ._kernels import SOIL_FIELDS, KernelParams

    args = law.kernel_args()
    if len(args) != len(SOIL_FIELDS):  # the soil kernel's argument list changed: the layout must follow
        raise RuntimeError(f"SoilParams.kernel_args() gives {len(args)} numbers, the kernels expect {SOIL_FIELDS}")
    soil = dict(zip(SOIL_FIELDS, args))
    drag_terms = {
        f"{group}_{axis}": float(v)
        for group, vals in (
            ("lin", drag.lin),
            ("quad", drag.quad),
            ("ang_lin", drag.ang_lin),
            ("ang_quad", drag.ang_quad),
        )
        for axis, v in zip("xyz", vals)
    }
    return KernelParams(
        **soil,
        radius=robot.leg.foot_radius,
        implicit=1.0 if options.contact == "implicit" else 0.0,
        dt=options.dt,
        drag_on=1.0 if drag.enabled else 0.0,
        **controller.kernel_gains(),
        **drag_terms,
        solve=_solve_flag(),
        constraints=1.0 if options.constraints == "correction" else 0.0,
    )


def _solve_flag() -> float:
    """:data:`DEFAULT_SOLVE` as the kernels' ``solve`` number (1 sparse, 0 dense), checked."""
    if DEFAULT_SOLVE not in ("sparse", "dense"):
        raise ParameterError(f"DEFAULT_SOLVE = {DEFAULT_SOLVE!r} is not valid: must be 'sparse' or 'dense'")
    return 1.0 if DEFAULT_SOLVE == "sparse" else 0.0


# -- the loop -------------------------------------------------------------------------
class Recorder:
    """Preallocated log arrays, filled right after ``mj_step1`` every ``log_every`` steps."""

    def __init__(self, n: int, physics: Physics) -> None:
        self.physics = physics
        self.trunk = np.zeros((n, 13))  # pos 3, quat 4, linvel world 3, angvel body 3
        self.q = np.zeros((n, 8))
        self.qd = np.zeros((n, 8))
        self.tau = np.zeros((n, 8))
        self.foot_pos = np.zeros((n, 4, 3))
        self.foot_vel = np.zeros((n, 4, 3))
        self.closure = np.zeros((n, 4))
        self.force = np.zeros((n, 4, 3))
        self.momentum = np.zeros((n, 3))
        # what record() reads, looked up once (it runs every log_dt: keep it lean)
        d, h = physics.data, physics.handle
        self._views = (d.qpos, d.qvel, d.actuator_length, d.actuator_velocity, d.subtree_linvel, d.site_xpos)
        self._index = (h.active_qpos.ravel(), h.active_dof.ravel(), h.soil_act, h.e1_site, h.e2_site)
        self._subtree_vel = physics.mujoco.mj_subtreeVel
        self._model, self._data = physics.model, d

    def fused_arrays(self) -> tuple[Any, ...]:
        """The arrays :func:`~._kernels.run_fused` logs into and reads, in its ``R_*`` order."""
        h = self.physics.handle
        d = self._data
        e1 = np.ascontiguousarray(h.e1_site, dtype=np.int64)
        e2 = np.ascontiguousarray(h.e2_site, dtype=np.int64)
        return (
            self.trunk,
            self.q,
            self.qd,
            self.tau,
            self.foot_pos,
            self.foot_vel,
            self.closure,
            self.force,
            self.momentum,
            d.subtree_linvel,
            d.site_xpos,
            e1,
            e2,
        )

    def record(self, k: int, f_applied: np.ndarray, tau_applied: np.ndarray) -> None:
        """Log sample ``k``: the state now, the forces and torques applied over the step that ended now.

        Parameters
        ----------
        k:
            Sample index.
        f_applied:
            Soil force applied on each foot, world frame, shape ``(4, 3)`` [N].
        tau_applied:
            Servo torques applied at the active joints, shape ``(8,)`` [N m].
        """
        qpos, qvel, act_len, act_vel, sub_linvel, site_x = self._views
        aq, adof, sa, e1, e2 = self._index
        self._subtree_vel(self._model, self._data)
        self.trunk[k, :7] = qpos[:7]
        self.trunk[k, 7:13] = qvel[:6]
        self.q[k] = qpos[aq]
        self.qd[k] = qvel[adof]
        self.tau[k] = tau_applied
        self.foot_pos[k] = act_len[sa]
        self.foot_vel[k] = act_vel[sa]
        self.force[k] = f_applied
        self.momentum[k] = sub_linvel[0] * self.physics.mass
        gap = site_x.take(e1, axis=0) - site_x.take(e2, axis=0)  # Physics.closure_gaps, inlined
        self.closure[k] = np.sqrt((gap * gap).sum(axis=1))

    def to_result(
        self,
        t: np.ndarray,
        n: int,
        law: SoilParams,
        robot: RobotParams,
        info: dict[str, Any],
        q_ref: np.ndarray,
        terrain: Terrain | None = None,
    ) -> QuadrupedResult:
        """The first ``n`` samples as a :class:`~.results.QuadrupedResult` on the time grid ``t``.

        Parameters
        ----------
        t:
            Sample times [s].
        n:
            Number of samples to keep.
        law:
            The soil (its law is re-evaluated for the logged forces' flags).
        robot:
            The robot.
        info:
            Run information for the result.
        q_ref:
            Joint setpoints at the samples [rad], shape ``(n, 8)``.
        terrain:
            The floor (``None``: flat). On a terrain the logged foot forces are in each foot's
            local axes: ``friction_x/y`` along ``t1``/``t2`` (world x projected on the surface,
            ``n x t1``), ``normal`` and ``penetration`` along the local normal ``n``.
        """
        sl = slice(0, n)
        if terrain is None or terrain.is_flat:
            forces = foot_forces(law, robot.leg.foot_radius, self.foot_pos[sl], self.foot_vel[sl])
            # the forces actually applied (implicit: the law at the step's end velocity)
            forces["force"] = self.force[sl].copy()
            forces["normal"] = self.force[sl, :, 2].copy()
        else:
            forces = terrain_foot_forces(terrain, law, robot.leg.foot_radius, self.foot_pos[sl], self.foot_vel[sl])
            # the applied forces in each foot's local axes (t1, t2, n): friction_x/y along t1/t2
            local = np.einsum("...ij,...j->...i", forces.pop("frame"), self.force[sl])
            forces["force"] = local
            forces["normal"] = local[..., 2].copy()
        return QuadrupedResult.from_arrays(
            t=t,
            trunk=self.trunk[sl],
            q=self.q[sl],
            qd=self.qd[sl],
            tau=self.tau[sl],
            q_ref=q_ref,
            foot_pos=self.foot_pos[sl],
            foot_vel=self.foot_vel[sl],
            forces=forces,
            closure=self.closure[sl],
            momentum=self.momentum[sl],
            params=robot,
            info=info,
        )


class Termination:
    """The checks that end a run as failed, evaluated at each logged instant.

    In order: the integration blew up (MuJoCo's bad-acceleration warning, a
    non-finite position or foot force, or a generalized velocity vector longer than
    ``max_abs``: :attr:`~aquarom.results.Reason.BLOW_UP`), the
    trunk tilted beyond ``max_tilt_deg`` (``FELL_OVER``), a loop closure drifted
    beyond ``max_closure_error`` (``CONSTRAINT_VIOLATED``).
    """

    def __init__(self, physics: Physics, options: StepOptions) -> None:
        self.physics = physics
        self.options = options
        self.cos_tilt = math.cos(math.radians(options.max_tilt_deg))
        d = physics.data
        self._bad_qacc = d.warning[int(physics.mujoco.mjtWarning.mjWARN_BADQACC)]  # a live view of the counter
        self._qpos, self._qvel = d.qpos, d.qvel
        self._max_abs2 = options.max_abs**2

    def check(self, t: float, step: int, f_applied: np.ndarray, closure: np.ndarray) -> tuple[Reason, str] | None:
        """``(reason, what happened)`` if the run must stop at time ``t`` [s] (step ``step``), else ``None``.

        Parameters
        ----------
        t:
            Simulated time [s].
        step:
            Step number.
        f_applied:
            Soil forces on the feet over the last step [N] (checked for NaN and blow-up).
        closure:
            Loop-closure gap of each leg [m].
        """
        o = self.options
        q, v = self._qpos, self._qvel
        qq, vv, ff = float(q @ q), float(v @ v), float(np.vdot(f_applied, f_applied))  # NaN and inf propagate
        if self._bad_qacc.number or not (math.isfinite(qq) and math.isfinite(ff)):
            return Reason.BLOW_UP, f"integration blew up at t = {t:.4g} s (step {step}, dt = {o.dt:g} s)"
        if not vv <= self._max_abs2:
            return Reason.BLOW_UP, (
                f"integration blew up at t = {t:.4g} s (step {step}, dt = {o.dt:g} s): the generalized velocity "
                f"reached |qvel| = {math.sqrt(vv):.3g} (> max_abs = {o.max_abs:g})"
            )
        qx, qy = float(q[4]), float(q[5])
        if 1.0 - 2.0 * (qx * qx + qy * qy) < self.cos_tilt:  # trunk z axis against the world's
            return Reason.FELL_OVER, (
                f"the robot fell over at t = {t:.4g} s: the trunk tilted {self.physics.trunk_tilt_deg():.0f} deg "
                f"(> {o.max_tilt_deg:g} deg)"
            )
        if float(closure.max()) > o.max_closure_error:
            worst = int(np.argmax(closure))
            return Reason.CONSTRAINT_VIOLATED, (
                f"the loop closure of leg {LEG_NAMES[worst]} drifted {closure[worst]:.3g} m at t = {t:.4g} s "
                f"(> max_closure_error = {o.max_closure_error:g} m, dt = {o.dt:g} s)"
            )
        return None


@dataclass
class LoopOutcome:
    """What :func:`run_loop` did: the log, how far it got and why it stopped."""

    recorder: Recorder
    samples: int
    steps: int
    wall_time: float
    reason: Reason = Reason.SUCCESS
    message: str = ""
    loop: str = "python"  #: the loop that ran: "fused" or "python"


def run_loop(
    physics: Physics,
    controller: ServoController,
    kparams: Any,
    options: StepOptions,
    *,
    n_steps: int,
    log_every: int,
    backend: str = "compiled",
    progress: Callable[[float], None] | None = None,
    loop: str | None = None,
    terrain: Terrain | None = None,
) -> LoopOutcome:
    """Step ``physics`` ``n_steps`` times under ``controller``, logging every ``log_every`` steps.

    ``kparams`` is the run's :class:`~._kernels.KernelParams`; ``backend`` picks the kernels
    (:func:`~._kernels.step_kernels`). Stops early (with the reason) when a
    :class:`Termination` check fires.

    ``loop="fused"`` (the default with the compiled kernels): stretches of about 1% of the run
    (at most ~2000 steps) run in one compiled call (:func:`~._kernels.run_fused`: MuJoCo's C
    functions called from compiled code, the logging and the checks compiled too); Python reports
    progress, words a stop (the Python :class:`Termination` stays the authority) and takes Ctrl-C
    between them. ``"python"``: every step returns to Python (the previous loop; what the
    reference kernels always use, and the fallback when the engine's entry points cannot be bound,
    :func:`~._engine.engine_table`). Both make the same calls in the same order: the same
    results, bit for bit.

    Parameters
    ----------
    physics:
        The MuJoCo model and data.
    controller:
        The servo controller (setpoint table).
    kparams:
        The run's kernel parameters.
    options:
        Step size and termination limits.
    n_steps:
        Number of steps.
    log_every:
        Log a sample every this many steps [-].
    backend:
        ``"compiled"`` (numba) or ``"reference"`` (the same kernels run by the interpreter).
    progress:
        Called now and then with the fraction of the steps done [-] (0 to 1).
    loop:
        ``"fused"``, ``"python"`` or ``None`` (:data:`DEFAULT_LOOP`).
    terrain:
        The floor (:class:`~.terrain.Terrain`; ``None``: flat), packed after ``kparams``.
    """
    from ._kernels import N_PRE, RUN_CHECK, RUN_DONE, RUN_POST_FAILED, LoopArrays, run_fused, step_kernels

    mujoco = physics.mujoco
    m, d = physics.model, physics.data
    pre, post = step_kernels(backend)
    fc = kparams.pack(terrain)
    dense = kparams.solve < 0.5  # the dense solve reads mj_fullM's matrix, the sparse one MuJoCo's own
    arrays = LoopArrays(
        **physics.kernel_views(),
        **controller.kernel_arrays(),
        f_prev=np.zeros((4, 3)),
        in_contact=np.zeros(4, dtype=np.bool_),
        n_prev=np.zeros(4),
        tau=np.zeros(8),
        qpos_old=np.zeros(m.nq),
    )
    packed = tuple(arrays)  # a plain tuple: what the kernels index by their A_* constants
    packed_pre = packed[:N_PRE]  # the leading fields, all the pre-step kernel reads
    f_prev, tau, mfull, qpos, qvel = arrays.f_prev, arrays.tau, arrays.mfull, arrays.qpos, arrays.qvel
    recorder = Recorder(n_steps // log_every + 1, physics)
    stop = Termination(physics, options)
    step1, full_m, integrate = mujoco.mj_step1, mujoco.mj_fullM, mujoco.mj_integratePos
    dt = options.dt
    tick = max(1, n_steps // 100)
    reason, message = Reason.SUCCESS, ""
    k = 0
    i = -1
    loop = DEFAULT_LOOP if loop is None else loop
    if loop not in ("fused", "python"):
        raise ParameterError(f"loop = {loop!r} is not valid: must be 'fused' or 'python'")
    eng = None
    if loop == "fused" and backend == "compiled":
        from ._engine import engine_table

        eng = engine_table(physics)
    wall0 = time.perf_counter()
    try:
        if eng is not None:
            # fused: the steps, the logging and the checks in compiled code (run_fused), in chunks of
            # about a hundredth of the run; Python reports progress, words a stop and takes Ctrl-C between them
            rec = recorder.fused_arrays()
            lim = np.array([stop.cos_tilt, stop._max_abs2, options.max_closure_error, physics.mass])
            state = np.zeros(3, dtype=np.int64)
            # chunks: ~1% of the run, at most ~2000 steps (Ctrl-C waits for the chunk to end)
            chunk = log_every * max(1, min(tick, 2000) // log_every)
            i = 0
            step1(m, d)
            pre(0, fc, packed_pre)
            resume = False
            while True:
                i_was = i
                run_fused(i, k, i + chunk, n_steps, log_every, resume, fc, packed, packed_pre, eng, rec, lim, state)
                i, k, what = int(state[0]), int(state[1]), int(state[2])
                physics.advance_time(i - i_was, kparams.constraints)
                resume = False
                if what == RUN_POST_FAILED:
                    reason = Reason.BLOW_UP
                    message = f"the effective inertia lost positive definiteness at t = {i * dt:.4g} s"
                    break
                if what == RUN_CHECK:
                    why = stop.check(i * dt, i, f_prev, recorder.closure[k - 1])
                    if why is not None:
                        reason, message = why
                        break
                    resume = True  # a limit met to rounding only: the Python check is the authority
                    continue
                if progress is not None:  # the first call: after the first chunk (the kernels are loaded)
                    progress(i / n_steps)
                if what == RUN_DONE:
                    break
        else:
            for i in range(n_steps + 1):
                step1(m, d)
                pre(i, fc, packed_pre)
                if i % log_every == 0:
                    recorder.record(k, f_prev, tau)
                    k += 1  # only a whole sample counts: an interrupt inside record() drops the row
                    why = stop.check(i * dt, i, f_prev, recorder.closure[k - 1])
                    if why is not None:
                        reason, message = why
                        break
                if i == n_steps:
                    break
                physics.step2(kparams.constraints)
                if dense:
                    full_m(m, d, mfull)
                if not post(fc, packed, d.efc_J, d.efc_D, d.efc_aref, d.nefc):
                    reason = Reason.BLOW_UP
                    message = f"the effective inertia lost positive definiteness at t = {i * dt:.4g} s"
                    break
                integrate(m, qpos, qvel, dt)
                if progress is not None and i % tick == 0:
                    progress(i / n_steps)
    except KeyboardInterrupt:
        # Ctrl-C: keep what was computed (the samples logged so far), as a failed run that says so
        t_last = (k - 1) * log_every * dt if k else 0.0
        reason = Reason.INTERRUPTED
        message = f"interrupted at t = {t_last:.4g} s (step {max(i, 0)} of {n_steps}); {k} logged samples kept"
    wall = time.perf_counter() - wall0
    return LoopOutcome(recorder, k, i, wall, reason, message, "fused" if eng is not None else "python")
