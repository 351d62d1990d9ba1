"""The compiled AQUA axis kernel: many controller periods in one Numba loop.

It mirrors the plain-Python reference of :mod:`aquarom.aqua.model` line by line and
reads the model by name from the :class:`~aquarom.aqua.model.KernelParams` that
:func:`~aquarom.aqua.model.pack` lays out (``p.k1``, ``p.t_sat``, ...). The body is
advanced over each period by the fixed-step helpers of :mod:`aquarom.integrate.fixed_step`.
Every function is compiled with the one numba policy (:func:`~aquarom.integrate.numba_settings.kernel`:
cached on disk, no fastmath, so a NaN or an overflow is seen and reported).

Use :func:`aquarom.aqua.model.run_compiled`; importing this module imports numba.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..integrate.fixed_step import EULER, RK4, damped_step, damped_steps, rk4_linear_gains
from ..integrate.numba_settings import kernel

__all__ = [
    "dead_band",
    "restore_dead_band",
    "small_angle_moment",
    "small_angle_limited",
    "small_angle_period",
    "moment",
    "solve_limited",
    "run",
]


@kernel
def dead_band(x: float, w: float) -> float:
    """The effective angle [rad] of a surface angle ``x`` [rad] with the dead band ``w`` [rad] removed."""
    if x > w:
        return x - w
    if x < -w:
        return x + w
    return 0.0


@kernel
def restore_dead_band(e: float, thc: float, w: float) -> float:
    """The surface angle [rad] of an effective angle ``e`` [rad] (dead band ``w`` [rad]; ``thc`` [rad] the command, used when ``e = 0``)."""
    if e > 0.0:
        return e + w
    if e < 0.0:
        return e - w
    return min(max(thc, -w), w)


@kernel
def small_angle_moment(ec: float, ep: float, k1: float, q: float, rho: float) -> float:
    """Moment [N m] of the small-angle signed form: ``K1 e_c + g q d|d|``, ``d = e_c - e_p``.

    Parameters
    ----------
    ec: effective commanded angle [rad].
    ep: effective previous angle [rad].
    k1: static moment gain [N m/rad].
    q: transient gain ``K2 / T^2`` [N m/rad^2].
    rho: retraction gain [-] (applies when the surface moves back towards zero).
    """
    d = ec - ep
    g = rho if ep * d < 0.0 else 1.0
    return k1 * ec + g * q * d * abs(d)


@kernel
def small_angle_limited(ep: float, target: float, k1: float, q: float, rho: float) -> float:
    """Effective angle [rad] where the small-angle moment equals ``target`` [N m] (closed form).

    Solves ``K1 (e_p + x) + g q x|x| = target`` for the step ``x``; the arguments as in
    :func:`small_angle_moment` (``ep`` [rad], ``k1`` [N m/rad], ``q`` [N m/rad^2], ``rho`` [-]).
    """
    R = target - k1 * ep
    sgn = 1.0 if R >= 0.0 else -1.0
    g = rho if ep * sgn < 0.0 else 1.0
    x = 2.0 * abs(R) / (k1 + math.sqrt(k1 * k1 + 4.0 * g * q * abs(R)))
    return ep + sgn * x


@kernel
def small_angle_period(
    y: float,
    theta: float,
    u: float,
    a: float,
    thmax: float,
    w: float,
    k1: float,
    q: float,
    rho: float,
    tsat: float,
    clip: bool,
) -> tuple[float, float, float, bool]:
    """One controller period of the filter and the small-angle flipper with its torque limit.

    The one implementation of the period's flipper update, shared by :func:`run` and the
    environments' batch step (:func:`aquarom.envs.aqua.step_batch`). Returns
    ``(y, theta, moment, limited)``: the new filter state [%], surface angle [rad], the moment
    [N m] and whether the torque limit acted.

    Parameters
    ----------
    y: filtered command [%].
    theta: previous surface angle [rad].
    u: command [%].
    a: filter coefficient alpha [-].
    thmax: surface angle per percent of command [rad/%].
    w: dead band [rad].
    k1: static moment gain [N m/rad].
    q: transient gain ``K2 / T^2`` [N m/rad^2].
    rho: retraction gain [-].
    tsat: torque limit [N m].
    clip: the limit clips the moment (else the surface angle follows the limit, ``feedback``).
    """
    y = a * (u - y) + y
    thc = y * thmax
    ec = dead_band(thc, w)
    ep = dead_band(theta, w)
    m = small_angle_moment(ec, ep, k1, q, rho)
    if abs(m) <= tsat:
        return y, thc, m, False
    target = tsat if m > 0.0 else -tsat
    if clip:
        return y, thc, target, True
    e = small_angle_limited(ep, target, k1, q, rho)
    return y, restore_dead_band(e, thc, w), target, True


@kernel
def moment(theta: float, theta_prev: float, p: Any) -> float:
    """Flipper moment [N m] for effective angles ``theta``, ``theta_prev`` [rad] (eq. 10 or 8, no limit)."""
    d = theta - theta_prev
    rate = d / p.period
    g = p.retraction_gain if theta_prev * d < 0.0 else 1.0
    if p.transient == 1:
        trans = rate * rate
    else:
        trans = rate * abs(rate)
    if p.form == 0:
        return p.k1 * theta + g * p.k2 * trans
    s = math.sin(theta)
    c = math.cos(theta)
    return p.k1 * ((1.0 - p.thrust_fraction) * s * c + p.thrust_fraction * s) + g * p.k2 * trans * c


@kernel
def solve_limited(theta_prev: float, target: float, p: Any) -> float:
    """Effective surface angle [rad] where the (monotone) moment equals ``target`` = +-T_sat.

    Parameters
    ----------
    theta_prev:
        The surface angle of the previous period [rad].
    target:
        The moment to reach [N m], +-T_sat.
    p:
        The packed model (:class:`~aquarom.aqua.model.KernelParams`, SI).
    """
    T = p.period
    k1 = p.k1
    if p.form == 0:
        R = target - k1 * theta_prev
        sgn = 1.0 if R >= 0.0 else -1.0
        g = p.retraction_gain if theta_prev * sgn < 0.0 else 1.0
        q = g * p.k2 / (T * T)
        x = 2.0 * abs(R) / (k1 + math.sqrt(k1 * k1 + 4.0 * q * abs(R)))
        return theta_prev + sgn * x
    # full form: bracket, then bisection (the moment is monotone in the new angle)
    lo = 0.0
    hi = 0.0
    if moment(theta_prev, theta_prev, p) - target <= 0.0:
        st = 1e-6
        hi = st
        while moment(theta_prev + hi, theta_prev, p) - target < 0.0:
            st *= 2.0
            hi = st
    else:
        st = 1e-6
        lo = -st
        while moment(theta_prev + lo, theta_prev, p) - target > 0.0:
            st *= 2.0
            lo = -st
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid == lo or mid == hi:
            break
        if moment(theta_prev + mid, theta_prev, p) - target < 0.0:
            lo = mid
        else:
            hi = mid
    return theta_prev + 0.5 * (lo + hi)


@kernel
def run(
    cmd: np.ndarray,
    p: Any,
    y: float,
    theta: float,
    phi: float,
    v: float,
    out: np.ndarray,
    record: bool,
) -> tuple[int, float, float, float, float]:
    """Simulate the commands ``cmd`` [%] from the state ``(y, theta, phi, v)``.

    ``out`` has shape ``(n, 5)`` (filter_pct, surface, moment, angle, rate) if ``record``
    else ``(n, 1)`` (angle only). Returns ``(n_done, y, theta, phi, v)``: ``n_done < n``
    when the body state left ``|phi|, |v| < p.max_abs`` or became non-finite during step
    ``n_done - 1`` (the rows after it are set to NaN).

    Parameters
    ----------
    cmd:
        The commands [%], one per period.
    p:
        The packed model (:class:`~aquarom.aqua.model.KernelParams`, SI).
    y:
        The filtered command [%].
    theta:
        The surface angle [rad].
    phi:
        The body angle [rad].
    v:
        The body rate [rad/s].
    out:
        Output: filter_pct [%], surface [rad], moment [N m], angle [rad], rate [rad/s] (or the
        angle [rad] alone).
    record:
        Fill all five columns of ``out``.
    """
    n = cmd.shape[0]
    a = p.alpha
    thmax = p.surface_angle_max / 100.0
    tsat = p.t_sat
    moff = p.m_off
    T = p.period
    inv_i = 1.0 / p.inertia
    lam = p.c1 * inv_i
    c2i = p.c2 * inv_i
    k1 = p.k1
    rho = p.retraction_gain
    small = p.form == 0 and p.transient == 0
    q = p.k2 / (T * T)
    w = p.dead_band
    bound = p.max_abs
    # the body integrator: substeps of h per period; RK4 of the linear body in closed form
    method = EULER if p.method == EULER else RK4
    substeps = p.substeps
    h = T / substeps
    linear = p.c2 == 0.0 and method == RK4
    P1, P2 = rk4_linear_gains(lam, h)
    clip = p.saturation != 0
    for i in range(n):
        if small:
            y, theta, m, _ = small_angle_period(y, theta, cmd[i], a, thmax, w, k1, q, rho, tsat, clip)
        else:
            y = a * (cmd[i] - y) + y
            thc = y * thmax
            ec = dead_band(thc, w)
            ep = dead_band(theta, w)
            m = moment(ec, ep, p)
            if abs(m) <= tsat:
                theta = thc
            else:
                target = tsat if m > 0.0 else -tsat
                theta = thc if clip else restore_dead_band(solve_limited(ep, target, p), thc, w)
                m = target
        if record:
            out[i, 0] = y
            out[i, 1] = theta
            out[i, 2] = m
            out[i, 3] = phi
            out[i, 4] = v
        else:
            out[i, 0] = phi
        mt = (m + moff) * inv_i
        if substeps == 1:
            phi, v = damped_step(phi, v, mt, lam, c2i, h, method, linear, P1, P2)
        else:
            phi, v = damped_steps(phi, v, mt, lam, c2i, h, method, substeps, linear, P1, P2)
        if not (abs(v) < bound and abs(phi) < bound):
            for j in range(i + 1, n):
                for k in range(out.shape[1]):
                    out[j, k] = np.nan
            return i + 1, y, theta, phi, v
    return n, y, theta, phi, v
