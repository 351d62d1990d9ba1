"""The middle-offset swimming gait of AQUA's six flippers, eq. (1), and the attitude commands.

Each flipper oscillates as eq. (1)::

    theta_i(t) = A_i sin(omega t + phi_i) + theta_offset_i

with the middle pair at phase ``phi = pi`` relative to the front and rear pairs
("middle-offset" gait, section II-B). Commands in [-100 %, 100 %] act as the paper
describes:

* **pitch** sets ``theta_offset`` with opposite signs on the front and rear pairs
  (a pure pitching moment); the middle pair is unchanged;
* **roll** sets ``theta_offset`` with opposite signs on the left and right sides
  (all three flippers of a side);
* **yaw** increases the amplitude ``A`` on one side and decreases it on the other
  (a thrust differential).

Conventions (body frame x forward, y to starboard/right, z down):

* positive **pitch** = nose up; produced by the front flippers turned up (positive
  offset) and the rear flippers down (negative offset), as in Fig. 2;
* positive **roll** = starboard (right) side down; left flippers up, right flippers down;
* positive **yaw** = nose to starboard (turn right); more amplitude on the left (port) side;
* a positive flipper angle turns the flipper's surface to lift the body at that flipper.

Values the paper does not give are parameters of :class:`MiddleOffsetGait` and are
assumptions: the offset per 100 % pitch or roll command (default 30 deg), the
amplitude change per 100 % yaw command (default 30 deg, so the outer side reaches
60 deg at 100 % and the 50 deg beyond which the paper says thrust degrades at 67 %),
and the oscillation frequency (default 2.5 Hz). The nominal amplitude 30 deg is the
paper's. The single-axis model uses only the *surface angle* of the axis
(:meth:`MiddleOffsetGait.surface_angle`), which this module maps from the command.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError
from ..params import Params, param

__all__ = ["FLIPPERS", "MiddleOffsetGait", "flipper_angles", "amplitudes_and_offsets"]

#: Flipper order of every (n, 6) array: front/middle/rear, left/right.
FLIPPERS: tuple[str, ...] = ("front_left", "middle_left", "rear_left", "front_right", "middle_right", "rear_right")

# per flipper: longitudinal sign (front +1, middle 0, rear -1), lateral sign (left +1, right -1), middle?
_LONG = np.array([1.0, 0.0, -1.0, 1.0, 0.0, -1.0])
_LAT = np.array([1.0, 1.0, 1.0, -1.0, -1.0, -1.0])
_MIDDLE = np.array([False, True, False, False, True, False])


@dataclass(frozen=True)
class MiddleOffsetGait(Params):
    """Parameters of the middle-offset gait and of the command-to-flipper map.

    Angles in rad, frequency in Hz. ``pitch_offset_max``, ``roll_offset_max`` and
    ``yaw_amplitude_change_max`` are the flipper changes produced by a 100 % command.
    """

    amplitude: float = param(
        math.radians(30.0), unit="rad", gt=0, le=math.pi / 2, doc="nominal oscillation amplitude A (paper: 30 deg)"
    )
    frequency: float = param(2.5, unit="Hz", gt=0, le=20, doc="oscillation frequency (assumed; not in the paper)")
    middle_phase: float = param(
        math.pi, unit="rad", ge=-2 * math.pi, le=2 * math.pi, doc="phase of the middle pair (paper: pi)"
    )
    pitch_offset_max: float = param(
        math.radians(30.0), unit="rad", gt=0, le=math.pi / 4, doc="front/rear offset at 100 % pitch (assumed)"
    )
    roll_offset_max: float = param(
        math.radians(30.0), unit="rad", gt=0, le=math.pi / 4, doc="left/right offset at 100 % roll (assumed)"
    )
    yaw_amplitude_change_max: float = param(
        math.radians(30.0), unit="rad", gt=0, le=math.pi / 4, doc="amplitude change per side at 100 % yaw (assumed)"
    )

    def __check_init__(self) -> None:
        if self.yaw_amplitude_change_max > self.amplitude:
            raise ParameterError(
                f"MiddleOffsetGait.yaw_amplitude_change_max = {self.yaw_amplitude_change_max:g} rad exceeds "
                f"amplitude = {self.amplitude:g} rad: the inner side's amplitude would become negative"
            )

    def surface_angle_max(self, axis: str) -> float:
        """Surface angle [rad] of the single-axis model at 100 % command on ``axis``."""
        if axis == "pitch":
            return self.pitch_offset_max
        if axis == "roll":
            return self.roll_offset_max
        if axis == "yaw":
            return self.yaw_amplitude_change_max
        raise ParameterError(f"axis = {axis!r} is not valid: must be one of 'pitch', 'roll', 'yaw'")

    def surface_angle(self, axis: str, command_pct: ArrayLike) -> np.ndarray:
        """Surface angle [rad] for a command [%] (array or scalar)."""
        return np.asarray(command_pct, dtype=float) / 100.0 * self.surface_angle_max(axis)

    def outer_amplitude(self, yaw_command_pct: ArrayLike) -> np.ndarray:
        """Amplitude [rad] of the side that swings more under a yaw command [%]."""
        return self.amplitude + np.abs(np.asarray(yaw_command_pct, dtype=float)) / 100.0 * self.yaw_amplitude_change_max

    def command_for_outer_amplitude(self, amplitude: float) -> float:
        """Yaw command [%] at which the outer side reaches ``amplitude`` [rad] (may exceed 100)."""
        return 100.0 * (amplitude - self.amplitude) / self.yaw_amplitude_change_max


def _check_commands(**cmds: ArrayLike) -> dict[str, np.ndarray]:
    out = {}
    for name, v in cmds.items():
        a = np.asarray(v, dtype=float)
        if not np.all(np.isfinite(a)):
            raise ParameterError(f"{name} command contains NaN or inf")
        if a.size and (a.min() < -100.0 or a.max() > 100.0):
            bad = a.min() if a.min() < -100.0 else a.max()
            raise ParameterError(f"{name} command = {bad:g} % is outside the valid range [-100, 100] %")
        out[name] = a
    return out


def amplitudes_and_offsets(
    gait: MiddleOffsetGait, pitch_pct: ArrayLike = 0.0, roll_pct: ArrayLike = 0.0, yaw_pct: ArrayLike = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Per-flipper amplitude and offset [rad] for (filtered) commands [%].

    Scalar commands give arrays of shape ``(6,)``; commands of shape ``(n,)`` give
    ``(n, 6)``. Order: :data:`FLIPPERS`.
    """
    c = _check_commands(pitch=pitch_pct, roll=roll_pct, yaw=yaw_pct)
    p, r, y = np.broadcast_arrays(c["pitch"], c["roll"], c["yaw"])
    p, r, y = p[..., None], r[..., None], y[..., None]
    offset = _LONG * (p / 100.0) * gait.pitch_offset_max + _LAT * (r / 100.0) * gait.roll_offset_max
    amplitude = gait.amplitude + _LAT * (y / 100.0) * gait.yaw_amplitude_change_max
    return amplitude, offset


def flipper_angles(
    t: ArrayLike,
    gait: MiddleOffsetGait,
    pitch_pct: ArrayLike = 0.0,
    roll_pct: ArrayLike = 0.0,
    yaw_pct: ArrayLike = 0.0,
) -> np.ndarray:
    """Angles of the six flippers [rad], eq. (1), shape ``(n, 6)`` for ``t`` of shape ``(n,)``.

    The commands (scalars or arrays of shape ``(n,)``, in %) are the *filtered*
    commands (the output of eq. (2)); use :func:`aquarom.aqua.model.filter_commands`
    to filter a raw command.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    amplitude, offset = amplitudes_and_offsets(gait, pitch_pct, roll_pct, yaw_pct)
    phase = np.where(_MIDDLE, gait.middle_phase, 0.0)
    wt = 2.0 * np.pi * gait.frequency * t[:, None]
    return amplitude * np.sin(wt + phase) + offset
