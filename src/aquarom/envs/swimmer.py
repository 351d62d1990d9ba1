"""``TridentSwim-v0``: the N-link swimmer of :mod:`aquarom.swimmer` as a Gymnasium environment.

One step is one control period ``frame_dt`` [s] (default 0.04 s, the simulated time of one
``Swimmer-v5`` step), integrated by the compiled swimmer kernels
(:func:`aquarom.swimmer.kernels.driver.step_batch`) from the state the previous step left: stepping
``k`` times equals one simulation of the same piecewise input.

Action
    ``action_type="setpoint"`` (default): the joint setpoints [rad] (one per joint, head first, in
    ``[-pi/2, pi/2]``, the paper's range of motion), fed to the PD joints and the motor limit of
    the slender-cylinder (SC) model. ``interpolation="hold"`` holds the setpoint over the step;
    ``"linear"`` ramps from the previous step's setpoint to this one (the command's rate enters the
    PD damping term). The potential-flow (PF) model is kinematic (the joints *are* the command), so
    it needs ``"linear"`` (its default): a held setpoint would jump the joints and move nothing.
    ``action_type="torque"`` (SC only): the joint torque demands [N m] in ``+-stall_torque``, passed
    through the same torque-speed motor limit as the PD torque (``SwimmerParams.motor_model``),
    held over the step (``"linear"``: ramped from the previous step's demand, 0 after a reset);
    no PD law acts.
Observation (``Swimmer-v5``'s arrangement, ``qpos[2:]`` then ``qvel``)
    ``[theta_b, phi_1..phi_{N-1}, vx, vy, omega_b, phidot_1..phidot_{N-1}]``: the heading of the
    *central* link [rad] (``Swimmer-v5``: of the front link), joint angles [rad], the central link's
    centroid velocity in the world frame [m/s], its yaw rate [rad/s], joint rates [rad/s]; with
    ``exclude_current_positions_from_observation=False`` the centroid ``x, y`` [m] come first.
    SC: the model's state. PF: velocities of the body are the step's mean (displacement over
    ``frame_dt``), joint rates the command's.
Reward (``task``)
    ``"forward"``: ``forward_reward_weight * x_velocity - ctrl_cost_weight * sum(action**2)``
    (``Swimmer-v5``'s form and defaults 1.0 and 1e-4; ``x_velocity`` is the step's mean velocity;
    ``action`` is the action as applied, clipped to the action space: setpoints [rad] or torque
    demands [N m], the latter like ``Swimmer-v5``'s actuator torques).
    ``"heading"``: ``-heading_weight * |wrap(theta_b - target_heading)|`` minus the control cost.
    ``"point"``: ``point_weight * (d_before - d_after) / frame_dt`` minus the control cost, with
    ``d`` the distance [m] to ``target_point``; terminated when ``d < arrival_radius``.
    A failed integration terminates the episode with ``info["reason"]``.
``info``
    ``x_position``, ``y_position``, ``distance_from_origin``, ``x_velocity``, ``y_velocity``,
    ``reward_forward``, ``reward_ctrl`` as in ``Swimmer-v5``, plus ``energy_j`` (net joint work
    this step [J]; SC only: the kinematic PF model has no joint torques, so no key),
    ``joint_torque`` (per joint, the torque at the end of the step after the motor limit [N m];
    SC only), ``motor_limited`` (per joint, the motor limit active at the end of the step),
    ``heading_error`` [rad] (task ``"heading"``), ``distance_to_target`` [m] (task ``"point"``),
    ``reason`` (``"success"`` or the integration failure; single env only).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv

from ..errors import ParameterError
from ..integrate import Dopri5
from ..integrate.numba_settings import kernel
from ..results import Reason
from ..swimmer.kernels.layout import MOTOR_CODES, MOTOR_DC, MOTOR_SYMMETRIC
from ..swimmer.kinematics import chain_outputs
from ..swimmer.params import TRIDENT, SwimmerParams

__all__ = ["ENV_SOLVER", "TridentSwimEnv", "TridentSwimVector", "joint_torques"]

#: The environments' default integrator options: Dormand-Prince 5(4) at rtol 1e-3, atol 1e-7 (the
#: library's ``simulate`` keeps ``Dopri5()``, rtol 1e-6). An environment is a controller-design model:
#: over a 1000-step episode (40 s) of noisy rowing setpoints the centroid stays within 0.25 mm and the
#: heading within 5e-4 rad of a rtol 1e-10 run (measured 0.14 mm and 2.8e-4 rad;
#: ``benchmarks/envs_speed_swimmer.py`` prints the figure, ``tests/envs/test_swimmer_env_solver.py``
#: checks it), at about 28 vector-field evaluations per step against 58 at rtol 1e-6. Whatever the
#: solver, the environments' step chooses the first step after each motor-limit switch afresh
#: (:func:`aquarom.integrate.dopri5.set_fresh_after_cut`; ``simulate`` continues with the proposed
#: one): a held setpoint drives a motor into its limit and out again in most control periods, and the
#: proposal made before a switch is too long after it, so it was rejected and the steps that followed
#: ran close to the tolerance. Choosing afresh made the episode 3x more accurate than the previous
#: default (rtol 1e-4, continuing: 0.40 mm and 9.2e-4 rad) at 16 % fewer evaluations (27.7 against
#: 33.0 per step). Pass ``solver=Dopri5()`` (or tighter) for the library's accuracy.
ENV_SOLVER = Dopri5(rtol=1e-3, atol=1e-7)

_TASKS = ("forward", "heading", "point")
_HALF_PI = math.pi / 2


@kernel
def joint_torques(
    y: np.ndarray,
    command: np.ndarray,
    rate: np.ndarray,
    nq: int,
    stiffness: float,
    damping: float,
    stall_torque: float,
    no_load_speed: float,
    motor: int,
    torque: bool,
    out: np.ndarray,
) -> None:
    """The SC joint torques after the motor limit, at states ``y`` (the env's ``info["joint_torque"]``).

    Mirrors :func:`aquarom.swimmer.kinematics.motor_limits` applied to the PD torque (or to the
    torque demand), as the compiled joints compute them.

    Parameters
    ----------
    y: the SC states ``(n, n_states)`` [SI: m, rad, m/s, rad/s, J].
    command: the joint commands at the same time, ``(n, nj)``: setpoints [rad] or torque demands [N m].
    rate: the commanded rates ``(n, nj)`` [rad/s] (setpoints only; the PD damping's reference).
    nq: the number of generalised coordinates N + 2 [-].
    stiffness: PD stiffness [N m/rad].
    damping: PD damping [N m s/rad].
    stall_torque: motor stall torque [N m].
    no_load_speed: motor no-load speed [rad/s].
    motor: :data:`~aquarom.swimmer.kernels.layout.MOTOR_CODES` value [-].
    torque: whether ``command`` holds torque demands [-].
    out: output ``(n, nj)`` [N m].
    """
    for i in range(y.shape[0]):
        for j in range(nq - 3):
            w = y[i, nq + 3 + j]
            if torque:
                d = command[i, j]
            else:
                d = -stiffness * (y[i, 3 + j] - command[i, j]) - damping * (w - rate[i, j])
            if motor == MOTOR_DC:
                r = w / no_load_speed
                d = min(max(d, -stall_torque * (1.0 + r)), stall_torque * (1.0 - r))
            elif motor == MOTOR_SYMMETRIC:
                lim = max(0.0, stall_torque * (1.0 - abs(w) / no_load_speed))
                d = min(max(d, -lim), lim)
            out[i, j] = d


class _PostRows(NamedTuple):
    """Rows of the float block :func:`_post_step` fills (each row one ``info``/reward array)."""

    x_velocity: int
    y_velocity: int
    reward_forward: int
    reward_ctrl: int
    reward: int
    task_value: int  # heading error [rad] ("heading") or distance to the target [m] ("point")
    energy: int
    x_position: int
    y_position: int
    distance_from_origin: int


_POST = _PostRows(*range(len(_PostRows._fields)))
_N_POST = len(_POST)


@kernel
def _pre_step(
    action: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    u: np.ndarray,
    t: np.ndarray,
    dt: float,
    linear: bool,
    y: np.ndarray,
    e_col: int,
    a: np.ndarray,
    slope: np.ndarray,
    ppc: np.ndarray,
    ppk: np.ndarray,
    before: np.ndarray,
    w0: np.ndarray,
) -> None:
    """Before the compiled step: clip the actions, write each swimmer's input piece, keep the pose.

    Parameters
    ----------
    action: the actions ``(n, nj)``: setpoints [rad] or torque demands [N m].
    lo, hi: the action space's bounds ``(nj,)`` [rad or N m].
    u: the previous step's commands ``(n, nj)`` [rad or N m].
    t: each swimmer's time [s].
    dt: the control period [s].
    linear: ramp from ``u`` (True) or hold (False) [-].
    y: the states ``(n, n_states)`` [SI].
    e_col: the net-work state's column (SC), or -1 [-].
    a: output, the clipped actions ``(n, nj)`` [rad or N m] (NaN stays NaN).
    slope: output, the commands' rates ``(n, nj)`` [rad/s or N m/s] (0 on a hold).
    ppc, ppk: output, each swimmer's one-piece input: coefficients [rad, rad/s] and knots [s].
    before: output, ``x, y, theta`` before the step ``(n, 3)`` [m, m, rad].
    w0: output, the net joint work before the step [J] (SC).
    """
    for i in range(action.shape[0]):
        for j in range(action.shape[1]):
            x = action[i, j]
            if x < lo[j]:
                x = lo[j]
            elif x > hi[j]:
                x = hi[j]
            a[i, j] = x
            if linear:
                r = (x - u[i, j]) / dt
                slope[i, j] = r
                ppc[i, j, 0, 0] = u[i, j]
                ppc[i, j, 0, 1] = r
            else:
                slope[i, j] = 0.0
                ppc[i, j, 0, 0] = x
        ppk[i, 0] = t[i]
        ppk[i, 1] = t[i] + dt
        for k in range(3):
            before[i, k] = y[i, k]
        if e_col >= 0:
            w0[i] = y[i, e_col]


@kernel
def _post_step(
    y: np.ndarray,
    before: np.ndarray,
    w0: np.ndarray,
    a: np.ndarray,
    slope: np.ndarray,
    active: np.ndarray,
    dt: float,
    e_col: int,
    nq: int,
    w_fwd: float,
    w_ctrl: float,
    task: int,
    target_heading: float,
    tpx: float,
    tpy: float,
    arrival_radius: float,
    w_heading: float,
    w_point: float,
    status: np.ndarray,
    modes: np.ndarray,
    stiffness: float,
    damping: float,
    stall_torque: float,
    no_load_speed: float,
    motor: int,
    torque: bool,
    t: np.ndarray,
    u: np.ndarray,
    rate: np.ndarray,
    vel: np.ndarray,
    F: np.ndarray,
    B: np.ndarray,
    limited: np.ndarray,
    tau: np.ndarray,
) -> None:
    """After the compiled step: the swimmers' clocks and commands, rewards, terminations and ``info``.

    Parameters
    ----------
    y, before, w0: the states after the step [SI], the pose [m, m, rad] and net work [J] before it.
    a, slope: the applied actions [rad or N m] and their rates [rad/s or N m/s] ``(n, nj)``.
    active: which swimmers stepped [-] (the others, being reset, get reward 0 and are not terminated).
    dt: the control period [s].
    e_col: the net-work state's column (SC), or -1 (PF) [-].
    nq: the number of generalised coordinates N + 2 [-].
    w_fwd, w_ctrl: the forward reward's weight [1/(m/s)] and the control cost's [1/rad^2 or 1/(N m)^2].
    task: 0 forward, 1 heading, 2 point [-].
    target_heading: the heading task's target [rad].
    tpx, tpy: the point task's target [m].
    arrival_radius: the point task's arrival distance [m].
    w_heading, w_point: the heading task's weight [1/rad] and the point task's [1/(m/s)].
    status: each swimmer's integration status [-] (0 success).
    modes: each joint's motor-limit branch ``(n, >= nj)`` [-].
    stiffness, damping, stall_torque, no_load_speed, motor, torque: as for :func:`joint_torques`.
    t, u, rate, vel: updated in place for the active swimmers: time [s], command [rad or N m],
        command rate [rad/s or N m/s], the step's mean body velocity [m/s, m/s, rad/s].
    F: output ``(len(_POST), n)``: the rows of :data:`_POST` (SI).
    B: output ``(2, n)`` bool: integration ok, terminated.
    limited: output ``(n, nj)`` bool: the motor limit active at the end of the step.
    tau: output ``(n, nj)``: the joint torques after the motor limit [N m] (SC; untouched for PF).
    """
    n, nj = a.shape
    two_pi = 2.0 * math.pi
    for i in range(n):
        vx = (y[i, 0] - before[i, 0]) / dt
        vy = (y[i, 1] - before[i, 1]) / dt
        if active[i] != 0:
            t[i] = t[i] + dt
            for j in range(nj):
                u[i, j] = a[i, j]
                rate[i, j] = slope[i, j]
            vel[i, 0] = vx
            vel[i, 1] = vy
            vel[i, 2] = (y[i, 2] - before[i, 2]) / dt
        c = 0.0
        for j in range(nj):
            c += a[i, j] * a[i, j]
            limited[i, j] = modes[i, j] != 0
        ctrl = w_ctrl * c
        fwd = w_fwd * vx
        ok = status[i] == 0
        F[_POST.x_velocity, i] = vx
        F[_POST.y_velocity, i] = vy
        F[_POST.reward_forward, i] = fwd
        F[_POST.reward_ctrl, i] = -ctrl
        term = not ok
        if task == 0:
            F[_POST.reward, i] = fwd - ctrl
            F[_POST.task_value, i] = 0.0
        elif task == 1:
            herr = (y[i, 2] - target_heading + math.pi) % two_pi - math.pi  # wrapped to [-pi, pi)
            F[_POST.task_value, i] = herr
            F[_POST.reward, i] = -w_heading * abs(herr) - ctrl
        else:
            d0 = math.hypot(before[i, 0] - tpx, before[i, 1] - tpy)
            d1 = math.hypot(y[i, 0] - tpx, y[i, 1] - tpy)
            F[_POST.task_value, i] = d1
            F[_POST.reward, i] = w_point * (d0 - d1) / dt - ctrl
            term = term or d1 < arrival_radius
        F[_POST.energy, i] = y[i, e_col] - w0[i] if e_col >= 0 else 0.0
        F[_POST.x_position, i] = y[i, 0]
        F[_POST.y_position, i] = y[i, 1]
        F[_POST.distance_from_origin, i] = math.hypot(y[i, 0], y[i, 1])
        B[0, i] = ok
        if active[i] == 0:  # a sub-environment being reset: no reward, not terminated
            F[_POST.reward, i] = 0.0
            term = False
        B[1, i] = term
    if e_col >= 0:
        joint_torques(y, a, slope, nq, stiffness, damping, stall_torque, no_load_speed, motor, torque, tau)


class _Core:
    """``n`` swimmers stepped together by one kernel call (the single env is ``n = 1``)."""

    def __init__(
        self,
        n: int,
        params: SwimmerParams,
        model: str,
        frame_dt: float,
        interpolation: str | None,
        action_type: str,
        task: str,
        forward_reward_weight: float,
        ctrl_cost_weight: float,
        reset_noise_scale: float,
        exclude_current_positions_from_observation: bool,
        target_heading: float,
        target_point: tuple[float, float],
        arrival_radius: float,
        heading_weight: float,
        point_weight: float,
        solver: Dopri5 | None,
    ) -> None:
        from ..swimmer.kernels.layout import MODEL_CODES, PARAM, n_states, pack_params
        from ..swimmer.simulate import _check_model, _driver

        if not isinstance(params, SwimmerParams):
            raise ParameterError(f"params must be a SwimmerParams, got {type(params).__name__}")
        model = _check_model(model)
        if action_type not in ("setpoint", "torque"):
            raise ParameterError(f"action_type must be 'setpoint' or 'torque', got {action_type!r}")
        if action_type == "torque" and model == "pf":
            raise ParameterError(
                "action_type='torque' needs model='sc' (the potential-flow model is kinematic: its joints "
                "follow the command, no torque acts); use model='sc' or action_type='setpoint'"
            )
        if interpolation is None:
            interpolation = "linear" if model == "pf" else "hold"
        if interpolation not in ("hold", "linear"):
            raise ParameterError(f"interpolation must be 'hold' or 'linear', got {interpolation!r}")
        if model == "pf" and interpolation == "hold":
            raise ParameterError(
                "model='pf' needs interpolation='linear' (a kinematic swimmer does not move on a hold)"
            )
        if task not in _TASKS:
            raise ParameterError(f"task must be one of {', '.join(_TASKS)}, got {task!r}")
        if not (isinstance(frame_dt, (int, float)) and math.isfinite(frame_dt) and 1e-4 <= frame_dt <= 10.0):
            raise ParameterError(f"frame_dt must be in [1e-4, 10] s, got {frame_dt!r}")
        for name, v in (
            ("reset_noise_scale", reset_noise_scale),
            ("ctrl_cost_weight", ctrl_cost_weight),
            ("arrival_radius", arrival_radius),
        ):
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(f"{name} must be finite and >= 0, got {v!r}")
        self.n = n
        self.params = params
        self.model = model
        self.code = MODEL_CODES[model]
        self.dt = float(frame_dt)
        self.linear = interpolation == "linear"
        self.task = task
        self.action_type = action_type
        self.torque = action_type == "torque"
        self.w_fwd = float(forward_reward_weight)
        self.w_ctrl = float(ctrl_cost_weight)
        self.noise = float(reset_noise_scale)
        self.exclude = bool(exclude_current_positions_from_observation)
        self.target_heading = float(target_heading)
        self.target_point = np.asarray(target_point, dtype=float).reshape(2)
        self.arrival_radius = float(arrival_radius)
        self.w_heading = float(heading_weight)
        self.w_point = float(point_weight)
        self.opts = solver if solver is not None else ENV_SOLVER
        self.K = _driver()
        N = params.n_links
        self.nj = nj = N - 1
        self.nq = N + 2
        self.ns = n_states(model, N)
        self.P = np.tile(pack_params(params, model), (n, 1))
        if self.torque:
            self.P[:, PARAM.torque_command] = 1.0
        self.G = np.zeros((n, nj, 12))
        self.G[:, :, 0] = 2.0  # KIND_PPOLY
        self.G[:, :, 1] = np.arange(nj)
        self.G[:, :, 4] = 1.0
        self.G[:, :, 5] = 1.0  # linear pieces: selected by the segment
        self.G[:, :, 6] = 2.0
        self.G[:, :, 8] = 1.0
        self.ppk = np.zeros((n, 2))
        self.ppc = np.zeros((n, nj, 1, 4))
        self.y = np.zeros((n, self.ns))
        self.t = np.zeros(n)
        self.u = np.zeros((n, nj))  # the last setpoint [rad]
        self.rate = np.zeros((n, nj))  # the last command rate [rad/s] (PF observation)
        self.vel = np.zeros((n, 3))  # PF: the last step's mean body velocity
        self.status = np.zeros(n, dtype=np.int64)
        self._before = np.zeros((n, 3))  # scratch: x, y, theta before the step [m, m, rad]
        self._w0 = np.zeros(n)  # scratch: net joint work before the step [J]
        self.e_col = 2 * self.nq + 1 if model == "sc" else -1  # the net-work state's column (SC)
        self.motor = MOTOR_CODES[params.motor_model]
        self.fresh_after_cut = True  # the first step after a motor-limit switch chosen afresh (ENV_SOLVER)
        self._no_torque = np.zeros((n, nj))
        self.info = np.zeros((n, 6))
        self.modes = np.zeros((n, max(nj, 1)), dtype=np.int64)
        self.active = np.ones(n, dtype=np.int64)
        self.pool: Any = None
        self.bounds: list[tuple[int, int]] = []
        self.obs_dim = 2 * self.nq - (2 if self.exclude else 0)
        hi = np.full(nj, params.stall_torque if self.torque else _HALF_PI, dtype=np.float64)
        self.a_hi = hi
        self.a_lo = -hi
        self.action_space = spaces.Box(-hi, hi, dtype=np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(self.obs_dim,), dtype=np.float64)

    def use_threads(self, threads: int) -> None:
        """Step the swimmers in ``threads`` chunks on a thread pool (the kernel releases the GIL)."""
        from concurrent.futures import ThreadPoolExecutor

        if threads > 1 and self.n > 1:
            k = -(-self.n // threads)
            self.bounds = [(lo, min(self.n, lo + k)) for lo in range(0, self.n, k)]
            self.pool = ThreadPoolExecutor(max_workers=threads)

    def reset_one(self, i: int, rng: np.random.Generator, joint_angles: Any = None) -> None:
        """Swimmer ``i`` at the origin, heading 0, at rest, joints at ``joint_angles`` (default 0) plus noise."""
        q0 = np.zeros(self.nj) if joint_angles is None else np.asarray(joint_angles, dtype=float).reshape(self.nj)
        if self.noise > 0:
            q0 = q0 + rng.uniform(-self.noise, self.noise, self.nj)
        self.y[i] = 0.0
        if self.model == "sc":
            self.y[i, 3 : 3 + self.nj] = q0
        self.t[i] = 0.0
        self.u[i] = 0.0 if self.torque else q0
        self.rate[i] = 0.0
        self.vel[i] = 0.0
        self.modes[i] = 0
        self.status[i] = 0

    def joints(self) -> np.ndarray:
        """Joint angles [rad] ``(n, nj)``."""
        if self.model == "sc":
            return self.y[:, 3 : 3 + self.nj]
        return self.u

    def obs(self) -> np.ndarray:
        """Observations ``(n, obs_dim)`` (layout in the module docstring)."""
        lo = 2 if self.exclude else 0
        if self.model == "sc":  # the state starts [q, qdot]: a copy of one slice
            return self.y[:, lo : 2 * self.nq].copy()
        o = np.concatenate([self.y[:, :3], self.u, self.vel, self.rate], axis=1)
        return o[:, lo:] if lo else o

    def step(self, action: np.ndarray, active: np.ndarray) -> dict[str, np.ndarray]:
        """Advance the active swimmers one control period under ``action`` ``(n, nj)`` [rad]."""
        n, nj = self.n, self.nj
        a = np.empty((n, nj))
        slope = np.empty((n, nj))
        before = self._before
        w0 = self._w0
        _pre_step(
            action.reshape(n, nj),
            self.a_lo,
            self.a_hi,
            self.u,
            self.t,
            self.dt,
            self.linear,
            self.y,
            self.e_col,
            a,
            slope,
            self.ppc,
            self.ppk,
            before,
            w0,
        )
        if self.pool is None or n < 2:
            self._kernel_step(0, n, active)
        else:
            # one chunk on this thread, the others on the pool (the kernel releases the GIL)
            futures = [self.pool.submit(self._kernel_step, lo, hi, active) for lo, hi in self.bounds[1:]]
            self._kernel_step(self.bounds[0][0], self.bounds[0][1], active)
            for f in futures:
                f.result()
        F = np.empty((_N_POST, n))
        B = np.empty((2, n), dtype=np.bool_)
        limited = np.empty((n, nj), dtype=np.bool_)
        torque = np.empty((n, nj)) if self.e_col >= 0 else self._no_torque
        p = self.params
        _post_step(
            self.y,
            before,
            w0,
            a,
            slope,
            active,
            self.dt,
            self.e_col,
            self.nq,
            self.w_fwd,
            self.w_ctrl,
            _TASKS.index(self.task),
            self.target_heading,
            self.target_point[0],
            self.target_point[1],
            self.arrival_radius,
            self.w_heading,
            self.w_point,
            self.status,
            self.modes,
            p.stiffness,
            p.damping,
            p.stall_torque,
            p.no_load_speed,
            self.motor,
            self.torque,
            self.t,
            self.u,
            self.rate,
            self.vel,
            F,
            B,
            limited,
            torque,
        )
        out = {
            "x_position": F[_POST.x_position],
            "y_position": F[_POST.y_position],
            "distance_from_origin": F[_POST.distance_from_origin],
            "x_velocity": F[_POST.x_velocity],
            "y_velocity": F[_POST.y_velocity],
            "reward_forward": F[_POST.reward_forward],
            "reward_ctrl": F[_POST.reward_ctrl],
            "motor_limited": limited,
            "ok": B[0],
            "reward": F[_POST.reward],
            "terminated": B[1],
        }
        if self.task == "heading":
            out["heading_error"] = F[_POST.task_value]
        elif self.task == "point":
            out["distance_to_target"] = F[_POST.task_value]
        if self.e_col >= 0:
            out["energy_j"] = F[_POST.energy]
            out["joint_torque"] = torque
        return out

    def _kernel_step(self, lo: int, hi: int, active: np.ndarray) -> None:
        """The compiled step of swimmers ``lo:hi`` (the whole batch, or one thread's chunk)."""
        o = self.opts
        whole = lo == 0 and hi == self.n

        def part(x: np.ndarray) -> np.ndarray:
            return x if whole else x[lo:hi]

        self.K.step_batch(
            self.code,
            part(self.P),
            part(self.G),
            part(self.ppk),
            part(self.ppc),
            part(active),
            part(self.t),
            self.dt,
            part(self.y),
            o.rtol,
            o.atol,
            o.first_step,
            o.max_step,
            o.max_steps,
            o.max_abs,
            part(self.status),
            part(self.info),
            part(self.modes),
            self.fresh_after_cut,
        )


def _reason_text(code: int) -> str:
    return "success" if code == int(Reason.SUCCESS) else Reason(code).name.lower()


class TridentSwimEnv(gymnasium.Env):
    """The Trident N-link swimmer as a Gymnasium environment (``aquarom/TridentSwim-v0``).

    Spaces, reward and ``info`` are described in :mod:`aquarom.envs.swimmer`.

    Parameters
    ----------
    params:
        Robot and fluid parameters (default :data:`~aquarom.swimmer.TRIDENT`, Table I).
    model:
        ``"sc"`` slender cylinder (default) or ``"pf"`` potential flow.
    frame_dt:
        Control period [s] (default 0.04, ``Swimmer-v5``'s simulated time per step).
    interpolation:
        ``"hold"`` (SC default) or ``"linear"`` (PF default): the setpoint over a step.
    action_type:
        ``"setpoint"`` (joint setpoints [rad]) or ``"torque"`` (joint torque demands [N m] through the
        motor limit; SC only).
    task:
        ``"forward"``, ``"heading"`` or ``"point"``.
    forward_reward_weight:
        Weight of the forward velocity [s/m] (``Swimmer-v5``: 1.0).
    ctrl_cost_weight:
        Weight of ``sum(action**2)`` [1/rad^2, or 1/(N m)^2 for torques] (``Swimmer-v5``: 1e-4).
    reset_noise_scale:
        Half-width of the uniform noise on the initial joint angles [rad] (``Swimmer-v5``: 0.1).
    exclude_current_positions_from_observation:
        Leave ``x, y`` out of the observation (``Swimmer-v5``: True).
    target_heading:
        Commanded heading of the ``"heading"`` task [rad].
    target_point:
        Target ``(x, y)`` of the ``"point"`` task [m].
    arrival_radius:
        Distance [m] to the target below which the ``"point"`` task terminates.
    heading_weight:
        Weight of the heading error [1/rad].
    point_weight:
        Weight of the distance decrease rate [s/m].
    solver:
        Integrator options (default :data:`ENV_SOLVER`: ``Dopri5(rtol=1e-3, atol=1e-7)``, within
        0.25 mm and 5e-4 rad of a tight solver over a 1000-step episode; ``Dopri5()`` for rtol 1e-6).
    render_mode:
        ``None`` or ``"rgb_array"``: :meth:`render` returns a ``(height, width, 3)`` uint8 frame of
        the links and the path of the central link so far (drawn by
        :func:`aquarom.swimmer.plots.draw_chain`; matplotlib is imported on the first frame).
    width:
        Frame width [px] (``Swimmer-v5``: 480).
    height:
        Frame height [px] (``Swimmer-v5``: 480).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self,
        params: SwimmerParams = TRIDENT,
        model: str = "sc",
        frame_dt: float = 0.04,
        interpolation: str | None = None,
        action_type: str = "setpoint",
        task: str = "forward",
        forward_reward_weight: float = 1.0,
        ctrl_cost_weight: float = 1e-4,
        reset_noise_scale: float = 0.1,
        exclude_current_positions_from_observation: bool = True,
        target_heading: float = _HALF_PI,
        target_point: tuple[float, float] = (0.3, 0.0),
        arrival_radius: float = 0.02,
        heading_weight: float = 1.0,
        point_weight: float = 1.0,
        solver: Dopri5 | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ParameterError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        for name, v in (("width", width), ("height", height)):
            if not (isinstance(v, int) and 16 <= v <= 4096):
                raise ParameterError(f"{name} must be an int in [16, 4096] px, got {v!r}")
        self.render_mode = render_mode
        self.width = width
        self.height = height
        self._trail: list[tuple[float, float]] = []
        self._c = _Core(
            1,
            params,
            model,
            frame_dt,
            interpolation,
            action_type,
            task,
            forward_reward_weight,
            ctrl_cost_weight,
            reset_noise_scale,
            exclude_current_positions_from_observation,
            target_heading,
            target_point,
            arrival_radius,
            heading_weight,
            point_weight,
            solver,
        )
        self.action_space = self._c.action_space
        self.observation_space = self._c.observation_space
        self.frame_dt = self._c.dt
        self._one = np.ones(1, dtype=np.int64)

    @property
    def dt(self) -> float:
        """Simulated time per step [s] (``Swimmer-v5``'s ``dt``)."""
        return self._c.dt

    @property
    def state(self) -> np.ndarray:
        """The model's state (SI; a copy; see :mod:`aquarom.swimmer.kernels`)."""
        return self._c.y[0].copy()

    @property
    def time(self) -> float:
        """Simulated time since the reset [s]."""
        return float(self._c.t[0])

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start at the origin, heading 0, at rest; ``options={"joint_angles": [...]}`` [rad] sets the joints."""
        super().reset(seed=seed)
        ja = (options or {}).get("joint_angles")
        self._c.reset_one(0, self.np_random, ja)
        y = self._c.y[0]
        info = {"x_position": float(y[0]), "y_position": float(y[1]), "distance_from_origin": 0.0}
        self._trail = [(float(y[0]), float(y[1]))]
        return self._c.obs()[0].copy(), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One control period under the joint setpoints ``action`` [rad] (or torque demands [N m])."""
        c = self._c
        r = c.step(np.asarray(action, dtype=np.float64), self._one)
        y = c.y[0]
        x, yy = float(y[0]), float(y[1])
        info: dict[str, Any] = {
            "x_position": x,
            "y_position": yy,
            "distance_from_origin": math.hypot(x, yy),
        }
        for k, v in r.items():
            if k in ("motor_limited", "joint_torque"):
                info[k] = v[0].copy()
            elif k not in info and k not in ("reward", "terminated", "ok"):
                info[k] = float(v[0])
        st = int(c.status[0])
        info["reason"] = "success" if st == 0 else _reason_text(st)
        if self.render_mode is not None:
            self._trail.append((x, yy))
        return c.obs()[0], float(r["reward"][0]), bool(r["terminated"][0]), False, info

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """The current frame, ``(height, width, 3)`` uint8 (``render_mode="rgb_array"``; else ``None``)."""
        if self.render_mode != "rgb_array":
            return None
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        from ..plotting import subplots
        from ..swimmer.plots import draw_chain

        c = self._c
        p = c.params
        q = np.concatenate([c.y[0, :3], c.joints()[0]])[None, :]
        ch = chain_outputs(p, q)
        lx, ly, th = ch["link_x"][0], ch["link_y"][0], ch["link_theta"][0]
        tr = np.asarray(self._trail) if self._trail else np.zeros((1, 2))
        xs = np.concatenate([tr[:, 0], lx])
        ys = np.concatenate([tr[:, 1], ly])
        if c.task == "point":
            xs = np.append(xs, c.target_point[0])
            ys = np.append(ys, c.target_point[1])
        half = 0.5 * max(xs.max() - xs.min(), ys.max() - ys.min()) + p.link_length * (p.n_links / 2 + 0.5)
        cx, cy = 0.5 * (xs.max() + xs.min()), 0.5 * (ys.max() + ys.min())
        dpi = 80
        fig, ax = subplots(figsize=(self.width / dpi, self.height / dpi), dpi=dpi)
        canvas = FigureCanvasAgg(fig)
        ax.set_xlim(100 * (cx - half), 100 * (cx + half))
        ax.set_ylim(100 * (cy - half), 100 * (cy + half))
        ax.set_aspect("equal", adjustable="box")
        ax.plot(100 * tr[:, 0], 100 * tr[:, 1], "k-", lw=1)
        if c.task == "point":
            ax.plot([100 * c.target_point[0]], [100 * c.target_point[1]], "x", color="C2", ms=10)
        draw_chain(ax, lx, ly, th, p.link_length, p.base_link)
        ax.set_xlabel("x [cm]")
        ax.set_ylabel("y [cm]")
        ax.set_title(f"{c.model.upper()} t = {self.time:5.2f} s", fontsize=9)
        canvas.draw()
        frame = np.asarray(canvas.buffer_rgba())[:, :, :3]
        out = np.full((self.height, self.width, 3), 255, dtype=np.uint8)
        h, w = min(self.height, frame.shape[0]), min(self.width, frame.shape[1])
        out[:h, :w] = frame[:h, :w]
        return out


class TridentSwimVector(VectorEnv):
    """``num_envs`` Trident swimmers stepped by one call of the compiled batch kernel.

    Autoreset is Gymnasium's ``NEXT_STEP``: the step after a sub-environment terminated or was
    truncated resets it (its reward 0, not terminated, not truncated) and ignores its action.
    ``reset(seed=s)`` seeds sub-environment ``i`` with ``s + i`` (as ``SyncVectorEnv`` does).

    Parameters
    ----------
    num_envs:
        Number of swimmers [-].
    max_episode_steps:
        Steps after which an episode is truncated [-] (``None``: never; the registered single
        environment uses 1000 like ``Swimmer-v5``).
    threads:
        Threads that share the batch [-] (default 1; the compiled kernel releases the GIL, so 2 on
        2 free cores nearly halves the step time; results are the same).
    kwargs:
        As for :class:`TridentSwimEnv` (units there).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self, num_envs: int = 1, max_episode_steps: int | None = 1000, threads: int = 1, **kwargs: Any
    ) -> None:
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ParameterError(f"num_envs must be an int >= 1, got {num_envs!r}")
        if not isinstance(threads, int) or not 1 <= threads <= 256:
            raise ParameterError(f"threads must be an int in [1, 256], got {threads!r}")
        if kwargs.pop("render_mode", None) is not None:
            raise ParameterError("render_mode must be None for the vector environment (render a single TridentSwimEnv)")
        single = TridentSwimEnv(**kwargs)  # checks the arguments
        sc = single._c
        self._c = _Core(
            num_envs,
            sc.params,
            sc.model,
            sc.dt,
            "linear" if sc.linear else "hold",
            sc.action_type,
            sc.task,
            sc.w_fwd,
            sc.w_ctrl,
            sc.noise,
            sc.exclude,
            sc.target_heading,
            tuple(sc.target_point),
            sc.arrival_radius,
            sc.w_heading,
            sc.w_point,
            sc.opts,
        )
        self._c.use_threads(threads)
        self.num_envs = num_envs
        self.max_episode_steps = max_episode_steps
        self.render_mode = None
        self.single_action_space = single.action_space
        self.single_observation_space = single.observation_space
        self.action_space = gymnasium.vector.utils.batch_space(self.single_action_space, num_envs)
        self.observation_space = gymnasium.vector.utils.batch_space(self.single_observation_space, num_envs)
        self._rngs = [np.random.default_rng() for _ in range(num_envs)]
        self._steps = np.zeros(num_envs, dtype=np.int64)
        self._autoreset = np.zeros(num_envs, dtype=bool)

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every sub-environment (``seed``: an int ``s`` gives sub-environment ``i`` the seed ``s + i``)."""
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ParameterError(f"seed must have {self.num_envs} entries, got {len(seeds)}")
        ja = (options or {}).get("joint_angles")
        for i, s in enumerate(seeds):
            if s is not None or seed is None and not hasattr(self, "_seeded"):
                self._rngs[i], _ = seeding.np_random(s)
            self._c.reset_one(i, self._rngs[i], ja)
        self._seeded = True
        self._steps[:] = 0
        self._autoreset[:] = False
        return self._c.obs().copy(), {}

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One control period for every sub-environment (``NEXT_STEP`` autoreset)."""
        c = self._c
        resetting = self._autoreset  # rebound, never written in place, by this step
        any_reset = bool(resetting.any())
        if any_reset:
            for i in np.flatnonzero(resetting).tolist():
                c.reset_one(i, self._rngs[i])
            active = (~resetting).astype(np.int64)
        else:
            active = c.active  # all ones, never written
        r = c.step(np.asarray(actions, dtype=np.float64), active)
        self._steps += 1
        if any_reset:
            self._steps[resetting] = 0
        terminated = r.pop("terminated")  # False for the sub-environments being reset
        reward = r.pop("reward")  # 0 for them
        r.pop("ok")
        if self.max_episode_steps is not None:
            truncated = (self._steps >= self.max_episode_steps) & ~terminated
            if any_reset:
                truncated &= ~resetting
            self._autoreset = terminated | truncated
        else:
            truncated = np.zeros(self.num_envs, dtype=bool)
            self._autoreset = terminated.copy()
        info = r
        return c.obs(), reward, terminated, truncated, info
