"""Robot and fluid parameters of the N-link swimmer (Table I of the Trident paper).

One frozen, self-validating :class:`SwimmerParams` holds everything both fluid
models need, in SI units. :data:`TRIDENT` is Table I; :data:`ROBOTS` holds it and
its per-link reading under names for the CLI.

Choices where the paper is silent (summarised again in the swimmer guide of the docs):

* **Coefficient basis.** Table I's drag coefficients are labelled "Total" and,
  like the linear added masses, were measured by towing the *whole* robot. With
  ``coefficient_basis="total"`` (default) they are whole-robot values shared
  equally by the N links (a straight robot towed along or across its axis then
  feels exactly the measured force, ``C_total * U**2``); ``"per_link"`` applies
  each value to every link (N times the towed robot's drag and added mass). The
  rotational added mass ``m_theta_theta`` was measured on one dummy link in a
  spin-down test, so it is per link in both readings (about the link centroid;
  the parallel-axis terms for links rotating about their end joint come out of
  the equations of motion by themselves).
* **Centre of pressure.** The paper's ``L_cp`` has no value. ``center_of_pressure``
  is the point where the transverse drag acts on the outer links, as a fraction of
  the link length from the link's inner joint (the joint nearer the central
  link); 0.5 (the centroid, default) is exact for a translating uniform
  cylinder, 0.75 for one rotating about its joint. The central link's centre of
  pressure is its centroid (symmetry).
* **Transverse drag distribution** (``transverse_drag``, SC only). ``"point"``
  (default): eq. 1 with the link's transverse velocity at the centre of pressure,
  ``F = -C_dL w_cp |w_cp|`` [N] applied there. ``"strip"``: strip theory, the same
  coefficient spread uniformly along the link, ``F = -(C_dL/L) * int w(s)|w(s)| ds``
  over the link (w(s) the transverse velocity of the axis point s [m/s]) with its
  moment ``-(C_dL/L) * int s w(s)|w(s)| ds``; the two agree for a translating link and
  differ for a rotating one (for a link rotating about its end the strip force is 4/3
  and its moment about the joint 2 times the point model's with the centre of pressure
  at the centroid). ``center_of_pressure`` must
  stay 0.5 with ``"strip"`` (it is not used). Axial drag is the same in both (the
  axial velocity is uniform along a rigid link).
* **Added-mass force** (``added_mass_form``, SC only). ``"kirchhoff"`` (default):
  each link's added mass is a constant diagonal tensor in its frame and the fluid
  momentum ``R M_a R^T v`` is differentiated in full (Kirchhoff's equations: the Munk
  moment and the omega-coupled forces included); the energy balance holds exactly.
  ``"paper"``: the force printed in sec. III-B, ``F_A = -R M_a R^T p''`` at the
  centroid and ``-m_theta_theta * omega'`` about it, i.e. the added mass times the
  absolute acceleration rotated into the link frame, without the terms in dR/dt.
  It is **not energy-consistent**: it injects the power
  ``sum_i omega_i (m_u - m_w) u_i w_i`` [W] (see
  :func:`aquarom.swimmer.reference.paper_form_power`), which vanishes only for an
  isotropic added mass (m_ff = m_LL). Provided to test what the paper's equations
  predict, not as a model to trust.
* **Added-mass origin** (``added_mass_origin``, SC only). The point of each outer link
  about which its added-mass tensor ``diag(m_ff, m_LL, m_theta_theta)`` is diagonal.
  ``"centroid"`` (default): then an outer link rotating about its joint carries
  ``m_theta_theta + m_LL (L/2)^2`` of fluid inertia (the parallel-axis term comes out of
  the equations). ``"inner_joint"``: the tensor is given about the outer links' inner
  joint (the central link keeps its centroid), so an outer link rotating about its joint
  carries just ``m_theta_theta`` of fluid inertia -- the reading in which Table I's
  spin-down value (a link rotated by its motor, i.e. about its end) is the whole fluid
  inertia about the joint, and of sec. III-C's "link rotations about their end points".
  Both are energy-consistent (Kirchhoff's equations for a tensor that is diagonal about
  another point of the link axis).
* **Motor.** ``motor_model="dc"`` (default): the voltage-limited DC-motor envelope
  at the output shaft, ``-tau_S*(1 + w/w_nl) <= tau <= tau_S*(1 - w/w_nl)`` for joint
  speed ``w``: the linear torque-speed line in the motoring quadrant, and more than
  stall torque available for braking (the generating quadrant, where back-EMF adds
  to the supply). ``"symmetric"``: ``|tau| <= max(0, tau_S*(1 - |w|/w_nl))`` (no
  braking advantage, no torque beyond no-load speed). ``"none"``: the PD torque
  unlimited.
* **Reynolds number** uses the whole robot's length ``n_links * link_length``
  and water's kinematic viscosity at 25 degC (0.893e-6 m^2/s, the temperature at which
  water's density is Table I's 997 kg/m^3).
* **Potential-flow geometry.** Each link is an ellipse of semi-axes
  ``alpha*l`` and ``beta*l`` whose pivots lie ``(alpha + epsilon)*l`` from its
  centre, with the length scale ``l = link_length / (2*(alpha + epsilon))`` so that
  the pivots are one link length apart as on the robot (alpha = 1, epsilon = 0.1 as
  in the paper). ``pf_beta`` defaults to Table I's half width over ``l``. The
  ellipses are neutrally buoyant (density ratio 1) unless set otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ParameterError
from ..params import Params, PresetRegistry, param

__all__ = ["SwimmerParams", "TRIDENT", "ROBOTS"]

_PAPER = "trident-three-link-swimmer.txt"


@dataclass(frozen=True)
class SwimmerParams(Params):
    """An N-link swimmer: links, fluid coefficients, joint controller and motor, PF geometry.

    All links are identical (as on Trident). The central link (index ``(N-1)//2``
    counting from the head, 0-based) is the body frame.
    """

    n_links: int = param(3, unit="-", ge=2, le=16, integer=True, doc="number of links N")
    link_mass: float = param(0.120, unit="kg", gt=0, doc="mass of one link m")
    link_length: float = param(0.18, unit="m", gt=0, doc="link length L (joint to joint)")
    link_width: float = param(0.015, unit="m", gt=0, doc="submerged width w of a link")
    link_inertia_factor: float = param(1.0 / 12.0, unit="-", ge=0, doc="link inertia about its centroid / (m L^2)")
    drag_axial: float = param(27.5, unit="kg/m", ge=0, doc="front (along-link) drag coefficient C_df")
    drag_transverse: float = param(135.5, unit="kg/m", ge=0, doc="length (transverse) drag coefficient C_dL")
    added_mass_axial: float = param(2.27, unit="kg", ge=0, doc="front (along-link) added mass m_ff")
    added_mass_transverse: float = param(4.945, unit="kg", ge=0, doc="length (transverse) added mass m_LL")
    added_inertia: float = param(0.00766, unit="kg m^2", ge=0, doc="rotational added mass m_theta_theta, per link")
    coefficient_basis: str = param(
        "total",
        choices=("total", "per_link"),
        doc="C_df, C_dL, m_ff, m_LL are whole-robot ('total') or per-link values",
    )
    center_of_pressure: float = param(
        0.5, unit="-", ge=0, le=1, doc="transverse-drag point of outer links, fraction of L from the inner joint"
    )
    transverse_drag: str = param(
        "point",
        choices=("point", "strip"),
        doc="SC transverse drag: eq. 1 at the centre of pressure ('point') or integrated along the link ('strip')",
    )
    added_mass_form: str = param(
        "kirchhoff",
        choices=("kirchhoff", "paper"),
        doc="SC added-mass force: energy-consistent Kirchhoff form, or sec. III-B's "
        "printed -R M_a R^T p'' ('paper', NOT energy-consistent)",
    )
    added_mass_origin: str = param(
        "centroid",
        choices=("centroid", "inner_joint"),
        doc="SC: point of the outer links about which diag(m_ff, m_LL, m_theta_theta) "
        "is given: their centroid, or their inner joint",
    )
    stiffness: float = param(5.0, unit="N m/rad", ge=0, doc="joint PD stiffness k")
    damping: float = param(0.25, unit="N m s/rad", ge=0, doc="joint PD damping b")
    stall_torque: float = param(0.25496, unit="N m", gt=0, doc="motor stall torque tau_S (output shaft)")
    no_load_speed: float = param(22.52, unit="rad/s", gt=0, doc="motor no-load speed w_nl (output shaft)")
    motor_model: str = param("dc", choices=("dc", "symmetric", "none"), doc="torque limit of the joint motors")
    joint_limit: float = param(math.pi / 2, unit="rad", gt=0, le=math.pi, doc="joint range +- (commands are checked)")
    water_density: float = param(997.0, unit="kg/m^3", gt=0, doc="water density rho")
    kinematic_viscosity: float = param(0.893e-6, unit="m^2/s", gt=0, doc="kinematic viscosity nu (Reynolds number)")
    gravity: float = param(9.81, unit="m/s^2", gt=0, doc="gravity (cost of transport)")
    pf_alpha: float = param(1.0, unit="-", gt=0, doc="PF ellipse semi-major axis alpha (nondimensional)")
    pf_beta: float = param(0.0917, unit="-", gt=0, doc="PF ellipse semi-minor axis beta (nondimensional)")
    pf_epsilon: float = param(0.1, unit="-", ge=0, doc="PF pivot distance beyond the ellipse tip epsilon")
    pf_density_ratio: float = param(1.0, unit="-", ge=0, doc="PF ellipse density / fluid density")
    added_mass_coupling: str = param(
        "coupled",
        choices=("coupled", "decoupled"),
        doc="hybrid model: the links' added mass hydrodynamically coupled (panel method) or each link's own",
    )
    pf_panels: int = param(
        32, unit="-", ge=8, le=400, integer=True, doc="hybrid model: boundary-element panels per ellipse"
    )
    hybrid_added_mass: str = param(
        "table",
        choices=("table", "panel"),
        doc="hybrid model: the coupled added mass interpolated from a joint-angle table built once per "
        "geometry (fast; three links) or solved by the panel method at every evaluation (direct, slow)",
    )
    hybrid_table_points: int = param(
        25, unit="-", ge=9, le=201, integer=True, doc="hybrid model: table grid points per joint angle"
    )

    def __check_init__(self) -> None:
        if self.transverse_drag == "strip" and self.center_of_pressure != 0.5:
            raise ParameterError(
                f"SwimmerParams.center_of_pressure = {self.center_of_pressure:g} is not used with "
                "transverse_drag = 'strip' (the drag is integrated along the link); leave it at 0.5 or use 'point'"
            )
        if self.pf_beta > self.pf_alpha:
            raise ParameterError(
                f"SwimmerParams.pf_beta = {self.pf_beta:g} must not exceed pf_alpha = {self.pf_alpha:g} "
                "(beta is the semi-minor axis)"
            )

    # -- derived quantities ---------------------------------------------------------
    @property
    def n_joints(self) -> int:
        """The number of joints, ``n_links - 1``."""
        return self.n_links - 1

    @property
    def base_link(self) -> int:
        """0-based index (from the head) of the central link that carries the body frame."""
        return (self.n_links - 1) // 2

    @property
    def total_mass(self) -> float:
        """Robot mass [kg]."""
        return self.n_links * self.link_mass

    @property
    def total_length(self) -> float:
        """Robot length [m] (the Reynolds-number length)."""
        return self.n_links * self.link_length

    @property
    def link_inertia(self) -> float:
        """Moment of inertia of one link about its centroid [kg m^2]."""
        return self.link_inertia_factor * self.link_mass * self.link_length**2

    def per_link(self, name: str) -> float:
        """The per-link value of ``drag_axial``, ``drag_transverse``, ``added_mass_axial`` or
        ``added_mass_transverse`` under :attr:`coefficient_basis`."""
        if name not in ("drag_axial", "drag_transverse", "added_mass_axial", "added_mass_transverse"):
            raise ParameterError(f"per_link: {name!r} is not a whole-robot coefficient")
        v = getattr(self, name)
        return v / self.n_links if self.coefficient_basis == "total" else v

    @property
    def pf_length_scale(self) -> float:
        """PF length scale l [m]: pivots one link length apart."""
        return self.link_length / (2.0 * (self.pf_alpha + self.pf_epsilon))

    def pf_ellipse(self) -> dict[str, float]:
        """Semi-axes [m], body and added masses of one PF ellipse (2-D, per unit depth [kg/m])."""
        ell = self.pf_length_scale
        a = self.pf_alpha * ell
        b = self.pf_beta * ell
        rho = self.water_density
        m = self.pf_density_ratio * rho * math.pi * a * b
        return {
            "a": a,
            "b": b,
            "mass": m,
            "inertia": m * (a * a + b * b) / 4.0,
            "added_axial": rho * math.pi * b * b,
            "added_transverse": rho * math.pi * a * a,
            "added_rotational": rho * math.pi * (a * a - b * b) ** 2 / 8.0,
        }


TRIDENT = SwimmerParams()

ROBOTS: PresetRegistry[SwimmerParams] = PresetRegistry("robot")
ROBOTS.register(
    "trident",
    TRIDENT,
    source=f"{_PAPER} Table I (coefficients read as whole-robot totals)",
    description="Trident, 3 links, Table I",
)
ROBOTS.register(
    "trident-per-link",
    TRIDENT.replace(coefficient_basis="per_link"),
    source=f"{_PAPER} Table I (coefficients read as per-link values)",
    description="Trident with Table I's drag and added masses applied to every link",
)
