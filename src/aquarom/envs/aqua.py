"""``aquarom/AquaAttitude-v0``: one AQUA axis as a Gymnasium environment, single and vectorised.

The plant is the sampled-data axis model of :mod:`aquarom.aqua.model` (filter eq. 2, flipper
moment eq. 10 with the torque limit ``T_sat`` and ``M_off``, body eq. 6), small-angle form with the
signed transient term (the presets' form), stepped by a Numba kernel that mirrors
:func:`aquarom.aqua.kernel.run` line by line for many axes at once. The single environment
(:class:`AquaAttitudeEnv`) and the vector environment (:class:`AquaAttitudeVector`) share that
kernel and the per-axis bookkeeping (:class:`AxisBatch`), so a vector of ``N`` equals ``N`` singles.

Period
    One environment step is ``frame_skip`` model periods with the command held; the default
    ``frame_skip = 1`` steps at the model period ``filter.period`` = 1 ms, the sampling period
    of the paper's command filter (section II-B), the only controller rate the paper gives.

Action
    The axis command [%], ``Box(-100, 100, (1,), float64)`` (the model's command range);
    values outside are clipped.

Observation
    ``[angle [rad], rate [rad/s], reference [rad]]``, then ``filter [%]`` (the filter output
    ``y``) when ``observe_filter=True``. The reference is part of the observation so that a
    policy can track a reference drawn at reset. With ``angle_noise`` / ``rate_noise`` > 0
    (or ``imu_noise=True``: 0.5 deg and 1 deg/s, of the order of a 3DM-GX1-class IMU) white
    Gaussian noise is added to the observed angle and rate (the state itself is exact). The
    noise is counter-based (a hash of a per-episode key drawn at reset and the step index), so
    it is reproducible per environment and identical in the vector environment.

Reward
    ``-(error_weight * e^2 + effort_weight * (u / 100)^2)`` per step, ``e = angle - reference``
    [rad], ``u`` the applied command [%]; defaults ``error_weight = 1`` [1/rad^2],
    ``effort_weight = 0.01`` [-].

Episode
    ``terminated`` when ``|angle| > angle_limit`` (default ``pi/2`` rad: the decoupled
    small-angle axis model is not valid beyond a quarter turn) or when the state left the
    solver bound ``FixedStep.max_abs`` / became non-finite; ``info["failure"]`` is then
    :data:`ANGLE_LIMIT` or :data:`DIVERGED` (else :data:`NO_FAILURE`). ``truncated`` after
    ``max_episode_steps`` steps (default 5000 = 5 s at 1 ms).

Reset
    The reference is ``reference`` [rad] or, when ``reference=None``, drawn uniformly in
    ``+-reference_max``; the initial angle uniformly in ``+-initial_angle_max`` (default 0: from
    rest); rate, filter and surface start at 0. With ``randomize=`` a fit result
    (:class:`~aquarom.aqua.identify.FitResult`) or a mapping ``{name: (low, high)}`` of
    :data:`~aquarom.aqua.identify.FITTABLE` names, each reset draws those parameters uniformly
    within their 95 % confidence intervals (the fit's ``ci_low, ci_high``; fixed parameters stay),
    from the environment's seeded generator. Draw order per reset: parameters, reference,
    initial angle, noise key.

``info``: ``reference`` [rad], ``error`` [rad], ``command`` [%] (applied), ``filter_pct`` [%],
``moment`` [N m] (flipper moment of the last model period), ``torque_limited`` (the torque limit
acted during the step), ``failure`` (code), and per reset the drawn model parameters
(``k1`` ... in SI) when randomised.

Vector environment: gymnasium's ``NEXT_STEP`` autoreset (``metadata["autoreset_mode"]``): the
step after a sub-environment terminated or truncated resets it (observation of the new episode,
reward 0, not done; its ``info`` then describes the new episode's start, ``command`` 0) instead of
stepping it. ``reset(seed=s)`` seeds sub-environment ``i`` with
``s + i`` (as :class:`gymnasium.vector.SyncVectorEnv` does), or with ``seed[i]`` for a list.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..aqua.identify import FITTABLE, FitResult, IdentifiedModel, load_model
from ..aqua.identify.problem import with_values
from ..aqua.kernel import small_angle_period
from ..aqua.model import fixed_step
from ..aqua.params import AxisModel, preset
from ..errors import ParameterError
from ..integrate.fixed_step import RK4, damped_step, rk4_linear_gains
from ..integrate.numba_settings import kernel

__all__ = [
    "NO_FAILURE",
    "ANGLE_LIMIT",
    "DIVERGED",
    "COMMAND_MAX",
    "AxisBatch",
    "AquaAttitudeEnv",
    "AquaAttitudeVector",
    "pack_rows",
    "step_batch",
]

#: ``info["failure"]`` codes: none, ``|angle| > angle_limit``, state non-finite or beyond the solver bound.
NO_FAILURE, ANGLE_LIMIT, DIVERGED = 0, 1, 2
#: The command range [%] (the model maps 100 % to ``surface_angle_max``).
COMMAND_MAX = 100.0
#: ``imu_noise=True`` defaults: angle [rad] and rate [rad/s] noise standard deviations.
IMU_ANGLE_NOISE = math.radians(0.5)
IMU_RATE_NOISE = math.radians(1.0)

# columns of the packed per-axis parameter rows
_ALPHA, _THMAX, _K1, _Q, _TSAT, _MOFF, _LAM, _C2I, _INVI, _RHO, _W, _CLIP, _P1, _P2, _H, _BOUND = range(16)
_NCOL = 16


def pack_rows(models: Sequence[AxisModel]) -> np.ndarray:
    """The models packed for :func:`step_batch`: one row of 16 SI values per axis (array ``(N, 16)``).

    Only the small-angle form with the signed transient term and the RK4 body with one substep
    (the presets' settings) are supported; anything else raises :class:`~aquarom.errors.ParameterError`.

    Parameters
    ----------
    models: the axis models, one per row.
    """
    opts = fixed_step(None)
    P = np.empty((len(models), _NCOL))
    for i, m in enumerate(models):
        f, b = m.flipper, m.body
        if f.form != "small_angle" or f.transient != "signed":
            raise ParameterError(
                f"AquaAttitude supports flipper.form = 'small_angle' with transient = 'signed', got "
                f"form = {f.form!r}, transient = {f.transient!r}"
            )
        T = m.filter.period
        lam = b.c1 / b.inertia
        p1, p2 = rk4_linear_gains(lam, T)
        P[i] = (
            m.filter.alpha,
            m.surface_angle_max / 100.0,
            f.k1,
            f.k2 / (T * T),
            f.t_sat,
            f.m_off,
            lam,
            b.c2 / b.inertia,
            1.0 / b.inertia,
            f.retraction_gain,
            f.dead_band,
            1.0 if f.saturation == "clip" else 0.0,
            p1,
            p2,
            T,
            opts.max_abs,
        )
    return P


@kernel
def step_batch(
    cmd: np.ndarray, P: np.ndarray, S: np.ndarray, frame_skip: int, moment: np.ndarray, limited: np.ndarray
) -> None:
    """Advance every axis ``frame_skip`` model periods with its command held (in place).

    Each period is :func:`aquarom.aqua.kernel.small_angle_period` (the small-angle path of
    :func:`aquarom.aqua.kernel.run`), then the body's RK4 step. A row whose state left
    ``max_abs`` (or became non-finite) stops being advanced within the call.

    Parameters
    ----------
    cmd: the commands [%], shape ``(N,)``.
    P: the packed parameters (:func:`pack_rows`), shape ``(N, 16)`` [SI unit of each parameter].
    S: the states ``[y [%], theta [rad], phi [rad], v [rad/s]]``, shape ``(N, 4)``, updated.
    frame_skip: model periods per call [-].
    moment: output, the flipper moment of the last period [N m], shape ``(N,)``.
    limited: output, whether the torque limit acted in any period [-], shape ``(N,)`` (bool).
    """
    n = cmd.shape[0]
    for i in range(n):
        a = P[i, _ALPHA]
        thmax = P[i, _THMAX]
        k1 = P[i, _K1]
        q = P[i, _Q]
        tsat = P[i, _TSAT]
        moff = P[i, _MOFF]
        lam = P[i, _LAM]
        c2i = P[i, _C2I]
        inv_i = P[i, _INVI]
        rho = P[i, _RHO]
        w = P[i, _W]
        clip = P[i, _CLIP] != 0.0
        p1 = P[i, _P1]
        p2 = P[i, _P2]
        h = P[i, _H]
        bound = P[i, _BOUND]
        linear = c2i == 0.0
        y = S[i, 0]
        theta = S[i, 1]
        phi = S[i, 2]
        v = S[i, 3]
        u = cmd[i]
        lim = False
        m = 0.0
        for _ in range(frame_skip):
            if not (abs(v) < bound and abs(phi) < bound):
                break
            y, theta, m, hit = small_angle_period(y, theta, u, a, thmax, w, k1, q, rho, tsat, clip)
            lim = lim or hit
            mt = (m + moff) * inv_i
            phi, v = damped_step(phi, v, mt, lam, c2i, h, RK4, linear, p1, p2)
        S[i, 0] = y
        S[i, 1] = theta
        S[i, 2] = phi
        S[i, 3] = v
        moment[i] = m
        limited[i] = lim


@kernel
def _mix(z: np.uint64) -> np.uint64:
    """The splitmix64 finaliser (a bijective 64-bit hash)."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@kernel
def _noise(keys: np.ndarray, counters: np.ndarray, out: np.ndarray) -> None:
    """Two standard normal draws per row (Box-Muller) from the hash of ``(key, counter)``."""
    golden = np.uint64(0x9E3779B97F4A7C15)
    scale = 1.0 / 9007199254740992.0  # 2^-53
    for i in range(keys.shape[0]):
        base = keys[i] + np.uint64(counters[i]) * np.uint64(2) * golden
        u1 = (float(_mix(base + golden) >> np.uint64(11)) + 1.0) * scale  # (0, 1]
        u2 = float(_mix(base + golden + golden) >> np.uint64(11)) * scale  # [0, 1)
        r = math.sqrt(-2.0 * math.log(u1))
        out[i, 0] = r * math.cos(2.0 * math.pi * u2)
        out[i, 1] = r * math.sin(2.0 * math.pi * u2)


def _base_model(model: Any, axis: str) -> AxisModel:
    if model is None:
        return preset(axis)
    if isinstance(model, (str, os.PathLike)) and str(model).lower().endswith(".json"):
        ident = load_model(os.fspath(model))
        return ident.model(axis if axis in ident.axes else None)
    if isinstance(model, str):
        return preset(model)
    if isinstance(model, FitResult):
        return model.model
    if isinstance(model, IdentifiedModel):
        return model.model(axis if axis in model.axes else None)
    if isinstance(model, AxisModel):
        return model
    raise ParameterError(
        "model must be None, a preset name, an AxisModel, a FitResult or an identified-model JSON file "
        f"(aquarom aqua fit --export), got {type(model).__name__}"
    )


def _clamped(name: str, lo: float, hi: float) -> tuple[float, float]:
    """The interval ``(lo, hi)`` cut to the parameter's valid range (a 95 % interval may cross it)."""
    blo, bhi = FITTABLE[name][2]
    return min(max(lo, blo), bhi), max(min(hi, bhi), blo)


def _intervals(randomize: Any) -> dict[str, tuple[float, float]]:
    if randomize is None:
        return {}
    if isinstance(randomize, FitResult):
        out = {
            e.name: _clamped(e.name, float(e.ci_low), float(e.ci_high))
            for e in randomize.estimates
            if e.free and e.name in FITTABLE and math.isfinite(e.ci_low) and math.isfinite(e.ci_high)
        }
        if not out:
            raise ParameterError("randomize: the fit result has no free parameter with a finite 95 % interval")
        return out
    if isinstance(randomize, Mapping):
        out = {}
        for name, pair in randomize.items():
            if name not in FITTABLE:
                raise ParameterError(f"randomize: {name!r} is not a fittable parameter; valid: {sorted(FITTABLE)}")
            lo, hi = (float(x) for x in pair)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ParameterError(f"randomize[{name!r}] = ({lo!r}, {hi!r}) must be finite with low <= high")
            out[name] = _clamped(name, lo, hi)
        return out
    raise ParameterError(f"randomize must be None, a FitResult or a mapping name -> (low, high), got {randomize!r}")


class AxisBatch:
    """``N`` AQUA axes with their episodes: the state, parameters, generators and bookkeeping.

    Shared by :class:`AquaAttitudeEnv` (``N = 1``) and :class:`AquaAttitudeVector`; the
    parameters are those of the environments (module docstring).

    Parameters
    ----------
    num: number of axes [-].
    axis: ``"pitch"``, ``"roll"`` or ``"yaw"``: the preset used when ``model`` is ``None``.
    model: the base model: ``None`` (the ``axis`` preset), a preset name, an ``AxisModel``, a ``FitResult``, or an
    identified model (a ``.json`` path written by ``aquarom aqua fit --export``, or a loaded ``IdentifiedModel``).
    randomize: a ``FitResult`` or ``{name: (low, high)}`` [SI]: domain randomisation at each reset.
    frame_skip: model periods per step [-].
    max_episode_steps: the horizon [-] (steps).
    reference: the reference angle [rad], or ``None`` to draw it at reset.
    reference_max: half-range of a drawn reference [rad].
    initial_angle_max: half-range of the drawn initial angle [rad].
    angle_limit: terminate beyond this ``|angle|`` [rad].
    error_weight: reward weight of the squared error [1/rad^2].
    effort_weight: reward weight of the squared command fraction [-].
    observe_filter: append the filter output [%] to the observation.
    angle_noise: observed-angle noise standard deviation [rad].
    rate_noise: observed-rate noise standard deviation [rad/s].
    imu_noise: use the IMU-like defaults for the noise (0.5 deg, 1 deg/s) where not given.
    """

    def __init__(
        self,
        num: int,
        axis: str = "pitch",
        model: Any = None,
        randomize: Any = None,
        frame_skip: int = 1,
        max_episode_steps: int = 5000,
        reference: float | None = 0.3,
        reference_max: float = 0.5,
        initial_angle_max: float = 0.0,
        angle_limit: float = math.pi / 2,
        error_weight: float = 1.0,
        effort_weight: float = 0.01,
        observe_filter: bool = False,
        angle_noise: float | None = None,
        rate_noise: float | None = None,
        imu_noise: bool = False,
    ) -> None:
        if not (isinstance(num, (int, np.integer)) and num >= 1):
            raise ParameterError(f"num_envs = {num!r} must be an integer >= 1")
        if not (isinstance(frame_skip, (int, np.integer)) and 1 <= frame_skip <= 100_000):
            raise ParameterError(f"frame_skip = {frame_skip!r} must be an integer in [1, 100000]")
        if not (isinstance(max_episode_steps, (int, np.integer)) and max_episode_steps >= 1):
            raise ParameterError(f"max_episode_steps = {max_episode_steps!r} must be an integer >= 1")
        for name, val in (
            ("reference_max", reference_max),
            ("initial_angle_max", initial_angle_max),
            ("error_weight", error_weight),
            ("effort_weight", effort_weight),
        ):
            if not (math.isfinite(val) and val >= 0):
                raise ParameterError(f"{name} = {val!r} must be a finite number >= 0")
        if not (angle_limit > 0):
            raise ParameterError(f"angle_limit = {angle_limit!r} rad must be > 0")
        if reference is not None and not math.isfinite(reference):
            raise ParameterError(f"reference = {reference!r} rad must be finite (or None to draw it)")
        self.base = _base_model(model, axis)
        self.intervals = _intervals(randomize)
        pack_rows([self.base])  # validates the form
        an = angle_noise if angle_noise is not None else (IMU_ANGLE_NOISE if imu_noise else 0.0)
        rn = rate_noise if rate_noise is not None else (IMU_RATE_NOISE if imu_noise else 0.0)
        if not (an >= 0 and rn >= 0 and math.isfinite(an) and math.isfinite(rn)):
            raise ParameterError(f"angle_noise = {an!r} rad and rate_noise = {rn!r} rad/s must be finite and >= 0")
        self.num = int(num)
        self.frame_skip = int(frame_skip)
        self.dt = self.base.filter.period * self.frame_skip
        self.max_episode_steps = int(max_episode_steps)
        self.reference = reference
        self.reference_max = float(reference_max)
        self.initial_angle_max = float(initial_angle_max)
        self.angle_limit = float(angle_limit)
        self.error_weight = float(error_weight)
        self.effort_weight = float(effort_weight)
        self.observe_filter = bool(observe_filter)
        self.angle_noise, self.rate_noise = float(an), float(rn)
        self.noisy = self.angle_noise > 0 or self.rate_noise > 0
        self.P = np.repeat(pack_rows([self.base]), self.num, axis=0)
        self.S = np.zeros((self.num, 4))
        self.ref = np.zeros(self.num)
        self.steps = np.zeros(self.num, dtype=np.int64)
        self.keys = np.zeros(self.num, dtype=np.uint64)
        self.moment = np.zeros(self.num)
        self.limited = np.zeros(self.num, dtype=bool)
        self._eps = np.zeros((self.num, 2))
        self.drawn: list[dict[str, float]] = [{} for _ in range(self.num)]
        self.gens: list[np.random.Generator] = [seeding.np_random(None)[0] for _ in range(self.num)]

    @property
    def obs_dim(self) -> int:
        """The observation length [-]."""
        return 4 if self.observe_filter else 3

    def reset_rows(self, rows: Sequence[int] | np.ndarray) -> None:
        """Start a new episode in ``rows``, drawing from each row's generator (module docstring order).

        Parameters
        ----------
        rows: indices of the sub-environments to reset [-].
        """
        for i in rows:
            gen = self.gens[i]
            if self.intervals:
                values = {n: float(gen.uniform(lo, hi)) for n, (lo, hi) in self.intervals.items()}
                model = with_values(self.base, values)
                self.P[i] = pack_rows([model])[0]
                self.drawn[i] = values
            ref = float(gen.uniform(-self.reference_max, self.reference_max)) if self.reference is None else 0.0
            self.ref[i] = float(self.reference) if self.reference is not None else ref
            phi0 = float(gen.uniform(-self.initial_angle_max, self.initial_angle_max))
            self.keys[i] = np.uint64(gen.integers(0, 2**63, dtype=np.int64))
            self.S[i] = (0.0, 0.0, phi0, 0.0)
            self.steps[i] = 0
            self.moment[i] = 0.0
            self.limited[i] = False

    def observe(self) -> np.ndarray:
        """The observations of all rows, ``(N, obs_dim)``."""
        obs = np.empty((self.num, self.obs_dim))
        obs[:, 0] = self.S[:, 2]
        obs[:, 1] = self.S[:, 3]
        obs[:, 2] = self.ref
        if self.observe_filter:
            obs[:, 3] = self.S[:, 0]
        if self.noisy:
            _noise(self.keys, self.steps, self._eps)
            obs[:, 0] += self.angle_noise * self._eps[:, 0]
            obs[:, 1] += self.rate_noise * self._eps[:, 1]
        return obs

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Step every row: ``(command, reward, terminated, truncated, failure)`` (observe afterwards).

        Parameters
        ----------
        actions: the commands [%], ``N`` values (clipped to +-100 %).
        """
        u = self.command(actions)
        step_batch(u, self.P, self.S, self.frame_skip, self.moment, self.limited)
        return self.outcome(u)

    def command(self, actions: Any) -> np.ndarray:
        """The commands [%] as applied: ``N`` values clipped to +-100 % (refuses non-finite ones).

        Parameters
        ----------
        actions: the commands [%], ``N`` values.
        """
        u = np.clip(np.asarray(actions, dtype=np.float64).reshape(self.num), -COMMAND_MAX, COMMAND_MAX)
        if not np.all(np.isfinite(u)):
            raise ParameterError(f"action must be finite, got {actions!r}")
        return u

    def outcome(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """After the kernel advanced the rows under ``u``: ``(command, reward, terminated, truncated, failure)``.

        Parameters
        ----------
        u: the applied commands [%] (:meth:`command`).
        """
        self.steps += 1
        phi = self.S[:, 2]
        v = self.S[:, 3]
        err = phi - self.ref
        bound = self.P[:, _BOUND]
        diverged = ~(np.isfinite(phi) & np.isfinite(v) & (np.abs(phi) < bound) & (np.abs(v) < bound))
        beyond = ~diverged & (np.abs(phi) > self.angle_limit)
        failure = np.where(diverged, DIVERGED, np.where(beyond, ANGLE_LIMIT, NO_FAILURE))
        with np.errstate(invalid="ignore", over="ignore"):
            reward = -(self.error_weight * err * err + self.effort_weight * (u / COMMAND_MAX) ** 2)
        reward = np.where(diverged, -np.inf, reward)
        terminated = failure != NO_FAILURE
        truncated = ~terminated & (self.steps >= self.max_episode_steps)
        return u, reward, terminated, truncated, failure

    def info(self, command: np.ndarray, failure: np.ndarray) -> dict[str, np.ndarray]:
        """The step's ``info`` arrays (module docstring).

        Parameters
        ----------
        command: the applied commands [%].
        failure: the failure codes [-] (:data:`NO_FAILURE`, :data:`ANGLE_LIMIT`, :data:`DIVERGED`).
        """
        out = {
            "reference": self.ref.copy(),
            "error": self.S[:, 2] - self.ref,
            "command": command.copy(),
            "filter_pct": self.S[:, 0].copy(),
            "moment": self.moment.copy(),
            "torque_limited": self.limited.copy(),
            "failure": failure.astype(np.int64),
        }
        return out


def _obs_space(batch: Any) -> spaces.Box:
    return spaces.Box(-np.inf, np.inf, shape=(batch.obs_dim,), dtype=np.float64)


def _act_space() -> spaces.Box:
    return spaces.Box(-COMMAND_MAX, COMMAND_MAX, shape=(1,), dtype=np.float64)


class AquaAttitudeEnv(gym.Env[np.ndarray, np.ndarray]):
    """One AQUA axis tracking a reference attitude (``aquarom/AquaAttitude-v0``; module docstring).

    Parameters
    ----------
    render_mode: ``None`` or ``"rgb_array"`` (the angle and reference trace of the episode).
    **kwargs: those of :class:`AxisBatch` (``axis``, ``model``, ``randomize``, ``frame_skip`` [-],
        ``max_episode_steps`` [-], ``reference`` [rad], ``reference_max`` [rad], ``initial_angle_max``
        [rad], ``angle_limit`` [rad], ``error_weight`` [1/rad^2], ``effort_weight`` [-],
        ``observe_filter``, ``angle_noise`` [rad], ``rate_noise`` [rad/s], ``imu_noise``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ParameterError(f"render_mode = {render_mode!r}; valid: None, 'rgb_array'")
        self.render_mode = render_mode
        self.batch = AxisBatch(1, **kwargs)
        self.observation_space = _obs_space(self.batch)
        self.action_space = _act_space()
        self.dt = self.batch.dt
        self._trace: list[tuple[float, float, float]] = []
        self._started = False

    @property
    def model(self) -> AxisModel:
        """The base axis model (before any randomisation)."""
        return self.batch.base

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode (``seed`` [-] reseeds the generator)."""
        super().reset(seed=seed)
        self.batch.gens[0] = self.np_random
        self.batch.reset_rows([0])
        self._started = True
        obs = self.batch.observe()[0]
        info: dict[str, Any] = {"reference": float(self.batch.ref[0])}
        info.update(self.batch.drawn[0])
        self._trace = [(0.0, float(self.batch.S[0, 2]), float(self.batch.ref[0]))]
        return obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        """One controller period with the command ``action`` [%]."""
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before step()")
        u, reward, term, trunc, failure = self.batch.step(np.asarray(action, dtype=np.float64))
        obs = self.batch.observe()[0]
        info = {k: v[0].item() for k, v in self.batch.info(u, failure).items()}
        if self.render_mode is not None:
            self._trace.append(
                (int(self.batch.steps[0]) * self.dt, float(self.batch.S[0, 2]), float(self.batch.ref[0]))
            )
        return obs, float(reward[0]), bool(term[0]), bool(trunc[0]), info

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """An RGB array ``(240, 320, 3)`` of the episode's angle and reference [deg] against time [s]."""
        if self.render_mode != "rgb_array":
            return None
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=(3.2, 2.4), dpi=100)
        canvas = FigureCanvasAgg(fig)
        ax = fig.add_subplot(1, 1, 1)
        tr = np.asarray(self._trace) if self._trace else np.zeros((1, 3))
        ax.plot(tr[:, 0], np.degrees(tr[:, 1]), label="angle")
        ax.plot(tr[:, 0], np.degrees(tr[:, 2]), "--", label="reference")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{self.model.axis} [deg]")
        ax.legend(loc="lower right", fontsize=7)
        fig.tight_layout()
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()


class BatchVector(VectorEnv[np.ndarray, np.ndarray, np.ndarray]):
    """The shared part of the compiled AQUA vector environments: spaces, seeding, ``NEXT_STEP`` autoreset.

    A subclass sets :meth:`_make_batch`, :meth:`_seed`, :meth:`_reset_info` and
    :meth:`_step_batch`; the autoreset bookkeeping (a sub-environment that ended is reset on the
    next call, its action ignored, its reward zero) lives here once.

    Parameters
    ----------
    num_envs: number of sub-environments [-].
    **kwargs: those of the batch (no rendering).
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        kwargs.pop("render_mode", None)
        self.batch = self._make_batch(num_envs, **kwargs)
        self.num_envs = self.batch.num
        self.single_observation_space = _obs_space(self.batch)
        self.single_action_space = self._action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.dt = self.batch.dt
        self.render_mode = None
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._started = False

    def _make_batch(self, num_envs: int, **kwargs: Any) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError

    def _action_space(self) -> spaces.Box:
        return _act_space()

    def _seed(self, seeds: Sequence[int | None]) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _reset_info(self) -> dict[str, Any]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _step_batch(self, actions: np.ndarray) -> tuple[Any, ...]:  # pragma: no cover - abstract
        """``(u, reward, term, trunc, failure, *extra)``; ``info`` is ``batch.info(u, failure, *extra)``."""
        raise NotImplementedError

    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every sub-environment (``seed`` [-]: ``s`` seeds sub-environment ``i`` with ``s + i``)."""
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, (int, np.integer)) else list(seed)
            if len(seeds) != self.num_envs:
                raise ParameterError(f"seed: {len(seeds)} seeds for num_envs = {self.num_envs}")
            self._seed(seeds)
        self.batch.reset_rows(range(self.num_envs))
        self._autoreset[:] = False
        self._started = True
        return self.batch.observe(), self._reset_info()

    def _drawn_info(self, drawn: Sequence[Mapping[str, float]], names: Sequence[str]) -> dict[str, Any]:
        info: dict[str, Any] = {}
        for name in names:
            info[name] = np.array([d.get(name, math.nan) for d in drawn])
            info["_" + name] = np.ones(self.num_envs, bool)
        return info

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every sub-environment with ``actions`` [%] (shape ``(num_envs, n_axes)``)."""
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before step()")
        u, reward, term, trunc, failure, *extra = self._step_batch(actions)
        done_before = np.flatnonzero(self._autoreset)
        if done_before.size:
            self.batch.reset_rows(done_before)
            for arr in (reward, *extra):
                arr[done_before] = 0.0
            term[done_before] = False
            trunc[done_before] = False
            failure[done_before] = NO_FAILURE
            u[done_before] = 0.0  # the action of a resetting sub-environment is ignored
        obs = self.batch.observe()
        info: dict[str, Any] = self.batch.info(u, failure, *extra)
        for k in list(info):
            info["_" + k] = np.ones(self.num_envs, bool)
        self._autoreset = term | trunc
        return obs, reward, term, trunc, info


class AquaAttitudeVector(BatchVector):
    """``num_envs`` AQUA axes stepped in one compiled call, with ``NEXT_STEP`` autoreset (module docstring).

    Parameters
    ----------
    num_envs: number of sub-environments [-].
    **kwargs: those of :class:`AquaAttitudeEnv` (no rendering).
    """

    def _make_batch(self, num_envs: int, **kwargs: Any) -> AxisBatch:
        return AxisBatch(num_envs, **kwargs)

    def _seed(self, seeds: Sequence[int | None]) -> None:
        self.batch.gens = [seeding.np_random(s)[0] for s in seeds]
        self._np_random, self._np_random_seed = seeding.np_random(seeds[0])

    def _reset_info(self) -> dict[str, Any]:
        info: dict[str, Any] = {"reference": self.batch.ref.copy(), "_reference": np.ones(self.num_envs, bool)}
        info.update(self._drawn_info(self.batch.drawn, list(self.batch.intervals)))
        return info

    def _step_batch(self, actions: np.ndarray) -> tuple[Any, ...]:
        return self.batch.step(actions)
