"""Fixed-step explicit integrators, as small compiled helpers a model's compiled loop calls.

A sampled-data model (AQUA's axis model: the controller computes a moment once per period
``T`` and holds it) advances its continuous part over each period with a fixed step. The
continuous part these helpers integrate is a body turning under a held acceleration ``a``
with linear and quadratic damping::

    phi' = v
    v'   = a - lam v - q v |v|        (lam = C1 / I [1/s], q = C2 / I [1/rad], a = M / I [rad/s^2])

over ``substeps`` equal steps of length ``h``, by the classical Runge-Kutta method
(:data:`RK4`, 4th order) or forward Euler (:data:`EULER`, 1st order). With ``q = 0`` the
RK4 step of this linear system is evaluated in closed form (:func:`rk4_linear_gains`,
:func:`damped_linear_step`): the same four stages, collapsed into two gains, so the same
numbers (up to rounding) at half the cost.

Like :mod:`aquarom.integrate.dopri5`, the integrator is a set of helpers called from the
model's own compiled loop rather than a driver that receives the model as a function: numba
cannot cache a function that takes another compiled function as an argument, and a helper
of a few floating-point operations is inlined by LLVM into the caller::

    from aquarom.integrate import fixed_step as fs

    p1, p2 = fs.rk4_linear_gains(lam, h)       # once per run (q == 0, RK4)
    for n in range(steps):
        a = ...                                # the held acceleration of period n
        phi, v = fs.damped_step(phi, v, a, lam, q, h, fs.RK4, substeps, q == 0.0, p1, p2)

Every helper is compiled with the one numba policy (:func:`aquarom.integrate.numba_settings.kernel`:
on-disk cache, no fastmath). Numba's cache of a caller does not notice a change of these
helpers' source; after editing this module, clear the callers' ``__pycache__/*.nbi``.

Importing this module imports numba. :func:`method_code` (plain Python) turns a
:class:`~aquarom.integrate.FixedStep` ``method`` into the integer code the helpers take.
"""

from __future__ import annotations

from .numba_settings import kernel

__all__ = [
    "RK4",
    "EULER",
    "METHODS",
    "method_code",
    "rk4_linear_gains",
    "damped_linear_step",
    "damped_euler_step",
    "damped_rk4_step",
    "damped_step",
    "damped_steps",
]

#: Integer code of the classical 4th-order Runge-Kutta method.
RK4 = 0
#: Integer code of the forward Euler method.
EULER = 1
#: Method names, indexed by their code (``METHODS[RK4] == "rk4"``).
METHODS: tuple[str, ...] = ("rk4", "euler")


def method_code(method: str) -> int:
    """The integer code (:data:`RK4`, :data:`EULER`) of a method name (``"rk4"``, ``"euler"``)."""
    try:
        return METHODS.index(method)
    except ValueError:
        raise ValueError(f"unknown fixed-step method {method!r}; known: {', '.join(METHODS)}") from None


@kernel
def rk4_linear_gains(lam: float, h: float) -> tuple[float, float]:
    """Gains ``(p1, p2)`` [s, s^2] of one RK4 step of ``v' = a - lam v`` with ``a`` held.

    One classical RK4 step of length ``h`` of the linear system is exactly
    ``v+ = v + p1 (a - lam v)`` and ``phi+ = phi + h v + p2 (a - lam v)``, with ``z = lam h``,
    ``p1 = h (1 - z/2 + z^2/6 - z^3/24)`` and ``p2 = h^2 (1/2 - z/6 + z^2/24)``.

    Parameters
    ----------
    lam:
        Linear damping over inertia ``C1 / I`` [1/s].
    h:
        Step length [s].
    """
    z = lam * h
    p1 = h * (1.0 - z / 2.0 + z * z / 6.0 - z * z * z / 24.0)
    p2 = h * h * (0.5 - z / 6.0 + z * z / 24.0)
    return p1, p2


@kernel
def damped_linear_step(
    phi: float, v: float, a: float, lam: float, h: float, p1: float, p2: float
) -> tuple[float, float]:
    """One RK4 step of ``phi' = v, v' = a - lam v`` in closed form (gains from :func:`rk4_linear_gains`).

    Returns the new ``(phi, v)`` [rad, rad/s].

    Parameters
    ----------
    phi:
        Angle [rad].
    v:
        Angular rate [rad/s].
    a:
        Held angular acceleration, moment over inertia ``M / I`` [rad/s^2].
    lam:
        Linear damping over inertia ``C1 / I`` [1/s].
    h:
        Step length [s].
    p1, p2:
        The gains of :func:`rk4_linear_gains` for ``(lam, h)`` [s, s^2].
    """
    f = a - lam * v
    return phi + h * v + p2 * f, v + p1 * f


@kernel
def damped_euler_step(phi: float, v: float, a: float, lam: float, q: float, h: float) -> tuple[float, float]:
    """One forward-Euler step of ``phi' = v, v' = a - lam v - q v|v|``.

    Returns the new ``(phi, v)`` [rad, rad/s].

    Parameters
    ----------
    phi:
        Angle [rad].
    v:
        Angular rate [rad/s].
    a:
        Held angular acceleration, moment over inertia ``M / I`` [rad/s^2].
    lam:
        Linear damping over inertia ``C1 / I`` [1/s].
    q:
        Quadratic damping over inertia ``C2 / I`` [1/rad].
    h:
        Step length [s].
    """
    return phi + h * v, v + h * (a - lam * v - q * v * abs(v))


@kernel
def damped_rk4_step(phi: float, v: float, a: float, lam: float, q: float, h: float) -> tuple[float, float]:
    """One classical Runge-Kutta step of ``phi' = v, v' = a - lam v - q v|v|`` (``a`` held).

    Returns the new ``(phi, v)`` [rad, rad/s].

    Parameters
    ----------
    phi:
        Angle [rad].
    v:
        Angular rate [rad/s].
    a:
        Held angular acceleration, moment over inertia ``M / I`` [rad/s^2].
    lam:
        Linear damping over inertia ``C1 / I`` [1/s].
    q:
        Quadratic damping over inertia ``C2 / I`` [1/rad].
    h:
        Step length [s].
    """
    a1 = a - lam * v - q * v * abs(v)
    v2 = v + 0.5 * h * a1
    a2 = a - lam * v2 - q * v2 * abs(v2)
    v3 = v + 0.5 * h * a2
    a3 = a - lam * v3 - q * v3 * abs(v3)
    v4 = v + h * a3
    a4 = a - lam * v4 - q * v4 * abs(v4)
    return phi + h * (v + 2.0 * v2 + 2.0 * v3 + v4) / 6.0, v + h * (a1 + 2.0 * a2 + 2.0 * a3 + a4) / 6.0


@kernel
def damped_step(
    phi: float, v: float, a: float, lam: float, q: float, h: float, method: int, linear: bool, p1: float, p2: float
) -> tuple[float, float]:
    """One step of length ``h`` of ``phi' = v, v' = a - lam v - q v|v|`` with ``a`` held.

    ``method`` is :data:`RK4` or :data:`EULER`. ``linear`` (``q == 0`` and RK4) selects the
    closed-form RK4 step with the gains ``p1, p2`` of :func:`rk4_linear_gains` ``(lam, h)``
    (ignored otherwise). Returns the new ``(phi, v)`` [rad, rad/s].

    Parameters
    ----------
    phi:
        Angle [rad].
    v:
        Angular rate [rad/s].
    a:
        Held angular acceleration, moment over inertia ``M / I`` [rad/s^2].
    lam:
        Linear damping over inertia ``C1 / I`` [1/s].
    q:
        Quadratic damping over inertia ``C2 / I`` [1/rad].
    h:
        Step length [s].
    method:
        Method code [-]: :data:`RK4` or :data:`EULER` (:func:`method_code`).
    linear:
        Use the closed-form RK4 step (valid when ``q == 0`` and ``method == RK4``).
    p1, p2:
        The gains of :func:`rk4_linear_gains` for ``(lam, h)`` [s, s^2].
    """
    if linear:
        return damped_linear_step(phi, v, a, lam, h, p1, p2)
    if method == EULER:
        return damped_euler_step(phi, v, a, lam, q, h)
    return damped_rk4_step(phi, v, a, lam, q, h)


@kernel
def damped_steps(
    phi: float,
    v: float,
    a: float,
    lam: float,
    q: float,
    h: float,
    method: int,
    substeps: int,
    linear: bool,
    p1: float,
    p2: float,
) -> tuple[float, float]:
    """``substeps`` steps of :func:`damped_step` (one held ``a``, each of length ``h``).

    A caller's hot loop should call :func:`damped_step` directly when ``substeps == 1``:
    the loop here, even of one pass, costs about 10 % of AQUA's 25 ns per period.

    Parameters
    ----------
    phi:
        Angle [rad].
    v:
        Angular rate [rad/s].
    a:
        Held angular acceleration, moment over inertia ``M / I`` [rad/s^2].
    lam:
        Linear damping over inertia ``C1 / I`` [1/s].
    q:
        Quadratic damping over inertia ``C2 / I`` [1/rad].
    h:
        Length of each step [s].
    method:
        Method code [-]: :data:`RK4` or :data:`EULER` (:func:`method_code`).
    substeps:
        Number of steps [-].
    linear:
        Use the closed-form RK4 step (valid when ``q == 0`` and ``method == RK4``).
    p1, p2:
        The gains of :func:`rk4_linear_gains` for ``(lam, h)`` [s, s^2].
    """
    for _ in range(substeps):
        phi, v = damped_step(phi, v, a, lam, q, h, method, linear, p1, p2)
    return phi, v
