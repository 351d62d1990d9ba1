"""Joint-angle gaits of an N-link swimmer: sinusoid, Buehler clock, user trajectories.

Conventions (shared by both fluid models)
-----------------------------------------
* Links are numbered from the head: link 1 (front) ... link N (tail). Joint ``j``
  (``j = 1 .. N-1``) connects link ``j`` and link ``j+1``.
* **Joint angle sign.** ``joint_j = heading(link j+1) - heading(link j)``,
  counter-clockwise positive seen from above: the angle of each link measured
  from the centreline of the link in front of it ("measured from the previous
  link's centerline", section II). For the three-link robot, the paper's
  ``theta_1`` (front joint) is our ``joint_1`` and its ``theta_3`` (rear joint) is
  our ``joint_2``. With this convention *equal* joint angles bend the body into
  an arc (a C shape), *opposite* ones into a Z (S) shape.
* **Mapping of theta_O, theta_max, phi onto the joints.** ``mapping="same"``
  (default) gives every joint the same signed command, joint ``j`` lagging
  joint 1 by ``(j-1)*phase`` -- the paper's ``theta_nDes = theta_O +
  theta_max*sin(2*pi*t/tau_P + phi)`` with ``phi`` added to the rear motor.
  ``mapping="mirrored"`` flips the sign of every second joint (joint 2, 4, ...),
  which is what "same angle" means under the other joint-sign convention
  (both angles measured from the central link). The reproduction shows what the
  choice changes. ``joint_scale`` multiplies each joint's command (offset and
  amplitude) for asymmetric gaits (e.g. ``(1, 0.5)``).
* All angles are in rad, times in s; CLI and reports convert degrees at the edge.

A gait is an *input*: it gives the desired joint angles, rates and accelerations
``(theta_d, dtheta_d, ddtheta_d)`` at any time, the times where it is not smooth
(its breakpoints, where the integrator restarts) and a compact table that the
compiled kernels read (:meth:`joint_table`), so that one compiled kernel per
model serves every gait.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from ..errors import ParameterError
from ..params import Params, PresetRegistry, param

__all__ = [
    "Gait",
    "SinusoidGait",
    "BuehlerGait",
    "JointTrajectory",
    "GAITS",
    "as_gait",
    "gait_array",
    "KIND_SINUSOID",
    "KIND_BUEHLER",
    "KIND_PPOLY",
    "TABLE_COLUMNS",
    "TABLE_WIDTH",
]

KIND_SINUSOID = 0
KIND_BUEHLER = 1
KIND_PPOLY = 2

#: columns of :meth:`Gait.joint_table` (one row per joint); the last four are derived
#: (precomputed for the compiled kernels by :func:`_derived_columns`)
TABLE_COLUMNS = (
    "kind",
    "a",
    "b",
    "c",
    "period",
    "duty",
    "n_knots",
    "periodic",
    "inv_period",
    "shift",
    "rate_1",
    "rate_2",
)
TABLE_WIDTH = len(TABLE_COLUMNS)


def _derived_columns(tab: np.ndarray) -> np.ndarray:
    """Fill the derived columns: 1/period, phase/(2 pi), and the two slopes of a Buehler clock
    (``(b - a)/(duty T)``, ``-(b - a)/((1 - duty) T)``) or the angular frequency of a sinusoid."""
    T = tab[:, 4]
    tab[:, 8] = 1.0 / T
    tab[:, 9] = tab[:, 3] / (2 * math.pi)
    buehler = tab[:, 0] == KIND_BUEHLER
    sinus = tab[:, 0] == KIND_SINUSOID
    span = tab[:, 2] - tab[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        tab[:, 10] = np.where(buehler, span / (tab[:, 5] * T), np.where(sinus, 2 * math.pi / T, 0.0))
        tab[:, 11] = np.where(buehler, -span / ((1.0 - tab[:, 5]) * T), 0.0)
    return tab


_HALF_PI = math.pi / 2
_ANGLE_TOL = 1e-12


def _deg(x: float) -> float:
    return math.radians(x)


class Gait:
    """Interface of every gait (mixin; the concrete gaits are frozen dataclasses).

    Attributes used by the simulators: :attr:`period` (the stroke period [s]),
    :meth:`joint_table`, :meth:`breakpoints`, :meth:`evaluate`, :meth:`max_abs_angle`,
    :attr:`smooth` (True when the desired joint *rate* is continuous).
    """

    kind_name: ClassVar[str] = "gait"
    smooth: ClassVar[bool] = True

    @property
    def period(self) -> float:  # pragma: no cover - overridden
        """The stroke period [s]."""
        raise NotImplementedError

    def joint_table(self, n_joints: int) -> np.ndarray:  # pragma: no cover - overridden
        """``(n_joints, 8)`` float table read by the compiled kernels (see :data:`TABLE_COLUMNS`)."""
        raise NotImplementedError

    def pp_arrays(self, n_joints: int) -> tuple[np.ndarray, np.ndarray]:
        """Knots ``(m+1,)`` and local cubic coefficients ``(n_joints, m, 4)`` (trajectory gaits only)."""
        return np.full(1, np.inf), np.zeros((n_joints, 1, 4))

    def breakpoints(self, t_end: float, n_joints: int) -> np.ndarray:
        """Times [s] in ``(0, t_end)`` where the desired rate jumps (sorted, unique).

        Parameters
        ----------
        t_end:
            End of the simulation [s].
        n_joints:
            Number of joints.
        """
        return np.zeros(0)

    def max_abs_angle(self, n_joints: int) -> float:  # pragma: no cover - overridden
        """Largest commanded ``|joint angle|`` [rad] over all time."""
        raise NotImplementedError

    def evaluate(
        self, t: float | np.ndarray | list[float], n_joints: int, t_piece: float | np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired angles [rad], rates [rad/s] and accelerations [rad/s^2] at times ``t`` [s], each of shape
        ``(len(t), n_joints)``.

        A plain numpy implementation, independent of the compiled one (tests compare them).
        ``t_piece`` [s] (same shape as ``t``) selects the smooth piece of a piecewise gait
        (the Buehler clock's power or recovery stroke, a linear segment); by default the
        piece containing ``t``.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tp = t if t_piece is None else np.broadcast_to(np.asarray(t_piece, dtype=float), t.shape)
        return _evaluate_table(t, self.joint_table(n_joints), *self.pp_arrays(n_joints), t_piece=tp)

    def check_joints(self, n_joints: int, joint_limit: float = _HALF_PI) -> None:
        """Raise :class:`ParameterError` if the gait does not fit ``n_joints`` or the joint range.

        Parameters
        ----------
        n_joints:
            Number of joints.
        joint_limit:
            Largest allowed ``|joint angle|`` [rad] (default pi/2; the swimmer's ``joint_limit``).
        """
        peak = self.max_abs_angle(n_joints)
        if peak > joint_limit + _ANGLE_TOL:
            raise ParameterError(
                f"{type(self).__name__}: the commanded joint angle reaches {math.degrees(peak):.4g} deg "
                f"({peak:.4g} rad), beyond the joint range +-{math.degrees(joint_limit):.4g} deg "
                f"(SwimmerParams.joint_limit)"
            )

    def describe_gait(self) -> dict[str, Any]:
        """A JSON-friendly description (kind and parameters)."""
        d = self.to_dict() if hasattr(self, "to_dict") else {}
        return {"kind": self.kind_name, **d}


def _signs_and_scales(mapping: str, joint_scale: tuple, n_joints: int, owner: str) -> np.ndarray:
    if joint_scale and len(joint_scale) != n_joints:
        raise ParameterError(
            f"{owner}.joint_scale has {len(joint_scale)} entries but the swimmer has {n_joints} joints "
            f"(give one factor per joint, or none)"
        )
    g = np.asarray(joint_scale, dtype=float) if joint_scale else np.ones(n_joints)
    if mapping == "mirrored":
        g = g * np.array([1.0 if j % 2 == 0 else -1.0 for j in range(n_joints)])
    return g


@dataclass(frozen=True)
class SinusoidGait(Params, Gait):
    """Phase-offset sinusoids, section III-D: ``theta_O + theta_max*sin(2*pi*t/period + (j-1)*phase)``.

    Joint ``j`` (1-based) gets the command above times its sign (``mapping``) and
    ``joint_scale[j-1]``. ``theta_max`` is the *amplitude* about ``theta_offset``.
    """

    kind_name: ClassVar[str] = "sinusoid"
    smooth: ClassVar[bool] = True

    theta_offset: float = param(0.0, unit="rad", ge=-_HALF_PI, le=_HALF_PI, doc="offset theta_O of every joint")
    theta_max: float = param(
        _deg(39.0), unit="rad", ge=-_HALF_PI, le=_HALF_PI, doc="amplitude theta_max about the offset (negative inverts)"
    )
    period: float = param(1.0, unit="s", gt=0, doc="stroke period tau_P")
    phase: float = param(
        _deg(90.0), unit="rad", ge=-2 * math.pi, le=2 * math.pi, doc="phase phi added to each successive joint"
    )
    mapping: str = param("same", choices=("same", "mirrored"), doc="sign of the command on every second joint")
    joint_scale: tuple = param(
        unit="-", default_factory=tuple, doc="per-joint factor on offset and amplitude (empty: all 1)"
    )

    def __check_init__(self) -> None:
        peak = abs(self.theta_offset) + abs(self.theta_max)
        if peak > _HALF_PI + _ANGLE_TOL:
            raise ParameterError(
                f"SinusoidGait: |theta_offset| + |theta_max| = {math.degrees(peak):.4g} deg exceeds the "
                f"robot's joint range of 90 deg (theta_offset = {self.theta_offset:.4g} rad, "
                f"theta_max = {self.theta_max:.4g} rad)"
            )

    def joint_table(self, n_joints: int) -> np.ndarray:
        g = _signs_and_scales(self.mapping, self.joint_scale, n_joints, "SinusoidGait")
        tab = np.zeros((n_joints, TABLE_WIDTH))
        tab[:, 0] = KIND_SINUSOID
        tab[:, 1] = g * self.theta_offset
        tab[:, 2] = g * self.theta_max
        tab[:, 3] = self.phase * np.arange(n_joints)
        tab[:, 4] = self.period
        return _derived_columns(tab)

    def max_abs_angle(self, n_joints: int) -> float:
        g = _signs_and_scales(self.mapping, self.joint_scale, n_joints, "SinusoidGait")
        return float(np.max(np.abs(g)) * (abs(self.theta_offset) + abs(self.theta_max))) if n_joints else 0.0

    def mirrored(self) -> SinusoidGait:
        """The gait with every joint angle negated (the mirror image about the body axis)."""
        return self.replace(theta_offset=-self.theta_offset, theta_max=-self.theta_max)


@dataclass(frozen=True)
class BuehlerGait(Params, Gait):
    """Buehler-clock rowing gait, section III-D.

    Each joint moves linearly from ``theta_offset`` to ``theta_max`` (the power
    stroke) during the fraction ``duty`` of the period, then linearly back (the
    recovery stroke) during the rest. Joint ``j`` (1-based) runs ``(j-1)*phase``
    (rad of the clock, ``2*pi`` = one period) ahead, times its sign (``mapping``) and
    ``joint_scale[j-1]``. ``theta_max`` is an absolute angle here, not an amplitude.
    The desired rate jumps at the two corners of every stroke: these are the
    gait's breakpoints, where the integrator restarts.
    """

    kind_name: ClassVar[str] = "buehler"
    smooth: ClassVar[bool] = False

    theta_offset: float = param(
        _deg(9.0), unit="rad", ge=-_HALF_PI, le=_HALF_PI, doc="start angle theta_O of the power stroke"
    )
    theta_max: float = param(
        _deg(39.0), unit="rad", ge=-_HALF_PI, le=_HALF_PI, doc="end angle theta_max of the power stroke"
    )
    period: float = param(1.38, unit="s", gt=0, doc="stroke period tau_P")
    duty: float = param(0.22, unit="-", gt=0, lt=1, doc="fraction of the period in the power stroke")
    phase: float = param(
        0.0,
        unit="rad",
        ge=-2 * math.pi,
        le=2 * math.pi,
        doc="clock phase added to each successive joint (2*pi = one period)",
    )
    mapping: str = param("same", choices=("same", "mirrored"), doc="sign of the command on every second joint")
    joint_scale: tuple = param(unit="-", default_factory=tuple, doc="per-joint factor on both angles (empty: all 1)")

    def joint_table(self, n_joints: int) -> np.ndarray:
        g = _signs_and_scales(self.mapping, self.joint_scale, n_joints, "BuehlerGait")
        tab = np.zeros((n_joints, TABLE_WIDTH))
        tab[:, 0] = KIND_BUEHLER
        tab[:, 1] = g * self.theta_offset
        tab[:, 2] = g * self.theta_max
        tab[:, 3] = self.phase * np.arange(n_joints)
        tab[:, 4] = self.period
        tab[:, 5] = self.duty
        return _derived_columns(tab)

    def breakpoints(self, t_end: float, n_joints: int) -> np.ndarray:
        g = _signs_and_scales(self.mapping, self.joint_scale, n_joints, "BuehlerGait")
        if self.theta_max == self.theta_offset:
            return np.zeros(0)
        pts = []
        T = self.period
        kmax = int(math.ceil(t_end / T)) + 2
        for j in range(n_joints):
            if g[j] == 0.0:
                continue
            shift = self.phase * j / (2 * math.pi)
            k = np.arange(-2, kmax + 1, dtype=float)
            pts.append((k - shift) * T)
            pts.append((k + self.duty - shift) * T)
        if not pts:
            return np.zeros(0)
        bp = np.unique(np.concatenate(pts))
        bp = bp[(bp > 1e-12 * T) & (bp < t_end * (1 - 1e-14) - 1e-12 * T)]
        # merge points closer than a few ulps (joint clocks that coincide)
        if bp.size > 1:
            keep = np.concatenate([[True], np.diff(bp) > 1e-9 * T])
            bp = bp[keep]
        return bp

    def max_abs_angle(self, n_joints: int) -> float:
        g = _signs_and_scales(self.mapping, self.joint_scale, n_joints, "BuehlerGait")
        return float(np.max(np.abs(g)) * max(abs(self.theta_offset), abs(self.theta_max))) if n_joints else 0.0

    def mirrored(self) -> BuehlerGait:
        """The gait with every joint angle negated (the mirror image about the body axis)."""
        return self.replace(theta_offset=-self.theta_offset, theta_max=-self.theta_max)


@dataclass(frozen=True, eq=False)
class JointTrajectory(Gait):
    """A user-supplied joint trajectory: samples ``angles[k, j]`` at times ``t[k]``.

    Interpolated by a cubic spline (``"cubic"``, C2: no breakpoints) or linearly
    (``"linear"``: every sample is a breakpoint). With ``periodic=True`` the
    samples describe one stroke ``t[0] = 0 .. t[-1] = period`` and repeat (the last
    sample must equal the first); otherwise they must cover the whole simulation.

    Build one with :meth:`from_samples` or :meth:`from_function`.

    Attributes
    ----------
    t: sample times [s], shape ``(m,)``, strictly increasing, ``t[0] = 0``.
    angles: joint angles [rad], shape ``(m, n_joints)``.
    stroke_period: the stroke period [s] used for per-stroke metrics.
    interpolation: ``"cubic"`` or ``"linear"``.
    periodic: repeat the samples with period ``t[-1]``.
    """

    kind_name: ClassVar[str] = "trajectory"

    t: np.ndarray
    angles: np.ndarray
    stroke_period: float
    interpolation: str = "cubic"
    periodic: bool = False
    _knots: np.ndarray = field(init=False, repr=False)
    _coefs: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        a = np.asarray(self.angles, dtype=float)
        if a.ndim == 1:
            a = a[:, None]
        if t.ndim != 1 or t.size < 2:
            raise ParameterError(f"JointTrajectory.t must be a 1-D array of at least 2 times, got shape {t.shape}")
        if a.shape[0] != t.size:
            raise ParameterError(f"JointTrajectory.angles has {a.shape[0]} rows but t has {t.size} samples")
        if not np.all(np.isfinite(t)):
            raise ParameterError("JointTrajectory.t contains NaN or inf")
        bad = np.argwhere(~np.isfinite(a))
        if bad.size:
            k, j = bad[0]
            raise ParameterError(f"JointTrajectory.angles[{k}, {j}] = {a[k, j]} is not a finite number (rad)")
        if abs(t[0]) > 0:
            raise ParameterError(f"JointTrajectory.t must start at 0 s, got t[0] = {t[0]:g} s")
        if np.any(np.diff(t) <= 0):
            k = int(np.argmax(np.diff(t) <= 0))
            raise ParameterError(
                f"JointTrajectory.t must be strictly increasing; t[{k + 1}] = {t[k + 1]:g} s <= t[{k}] = {t[k]:g} s"
            )
        if not (math.isfinite(self.stroke_period) and self.stroke_period > 0):
            raise ParameterError(f"JointTrajectory.stroke_period = {self.stroke_period} s must be > 0")
        if self.interpolation not in ("cubic", "linear"):
            raise ParameterError(f"JointTrajectory.interpolation = {self.interpolation!r}: must be 'cubic' or 'linear'")
        peak = float(np.max(np.abs(a)))
        if peak > _HALF_PI + _ANGLE_TOL:
            k, j = np.unravel_index(int(np.argmax(np.abs(a))), a.shape)
            raise ParameterError(
                f"JointTrajectory.angles[{k}, {j}] = {math.degrees(a[k, j]):.4g} deg is beyond "
                f"the robot's joint range of +-90 deg"
            )
        if self.periodic and not np.allclose(a[0], a[-1], atol=1e-9):
            raise ParameterError(
                "JointTrajectory with periodic=True: the last sample must equal the first "
                f"(got {a[0].tolist()} and {a[-1].tolist()} rad)"
            )
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "angles", a)
        knots, coefs = _piecewise_cubic(t, a, self.interpolation, self.periodic)
        object.__setattr__(self, "_knots", knots)
        object.__setattr__(self, "_coefs", coefs)

    # -- constructors -------------------------------------------------------------
    @classmethod
    def from_samples(
        cls,
        t: np.ndarray | list[float],
        angles: np.ndarray | list[list[float]],
        *,
        stroke_period: float | None = None,
        interpolation: str = "cubic",
        periodic: bool = False,
    ) -> JointTrajectory:
        """From sampled joint angles [rad] at times ``t`` [s] (``t[0] = 0``).

        ``stroke_period`` [s] defaults to ``t[-1]`` (one stroke).
        """
        t = np.asarray(t, dtype=float)
        period = float(t[-1]) if stroke_period is None else float(stroke_period)
        return cls(t, np.asarray(angles, dtype=float), period, interpolation, periodic)

    @classmethod
    def from_function(
        cls,
        f: Callable[[float], Any],
        *,
        period: float,
        duration: float | None = None,
        samples_per_period: int = 256,
        n_joints: int | None = None,
    ) -> JointTrajectory:
        """Sample a callable ``f(t) -> joint angles [rad]`` and interpolate it by a cubic spline.

        With ``duration=None`` ``f`` is taken as periodic with ``period`` and one
        period is sampled; otherwise ``[0, duration]`` is sampled. The sampling
        step is ``period / samples_per_period``.

        Parameters
        ----------
        f:
            ``f(t)`` of time [s]: the joint angles [rad].
        period:
            Stroke period [s].
        duration:
            Length of a non-periodic trajectory [s] (None: periodic).
        samples_per_period:
            Samples per period [-] (at least 8).
        n_joints:
            Number of joints ``f`` must return (None: not checked).
        """
        if not (math.isfinite(period) and period > 0):
            raise ParameterError(f"JointTrajectory.from_function: period = {period} s must be > 0")
        if samples_per_period < 8:
            raise ParameterError(f"samples_per_period = {samples_per_period} must be >= 8")
        span = period if duration is None else float(duration)
        if not (math.isfinite(span) and span > 0):
            raise ParameterError(f"JointTrajectory.from_function: duration = {duration} s must be > 0")
        m = int(math.ceil(span / period * samples_per_period))
        t = np.linspace(0.0, span, m + 1)
        vals = [np.atleast_1d(np.asarray(f(float(tk)), dtype=float)) for tk in t]
        a = np.vstack(vals)
        if n_joints is not None and a.shape[1] != n_joints:
            raise ParameterError(f"the trajectory function returns {a.shape[1]} angles, expected {n_joints}")
        periodic = duration is None
        if periodic:
            a[-1] = a[0]
        return cls(t, a, float(period), "cubic", periodic)

    # -- Gait interface -------------------------------------------------------------
    @property
    def period(self) -> float:
        """The stroke period [s] (``stroke_period``)."""
        return self.stroke_period

    @property
    def smooth(self) -> bool:  # type: ignore[override]
        """True for cubic-spline interpolation (continuous rates), False for linear."""
        return self.interpolation == "cubic"

    @property
    def n_joints(self) -> int:
        """The number of joints (columns of ``angles``)."""
        return int(self.angles.shape[1])

    def _check_n(self, n_joints: int) -> None:
        if n_joints != self.n_joints:
            raise ParameterError(
                f"JointTrajectory has {self.n_joints} joint columns but the swimmer has {n_joints} joints"
            )

    def joint_table(self, n_joints: int) -> np.ndarray:
        self._check_n(n_joints)
        tab = np.zeros((n_joints, TABLE_WIDTH))
        tab[:, 0] = KIND_PPOLY
        tab[:, 1] = np.arange(n_joints)
        tab[:, 4] = self.t[-1]
        tab[:, 5] = 1.0 if self.interpolation == "linear" else 0.0
        tab[:, 6] = self._knots.size
        tab[:, 7] = 1.0 if self.periodic else 0.0
        return _derived_columns(tab)

    def pp_arrays(self, n_joints: int) -> tuple[np.ndarray, np.ndarray]:
        self._check_n(n_joints)
        return self._knots, self._coefs

    def covers(self, t_end: float) -> bool:
        """Whether the trajectory defines the joints up to ``t_end``: always when periodic.

        Parameters
        ----------
        t_end:
            End of the simulation [s].
        """
        return self.periodic or t_end <= self.t[-1] * (1 + 1e-12)

    def breakpoints(self, t_end: float, n_joints: int) -> np.ndarray:
        if self.interpolation == "cubic":
            return np.zeros(0)
        if self.periodic:
            T = self.t[-1]
            k = np.arange(0, int(math.ceil(t_end / T)) + 1)
            bp = (k[:, None] * T + self.t[None, :]).ravel()
        else:
            bp = self.t
        bp = np.unique(bp)
        return bp[(bp > 0) & (bp < t_end * (1 - 1e-14))]

    def max_abs_angle(self, n_joints: int) -> float:
        self._check_n(n_joints)
        if self.interpolation == "linear":
            return float(np.max(np.abs(self.angles)))
        # the spline may overshoot between samples: check it on a fine grid
        tt = np.linspace(0.0, self.t[-1], 16 * self.t.size + 1)
        th, _, _ = self.evaluate(tt, n_joints)
        return float(np.max(np.abs(th)))

    def describe_gait(self) -> dict[str, Any]:
        return {
            "kind": self.kind_name,
            "samples": int(self.t.size),
            "duration_s": float(self.t[-1]),
            "stroke_period": self.stroke_period,
            "interpolation": self.interpolation,
            "periodic": self.periodic,
            "n_joints": self.n_joints,
        }

    def to_dict(self) -> dict[str, Any]:
        """The trajectory as JSON-ready data: its description, sample times [s] and angles [rad]."""
        return {**self.describe_gait(), "t": self.t.tolist(), "angles": self.angles.tolist()}


def _piecewise_cubic(t: np.ndarray, a: np.ndarray, interpolation: str, periodic: bool):
    """Knots and local power-basis coefficients ``c[j, k, 0..3]`` (value at ``t - t_k``)."""
    m = t.size - 1
    nj = a.shape[1]
    coefs = np.zeros((nj, m, 4))
    if interpolation == "linear":
        slope = np.diff(a, axis=0) / np.diff(t)[:, None]
        coefs[:, :, 0] = a[:-1].T
        coefs[:, :, 1] = slope.T
        return t.copy(), coefs
    from scipy.interpolate import CubicSpline

    if periodic and t.size < 4:
        raise ParameterError("a periodic cubic JointTrajectory needs at least 4 samples")
    cs = CubicSpline(t, a, axis=0, bc_type="periodic" if periodic else "not-a-knot")
    # scipy: c[p, k, j] multiplies (x - x_k)**(3 - p)
    for p in range(4):
        coefs[:, :, 3 - p] = cs.c[p].T
    return t.copy(), coefs


def _evaluate_table(t: np.ndarray, tab: np.ndarray, knots: np.ndarray, coefs: np.ndarray, t_piece=None):
    """numpy evaluation of a joint table (the independent twin of the compiled one)."""
    tp = t if t_piece is None else t_piece
    nj = tab.shape[0]
    tab = tab[:, :8]
    th = np.zeros((t.size, nj))
    thd = np.zeros_like(th)
    thdd = np.zeros_like(th)
    for j in range(nj):
        kind, a, b, c, T, duty, nk, periodic = tab[j]
        if kind == KIND_SINUSOID:
            w = 2 * math.pi / T
            arg = w * t + c
            th[:, j] = a + b * np.sin(arg)
            thd[:, j] = b * w * np.cos(arg)
            thdd[:, j] = -b * w * w * np.sin(arg)
        elif kind == KIND_BUEHLER:
            sp = tp / T + c / (2 * math.pi)
            k = np.floor(sp)
            power = (sp - k) < duty
            frac = t / T + c / (2 * math.pi) - k
            th[:, j] = np.where(power, a + (b - a) * frac / duty, b - (b - a) * (frac - duty) / (1 - duty))
            thd[:, j] = np.where(power, (b - a) / (duty * T), -(b - a) / ((1 - duty) * T))
        else:
            jj = int(a)
            sel = tp if duty == 1.0 else t
            wrap = np.floor(sel / T) * T if periodic else 0.0
            tt = t - wrap
            k = np.clip(np.searchsorted(knots, sel - wrap, side="right") - 1, 0, coefs.shape[1] - 1)
            dt = tt - knots[k]
            c0, c1, c2, c3 = (coefs[jj, k, p] for p in range(4))
            th[:, j] = c0 + dt * (c1 + dt * (c2 + dt * c3))
            thd[:, j] = c1 + dt * (2 * c2 + 3 * c3 * dt)
            thdd[:, j] = 2 * c2 + 6 * c3 * dt
    return th, thd, thdd


def as_gait(gait: Any, *, period: float | None = None, duration: float | None = None) -> Gait:
    """Accept a gait object, a preset name, a :class:`JointTrajectory` or a callable of time.

    A callable ``f(t) -> angles`` needs ``period`` (the stroke period [s]); it is
    sampled by :meth:`JointTrajectory.from_function` over ``duration`` (or as periodic).

    Parameters
    ----------
    gait:
        The gait, a preset name, a trajectory or a callable ``f(t) -> angles [rad]``.
    period:
        Stroke period of a callable [s].
    duration:
        Sampled length of a non-periodic callable [s] (None: periodic).
    """
    if isinstance(gait, Gait):
        return gait
    if isinstance(gait, str):
        return GAITS[gait]
    if callable(gait):
        if period is None:
            raise ParameterError("a gait given as a function of time needs period= (the stroke period in s)")
        return JointTrajectory.from_function(gait, period=period, duration=duration)
    raise ParameterError(
        f"gait must be a Gait, a preset name ({', '.join(GAITS)}) or a callable, got {type(gait).__name__}"
    )


# -- named presets ----------------------------------------------------------------------------

GAITS: PresetRegistry[Gait] = PresetRegistry("gait")

_PAPER = "trident-three-link-swimmer.txt"

GAITS.register(
    "sinusoid",
    SinusoidGait(theta_offset=0.0, theta_max=_deg(39.0), period=1.0, phase=_deg(90.0)),
    source=f"{_PAPER} sec. III-D (form), IV-A (1 Hz); amplitude = Table I theta_max; phi = 90 deg is our choice",
    description="undulating gait of the PF model: phase-offset sinusoids, 39 deg amplitude, 1 Hz",
)
GAITS.register(
    "rowing",
    BuehlerGait(theta_offset=_deg(9.0), theta_max=_deg(39.0), period=1.38, duty=0.22),
    source=f"{_PAPER} Table I and sec. IV-B (the hardware Nelder-Mead optimum; 'duty=0.22%' read as 22 %)",
    description="Buehler-clock rowing, both joints biased to one side (C shape), in phase",
)
GAITS.register(
    "biased-sinusoid",
    SinusoidGait(theta_offset=_deg(20.0), theta_max=_deg(39.0), period=1.0, phase=_deg(90.0)),
    source=f"{_PAPER} sec. IV-C, Fig. 6a-b: the sinusoid with a fixed angular offset (offset value is ours: "
    "the paper gives none)",
    description="PF-suggested turn: the sinusoid with a 20 deg offset on both joints",
)
GAITS.register(
    "limping-turn",
    BuehlerGait(
        theta_offset=0.0, theta_max=_deg(60.0), period=1.38, duty=0.22, phase=_deg(90.0), joint_scale=(1.0, 0.5)
    ),
    source=f"{_PAPER} sec. IV-C, Fig. 6c-d ('60 deg link strokes'); the asymmetry (rear joint half stroke, "
    "a quarter period late) is our reconstruction: the paper gives no parameters",
    description="asymmetric Buehler clock: full 60 deg front stroke, half stroke on the rear joint, 90 deg late",
)
GAITS.register(
    "z-turn",
    BuehlerGait(
        theta_offset=_deg(9.0), theta_max=_deg(39.0), period=1.38, duty=0.22, phase=_deg(90.0), mapping="mirrored"
    ),
    source=f"{_PAPER} sec. IV-C, Fig. 6e-f; Z-shaped (mirrored) Buehler clock with Table I angles and a "
    "90 deg phase lag (our reconstruction: the paper gives no parameters)",
    description="Z-shaped rowing: the joints bend to opposite sides, rear joint a quarter period late",
)
GAITS.register(
    "sinusoid-0.5hz",
    SinusoidGait(theta_offset=0.0, theta_max=_deg(39.0), period=2.0, phase=_deg(90.0)),
    source=f"{_PAPER} sec. IV-A (0.5 Hz test)",
    description="the sinusoid at 0.5 Hz",
)
GAITS.register(
    "sinusoid-2hz",
    SinusoidGait(theta_offset=0.0, theta_max=_deg(39.0), period=0.5, phase=_deg(90.0)),
    source=f"{_PAPER} sec. IV-A (2 Hz test)",
    description="the sinusoid at 2 Hz",
)


def gait_array(template: Params, **fields: Any) -> list[Any]:
    """Gaits (or any parameter sets) varying some fields of ``template``, for :func:`simulate_batch`.

    Each keyword is an array-like of values in SI units; they are broadcast together
    (numpy rules) and flattened in C order, so for ``period`` of shape ``(n,)`` and
    ``duty`` of shape ``(m, 1)`` the result has ``m*n`` entries and the batch metrics
    ``.reshape(m, n)``. Every entry is validated like a single gait. Works for
    :class:`SwimmerParams` too (dotted names for nested fields are not needed there).
    """
    if not fields:
        return [template]
    arrays = np.broadcast_arrays(*[np.asarray(v) for v in fields.values()])
    names = list(fields)
    flat = [a.ravel() for a in arrays]
    out = []
    for k in range(flat[0].size if flat else 0):
        changes = {}
        for name, a in zip(names, flat):
            v = a[k]
            changes[name] = v.item() if hasattr(v, "item") else v
        try:
            out.append(template.replace(**changes))
        except ParameterError as exc:
            raise ParameterError(f"gait_array entry {k} ({changes}): {exc}") from None
    return out
