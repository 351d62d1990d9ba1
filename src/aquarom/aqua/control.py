"""Model-based attitude controllers for one AQUA axis: a PID and an LQR, tuned from the model.

Both are policies ``act(obs) -> command`` with ``reset()``, usable on
``aquarom/AquaAttitude-v0`` (:mod:`aquarom.envs.aqua`) and by :func:`simulate_closed_loop`
here. They read the observation ``obs = [angle [rad], rate [rad/s], reference [rad], ...]``
(the environment's layout; anything after the reference is ignored) and return the axis
command [%] as a one-element array, already limited to the command range.

Linearised axis (:func:`linearize`)
    Around zero body and surface rate the transient term ``K2 theta_dot|theta_dot|`` and the
    quadratic damping ``C2 phi_dot|phi_dot|`` have zero slope, the surface follows the filter
    (no torque limit) and ``M = K1 theta_max y / 100``. With ``a = 1 - exp(-T/tau)`` and the
    moment held over each model period ``T`` (zero-order hold, as the model does), one model
    period maps the state ``x = [y [%], phi [rad], phi_dot [rad/s]]`` (``y`` the filter output
    of the previous period) and the command ``u`` [%] to::

        y+ = (1 - a) y + a u
        [phi+, phi_dot+] = Ad [phi, phi_dot] + bd (b y+ + M_off / I),   b = K1 theta_max / (100 I)

    with ``Ad = expm([[0, 1], [0, -C1/I]] T)`` and ``bd`` its exact ZOH input column. A
    controller period ``dt = k T`` (the command held for ``k`` model periods) is ``k`` such
    steps. ``M_off`` is a constant disturbance, left out of the matrices (the integral action
    removes its effect).

LQR (:class:`LQRController`)
    On the linearised axis at the controller period, with the tracking error ``e = phi - r``
    and an integral state ``z(n+1) = z(n) + dt e(n)`` appended: ``x = [y, e, phi_dot, z]``,
    ``u = -K x``, ``K`` from :func:`scipy.linalg.solve_discrete_are`. Weights by Bryson's rule
    from the model: ``Q = diag(1/y_max^2, 1/e_max^2, 1/v_max^2, 1/(e_max t_i)^2)``,
    ``R = 1/u_max^2`` with ``y_max = u_max`` = the effective command limit, ``v_max`` the steady
    rate at that command (:func:`~aquarom.aqua.model.steady_state_rate`), ``e_max`` the accepted
    angle error (default 0.05 rad) and ``t_i`` the integral horizon (default 1 s). The filter
    state is not measured: the controller runs a replica of eq. (2) on its own (limited) commands.

PID (:class:`PIDController`)
    ``u = Kp (e + I - Td d)`` with ``e = r - phi``, ``d`` the measured rate through a
    first-order derivative filter of time constant ``Td / N``, and ``I`` the integral of
    ``e / Ti``. Tuning rule from the linearised axis, seen as an integrator with rate gain
    ``Kv = b / lam`` [rad/s per %] (``lam = C1/I``) and lag ``tau_eff = tau + 1/lam``: crossover
    ``wc = 1 / tau_eff`` (45 deg phase margin from the lag alone, the derivative adds lead),
    ``Kp = wc sqrt(1 + (wc tau_eff)^2) / Kv`` (unit loop gain of the P part at ``wc``),
    ``Ti = 4 / wc``, ``Td = tau_eff / 2``, ``N = 10`` (chosen among crossover 0.5-1/tau_eff,
    ``Ti`` 2-5/wc, ``Td`` 0.25-0.5 tau_eff as the one that settles all three presets within
    8 s after a 0.3 rad step with the least overshoot). Anti-windup by back-calculation (tracking time ``Tt = sqrt(Ti Td)``) against the
    effective command limit.

Effective command limit (:func:`command_limit`)
    ``min(100 %, 100 T_sat / (K1 theta_max))``: beyond it the torque limit caps the steady
    flipper moment (the paper's yaw saturation past about 75 %), so more command only winds up
    the integrator. Both controllers clamp their command to it.

Closed-loop metrics (:func:`step_metrics`, :func:`disturbance_metrics`) are measured on the
nonlinear model (:func:`aquarom.aqua.model.step`: filter, transient term, torque limit, ``M_off``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Protocol

import numpy as np

from ..errors import ParameterError
from ..metrics import step_metrics as shared_step_metrics
from .model import AxisState, fixed_step, steady_state_rate
from .model import _step as _model_step
from .params import AxisModel

__all__ = [
    "Policy",
    "LinearAxis",
    "linearize",
    "command_limit",
    "PIDController",
    "LQRController",
    "ClosedLoop",
    "StepMetrics",
    "DisturbanceMetrics",
    "simulate_closed_loop",
    "step_metrics",
    "disturbance_metrics",
]


class Policy(Protocol):
    """A policy: ``act(obs) -> action`` (the command [%], shape ``(1,)``) and ``reset()``."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The command [%] for observation ``obs`` ([angle rad, rate rad/s, reference rad, ...])."""
        ...

    def reset(self) -> None:
        """Forget the internal state (integrator, filters) before an episode."""
        ...


def _check_model(model: Any) -> AxisModel:
    if not isinstance(model, AxisModel):
        raise ParameterError(f"model must be an AxisModel, got {type(model).__name__}")
    f = model.flipper
    if f.k1 <= 0:
        raise ParameterError(f"model.flipper.k1 = {f.k1!r} N m/rad must be > 0 for a controllable axis")
    return model


def _frame_skip(model: AxisModel, dt: float | None) -> int:
    T = model.filter.period
    if dt is None:
        return 1
    k = round(dt / T)
    if not (k >= 1 and abs(k * T - dt) <= 1e-9 * max(dt, T)):
        raise ParameterError(
            f"dt = {dt!r} s must be a whole multiple (>= 1) of the model period filter.period = {T!r} s"
        )
    return int(k)


def command_limit(model: AxisModel) -> float:
    """The effective command limit [%]: ``min(100, 100 T_sat / (K1 theta_max))`` (see the module docstring)."""
    f = _check_model(model).flipper
    if not math.isfinite(f.t_sat):
        return 100.0
    return float(min(100.0, 100.0 * f.t_sat / (f.k1 * model.surface_angle_max)))


@dataclass(frozen=True)
class LinearAxis:
    """The linearised axis at the controller period: ``x(n+1) = A x(n) + B u(n)``.

    Attributes
    ----------
    A: state matrix (3, 3) [-, SI] for ``x = [y [%], phi [rad], phi_dot [rad/s]]``.
    B: input matrix (3, 1) for the command ``u`` [%].
    dt: controller period [s].
    frame_skip: model periods per controller period [-].
    rate_gain: steady rate per command ``b / lam`` [rad/s per %].
    lag: the lag ``tau + I/C1`` [s].
    """

    A: np.ndarray
    B: np.ndarray
    dt: float
    frame_skip: int
    rate_gain: float
    lag: float


def linearize(model: AxisModel, dt: float | None = None) -> LinearAxis:
    """The axis linearised around zero rate, discretised at the controller period (module docstring).

    Parameters
    ----------
    model: the axis model.
    dt: controller period [s], a whole multiple of ``model.filter.period`` (default: that period).
    """
    from scipy.linalg import expm

    model = _check_model(model)
    k = _frame_skip(model, dt)
    T = model.filter.period
    a = model.filter.alpha
    b = model.flipper.k1 * model.surface_angle_max / (100.0 * model.body.inertia)
    lam = model.body.c1 / model.body.inertia
    # exact ZOH of the body [phi, v]' = [[0,1],[0,-lam]] [phi, v] + [0, 1] acc over T
    M = np.zeros((3, 3))
    M[0, 1] = 1.0
    M[1, 1] = -lam
    M[1, 2] = 1.0
    E = expm(M * T)
    Ad, bd = E[:2, :2], E[:2, 2]
    A1 = np.zeros((3, 3))
    B1 = np.zeros((3, 1))
    A1[0, 0] = 1.0 - a
    B1[0, 0] = a
    A1[1:, 0] = bd * b * (1.0 - a)
    A1[1:, 1:] = Ad
    B1[1:, 0] = bd * b * a
    A, B = np.eye(3), np.zeros((3, 1))
    for _ in range(k):
        A, B = A1 @ A, A1 @ B + B1
    rate_gain = b / lam if lam > 0 else math.inf
    lag = model.filter.tau + (1.0 / lam if lam > 0 else 0.0)
    return LinearAxis(A=A, B=B, dt=k * T, frame_skip=k, rate_gain=rate_gain, lag=lag)


def _filter_replica(y: float, u: float, model: AxisModel, k: int) -> float:
    """Eq. (2) applied ``k`` times with the command ``u`` [%] held."""
    g = (1.0 - model.filter.alpha) ** k
    return g * y + (1.0 - g) * u


class LQRController:
    """LQR with integral action on the linearised axis (module docstring: state, weights).

    Parameters
    ----------
    model: the axis model the gains are computed from.
    dt: controller period [s] (default: the model period ``filter.period``).
    angle_error_max: accepted angle error ``e_max`` in Bryson's rule [rad].
    integral_time: integral horizon ``t_i`` [s].
    Q: explicit state weight, 4x4 for ``[y, e, phi_dot, z]`` instead of Bryson's rule [1/(unit of each
        state)^2: 1/%^2, 1/rad^2, s^2/rad^2, 1/(rad s)^2].
    R: explicit command weight, 1x1 instead of Bryson's rule [1/%^2].
    """

    def __init__(
        self,
        model: AxisModel,
        dt: float | None = None,
        angle_error_max: float = 0.05,
        integral_time: float = 1.0,
        Q: np.ndarray | None = None,
        R: np.ndarray | None = None,
    ) -> None:
        from scipy.linalg import solve_discrete_are

        self.model = _check_model(model)
        if not (angle_error_max > 0 and integral_time > 0):
            raise ParameterError(
                f"angle_error_max = {angle_error_max!r} rad and integral_time = {integral_time!r} s must be > 0"
            )
        lin = linearize(model, dt)
        self.linear = lin
        self.dt = lin.dt
        self.u_max = command_limit(model)
        A = np.zeros((4, 4))
        A[:3, :3] = lin.A
        A[3, 1] = lin.dt
        A[3, 3] = 1.0
        B = np.zeros((4, 1))
        B[:3] = lin.B
        self.A, self.B = A, B
        if Q is None:
            v_max = abs(steady_state_rate(model, self.u_max))
            Q = np.diag(
                [
                    1.0 / self.u_max**2,
                    1.0 / angle_error_max**2,
                    1.0 / max(v_max, 1e-9) ** 2,
                    1.0 / (angle_error_max * integral_time) ** 2,
                ]
            )
        if R is None:
            R = np.array([[1.0 / self.u_max**2]])
        self.Q, self.R = np.asarray(Q, dtype=float), np.asarray(R, dtype=float)
        P = solve_discrete_are(A, B, self.Q, self.R)
        self.P = P
        self.K = np.linalg.solve(self.R + B.T @ P @ B, B.T @ P @ A)
        self.reset()

    def reset(self) -> None:
        """Zero the filter replica and the integral state."""
        self._y = 0.0
        self._z = 0.0

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The command [%] for ``obs = [angle [rad], rate [rad/s], reference [rad], ...]``."""
        phi, v, r = float(obs[0]), float(obs[1]), float(obs[2])
        e = phi - r
        x = np.array([self._y, e, v, self._z])
        u_raw = float(-(self.K @ x)[0])
        u = min(max(u_raw, -self.u_max), self.u_max)
        # conditional integration: hold z while the command is limited and the error would push further
        if u == u_raw or (u_raw > u) == (self.K[0, 3] * e > 0):
            self._z += self.dt * e
        self._y = _filter_replica(self._y, u, self.model, self.linear.frame_skip)
        return np.array([u])


class PIDController:
    """PID attitude controller tuned from the model (module docstring: rule, filter, anti-windup).

    Parameters
    ----------
    model: the axis model the gains are computed from.
    dt: controller period [s] (default: the model period ``filter.period``).
    kp: proportional gain [%/rad] (default: the tuning rule).
    ti: integral time [s] (default: the rule; ``inf`` for none).
    td: derivative time [s] (default: the rule; 0 for none).
    n: derivative filter ratio ``N`` [-] (the filter time constant is ``td / n``).
    """

    def __init__(
        self,
        model: AxisModel,
        dt: float | None = None,
        kp: float | None = None,
        ti: float | None = None,
        td: float | None = None,
        n: float = 10.0,
    ) -> None:
        self.model = _check_model(model)
        lin = linearize(model, dt)
        self.dt = lin.dt
        self.u_max = command_limit(model)
        wc = 1.0 / lin.lag
        self.kp = float(kp) if kp is not None else wc * math.sqrt(1.0 + (wc * lin.lag) ** 2) / lin.rate_gain
        self.ti = float(ti) if ti is not None else 4.0 / wc
        self.td = float(td) if td is not None else lin.lag / 2.0
        self.n = float(n)
        if not (self.kp > 0 and self.ti > 0 and self.td >= 0 and self.n > 0):
            raise ParameterError(
                f"PID gains kp = {self.kp!r} %/rad, ti = {self.ti!r} s, n = {self.n!r} must be > 0 and "
                f"td = {self.td!r} s >= 0"
            )
        self.tt = math.sqrt(self.ti * self.td) if self.td > 0 else self.ti
        self.reset()

    def reset(self) -> None:
        """Zero the integral and the derivative filter."""
        self._i = 0.0
        self._d = 0.0

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The command [%] for ``obs = [angle [rad], rate [rad/s], reference [rad], ...]``."""
        phi, v, r = float(obs[0]), float(obs[1]), float(obs[2])
        e = r - phi
        tf = self.td / self.n
        self._d += (self.dt / (tf + self.dt)) * (v - self._d)
        u_raw = self.kp * (e + self._i - self.td * self._d)
        u = min(max(u_raw, -self.u_max), self.u_max)
        if math.isfinite(self.ti):
            self._i += self.dt * e / self.ti + (self.dt / self.tt) * (u - u_raw) / self.kp
        return np.array([u])


@dataclass(frozen=True)
class ClosedLoop:
    """A closed-loop run on the nonlinear model.

    Attributes
    ----------
    t: times [s] of the controller steps (the state before each).
    angle, rate: body angle [rad] and rate [rad/s] at ``t``.
    command: the command [%] applied from ``t``.
    torque_limited: whether the torque limit acted during the step [-] (bool).
    reference: the reference angle [rad].
    """

    t: np.ndarray
    angle: np.ndarray
    rate: np.ndarray
    command: np.ndarray
    torque_limited: np.ndarray
    reference: float


def simulate_closed_loop(
    policy: Policy,
    model: AxisModel,
    reference: float,
    duration: float,
    dt: float | None = None,
    disturbance: float = 0.0,
    disturbance_time: float = 0.0,
) -> ClosedLoop:
    """Run ``policy`` on the nonlinear model (reference step, :func:`aquarom.aqua.model.step`) from rest.

    Parameters
    ----------
    policy: the controller (``reset()`` is called first).
    model: the axis model (the plant).
    reference: the reference angle [rad], a step at ``t = 0``.
    duration: the run length [s].
    dt: controller period [s] (default: the model period).
    disturbance: an external moment step [N m] added to ``M_off`` from ``disturbance_time``.
    disturbance_time: when the disturbance starts [s].
    """
    model = _check_model(model)
    k = _frame_skip(model, dt)
    if not (duration > 0 and math.isfinite(duration)):
        raise ParameterError(f"duration = {duration!r} s must be a finite number > 0")
    opts = fixed_step(None)
    T = model.filter.period
    n = int(round(duration / (k * T)))
    disturbed = model.replace(flipper=model.flipper.replace(m_off=model.flipper.m_off + disturbance))
    t = np.arange(n) * k * T
    angle, rate, cmd = np.empty(n), np.empty(n), np.empty(n)
    lim = np.zeros(n, dtype=bool)
    state = AxisState()
    policy.reset()
    for i in range(n):
        angle[i], rate[i] = state.angle, state.rate
        u = float(np.asarray(policy.act(np.array([state.angle, state.rate, reference])))[0])
        cmd[i] = u
        plant = disturbed if (disturbance != 0.0 and t[i] >= disturbance_time) else model
        for _ in range(k):
            state, out = _model_step(state, u, plant, opts)
            lim[i] |= abs(out["moment"]) >= model.flipper.t_sat
    return ClosedLoop(t=t, angle=angle, rate=rate, command=cmd, torque_limited=lim, reference=float(reference))


@dataclass(frozen=True)
class StepMetrics:
    """Reference-step metrics of a closed loop.

    Attributes
    ----------
    rise_time: 10 % to 90 % of the reference [s] (``nan`` if never reached).
    overshoot: peak beyond the reference in % of the reference [%].
    settling_time: when ``|phi - r|`` enters the band ``band |r|`` for good [s], interpolated between samples
        (:func:`aquarom.metrics.step_metrics`; ``nan`` if it never settles).
    steady_state_error: mean ``r - phi`` over the last 10 % of the run [rad].
    peak_command: largest ``|u|`` [%].
    torque_limited_fraction: share of steps with the torque limit acting [-].
    band: the settling band [-] (fraction of ``|r|``).
    """

    rise_time: float
    overshoot: float
    settling_time: float
    steady_state_error: float
    peak_command: float
    torque_limited_fraction: float
    band: float

    def to_dict(self) -> dict[str, float]:
        """The metrics as a dict (JSON-ready)."""
        return asdict(self)


def _measure_step(run: ClosedLoop, band: float) -> StepMetrics:
    r = run.reference
    if r == 0.0:
        raise ParameterError("reference = 0 rad: a step needs a non-zero reference")
    if not np.all(np.isfinite(run.angle)):
        raise ParameterError("the closed loop diverged (non-finite angle): no step metrics; lower the controller gains")
    # the shared step metrics, from rest (0) to the reference, timed from the first sample
    m = shared_step_metrics(run.t, run.angle, band=band, initial=0.0, final=r)
    tail = max(1, run.angle.size // 10)
    return StepMetrics(
        rise_time=m.rise_time,
        overshoot=m.overshoot_percent,
        settling_time=float(run.t[0]) + m.response_time if math.isfinite(m.response_time) else math.nan,
        steady_state_error=float(np.mean(r - run.angle[-tail:])),
        peak_command=float(np.max(np.abs(run.command))),
        torque_limited_fraction=float(np.mean(run.torque_limited)),
        band=band,
    )


def step_metrics(
    policy: Policy,
    model: AxisModel,
    reference: float = 0.3,
    duration: float = 8.0,
    dt: float | None = None,
    band: float = 0.02,
) -> StepMetrics:
    """Step metrics of ``policy`` on the nonlinear model (a reference step from rest).

    Parameters
    ----------
    policy: the controller.
    model: the axis model (the plant).
    reference: the step size [rad].
    duration: the run length [s].
    dt: controller period [s] (default: the model period).
    band: settling band [-] as a fraction of ``|reference|``.
    """
    if not (0 < band < 1):
        raise ParameterError(f"band = {band!r} must be in (0, 1)")
    return _measure_step(simulate_closed_loop(policy, model, reference, duration, dt), band)


@dataclass(frozen=True)
class DisturbanceMetrics:
    """Rejection of a moment step while holding a reference.

    Attributes
    ----------
    peak_deviation: largest ``|phi - r|`` after the disturbance [rad].
    recovery_time: time after the disturbance until ``|phi - r|`` stays within ``tolerance`` [s] (``nan``: never).
    steady_state_error: mean ``r - phi`` over the last 10 % of the run [rad].
    peak_command: largest ``|u|`` after the disturbance [%].
    tolerance: the recovery band [rad].
    """

    peak_deviation: float
    recovery_time: float
    steady_state_error: float
    peak_command: float
    tolerance: float

    def to_dict(self) -> dict[str, float]:
        """The metrics as a dict (JSON-ready)."""
        return asdict(self)


def disturbance_metrics(
    policy: Policy,
    model: AxisModel,
    disturbance: float,
    reference: float = 0.0,
    duration: float = 8.0,
    disturbance_time: float = 1.0,
    dt: float | None = None,
    tolerance: float = 0.01,
) -> DisturbanceMetrics:
    """Disturbance rejection of ``policy``: a moment step while holding ``reference``.

    Parameters
    ----------
    policy: the controller.
    model: the axis model (the plant).
    disturbance: the moment step [N m] (added to ``M_off``).
    reference: the held reference [rad].
    duration: the run length [s].
    disturbance_time: when the step starts [s].
    dt: controller period [s] (default: the model period).
    tolerance: recovery band on ``|phi - r|`` [rad].
    """
    if not (0 <= disturbance_time < duration):
        raise ParameterError(f"disturbance_time = {disturbance_time!r} s must be in [0, duration = {duration!r} s)")
    run = simulate_closed_loop(policy, model, reference, duration, dt, disturbance, disturbance_time)
    after = run.t >= disturbance_time
    err = np.abs(run.angle - reference)
    out = np.flatnonzero(after & (err > tolerance))
    if out.size == 0:
        rec = 0.0
    elif out[-1] == err.size - 1:
        rec = math.nan
    else:
        rec = float(run.t[out[-1] + 1] - disturbance_time)
    tail = max(1, err.size // 10)
    return DisturbanceMetrics(
        peak_deviation=float(err[after].max()),
        recovery_time=rec,
        steady_state_error=float(np.mean(reference - run.angle[-tail:])),
        peak_command=float(np.max(np.abs(run.command[after]))),
        tolerance=tolerance,
    )
