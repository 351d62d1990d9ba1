"""Foot trajectories from sinusoidal x, y signals (the paper's Table 3), joint
angles and speeds over time (Fig. 8), and leg phase offsets of quadruped gaits.

Each coordinate follows a Simulink "Sine Wave" block:
``s(t) = amplitude sin(frequency t + phase) + bias`` (m, rad/s, rad), added to an
``origin`` point of the leg frame (the paper takes the base origin O, i.e. origin
(0, 0)). With Table 3's phases the foot runs an ellipse clockwise in the x-y
plane (y up): forwards (+x) while lifted, backwards while low, so a body on
these legs walks towards +x.

Gaits: four legs LF, RF, LH, RH (left/right, fore/hind) run the same foot
trajectory delayed by a fraction of the cycle (:data:`GAITS`, after Hildebrand 1965,
"Symmetrical gaits of horses", Science 150: 701-708): the signal of a leg with
offset f is s(t - f T), T = 2 pi / frequency.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..contract import check_array, check_number
from ..errors import ParameterError, WorkspaceError
from ..params import Params, PresetRegistry, param
from ..results import SimResult
from .fivebar import (
    DEFAULT_SINGULAR_TOL,
    PAPER_LEG,
    LegGeometry,
    _ik_raw,
    _singularity_raw,
    home_pose,
    inverse_kinematics,
    jacobian,
    joint_torques,
    nearest_reachable,
)

__all__ = [
    "GaitOffsets",
    "SineSignal",
    "FootTrajectory",
    "TRAJECTORY_PRESETS",
    "TABLE3",
    "GAITS",
    "LEGS",
    "leg_phase_offsets",
    "gait_trajectories",
    "joint_trajectory",
    "implied_speed",
    "stride_length",
    "check_trajectory",
    "stance_torques",
]

LEGS = ("LF", "RF", "LH", "RH")


@dataclass(frozen=True)
class GaitOffsets(Params):
    """Phase offsets of the four legs of a symmetrical gait, as fractions of the cycle in [0, 1).

    A leg with offset f runs the foot signal s(t - f T). ``offsets["LF"]``, :meth:`items`,
    :meth:`keys` and ``dict(offsets)`` read it like the ``{leg: offset}`` mapping it replaces.
    """

    lf: float = param(0.0, unit="cycle", ge=0, lt=1, doc="left fore leg")
    rf: float = param(0.0, unit="cycle", ge=0, lt=1, doc="right fore leg")
    lh: float = param(0.0, unit="cycle", ge=0, lt=1, doc="left hind leg")
    rh: float = param(0.0, unit="cycle", ge=0, lt=1, doc="right hind leg")

    def as_dict(self) -> dict[str, float]:
        """``{"LF": .., "RF": .., "LH": .., "RH": ..}`` (the order of :data:`LEGS`)."""
        return {leg: float(getattr(self, leg.lower())) for leg in LEGS}

    def __getitem__(self, leg: str) -> float:
        if leg not in LEGS:
            raise ParameterError(f"unknown leg {leg!r}; legs: {', '.join(LEGS)}")
        return float(getattr(self, leg.lower()))

    def items(self) -> list[tuple[str, float]]:
        """``(leg, offset)`` pairs in the order of :data:`LEGS`."""
        return list(self.as_dict().items())

    def keys(self) -> tuple[str, ...]:
        """The legs, :data:`LEGS` (so ``dict(offsets)`` gives the ``{leg: offset}`` mapping)."""
        return LEGS


_HILDEBRAND = "Hildebrand 1965, 'Symmetrical gaits of horses', Science 150: 701-708"

#: leg phase offsets (fraction of the cycle) of symmetrical gaits (Hildebrand 1965)
GAITS: PresetRegistry[GaitOffsets] = PresetRegistry("gait")
GAITS.register(
    "walk",
    GaitOffsets(lh=0.0, lf=0.25, rh=0.5, rf=0.75),
    source=f"{_HILDEBRAND}: lateral-sequence walk, LH, LF, RH, RF footfalls a quarter cycle apart",
)
GAITS.register(
    "trot",
    GaitOffsets(lf=0.0, rh=0.0, rf=0.5, lh=0.5),
    source=f"{_HILDEBRAND}: trot, diagonal pairs in phase, half a cycle apart",
)
GAITS.register(
    "pace",
    GaitOffsets(lf=0.0, lh=0.0, rf=0.5, rh=0.5),
    source=f"{_HILDEBRAND}: pace, lateral pairs in phase, half a cycle apart",
)
GAITS.register(
    "bound",
    GaitOffsets(lf=0.0, rf=0.0, lh=0.5, rh=0.5),
    source="fore and hind pairs in phase, half a cycle apart (bound)",
)
GAITS.register("pronk", GaitOffsets(), source="all four legs in phase (pronk)")


@dataclass(frozen=True)
class SineSignal(Params):
    """``amplitude sin(frequency t + phase) + bias`` (a Simulink Sine Wave block)."""

    amplitude: float = param(0.0, unit="m", doc="amplitude (may be negative, as in Table 3)")
    bias: float = param(0.0, unit="m", doc="bias (offset)")
    frequency: float = param(4.0, unit="rad/s", gt=0, doc="angular frequency")
    phase: float = param(0.0, unit="rad", doc="phase")

    def value(self, t: ArrayLike) -> np.ndarray:
        """s(t) [m]."""
        return self.amplitude * np.sin(self.frequency * check_array("t", t, "s") + self.phase) + self.bias

    def rate(self, t: ArrayLike) -> np.ndarray:
        """ds/dt [m/s].

        Parameters
        ----------
        t:
            Time [s].
        """
        return self.amplitude * self.frequency * np.cos(self.frequency * check_array("t", t, "s") + self.phase)

    def accel(self, t: ArrayLike) -> np.ndarray:
        """d2s/dt2 [m/s^2].

        Parameters
        ----------
        t:
            Time [s].
        """
        return -self.amplitude * self.frequency**2 * np.sin(self.frequency * check_array("t", t, "s") + self.phase)


@dataclass(frozen=True)
class FootTrajectory(Params):
    """Foot target p(t) = origin + (x(t), y(t)) in the leg frame [m]."""

    x: SineSignal = field(default=SineSignal(amplitude=-4.2e-4, bias=-6.8e-4, frequency=4.0, phase=math.pi / 2))
    y: SineSignal = field(default=SineSignal(amplitude=0.5e-3, bias=-1.2e-3, frequency=4.0, phase=0.0))
    origin_x: float = param(0.0, unit="m", doc="x of the point the signals are added to (paper: base origin O)")
    origin_y: float = param(0.0, unit="m", doc="y of the point the signals are added to")
    sample_time: float = param(0.008, unit="s", gt=0, doc="sample time of the signal blocks (Table 3)")
    delay: float = param(0.0, unit="s", doc="time delay (gait phase offset of this leg)")

    def __check_init__(self) -> None:
        if not math.isclose(self.x.frequency, self.y.frequency, rel_tol=1e-12):
            raise ParameterError(
                f"FootTrajectory: x.frequency = {self.x.frequency:g} and y.frequency = {self.y.frequency:g} rad/s "
                "must be equal for a closed foot path"
            )

    @property
    def frequency(self) -> float:
        """Angular frequency [rad/s]."""
        return self.x.frequency

    @property
    def period(self) -> float:
        """Cycle period T = 2 pi / frequency [s]."""
        return 2 * math.pi / self.frequency

    def position(self, t: ArrayLike) -> np.ndarray:
        """p(t) (..., 2) [m]."""
        tt = check_array("t", t, "s") - self.delay
        return np.stack([self.origin_x + self.x.value(tt), self.origin_y + self.y.value(tt)], axis=-1)

    def velocity(self, t: ArrayLike) -> np.ndarray:
        """dp/dt (..., 2) [m/s].

        Parameters
        ----------
        t:
            Time [s].
        """
        tt = check_array("t", t, "s") - self.delay
        return np.stack([self.x.rate(tt), self.y.rate(tt)], axis=-1)

    def acceleration(self, t: ArrayLike) -> np.ndarray:
        """d2p/dt2 (..., 2) [m/s^2].

        Parameters
        ----------
        t:
            Time [s].
        """
        tt = check_array("t", t, "s") - self.delay
        return np.stack([self.x.accel(tt), self.y.accel(tt)], axis=-1)

    def times(self, cycles: float = 1.0, *, dt: float | None = None) -> np.ndarray:
        """Sample times over ``cycles`` periods at ``dt`` (default: the sample time) [s]."""
        cycles = check_number("cycles", cycles, gt=0)
        dt = self.sample_time if dt is None else check_number("dt", dt, "s", gt=0)
        n = int(round(cycles * self.period / dt))
        return np.arange(n + 1) * dt

    def about(self, origin: ArrayLike) -> FootTrajectory:
        """A copy with the signals added to ``origin`` (2,) [m]."""
        o = check_array("origin", origin, "m")
        if o.shape != (2,):
            raise ParameterError(f"origin must have shape (2,) (x, y in m), got {o.shape}")
        return self.replace(origin_x=float(o[0]), origin_y=float(o[1]))

    def scaled(self, factor: float) -> FootTrajectory:
        """A copy with amplitudes and biases multiplied by ``factor`` [-] (same frequency and phases)."""
        factor = check_number("factor", factor)
        return self.replace(
            **{
                "x.amplitude": self.x.amplitude * factor,
                "x.bias": self.x.bias * factor,
                "y.amplitude": self.y.amplitude * factor,
                "y.bias": self.y.bias * factor,
            }
        )


TRAJECTORY_PRESETS: PresetRegistry[FootTrajectory] = PresetRegistry("foot trajectory")
TABLE3 = TRAJECTORY_PRESETS.register(
    "table3",
    FootTrajectory(),
    source="Pérez Bayas et al., Table 3 (x: A = -4.2e-4 m, bias -6.8e-4 m, 4 rad/s, phase pi/2; y: A = 0.5e-3 m, "
    "bias -1.2e-3 m, 4 rad/s, phase 0; sample time 0.008 s), about the base origin O as the paper states",
    description="as published: these sub-millimetre targets about O lie outside the leg's workspace",
)
TRAJECTORY_PRESETS.register(
    "table3-home",
    FootTrajectory().about(home_pose(PAPER_LEG)),
    source="Table 3's signals added to our home stance point of the paper leg (fivebar.home_pose) instead of O",
    description="OUR CHOICE: Table 3 as offsets about a reachable stance point (sub-millimetre stride)",
)
TRAJECTORY_PRESETS.register(
    "walk-demo",
    FootTrajectory(
        x=SineSignal(amplitude=-0.04, bias=0.0, frequency=4.0, phase=math.pi / 2),
        y=SineSignal(amplitude=0.02, bias=0.03, frequency=4.0, phase=0.0),
    ).about(home_pose(PAPER_LEG)),
    source="OUR CHOICE (not from the paper): Table 3's shape and frequency with a 80 mm stride and a 40 mm lift about the home point",
    description="a walking trajectory that stays inside the paper leg's workspace",
)


def leg_phase_offsets(gait: str = "walk") -> dict[str, float]:
    """Phase offsets of the four legs (fraction of the cycle, in [0, 1)) for the :data:`GAITS` preset ``gait``."""
    return GAITS[gait].as_dict()


def gait_trajectories(traj: FootTrajectory, gait: str = "walk") -> dict[str, FootTrajectory]:
    """The foot trajectory of each leg (LF, RF, LH, RH), delayed by its gait offset."""
    return {leg: traj.replace(delay=f * traj.period) for leg, f in leg_phase_offsets(gait).items()}


def stride_length(traj: FootTrajectory) -> float:
    """Fore-aft sweep of the foot 2 |A_x| [m] (the distance the body advances per cycle without slip)."""
    return 2.0 * abs(traj.x.amplitude)


def implied_speed(traj: FootTrajectory) -> float:
    """Body speed implied by a non-slipping stance foot: stride / period = |A_x| omega / pi [m/s].

    (The stance is the lower half of the ellipse: the foot sweeps 2 |A_x| backwards
    relative to the body each cycle.)
    """
    return stride_length(traj) / traj.period


def check_trajectory(
    geom: LegGeometry, traj: FootTrajectory, t: Any, *, tol: float = DEFAULT_SINGULAR_TOL
) -> np.ndarray:
    """Raise :class:`WorkspaceError` at the first sample time whose target is
    unreachable or singular (naming the time, the point and the nearest reachable
    point); returns the joint angles (n, 2) [rad] otherwise.

    Parameters
    ----------
    geom:
        The leg geometry.
    traj:
        The foot trajectory.
    t:
        Sample times [s].
    tol:
        Least singularity measure counted as regular [-] (the measures are sines and a
        normalised determinant, see :class:`~aquarom.quadruped.fivebar.Singularity`).
    """
    t = np.asarray(t, dtype=float)
    p = traj.position(t)
    q, ok = _ik_raw(geom, p)
    s1, s2, par, foot, okc = _singularity_raw(geom, q)
    good = ok & okc & (np.abs(s1) >= tol) & (np.abs(s2) >= tol) & (np.abs(par) >= tol) & (np.abs(foot) >= tol)
    if not np.all(good):
        i = int(np.nonzero(~good)[0][0])
        near = nearest_reachable(geom, p[i], tol=tol)
        raise WorkspaceError(
            f"foot trajectory leaves the workspace at t = {t[i]:.4g} s: target ({p[i, 0]:.6g}, {p[i, 1]:.6g}) m "
            f"is unreachable or singular ({int((~good).sum())} of {t.size} samples); nearest reachable point "
            f"({near[0]:.6g}, {near[1]:.6g}) m",
            point=p[i].tolist(),
            nearest=near.tolist(),
        )
    return q


def joint_trajectory(
    geom: LegGeometry,
    traj: FootTrajectory | Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    t: Any | None = None,
    *,
    tol: float = DEFAULT_SINGULAR_TOL,
) -> SimResult:
    """Joint angles and speeds along a foot trajectory (the paper's Fig. 8).

    ``traj`` is a :class:`FootTrajectory` or any callable ``f(t) -> (p, v)`` giving
    foot positions (n, 2) [m] and velocities (n, 2) [m/s]. ``t`` defaults to one
    cycle at the trajectory's sample time. Returns a :class:`SimResult` with states
    ``q1, q2`` [rad] and outputs ``omega1, omega2`` [rad/s] (omega = J^-1 dp/dt),
    ``x, y`` [m], ``vx, vy`` [m/s]. Raises :class:`WorkspaceError` if any target is
    outside the workspace or singular.

    Parameters
    ----------
    geom:
        The leg geometry.
    traj:
        The foot trajectory, or ``f(t) -> (p, v)`` [m, m/s].
    t:
        Sample times [s] (default: one cycle).
    tol:
        Least singularity measure counted as regular [-] (the measures are sines and a
        normalised determinant, see :class:`~aquarom.quadruped.fivebar.Singularity`).
    """
    if isinstance(traj, FootTrajectory):
        t = traj.times() if t is None else np.asarray(t, dtype=float)
        p, v = traj.position(t), traj.velocity(t)
        q = check_trajectory(geom, traj, t, tol=tol)
        desc: Any = traj.to_dict()
    else:
        if t is None:
            raise ParameterError("t is required with a callable trajectory")
        t = np.asarray(t, dtype=float)
        p, v = traj(t)
        p, v = np.asarray(p, dtype=float), np.asarray(v, dtype=float)
        q = inverse_kinematics(geom, p, tol=tol)
        desc = getattr(traj, "__name__", repr(traj))
    J = jacobian(geom, q)
    omega = np.linalg.solve(J, v[..., None])[..., 0]
    return SimResult(
        t=t,
        states=q,
        state_names=("q1", "q2"),
        state_units=("rad", "rad"),
        params=geom,
        outputs={
            "omega1": omega[:, 0],
            "omega2": omega[:, 1],
            "x": p[:, 0],
            "y": p[:, 1],
            "vx": v[:, 0],
            "vy": v[:, 1],
        },
        output_units={"omega1": "rad/s", "omega2": "rad/s", "x": "m", "y": "m", "vx": "m/s", "vy": "m/s"},
        info={"model": "quadruped.fivebar joint trajectory", "trajectory": desc, "tol": tol},
    )


def stance_torques(
    geom: LegGeometry, result: SimResult, foot_load: float, *, stance_below: float | None = None
) -> np.ndarray:
    """Static joint torques (n, 2) [N m] along a joint trajectory when the foot carries
    ``foot_load`` [N] (vertical, F = (0, -W), tau = J^T F) while in stance, 0 in swing.

    Stance is where the foot is at or below ``stance_below`` [m] (default: the
    middle of its vertical range -- the lower half of the ellipse). Quasi-static:
    no inertia, no soil dynamics (the multibody model adds those).
    """
    foot_load = check_number("foot_load", foot_load, "N", ge=0)
    if stance_below is not None:
        stance_below = check_number("stance_below", stance_below, "m")
    y = result["y"]
    level = 0.5 * (float(y.min()) + float(y.max())) if stance_below is None else stance_below
    stance = y <= level + 1e-12
    tau = joint_torques(geom, result.states, np.array([0.0, -foot_load]))
    return np.where(stance[:, None], tau, 0.0)
