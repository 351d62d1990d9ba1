"""PID position control of a leg joint through a speed-controlled motor (paper
sections 4.5-4.6 and 5, Figs. 15, 17-18, Table 6).

The loop (Fig. 15), sampled every ``sample_time``:

    theta_ref = N q_ref(t)                       motor-angle setpoint (the paper: "multiplied by 6^3")
    pwm = P_cmd(N dq_ref/dt) + PID(theta_ref - theta_meas)    feedforward through the command map + PID
    ESC/motor (black box): omega_ss = S(clip(pwm)), tau_m domega/dt = omega_ss - omega
    theta' = omega;  joint q = backlash(theta / N)

* ``P_cmd`` is the controller's speed -> PWM map: the paper's eq. 9 polynomial
  (:data:`~.pwm.PAPER_PWM_MAP`) or the fitted table map (:func:`~.pwm.table_pwm_map`).
* ``S`` is the *plant's* PWM -> speed map (the ESC's true behaviour, with its dead
  band and the 1100-1900 us saturation): by default the fitted table map.
* The PID acts on the motor-shaft angle error in rad and outputs a PWM offset in
  us (gains in us/rad, us/(rad s), us s/rad). The paper's gains (K_P = 0.24,
  K_I = 0.265, K_D = 0.0029 for Q1; 0.18, 0.27, 0.0042 for Q2) come without
  units; the presets read them as us per *degree* of motor angle (our reading:
  then the loop crosses over at ~25 rad/s, a typical auto-tuned bandwidth for an
  8-10 ms loop; read as us/rad the loop would barely act).
* derivative on the error with a first-order filter (time constant
  ``derivative_filter``); integrator clamping while the PWM saturates.

Between samples the motor's first-order speed lag is integrated exactly (zero-
order hold), so the update is a pure sampled-data map: the loop's time step is the
controller's period ``JointDriveParams.sample_time`` (a property of the modelled
controller, not an accuracy setting); :class:`JointLoop` holds the numerical options.

The contract (``docs/conventions.md``)::

    r = simulate_joint(PAPER_DRIVE, TABLE6_SETPOINTS["q1"], cycles=2)                 # compiled (numba)
    ref = simulate_joint(PAPER_DRIVE, TABLE6_SETPOINTS["q1"], cycles=2, backend="reference")

``backend="compiled"`` runs a numba kernel that interpolates a dense table of the
plant map; ``backend="reference"`` is a plain-Python loop that evaluates the plant map
exactly, the slow path the fast one is tested against. A run whose PWM command
leaves the plant map's range fails with :attr:`~aquarom.results.Reason.MOTOR_LIMIT`;
one whose motor angle exceeds ``JointLoop.max_abs`` with ``BLOW_UP``; a NaN with
``NON_FINITE``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar, NamedTuple, Protocol, cast

import numpy as np

from ..contract import check_array, check_backend, check_horizon, check_memory, check_number, deprecated
from ..errors import ParameterError
from ..integrate.options import SolverOptions, solver_options
from ..metrics import mse
from ..params import Params, PresetRegistry, param
from ..results import Reason, SimResult
from .actuator import MOTOR_PRESETS, MotorParams
from .pwm import PAPER_PWM_MAP, table_pwm_map

__all__ = [
    "PIDGains",
    "PID_PRESETS",
    "JointDriveParams",
    "DRIVE_PRESETS",
    "PAPER_DRIVE",
    "LinearPWMMap",
    "JointSetpoint",
    "SetpointFunction",
    "TABLE6_SETPOINTS",
    "JointLoop",
    "LoopParams",
    "simulate_joint",
    "simulate_joint_reference",
    "tracking_mse",
    "tune_pid",
    "TuningResult",
]

DEG = math.pi / 180.0

#: ``f(t) -> (q_ref, dq_ref)``: a joint-angle setpoint [rad] and its rate [rad/s] on a time grid [s].
SetpointFunction = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


class PWMMap(Protocol):
    """What the loop needs of a speed <-> PWM map (:class:`~.pwm.TablePWMMap`, :class:`~.pwm.PolynomialPWMMap`)."""

    def pwm(self, speed: Any) -> np.ndarray: ...

    def speed(self, pwm_us: Any) -> np.ndarray: ...

    def describe(self) -> dict[str, Any]: ...


@dataclass(frozen=True)
class PIDGains(Params):
    """PID gains on the motor-angle error [rad] giving a PWM offset [us]."""

    kp: float = param(0.24 / DEG, unit="us/rad", ge=0, doc="proportional gain")
    ki: float = param(0.265 / DEG, unit="us/(rad s)", ge=0, doc="integral gain")
    kd: float = param(0.0029 / DEG, unit="us s/rad", ge=0, doc="derivative gain")
    derivative_filter: float = param(0.01, unit="s", ge=0, doc="time constant of the derivative's low-pass filter")
    integral_clamp: float = param(math.inf, unit="us", gt=0, finite=False, doc="bound on |ki * integral|")


PID_PRESETS: PresetRegistry[PIDGains] = PresetRegistry("PID gains")
PID_PRESETS.register(
    "paper-q1",
    PIDGains(),
    source="Pérez Bayas et al., section 4.6: K_P = 0.24, K_I = 0.265, K_D = 0.0029 for Q1 (read as us per motor degree)",
)
PID_PRESETS.register(
    "paper-q2",
    PIDGains(kp=0.18 / DEG, ki=0.27 / DEG, kd=0.0042 / DEG),
    source="Pérez Bayas et al., section 4.6: K_P = 0.18, K_I = 0.27, K_D = 0.0042 for Q2 (read as us per motor degree)",
)


@dataclass(frozen=True)
class LinearPWMMap:
    """speed = slope (pwm - neutral) [rad/s], no dead band: the linear plant of the tests and of tuning rules."""

    slope: float  # rad/s per us
    neutral_us: float = 1500.0
    pwm_min_us: float = -1e12
    pwm_max_us: float = 1e12

    def speed(self, pwm_us: Any) -> np.ndarray:
        """Motor speed [rad/s] at PWM [us]."""
        return self.slope * (check_array("pwm_us", pwm_us, "us") - self.neutral_us)

    def pwm(self, speed: Any) -> np.ndarray:
        """PWM [us] for motor speed [rad/s]."""
        return self.neutral_us + check_array("speed", speed, "rad/s") / self.slope

    def describe(self) -> dict[str, Any]:
        """What ``info["plant_map"]`` / ``info["command_map"]`` record."""
        return {"kind": "linear", "slope_rad_s_per_us": self.slope, "neutral_us": self.neutral_us}


@dataclass(frozen=True)
class JointDriveParams(Params):
    """The plant: ESC + motor + gearbox of one joint, and the controller's sample time."""

    gear_ratio: float = param(216.0, unit="-", gt=0, doc="motor angle / joint angle (paper: 6^3)")
    time_constant: float = param(0.03, unit="s", ge=0, doc="motor speed lag tau_m (our assumption; 0 = instantaneous)")
    backlash: float = param(0.0, unit="rad", ge=0, doc="total play of the gearbox at the joint (0 = none)")
    sample_time: float = param(0.01, unit="s", gt=0, doc="controller period (Arduino loop): the loop's time step")
    encoder_counts: int = param(
        0, unit="1/rev", ge=0, integer=True, doc="encoder counts per motor revolution (0 = ideal)"
    )
    feedforward: str = param("on", choices=("on", "off"), doc="add the setpoint's speed through the command map")
    motor: MotorParams = field(default=MOTOR_PRESETS["bluerobotics-table4"])


DRIVE_PRESETS: PresetRegistry[JointDriveParams] = PresetRegistry("joint drive")
PAPER_DRIVE = DRIVE_PRESETS.register(
    "paper",
    JointDriveParams(),
    source="Pérez Bayas et al., sections 4.3-4.6: BlueRobotics motor (Table 4) behind 6^3 = 216:1; motor lag 0.03 s, "
    "loop period 0.01 s and ideal encoder are our assumptions (the paper gives none)",
)


@dataclass(frozen=True)
class JointSetpoint(Params):
    """Joint-angle setpoint q_ref(t) = offset + amplitude sin(frequency t + phase) [rad]."""

    amplitude: float = param(21.897 * DEG, unit="rad", doc="amplitude")
    frequency: float = param(0.374, unit="rad/s", gt=0, doc="angular frequency (Table 6)")
    phase: float = param(0.0, unit="rad", doc="phase (Table 6)")
    offset: float = param(0.0, unit="rad", doc="mean joint angle")

    def value(self, t: Any) -> np.ndarray:
        """q_ref(t) [rad] at times ``t`` [s]."""
        return self.offset + self.amplitude * np.sin(self.frequency * check_array("t", t, "s") + self.phase)

    def rate(self, t: Any) -> np.ndarray:
        """dq_ref/dt [rad/s] at times ``t`` [s]."""
        return self.amplitude * self.frequency * np.cos(self.frequency * check_array("t", t, "s") + self.phase)

    @property
    def period(self) -> float:
        """2 pi / frequency [s]."""
        return 2 * math.pi / self.frequency


#: Table 6 read as joint-angle setpoints: PWM amplitude / 6^3 = joint amplitude in degrees
#: (4729.752 / 216 = 21.897 deg for Q1, 1034.004 / 216 = 4.787 deg for Q2), 0.374 rad/s, phases 0 and pi/2.
TABLE6_SETPOINTS: PresetRegistry[JointSetpoint] = PresetRegistry("joint setpoint")
TABLE6_SETPOINTS.register(
    "q1",
    JointSetpoint(amplitude=4729.752 / 216.0 * DEG, frequency=0.374, phase=0.0),
    source="Pérez Bayas et al., Table 6 (Q1): 4729.752 / 6^3 = 21.897 deg at 0.374 rad/s, phase 0",
)
TABLE6_SETPOINTS.register(
    "q2",
    JointSetpoint(amplitude=1034.004 / 216.0 * DEG, frequency=0.374, phase=math.pi / 2),
    source="Pérez Bayas et al., Table 6 (Q2): 1034.004 / 6^3 = 4.787 deg at 0.374 rad/s, phase pi/2",
)


@dataclass(frozen=True)
class JointLoop(SolverOptions):
    """Numerical options of the sampled-data joint loop (``solver=`` of :func:`simulate_joint`).

    The loop steps one controller period (``JointDriveParams.sample_time``, recorded as
    ``info["solver"]["step_s"]``) at a time and integrates the motor's first-order lag
    exactly over it (zero-order hold): there is no discretisation error to tune. What
    remains: the compiled backend's plant-map table and the blow-up guard.
    """

    kind: ClassVar[str] = "zoh"

    plant_grid_us: float = param(
        0.25,
        unit="us",
        gt=0.0,
        le=10.0,
        doc="spacing of the compiled backend's plant-map table (the reference evaluates the map exactly)",
    )
    max_abs: float = param(
        1e6, unit="rad", gt=0.0, doc="a motor angle |theta| beyond this fails the run (Reason.BLOW_UP)"
    )


# -----------------------------------------------------------------------------
# the loop: one parameter record, read by name on both sides
# -----------------------------------------------------------------------------
class LoopParams(NamedTuple):
    """Everything the loop kernels read, by name (all floats: a homogeneous numba tuple)."""

    sample_time: float  # s
    kp: float  # us/rad
    ki: float  # us/(rad s)
    kd: float  # us s/rad
    derivative_filter: float  # s
    integral_clamp: float  # us (inf = none)
    time_constant: float  # s
    gear_ratio: float  # -
    backlash: float  # rad
    encoder_step: float  # rad of motor angle per count (0 = ideal encoder)
    pwm_lo: float  # us: the command saturates here
    pwm_hi: float  # us
    plant_lo: float  # us: the plant map covers [plant_lo, plant_hi]; beyond: Reason.MOTOR_LIMIT
    plant_hi: float  # us
    lin_slope: float  # rad/s per us (0: use the plant table)
    lin_neutral: float  # us
    theta0: float  # rad: initial motor angle
    q0: float  # rad: initial joint angle
    max_abs: float  # rad: blow-up guard on |theta|


_OK = 0
_NON_FINITE = int(Reason.NON_FINITE)
_BLOW_UP = int(Reason.BLOW_UP)
_MOTOR_LIMIT = int(Reason.MOTOR_LIMIT)


def _loop_kernel(
    theta_ref: np.ndarray,
    pwm_ff: np.ndarray,
    p: LoopParams,
    grid_p: np.ndarray,
    grid_s: np.ndarray,
    theta: np.ndarray,
    omega: np.ndarray,
    pwm: np.ndarray,
    qout: np.ndarray,
    meas_out: np.ndarray,
) -> tuple[int, int]:
    """The sampled-data loop (compiled by :func:`_loop_compiled`): fills the output arrays in place.

    Returns ``(samples written, code)``; code 0 = ran to the end, else the
    :class:`~aquarom.results.Reason` value that stopped it (non-finite, blow-up, motor limit).
    """
    n = theta_ref.shape[0]
    T = p.sample_time
    tau = p.time_constant
    th = p.theta0
    w = 0.0
    qo = p.q0
    integ = 0.0
    e_prev = 0.0
    d = 0.0
    half_play = 0.5 * p.backlash
    a = math.exp(-T / tau) if tau > 0 else 0.0
    for k in range(n):
        if not (math.isfinite(th) and math.isfinite(w)):
            return k, _NON_FINITE
        if abs(th) > p.max_abs:
            return k, _BLOW_UP
        meas = th
        if p.encoder_step > 0:
            meas = math.floor(th / p.encoder_step + 0.5) * p.encoder_step
        e = theta_ref[k] - meas
        if k == 0:
            e_prev = e
        if p.derivative_filter > 0:
            d = (p.derivative_filter * d + p.kd * (e - e_prev)) / (p.derivative_filter + T)
        else:
            d = p.kd * (e - e_prev) / T
        integ_new = integ + e * T
        if p.ki * abs(integ_new) > p.integral_clamp:
            integ_new = math.copysign(p.integral_clamp / p.ki, integ_new)
        u = pwm_ff[k] + p.kp * e + p.ki * integ_new + d
        sat = False
        if u > p.pwm_hi:
            u = p.pwm_hi
            sat = True
        elif u < p.pwm_lo:
            u = p.pwm_lo
            sat = True
        if not (sat and integ_new * e > 0):
            integ = integ_new  # clamping anti-windup
        e_prev = e
        theta[k] = th
        omega[k] = w
        pwm[k] = u
        qout[k] = qo
        meas_out[k] = meas
        if not math.isfinite(u):
            return k, _NON_FINITE
        if u < p.plant_lo - 1e-9 or u > p.plant_hi + 1e-9:
            return k + 1, _MOTOR_LIMIT
        if p.lin_slope != 0.0:
            wss = p.lin_slope * (u - p.lin_neutral)
        else:
            wss = np.interp(u, grid_p, grid_s)
        # exact ZOH step of tau w' = wss - w, th' = w
        th = th + wss * T + (w - wss) * tau * (1.0 - a)
        w = wss + (w - wss) * a
        qm = th / p.gear_ratio
        if qm - qo > half_play:
            qo = qm - half_play
        elif qm - qo < -half_play:
            qo = qm + half_play
    return n, _OK


@functools.lru_cache(maxsize=1)
def _loop_compiled() -> Callable[..., tuple[int, int]]:
    from ..integrate.numba_settings import kernel

    return kernel(_loop_kernel)


def _loop_reference(
    theta_ref: np.ndarray, pwm_ff: np.ndarray, p: LoopParams, plant_map: PWMMap
) -> tuple[dict[str, list[float]], int]:
    """Plain-Python loop evaluating the plant map exactly (no table, no compiler): the slow path.

    Written apart from :func:`_loop_kernel` (same equations, its own bookkeeping).
    """
    th, w, qo, integ, d = p.theta0, 0.0, p.q0, 0.0, 0.0
    a = math.exp(-p.sample_time / p.time_constant) if p.time_constant > 0 else 0.0
    e_prev: float | None = None
    rec: dict[str, list[float]] = {k: [] for k in ("theta", "omega", "q", "pwm", "meas")}
    T, tf = p.sample_time, p.derivative_filter
    for k in range(theta_ref.size):
        if not (math.isfinite(th) and math.isfinite(w)):
            return rec, _NON_FINITE
        if abs(th) > p.max_abs:
            return rec, _BLOW_UP
        meas = th if p.encoder_step <= 0 else math.floor(th / p.encoder_step + 0.5) * p.encoder_step
        e = float(theta_ref[k]) - meas
        e_prev = e if e_prev is None else e_prev
        d = (tf * d + p.kd * (e - e_prev)) / (tf + T) if tf > 0 else p.kd * (e - e_prev) / T
        integ_new = integ + e * T
        if p.ki * abs(integ_new) > p.integral_clamp:
            integ_new = math.copysign(p.integral_clamp / p.ki, integ_new)
        u = float(pwm_ff[k]) + p.kp * e + p.ki * integ_new + d
        sat = u > p.pwm_hi or u < p.pwm_lo
        u = min(max(u, p.pwm_lo), p.pwm_hi)
        if not (sat and integ_new * e > 0):
            integ = integ_new
        e_prev = e
        for key, val in (("theta", th), ("omega", w), ("q", qo), ("pwm", u), ("meas", meas)):
            rec[key].append(val)
        if not math.isfinite(u):
            return rec, _NON_FINITE
        if not p.plant_lo - 1e-9 <= u <= p.plant_hi + 1e-9:
            return rec, _MOTOR_LIMIT
        wss = float(plant_map.speed(u))
        th = th + wss * T + (w - wss) * p.time_constant * (1 - a)
        w = wss + (w - wss) * a
        qm = th / p.gear_ratio
        if qm - qo > p.backlash / 2:
            qo = qm - p.backlash / 2
        elif qm - qo < -p.backlash / 2:
            qo = qm + p.backlash / 2
    return rec, _OK


def _plant_lookup(plant_map: PWMMap, motor: MotorParams, step_us: float) -> tuple[np.ndarray, np.ndarray]:
    """Dense (pwm, speed) table of a plant map over the ESC window (linear interpolation in the loop)."""
    n = int(round((motor.pwm_max_us - motor.pwm_min_us) / step_us)) + 1
    grid = np.linspace(motor.pwm_min_us, motor.pwm_max_us, max(n, 2))
    lo, hi = _plant_range(plant_map, motor)
    g = np.clip(grid, lo, hi)
    return grid, np.asarray(plant_map.speed(g), dtype=float)


def _plant_range(plant_map: PWMMap, motor: MotorParams) -> tuple[float, float]:
    """The pulses [us] the plant map covers (a table map without extrapolation: the table's rows)."""
    if isinstance(plant_map, LinearPWMMap):
        return -math.inf, math.inf
    rng = getattr(plant_map, "pwm_range", None)
    if rng is not None:
        lo, hi = rng()
        return float(lo), float(hi)
    return motor.pwm_min_us, motor.pwm_max_us


def _setpoint_signals(setpoint: JointSetpoint | SetpointFunction, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(setpoint, JointSetpoint):
        return setpoint.value(t), setpoint.rate(t)
    q_ref, dq_ref = (np.asarray(a, dtype=float) for a in setpoint(t))
    if q_ref.shape != t.shape or dq_ref.shape != t.shape:
        raise ParameterError(
            f"the setpoint function returned shapes {q_ref.shape} and {dq_ref.shape}; expected {t.shape} each"
        )
    if not (np.all(np.isfinite(q_ref)) and np.all(np.isfinite(dq_ref))):
        raise ParameterError("the setpoint function returned NaN or inf")
    return q_ref, dq_ref


def _time_grid(
    setpoint: JointSetpoint | SetpointFunction, drive: JointDriveParams, cycles: float | None, duration: float | None
) -> np.ndarray:
    name, value = check_horizon(cycles=cycles, duration=duration)
    T = drive.sample_time
    if name == "cycles":
        if not isinstance(setpoint, JointSetpoint):
            raise ParameterError("cycles needs a JointSetpoint (a period); give duration= with a setpoint function")
        value = value * setpoint.period
    n = max(1, int(round(value / T)))
    if n > 50_000_000:
        raise ParameterError(f"{name} = {value:g} is too long: {n} controller periods of {T:g} s (at most 5e7)")
    check_memory(
        (n + 1) * SAMPLE_BYTES,
        what=f"{name} = {value:g} ({n + 1} controller periods of {T:g} s)",
        remedy="give a shorter duration or fewer cycles",
    )
    return np.arange(n + 1) * T


#: estimated bytes per controller period of a joint-loop run (the time grid, setpoint and feedforward
#: signals, the loop's five recorded arrays, the result's states and outputs): the memory guard's figure
SAMPLE_BYTES = 20 * 8


def _check_grid(t: Any, drive: JointDriveParams) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ParameterError(f"t must be a 1-D time grid with >= 2 samples, got shape {t.shape}")
    T = drive.sample_time
    if not np.allclose(np.diff(t), T, rtol=1e-9, atol=1e-12):
        raise ParameterError(f"t must be uniform with step sample_time = {T:g} s")
    return t


def _resolve(registry: PresetRegistry[Any], value: Any) -> Any:
    return registry[value] if isinstance(value, str) else value


_MISSING: Any = object()


def simulate_joint(
    params: JointDriveParams | str,
    setpoint: JointSetpoint | SetpointFunction | str = _MISSING,
    *legacy: Any,
    cycles: float | None = None,
    duration: float | None = None,
    solver: JointLoop | str | None = None,
    backend: str = "compiled",
    gains: PIDGains | str = "paper-q1",
    command_map: PWMMap = PAPER_PWM_MAP,
    plant_map: PWMMap | None = None,
    **legacy_keywords: Any,
) -> SimResult:
    """Closed-loop joint position control; returns a :class:`~aquarom.results.SimResult`.

    Parameters
    ----------
    params:
        The drive (:class:`JointDriveParams`: gearbox, motor, ESC, controller period) or a
        :data:`DRIVE_PRESETS` name (``"paper"``).
    setpoint:
        A :class:`JointSetpoint`, a :data:`TABLE6_SETPOINTS` name (``"q1"``, ``"q2"``), or
        ``f(t) -> (q_ref, dq_ref)`` [rad, rad/s].
    cycles, duration:
        The run length, exactly one: setpoint periods [-] (a :class:`JointSetpoint` only) or
        a time [s]; rounded to whole controller periods.
    solver:
        :class:`JointLoop` options (``None``: the defaults; ``"zoh"`` accepted).
    backend:
        ``"compiled"`` (numba, plant map tabulated every ``solver.plant_grid_us``) or
        ``"reference"`` (plain Python, plant map evaluated exactly).
    gains:
        :class:`PIDGains` or a :data:`PID_PRESETS` name (default ``"paper-q1"``).
    command_map:
        The controller's speed -> PWM map (default the paper's eq. 9).
    plant_map:
        The ESC's true PWM -> speed map (default the fitted table map of the drive's motor).

    States: ``theta`` (motor angle) [rad], ``omega`` (motor speed) [rad/s], ``q``
    (joint angle after backlash) [rad]; outputs ``q_ref``, ``q_meas`` (encoder / N),
    ``error`` (q_ref - q_meas) [rad], ``pwm``, ``pwm_ff`` [us]. A feedforward speed
    beyond the motor's rating is bad input (:class:`~aquarom.errors.ParameterError`);
    a PWM command beyond the plant map's range fails the run
    (:attr:`~aquarom.results.Reason.MOTOR_LIMIT`).

    The old order ``simulate_joint(setpoint, gains, drive, *, t=..., cycles=2.0,
    compiled=True)`` still works for one release (deprecated).
    """
    t_grid = legacy_keywords.pop("t", None)
    compiled = legacy_keywords.pop("compiled", None)
    drive_kw = legacy_keywords.pop("drive", None)
    if legacy_keywords:
        raise TypeError(f"simulate_joint() got unexpected keyword arguments: {', '.join(sorted(legacy_keywords))}")
    old_order = isinstance(params, JointSetpoint) or (callable(params) and not isinstance(params, Params))
    if old_order:
        deprecated(
            "simulate_joint(setpoint, gains, drive, ...)",
            "simulate_joint(drive, setpoint, *, gains=..., cycles=... or duration=...)",
            stacklevel=4,
        )
        if len(legacy) > 1:
            raise TypeError("simulate_joint(setpoint, gains, drive) takes at most 3 positional arguments")
        sp: Any = params
        if setpoint is not _MISSING:
            gains = setpoint  # type: ignore[assignment]
        drive: Any = legacy[0] if legacy else (drive_kw if drive_kw is not None else PAPER_DRIVE)
        if t_grid is None and cycles is None and duration is None:
            cycles = 2.0  # the old default
    else:
        if legacy:
            raise TypeError(
                f"simulate_joint(params, setpoint, *, ...) takes 2 positional arguments, got {2 + len(legacy)}"
            )
        if drive_kw is not None:
            raise TypeError("simulate_joint(params, setpoint): the drive is the first argument, not drive=")
        if setpoint is _MISSING:
            raise ParameterError(
                "simulate_joint(params, setpoint): give the setpoint (a JointSetpoint, 'q1', 'q2' or f(t))"
            )
        drive, sp = params, setpoint
    if compiled is not None:
        deprecated("simulate_joint(..., compiled=...)", "backend='compiled' or backend='reference'", stacklevel=4)
        backend = "compiled" if compiled else "reference"
    drive = _resolve(DRIVE_PRESETS, drive)
    if not isinstance(drive, JointDriveParams):
        raise ParameterError(
            f"params = {drive!r} is not valid: must be a JointDriveParams or one of {', '.join(DRIVE_PRESETS)}"
        )
    sp = _resolve(TABLE6_SETPOINTS, sp)
    if not (isinstance(sp, JointSetpoint) or callable(sp)):
        raise ParameterError(
            f"setpoint = {sp!r} is not valid: must be a JointSetpoint, one of "
            f"{', '.join(TABLE6_SETPOINTS)}, or f(t) -> (q_ref, dq_ref)"
        )
    target = cast("JointSetpoint | SetpointFunction", sp)
    g = _resolve(PID_PRESETS, gains)
    if not isinstance(g, PIDGains):
        raise ParameterError(f"gains = {g!r} is not valid: must be PIDGains or one of {', '.join(PID_PRESETS)}")
    check_backend(backend)
    opts = solver_options(solver, default=JointLoop(), allowed=[JointLoop]) if solver != "zoh" else JointLoop()
    assert isinstance(opts, JointLoop)
    if t_grid is not None:
        deprecated(
            "simulate_joint(..., t=...)",
            "duration= (or cycles=): the grid is whole controller periods from 0",
            stacklevel=4,
        )
        if cycles is not None or duration is not None:
            raise ParameterError("give t or a run length (cycles, duration), not both")
        t = _check_grid(t_grid, drive)
    else:
        t = _time_grid(target, drive, cycles, duration)
    return _run(drive, target, g, t, opts, backend, command_map, plant_map)


def _run(
    drive: JointDriveParams,
    setpoint: JointSetpoint | SetpointFunction,
    gains: PIDGains,
    t: np.ndarray,
    opts: JointLoop,
    backend: str,
    command_map: PWMMap,
    plant_map: PWMMap | None,
) -> SimResult:
    if plant_map is None:
        plant_map = table_pwm_map(motor=drive.motor)
    q_ref, dq_ref = _setpoint_signals(setpoint, t)
    N = drive.gear_ratio
    if drive.feedforward == "on":
        w_ff = N * dq_ref
        drive.motor.check_speed(w_ff, what="feedforward motor speed")
        pwm_ff = np.asarray(command_map.pwm(w_ff), dtype=float)
    else:
        pwm_ff = np.full(t.size, drive.motor.pwm_neutral_us)
    linear = isinstance(plant_map, LinearPWMMap)
    if linear:
        lo, hi = float(plant_map.pwm_min_us), float(plant_map.pwm_max_us)
    else:
        lo, hi = drive.motor.pwm_min_us, drive.motor.pwm_max_us
    plo, phi = _plant_range(plant_map, drive.motor)
    counts = int(drive.encoder_counts)
    p = LoopParams(
        sample_time=drive.sample_time,
        kp=gains.kp,
        ki=gains.ki,
        kd=gains.kd,
        derivative_filter=gains.derivative_filter,
        integral_clamp=gains.integral_clamp,
        time_constant=drive.time_constant,
        gear_ratio=N,
        backlash=drive.backlash,
        encoder_step=2.0 * math.pi / counts if counts > 0 else 0.0,
        pwm_lo=lo,
        pwm_hi=hi,
        plant_lo=plo,
        plant_hi=phi,
        lin_slope=float(plant_map.slope) if linear else 0.0,  # type: ignore[attr-defined]
        lin_neutral=float(plant_map.neutral_us) if linear else 0.0,  # type: ignore[attr-defined]
        theta0=float(N * q_ref[0]),
        q0=float(q_ref[0]),
        max_abs=opts.max_abs,
    )
    theta_ref = N * q_ref
    if backend == "compiled":
        grid_p, grid_s = (
            (np.zeros(2), np.zeros(2)) if linear else _plant_lookup(plant_map, drive.motor, opts.plant_grid_us)
        )
        arrays = [np.empty(t.size) for _ in range(5)]
        done, code = _loop_compiled()(theta_ref, pwm_ff, p, grid_p, grid_s, *arrays)
        theta, omega, pwm, q, meas = (a[:done] for a in arrays)
    else:
        rec, code = _loop_reference(theta_ref, pwm_ff, p, plant_map)
        theta, omega, q, pwm, meas = (np.asarray(rec[k], dtype=float) for k in ("theta", "omega", "q", "pwm", "meas"))
        done = theta.size
    info = {
        "model": "quadruped.joint",
        "solver": {**opts.describe_solver(), "step_s": drive.sample_time},
        "backend": backend,
        "gains": gains.to_dict(),
        "command_map": command_map.describe(),
        "plant_map": plant_map.describe(),
        "setpoint": setpoint.to_dict() if isinstance(setpoint, Params) else repr(setpoint),
        "steps": int(t.size),
    }
    status, message, reason = "success", "", Reason.SUCCESS
    if code != _OK:
        reason = Reason(code)
        status = "failed"
        at = f"t = {t[min(done, t.size - 1)]:.4g} s"
        if reason is Reason.MOTOR_LIMIT:
            what = (
                f"the PWM command {pwm[-1]:.6g} us at t = {t[done - 1]:.4g} s left the plant map's range "
                f"{plo:g}-{phi:g} us (the motor table); refusing to extrapolate: build the plant map with "
                f"extrapolate=True or give a wider table"
            )
        elif reason is Reason.BLOW_UP:
            what = f"the motor angle exceeded max_abs = {opts.max_abs:g} rad at {at}: the loop diverged"
        else:
            what = f"the loop diverged (non-finite angle, speed or PWM) at {at}"
        message = reason.describe(what)
    tt = t[:done]
    return SimResult(
        t=tt,
        states=np.stack([theta, omega, q], axis=-1).reshape(done, 3),
        state_names=("theta", "omega", "q"),
        state_units=("rad", "rad/s", "rad"),
        params=drive,
        status=status,
        message=message,
        reason=reason,  # type: ignore[arg-type]
        outputs={
            "q_ref": q_ref[:done],
            "q_meas": meas / N,
            "pwm": pwm,
            "error": q_ref[:done] - meas / N,
            "pwm_ff": pwm_ff[:done],
        },
        output_units={"q_ref": "rad", "q_meas": "rad", "pwm": "us", "error": "rad", "pwm_ff": "us"},
        info=info,
    )


def _simulate_joint_reference(
    setpoint: JointSetpoint | SetpointFunction,
    gains: PIDGains | str = "paper-q1",
    drive: JointDriveParams = PAPER_DRIVE,
    *,
    t: Any,
    command_map: PWMMap = PAPER_PWM_MAP,
    plant_map: PWMMap | None = None,
) -> dict[str, np.ndarray]:
    """Deprecated: ``simulate_joint(drive, setpoint, ..., backend="reference")`` returns a SimResult.

    The old plain-Python twin of the compiled loop; returns its dict of arrays
    ``t, theta, omega, q, pwm, q_ref`` as before.
    """
    g = _resolve(PID_PRESETS, gains)
    r = _run(drive, setpoint, g, _check_grid(t, drive), JointLoop(), "reference", command_map, plant_map)
    out = {k: np.asarray(r[k]) for k in ("theta", "omega", "q", "pwm")}
    out["t"] = r.t
    out["q_ref"] = np.asarray(r["q_ref"])
    return out


def simulate_joint_reference(
    setpoint: JointSetpoint | SetpointFunction,
    gains: PIDGains | str = "paper-q1",
    drive: JointDriveParams = PAPER_DRIVE,
    *,
    t: Any,
    command_map: PWMMap = PAPER_PWM_MAP,
    plant_map: PWMMap | None = None,
) -> dict[str, np.ndarray]:
    """Deprecated alias: use ``simulate_joint(drive, setpoint, ..., backend="reference")`` (a SimResult).

    Returns what it always returned: a dict of arrays ``t, theta, omega, q, pwm, q_ref``.
    """
    deprecated(
        "simulate_joint_reference(setpoint, gains, drive, t=...)",
        "simulate_joint(drive, setpoint, gains=..., duration=..., backend='reference')",
        stacklevel=4,
    )
    return _simulate_joint_reference(setpoint, gains, drive, t=t, command_map=command_map, plant_map=plant_map)


def tracking_mse(
    result: SimResult,
    *,
    unit: str = "rad",
    signal: str = "q_meas",
    skip_cycles: float = 0.0,
    period: float | None = None,
) -> float:
    """MSE of a joint angle against its setpoint, in ``unit``^2 (``"rad"``, ``"deg"``,
    ``"rev"``, or ``"motor_rad"`` for the motor shaft).

    ``signal="q_meas"``: the motor encoder's reading / N (what the paper's testbed
    measured; it cannot see gearbox backlash); ``"q"``: the true joint angle.

    Parameters
    ----------
    result:
        A run of :func:`simulate_joint`.
    unit:
        The angle unit of the result.
    signal:
        ``"q_meas"`` or ``"q"``.
    skip_cycles:
        Setpoint periods left out at the start [-] (the transient; needs ``period``).
    period:
        The setpoint period [s].
    """
    skip_cycles = check_number("skip_cycles", skip_cycles, ge=0)
    if period is not None:
        period = check_number("period", period, "s", gt=0)
    if signal not in ("q_meas", "q"):
        raise ParameterError(f"signal = {signal!r} must be 'q_meas' or 'q'")
    result.raise_for_status()
    factors = {"rad": 1.0, "deg": 1 / DEG, "rev": 1 / (2 * math.pi), "motor_rad": result.params.gear_ratio}
    if unit not in factors:
        raise ParameterError(f"unit = {unit!r} must be one of {', '.join(factors)}")
    m = np.ones(result.t.size, dtype=bool)
    if skip_cycles > 0:
        if period is None:
            raise ParameterError("period is required with skip_cycles")
        m = result.t >= skip_cycles * period
    f = factors[unit]
    return mse(f * result["q_ref"][m], f * result[signal][m])


@dataclass(frozen=True)
class TuningResult:
    """Outcome of :func:`tune_pid`: the best gains, their MSE [rad^2], the starting MSE, evaluations."""

    gains: PIDGains
    mse: float
    initial_mse: float
    evaluations: int
    history: list[tuple[float, float, float, float]]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (MSEs in rad^2)."""
        return {
            "gains": self.gains.to_dict(),
            "mse_rad2": self.mse,
            "initial_mse_rad2": self.initial_mse,
            "evaluations": self.evaluations,
        }


def tune_pid(
    params: JointDriveParams | str | JointSetpoint,
    setpoint: JointSetpoint | str | JointDriveParams | None = None,
    *,
    initial: PIDGains | str = "paper-q1",
    command_map: PWMMap = PAPER_PWM_MAP,
    plant_map: PWMMap | None = None,
    cycles: float = 1.0,
    max_evaluations: int = 150,
    progress: Callable[[int, float], None] | None = None,
) -> TuningResult:
    """Tune kp, ki, kd of the loop ``simulate_joint(params, setpoint, ...)`` for the lowest tracking MSE.

    Nelder-Mead on log-gains over ``cycles`` setpoint periods, starting from ``initial``;
    a failed or unstable loop scores +inf. Every evaluation is recorded in ``history``
    as (kp, ki, kd, mse). The old order ``tune_pid(setpoint, drive)`` still works (deprecated).

    Parameters
    ----------
    params:
        The drive, or a :data:`DRIVE_PRESETS` name.
    setpoint:
        The setpoint, or a :data:`TABLE6_SETPOINTS` name.
    initial:
        The starting gains, or a :data:`PID_PRESETS` name.
    command_map:
        The controller's speed -> PWM map.
    plant_map:
        The ESC's true PWM -> speed map (default the fitted table map of the drive's motor).
    cycles:
        Setpoint periods each evaluation runs [-].
    max_evaluations:
        Budget of loop simulations [-].
    progress:
        Called after each evaluation with the number of evaluations so far [-] and its tracking
        MSE [rad^2] (``inf`` for a failed loop).
    """
    cycles = check_number("cycles", cycles, gt=0, le=1e4)
    if isinstance(max_evaluations, bool) or not isinstance(max_evaluations, (int, np.integer)) or max_evaluations < 1:
        raise ParameterError(f"max_evaluations = {max_evaluations!r} is not valid: must be a whole number >= 1")
    from scipy.optimize import minimize

    if isinstance(params, JointSetpoint) or (isinstance(params, str) and params in TABLE6_SETPOINTS):
        deprecated("tune_pid(setpoint, drive, ...)", "tune_pid(drive, setpoint, ...)", stacklevel=4)
        params, setpoint = (setpoint if setpoint is not None else PAPER_DRIVE), params
    drive = _resolve(DRIVE_PRESETS, params)
    sp = _resolve(TABLE6_SETPOINTS, setpoint)
    if not isinstance(drive, JointDriveParams) or not isinstance(sp, JointSetpoint):
        raise ParameterError(
            "tune_pid(params, setpoint): a JointDriveParams (or preset) and a JointSetpoint (or preset)"
        )
    start = _resolve(PID_PRESETS, initial)
    if plant_map is None:
        plant_map = table_pwm_map(motor=drive.motor)
    t = _time_grid(sp, drive, cycles, None)
    opts = JointLoop()
    hist: list[tuple[float, float, float, float]] = []
    bound = 10 * abs(sp.amplitude) + 1

    def cost(z: np.ndarray) -> float:
        kp, ki, kd = np.exp(z)
        g = start.replace(kp=float(kp), ki=float(ki), kd=float(kd))
        r = _run(drive, sp, g, t, opts, "compiled", command_map, plant_map)
        val = tracking_mse(r) if r.ok else math.inf
        if not math.isfinite(val) or np.max(np.abs(r["error"])) > bound:
            val = math.inf
        hist.append((float(kp), float(ki), float(kd), val))
        if progress is not None:
            progress(len(hist), val)
        return val if math.isfinite(val) else 1e30

    z0 = np.log([max(start.kp, 1e-6), max(start.ki, 1e-6), max(start.kd, 1e-6)])
    f0 = cost(z0)
    res = minimize(cost, z0, method="Nelder-Mead", options={"maxfev": max_evaluations, "xatol": 1e-3, "fatol": 1e-12})
    kp, ki, kd = np.exp(res.x)
    best = start.replace(kp=float(kp), ki=float(ki), kd=float(kd))
    return TuningResult(best, float(res.fun), float(f0), len(hist), hist)
