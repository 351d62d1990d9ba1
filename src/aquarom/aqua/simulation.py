"""Simulating one AQUA axis: parameters and a command in, body angle out.

:func:`simulate` runs an :class:`~aquarom.aqua.params.AxisModel` (or a preset name) for a
command given as a constant, a function of time, samples at the model period, or a
:class:`Command` (piecewise-constant levels, e.g. from a log), and returns a
:class:`~aquarom.results.SimResult`. :func:`simulate_batch` runs many command
sequences (and optionally many models) at once and returns an
:class:`aquarom.results.BatchResult` whose signals have shape ``(n_runs, n_steps)``::

    from aquarom.aqua import preset, simulate, step_command
    res = simulate(preset("pitch"), step_command(50.0, at=0.5), duration=3.0)

The simulation is fixed-step at the controller period ``T`` and deterministic;
``solver=`` is a :class:`~aquarom.integrate.FixedStep` (``"rk4"``, default, or ``"euler"``
for the body over each period, ``substeps``, the blow-up bound ``max_abs``).
``backend="compiled"`` (default) uses the Numba kernel, ``backend="reference"`` the
plain-Python step of :mod:`aquarom.aqua.model`; both give the same numbers.

A run whose body state becomes non-finite, or leaves ``|angle|, |rate| < max_abs``, is a
failed result (``Reason.NON_FINITE`` or ``Reason.BLOW_UP``) holding what was computed
before; the message says when and ends with the remedy.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from ..contract import BACKENDS, check_backend, check_horizon, check_memory, deprecated
from ..errors import ParameterError
from ..integrate.options import FixedStep
from ..results import BatchResult as _CoreBatchResult
from ..results import Reason, SimResult
from . import model as _m
from .params import AxisModel, preset

__all__ = [
    "Command",
    "step_command",
    "piecewise_command",
    "sampled_command",
    "initial_state",
    "simulate",
    "simulate_batch",
    "BACKENDS",
    "MODEL_ID",
    "STATE_NAMES",
    "STATE_UNITS",
    "SIGNAL_UNITS",
]

#: The model id of every result (``info["model"]``).
MODEL_ID = "aqua.axis"
STATE_NAMES: tuple[str, ...] = ("filter_pct", "surface", "angle", "rate")
STATE_UNITS: tuple[str, ...] = ("%", "rad", "rad", "rad/s")
#: Units of the signals of a :func:`simulate_batch` result.
SIGNAL_UNITS: dict[str, str] = {"angle": "rad", "rate": "rad/s", "filter_pct": "%", "surface": "rad", "moment": "N m"}

CommandLike = float | Callable[..., Any] | Sequence[float] | np.ndarray
InitialLike = str | _m.AxisState | Mapping[str, float] | None


@dataclass(frozen=True)
class Command:
    """A piecewise-constant command: ``levels[i]`` [%] holds from ``times[i]`` [s] to ``times[i+1]``.

    Before ``times[0]`` the command is ``levels[0]``. This is how a logged command is
    replayed (zero-order hold between log samples).
    """

    times: np.ndarray
    levels: np.ndarray
    description: str = "piecewise"

    def __post_init__(self) -> None:
        t = np.asarray(self.times, dtype=float).ravel()
        v = np.asarray(self.levels, dtype=float).ravel()
        if t.size == 0 or t.shape != v.shape:
            raise ParameterError(f"Command needs equal, non-empty times and levels, got {t.size} and {v.size}")
        if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise ParameterError("Command.times must be finite and strictly increasing")
        _check_levels(v, "Command.levels")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "levels", v)

    def __call__(self, t: float | Sequence[float] | np.ndarray) -> np.ndarray:
        """The command [%] at times ``t`` [s] (the level of the last switching time at or before ``t``).

        Parameters
        ----------
        t:
            Time(s) [s].
        """
        t = np.asarray(t, dtype=float)
        # 1e-9 s tolerance: a log sample at 0.123 s applies at the grid point 0.123 s
        idx = np.searchsorted(self.times, t + 1e-9, side="right") - 1
        return self.levels[np.clip(idx, 0, self.levels.size - 1)]


def step_command(level: float, at: float = 0.0, before: float = 0.0) -> Command:
    """A step from ``before`` to ``level`` [%] at time ``at`` [s]."""
    return Command(
        np.array([at - 1.0, at]), np.array([before, level]), description=f"step {before:g}->{level:g} % at {at:g} s"
    )


def piecewise_command(times: Sequence[float], levels: Sequence[float]) -> Command:
    """Levels [%] switched at ``times`` [s] (zero-order hold).

    Parameters
    ----------
    times:
        Switching times [s], strictly increasing.
    levels:
        The command from each switching time on [%].
    """
    return Command(np.asarray(times, float), np.asarray(levels, float))


def sampled_command(t: Sequence[float] | np.ndarray, values: Sequence[float] | np.ndarray) -> Command:
    """A logged command (samples ``values`` [%] at times ``t`` [s]) replayed with a zero-order hold."""
    return Command(np.asarray(t, float), np.asarray(values, float), description="sampled")


def _check_levels(v: np.ndarray, what: str) -> None:
    bad = ~np.isfinite(v)
    if bad.any():
        i = int(np.nonzero(bad)[0][0])
        raise ParameterError(f"{what}[{i}] = {v[i]} is not a finite command; valid range [-100, 100] %")
    out = (v < -100.0) | (v > 100.0)
    if out.any():
        i = int(np.nonzero(out)[0][0])
        raise ParameterError(f"{what}[{i}] = {v[i]:g} % is outside the valid range [-100, 100] %")


def initial_state(
    model: AxisModel, kind: InitialLike = "rest", command_pct: float = 0.0, **overrides: float
) -> _m.AxisState:
    """Build an initial state.

    ``kind="rest"``: filter, surface, angle and rate all zero. ``kind="steady"``: the
    steady state under ``command_pct`` (filter at the command, surface settled, body
    turning at the steady rate, angle 0). Keyword overrides (``angle=``, ``rate=``,
    ``filter_pct=``, ``surface=``) replace single entries (SI units).
    """
    if isinstance(kind, _m.AxisState):
        base = kind
    elif isinstance(kind, Mapping):
        bad = set(kind) - set(_m.AxisState._fields)
        if bad:
            raise ParameterError(
                f"unknown initial-state entries {sorted(bad)}; known: {', '.join(_m.AxisState._fields)}"
            )
        base = _m.AxisState(**{k: float(v) for k, v in kind.items()})
    elif kind in (None, "rest"):
        base = _m.AxisState()
    elif kind == "steady":
        ss = _m.steady_state(model, command_pct)
        base = _m.AxisState(float(command_pct), ss["surface"], 0.0, ss["rate"] if math.isfinite(ss["rate"]) else 0.0)
    else:
        raise ParameterError(f"initial = {kind!r} is not valid: use 'rest', 'steady', an AxisState or a dict")
    if overrides:
        bad = set(overrides) - set(_m.AxisState._fields)
        if bad:
            raise ParameterError(
                f"unknown initial-state entries {sorted(bad)}; known: {', '.join(_m.AxisState._fields)}"
            )
        base = base._replace(**{k: float(v) for k, v in overrides.items()})
    for k, v in base._asdict().items():
        if not math.isfinite(v):
            raise ParameterError(f"initial {k} = {v} is not finite")
    return base


def _command_samples(
    command: Any, model: AxisModel, duration: float | None, t0: float
) -> tuple[np.ndarray, np.ndarray, str]:
    T = model.filter.period
    if isinstance(command, (int, float, np.integer, np.floating)) and not isinstance(command, bool):
        if duration is None:
            raise ParameterError("a constant command needs duration [s]")
        n = _n_steps(duration, T)
        cmd = np.full(n, float(command))
        desc = f"constant {float(command):g} %"
    elif callable(command):
        if duration is None:
            raise ParameterError("a command function needs duration [s]")
        n = _n_steps(duration, T)
        t = t0 + np.arange(n) * T
        try:
            cmd = np.asarray(command(t), dtype=float)
            if cmd.shape != t.shape:
                cmd = np.broadcast_to(cmd, t.shape).astype(float)
        except (TypeError, ValueError):
            cmd = np.array([float(cast(Any, command)(float(tt))) for tt in t])
        desc = getattr(command, "description", getattr(command, "__name__", "function"))
    else:
        cmd = np.asarray(command, dtype=float).ravel()
        if cmd.size == 0:
            raise ParameterError("command samples are empty")
        if duration is not None and _n_steps(duration, T) != cmd.size:
            raise ParameterError(
                f"duration = {duration:g} s is {_n_steps(duration, T)} steps of {T:g} s but {cmd.size} command samples were given"
            )
        desc = f"{cmd.size} samples at {T:g} s"
    _check_levels(cmd, "command")
    t = t0 + np.arange(cmd.size) * T
    return t, cmd, str(desc)


def _n_steps(duration: float, T: float) -> int:
    if isinstance(duration, bool) or not isinstance(duration, (int, float, np.integer, np.floating)):
        raise ParameterError(f"duration = {duration!r} s must be a number")
    duration = check_horizon(duration=float(duration))[1]
    n = int(round(duration / T))
    if n < 1:
        raise ParameterError(f"duration = {duration:g} s is shorter than one period T = {T:g} s")
    if n > 50_000_000:
        raise ParameterError(f"duration = {duration:g} s is {n} steps of {T:g} s; the limit is 5e7 steps per run")
    check_memory(
        n * SAMPLE_BYTES,
        what=f"duration = {duration:g} s ({n} steps of {T:g} s)",
        remedy="give a shorter duration (a command of fewer samples)",
    )
    return n


#: estimated bytes per step of an AQUA run (the command and time grid, the recorded states and
#: signals, the result's copies): the memory guard's figure
SAMPLE_BYTES = 16 * 8


def _run(
    cmd: np.ndarray, model: AxisModel, init: _m.AxisState, opts: FixedStep, backend: str, record: bool = True
) -> tuple[np.ndarray, _m.AxisState, int]:
    if backend == "compiled":
        return _m.run_compiled(_m.pack(model, opts), cmd, init, record=record)
    out, state, n_done = _m.run_reference(model, cmd, init, opts)
    return (out if record else out[:, 3:4]), state, n_done


def _failure(final: _m.AxisState, n_done: int, t_start: float, opts: FixedStep) -> tuple[Reason, str]:
    """Why a run stopped after ``n_done`` steps, and the message (without the remedy)."""
    where = f"in step {n_done - 1} (from t = {t_start:g} s)"
    if not (math.isfinite(final.angle) and math.isfinite(final.rate)):
        return Reason.NON_FINITE, (
            f"the body state became non-finite (angle = {final.angle:g} rad, rate = {final.rate:g} rad/s) {where}"
        )
    return Reason.BLOW_UP, (
        f"the body state left |angle|, |rate| < max_abs = {opts.max_abs:g} (angle = {final.angle:.6g} rad, "
        f"rate = {final.rate:.6g} rad/s) {where}"
    )


def _resolve_model(params: Any, what: str = "params") -> AxisModel:
    if isinstance(params, str):
        return preset(params)
    if not isinstance(params, AxisModel):
        raise ParameterError(f"{what} must be an AxisModel or a preset name, got {type(params).__name__}")
    return params


def _is_models(x: Any) -> bool:
    if isinstance(x, AxisModel):
        return True
    return isinstance(x, (list, tuple)) and bool(x) and all(isinstance(m, AxisModel) for m in x)


def simulate(
    params: AxisModel | str,
    command: CommandLike | Command | None = None,
    *,
    duration: float | None = None,
    t0: float = 0.0,
    initial: InitialLike = "rest",
    solver: FixedStep | str = FixedStep(),
    backend: str = "compiled",
    model: AxisModel | None = None,
) -> SimResult:
    """Simulate one axis.

    Parameters
    ----------
    params:
        The axis parameters: an :class:`~aquarom.aqua.params.AxisModel` (e.g. ``preset("pitch")``,
        or your own) or a preset name.
    command:
        The raw (unfiltered) command [%] in [-100, 100]: a constant, a function of
        time ``f(t) -> %`` (vectorised or scalar), samples at the model period, or a
        :class:`Command`.
    duration:
        Length of the run [s]; needed for a constant or a function, implied by samples.
    t0:
        Time of the first sample [s].
    initial:
        ``"rest"`` (default), ``"steady"`` (steady state under the first command), an
        :class:`~aquarom.aqua.model.AxisState` or a dict of its fields (SI units).
    solver:
        The body integrator over each period: a :class:`~aquarom.integrate.FixedStep`
        (``method`` ``"rk4"``, default, or ``"euler"``; ``substeps``; ``max_abs``) or the
        shorthand ``"rk4"`` / ``"euler"``.
    backend:
        ``"compiled"`` (Numba, default) or ``"reference"`` (plain Python).
    model:
        Deprecated (the old name of ``params``): ``simulate(command, model=m)`` still works,
        with a warning, as does the old order ``simulate(command, model, ...)``.

    Returns
    -------
    SimResult
        ``t`` [s] (``t0 + n T``); states ``filter_pct`` [%] and ``surface`` [rad] held
        over each period, ``angle`` [rad] and ``rate`` [rad/s] at ``t``; outputs
        ``command`` [%], ``surface_command`` [rad] (the filtered command as an angle)
        and ``moment`` [N m] (flipper moment, without ``M_off``). ``info`` holds ``model``
        (``"aqua.axis"``), ``axis``, ``solver`` (the options), ``backend``, ``period`` [s],
        ``n_steps``, ``input``, ``initial_state`` and ``final_state``. A run whose body state
        became non-finite (``Reason.NON_FINITE``) or left ``max_abs`` (``Reason.BLOW_UP``) is
        ``status="failed"`` with what was computed before.
    """
    if model is not None:
        deprecated("simulate(command, model=...)", "simulate(params, command, ...)")
        params, command = model, params  # type: ignore[assignment]
    elif isinstance(command, AxisModel) and not isinstance(params, (AxisModel, str)):
        deprecated("simulate(command, model, ...)", "simulate(params, command, ...) (parameters first)")
        params, command = command, params  # type: ignore[assignment]
    axis_model = _resolve_model(params)
    if command is None:
        raise ParameterError("simulate needs a command [%]: simulate(params, command, duration=...)")
    opts = _m.fixed_step(solver)
    backend = check_backend(backend)
    if isinstance(t0, bool) or not (isinstance(t0, (int, float)) and math.isfinite(t0)):
        raise ParameterError(f"t0 = {t0!r} s must be a finite number")
    t, cmd, desc = _command_samples(command, axis_model, duration, float(t0))
    init = initial_state(axis_model, initial, command_pct=float(cmd[0]))
    out, final, n_done = _run(cmd, axis_model, init, opts, backend)
    info = {
        "model": MODEL_ID,
        "axis": axis_model.axis,
        "solver": opts.describe_solver(),
        "backend": backend,
        "period": axis_model.filter.period,
        "n_steps": int(cmd.size),
        "input": desc,
        "initial_state": init._asdict(),
        "final_state": final._asdict(),
    }
    states = out[:, [0, 1, 3, 4]]
    outputs = {"command": cmd, "surface_command": out[:, 0] / 100.0 * axis_model.surface_angle_max, "moment": out[:, 2]}
    units = {"command": "%", "surface_command": "rad", "moment": "N m"}
    if n_done < cmd.size:
        reason, msg = _failure(final, n_done, float(t[n_done - 1]), opts)
        failed = SimResult.failed(
            msg,
            reason=reason,
            state_names=STATE_NAMES,
            state_units=STATE_UNITS,
            t=t[:n_done],
            states=states[:n_done],
            params=axis_model,
            info=info,
        )
        return failed.with_outputs(units, **{k: v[:n_done] for k, v in outputs.items()})
    return SimResult(t, states, STATE_NAMES, STATE_UNITS, axis_model, outputs=outputs, output_units=units, info=info)


def simulate_batch(
    params: AxisModel | str | Sequence[AxisModel],
    commands: Sequence[Sequence[float]] | np.ndarray | None = None,
    *,
    initial: InitialLike | Sequence[_m.AxisState] = "rest",
    solver: FixedStep | str = FixedStep(),
    backend: str = "compiled",
    t0: float = 0.0,
    model: AxisModel | Sequence[AxisModel] | None = None,
) -> _CoreBatchResult:
    """Simulate ``n_runs`` command sequences of ``n_steps`` samples each.

    ``params`` is one model (or preset name) or ``n_runs`` models, all with one period;
    ``commands`` [%] has shape ``(n_runs, n_steps)`` (or ``(n_steps,)`` to share one
    sequence between several models); ``initial`` is one state (or ``"rest"``/``"steady"``)
    or ``n_runs`` states. ``solver`` and ``backend`` as for :func:`simulate`.

    Returns an :class:`aquarom.results.BatchResult`: signals ``angle`` [rad], ``rate`` [rad/s],
    ``filter_pct`` [%], ``surface`` [rad] and ``moment`` [N m] of shape ``(n_runs, n_steps)``
    on ``t`` [s] (the rows of :func:`simulate`'s results; NaN after a run's failure), per-run
    ``reason`` and ``message``, ``params`` (the model of each run), ``inputs`` (each run's
    commands). It equals ``BatchResult.from_results`` of the single runs. The old order
    ``simulate_batch(commands, model, ...)`` (and ``model=``) still works, with a warning.

    Parameters
    ----------
    params:
        One model or preset name, or ``n_runs`` models.
    commands:
        The commands [%], ``(n_runs, n_steps)`` or ``(n_steps,)``.
    initial:
        One state, ``"rest"``/``"steady"``, or ``n_runs`` states.
    solver:
        The fixed-step solver options.
    backend:
        ``"compiled"`` or ``"reference"``.
    t0:
        Time of the first sample [s].
    model:
        Deprecated spelling of ``params``.
    """
    if model is not None:
        deprecated("simulate_batch(commands, model=...)", "simulate_batch(params, commands, ...)")
        params, commands = model, params  # type: ignore[assignment]
    elif _is_models(commands) and not _is_models(params) and not isinstance(params, str):
        deprecated("simulate_batch(commands, model, ...)", "simulate_batch(params, commands, ...) (parameters first)")
        params, commands = commands, params  # type: ignore[assignment]
    if commands is None:
        raise ParameterError("simulate_batch needs commands [%] of shape (n_runs, n_steps)")
    if isinstance(t0, bool) or not (isinstance(t0, (int, float, np.integer, np.floating)) and math.isfinite(t0)):
        raise ParameterError(f"t0 = {t0!r} s is not valid: must be a finite number")
    if isinstance(params, (str, AxisModel)):
        models: tuple[AxisModel, ...] = (_resolve_model(params),)
    else:
        models = tuple(_resolve_model(m, "params[i]") for m in params)
    if not models:
        raise ParameterError("params must be an AxisModel, a preset name or a non-empty sequence of AxisModels")
    opts = _m.fixed_step(solver)
    backend = check_backend(backend)
    cmds = np.asarray(commands, dtype=float)
    if cmds.ndim == 1:
        cmds = np.broadcast_to(cmds, (len(models), cmds.size))
    if cmds.ndim != 2 or cmds.shape[1] == 0:
        raise ParameterError(f"commands must have shape (n_runs, n_steps), got {cmds.shape}")
    n_runs, n = cmds.shape
    check_memory(
        float(n_runs) * n * SAMPLE_BYTES,
        what=f"simulate_batch of {n_runs} runs x {n} steps",
        remedy="split the batch or give shorter commands",
    )
    if len(models) == 1:
        models = models * n_runs
    if len(models) != n_runs:
        raise ParameterError(f"{len(models)} models for {n_runs} command sequences")
    periods = {m.filter.period for m in models}
    if len(periods) != 1:
        raise ParameterError(f"all models of a batch must share one period, got {sorted(periods)}")
    _check_levels(cmds.ravel(), "commands")
    if isinstance(initial, (list, tuple)) and not isinstance(initial, _m.AxisState):
        if len(initial) != n_runs:
            raise ParameterError(f"{len(initial)} initial states for {n_runs} runs")
        inits = [initial_state(m, s, command_pct=float(c[0])) for m, s, c in zip(models, initial, cmds)]
    else:
        inits = [initial_state(m, initial, command_pct=float(c[0])) for m, c in zip(models, cmds)]  # type: ignore[arg-type]
    T = next(iter(periods))
    res = np.empty((5, n_runs, n))
    reasons = np.zeros(n_runs, dtype=np.int16)
    messages = [""] * n_runs
    packed: dict[int, _m.KernelParams] = {}  # one layout per distinct model
    for i in range(n_runs):
        cmd_i = np.ascontiguousarray(cmds[i])
        if backend == "compiled":
            p = packed.get(id(models[i]))
            if p is None:
                p = packed[id(models[i])] = _m.pack(models[i], opts)
            out, final, n_done = _m.run_compiled(p, cmd_i, inits[i])
        else:
            out, final, n_done = _run(cmd_i, models[i], inits[i], opts, backend)
        res[:, i, :] = out.T
        if n_done < n:
            reason, msg = _failure(final, n_done, float(t0) + (n_done - 1) * T, opts)
            reasons[i] = reason
            messages[i] = reason.describe(msg)
    return _CoreBatchResult(
        metrics={},
        reason=reasons,
        message=tuple(messages),
        metric_units=dict(SIGNAL_UNITS),
        t=t0 + np.arange(n) * T,
        signals={"angle": res[3], "rate": res[4], "filter_pct": res[0], "surface": res[1], "moment": res[2]},
        params=models,
        inputs=tuple(cmds),
        info={"model": MODEL_ID, "solver": opts.describe_solver(), "backend": backend, "period": T, "n_steps": n},
    )


def __getattr__(name: str) -> Any:
    if name == "BatchResult":  # the old AQUA batch type: now the one core class
        deprecated("aquarom.aqua.simulation.BatchResult", "aquarom.results.BatchResult")
        return _CoreBatchResult
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
