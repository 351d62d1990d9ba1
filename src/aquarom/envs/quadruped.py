"""``SeabedQuadruped-v0``: the MuJoCo multibody quadruped on the soil law, as a Gymnasium environment.

The model is :mod:`aquarom.quadruped.multibody` (closed five-bar legs, the seabed-legs soil law
at the feet, PD joint servos), advanced by :class:`~aquarom.quadruped.multibody.stepper.Stepper`:
one environment step holds the action for one control period ``control_period`` (default 20 ms,
10 model steps), with the same per-step work as :func:`aquarom.quadruped.multibody.simulate`.

Model step ``dt`` (default 2 ms, the top of the model's measured accuracy band
:data:`~aquarom.quadruped.multibody.params.DT_ACCURATE`; ``dt=1e-3`` is
:func:`~aquarom.quadruped.multibody.simulate`'s default): half the model steps per environment
step, so about 1.6 to 2x the environment steps per second of 1 ms (measured on a loaded machine:
the ratio, not the absolute rate). Over a 3 s GaitPolicy episode on firm mud (seed 0, the
episode of ``benchmarks/quadruped_multibody_speed.py --duration 3``), 2 ms against 1 ms: walking
speed 0.018 against 0.022 m/s (-16 %), cost of transport 4.8 against 4.2 (+16 %), peak soil
normal force 279 against 371 N (-25 %): inside the spread the step band 0.5 to 2 ms shows against
a 0.25 ms reference (up to 31 % in speed, 25 % in peak torque; the open-loop stick-slip walk is
sensitive, and its peak loads are single events).
Pass ``dt=1e-3`` where those figures matter more than speed.

Action (``action_type``)
    ``"joint"`` (default): the eight active-joint (crank) setpoints [rad], ``JOINT_NAMES`` order
    (LF_q1, LF_q2, RF_q1, ...), a Box of ``q_stance +- action_span`` (default 0.5 rad: the cranks
    move about +-0.15 rad in the paper's gait), tracked by the servos. ``"foot"``: foot targets
    ``(x, y)`` [m] in each leg's plane (8 numbers, leg by leg), a Box of the stance point
    ``+- foot_span`` (default 0.06 m forward/back, 0.04 m up/down), turned into crank setpoints by
    the leg's inverse kinematics; a target outside the workspace ends the episode
    (``left_workspace``).
Observation (float64, 35 numbers, :data:`~aquarom.quadruped.multibody.stepper.OBS_FIELDS`)
    trunk height [m], trunk quaternion (w, x, y, z) [-], trunk linear velocity (world) [m/s],
    trunk angular velocity (trunk frame) [rad/s], joint angles [rad], joint rates [rad/s], the
    soil's normal force at each foot [N] and each foot's penetration [m].
Reward
    ``forward_reward_weight * x_velocity - cot_weight * cot`` with ``x_velocity`` the trunk's mean
    forward speed over the step (displacement / control period) [m/s] and ``cot`` the step's cost
    of transport ``E / (W * max(|dx|, v_min * T))`` [-]: ``E`` the joint work magnitude over the step
    (``dt * sum |tau qd|`` over steps and joints, no regeneration) [J], ``W`` the robot's underwater
    weight [N], ``dx`` the displacement [m], ``T`` the control period and ``v_min = cot_min_speed``
    (default 0.01 m/s: a robot marking time pays its work over that crawl rather than an infinite
    CoT). Defaults ``forward_reward_weight = 1`` [s/m], ``cot_weight = 0.001`` [-].
Termination (``info["termination"]``: a :class:`~aquarom.results.Reason` name, else ``None``)
    ``fell_over`` (trunk tilt above ``max_tilt_deg``, default 45 deg), ``constraint_violated``
    (a leg's loop-closure gap above ``max_closure_error``, default 1 mm), ``bearing_limit`` (a
    foot's normal force above ``bearing_limit_factor`` times the soil's bearing limit
    ``F_limit = A_tip P_c`` of the paper's eq. 7; default factor 20, None: off; the paper's robot
    walks its demo gait on firm mud at up to about 10 x ``F_limit``), ``blow_up`` (the integration
    failed), ``left_workspace`` (foot action only). Truncation: the registered ``TimeLimit``
    (``max_episode_steps = 500``: 10 s at 20 ms).
``info``
    ``x_position``, ``x_velocity``, ``reward_forward``, ``reward_cot``, ``energy_j``, ``cot``,
    ``peak_foot_force_n`` (4,), ``bearing_ratio`` (peak over ``F_limit``), ``tilt_deg``,
    ``termination``, ``message``.

The model-based baseline is :class:`aquarom.quadruped.multibody.GaitPolicy` (the paper's IK gait;
the servo loop is the model's). ``render_mode="rgb_array"`` renders MuJoCo offscreen with the
camera of :func:`aquarom.quadruped.multibody.write_video`.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from ..errors import ParameterError, WorkspaceError
from ..quadruped.fivebar import inverse_kinematics
from ..quadruped.multibody.params import RobotParams, ServoParams
from ..quadruped.multibody.stepper import OBS_SIZE, Stepper
from ..quadruped.soil import SoilParams
from ..results import Reason

__all__ = ["SeabedQuadrupedEnv"]


def _nonneg(name: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v >= 0):
        raise ParameterError(f"{name} = {v!r} must be a finite number >= 0")
    return float(v)


class SeabedQuadrupedEnv(gymnasium.Env):
    """The seabed quadruped walking on the soil law (``aquarom/SeabedQuadruped-v0``).

    Spaces, reward, termination and ``info`` are described in :mod:`aquarom.envs.quadruped`.

    Parameters
    ----------
    params:
        The robot: a preset name (``"paper"``) or :class:`~aquarom.quadruped.multibody.RobotParams`.
    soil:
        The seabed: a soil preset name (``"firm_mud"``, the paper's) or a SoilParams.
    dt:
        Model step [s] (default 2 ms, see the module docstring; 1 ms: simulate's default).
    control_period:
        Time one action is held [s], a whole number of model steps (default 0.02).
    action_type:
        ``"joint"`` (crank setpoints [rad]) or ``"foot"`` (foot targets [m] through the IK).
    action_span:
        Half-width of the joint action Box around the stance angles [rad].
    foot_span:
        Half-widths ``(x, y)`` of the foot action Box around the stance point [m].
    forward_reward_weight:
        Weight of the forward speed [s/m].
    cot_weight:
        Weight of the cost of transport [-].
    cot_min_speed:
        Speed floor in the cost of transport's distance [m/s].
    bearing_limit_factor:
        Foot load, in bearing limits, that ends the episode [-] (``None``: never).
    max_tilt_deg:
        Trunk tilt that ends the episode [deg].
    max_closure_error:
        Loop-closure gap that ends the episode [m].
    settle_time:
        Standing time at the stance before the episode starts [s].
    reset_noise_scale:
        Half-width of the uniform noise on the initial crank angles [rad].
    servo:
        The joint servos (default: PD, kp = 2000 N m/rad, kd = 20 N m s/rad).
    render_mode:
        ``None`` or ``"rgb_array"``.
    width, height:
        Rendered image size [px].
    terrain:
        The floor, a :class:`~aquarom.quadruped.multibody.Terrain` (a slope, a height map, soil
        patches; default: flat). The observation's foot forces and penetrations are then along
        each foot's local normal.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        params: RobotParams | str = "paper",
        soil: SoilParams | str = "firm_mud",
        dt: float = 2e-3,
        control_period: float = 0.02,
        action_type: str = "joint",
        action_span: float = 0.5,
        foot_span: tuple[float, float] = (0.06, 0.04),
        forward_reward_weight: float = 1.0,
        cot_weight: float = 0.001,
        cot_min_speed: float = 0.01,
        bearing_limit_factor: float | None = 20.0,
        max_tilt_deg: float = 45.0,
        max_closure_error: float = 1e-3,
        settle_time: float = 0.3,
        reset_noise_scale: float = 0.01,
        servo: ServoParams | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        terrain: Any = None,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ParameterError(f"render_mode = {render_mode!r} is not valid: must be None or 'rgb_array'")
        if action_type not in ("joint", "foot"):
            raise ParameterError(f"action_type = {action_type!r} is not valid: must be 'joint' or 'foot'")
        self.w_fwd = float(forward_reward_weight)
        if not math.isfinite(self.w_fwd):
            raise ParameterError(f"forward_reward_weight = {forward_reward_weight!r} must be finite")
        self.w_cot = _nonneg("cot_weight", cot_weight)
        self.v_min = _nonneg("cot_min_speed", cot_min_speed)
        if self.v_min <= 0:
            raise ParameterError(f"cot_min_speed = {cot_min_speed!r} m/s must be > 0")
        if bearing_limit_factor is not None:
            _nonneg("bearing_limit_factor", bearing_limit_factor)
        self.bearing_factor = None if bearing_limit_factor is None else float(bearing_limit_factor)
        self.action_span = _nonneg("action_span", action_span)
        self.settle_time = _nonneg("settle_time", settle_time)
        self.noise = _nonneg("reset_noise_scale", reset_noise_scale)
        fs = np.asarray(foot_span, dtype=float)
        if fs.shape != (2,) or not np.all(np.isfinite(fs)) or np.any(fs < 0):
            raise ParameterError(f"foot_span = {foot_span!r} must be two finite numbers >= 0 [m]")
        self.stepper = Stepper(
            params,
            soil,
            dt=dt,
            control_period=control_period,
            servo=servo,
            max_tilt_deg=max_tilt_deg,
            max_closure_error=max_closure_error,
            terrain=terrain,
        )
        st = self.stepper
        self.action_type = action_type
        if action_type == "joint":
            lo, hi = st.q_stance - self.action_span, st.q_stance + self.action_span
        else:
            centre = np.tile(st.stance_point, 4)
            lo, hi = centre - np.tile(fs, 4), centre + np.tile(fs, 4)
        self.action_space = spaces.Box(lo.astype(np.float64), hi.astype(np.float64), dtype=np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(OBS_SIZE,), dtype=np.float64)
        self.weight = float(st.robot.underwater_weight())  #: underwater weight W [N]
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)
        self._renderer: Any = None
        self._shift = np.zeros(8)

    @property
    def dt(self) -> float:
        """Simulated time per environment step [s] (the control period)."""
        return self.stepper.control_period

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Stand the robot at the stance (crank angles with uniform noise), let it settle, observe.

        ``options={"joint_angles": [...]}`` [rad] (8) sets the start crank angles instead.
        """
        super().reset(seed=seed)
        st = self.stepper
        q0 = (options or {}).get("joint_angles")
        if q0 is None:
            q0 = st.q_stance + self.np_random.uniform(-self.noise, self.noise, size=8)
        else:
            q0 = np.asarray(q0, dtype=float).reshape(8)
        st.reset(q0, settle_time=self.settle_time)
        if self.action_type == "foot":  # the IK's branch onto the model's, once per episode
            q_ik = np.asarray(inverse_kinematics(st.robot.leg, np.tile(st.stance_point, (4, 1)))).reshape(8)
            self._shift = 2 * np.pi * np.round((st.q_stance - q_ik) / (2 * np.pi))
        obs = st.observation()
        return obs, {"x_position": float(st.physics.data.qpos[0])}

    def _setpoints(self, action: np.ndarray) -> np.ndarray | None:
        if self.action_type == "joint":
            return action
        try:
            q = np.asarray(inverse_kinematics(self.stepper.robot.leg, action.reshape(4, 2)), dtype=float).reshape(8)
        except WorkspaceError:
            return None
        return q + self._shift

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Hold ``action`` for one control period; reward, termination and ``info`` as the module says."""
        st = self.stepper
        a = np.asarray(action, dtype=np.float64).reshape(self.action_space.shape)
        if not np.isfinite(a).all():
            raise ParameterError(f"action = {a.tolist()} must be finite")
        # np.clip's result for a finite action (np.clip costs several microseconds more per call)
        a = np.minimum(np.maximum(a, self.action_space.low), self.action_space.high)
        q = self._setpoints(a)
        if q is None:
            obs = st.observation()
            info = {
                "x_position": float(st.physics.data.qpos[0]),
                "termination": Reason.LEFT_WORKSPACE.name.lower(),
                "message": Reason.LEFT_WORKSPACE.describe(f"foot targets {a.tolist()} m are outside the workspace"),
            }
            return obs, 0.0, True, False, info
        r = st.step(q)
        T = st.control_period
        dx = r.x_end - r.x_start
        v = dx / T
        cot = r.energy / (self.weight * max(abs(dx), self.v_min * T))
        reward_fwd = self.w_fwd * v
        reward_cot = -self.w_cot * cot
        reason, message = r.reason, r.message
        ratio = float(r.peak_normal.max() / st.bearing_limit)
        if reason is Reason.SUCCESS and self.bearing_factor is not None and ratio > self.bearing_factor:
            reason = Reason.BEARING_LIMIT
            message = Reason.BEARING_LIMIT.describe(
                f"a foot load of {r.peak_normal.max():.4g} N is {ratio:.3g} x the bearing limit "
                f"F_limit = {st.bearing_limit:.4g} N (> bearing_limit_factor = {self.bearing_factor:g})"
            )
        obs = st.observation()
        terminated = reason is not Reason.SUCCESS
        info: dict[str, Any] = {
            "x_position": r.x_end,
            "x_velocity": v,
            "reward_forward": reward_fwd,
            "reward_cot": reward_cot,
            "energy_j": r.energy,
            "cot": cot,
            "peak_foot_force_n": r.peak_normal.copy(),
            "bearing_ratio": ratio,
            "tilt_deg": st.tilt_deg(),
            "termination": reason.name.lower() if terminated else None,
            "message": message,
        }
        reward = float(reward_fwd + reward_cot)
        if not math.isfinite(reward):
            reward = 0.0
        return obs, reward, terminated, False, info

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """An RGB image ``(height, width, 3)`` uint8 of the current state (``render_mode="rgb_array"``)."""
        if self.render_mode != "rgb_array":
            return None
        from ..quadruped.multibody.render import follow_camera, offscreen_renderer

        ph = self.stepper.physics
        mj = ph.mujoco
        if self._renderer is None:  # a GL backend that cannot render: GLBackendError naming MUJOCO_GL
            self._renderer = offscreen_renderer(mj, ph.model, self.height, self.width)
        cam = follow_camera(mj, ph.data.qpos)
        self._renderer.update_scene(ph.data, camera=cam)
        return np.asarray(self._renderer.render()).copy()

    def close(self) -> None:
        """Release the renderer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
