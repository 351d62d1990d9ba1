"""The gait as servo setpoints: foot trajectories -> inverse kinematics -> joint angles.

A gait is any object with ``foot_positions(t[, scale]) -> (n, 4, 2)``
(leg-plane foot-centre targets [m], legs in
:data:`~aquarom.quadruped.multibody.params.LEG_NAMES` order), ``period`` [s] and
``stance_point() -> (2,)`` (the pose the model is assembled in). The standard
one is :class:`QuadrupedGait`: the seabed-legs model's foot trajectory
(:class:`aquarom.quadruped.gait.FootTrajectory`, the paper's Table 3 form
``x = A_x sin(w t + phi_x) + b_x``, ``y = A_y sin(w t + phi_y) + b_y`` about an
origin) run by every leg with the phase offsets of a symmetrical gait
(:data:`aquarom.quadruped.gait.GAITS`, default the lateral-sequence walk, legs a
quarter cycle apart, as the paper's "out of phase in pi/2").

:func:`joint_setpoints` turns a gait into the eight active joints' angle and
rate setpoints on the simulation's step grid: a standing phase at the gait's
pose at time 0 first, then the gait with its amplitudes ramped in smoothly.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...contract import check_array, check_number
from ...errors import ParameterError
from ..fivebar import LegGeometry, inverse_kinematics
from ..gait import GAITS, TRAJECTORY_PRESETS, FootTrajectory, leg_phase_offsets
from .params import LEG_NAMES

__all__ = ["QuadrupedGait", "joint_setpoints", "stride_amplitude_for_speed", "gait_from_preset"]


@dataclass(frozen=True)
class QuadrupedGait:
    """Four legs running one foot trajectory with a gait's phase offsets.

    Attributes
    ----------
    trajectory: the foot trajectory (leg frame of :mod:`aquarom.quadruped.fivebar`, m).
    gait: name in :data:`aquarom.quadruped.gait.GAITS` (``walk``, ``trot``, ...).
    name: label for reports.
    """

    trajectory: FootTrajectory = field(default_factory=lambda: TRAJECTORY_PRESETS["walk_demo"])
    gait: str = "walk"
    name: str = "custom"

    def __post_init__(self) -> None:
        if self.gait not in GAITS:
            raise ParameterError(f"QuadrupedGait.gait = {self.gait!r} is not a known gait; known: {', '.join(GAITS)}")

    @property
    def period(self) -> float:
        """Gait cycle T = 2 pi / frequency [s]."""
        return self.trajectory.period

    @property
    def offsets(self) -> np.ndarray:
        """Phase offsets of the legs (fraction of the cycle), :data:`LEG_NAMES` order."""
        off = leg_phase_offsets(self.gait)
        return np.array([off[L] for L in LEG_NAMES])

    def foot_positions(self, t: Any, scale: Any = 1.0) -> np.ndarray:
        """Foot targets [m], shape ``(n, 4, 2)``; ``scale`` (scalar or ``(n,)``) multiplies the amplitudes only."""
        t = np.atleast_1d(check_array("t", t, "s"))
        s = np.broadcast_to(check_array("scale", scale), t.shape)[:, None]
        tr = self.trajectory
        tt = t[:, None] - tr.delay - self.offsets[None, :] * tr.period
        x = tr.origin_x + tr.x.bias + s * tr.x.amplitude * np.sin(tr.x.frequency * tt + tr.x.phase)
        y = tr.origin_y + tr.y.bias + s * tr.y.amplitude * np.sin(tr.y.frequency * tt + tr.y.phase)
        return np.stack([x, y], axis=-1)

    def stance_point(self) -> np.ndarray:
        """The ellipse centre (origin + bias) [m]: the pose the model is assembled in."""
        tr = self.trajectory
        return np.array([tr.origin_x + tr.x.bias, tr.origin_y + tr.y.bias])

    def with_amplitude(self, amp_x: float | None = None, amp_y: float | None = None) -> QuadrupedGait:
        """A copy with new x / y amplitudes [m].

        Parameters
        ----------
        amp_x:
            New amplitude of the foot trajectory along x [m] (None: keep).
        amp_y:
            New amplitude of the foot trajectory along y [m] (None: keep).
        """
        ch = {}
        if amp_x is not None:
            ch["x.amplitude"] = check_number("amp_x", amp_x, "m")
        if amp_y is not None:
            ch["y.amplitude"] = check_number("amp_y", amp_y, "m")
        return QuadrupedGait(self.trajectory.replace(**ch), self.gait, self.name)

    def to_dict(self) -> dict[str, Any]:
        """The gait as JSON-ready data: its name, gait type, per-leg phase offsets and foot trajectory."""
        return {
            "name": self.name,
            "gait": self.gait,
            "offsets": self.offsets.tolist(),
            "trajectory": self.trajectory.to_dict(),
        }


def gait_from_preset(name: str = "walk_demo", gait: str = "walk") -> QuadrupedGait:
    """A :class:`QuadrupedGait` from a foot-trajectory preset of :mod:`aquarom.quadruped.gait`."""
    return QuadrupedGait(TRAJECTORY_PRESETS[name], gait, name)


def stride_amplitude_for_speed(speed: float, omega: float, duty: float = 0.5) -> float:
    """x amplitude [m] giving body ``speed`` [m/s] at gait frequency ``omega`` [rad/s], no slip.

    A foot on a sinusoidal ellipse in stance over a fraction ``duty`` [-] of the cycle
    (centred on its lowest point) sweeps ``2 A sin(pi duty)`` backwards relative to
    the hip while the body moves ``speed * duty * T``; so
    ``A = speed * duty * T / (2 sin(pi duty))`` with ``T = 2 pi / omega``
    (``duty = 0.5``: ``A = speed pi / (2 omega)``... the lower half of the ellipse).
    """
    duty = check_number("duty", duty, gt=0, lt=1)
    speed = check_number("speed", speed, "m/s", ge=0)
    omega = check_number("omega", omega, "rad/s", gt=0)
    T = 2 * math.pi / omega
    return speed * duty * T / (2 * math.sin(math.pi * duty))


def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def joint_setpoints(
    gait: Any,
    geom: LegGeometry,
    t: np.ndarray,
    *,
    settle_time: float = 0.0,
    ramp_time: float = 0.0,
    ik: Callable[..., Any] | None = None,
) -> dict[str, np.ndarray]:
    """Active-joint setpoints on the time grid ``t`` [s].

    For ``t < settle_time`` the robot stands at the gait's pose at gait time 0;
    then the gait runs (gait time ``t - settle_time``) with its amplitudes ramped
    smoothly from 0 to 1 over ``ramp_time`` (for gaits whose ``foot_positions``
    accepts a ``scale``). ``ik(geom, p)`` maps ``(..., 2)`` foot targets to
    ``(..., 2)`` crank angles (default
    :func:`aquarom.quadruped.fivebar.inverse_kinematics`, which raises
    :class:`~aquarom.errors.WorkspaceError` outside the workspace).

    Returns ``q (n, 8)`` [rad], ``qd (n, 8)`` [rad/s] (columns LF_q1, LF_q2,
    RF_q1, ...), ``feet (n, 4, 2)`` [m] and ``gait_time (n,)`` [s].

    Parameters
    ----------
    gait:
        The gait (foot trajectories).
    geom:
        The five-bar leg geometry.
    t:
        The time grid [s].
    settle_time:
        Time the robot stands at the gait's initial pose before the gait starts [s].
    ramp_time:
        Time over which the gait's amplitudes ramp from 0 to 1 [s].
    ik:
        Inverse kinematics ``ik(geom, p)`` (default: the five-bar's).
    """
    ik = ik or inverse_kinematics
    t = np.asarray(t, dtype=float)
    tg = np.maximum(t - settle_time, 0.0)
    scale = _smoothstep(tg / ramp_time) if ramp_time > 0 else np.ones_like(tg)
    try:
        feet = gait.foot_positions(tg, scale)
    except TypeError:
        feet = gait.foot_positions(tg)
    feet = np.asarray(feet, dtype=float)
    if feet.shape != (t.size, 4, 2):
        raise ParameterError(
            f"gait.foot_positions(t) returned shape {feet.shape}: must be (n, 4, 2) foot targets [m] for n = {t.size} times"
        )
    bad = ~np.isfinite(feet)
    if bad.any():
        i = int(np.argwhere(bad)[0][0])
        raise ParameterError(
            f"gait.foot_positions(t) returned NaN or inf at gait time t = {tg[i]:.4g} s: foot targets [m] must be finite"
        )
    q = np.asarray(ik(geom, feet), dtype=float).reshape(t.size, 8)
    q = np.unwrap(q, axis=0)
    qd = np.asarray(np.gradient(q, t, axis=0)) if t.size > 1 else np.zeros_like(q)
    qd[t < settle_time] = 0.0
    return {"q": q, "qd": qd, "feet": feet, "gait_time": tg}
