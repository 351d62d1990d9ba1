"""Synthetic IMU logs from any axis model, so the whole workflow can be tried without a robot.

:func:`command_sequence` builds test manoeuvres like the paper's (series of
+-p % commands with pauses, Fig. 5-10); :func:`synthesize` simulates a model, samples
it at an IMU rate and adds IMU-like errors (:class:`ImuNoise`: white noise, a
constant bias and an optional drift on the angle; white noise and a bias on the
rate). Everything is deterministic for a given ``seed``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, overload

import numpy as np

from ..errors import ParameterError
from ..params import Params, param
from .params import AxisModel
from .simulation import Command, simulate

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["ImuNoise", "command_sequence", "synthesize", "PATTERNS"]

PATTERNS: tuple[str, ...] = ("doublets", "steps", "levels")


@dataclass(frozen=True)
class ImuNoise(Params):
    """IMU-like measurement errors (defaults: a MEMS IMU such as the paper's 3DM-GX1)."""

    angle_noise: float = param(math.radians(0.3), unit="rad", ge=0, le=1, doc="standard deviation of white angle noise")
    angle_bias: float = param(
        math.radians(1.0), unit="rad", ge=-math.pi, le=math.pi, doc="constant angle bias (mounting, heading reference)"
    )
    angle_drift: float = param(
        0.0, unit="rad/s", ge=-1, le=1, doc="linear angle drift (e.g. heading drift; not modelled by the fit)"
    )
    rate_noise: float = param(
        math.radians(0.5), unit="rad/s", ge=0, le=10, doc="standard deviation of white rate noise"
    )
    rate_bias: float = param(math.radians(0.2), unit="rad/s", ge=-10, le=10, doc="constant rate bias")

    @classmethod
    def none(cls) -> ImuNoise:
        """No measurement error at all."""
        return cls(0.0, 0.0, 0.0, 0.0, 0.0)


def command_sequence(
    level: float | Sequence[float] = 100.0,
    duration: float = 30.0,
    *,
    kind: str = "doublets",
    hold: tuple[float, float] = (1.0, 2.5),
    gap: tuple[float, float] = (0.5, 1.5),
    start: float = 0.5,
    quantum: float = 0.01,
    seed: int = 0,
) -> Command:
    """A test manoeuvre [%] over ``[0, duration]`` s.

    Parameters
    ----------
    level:
        Command magnitude [%] (or several, drawn at random for ``"levels"``).
    duration:
        Length [s].
    kind:
        ``"doublets"``: +-level pairs (random order) separated by zero-command pauses, so
        the angle returns near its start; ``"steps"``: +level, -level, ... with pauses;
        ``"levels"``: random magnitudes from ``level`` and random signs, with pauses.
    hold, gap:
        Ranges [s] of the hold and pause durations (uniform).
    start:
        Zero command before the first step [s].
    quantum:
        Switching times are multiples of this [s] (use the log period, so the log
        records each switch exactly).
    seed:
        Random seed (deterministic).
    """
    if kind not in PATTERNS:
        raise ParameterError(f"kind = {kind!r} is not valid: must be one of {', '.join(map(repr, PATTERNS))}")
    levels = np.atleast_1d(np.asarray(level, dtype=float))
    if levels.size == 0 or np.any(levels <= 0) or np.any(levels > 100):
        raise ParameterError(f"level = {level!r} must be in (0, 100] %")
    if not (duration > 0 and math.isfinite(duration)):
        raise ParameterError(f"duration = {duration!r} s is outside the valid range (0, inf)")
    for name, (lo, hi) in (("hold", hold), ("gap", gap)):
        if not (0 < lo <= hi):
            raise ParameterError(f"{name} = ({lo}, {hi}) s must satisfy 0 < min <= max")
    if not (quantum > 0):
        raise ParameterError(f"quantum = {quantum!r} s must be > 0")
    rng = np.random.default_rng(seed)
    q = lambda x: max(quantum, round(x / quantum) * quantum)  # noqa: E731
    times, vals = [0.0], [0.0]
    t = q(start)
    sign = 1.0
    while t < duration:
        if kind == "doublets":
            sign = 1.0 if rng.random() < 0.5 else -1.0
            h = q(rng.uniform(*hold))
            mag = float(levels[0])
            seq = [(sign * mag, h), (0.0, q(rng.uniform(*gap))), (-sign * mag, h), (0.0, q(rng.uniform(*gap)))]
        elif kind == "steps":
            seq = [(sign * float(levels[0]), q(rng.uniform(*hold))), (0.0, q(rng.uniform(*gap)))]
            sign = -sign
        else:
            mag = float(rng.choice(levels))
            s = 1.0 if rng.random() < 0.5 else -1.0
            seq = [(s * mag, q(rng.uniform(*hold))), (0.0, q(rng.uniform(*gap)))]
        for v, d in seq:
            if t >= duration:
                break
            times.append(round(t, 9))
            vals.append(v)
            t += d
    return Command(np.array(times), np.array(vals), description=f"{kind} {levels.tolist()} % seed {seed}")


@overload
def synthesize(
    model: AxisModel,
    command: Command | None = None,
    *,
    duration: float = 30.0,
    level: float | Sequence[float] = 100.0,
    kind: str = "doublets",
    hold: tuple[float, float] = (1.0, 2.5),
    gap: tuple[float, float] = (0.5, 1.5),
    rate_hz: float = 100.0,
    noise: ImuNoise | None = None,
    initial_angle: float = 0.0,
    seed: int = 0,
    return_truth: Literal[False] = False,
) -> pd.DataFrame: ...


@overload
def synthesize(
    model: AxisModel,
    command: Command | None = None,
    *,
    duration: float = 30.0,
    level: float | Sequence[float] = 100.0,
    kind: str = "doublets",
    hold: tuple[float, float] = (1.0, 2.5),
    gap: tuple[float, float] = (0.5, 1.5),
    rate_hz: float = 100.0,
    noise: ImuNoise | None = None,
    initial_angle: float = 0.0,
    seed: int = 0,
    return_truth: Literal[True],
) -> tuple[pd.DataFrame, dict[str, Any]]: ...


def synthesize(
    model: AxisModel,
    command: Command | None = None,
    *,
    duration: float = 30.0,
    level: float | Sequence[float] = 100.0,
    kind: str = "doublets",
    hold: tuple[float, float] = (1.0, 2.5),
    gap: tuple[float, float] = (0.5, 1.5),
    rate_hz: float = 100.0,
    noise: ImuNoise | None = None,
    initial_angle: float = 0.0,
    seed: int = 0,
    return_truth: bool = False,
) -> pd.DataFrame | tuple[pd.DataFrame, dict[str, Any]]:
    """A synthetic log of ``model`` as a DataFrame with the log schema's columns.

    ``command`` defaults to :func:`command_sequence` ``(level, duration, kind=..., seed=seed)``
    with switching times on the log grid. The robot starts at rest at ``initial_angle``
    [rad]. The IMU is sampled at ``rate_hz`` [Hz] (the model record at the period
    ``T`` is interpolated at the sample times). ``df.attrs["header"]`` holds lines
    for a CSV header saying what was simulated. With ``return_truth`` the result is
    ``(df, truth)`` where ``truth`` has the noise-free ``angle`` [rad] and ``rate``
    [rad/s] at the sample times and the ``command`` object.

    Parameters
    ----------
    model:
        The axis model.
    command:
        The command [%] (default: a random :func:`command_sequence`).
    duration:
        Length of the log [s].
    level:
        Command magnitude(s) of the default sequence [%].
    kind:
        Kind of the default sequence (``"doublets"``, ...; see :func:`command_sequence`).
    hold, gap:
        Ranges [s] of the default sequence's hold and pause durations (uniform).
    rate_hz:
        IMU sample rate [Hz].
    noise:
        The IMU noise model (None: the default :class:`ImuNoise`).
    initial_angle:
        The starting body angle [rad].
    seed:
        Random seed.
    return_truth:
        Also return the noise-free signals.
    """
    if not (rate_hz > 0 and math.isfinite(rate_hz)):
        raise ParameterError(f"rate_hz = {rate_hz!r} Hz is outside the valid range (0, inf)")
    T = model.filter.period
    if rate_hz > 1.0 / T + 1e-9:
        raise ParameterError(f"rate_hz = {rate_hz:g} Hz exceeds the model rate 1/T = {1.0 / T:g} Hz")
    noise = ImuNoise() if noise is None else noise
    dt_log = 1.0 / rate_hz
    if command is None:
        command = command_sequence(level, duration, kind=kind, hold=hold, gap=gap, quantum=dt_log, seed=seed)
    res = simulate(model, command, duration=duration + T, initial={"angle": float(initial_angle)})
    res.raise_for_status()
    n_log = int(math.floor(duration * rate_hz + 1e-9)) + 1
    t_log = np.round(np.arange(n_log) * dt_log, 12)
    ang = np.interp(t_log, res.t, res["angle"])
    rate = np.interp(t_log, res.t, res["rate"])
    cmd = command(t_log)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7919]))
    ang_m = ang + noise.angle_bias + noise.angle_drift * t_log + noise.angle_noise * rng.standard_normal(n_log)
    rate_m = rate + noise.rate_bias + noise.rate_noise * rng.standard_normal(n_log)
    import pandas as pd

    df = pd.DataFrame(
        {"time_s": t_log, "command_pct": cmd, "angle_deg": np.degrees(ang_m), "rate_deg_s": np.degrees(rate_m)}
    )
    df.attrs["header"] = [
        f"aquarom synthetic AQUA {model.axis} log; seed {seed}; IMU {rate_hz:g} Hz; command: {command.description}",
        "noise: " + ", ".join(f"{r['name']}={r['value']:.6g} {r['unit']}" for r in noise.describe()),
        "model: " + ", ".join(f"{r['name']}={r['value']}" for r in model.describe()),
    ]
    if return_truth:
        return df, {"angle": ang, "rate": rate, "command": command}
    return df
