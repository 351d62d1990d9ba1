"""Characterising an axis as the paper does: steady-state rate against command, and response time.

The paper's response time (section III) is "the time for the robot to settle to
within 10 % of the steady-state rate" after a command step. :func:`step_response`
starts the robot in its steady state under zero command (turning at the offset rate
``M_off / C`` if there is an offset), steps the command at ``t = 0`` and measures
the time after which the body rate stays within ``band * |r_ss|`` of the steady rate
``r_ss`` (computed analytically by :func:`~aquarom.aqua.model.steady_state`, and
checked against the end of the simulated record).

:func:`characterize` does this at 25/50/75/100 % of both signs (Fig. 3 and Table I)
and summarises the maximum rate, the linearity of the steady rate, where it
saturates, the rate offset, and the response time against command.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from ..contract import deprecated
from ..errors import IntegrationError, ParameterError
from ..metrics import step_metrics
from ..results import Reason
from . import model as _m
from .params import AxisModel
from .simulation import simulate_batch

__all__ = [
    "StepResponse",
    "Characterization",
    "step_response",
    "step_responses",
    "characterize",
    "response_time_curve",
    "default_duration",
]

DEFAULT_COMMANDS: tuple[float, ...] = (25.0, 50.0, 75.0, 100.0)


@dataclass(frozen=True)
class StepResponse:
    """One command step from zero.

    Attributes
    ----------
    command_pct: the step [%].
    steady_rate: steady-state body rate [rad/s] (analytic).
    response_time: time to stay within ``band`` of the steady rate [s] (``inf``: never).
    rise_time: 10-90 % rise time of the rate [s].
    overshoot_pct: peak overshoot of the rate [%] (``overshoot_percent``: deprecated alias).
    peak_rate: extreme rate in the direction of the step [rad/s].
    surface_limited: the torque limit stops the surface short of its command in steady state.
    band: settling band as a fraction of ``|steady_rate|``.
    t, rate: the simulated record [s], [rad/s] (kept only if asked for).
    """

    command_pct: float
    steady_rate: float
    response_time: float
    rise_time: float
    overshoot_pct: float
    peak_rate: float
    surface_limited: bool
    band: float
    t: np.ndarray | None = field(default=None, repr=False)
    rate: np.ndarray | None = field(default=None, repr=False)

    def row(self) -> dict[str, Any]:
        """JSON/table row in the CLI's units (deg/s, s)."""
        return {
            "command_pct": self.command_pct,
            "steady_rate_deg_s": math.degrees(self.steady_rate),
            "response_time_s": self.response_time,
            "rise_time_s": self.rise_time,
            "overshoot_pct": self.overshoot_pct,
            "peak_rate_deg_s": math.degrees(self.peak_rate),
            "surface_limited": self.surface_limited,
        }

    @property
    def overshoot_percent(self) -> float:
        """Deprecated alias of :attr:`overshoot_pct`."""
        deprecated("StepResponse.overshoot_percent", "StepResponse.overshoot_pct")
        return self.overshoot_pct


def default_duration(model: AxisModel) -> float:
    """A record long enough for the rate to settle [s]: 12 times the slowest time constant, >= 4 s."""
    b = model.body
    # slowest body time constant: linear part, or the quadratic part linearised at a slow rate
    c_lin = b.c1 / b.inertia
    tb = 1.0 / c_lin if c_lin > 0 else math.inf
    if b.c2 > 0:
        ss = _m.steady_state(model, 25.0)["rate"]
        c_eq = (b.c1 + 2.0 * b.c2 * abs(ss)) / b.inertia
        tb = min(tb, 1.0 / c_eq) if c_eq > 0 else tb
    if not math.isfinite(tb):
        raise ParameterError("the body has no damping (c1 = c2 = 0): there is no steady-state rate to characterise")
    return float(max(4.0, 12.0 * (model.filter.tau + tb)))


def step_responses(
    model: AxisModel,
    commands: Sequence[float] | np.ndarray,
    *,
    band: float = 0.1,
    duration: float | None = None,
    keep_records: bool = False,
    backend: str = "compiled",
) -> list[StepResponse]:
    """Step responses from zero command to each of ``commands`` [%] (one batch run).

    Parameters
    ----------
    model:
        The axis model.
    commands:
        The step commands [%] (non-zero).
    band:
        Settling band as a fraction of ``|steady rate|`` [-], in (0, 1).
    duration:
        Length of each record [s] (default :func:`default_duration`).
    keep_records:
        Keep each response's time series.
    backend:
        ``"compiled"`` or ``"reference"``.
    """
    cmds = np.asarray(commands, dtype=float).ravel()
    if cmds.size == 0:
        raise ParameterError("commands is empty")
    if np.any(cmds == 0):
        raise ParameterError("a command of 0 % has no step; response time is undefined")
    if not 0 < band < 1:
        raise ParameterError(f"band = {band} is outside the valid range (0, 1)")
    dur = default_duration(model) if duration is None else float(duration)
    T = model.filter.period
    n = int(round(dur / T))
    rest = _m.steady_state(model, 0.0)
    init = _m.AxisState(0.0, rest["surface"], 0.0, rest["rate"])
    batch = simulate_batch(model, np.repeat(cmds[:, None], n, axis=1), initial=init, backend=backend)
    if not batch.ok.all():
        bad = np.flatnonzero(~batch.ok)
        raise IntegrationError(
            f"step response to {cmds[bad].tolist()} % failed: {batch.message[int(bad[0])]}",
            reason=Reason(int(batch.reason[int(bad[0])])),
        )
    t_grid = batch.t
    assert t_grid is not None
    rates = batch["rate"]
    out = []
    for i, c in enumerate(cmds):
        ss = _m.steady_state(model, float(c))
        r_ss = ss["rate"]
        r = rates[i]
        tail = r[-max(2, n // 20) :]
        if (
            abs(tail.mean() - r_ss) > 1e-3 * max(abs(r_ss), 1e-6) + 1e-9
            or np.ptp(tail) > 1e-3 * max(abs(r_ss), 1e-6) + 1e-9
        ):
            raise IntegrationError(
                f"the rate has not settled after {dur:g} s at {c:g} % (end {tail.mean():.6g} rad/s, steady {r_ss:.6g} rad/s); "
                "pass a longer duration"
            )
        if r_ss == 0.0:
            raise ParameterError(f"the steady rate at {c:g} % is zero; response time is undefined")
        m = step_metrics(t_grid, r, band=band, initial=0.0, final=r_ss, t0=0.0)
        out.append(
            StepResponse(
                command_pct=float(c),
                steady_rate=float(r_ss),
                response_time=m.response_time,
                rise_time=m.rise_time,
                overshoot_pct=m.overshoot_percent,
                peak_rate=m.peak,
                surface_limited=bool(abs(ss["surface"]) < abs(c / 100.0 * model.surface_angle_max) * (1 - 1e-12)),
                band=band,
                t=t_grid if keep_records else None,
                rate=r.copy() if keep_records else None,
            )
        )
    return out


def step_response(model: AxisModel, command_pct: float, **kwargs: Any) -> StepResponse:
    """Step response from zero to ``command_pct`` [%] (see :func:`step_responses`)."""
    return step_responses(model, [command_pct], **kwargs)[0]


def response_time_curve(
    model: AxisModel, commands: Sequence[float] | np.ndarray | None = None, *, band: float = 0.1
) -> tuple[np.ndarray, np.ndarray]:
    """Response time [s] against command [%] (default 5 % to 100 % in 5 % steps).

    Parameters
    ----------
    model:
        The axis model.
    commands:
        The step commands [%].
    band:
        Settling band as a fraction of ``|steady rate|`` [-], in (0, 1).
    """
    c = np.arange(5.0, 100.0 + 1e-9, 5.0) if commands is None else np.asarray(commands, float)
    rs = step_responses(model, c, band=band)
    return c, np.array([r.response_time for r in rs])


@dataclass(frozen=True)
class Characterization:
    """What :func:`characterize` found for one axis model.

    Attributes
    ----------
    axis: the axis.
    responses: step responses, positive commands then negative, ascending magnitude.
    band: settling band used.
    max_rate: largest steady-state rate magnitude over the commands [rad/s].
    offset_rate: steady rate under zero command (``M_off / C``) [rad/s].
    saturation_command_pct: command above which the steady rate stops growing (torque limit),
        ``None`` if not within 100 %.
    linearity: steady rate at each positive command divided by the straight line through
        the smallest positive command (1 = linear), ``{command: ratio}``.
    curve_commands, curve_response_time: response time against command, 5 % steps [%], [s].
    """

    axis: str
    responses: tuple[StepResponse, ...]
    band: float
    max_rate: float
    offset_rate: float
    saturation_command_pct: float | None
    linearity: dict[float, float]
    curve_commands: np.ndarray
    curve_response_time: np.ndarray

    def rows(self) -> list[dict[str, Any]]:
        """One table row per step response, in the CLI's units (deg/s, s)."""
        return [r.row() for r in self.responses]

    def response(self, command_pct: float) -> StepResponse:
        """The step response to ``command_pct`` [%]; :class:`KeyError` if there is none.

        Parameters
        ----------
        command_pct:
            The step command [%], exactly as characterised.
        """
        for r in self.responses:
            if r.command_pct == command_pct:
                return r
        raise KeyError(command_pct)

    def to_dict(self) -> dict[str, Any]:
        """The characterisation as JSON-ready data, rates in deg/s and times in s."""
        return {
            "axis": self.axis,
            "band": self.band,
            "rows": self.rows(),
            "max_rate_deg_s": math.degrees(self.max_rate),
            "offset_rate_deg_s": math.degrees(self.offset_rate),
            "saturation_command_pct": self.saturation_command_pct,
            "linearity": {str(k): v for k, v in self.linearity.items()},
            "response_time_curve": {
                "command_pct": self.curve_commands.tolist(),
                "response_time_s": self.curve_response_time.tolist(),
            },
        }


def saturation_command(model: AxisModel) -> float | None:
    """Command [%] above which the torque limit caps the steady state (``None``: not reached at 100 %)."""
    f = model.flipper
    if not math.isfinite(f.t_sat) or f.k1 == 0:
        return None
    if f.form == "small_angle":
        theta = f.t_sat / f.k1 + f.dead_band
    else:
        from scipy.optimize import brentq

        def g(th: float) -> float:
            return (
                f.k1 * ((1 - f.thrust_fraction) * math.sin(th) * math.cos(th) + f.thrust_fraction * math.sin(th))
                - f.t_sat
            )

        if g(model.surface_angle_max - f.dead_band) <= 0:
            return None
        theta = float(cast(Any, brentq)(g, 0.0, model.surface_angle_max - f.dead_band)) + f.dead_band
    pct = 100.0 * theta / model.surface_angle_max
    return float(pct) if pct < 100.0 else None


def characterize(
    model: AxisModel,
    commands: Sequence[float] = DEFAULT_COMMANDS,
    *,
    both_signs: bool = True,
    band: float = 0.1,
    curve: bool = True,
) -> Characterization:
    """Steady-state rate and response time at ``commands`` [%] (both signs by default).

    Parameters
    ----------
    model:
        The axis model.
    commands:
        The step commands [%].
    both_signs:
        Also step to the negated commands.
    band:
        Settling band as a fraction of ``|steady rate|`` [-], in (0, 1).
    curve:
        Also compute the :func:`response_time_curve`.
    """
    pos = sorted({abs(float(c)) for c in commands})
    if not pos or pos[0] == 0 or pos[-1] > 100:
        raise ParameterError(f"commands = {list(commands)} must be non-zero and within [-100, 100] %")
    cmds = pos + ([-c for c in pos] if both_signs else [])
    responses = step_responses(model, cmds, band=band)
    base = responses[0]
    lin = {}
    for r in responses[: len(pos)]:
        lin[r.command_pct] = (r.steady_rate - _m.steady_state_rate(model, 0.0)) / (
            (base.steady_rate - _m.steady_state_rate(model, 0.0)) * r.command_pct / base.command_pct
        )
    if curve:
        cc, ct = response_time_curve(model, band=band)
    else:
        cc, ct = np.zeros(0), np.zeros(0)
    return Characterization(
        axis=model.axis,
        responses=tuple(responses),
        band=band,
        max_rate=max(abs(r.steady_rate) for r in responses),
        offset_rate=_m.steady_state_rate(model, 0.0),
        saturation_command_pct=saturation_command(model),
        linearity=lin,
        curve_commands=cc,
        curve_response_time=ct,
    )


def as_table(ch: Characterization) -> tuple[list[str], list[list[Any]]]:
    """Columns and rows for a printed table."""
    cols = ["command %", "steady rate deg/s", "response time ms", "rise time ms", "overshoot %", "surface limited"]
    rows = [
        [
            r.command_pct,
            math.degrees(r.steady_rate),
            1000 * r.response_time,
            1000 * r.rise_time,
            r.overshoot_pct,
            r.surface_limited,
        ]
        for r in ch.responses
    ]
    return cols, rows
