"""The sampled-data AQUA axis model: one pure step, and a compiled simulator of many steps.

The model runs at the controller period ``T`` (``AxisModel.filter.period``). Step
``n`` takes the command ``x(n)`` [%] and the state ``(y, theta, phi, phi_dot)`` and:

1. filters the command, eq. (2): ``y(n) = a (x(n) - y(n-1)) + y(n-1)``, ``a = 1 - exp(-T/tau)``;
2. maps it to the commanded surface angle ``theta_c = y(n)/100 * theta_max``;
3. moves the surface: ``theta(n) = theta_c`` unless the flipper moment would exceed
   ``T_sat`` (moment feedback, see :class:`~aquarom.aqua.params.FlipperMoment`), with
   the surface rate taken as the backward difference ``(theta(n) - theta(n-1)) / T``;
4. computes the flipper moment ``M(n)`` (eq. 10 or eq. 8) and adds ``M_off``;
5. advances the body, eq. (6) with linear and quadratic damping, over ``[t_n, t_n + T]``
   with the moment held constant (zero-order hold, as the controller's output is),
   by a fixed-step integrator (:class:`~aquarom.integrate.FixedStep`: classical
   Runge-Kutta, ``"rk4"``, default, or explicit Euler, ``"euler"``; ``substeps`` steps per
   period).

The recorded sample ``n`` holds ``y(n), theta(n), M(n)`` (the values held over step
``n``) and the body state ``phi, phi_dot`` at ``t_n`` (before step ``n``). A run stops
when the body state becomes non-finite or leaves ``|phi|, |phi_dot| < max_abs``
(:attr:`FixedStep.max_abs <aquarom.integrate.FixedStep>`); the rows after it are NaN.

:func:`step` is the plain-Python reference of one step and :func:`run_reference` a loop
over it; :func:`run_compiled` runs many steps in the Numba kernel of
:mod:`aquarom.aqua.kernel`, which mirrors it line by line and reads the model from the
:class:`KernelParams` that :func:`pack` lays out (by name, on both sides). The tests check
that the two agree.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple, cast

import numpy as np

from ..contract import deprecated
from ..errors import ParameterError
from ..integrate.options import FixedStep, SolverOptions, solver_options
from .params import AxisModel

__all__ = [
    "AxisState",
    "SOLVERS",
    "KernelParams",
    "step",
    "dead_band",
    "flipper_moment",
    "surface_update",
    "steady_state",
    "steady_state_rate",
    "filter_commands",
    "fixed_step",
    "pack",
    "run_compiled",
    "run_reference",
]

#: Body integrators (one step over a controller period with the moment held), as ``FixedStep.method``.
SOLVERS: tuple[str, ...] = ("rk4", "euler")

_FORMS = {"small_angle": 0, "full": 1}
_SATS = {"feedback": 0, "clip": 1}
_TRANS = {"signed": 0, "literal": 1}

SolverSpec = FixedStep | str | None
_DEFAULT_SOLVER = FixedStep()


class AxisState(NamedTuple):
    """State of one axis between steps.

    Attributes
    ----------
    filter_pct: filter output ``y(n-1)`` [%].
    surface: surface angle ``theta(n-1)`` [rad].
    angle: body angle ``phi`` [rad].
    rate: body rate ``phi_dot`` [rad/s].
    """

    filter_pct: float = 0.0
    surface: float = 0.0
    angle: float = 0.0
    rate: float = 0.0


def fixed_step(solver: SolverSpec | SolverOptions = None) -> FixedStep:
    """The :class:`~aquarom.integrate.FixedStep` options for ``solver`` (an object, ``"rk4"``, ``"euler"`` or ``None``).

    Anything else (an adaptive solver, an unknown name) raises
    :class:`~aquarom.errors.ParameterError` naming the valid choices: the AQUA model is
    sampled-data, its body is integrated over each controller period with a fixed step.
    """
    if isinstance(solver, FixedStep):  # the common case, without re-validating
        return solver
    opts = solver_options(solver, default=_DEFAULT_SOLVER, allowed=[FixedStep])
    assert isinstance(opts, FixedStep)
    return opts


# =============================================================================
# Plain-Python reference
# =============================================================================
def _shape(theta: float, beta: float, full: bool) -> tuple[float, float]:
    """Static moment shape G(theta) and the transient factor (cos theta or 1)."""
    if not full:
        return theta, 1.0
    s, c = math.sin(theta), math.cos(theta)
    return (1.0 - beta) * s * c + beta * s, c


def dead_band(theta: float, width: float) -> float:
    """Effective surface angle [rad]: ``sgn(theta) max(|theta| - width, 0)``."""
    if theta > width:
        return theta - width
    if theta < -width:
        return theta + width
    return 0.0


def _undead(theta_e: float, theta_c: float, width: float) -> float:
    """A physical surface angle with effective angle ``theta_e`` (closest to ``theta_c`` inside the band)."""
    if theta_e > 0.0:
        return theta_e + width
    if theta_e < 0.0:
        return theta_e - width
    return min(max(theta_c, -width), width)


def flipper_moment(theta: float, theta_prev: float, model: AxisModel) -> float:
    """Flipper moment [N m] at surface angle ``theta`` reached from ``theta_prev`` in one period.

    No torque limit applied (see :func:`surface_update`), no ``M_off``.
    """
    w = model.flipper.dead_band
    return _moment_effective(dead_band(theta, w), dead_band(theta_prev, w), model)


def _moment_effective(theta: float, theta_prev: float, model: AxisModel) -> float:
    """The moment as a function of the effective (dead-band removed) angles."""
    f = model.flipper
    T = model.filter.period
    d = theta - theta_prev
    rate = d / T
    g = f.retraction_gain if theta_prev * d < 0.0 else 1.0
    trans = rate * rate if f.transient == "literal" else rate * abs(rate)
    shape, tfac = _shape(theta, f.thrust_fraction, f.form == "full")
    return f.k1 * shape + g * f.k2 * trans * tfac


def _solve_limited(theta_prev: float, target: float, model: AxisModel) -> float:
    """Effective surface angle where the (monotone) moment equals ``target`` = +-T_sat.

    ``theta_prev`` is the previous *effective* angle.
    """
    f = model.flipper
    T = model.filter.period
    if f.form == "small_angle":
        # K1 (theta_p + d) + q d|d| = target, q = g K2 / T^2; sign(d) = sign(R)
        R = target - f.k1 * theta_prev
        sgn = 1.0 if R >= 0.0 else -1.0
        g = f.retraction_gain if theta_prev * sgn < 0.0 else 1.0
        q = g * f.k2 / (T * T)
        x = 2.0 * abs(R) / (f.k1 + math.sqrt(f.k1 * f.k1 + 4.0 * q * abs(R)))
        return theta_prev + sgn * x
    from scipy.optimize import brentq

    def h(d: float) -> float:
        return _moment_effective(theta_prev + d, theta_prev, model) - target

    lo, hi = 0.0, 0.0
    if h(0.0) <= 0.0:
        step = 1e-6
        hi = step
        while h(hi) < 0.0:
            step *= 2.0
            hi = step
    else:
        step = 1e-6
        lo = -step
        while h(lo) > 0.0:
            step *= 2.0
            lo = -step
    return theta_prev + float(cast(Any, brentq)(h, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=500))


def surface_update(theta_c: float, theta_prev: float, model: AxisModel) -> tuple[float, float]:
    """New surface angle [rad] and flipper moment [N m] for commanded angle ``theta_c``.

    ``feedback``: the surface goes to ``theta_c`` unless that would need a moment
    beyond ``+-T_sat``; it then stops where the moment equals ``+-T_sat`` (the
    moment is monotone in the new angle, so that point is unique). ``clip``: the
    surface goes to ``theta_c`` and the moment is clipped.

    Parameters
    ----------
    theta_c:
        The commanded surface angle [rad].
    theta_prev:
        The surface angle of the previous period [rad].
    model:
        The axis model.
    """
    f = model.flipper
    m = flipper_moment(theta_c, theta_prev, model)
    if abs(m) <= f.t_sat:
        return theta_c, m
    target = math.copysign(f.t_sat, m)
    if f.saturation == "clip":
        return theta_c, target
    w = f.dead_band
    return _undead(_solve_limited(dead_band(theta_prev, w), target, model), theta_c, w), target


def _accel(v: float, mt: float, model: AxisModel) -> float:
    b = model.body
    return (mt - b.c1 * v - b.c2 * v * abs(v)) / b.inertia


def _body_step(phi: float, v: float, mt: float, model: AxisModel, opts: FixedStep) -> tuple[float, float]:
    """The body over one period with the moment ``mt`` held: ``opts.substeps`` Euler or RK4 steps."""
    h = model.filter.period / opts.substeps
    for _ in range(opts.substeps):
        if opts.method == "euler":
            phi, v = phi + h * v, v + h * _accel(v, mt, model)
            continue
        a1 = _accel(v, mt, model)
        v2 = v + 0.5 * h * a1
        a2 = _accel(v2, mt, model)
        v3 = v + 0.5 * h * a2
        a3 = _accel(v3, mt, model)
        v4 = v + h * a3
        a4 = _accel(v4, mt, model)
        phi, v = phi + h * (v + 2.0 * v2 + 2.0 * v3 + v4) / 6.0, v + h * (a1 + 2.0 * a2 + 2.0 * a3 + a4) / 6.0
    return phi, v


def step(
    state: AxisState, command_pct: float, model: AxisModel, solver: SolverSpec = None
) -> tuple[AxisState, dict[str, float]]:
    """One controller period of the model (pure function; the reference implementation).

    Parameters
    ----------
    state: the state before the step.
    command_pct: the raw command ``x(n)`` [%].
    model: the axis parameters.
    solver: the body integrator, :class:`~aquarom.integrate.FixedStep` or ``"rk4"`` (default) / ``"euler"``.

    Returns
    -------
    ``(new_state, outputs)`` with outputs ``filter_pct`` [%], ``surface`` [rad],
    ``moment`` [N m] (flipper moment, without ``M_off``), ``angle`` [rad] and
    ``rate`` [rad/s] (the body state at the start of the step).
    """
    return _step(state, command_pct, model, fixed_step(solver))


def _step(
    state: AxisState, command_pct: float, model: AxisModel, opts: FixedStep
) -> tuple[AxisState, dict[str, float]]:
    a = model.filter.alpha
    y = a * (command_pct - state.filter_pct) + state.filter_pct
    theta_c = y / 100.0 * model.surface_angle_max
    theta, m = surface_update(theta_c, state.surface, model)
    phi, v = _body_step(state.angle, state.rate, m + model.flipper.m_off, model, opts)
    out = {"filter_pct": y, "surface": theta, "moment": m, "angle": state.angle, "rate": state.rate}
    return AxisState(y, theta, phi, v), out


def _old_order(first: Any, second: Any, name: str) -> bool:
    """True (and a deprecation warning) when ``name`` was called as ``name(commands, model, ...)``."""
    if isinstance(second, (AxisModel, KernelParams)) and not isinstance(first, (AxisModel, KernelParams)):
        what = "model" if isinstance(second, AxisModel) else "packed"
        deprecated(f"{name}(commands, {what}, ...)", f"{name}({what}, commands, ...) (parameters first)", stacklevel=4)
        return True
    return False


def run_reference(
    model: AxisModel,
    commands: Sequence[float] | np.ndarray,
    initial: AxisState = AxisState(),
    solver: SolverSpec = None,
) -> tuple[np.ndarray, AxisState, int]:
    """Python loop over :func:`step`. Returns ``(signals (n, 5), final_state, n_done)``.

    Columns: filter_pct, surface, moment, angle, rate. ``n_done < n`` when the body state
    became non-finite or left ``|angle|, |rate| < solver.max_abs`` (the rows after it are NaN).
    The old order ``run_reference(commands, model, ...)`` works, with a deprecation warning.

    Parameters
    ----------
    model:
        The axis model.
    commands:
        The commands [%], one per model period.
    initial:
        The starting state.
    solver:
        The fixed-step solver options (default :class:`~aquarom.integrate.FixedStep`).
    """
    if _old_order(model, commands, "run_reference"):
        model, commands = commands, model  # type: ignore[assignment]
    if not isinstance(model, AxisModel):
        raise ParameterError(f"model must be an AxisModel, got {type(model).__name__}")
    opts = fixed_step(solver)
    cmd = np.asarray(commands, dtype=float)
    n = cmd.size
    out = np.full((n, 5), np.nan)
    state = initial
    bound = opts.max_abs
    for i in range(n):
        state, o = _step(state, float(cmd[i]), model, opts)
        out[i] = (o["filter_pct"], o["surface"], o["moment"], o["angle"], o["rate"])
        if not (abs(state.rate) < bound and abs(state.angle) < bound):
            return out, state, i + 1
    return out, state, n


# =============================================================================
# Steady state (analytic)
# =============================================================================
def steady_state(model: AxisModel, command_pct: float) -> dict[str, float]:
    """Steady state under a constant command [%]: surface [rad], moment [N m], rate [rad/s].

    Analytic: the filter settles at the command; the surface settles at the
    commanded angle or, with the feedback reading, where ``K1 G(theta) = +-T_sat``;
    the rate solves ``C1 r + C2 r|r| = M + M_off``. ``rate`` is ``inf`` if there is
    no damping.
    """
    f, b = model.flipper, model.body
    theta_c = command_pct / 100.0 * model.surface_angle_max
    full = f.form == "full"
    w = f.dead_band
    theta_e = dead_band(theta_c, w)
    shape, _ = _shape(theta_e, f.thrust_fraction, full)
    m = f.k1 * shape
    theta = theta_c
    if abs(m) > f.t_sat:
        target = math.copysign(f.t_sat, m)
        if f.saturation == "feedback":
            if not full:
                te = target / f.k1
            else:
                from scipy.optimize import brentq

                te = float(
                    cast(Any, brentq)(lambda th: f.k1 * _shape(th, f.thrust_fraction, True)[0] - target, 0.0, theta_e)
                )
            theta = _undead(te, theta_c, w)
        m = target
    mt = m + f.m_off
    if mt == 0.0:
        rate = 0.0
    elif b.c2 == 0.0:
        rate = mt / b.c1 if b.c1 > 0 else math.copysign(math.inf, mt)
    else:
        rate = math.copysign(2.0 * abs(mt) / (b.c1 + math.sqrt(b.c1 * b.c1 + 4.0 * b.c2 * abs(mt))), mt)
    return {"surface": theta, "moment": m, "rate": rate}


def steady_state_rate(model: AxisModel, command_pct: float) -> float:
    """Steady body rate [rad/s] under a constant command [%] (see :func:`steady_state`)."""
    return steady_state(model, command_pct)["rate"]


def filter_commands(
    commands: Sequence[float] | np.ndarray, tau: float = 0.3, period: float = 0.001, initial: float = 0.0
) -> np.ndarray:
    """Eq. (2) applied to a command sequence [%] sampled at ``period`` [s]; ``initial`` is ``y(-1)``.

    Parameters
    ----------
    commands:
        The commands [%].
    tau:
        The filter's time constant [s].
    period:
        The sample period [s].
    initial:
        The filter output before the first sample [%].
    """
    from scipy.signal import lfilter

    if not (tau > 0 and period > 0):
        raise ParameterError(f"tau = {tau!r} s and period = {period!r} s must both be > 0")
    x = np.asarray(commands, dtype=float)
    a = -math.expm1(-period / tau)
    y, _ = lfilter([a], [1.0, -(1.0 - a)], x, zi=[(1.0 - a) * initial])
    return y


# =============================================================================
# Compiled kernel (mirrors the reference above; the kernel itself is in aquarom.aqua.kernel)
# =============================================================================
class KernelParams(NamedTuple):
    """The axis model as the compiled kernel reads it: one named field per quantity (see :func:`pack`).

    Floats in SI units (``period`` [s], ``alpha`` [-], ``surface_angle_max`` [rad],
    ``inertia`` [kg m^2], ``c1`` [N m s/rad], ``c2`` [N m s^2/rad^2], ``k1`` [N m/rad],
    ``k2`` [N m s^2/rad^2], ``t_sat`` [N m], ``m_off`` [N m], ``retraction_gain`` [-],
    ``thrust_fraction`` [-], ``dead_band`` [rad], ``max_abs`` [rad, rad/s]) and integer
    codes: ``form`` (0 small-angle, 1 full), ``saturation`` (0 feedback, 1 clip),
    ``transient`` (0 signed, 1 literal), ``method`` (:data:`aquarom.integrate.fixed_step.RK4`
    or ``EULER``) and ``substeps``.
    """

    period: float
    alpha: float
    surface_angle_max: float
    inertia: float
    c1: float
    c2: float
    k1: float
    k2: float
    t_sat: float
    m_off: float
    retraction_gain: float
    thrust_fraction: float
    dead_band: float
    max_abs: float
    form: int
    saturation: int
    transient: int
    method: int
    substeps: int


def pack(model: AxisModel, solver: SolverSpec = None) -> KernelParams:
    """The model and the body integrator laid out for the compiled kernel (:class:`KernelParams`)."""
    opts = fixed_step(solver)
    f, b = model.flipper, model.body
    return KernelParams(
        period=float(model.filter.period),
        alpha=float(model.filter.alpha),
        surface_angle_max=float(model.surface_angle_max),
        inertia=float(b.inertia),
        c1=float(b.c1),
        c2=float(b.c2),
        k1=float(f.k1),
        k2=float(f.k2),
        t_sat=float(f.t_sat),
        m_off=float(f.m_off),
        retraction_gain=float(f.retraction_gain),
        thrust_fraction=float(f.thrust_fraction),
        dead_band=float(f.dead_band),
        max_abs=float(opts.max_abs),
        form=_FORMS[f.form],
        saturation=_SATS[f.saturation],
        transient=_TRANS[f.transient],
        method=SOLVERS.index(opts.method),
        substeps=int(opts.substeps),
    )


_KERNEL_MODULE: Any = None


def _kernel_module() -> Any:
    """:mod:`aquarom.aqua.kernel`, imported on the first compiled run (it imports numba)."""
    global _KERNEL_MODULE
    if _KERNEL_MODULE is None:
        from . import kernel

        _KERNEL_MODULE = kernel
    return _KERNEL_MODULE


def run_compiled(
    packed: KernelParams,
    commands: Sequence[float] | np.ndarray,
    initial: AxisState = AxisState(),
    *,
    record: bool = True,
    out: np.ndarray | None = None,
) -> tuple[np.ndarray, AxisState, int]:
    """Compiled simulation of a command sequence [%] at the model period.

    ``packed`` is :func:`pack` ``(model, solver)``. Returns ``(signals, final_state, n_done)``
    where ``signals`` has shape ``(n, 5)`` (filter_pct, surface, moment, angle, rate)
    if ``record`` else ``(n, 1)`` (angle only); rows after a failure (``n_done < n``) are NaN.
    The old order ``run_compiled(commands, packed, ...)`` works, with a deprecation warning.

    Parameters
    ----------
    packed:
        The packed model and solver (:func:`pack`).
    commands:
        The commands [%], one per model period.
    initial:
        The starting state.
    record:
        Record all five signals (else the angle only).
    out:
        Preallocated output ``(n, 5)`` or ``(n, 1)`` (filter_pct [%], surface [rad], moment
        [N m], angle [rad], rate [rad/s]); default: a new array.
    """
    kernel = _kernel_module()
    if type(packed) is not KernelParams:  # the checks cost microseconds: a batch calls this per run
        if _old_order(packed, commands, "run_compiled"):
            packed, commands = commands, packed  # type: ignore[assignment]
        if not isinstance(packed, KernelParams):
            raise ParameterError(f"packed must be pack(model, solver), got {type(packed).__name__}")
    cmd = np.ascontiguousarray(commands, dtype=np.float64)
    n = cmd.size
    if out is None:
        out = np.empty((n, 5 if record else 1))
    n_done, y, th, phi, v = kernel.run(
        cmd,
        packed,
        float(initial.filter_pct),
        float(initial.surface),
        float(initial.angle),
        float(initial.rate),
        out,
        record,
    )
    return out, AxisState(y, th, phi, v), int(n_done)
