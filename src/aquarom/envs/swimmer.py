"""``TridentSwim-v0``: the N-link swimmer of :mod:`aquarom.swimmer` as a Gymnasium environment.

One step is one control period ``frame_dt`` [s] (default 0.04 s, the simulated time of one
``Swimmer-v5`` step), integrated by the compiled swimmer kernels
(:func:`aquarom.swimmer.kernels.driver.step_batch`) from the state the previous step left: stepping
``k`` times equals one simulation of the same piecewise input.

Action
    The joint setpoints [rad] (one per joint, head first, in ``[-pi/2, pi/2]``, the paper's range of
    motion), fed to the PD joints and the motor limit of the slender-cylinder (SC) model.
    ``interpolation="hold"`` holds the setpoint over the step; ``"linear"`` ramps from the
    previous step's setpoint to this one (the command's rate enters the PD damping term). The
    potential-flow (PF) model is kinematic (the joints *are* the command), so it needs
    ``"linear"`` (its default): a held setpoint would jump the joints and move nothing.
Observation (``Swimmer-v5``'s arrangement, ``qpos[2:]`` then ``qvel``)
    ``[theta_b, phi_1..phi_{N-1}, vx, vy, omega_b, phidot_1..phidot_{N-1}]``: the heading of the
    *central* link [rad] (``Swimmer-v5``: of the front link), joint angles [rad], the central link's
    centroid velocity in the world frame [m/s], its yaw rate [rad/s], joint rates [rad/s]; with
    ``exclude_current_positions_from_observation=False`` the centroid ``x, y`` [m] come first.
    SC: the model's state. PF: velocities of the body are the step's mean (displacement over
    ``frame_dt``), joint rates the command's.
Reward (``task``)
    ``"forward"``: ``forward_reward_weight * x_velocity - ctrl_cost_weight * sum(action**2)``
    (``Swimmer-v5``'s form and defaults 1.0 and 1e-4; ``x_velocity`` is the step's mean velocity).
    ``"heading"``: ``-heading_weight * |wrap(theta_b - target_heading)|`` minus the control cost.
    ``"point"``: ``point_weight * (d_before - d_after) / frame_dt`` minus the control cost, with
    ``d`` the distance [m] to ``target_point``; terminated when ``d < arrival_radius``.
    A failed integration terminates the episode with ``info["reason"]``.
``info``
    ``x_position``, ``y_position``, ``distance_from_origin``, ``x_velocity``, ``y_velocity``,
    ``reward_forward``, ``reward_ctrl`` as in ``Swimmer-v5``, plus ``energy_j`` (net joint work
    this step [J]; SC only: the kinematic PF model has no joint torques, so no key),
    ``motor_limited`` (per joint, the motor limit active at the end of the step),
    ``heading_error`` [rad] (task ``"heading"``), ``distance_to_target`` [m] (task ``"point"``),
    ``reason`` (``"success"`` or the integration failure; single env only).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv

from ..errors import ParameterError
from ..integrate import Dopri5
from ..results import Reason
from ..swimmer.params import TRIDENT, SwimmerParams

__all__ = ["TridentSwimEnv", "TridentSwimVector"]

_TASKS = ("forward", "heading", "point")
_HALF_PI = math.pi / 2


def _wrap(a: np.ndarray | float) -> Any:
    """Angle wrapped to ``[-pi, pi)`` [rad]."""
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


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
        from ..swimmer.kernels.layout import MODEL_CODES, n_states, pack_params
        from ..swimmer.simulate import _check_model, _driver

        if not isinstance(params, SwimmerParams):
            raise ParameterError(f"params must be a SwimmerParams, got {type(params).__name__}")
        model = _check_model(model)
        if action_type == "torque":
            raise ParameterError(
                "action_type='torque' is not available yet (the compiled kernels take joint setpoints only); "
                "use action_type='setpoint'"
            )
        if action_type != "setpoint":
            raise ParameterError(f"action_type must be 'setpoint', got {action_type!r}")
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
        self.w_fwd = float(forward_reward_weight)
        self.w_ctrl = float(ctrl_cost_weight)
        self.noise = float(reset_noise_scale)
        self.exclude = bool(exclude_current_positions_from_observation)
        self.target_heading = float(target_heading)
        self.target_point = np.asarray(target_point, dtype=float).reshape(2)
        self.arrival_radius = float(arrival_radius)
        self.w_heading = float(heading_weight)
        self.w_point = float(point_weight)
        self.opts = solver if solver is not None else Dopri5()
        self.K = _driver()
        N = params.n_links
        self.nj = nj = N - 1
        self.nq = N + 2
        self.ns = n_states(model, N)
        self.P = np.tile(pack_params(params, model), (n, 1))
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
        self.info = np.zeros((n, 6))
        self.modes = np.zeros((n, max(nj, 1)), dtype=np.int64)
        self.active = np.ones(n, dtype=np.int64)
        self._zero = np.zeros((n, nj))
        self.pool: Any = None
        self.bounds: list[tuple[int, int]] = []
        self.obs_dim = 2 * self.nq - (2 if self.exclude else 0)
        hi = np.full(nj, _HALF_PI, dtype=np.float64)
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
        self.u[i] = q0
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

    def step(self, action: np.ndarray, active: np.ndarray, all_active: bool) -> dict[str, np.ndarray]:
        """Advance the active swimmers one control period under ``action`` ``(n, nj)`` [rad]."""
        a = np.clip(action.reshape(self.n, self.nj), -_HALF_PI, _HALF_PI)
        dt = self.dt
        t0 = self.t
        if self.linear:
            slope = (a - self.u) / dt
            self.ppc[:, :, 0, 0] = self.u
            self.ppc[:, :, 0, 1] = slope
        else:
            slope = self._zero
            self.ppc[:, :, 0, 0] = a
        self.ppk[:, 0] = t0
        self.ppk[:, 1] = t0 + dt
        y = self.y
        before = y[:, :3].copy()
        w0 = y[:, 2 * self.nq + 1].copy() if self.model == "sc" else None
        o = self.opts
        args = (o.rtol, o.atol, o.first_step, o.max_step, o.max_steps, o.max_abs)
        if self.pool is None or self.n < 2:
            self.K.step_batch(
                self.code,
                self.P,
                self.G,
                self.ppk,
                self.ppc,
                active,
                t0,
                dt,
                y,
                *args,
                self.status,
                self.info,
                self.modes,
            )
        else:

            def part(b: tuple[int, int]) -> None:
                lo, hi = b
                self.K.step_batch(
                    self.code,
                    self.P[lo:hi],
                    self.G[lo:hi],
                    self.ppk[lo:hi],
                    self.ppc[lo:hi],
                    active[lo:hi],
                    t0[lo:hi],
                    dt,
                    y[lo:hi],
                    *args,
                    self.status[lo:hi],
                    self.info[lo:hi],
                    self.modes[lo:hi],
                )

            list(self.pool.map(part, self.bounds))
        vel = (y[:, :3] - before) / dt
        if all_active:
            self.t = t0 + dt
            self.u = a
            self.rate = slope
            if self.model == "pf":
                self.vel = vel
        else:
            act = active.astype(bool)
            self.t = np.where(act, t0 + dt, t0)
            self.u = np.where(act[:, None], a, self.u)
            self.rate = np.where(act[:, None], slope, self.rate)
            if self.model == "pf":
                self.vel = np.where(act[:, None], vel, self.vel)
        ctrl = self.w_ctrl * np.einsum("ij,ij->i", a, a)
        vx = vel[:, 0]
        fwd = self.w_fwd * vx
        ok = self.status == 0
        out = {
            "x_velocity": vx,
            "y_velocity": vel[:, 1],
            "reward_forward": fwd,
            "reward_ctrl": -ctrl,
            "motor_limited": self.modes[:, : self.nj] != 0,
            "ok": ok,
        }
        if self.task == "forward":
            out["reward"] = fwd - ctrl
            out["terminated"] = ~ok
        elif self.task == "heading":
            herr = _wrap(y[:, 2] - self.target_heading)
            out["heading_error"] = herr
            out["reward"] = -self.w_heading * np.abs(herr) - ctrl
            out["terminated"] = ~ok
        else:
            tp = self.target_point
            d0 = np.hypot(before[:, 0] - tp[0], before[:, 1] - tp[1])
            d1 = np.hypot(y[:, 0] - tp[0], y[:, 1] - tp[1])
            out["distance_to_target"] = d1
            out["reward"] = self.w_point * (d0 - d1) / dt - ctrl
            out["terminated"] = ~ok | (d1 < self.arrival_radius)
        if w0 is not None:
            out["energy_j"] = y[:, 2 * self.nq + 1] - w0
        return out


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
        ``"setpoint"`` (joint setpoints [rad]); ``"torque"`` is not available yet.
    task:
        ``"forward"``, ``"heading"`` or ``"point"``.
    forward_reward_weight:
        Weight of the forward velocity [s/m] (``Swimmer-v5``: 1.0).
    ctrl_cost_weight:
        Weight of ``sum(action**2)`` [1/rad^2] (``Swimmer-v5``: 1e-4).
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
        Integrator options (default ``Dopri5()``: rtol 1e-6, atol 1e-9).
    render_mode:
        Only ``None`` for now.
    """

    metadata = {"render_modes": [], "render_fps": 25}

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
    ) -> None:
        if render_mode is not None:
            raise ParameterError(f"render_mode must be None (no renderer yet), got {render_mode!r}")
        self.render_mode = render_mode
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
        return self._c.obs()[0].copy(), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One control period under the joint setpoints ``action`` [rad]."""
        c = self._c
        r = c.step(np.asarray(action, dtype=np.float64), self._one, True)
        y = c.y[0]
        x, yy = float(y[0]), float(y[1])
        info: dict[str, Any] = {
            "x_position": x,
            "y_position": yy,
            "distance_from_origin": math.hypot(x, yy),
        }
        for k, v in r.items():
            if k == "motor_limited":
                info[k] = v[0].copy()
            elif k not in ("reward", "terminated", "ok"):
                info[k] = float(v[0])
        st = int(c.status[0])
        info["reason"] = "success" if st == 0 else _reason_text(st)
        return c.obs()[0], float(r["reward"][0]), bool(r["terminated"][0]), False, info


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
            raise ParameterError("render_mode must be None (no renderer yet)")
        single = TridentSwimEnv(**kwargs)  # checks the arguments
        sc = single._c
        self._c = _Core(
            num_envs,
            sc.params,
            sc.model,
            sc.dt,
            "linear" if sc.linear else "hold",
            "setpoint",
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
        resetting = self._autoreset.copy()
        for i in np.flatnonzero(resetting).tolist():
            c.reset_one(i, self._rngs[i])
        active = (~resetting).astype(np.int64)
        r = c.step(np.asarray(actions, dtype=np.float64), active, not resetting.any())
        self._steps = np.where(resetting, 0, self._steps + 1)
        terminated = r["terminated"] & ~resetting
        truncated = np.zeros(self.num_envs, dtype=bool)
        if self.max_episode_steps is not None:
            truncated = (self._steps >= self.max_episode_steps) & ~terminated & ~resetting
        reward = np.where(resetting, 0.0, r["reward"])
        self._autoreset = terminated | truncated
        y = c.y
        info = {
            "x_position": y[:, 0].copy(),
            "y_position": y[:, 1].copy(),
            "distance_from_origin": np.hypot(y[:, 0], y[:, 1]),
        }
        info.update((k, v) for k, v in r.items() if k not in ("reward", "terminated", "ok"))
        return c.obs(), reward, terminated, truncated, info
