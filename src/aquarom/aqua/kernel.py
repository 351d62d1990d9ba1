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

from ..integrate.fixed_step import EULER, RK4, damped_linear_step, damped_step, damped_steps, rk4_linear_gains
from ..integrate.numba_settings import kernel

__all__ = [
    "dead_band",
    "restore_dead_band",
    "small_angle_moment",
    "small_angle_limited",
    "small_angle_period",
    "moment",
    "solve_limited",
    "period_constants",
    "run",
    "SENSITIVITY_PARAMS",
    "run_sensitivities",
    "sample_sensitivities",
]

#: The parameters :func:`run_sensitivities` differentiates by, in its column order: C1, K1, K2,
#: T_sat, M_off and the initial body rate.
SENSITIVITY_PARAMS: tuple[str, ...] = ("c1", "k1", "k2", "t_sat", "m_off", "rate0")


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
def period_constants(
    p: Any,
) -> tuple[float, float, float, float, float, float, float, float, float, float, float, float, bool]:
    """The packed model's per-period constants: the one unpacking :func:`run` and :func:`run_sensitivities` share.

    Returns ``(a, thmax, tsat, moff, T, inv_i, lam, k1, rho, q, w, bound, clip)``: the filter
    coefficient alpha [-], the surface angle per percent of command [rad/%], the torque limit [N m],
    the moment offset [N m], the period [s], the inverse inertia [1/(kg m^2)], the linear damping
    rate ``C1 / I`` [1/s], the static moment gain [N m/rad], the retraction gain [-], the transient
    gain ``K2 / T^2`` [N m/rad^2], the dead band [rad], the bound on the body state's angle [rad]
    and rate [rad/s], and whether the torque limit clips the moment (else ``feedback``).

    Parameters
    ----------
    p:
        The packed model (:class:`~aquarom.aqua.model.KernelParams`, SI).
    """
    T = p.period
    inv_i = 1.0 / p.inertia
    return (
        p.alpha,
        p.surface_angle_max / 100.0,
        p.t_sat,
        p.m_off,
        T,
        inv_i,
        p.c1 * inv_i,
        p.k1,
        p.retraction_gain,
        p.k2 / (T * T),
        p.dead_band,
        p.max_abs,
        p.saturation != 0,
    )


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
    a, thmax, tsat, moff, T, inv_i, lam, k1, rho, q, w, bound, clip = period_constants(p)
    c2i = p.c2 * inv_i
    small = p.form == 0 and p.transient == 0
    # the body integrator: substeps of h per period; RK4 of the linear body in closed form
    method = EULER if p.method == EULER else RK4
    substeps = p.substeps
    h = T / substeps
    linear = p.c2 == 0.0 and method == RK4
    P1, P2 = rk4_linear_gains(lam, h)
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


@kernel(contract=True)
def run_sensitivities(
    cmd: np.ndarray,
    p: Any,
    y: float,
    theta: float,
    phi: float,
    v: float,
    dtheta0: np.ndarray,
    out: np.ndarray,
    sens: np.ndarray,
    stride: int,
    colmap: np.ndarray,
    fac: np.ndarray,
    J: np.ndarray,
    row0: int,
    rows: int,
) -> int:
    """Simulate like :func:`run` (angle only) and integrate the forward sensitivities alongside.

    For the small-angle flipper (``form`` 0, ``transient`` 0) with linear damping (``c2 = 0``),
    the closed-form RK4 body step and one substep only (the caller checks). ``sens[i, k]`` is the
    derivative of the body angle ``out[i]`` [rad] by the parameter ``k`` of
    :data:`SENSITIVITY_PARAMS` [rad per SI unit]: each period's derivative of the active branch of
    the flipper update (unlimited, or the torque limit acting, clipping or by feedback) carried by
    the surface angle and the body state. At a switch (the limit starting or stopping to act, the
    retraction gain's sign test, the dead band's edge) the residuals are continuous but not smooth
    in the parameters; the sensitivity is then the one-sided derivative of the branch the run takes.
    Returns ``n_done`` as :func:`run` (``n_done < n``: the state left ``p.max_abs``), or -1 where a
    sensitivity became non-finite.

    With ``stride > 0`` (a log sampled every ``stride`` periods from the first) ``sens`` is not written:
    the sensitivities at the samples go straight into the Jacobian rows ``J[row0 + r]``, ``r < rows``,
    parameter ``k`` into column ``colmap[k]`` (none where -1) times ``fac[k]``.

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
    dtheta0:
        The derivative of the initial surface angle by each parameter, shape ``(6,)`` [rad per SI unit].
    out:
        Output, shape ``(n,)``: the body angle [rad] at the start of each period.
    sens:
        Output, shape ``(n, 6)``: the sensitivities [rad per SI unit] (``stride = 0``; else unused).
    stride:
        The samples are every ``stride`` periods (> 0: write ``J``), or 0 (write ``sens``) [-].
    colmap:
        The Jacobian column of each parameter, or -1, shape ``(6,)`` [-].
    fac:
        The factor from each sensitivity to its Jacobian column, shape ``(6,)`` [Jacobian unit / (rad per SI unit)].
    J:
        The Jacobian written with ``stride > 0`` [deg per unknown].
    row0:
        The log's first row in ``J`` [-].
    rows:
        The log's number of samples (rows of ``J``) [-].
    """
    n = cmd.shape[0]
    a, thmax, tsat, moff, T, inv_i, lam, k1, rho, q, w, bound, clip = period_constants(p)
    h = T
    p1, p2 = rk4_linear_gains(lam, h)
    z = lam * h
    dp1 = h * h * (-0.5 + z / 3.0 - z * z / 8.0) * inv_i  # d p1 / d C1
    dp2 = h * h * h * (-1.0 / 6.0 + z / 12.0) * inv_i  # d p2 / d C1
    inv_t2 = 1.0 / (T * T)
    # the surface angle moves with K1, K2, T_sat only (the flipper does not see the body)
    s1, s2, s3 = dtheta0[1], dtheta0[2], dtheta0[3]
    # body angle and rate by C1, K1, K2, T_sat, M_off, rate0
    a0 = a1 = a2 = a3 = a4 = a5 = 0.0
    b0 = b1 = b2 = b3 = b4 = 0.0
    b5 = 1.0
    for i in range(n):
        y = a * (cmd[i] - y) + y
        thc = y * thmax
        ec = dead_band(thc, w)
        ep = dead_band(theta, w)
        live = not (w > 0.0 and abs(theta) <= w)  # d ep / d theta = 1 outside the dead band
        e1 = s1 if live else 0.0
        e2 = s2 if live else 0.0
        e3 = s3 if live else 0.0
        d = ec - ep
        g = rho if ep * d < 0.0 else 1.0
        m = k1 * ec + g * q * d * abs(d)
        if abs(m) <= tsat:
            # m = K1 ec + g (K2 / T^2) d|d| with d = ec - ep(theta_prev); the surface follows the command
            c = -2.0 * g * q * abs(d)
            m1 = c * e1 + ec
            m2 = c * e2 + g * d * abs(d) * inv_t2
            m3 = c * e3
            theta = thc
            s1 = s2 = s3 = 0.0
        else:
            sgn_t = 1.0 if m > 0.0 else -1.0
            target = sgn_t * tsat
            m1 = m2 = 0.0
            m3 = sgn_t
            if clip:
                theta = thc
                s1 = s2 = s3 = 0.0
            else:
                e = small_angle_limited(ep, target, k1, q, rho)
                # F = K1 e + g' (K2 / T^2) x|x| - target = 0 with x = e - ep: d e = -(dF / dp) / (dF / de)
                R = target - k1 * ep
                g2 = rho if ep * (1.0 if R >= 0.0 else -1.0) < 0.0 else 1.0
                xx = e - ep
                fe = k1 + 2.0 * g2 * q * abs(xx)
                fep = -2.0 * g2 * q * abs(xx)
                if e != 0.0:
                    s1 = -(fep * e1 + e) / fe
                    s2 = -(fep * e2 + g2 * xx * abs(xx) * inv_t2) / fe
                    s3 = -(fep * e3 - sgn_t) / fe
                else:
                    s1 = s2 = s3 = 0.0
                theta = restore_dead_band(e, thc, w)
            m = target
        out[i] = phi
        if stride > 0:
            if i % stride == 0 and i // stride < rows:
                rr = row0 + i // stride
                if colmap[0] >= 0:
                    J[rr, colmap[0]] = a0 * fac[0]
                if colmap[1] >= 0:
                    J[rr, colmap[1]] = a1 * fac[1]
                if colmap[2] >= 0:
                    J[rr, colmap[2]] = a2 * fac[2]
                if colmap[3] >= 0:
                    J[rr, colmap[3]] = a3 * fac[3]
                if colmap[4] >= 0:
                    J[rr, colmap[4]] = a4 * fac[4]
                if colmap[5] >= 0:
                    J[rr, colmap[5]] = a5 * fac[5]
        else:
            sens[i, 0] = a0
            sens[i, 1] = a1
            sens[i, 2] = a2
            sens[i, 3] = a3
            sens[i, 4] = a4
            sens[i, 5] = a5
        if not math.isfinite(a0 + a1 + a2 + a3 + a4 + a5):
            return -1
        mt = (m + moff) * inv_i
        u = mt - lam * v
        # phi+ = phi + h v + p2 u, v+ = v + p1 u, u = M / I - lam v (p1, p2 depend on lam = C1 / I)
        du = -v * inv_i - lam * b0
        a0 += h * b0 + dp2 * u + p2 * du
        b0 += dp1 * u + p1 * du
        du = m1 * inv_i - lam * b1
        a1 += h * b1 + p2 * du
        b1 += p1 * du
        du = m2 * inv_i - lam * b2
        a2 += h * b2 + p2 * du
        b2 += p1 * du
        du = m3 * inv_i - lam * b3
        a3 += h * b3 + p2 * du
        b3 += p1 * du
        du = inv_i - lam * b4
        a4 += h * b4 + p2 * du
        b4 += p1 * du
        du = -lam * b5
        a5 += h * b5 + p2 * du
        b5 += p1 * du
        phi, v = damped_linear_step(phi, v, mt, lam, h, p1, p2)
        if not (abs(v) < bound and abs(phi) < bound):
            return i + 1
    return n


@kernel
def sample_sensitivities(
    sens: np.ndarray,
    idx: np.ndarray,
    w: np.ndarray,
    stride: int,
    cols: np.ndarray,
    fac: np.ndarray,
    J: np.ndarray,
    row0: int,
    col_rate: int,
) -> bool:
    """Write the sensitivities at a log's sample times into Jacobian rows; whether all are finite.

    Parameters
    ----------
    sens:
        The sensitivities of :func:`run_sensitivities`, shape ``(n, 6)`` [rad per SI unit].
    idx:
        The left model-grid index of each sample [-].
    w:
        The interpolation weight of ``idx + 1`` [-].
    stride:
        > 0: the samples are every ``stride`` grid points (``idx``, ``w`` unused) [-].
    cols:
        For each free parameter (Jacobian column ``k``), its column in ``sens`` [-].
    fac:
        For each free parameter, the factor from ``sens`` to the Jacobian [deg per scaled unit / (rad per SI unit)].
    J:
        The Jacobian, rows ``row0 .. row0 + len(idx)`` written [deg per unknown].
    row0:
        The log's first row [-].
    col_rate:
        The Jacobian column of the log's initial rate (the last column of ``sens``, times 180/pi), or -1 [-].
    """
    m = idx.shape[0]
    nc = cols.shape[0]
    deg = 180.0 / math.pi
    ok = True
    for r in range(m):
        if stride > 0:
            i0 = r * stride
            for k in range(nc):
                J[row0 + r, k] = sens[i0, cols[k]] * fac[k]
            if col_rate >= 0:
                J[row0 + r, col_rate] = sens[i0, 5] * deg
        else:
            i0 = idx[r]
            ww = w[r]
            for k in range(nc):
                c = cols[k]
                J[row0 + r, k] = ((1.0 - ww) * sens[i0, c] + ww * sens[i0 + 1, c]) * fac[k]
            if col_rate >= 0:
                J[row0 + r, col_rate] = ((1.0 - ww) * sens[i0, 5] + ww * sens[i0 + 1, 5]) * deg
        for k in range(nc):
            if not math.isfinite(J[row0 + r, k]):
                ok = False
    return ok
