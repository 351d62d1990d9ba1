"""Penetration of a foot into the seabed: the mass-spring-damper-friction model
(M.S.D.F., the paper's eq. 8 and Fig. 4) under a sinusoidal leg load (Table 1).

Model (state x = (u, udot): penetration depth [m] and its rate [m/s], u > 0 into
the soil)::

    m u'' + c u' + k u + F_f = F(t),     F(t) = W + F_e sin(omega t + phi)

with the friction term F_f chosen by ``friction``:

* ``"applied"`` (Fig. 4 as drawn): F_f = mu F(t) -- the block diagram feeds the
  friction gain with the applied force, so the net drive is (1 - mu) F(t); this
  makes the model linear.
* ``"coulomb"`` (eq. 8 read literally): F_f = mu N sign(u') with a given normal
  force N (``normal_force``), smoothed over ``velocity_threshold`` (the friction
  law of :mod:`aquarom.quadruped.soil` in one dimension).
* ``"none"``.

The soil mass m is the firm-mud mass in the penetration volume V_P = 2R x 2R x R
(paper section 3.1): :func:`penetration_volume`, :func:`soil_mass`.

Solvers (keyword ``solver``): ``"expm"`` -- exact, the linear model augmented
with the forcing's oscillator and propagated by the matrix exponential (any
stiffness, for ``friction`` in {"applied", "none"}; ``info["backend"] == "compiled"``);
a :class:`~aquarom.integrate.ScipyIVP` with method Radau, BDF or LSODA, or their
short names ``"radau"``, ``"bdf"``, ``"lsoda"`` -- :func:`scipy.integrate.solve_ivp`
(implicit; the firm-mud model is extremely stiff: m/c = 1.6e-8 s against c/k = 1.9e7 s;
``info["backend"] == "reference"``).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..contract import check_array, check_horizon, check_number, deprecated
from ..errors import ParameterError, PhysicalLimitWarning
from ..integrate.options import ScipyIVP
from ..params import Params, PresetRegistry, param
from ..results import Reason, SimResult
from .soil import FIRM_MUD, TIP_AREA, TIP_RADIUS, SoilParams

__all__ = [
    "PenetrationParams",
    "SinusoidalLoad",
    "PENETRATION_PRESETS",
    "PAPER_PENETRATION",
    "PAPER_LOAD",
    "penetration_volume",
    "soil_mass",
    "penetration_rhs",
    "simulate_penetration",
    "steady_velocity_amplitude",
    "table1_metrics",
    "Table1Metrics",
]


def penetration_volume(radius: float = TIP_RADIUS) -> float:
    """V_P = 2R x 2R x R = 4 R^3 [m^3] (paper section 3).

    Parameters
    ----------
    radius:
        Radius R of the spherical leg tip [m].
    """
    radius = check_number("radius", radius, "m", gt=0)
    return 4.0 * radius**3


def soil_mass(density: float, radius: float = TIP_RADIUS) -> float:
    """Soil mass in the penetration volume, rho V_P [kg].

    Parameters
    ----------
    density:
        Bulk density rho of the soil [kg/m^3].
    radius:
        Radius R of the spherical leg tip [m].
    """
    density = check_number("density", density, "kg/m^3", gt=0)
    return density * penetration_volume(radius)


@dataclass(frozen=True)
class SinusoidalLoad(Params):
    """F(t) = bias + amplitude sin(frequency t + phase) [N]."""

    bias: float = param(47.175, unit="N", doc="steady load (the paper: robot weight / 4, W_leg)")
    amplitude: float = param(1.0, unit="N", doc="disturbance amplitude F_e")
    frequency: float = param(4.0, unit="rad/s", gt=0, doc="disturbance angular frequency (paper section 3.2: 4 rad/s)")
    phase: float = param(0.0, unit="rad", doc="phase")

    def __call__(self, t: ArrayLike) -> np.ndarray:
        """F(t) [N] at times ``t`` [s]."""
        return self.bias + self.amplitude * np.sin(self.frequency * np.asarray(t, dtype=float) + self.phase)


@dataclass(frozen=True)
class PenetrationParams(Params):
    """Parameters of the M.S.D.F. penetration model (eq. 8)."""

    mass: float = param(soil_mass(1580.0), unit="kg", gt=0, doc="soil mass m moved by the foot (rho V_P)")
    stiffness: float = param(0.62, unit="N/m", ge=0, doc="contact stiffness k")
    damping: float = param(1.166e7, unit="N s/m", ge=0, doc="contact damping c")
    mu: float = param(0.62, unit="-", ge=0, doc="friction coefficient (the paper uses the dynamic one, mu_d)")
    friction: str = param("applied", choices=("applied", "coulomb", "none"), doc="friction term (see module doc)")
    normal_force: float = param(47.175, unit="N", ge=0, doc="normal force N of the 'coulomb' friction term")
    velocity_threshold: float = param(1e-3, unit="m/s", gt=0, doc="smoothing velocity of the 'coulomb' term")
    bearing_limit: float = param(
        TIP_AREA * FIRM_MUD.bearing_pressure,
        unit="N",
        gt=0,
        doc="F_limit = A_tip P_c (eq. 7): an applied load above it warns (the soil deforms irrecoverably)",
    )
    soil_name: str = field(default="firm_mud")

    @classmethod
    def from_soil(cls, soil: SoilParams, *, radius: float = TIP_RADIUS, **kw: Any) -> PenetrationParams:
        """The model for a :class:`SoilParams` (m = rho V_P, k, c, mu = mu_kinetic).

        Parameters
        ----------
        soil:
            The soil.
        radius:
            Radius R of the spherical leg tip [m].
        kw:
            Other fields of the model.
        """
        return cls(
            mass=soil_mass(soil.density, radius),
            stiffness=soil.stiffness,
            damping=soil.damping,
            mu=soil.mu_kinetic,
            velocity_threshold=soil.velocity_threshold,
            **{"bearing_limit": soil.bearing_limit(), "soil_name": soil.name, **kw},
        )


PENETRATION_PRESETS: PresetRegistry[PenetrationParams] = PresetRegistry("penetration model")
PAPER_PENETRATION = PENETRATION_PRESETS.register(
    "paper",
    PenetrationParams.from_soil(FIRM_MUD),
    source="Pérez Bayas et al., section 3.1-3.2 and Fig. 4: firm mud, m = rho V_P, k = 0.62 N/m, c = 1.166e7 N s/m, "
    "mu_d = 0.62 applied to F(t)",
    description="the paper's M.S.D.F. model as drawn in Fig. 4 (exact V_P = 4R^3, the paper rounds it to 1.2e-4 m^3)",
)
PAPER_LOAD = SinusoidalLoad()


def penetration_rhs(t: float, x: np.ndarray, force: float, p: PenetrationParams) -> np.ndarray:
    """Vector field dx/dt for state x = (u, udot) and applied force ``force`` = F(t) [N]."""
    u, v = x[0], x[1]
    if p.friction == "applied":
        ff = p.mu * force
    elif p.friction == "coulomb":
        ff = p.mu * p.normal_force * _smooth_sign(v, p.velocity_threshold)
    else:
        ff = 0.0
    a = (force - p.damping * v - p.stiffness * u - ff) / p.mass
    return np.array([v, a])


def _smooth_sign(v: float, vth: float) -> float:
    if abs(v) >= vth:
        return math.copysign(1.0, v)
    return v / vth


def _expm_solution(p: PenetrationParams, load: SinusoidalLoad, t: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """Exact states at times t for the linear model (friction 'applied' or 'none')."""
    from scipy.linalg import expm

    g = (1.0 - p.mu) if p.friction == "applied" else 1.0
    w = load.frequency
    m, c, k = p.mass, p.damping, p.stiffness
    # z = (u, v, s, co, 1) with s = sin(w t + phi), co = cos(w t + phi)
    A = np.zeros((5, 5))
    A[0, 1] = 1.0
    A[1, 0] = -k / m
    A[1, 1] = -c / m
    A[1, 2] = g * load.amplitude / m
    A[1, 4] = g * load.bias / m
    A[2, 3] = w
    A[3, 2] = -w
    z0 = np.array([x0[0], x0[1], math.sin(load.phase + w * t[0]), math.cos(load.phase + w * t[0]), 1.0])
    out = np.empty((t.size, 2))
    out[0] = x0
    # propagate step by step (exact; expm of each distinct step computed once)
    z = z0
    cache: dict[float, np.ndarray] = {}
    for i in range(1, t.size):
        h = float(t[i] - t[i - 1])
        key = round(h, 15)
        if key not in cache:
            cache[key] = expm(A * h)
        z = cache[key] @ z
        out[i] = z[:2]
    return out


_SCIPY_NAMES = {"radau": "Radau", "bdf": "BDF", "lsoda": "LSODA"}
#: the tolerances a short solver name (``"radau"``, ``"bdf"``, ``"lsoda"``) stands for: the
#: firm-mud model's states are ~1e-6 m and ~1e-6 m/s, far below ScipyIVP's generic defaults
_STIFF_RTOL, _STIFF_ATOL = 1e-10, 1e-18


def _penetration_solver(solver: str | ScipyIVP, rtol: float | None, atol: float | None) -> str | ScipyIVP:
    if rtol is not None or atol is not None:
        deprecated(
            "simulate_penetration(..., rtol=, atol=)", "solver=ScipyIVP(method=..., rtol=..., atol=...)", stacklevel=5
        )
    if isinstance(solver, ScipyIVP):
        if rtol is not None or atol is not None:
            raise ParameterError("give the tolerances in the ScipyIVP object, not also as rtol=/atol=")
        if solver.method not in _SCIPY_NAMES.values():
            raise ParameterError(
                f"solver = ScipyIVP(method={solver.method!r}) is not valid here: the model is stiff, use one of "
                f"{', '.join(_SCIPY_NAMES.values())}"
            )
        return solver
    if solver == "expm":
        return solver
    if isinstance(solver, str) and solver.lower() in _SCIPY_NAMES:
        return ScipyIVP(
            method=_SCIPY_NAMES[solver.lower()],
            rtol=_STIFF_RTOL if rtol is None else rtol,
            atol=_STIFF_ATOL if atol is None else atol,
        )
    raise ParameterError(
        f"solver = {solver!r} must be 'expm', one of {', '.join(_SCIPY_NAMES)}, or a ScipyIVP(method=...)"
    )


def simulate_penetration(
    params: PenetrationParams = PAPER_PENETRATION,
    load: SinusoidalLoad | Callable[[Any], Any] = PAPER_LOAD,
    *,
    duration: float | None = None,
    dt: float = 1e-3,
    x0: tuple[float, float] = (0.0, 0.0),
    solver: str | ScipyIVP = "expm",
    t_end: float | None = None,
    rtol: float | None = None,
    atol: float | None = None,
) -> SimResult:
    """Simulate the penetration model from state ``x0`` over ``duration`` [s] (default 3 s), output every ``dt`` [s].

    ``load`` is a :class:`SinusoidalLoad` or any callable F(t) [N] (then a
    ``solve_ivp`` solver is required). ``solver``: ``"expm"`` (exact, the linear
    model only), a :class:`~aquarom.integrate.ScipyIVP` (Radau, BDF or LSODA), or
    ``"radau"``, ``"bdf"``, ``"lsoda"`` (those with rtol 1e-10, atol 1e-18). Returns a
    :class:`SimResult` with states ``u`` [m], ``v`` [m/s] and outputs ``force``
    (F(t)), ``friction`` and ``net_force`` [N]; ``info["bearing_limit_ratio_max"]`` is the peak load
    over ``params.bearing_limit`` (F_limit, eq. 7), and a peak above it warns
    (:class:`~aquarom.errors.PhysicalLimitWarning`: the paper's own load, 48.2 N on firm mud's
    26.2 N, does). A solver failure gives
    ``status="failed"`` with :attr:`~aquarom.results.Reason.SOLVER_ERROR`.
    The old keywords ``t_end=``, ``rtol=``, ``atol=`` still work (deprecated): ``t_end`` [s] is
    ``duration``; ``rtol`` [-] and ``atol`` [m, m/s] are those of the solve_ivp solver.
    """
    if t_end is not None:
        deprecated("simulate_penetration(..., t_end=)", "duration=", stacklevel=4)
        if duration is not None:
            raise ParameterError("give duration or t_end (deprecated), not both")
        if not t_end > 0:
            raise ParameterError(f"t_end = {t_end!r} s must be > 0")
        duration = t_end
    _, duration = check_horizon(duration=duration, default=("duration", 3.0))
    dt = check_number("dt", dt, "s", gt=0, le=duration)
    x0a = check_array("x0", x0, "m, m/s").reshape(-1)
    if x0a.size != 2:
        raise ParameterError(f"x0 = {x0!r} is not valid: must be (u [m], udot [m/s])")
    method = _penetration_solver(solver, rtol, atol)
    n = int(round(duration / dt))
    t = np.linspace(0.0, n * dt, n + 1)
    names, units = ("u", "v"), ("m", "m/s")
    info: dict[str, Any] = {
        "model": "quadruped.penetration",
        "equation": "M.S.D.F., eq. 8 and Fig. 4",
        "solver": method if isinstance(method, str) else method.describe_solver(),
        "backend": "compiled" if method == "expm" else "reference",
        "dt": dt,
        "duration": duration,
        "load": load.to_dict() if isinstance(load, SinusoidalLoad) else repr(load),
    }
    if isinstance(method, str):
        if params.friction == "coulomb":
            raise ParameterError(
                "solver 'expm' is exact only for the linear model: friction must be 'applied' or 'none'"
            )
        if not isinstance(load, SinusoidalLoad):
            raise ParameterError("solver 'expm' needs a SinusoidalLoad; use 'radau' for a general load function")
        states = _expm_solution(params, load, t, x0a)
    else:
        from scipy.integrate import solve_ivp

        def f(tt: float, x: np.ndarray) -> np.ndarray:
            return penetration_rhs(tt, x, float(load(tt)), params)

        def jac(tt: float, x: np.ndarray) -> np.ndarray:
            dfv = 0.0
            if params.friction == "coulomb" and abs(x[1]) < params.velocity_threshold:
                dfv = params.mu * params.normal_force / params.velocity_threshold
            return np.array([[0.0, 1.0], [-params.stiffness / params.mass, -(params.damping + dfv) / params.mass]])

        kw: dict[str, Any] = method.ivp_kwargs()
        if method.method != "LSODA":
            kw["jac"] = jac
        try:
            sol = solve_ivp(f, (0.0, t[-1]), x0a, t_eval=t, **kw)
        except Exception as exc:  # pragma: no cover - defensive
            return SimResult.failed(
                f"{method.method} raised {exc!r}",
                state_names=names,
                state_units=units,
                params=params,
                info=info,
                reason=Reason.SOLVER_ERROR,
            )
        if not sol.success or sol.y.shape[1] != t.size:
            return SimResult.failed(
                f"{method.method} failed: {sol.message}",
                state_names=names,
                state_units=units,
                t=sol.t,
                states=sol.y.T,
                params=params,
                info=info,
                reason=Reason.SOLVER_ERROR,
            )
        states = sol.y.T
        info["nfev"] = int(sol.nfev)
    F = np.asarray(load(t), dtype=float)
    _warn_bearing(F, params, info)
    if params.friction == "applied":
        ff = params.mu * F
    elif params.friction == "coulomb":
        ff = params.mu * params.normal_force * np.clip(states[:, 1] / params.velocity_threshold, -1, 1)
    else:
        ff = np.zeros_like(F)
    return SimResult(
        t=t,
        states=states,
        state_names=names,
        state_units=units,
        params=params,
        outputs={"force": F, "friction": ff, "net_force": F - ff},
        output_units={"force": "N", "friction": "N", "net_force": "N"},
        info=info,
    )


def _warn_bearing(force: np.ndarray, params: PenetrationParams, info: dict[str, Any]) -> None:
    """``info["bearing_limit_ratio_max"]`` (peak load / F_limit); a :class:`PhysicalLimitWarning` above 1."""
    peak = float(np.max(force)) if force.size else math.nan
    ratio = peak / params.bearing_limit
    info["bearing_limit_n"] = params.bearing_limit
    info["bearing_limit_ratio_max"] = ratio
    if ratio > 1:
        warnings.warn(
            f"the applied foot load peaks at {peak:.4g} N, above the bearing limit F_limit = "
            f"{params.bearing_limit:.4g} N of soil {params.soil_name!r} ({ratio:.2f} x): the soil deforms "
            "irrecoverably and the foot sinks further than the elastic M.S.D.F. model says",
            PhysicalLimitWarning,
            stacklevel=3,
        )


def steady_velocity_amplitude(params: PenetrationParams, load: SinusoidalLoad) -> float:
    """Amplitude of the sinusoidal part of udot in steady state [m/s] (linear model):
    g F_e omega / |k - m omega^2 + i c omega|, g = 1 - mu ('applied') or 1."""
    g = (1.0 - params.mu) if params.friction == "applied" else 1.0
    if params.friction == "coulomb":
        raise ParameterError(
            "the steady amplitude is closed-form only for the linear model (friction 'applied' or 'none')"
        )
    w = load.frequency
    z = complex(params.stiffness - params.mass * w * w, params.damping * w)
    return abs(g * load.amplitude * w / z)


@dataclass(frozen=True)
class Table1Metrics:
    """The paper's Table 1 quantities computed from a run.

    Attributes
    ----------
    v_range: Vmax - Vmin over the window [m/s].
    t_between: median time from a velocity maximum to the next minimum [s] (NaN if none).
    depth_paper_method: v_range x ``dt_published`` (how the paper's 9.78e-8 m follows from its Table 1) [m].
    depth_integral: u(t1) - u(t0), the integral of the velocity over the window [m].
    depth_oscillation: peak-to-peak of the oscillating part of u (drift removed) [m].
    mean_velocity: mean of udot over the window (the drift from the steady load) [m/s].
    window: (t0, t1) [s].
    """

    v_range: float
    t_between: float
    depth_paper_method: float
    depth_integral: float
    depth_oscillation: float
    mean_velocity: float
    window: tuple[float, float]

    def to_dict(self) -> dict[str, Any]:
        """Every quantity by name (SI)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def table1_metrics(result: SimResult, *, t0: float | None = None, dt_published: float = 1.5) -> Table1Metrics:
    """Table 1's velocity range and depth from a penetration run (window [t0, end]).

    ``t0`` defaults to 20 m/c after the start (the initial velocity transient has
    then decayed by e^-20; m/c = 1.6e-8 s for the paper's firm mud). ``dt_published`` [s] is
    Table 1's "tmax - tmin" (1.5 s), used for the paper's depth arithmetic.
    """
    result.raise_for_status()
    dt_published = check_number("dt_published", dt_published, "s", gt=0)
    if t0 is not None:
        t0 = check_number("t0", t0, "s")
    t, u, v = result.t, result["u"], result["v"]
    if t0 is None:
        p = result.params
        tau = p.mass / p.damping if isinstance(p, PenetrationParams) and p.damping > 0 else 0.0
        t0 = float(t[0]) + 20.0 * tau
    m = t >= t0
    if m.sum() < 3:
        raise ParameterError(f"t0 = {t0:g} s leaves fewer than 3 samples of the run")
    tt, uu, vv = t[m], u[m], v[m]
    # time from each local velocity maximum to the next local minimum
    vd = vv
    inner = np.arange(1, vd.size - 1)
    maxima = inner[(vd[inner] > vd[inner - 1]) & (vd[inner] >= vd[inner + 1])]
    minima = inner[(vd[inner] < vd[inner - 1]) & (vd[inner] <= vd[inner + 1])]
    gaps = [tt[minima[minima > i][0]] - tt[i] for i in maxima if np.any(minima > i)]
    t_between = float(np.median(gaps)) if gaps else math.nan
    v_range = float(vv.max() - vv.min())
    mean_v = float(np.mean(vv))
    drift = uu[0] + mean_v * (tt - tt[0])
    return Table1Metrics(
        v_range=v_range,
        t_between=t_between,
        depth_paper_method=v_range * dt_published,
        depth_integral=float(uu[-1] - uu[0]),
        depth_oscillation=float(np.ptp(uu - drift)),
        mean_velocity=mean_v,
        window=(float(tt[0]), float(tt[-1])),
    )
