"""Seabed soil: sphere-to-plane contact force laws, stick-slip friction, bearing limit.

Paper: Pérez Bayas et al., section 3 (Table 2, eq. 7). The paper models each foot
tip as a sphere (R = 31 mm) touching the seabed plane with the Simscape Multibody
Contact Forces Library (S. Miller, MathWorks, github.com/mathworks/Simscape-Multibody-
Contact-Forces-Library; the laws below follow its "Force Laws" and "Friction Laws"
help pages, which document them as figures):

* **normal force**, penetration x >= 0 (x = R - height of the sphere's centre
  above the plane), penetration rate xdot = dx/dt:

  - ``"linear"``:     F_n = k x + c xdot
  - ``"nonlinear"``:  F_n = k x^e + c step(x; 0, d) xdot, where step is the cubic
    smooth step from 0 at x = 0 to 1 at x = d ("penetration for full damping"),
    so the damping force starts at zero on touch-down (no force jump);

  the damping term acts only while the sphere presses in (xdot > 0), as the
  paper's section 3.2 defines the contact damping ("when the object travels into
  the seabed, not when it is coming out"; ``damping_mode="in"``), or in both
  directions (``damping_mode="both"``); the normal force never pulls (F_n >= 0).

* **friction** ("Stick-Slip Continuous"): F_t = -mu(|v|) F_n v/|v| with v the
  tangential slip velocity and

  - |v| <= v_th:                       mu = mu_s |v| / v_th  (sticking: a stiff
    viscous law that holds the foot, up to mu_s F_n at v_th),
  - v_th < |v| < r v_th:               mu falls linearly from mu_s to mu_k,
  - |v| >= r v_th:                     mu = mu_k (sliding),

  with the velocity threshold v_th (0.001 m/s in the paper, section 3.2) and
  r = ``transition_ratio`` (1.5: our reading of the library's friction-law figure;
  it is a parameter).

Every law is a pure function of numbers; :func:`contact_kernel` returns a
numba-compiled scalar version (compiled on first use, cached on disk) for
multibody loops that call it every step, with :meth:`SoilParams.kernel_args`
giving its parameter tuple.

Units: m, m/s, N, N/m (N/m^e for the nonlinear law), N s/m, Pa, kg/m^3.
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..contract import check_array, check_number
from ..errors import ParameterError, PhysicalLimitWarning
from ..params import Params, PresetRegistry, param

__all__ = [
    "SoilParams",
    "SOIL_PRESETS",
    "FIRM_MUD",
    "SEAWATER_DENSITY",
    "TIP_AREA",
    "TIP_RADIUS",
    "normal_force",
    "friction_coefficient",
    "friction_force",
    "friction_force_1d",
    "contact_force",
    "sphere_plane_force",
    "static_penetration",
    "bearing_limit",
    "check_bearing",
    "bearing_capacity_clay",
    "bearing_capacity_sand",
    "halfspace_stiffness",
    "halfspace_damping",
    "soil_from_elastic",
    "contact_kernel",
    "contact_force_py",
    "smooth_step",
    "LAW_CODES",
    "ContactArgs",
]

#: density of seawater used for buoyant unit weights [kg/m^3]
SEAWATER_DENSITY = 1025.0
#: area of the robot's leg tip, from its geometry (paper section 3) [m^2]
TIP_AREA = 7.6e-4
#: radius of the spherical leg tip (paper section 3) [m]
TIP_RADIUS = 0.031
G = 9.81

#: integer codes of the force law and damping mode, as passed to the kernel
LAW_CODES = {"linear": 0, "nonlinear": 1, "in": 0, "both": 1}


class ContactArgs(NamedTuple):
    """The soil parameters of :func:`contact_kernel`, by name and in its argument order
    (after ``pen, pen_rate, vt1, vt2``); :meth:`SoilParams.kernel_args` builds one.

    ``law`` and ``damp`` are :data:`LAW_CODES` as floats. Being a tuple, it unpacks
    into the kernel's call (``kernel(pen, rate, vt1, vt2, *args)``); other kernels
    index a parameter vector by ``ContactArgs._fields.index(name)``.
    """

    k: float  # contact stiffness [N/m or N/m^e]
    c: float  # contact damping [N s/m]
    e: float  # exponent of the nonlinear law [-]
    d: float  # penetration for full damping (nonlinear law) [m]
    mu_s: float  # static friction coefficient [-]
    mu_k: float  # kinetic friction coefficient [-]
    vth: float  # stick-slip velocity threshold [m/s]
    ratio: float  # mu reaches mu_k at ratio * vth [-]
    law: float  # 0 linear, 1 nonlinear
    damp: float  # 0 damping only while pressing in, 1 both ways


@dataclass(frozen=True)
class SoilParams(Params):
    """Contact and bearing parameters of one seabed soil (SI units)."""

    stiffness: float = param(0.62, unit="N/m (N/m^e for the nonlinear law)", ge=0, doc="contact stiffness k")
    damping: float = param(1.166e7, unit="N s/m", ge=0, doc="contact damping c (acts while the foot presses in)")
    mu_static: float = param(1.01, unit="-", ge=0, doc="static friction coefficient mu_s")
    mu_kinetic: float = param(0.62, unit="-", ge=0, doc="kinetic (dynamic) friction coefficient mu_k")
    velocity_threshold: float = param(1e-3, unit="m/s", gt=0, doc="stick-slip velocity threshold v_th")
    transition_ratio: float = param(1.5, unit="-", gt=1, doc="mu reaches mu_k at transition_ratio * v_th")
    force_law: str = param("linear", choices=("linear", "nonlinear"), doc="normal force law")
    exponent: float = param(1.5, unit="-", gt=0, doc="exponent e of the nonlinear law (1.5: Hertzian sphere)")
    full_damping_depth: float = param(
        1e-3, unit="m", gt=0, doc="penetration d at which the nonlinear law's damping is full"
    )
    damping_mode: str = param("in", choices=("in", "both"), doc="damping only while pressing in, or both ways")
    density: float = param(1580.0, unit="kg/m^3", gt=0, doc="bulk (saturated) density of the soil")
    bearing_pressure: float = param(
        34.47e3, unit="Pa", gt=0, doc="pressure the soil bears without irrecoverable deformation"
    )
    name: str = field(default="custom")

    def __check_init__(self) -> None:
        if self.mu_static < self.mu_kinetic:
            raise ParameterError(
                f"SoilParams.mu_static = {self.mu_static:g} is below mu_kinetic = {self.mu_kinetic:g}: "
                f"the static friction coefficient must be at least the kinetic one"
            )

    def kernel_args(self) -> ContactArgs:
        """Parameters for :func:`contact_kernel`, by name (:class:`ContactArgs`, a tuple in its argument order)."""
        return ContactArgs(
            k=float(self.stiffness),
            c=float(self.damping),
            e=float(self.exponent),
            d=float(self.full_damping_depth),
            mu_s=float(self.mu_static),
            mu_k=float(self.mu_kinetic),
            vth=float(self.velocity_threshold),
            ratio=float(self.transition_ratio),
            law=float(LAW_CODES[self.force_law]),
            damp=float(LAW_CODES[self.damping_mode]),
        )

    def bearing_limit(self, area: float = TIP_AREA) -> float:
        """F_limit = area * bearing_pressure [N] (eq. 7) for a foot of ``area`` [m^2]."""
        return bearing_limit(area, self.bearing_pressure)


# -----------------------------------------------------------------------------
# laws (numpy, vectorised)
# -----------------------------------------------------------------------------
def smooth_step(x: ArrayLike, x0: float, x1: float) -> np.ndarray:
    """Cubic smooth step: 0 for x <= x0, 1 for x >= x1, 3u^2 - 2u^3 between [-]."""
    x0 = check_number("x0", x0)
    x1 = check_number("x1", x1)
    if not x1 > x0:
        raise ParameterError(f"x1 = {x1!r} is not valid: must be > x0 = {x0!r}")
    u = np.clip((check_array("x", x) - x0) / (x1 - x0), 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def normal_force(penetration: ArrayLike, penetration_rate: ArrayLike, soil: SoilParams) -> np.ndarray:
    """Normal contact force F_n >= 0 [N] for penetration x [m] and its rate [m/s] (arrays broadcast).

    Parameters
    ----------
    penetration:
        Penetration x of the foot into the soil [m] (> 0 in contact).
    penetration_rate:
        Its rate [m/s] (> 0 pressing in).
    soil:
        The soil's contact law.
    """
    x = check_array("penetration", penetration, "m")
    xd = check_array("penetration_rate", penetration_rate, "m/s")
    xp = np.maximum(x, 0.0)
    rate = xd if soil.damping_mode == "both" else np.maximum(xd, 0.0)
    if soil.force_law == "linear":
        f = soil.stiffness * xp + soil.damping * rate
    else:
        f = soil.stiffness * xp**soil.exponent + soil.damping * smooth_step(xp, 0.0, soil.full_damping_depth) * rate
    return np.where(x > 0, np.maximum(f, 0.0), 0.0)


def friction_coefficient(speed: ArrayLike, soil: SoilParams) -> np.ndarray:
    """mu(|v|) of the continuous stick-slip law [-] for slip speed |v| [m/s]."""
    v = np.abs(check_array("speed", speed, "m/s"))
    vth = soil.velocity_threshold
    v2 = soil.transition_ratio * vth
    mu_s, mu_k = soil.mu_static, soil.mu_kinetic
    stick = mu_s * v / vth
    trans = mu_s - (mu_s - mu_k) * (v - vth) / (v2 - vth)
    return np.where(v <= vth, stick, np.where(v < v2, trans, mu_k))


def friction_force(tangential_velocity: ArrayLike, normal: ArrayLike, soil: SoilParams) -> np.ndarray:
    """Friction force (..., d) [N] opposing the slip velocity (..., d) [m/s] (d = 1, 2 or 3)
    under normal force ``normal`` (...) [N]: F_t = -mu(|v|) F_n v/|v| (0 at v = 0).

    For signed scalar velocities along one axis use :func:`friction_force_1d`.

    Parameters
    ----------
    tangential_velocity:
        Slip velocity along the plane, shape (..., d) [m/s].
    normal:
        Normal force, shape (...) [N], >= 0.
    soil:
        The soil's friction law.
    """
    v = check_array("tangential_velocity", tangential_velocity, "m/s")
    if v.ndim == 0:
        raise ParameterError("tangential_velocity must have shape (..., d); use friction_force_1d for scalars")
    speed = np.linalg.norm(v, axis=-1)
    mu = friction_coefficient(speed, soil)
    N = check_array("normal", normal, "N", ge=0)
    scale = np.where(speed > 0, mu * N / np.where(speed > 0, speed, 1.0), 0.0)
    return -scale[..., None] * v


def friction_force_1d(velocity: ArrayLike, normal: ArrayLike, soil: SoilParams) -> np.ndarray:
    """Friction force [N] for signed slip velocities along one axis [m/s]: -mu(|v|) F_n sign(v).

    Parameters
    ----------
    velocity:
        Signed slip velocity along the axis [m/s].
    normal:
        Normal force [N], >= 0 (broadcast against ``velocity``).
    soil:
        The soil's friction law.
    """
    v = check_array("velocity", velocity, "m/s")
    N = check_array("normal", normal, "N", ge=0)
    return -friction_coefficient(v, soil) * N * np.sign(v)


def contact_force(
    penetration: ArrayLike, penetration_rate: ArrayLike, tangential_velocity: ArrayLike, soil: SoilParams
) -> tuple[np.ndarray, np.ndarray]:
    """(F_n, F_t): normal force (...) and friction force (..., d) [N] of one contact.

    Parameters
    ----------
    penetration:
        Penetration of the foot into the soil, shape (...) [m] (> 0 in contact).
    penetration_rate:
        Its rate, shape (...) [m/s] (> 0 pressing in).
    tangential_velocity:
        Slip velocity along the plane, shape (..., d) [m/s].
    soil:
        The soil's contact and friction laws.
    """
    fn = normal_force(penetration, penetration_rate, soil)
    return fn, friction_force(tangential_velocity, fn, soil)


def sphere_plane_force(
    center: ArrayLike, velocity: ArrayLike, soil: SoilParams, *, radius: float = TIP_RADIUS, plane: float = 0.0
) -> np.ndarray:
    """Contact force on a sphere from the seabed plane (the last coordinate is the height).

    ``center`` and ``velocity`` (..., d) [m, m/s], d = 2 (x, y) or 3 (x, y, z); the
    plane is ``height = plane`` [m] with the soil below. Returns the force on the
    sphere (..., d) [N]: friction along the plane, the normal force up.

    Parameters
    ----------
    center:
        Centre of the sphere, shape (..., d) [m].
    velocity:
        Its velocity, shape (..., d) [m/s].
    soil:
        The soil's contact and friction laws.
    radius:
        Radius of the sphere [m] (default: the leg tip's, :data:`TIP_RADIUS`).
    plane:
        Height of the seabed plane [m].
    """
    c = check_array("center", center, "m")
    v = check_array("velocity", velocity, "m/s")
    radius = check_number("radius", radius, "m", gt=0)
    plane = check_number("plane", plane, "m")
    if c.shape != v.shape or c.shape[-1] not in (2, 3):
        raise ParameterError(
            f"center and velocity must both have shape (..., 2) or (..., 3), got {c.shape} and {v.shape}"
        )
    pen = radius - (c[..., -1] - plane)
    fn = normal_force(pen, -v[..., -1], soil)
    ft = friction_force(v[..., :-1], fn, soil)
    return np.concatenate([ft, fn[..., None]], axis=-1)


def static_penetration(load: float, soil: SoilParams) -> float:
    """Static penetration [m] under a steady vertical load [N]: W/k (linear), (W/k)^(1/e) (nonlinear)."""
    load = check_number("load", load, "N", ge=0)
    if soil.stiffness == 0:
        return math.inf
    w = load / soil.stiffness
    return w if soil.force_law == "linear" else w ** (1.0 / soil.exponent)


# -----------------------------------------------------------------------------
# bearing
# -----------------------------------------------------------------------------
def bearing_limit(area: float, pressure: float) -> float:
    """Eq. 7: F_limit = A_tip P_c [N] for tip area [m^2] and limit pressure [Pa]."""
    area = check_number("area", area, "m^2", gt=0)
    pressure = check_number("pressure", pressure, "Pa", gt=0)
    return float(area * pressure)


def check_bearing(load: ArrayLike, soil: SoilParams, *, area: float = TIP_AREA, what: str = "foot load") -> float:
    """Ratio load / F_limit [-]; warns (:class:`PhysicalLimitWarning`) when a load exceeds the limit.

    ``load`` may be an array of foot loads [N] (e.g. over a gait); the largest is checked.

    Parameters
    ----------
    load:
        Foot load(s) [N], >= 0.
    soil:
        The soil; its ``bearing_pressure`` [Pa] sets the limit.
    area:
        Contact area of the foot [m^2] (default: the paper's tip area, :data:`TIP_AREA`).
    what:
        What the load is, for the warning's text.
    """
    lim = bearing_limit(area, soil.bearing_pressure)
    loads = check_array("load", load, "N", ge=0)
    if loads.size == 0:
        raise ParameterError("load = [] is not valid: give at least one foot load [N]")
    peak = float(np.max(loads))
    ratio = peak / lim
    if ratio > 1:
        warnings.warn(
            f"{what} {peak:.4g} N exceeds the bearing limit F_limit = {area:g} m^2 x {soil.bearing_pressure:g} Pa "
            f"= {lim:.4g} N of soil {soil.name!r} ({ratio:.2f} x): the foot sinks (irrecoverable deformation)",
            PhysicalLimitWarning,
            stacklevel=2,
        )
    return ratio


def bearing_capacity_clay(undrained_shear_strength: float, *, nc: float = 6.0) -> float:
    """Ultimate bearing pressure of a circular surface footing on clay, undrained:
    q_u = N_c s_u [Pa] (N_c = 6.0 for a circle, Skempton 1951).

    Parameters
    ----------
    undrained_shear_strength:
        Undrained shear strength s_u of the clay [Pa].
    nc:
        Bearing capacity factor N_c [-] (6.0 for a circular surface footing).
    """
    undrained_shear_strength = check_number("undrained_shear_strength", undrained_shear_strength, "Pa", gt=0)
    nc = check_number("nc", nc, gt=0)
    return nc * undrained_shear_strength


def bearing_capacity_sand(friction_angle: float, buoyant_unit_weight: float, diameter: float) -> float:
    """Ultimate bearing pressure of a circular surface footing on sand, drained, no
    surcharge: q_u = 0.3 gamma' B N_gamma [Pa] (Terzaghi's circular-footing factor
    0.3 = 0.5 x 0.6), N_gamma = 2 (N_q + 1) tan(phi), N_q = e^(pi tan phi) tan^2(45 deg + phi/2)
    (Vesic 1973). ``friction_angle`` [rad], ``buoyant_unit_weight`` [N/m^3], ``diameter`` [m]."""
    friction_angle = check_number("friction_angle", friction_angle, "rad", gt=0, lt=math.pi / 2)
    buoyant_unit_weight = check_number("buoyant_unit_weight", buoyant_unit_weight, "N/m^3", ge=0)
    diameter = check_number("diameter", diameter, "m", gt=0)
    t = math.tan(friction_angle)
    nq = math.exp(math.pi * t) * math.tan(math.pi / 4 + friction_angle / 2) ** 2
    ng = 2.0 * (nq + 1.0) * t
    return 0.3 * buoyant_unit_weight * diameter * ng


def halfspace_stiffness(young: float, poisson: float, radius: float) -> float:
    """Vertical static stiffness of a rigid circular contact of ``radius`` [m] on an
    elastic half-space: K = 2 E a / (1 - nu^2) = 4 G a / (1 - nu) [N/m] (Boussinesq, Sneddon 1965).

    Parameters
    ----------
    young:
        Young's modulus E of the soil [Pa].
    poisson:
        Poisson's ratio nu of the soil [-], in (-1, 0.5].
    radius:
        Radius a of the contact [m].
    """
    young, poisson, radius = _elastic(young, poisson, radius)
    return 2.0 * young * radius / (1.0 - poisson**2)


def halfspace_damping(young: float, poisson: float, density: float, radius: float) -> float:
    """Vertical radiation damping of a rigid circular footing: C = 3.4 a^2 sqrt(G rho)/(1 - nu)
    [N s/m] (Lysmer's analog, Lysmer & Richart 1966).

    Parameters
    ----------
    young:
        Young's modulus E of the soil [Pa] (G = E / (2 (1 + nu))).
    poisson:
        Poisson's ratio nu of the soil [-], in (-1, 0.5].
    density:
        Bulk density rho of the soil [kg/m^3].
    radius:
        Radius a of the footing [m].
    """
    young, poisson, radius = _elastic(young, poisson, radius)
    density = check_number("density", density, "kg/m^3", gt=0)
    shear = young / (2.0 * (1.0 + poisson))
    return 3.4 * radius**2 * math.sqrt(shear * density) / (1.0 - poisson)


def _elastic(young: float, poisson: float, radius: float) -> tuple[float, float, float]:
    return (
        check_number("young", young, "Pa", gt=0),
        check_number("poisson", poisson, gt=-1, le=0.5),
        check_number("radius", radius, "m", gt=0),
    )


def soil_from_elastic(
    name: str,
    *,
    young: float,
    poisson: float,
    density: float,
    friction_angle: float,
    bearing_pressure: float,
    contact_radius: float = math.sqrt(TIP_AREA / math.pi),
    interface_ratio: float = 2.0 / 3.0,
    velocity_threshold: float = 1e-3,
) -> SoilParams:
    """A :class:`SoilParams` from elastic and strength properties (our derivation).

    k and c are the half-space stiffness and radiation damping of a rigid circle of
    ``contact_radius`` (default: the circle of the paper's tip area, 15.6 mm);
    mu_s = tan(phi) and mu_k = tan(interface_ratio phi) (interface friction angle
    delta = 2/3 phi, a common foot/pile-soil value, Potyondy 1961).

    Parameters
    ----------
    name:
        The soil's label.
    young:
        Young's modulus E [Pa].
    poisson:
        Poisson's ratio nu [-].
    density:
        Bulk (saturated) density [kg/m^3].
    friction_angle:
        Friction angle phi [rad], in (0, pi/2).
    bearing_pressure:
        Pressure the soil bears without irrecoverable deformation [Pa].
    contact_radius:
        Radius of the rigid contact circle for k and c [m].
    interface_ratio:
        Interface friction angle over phi [-], in (0, 1].
    velocity_threshold:
        Stick-slip velocity threshold v_th [m/s].
    """
    interface_ratio = check_number("interface_ratio", interface_ratio, gt=0, le=1)
    friction_angle = check_number("friction_angle", friction_angle, "rad", gt=0, lt=math.pi / 2)
    return SoilParams(
        stiffness=halfspace_stiffness(young, poisson, contact_radius),
        damping=halfspace_damping(young, poisson, density, contact_radius),
        mu_static=math.tan(friction_angle),
        mu_kinetic=math.tan(interface_ratio * friction_angle),
        velocity_threshold=velocity_threshold,
        density=density,
        bearing_pressure=bearing_pressure,
        name=name,
    )


# -----------------------------------------------------------------------------
# presets
# -----------------------------------------------------------------------------
SOIL_PRESETS: PresetRegistry[SoilParams] = PresetRegistry("soil")
FIRM_MUD = SOIL_PRESETS.register(
    "firm-mud",
    SoilParams(name="firm_mud"),  # the label keeps its 0.1 spelling: multibody outputs and tests print it
    source=(
        "Pérez Bayas et al., Table 2 and section 3: k = 0.62 N/m, c = 1.166e7 N s/m, mu_d = 0.62, mu_s = 1.01, "
        "v_th = 0.001 m/s, rho = 1580 kg/m^3 (their ref. 21), P_c = 34.47 kPa (their ref. 19)"
    ),
    description="the paper's terrigenous firm mud, as published (k and c are inconsistent, see the reproduction)",
)


def _literature_presets() -> None:
    rad = math.radians
    dw = SEAWATER_DENSITY
    tip_d = 2.0 * math.sqrt(TIP_AREA / math.pi)
    specs = [
        (
            "soft-clay",
            dict(
                young=5e6,
                poisson=0.45,
                density=1650.0,
                friction_angle=rad(22.0),
                bearing_pressure=bearing_capacity_clay(15e3),
            ),
            "LITERATURE PRESET (not from the paper). Soft marine clay: E = 5 MPa (Bowles 1996, Foundation Analysis "
            "and Design, 5th ed., Table 2-7: soft clay 5-25 MPa), nu = 0.45 (ibid., saturated clay 0.4-0.5), "
            "rho = 1650 kg/m^3, phi' = 22 deg, s_u = 15 kPa (Terzaghi, Peck & Mesri 1996, soft clay 12-25 kPa); "
            "bearing = 6.0 s_u (Skempton 1951, circular surface footing)",
        ),
        (
            "silt",
            dict(
                young=10e6,
                poisson=0.35,
                density=1850.0,
                friction_angle=rad(28.0),
                bearing_pressure=bearing_capacity_sand(rad(28.0), (1850.0 - dw) * G, tip_d),
            ),
            "LITERATURE PRESET (not from the paper). Silt: E = 10 MPa (Bowles 1996, Table 2-7: silt 2-20 MPa), "
            "nu = 0.35 (ibid. 0.3-0.35), rho = 1850 kg/m^3, phi' = 28 deg (Terzaghi, Peck & Mesri 1996, silts 26-30 deg); "
            "drained bearing of the tip at the surface, 0.3 gamma' B N_gamma (Vesic 1973)",
        ),
        (
            "loose-sand",
            dict(
                young=15e6,
                poisson=0.3,
                density=1900.0,
                friction_angle=rad(30.0),
                bearing_pressure=bearing_capacity_sand(rad(30.0), (1900.0 - dw) * G, tip_d),
            ),
            "LITERATURE PRESET (not from the paper). Loose sand: E = 15 MPa (Bowles 1996, Table 2-7: loose sand "
            "10-25 MPa), nu = 0.3 (ibid. 0.2-0.4), rho = 1900 kg/m^3, phi' = 30 deg (Terzaghi, Peck & Mesri 1996, "
            "loose sand 28-34 deg); drained bearing of the tip at the surface, 0.3 gamma' B N_gamma (Vesic 1973)",
        ),
        (
            "dense-sand",
            dict(
                young=60e6,
                poisson=0.3,
                density=2050.0,
                friction_angle=rad(40.0),
                bearing_pressure=bearing_capacity_sand(rad(40.0), (2050.0 - dw) * G, tip_d),
            ),
            "LITERATURE PRESET (not from the paper). Dense sand: E = 60 MPa (Bowles 1996, Table 2-7: dense sand "
            "50-81 MPa), nu = 0.3, rho = 2050 kg/m^3, phi' = 40 deg (Terzaghi, Peck & Mesri 1996, dense sand 38-46 deg); "
            "drained bearing of the tip at the surface, 0.3 gamma' B N_gamma (Vesic 1973)",
        ),
    ]
    for name, kw, src in specs:
        SOIL_PRESETS.register(
            name,
            soil_from_elastic(name.replace("-", "_"), **kw),  # labels keep their 0.1 spelling (see firm_mud)
            source=src,
            description=(
                "k, c: rigid circle of the tip area on an elastic half-space (K = 2Ea/(1-nu^2); Lysmer's analog "
                "C = 3.4 a^2 sqrt(G rho)/(1-nu), Lysmer & Richart 1966); mu_s = tan phi, mu_k = tan(2/3 phi) "
                "(Potyondy 1961); order-of-magnitude values for design studies"
            ),
        )


_literature_presets()


# -----------------------------------------------------------------------------
# scalar kernel (numba)
# -----------------------------------------------------------------------------
def contact_force_py(
    pen: float,
    pen_rate: float,
    vt1: float,
    vt2: float,
    k: float,
    c: float,
    e: float,
    d: float,
    mu_s: float,
    mu_k: float,
    vth: float,
    ratio: float,
    law: float,
    damp: float,
) -> tuple[float, float, float]:
    """Scalar contact law: returns ``(F_n, F_t1, F_t2)`` [N].

    ``pen`` penetration [m] (> 0 in contact), ``pen_rate`` its rate [m/s] (> 0
    pressing in), ``vt1, vt2`` tangential slip velocity components [m/s] (pass
    vt2 = 0 in 2-D); the rest is :class:`ContactArgs` (:meth:`SoilParams.kernel_args`),
    same names, same order. The numba-compiled twin is :func:`contact_kernel`.

    Parameters
    ----------
    pen:
        Penetration [m] (> 0 in contact).
    pen_rate:
        Its rate [m/s] (> 0 pressing in).
    vt1, vt2:
        Tangential slip velocity components [m/s].
    k:
        Contact stiffness [N/m, or N/m^e for the nonlinear law].
    c:
        Contact damping [N s/m].
    e:
        Exponent of the nonlinear law [-].
    d:
        Penetration at which the nonlinear law's damping is full [m].
    mu_s:
        Static friction coefficient [-].
    mu_k:
        Kinetic friction coefficient [-].
    vth:
        Stick-slip velocity threshold [m/s].
    ratio:
        mu reaches mu_k at ``ratio * vth`` [-].
    law:
        Force law code [-]: 0 linear, 1 nonlinear (:data:`LAW_CODES`).
    damp:
        Damping mode code [-]: 0 only while pressing in, 1 both ways.
    """
    if pen <= 0.0:
        return 0.0, 0.0, 0.0
    rate = pen_rate
    if damp == 0.0 and rate < 0.0:
        rate = 0.0
    if law == 0.0:
        fn = k * pen + c * rate
    else:
        u = pen / d
        if u > 1.0:
            u = 1.0
        fn = k * pen**e + c * (u * u * (3.0 - 2.0 * u)) * rate
    if fn < 0.0:
        fn = 0.0
    v = math.sqrt(vt1 * vt1 + vt2 * vt2)
    if v == 0.0 or fn == 0.0:
        return fn, 0.0, 0.0
    if v <= vth:
        mu = mu_s * v / vth
    elif v < ratio * vth:
        mu = mu_s - (mu_s - mu_k) * (v - vth) / ((ratio - 1.0) * vth)
    else:
        mu = mu_k
    s = mu * fn / v
    return fn, -s * vt1, -s * vt2


@functools.lru_cache(maxsize=1)
def contact_kernel() -> Callable[..., tuple[float, float, float]]:
    """The compiled version of :func:`contact_force_py` (aquarom's numba policy,
    :mod:`aquarom.integrate.numba_settings`: compiled once, cached on disk, no fastmath).

    Call it as ``fn, ft1, ft2 = contact_kernel()(pen, pen_rate, vt1, vt2, *soil.kernel_args())``;
    it can be called from other compiled functions. Importing numba happens here, on first use.
    """
    from ..integrate.numba_settings import kernel

    return kernel(contact_force_py)
