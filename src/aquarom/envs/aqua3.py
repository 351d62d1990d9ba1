"""``aquarom/AquaAttitude3-v0``: the three decoupled AQUA axes (roll, pitch, yaw) at once.

The three axes of the paper's model are decoupled (one axis model each, :mod:`aquarom.aqua.model`),
so a three-axis vehicle is three :class:`~aquarom.envs.aqua.AxisBatch` rows side by side: their
packed parameters and states are views of one ``(N * 3)``-row array that one call of the
compiled kernel :func:`~aquarom.envs.aqua.step_batch` advances (single and vector environment
alike). Everything per axis is exactly what ``AquaAttitude-v0`` does for that axis: the same
model, noise, domain randomisation, reward and failure codes; see :mod:`aquarom.envs.aqua`.

Action
    The three axis commands [%] ``(roll, pitch, yaw)``, ``Box(-100, 100, (3,), float64)`` (clipped).
Observation
    ``[angle x3 [rad], rate x3 [rad/s], reference x3 [rad]]`` then ``filter x3 [%]`` with
    ``observe_filter=True``, each group in the order roll, pitch, yaw.
Reward
    The sum of the three per-axis rewards of ``AquaAttitude-v0`` (``info["reward_axes"]`` holds them).
Episode
    ``terminated`` when any axis fails (beyond ``angle_limit`` or diverged; ``info["failure"]``
    holds the three codes), ``truncated`` after ``max_episode_steps``.
Seeding
    ``reset(seed=s)`` seeds axis ``k`` with ``axis_seeds(s)[k]`` (:func:`axis_seeds`, three
    independent 32-bit seeds from ``numpy.random.SeedSequence(s)``; ``info["axis_seeds"]``): axis
    ``k`` then draws its parameters, reference, initial angle and noise key exactly as
    ``AquaAttitude-v0`` with ``reset(seed=axis_seeds(s)[k])`` does, so the three-axis environment
    equals three one-axis environments with those seeds (until the first axis terminates).
Per-axis arguments
    ``models`` and ``randomize`` take a mapping ``{"roll": ..., "pitch": ..., "yaw": ...}`` (missing
    axes: the default), ``reference`` such a mapping, one angle for all axes or ``None`` (drawn at
    every reset for every axis); ``models`` defaults to
    the calibrated presets ``roll``, ``pitch``, ``yaw``, and accepts per axis a preset name, an
    ``AxisModel`` or a ``FitResult``; ``randomize`` per axis a ``FitResult`` (draws within its 95 %
    intervals) or ``{name: (low, high)}``. The other arguments are shared by the axes.

``render_mode="rgb_array"`` (single env): the episode's three angles and references against time.

``info`` (arrays of 3, roll, pitch, yaw; vector: ``(num_envs, 3)``): ``reference``, ``error``,
``command``, ``filter_pct``, ``moment``, ``torque_limited``, ``failure``, ``reward_axes``; at reset
``reference``, ``axis_seeds`` (single env) and the drawn parameters as ``"<axis>_<name>"``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding

from ..errors import ParameterError
from .aqua import _NCOL, COMMAND_MAX, AxisBatch, BatchVector, step_batch

__all__ = ["AXES", "AxesBatch", "AquaAttitude3Env", "AquaAttitude3Vector", "axis_seeds"]

#: The axes of the three-axis environment, in the order of its actions and observations.
AXES = ("roll", "pitch", "yaw")


def axis_seeds(seed: int) -> tuple[int, int, int]:
    """The seeds [-] of the roll, pitch and yaw axes for the environment seed ``seed`` [-].

    Three independent 32-bit integers from :class:`numpy.random.SeedSequence` (``seed``), so that
    neighbouring environment seeds (a vector's ``s + i``) share no axis seed by construction.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed = {seed!r} must be an integer >= 0")
    a, b, c = (int(x) for x in np.random.SeedSequence(int(seed)).generate_state(3, dtype=np.uint32))
    return a, b, c


def _per_axis(name: str, value: Any, default: Any, one_for_all: bool) -> dict[str, Any]:
    """``value`` per axis: a mapping keyed by axis name (missing axes: ``default``), ``None``
    (``default`` everywhere) or, where ``one_for_all``, one value for every axis."""
    if value is None:
        return dict.fromkeys(AXES, default)
    if isinstance(value, Mapping):
        unknown = sorted(str(k) for k in set(value) - set(AXES))
        if unknown:
            raise ParameterError(f"{name}: {', '.join(unknown)} not an axis; {name} is keyed by {', '.join(AXES)}")
        return {a: value.get(a, default) for a in AXES}
    if one_for_all:
        return dict.fromkeys(AXES, value)
    raise ParameterError(f"{name} must be None or a mapping keyed by {', '.join(AXES)}, got {type(value).__name__}")


class AxesBatch:
    """``N`` three-axis AQUA vehicles: one :class:`~aquarom.envs.aqua.AxisBatch` per axis on shared arrays.

    Parameters
    ----------
    num: number of vehicles [-].
    models: per-axis base models (module docstring); ``None``: the calibrated presets.
    randomize: per-axis domain randomisation (a ``FitResult`` or ``{name: (low, high)}`` [SI]).
    reference: per-axis reference angle [rad], or ``None`` to draw it at reset.
    **kwargs: the shared arguments of :class:`~aquarom.envs.aqua.AxisBatch` (``frame_skip`` [-],
        ``max_episode_steps`` [-], ``reference_max`` [rad], ``initial_angle_max`` [rad],
        ``angle_limit`` [rad], ``error_weight`` [1/rad^2], ``effort_weight`` [-], ``observe_filter``,
        ``angle_noise`` [rad], ``rate_noise`` [rad/s], ``imu_noise``).
    """

    def __init__(
        self,
        num: int,
        models: Any = None,
        randomize: Any = None,
        reference: float | Mapping[str, float | None] | None = 0.3,
        **kwargs: Any,
    ) -> None:
        for bad in ("axis", "model"):
            if bad in kwargs:
                raise ParameterError(f"{bad}= is for AquaAttitude-v0; the three-axis environment takes models=")
        mods = _per_axis("models", models, None, one_for_all=False)
        rnd = _per_axis("randomize", randomize, None, one_for_all=False)
        refs = (
            dict.fromkeys(AXES, None) if reference is None else _per_axis("reference", reference, 0.3, one_for_all=True)
        )
        self.axes = [AxisBatch(num, axis=a, model=mods[a], randomize=rnd[a], reference=refs[a], **kwargs) for a in AXES]
        periods = {b.dt for b in self.axes}
        if len(periods) != 1:
            raise ParameterError(
                f"the three axis models must share the filter period (the step), got "
                f"{', '.join(f'{a}: {b.dt!r} s' for a, b in zip(AXES, self.axes))}"
            )
        first = self.axes[0]
        self.num = first.num
        self.dt = first.dt
        self.frame_skip = first.frame_skip
        self.observe_filter = first.observe_filter
        self.P = np.empty((self.num, 3, _NCOL))
        self.S = np.zeros((self.num, 3, 4))
        self.moment = np.zeros((self.num, 3))
        self.limited = np.zeros((self.num, 3), dtype=bool)
        for k, b in enumerate(self.axes):  # the per-axis arrays become views of the shared ones
            self.P[:, k] = b.P
            b.P = self.P[:, k]
            b.S = self.S[:, k]
            b.moment = self.moment[:, k]
            b.limited = self.limited[:, k]
        self._P = self.P.reshape(self.num * 3, _NCOL)
        self._S = self.S.reshape(self.num * 3, 4)
        self._moment = self.moment.reshape(self.num * 3)
        self._limited = self.limited.reshape(self.num * 3)

    @property
    def obs_dim(self) -> int:
        """The observation length [-]."""
        return 12 if self.observe_filter else 9

    def seed_rows(self, rows: Sequence[int], seeds: Sequence[int | None]) -> None:
        """Give each row's three axes the generators of :func:`axis_seeds` (``None``: unseeded).

        Parameters
        ----------
        rows: the vehicles [-].
        seeds: one environment seed per row [-].
        """
        for i, s in zip(rows, seeds):
            ks: Sequence[int | None] = axis_seeds(s) if s is not None else (None, None, None)
            for b, ks_k in zip(self.axes, ks):
                b.gens[i] = seeding.np_random(ks_k)[0]

    def reset_rows(self, rows: Sequence[int] | np.ndarray) -> None:
        """Start new episodes in ``rows`` (each axis from its own generator).

        Parameters
        ----------
        rows: the vehicles to reset [-].
        """
        for b in self.axes:
            b.reset_rows(rows)

    def observe(self) -> np.ndarray:
        """The observations ``(N, obs_dim)`` (module docstring layout)."""
        parts = [b.observe() for b in self.axes]
        cols = 4 if self.observe_filter else 3
        return np.concatenate([np.stack([p[:, c] for p in parts], axis=1) for c in range(cols)], axis=1)

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Advance every vehicle one step: ``(command, reward, reward_axes, terminated, truncated, failure)``.

        Parameters
        ----------
        actions: the commands [%], shape ``(N, 3)`` (clipped to +-100 %).
        """
        a = np.asarray(actions, dtype=np.float64).reshape(self.num, 3)
        u = np.stack([b.command(a[:, k]) for k, b in enumerate(self.axes)], axis=1)
        step_batch(u.reshape(self.num * 3), self._P, self._S, self.frame_skip, self._moment, self._limited)
        outs = [b.outcome(u[:, k]) for k, b in enumerate(self.axes)]
        r_axes = np.stack([o[1] for o in outs], axis=1)
        reward = r_axes[:, 0] + r_axes[:, 1] + r_axes[:, 2]
        term = outs[0][2] | outs[1][2] | outs[2][2]
        trunc = ~term & outs[0][3]
        failure = np.stack([o[4] for o in outs], axis=1)
        return u, reward, r_axes, term, trunc, failure

    def info(self, command: np.ndarray, failure: np.ndarray, r_axes: np.ndarray) -> dict[str, np.ndarray]:
        """The step's ``info`` arrays, ``(N, 3)`` each.

        Parameters
        ----------
        command: the applied commands [%], ``(N, 3)``.
        failure: the failure codes [-], ``(N, 3)``.
        r_axes: the per-axis rewards [-], ``(N, 3)``.
        """
        parts = [b.info(command[:, k], failure[:, k]) for k, b in enumerate(self.axes)]
        out = {key: np.stack([p[key] for p in parts], axis=1) for key in parts[0]}
        out["reward_axes"] = r_axes.copy()
        return out

    def drawn(self, i: int) -> dict[str, float]:
        """The parameters drawn at row ``i``'s last reset, as ``"<axis>_<name>"`` [SI].

        Parameters
        ----------
        i: the vehicle [-].
        """
        return {f"{a}_{n}": v for a, b in zip(AXES, self.axes) for n, v in b.drawn[i].items()}


def _obs_space(batch: AxesBatch) -> spaces.Box:
    return spaces.Box(-np.inf, np.inf, shape=(batch.obs_dim,), dtype=np.float64)


def _act_space() -> spaces.Box:
    return spaces.Box(-COMMAND_MAX, COMMAND_MAX, shape=(3,), dtype=np.float64)


class AquaAttitude3Env(gym.Env[np.ndarray, np.ndarray]):
    """The three AQUA axes tracking reference attitudes (``aquarom/AquaAttitude3-v0``; module docstring).

    Parameters
    ----------
    render_mode: ``None`` or ``"rgb_array"`` (the three angles and references [deg] of the episode
        against time [s], a ``(240, 320, 3)`` uint8 frame; matplotlib is imported on the first frame).
    **kwargs: those of :class:`AxesBatch` (``models``, ``randomize``, ``reference`` [rad] per axis;
        ``frame_skip`` [-], ``max_episode_steps`` [-], ``reference_max`` [rad], ``initial_angle_max``
        [rad], ``angle_limit`` [rad], ``error_weight`` [1/rad^2], ``effort_weight`` [-],
        ``observe_filter``, ``angle_noise`` [rad], ``rate_noise`` [rad/s], ``imu_noise``).
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ParameterError(f"render_mode = {render_mode!r}; valid: None, 'rgb_array'")
        self.render_mode = render_mode
        self._trace: list[np.ndarray] = []
        self.batch = AxesBatch(1, **kwargs)
        self.observation_space = _obs_space(self.batch)
        self.action_space = _act_space()
        self.dt = self.batch.dt
        self._started = False
        self._seeded = False

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode (``seed`` [-]: the axes get :func:`axis_seeds` of it; ``None`` continues)."""
        super().reset(seed=seed)
        info: dict[str, Any] = {}
        if seed is not None or not self._seeded:
            s = seed if seed is not None else int(self.np_random.integers(0, 2**31 - 1))
            self.batch.seed_rows([0], [s])
            info["axis_seeds"] = np.array(axis_seeds(s))
            self._seeded = True
        self.batch.reset_rows([0])
        self._started = True
        obs = self.batch.observe()[0]
        info["reference"] = np.array([b.ref[0] for b in self.batch.axes])
        info.update(self.batch.drawn(0))
        self._trace = [self._sample()]
        return obs, info

    def _sample(self) -> np.ndarray:
        """``[t, angles x3, references x3]`` now (the render trace)."""
        b = self.batch
        return np.concatenate([[int(b.axes[0].steps[0]) * self.dt], b.S[0, :, 2], [a.ref[0] for a in b.axes]])

    def step(self, action: np.ndarray) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        """One controller period with the commands ``action`` [%] (roll, pitch, yaw)."""
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before step()")
        u, reward, r_axes, term, trunc, failure = self.batch.step(action)
        obs = self.batch.observe()[0]
        info = {k: v[0].copy() for k, v in self.batch.info(u, failure, r_axes).items()}
        if self.render_mode is not None:
            self._trace.append(self._sample())
        return obs, float(reward[0]), bool(term[0]), bool(trunc[0]), info

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """An RGB array ``(240, 320, 3)`` of the episode's three angles and references [deg] against time [s]."""
        if self.render_mode != "rgb_array":
            return None
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=(3.2, 2.4), dpi=100)
        canvas = FigureCanvasAgg(fig)
        ax = fig.add_subplot(1, 1, 1)
        tr = np.asarray(self._trace) if self._trace else np.zeros((1, 7))
        for k, a in enumerate(AXES):
            (ln,) = ax.plot(tr[:, 0], np.degrees(tr[:, 1 + k]), label=a)
            ax.plot(tr[:, 0], np.degrees(tr[:, 4 + k]), "--", color=ln.get_color(), lw=1)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("angle [deg] (dashed: reference)")
        ax.legend(loc="lower right", fontsize=7)
        fig.tight_layout()
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()


class AquaAttitude3Vector(BatchVector):
    """``num_envs`` three-axis vehicles, all ``3 * num_envs`` axes in one compiled call; ``NEXT_STEP`` autoreset.

    ``reset(seed=s)`` seeds sub-environment ``i`` with ``s + i`` (its axes with
    :func:`axis_seeds` of that), as :class:`gymnasium.vector.SyncVectorEnv` does.

    Parameters
    ----------
    num_envs: number of sub-environments [-].
    **kwargs: those of :class:`AquaAttitude3Env` (no rendering).
    """

    def _make_batch(self, num_envs: int, **kwargs: Any) -> AxesBatch:
        return AxesBatch(num_envs, **kwargs)

    def _action_space(self) -> spaces.Box:
        return _act_space()

    def _seed(self, seeds: Sequence[int | None]) -> None:
        self.batch.seed_rows(range(self.num_envs), seeds)
        first = next((s for s in seeds if s is not None), None)
        self._np_random, self._np_random_seed = seeding.np_random(first)

    def _reset_info(self) -> dict[str, Any]:
        info: dict[str, Any] = {
            "reference": np.stack([b.ref for b in self.batch.axes], axis=1),
            "_reference": np.ones(self.num_envs, bool),
        }
        drawn = [self.batch.drawn(i) for i in range(self.num_envs)]
        info.update(self._drawn_info(drawn, list(drawn[0])))
        return info

    def _step_batch(self, actions: np.ndarray) -> tuple[Any, ...]:
        u, reward, r_axes, term, trunc, failure = self.batch.step(actions)
        return u, reward, term, trunc, failure, r_axes
