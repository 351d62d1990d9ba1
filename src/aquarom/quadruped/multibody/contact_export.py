"""The soil law exported to other engines: MuJoCo's native soft contact and Drake's point contact.

aquarom's seabed law (:mod:`aquarom.quadruped.soil`) is a spring ``k x`` and a damper
``c xdot`` (acting only while the foot presses in) with continuous stick-slip friction
(``mu_s`` up to the threshold ``v_th``, ``mu_k`` when sliding). Neither engine has this
law, so the export is a *linearisation* at one operating point, the **standing load**
``W0`` per foot (by default a quarter of the robot's underwater weight):

* the spring is the secant stiffness ``K = W0 / x0`` at the static penetration
  ``x0`` of ``W0`` (``K = k`` for the linear law; for ``k x^e``, ``x0 = (W0/k)^(1/e)``),
  so that both engines reproduce the static penetration ``W0 / K`` exactly;
* the damper is the law's ``C = c``.

**MuJoCo** (:func:`mujoco_contact`). The direct form ``solref = (-s, -b)`` of a contact
pair, with ``solimp = (d, d, width, 0.5, 2)`` (constant impedance ``d``), makes the contact
row obey ``r'' = (1 - d) a0 - b r' - s r`` in its own coordinates, and MuJoCo's regulariser
``R = (1 - d)/d * A~`` (``A~ = body_invweight0`` of the foot's body, MuJoCo's estimate of the
inverse mass the contact sees, read from the compiled model) turns that into a force
``f = s r / ((1 - d) A~)`` at rest. Hence (checked by the tests on a block, and derived in
the guide):

* ``s = K (1 - d) A~`` [1/s^2] reproduces the static penetration ``W0 / K``;
* ``b = C sqrt(1 - d) A~`` [1/s] gives the block the damping ratio ``C / (2 sqrt(K m))``;
* small ``d`` (0.01 here) makes the constraint a plain spring-damper (the apparent mass is
  ``m / (1 - d)``, 1 % heavier); MuJoCo's usual ``d`` ~ 0.9 would make it a stiff
  constraint whose spring is no longer ``K``;
* friction: an elliptic cone with ``mu = mu_k`` (or ``mu_s``), in which a tangential
  push below ``mu N`` creeps at a speed set by the damping; ``impratio`` is chosen so
  that the creep slope equals aquarom's stick slope ``mu_s W0 / v_th`` at the standing
  load (capped where the friction rows would be unstable at the step ``dt``).

What MuJoCo's soft contact **cannot represent** (:data:`MUJOCO_LIMITATIONS`): static
friction (there is one coefficient, and "stick" is a creep, not a hold), the soil law's
nonlinearity in depth (one secant stiffness; the exported ``s`` is right at ``W0`` only),
damping only while pressing in (MuJoCo's damps both ways, the force clamped at zero),
plastic penetration and sinkage history, and the bearing limit. The force is computed from
the step's start state (explicit), so the paper's firm-mud damper (1.166e7 N s/m) would be
unstable at any practical step: the export caps ``b`` at ``1/(n dt)`` (``n`` contacts on one body) and says so in
:attr:`MujocoContact.notes`.

**Drake** (:func:`drake_contact`). Point contact with the Hunt-Crossley force
``f = K x (1 + h xdot)``: ``point_contact_stiffness = K`` and ``hunt_crossley_dissipation
h = C / W0`` [s/m] (the damping ``K x0 h = C`` at the standing penetration), with
``mu_static``, ``mu_dynamic`` and the stiction tolerance ``v_th``. Drake combines the two
geometries' values in series (``K = K1 K2 / (K1 + K2)``), so each geometry carries ``2K``
and the same ``h`` (:meth:`DrakeContact.geometry_properties`). Drake's discrete solvers use
the dynamic coefficient only (a regularised Coulomb law); the Hunt-Crossley damper
acts both ways and grows with depth; no plasticity, no bearing limit.

:func:`compare_rig` puts the three laws side by side on a rig every engine can load (a
block on four spherical feet, dropped, then dragged below and above the friction limit);
:func:`compare_walk` runs the multibody walker's gait with aquarom's law, with
MuJoCo's native contact (the soil actuators left at zero, the pairs switched on) and in
Drake (:func:`walk_in_drake`, the section "the walker in Drake" below: the same MJCF parsed by Drake, the loop closures, MuJoCo
``connect`` equalities that Drake's parser does not read, added back as SAP ball
constraints, the servos as PD-controlled actuators, the exported point contact).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import re
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import ParameterError
from ..soil import TIP_RADIUS, SoilParams, friction_coefficient, static_penetration
from ._mujoco import mujoco_module
from .contact import DEFAULT_SOIL, resolve_soil
from .params import JOINT_NAMES, LEG_NAMES, RobotParams, ServoParams, StepOptions

__all__ = [
    "ENGINES",
    "MUJOCO_LIMITATIONS",
    "DRAKE_LIMITATIONS",
    "MujocoContact",
    "DrakeContact",
    "linearised_law",
    "mujoco_contact",
    "drake_contact",
    "contact_mass",
    "native_contact_mjcf",
    "export_contact",
    "compare_rig",
    "compare_walk",
    "format_table",
    "DrakeWalker",
    "drake_mjcf",
    "build_drake_walker",
    "walk_in_drake",
    "stand_in_drake",
]

#: engines :func:`export_contact` writes for
ENGINES = ("mujoco", "drake")

#: what MuJoCo's soft contact cannot represent of the soil law (also in the exported notes)
MUJOCO_LIMITATIONS = (
    "static friction: one coefficient (mu_k exported); below mu N the foot creeps at a speed set by the "
    "damping and impratio instead of sticking at mu_s",
    "the law's nonlinearity in depth: one secant stiffness, exact at the standing load only",
    "damping only while pressing in: MuJoCo damps both ways (the normal force is clamped at zero)",
    "plastic penetration and sinkage history: the contact is elastic, the foot rises back",
    "the bearing limit: no failure of the soil above F_limit",
    "explicit in the step: the damping b is capped at 1/(n dt), n contacts on one body (the firm-mud damper "
    "1.166e7 N s/m is far above)",
)
#: what Drake's point contact cannot represent of the soil law
DRAKE_LIMITATIONS = (
    "static friction in the discrete solvers: mu_dynamic only (mu_static is used by the continuous plant)",
    "the damper: Hunt-Crossley K x (1 + h xdot) grows with depth and acts both ways; exact at the standing load",
    "the law's nonlinearity in depth: one secant stiffness, exact at the standing load only",
    "plastic penetration, sinkage history and the bearing limit",
)


def _positive(name: str, value: float, unit: str) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ParameterError(f"{name} = {value!r} {unit} is not valid: must be a finite number > 0")
    return v


def linearised_law(soil: SoilParams | str, load: float) -> tuple[float, float, float]:
    """``(K [N/m], C [N s/m], x0 [m])``: the soil law's secant stiffness and damper at the static load ``load``.

    Parameters
    ----------
    soil:
        The soil (a :class:`~aquarom.quadruped.soil.SoilParams` or a preset name).
    load:
        The standing load per foot W0 [N], > 0.
    """
    law = resolve_soil(soil)
    w = _positive("load", load, "N")
    if law.stiffness <= 0:
        raise ParameterError(
            f"soil {law.name!r} has stiffness = {law.stiffness!r} N/m: nothing to linearise, must be > 0"
        )
    x0 = static_penetration(w, law)
    return w / x0, float(law.damping), x0


@dataclass(frozen=True)
class MujocoContact:
    """MuJoCo contact-pair parameters equivalent to a soil law at a standing load (see the module text).

    Attributes
    ----------
    soil: the soil's name.
    stiffness, damping: the linearised law K [N/m] and C [N s/m].
    load: the standing load per foot W0 [N]; penetration: its static penetration W0/K [m].
    mass: the contact's mass 1 / ``body_invweight0`` [kg] the parameters were scaled with.
    impedance: the constant solimp impedance d [-].
    solref: ``(-s [1/s^2], -b [1/s])`` (MuJoCo's direct form).
    solimp: ``(d, d, width [m], 0.5, 2)``.
    friction: ``(mu, torsional, rolling)`` [-, m, m] of the pair.
    impratio: the model option [-] that sets the frictional creep slope.
    dt: the step [s] the stability caps were computed for.
    notes: what was capped or does not match.
    """

    soil: str
    stiffness: float
    damping: float
    load: float
    penetration: float
    mass: float
    impedance: float
    solref: tuple[float, float]
    solimp: tuple[float, float, float, float, float]
    friction: tuple[float, float, float]
    impratio: float
    dt: float
    notes: tuple[str, ...] = ()

    def pair_xml(self, geom1: str, geom2: str) -> str:
        """One MJCF ``<pair>`` element between ``geom1`` and ``geom2`` with these parameters."""
        sr = " ".join(f"{v:.9g}" for v in self.solref)
        si = " ".join(f"{v:.9g}" for v in self.solimp)
        fr = " ".join(f"{v:.9g}" for v in (self.friction[0], self.friction[0], *self.friction[1:], self.friction[2]))
        return (
            f'<pair geom1="{geom1}" geom2="{geom2}" condim="3" solref="{sr}" solimp="{si}" friction="{fr}" margin="0"/>'
        )

    def option_attrs(self) -> str:
        """The ``<option>`` attributes the pairs need: the elliptic cone and ``impratio``."""
        return f'cone="elliptic" impratio="{self.impratio:.9g}"'

    def mjcf(self, geom1: str = "soil", geoms: tuple[str, ...] = ("foot",)) -> str:
        """An MJCF fragment: the option attributes (as a comment) and a ``<contact>`` block of pairs."""
        lines = [
            f"<!-- aquarom soil {self.soil!r} at {self.load:.6g} N per foot: K = {self.stiffness:.6g} N/m, "
            f"C = {self.damping:.6g} N s/m, static penetration {self.penetration:.6g} m, contact mass {self.mass:.6g} kg -->",
            f"<!-- needs <option {self.option_attrs()}/> and timestep <= {self.dt:.6g} s -->",
        ]
        lines += [f"<!-- {n} -->" for n in self.notes]
        lines.append("<contact>")
        lines += ["  " + self.pair_xml(geom1, g) for g in geoms]
        lines.append("</contact>")
        return "\n".join(lines) + "\n"

    def to_dict(self) -> dict[str, Any]:
        """The fields as plain JSON-able values."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(self).items()}


def mujoco_contact(
    soil: SoilParams | str,
    *,
    load: float,
    mass: float,
    dt: float = 1e-3,
    impedance: float = 0.01,
    friction: str = "kinetic",
    width: float = 1e-3,
    shared: int = 1,
) -> MujocoContact:
    """MuJoCo ``solref``/``solimp``/friction equivalent to ``soil`` at the standing ``load`` (see the module text).

    Parameters
    ----------
    soil:
        The soil (a :class:`~aquarom.quadruped.soil.SoilParams` or a preset name).
    load:
        The standing load per foot W0 [N] (the linearisation point), > 0.
    mass:
        The contact's mass in MuJoCo [kg]: ``1 / model.body_invweight0[body, 0]`` of the foot's body
        (:func:`contact_mass`), > 0.
    dt:
        The step the model runs at [s] (for the stability caps), > 0.
    impedance:
        The constant impedance d [-], in (0, 0.5].
    friction:
        Which coefficient MuJoCo's single one carries: ``"kinetic"`` (sliding right) or ``"static"``.
    width:
        The solimp width [m] (irrelevant with a constant impedance), > 0.
    shared:
        How many such contacts push the same body [-] (the rig's block: 4): their rates add, so the
        stability caps are ``n b dt <= 1`` and ``sqrt(n s) dt <= 1``.
    """
    law = resolve_soil(soil)
    m = _positive("mass", mass, "kg")
    h = _positive("dt", dt, "s")
    _positive("width", width, "m")
    if not (isinstance(shared, int) and shared >= 1):
        raise ParameterError(f"shared = {shared!r} is not valid: must be an integer >= 1")
    hn = h * shared  # the step the stability caps see: n contacts on one body add their rates
    d = float(impedance)
    if not (0 < d <= 0.5):
        raise ParameterError(
            f"impedance = {impedance!r} is not valid: must be in (0, 0.5] (a soft spring, see the guide)"
        )
    if friction not in ("kinetic", "static"):
        raise ParameterError(f"friction = {friction!r} is not valid: must be 'kinetic' or 'static'")
    K, C, x0 = linearised_law(law, load)
    inv = 1.0 / m
    notes: list[str] = []
    s = K * (1 - d) * inv
    b = C * math.sqrt(1 - d) * inv
    if b * hn > 1.0:
        notes.append(
            f"damping capped: C = {C:.4g} N s/m needs b = {b:.4g} 1/s, above the explicit limit 1/(n dt) = "
            f"{1 / hn:.4g} 1/s (n = {shared}); exported b = 1/(n dt) (an effective damper of {C / (b * hn):.4g} N s/m)"
        )
        b = 1.0 / hn
    if math.sqrt(s * shared) * h > 1.0:
        notes.append(
            f"stiff: the contact mode sqrt(n s) = {math.sqrt(s * shared):.4g} rad/s needs dt <= "
            f"{1 / math.sqrt(s * shared):.3g} s (given {h:g} s)"
        )
    if x0 > 0.5 * TIP_RADIUS:
        notes.append(
            f"the static penetration {x0:.4g} m is deeper than the sphere-plane contact's validity (R/2): "
            "the soil does not carry the robot elastically"
        )
    # friction rows: creep slope D = b ip / ((1 - d) A~); aquarom's stick slope mu_s W0 / v_th
    stick = law.mu_static * float(load) / law.velocity_threshold
    ip = max(1.0, stick * (1 - d) * inv / b) if b > 0 else 1.0
    # stability of the friction rows: d_t (b/d) dt <= 1 with d_t = 1 / (1 + (1 - d) / (d ip))
    dt_max = min(1.0, d / (b * hn)) if b > 0 else 1.0
    if dt_max < 1.0:
        ip_max = (1 - d) * dt_max / (d * (1 - dt_max)) if dt_max < 1.0 else math.inf
        if ip > ip_max:
            notes.append(
                f"stick slope capped: aquarom's {stick:.4g} N s/m needs impratio {ip:.4g}, above the stable "
                f"{ip_max:.4g} at dt = {h:g} s"
            )
            ip = max(ip_max, 1e-3)
    mu = law.mu_kinetic if friction == "kinetic" else law.mu_static
    return MujocoContact(
        soil=law.name,
        stiffness=K,
        damping=C,
        load=float(load),
        penetration=x0,
        mass=m,
        impedance=d,
        solref=(-s, -b),
        solimp=(d, d, float(width), 0.5, 2.0),
        friction=(mu, 0.005, 0.0001),
        impratio=ip,
        dt=h,
        notes=tuple(notes),
    )


@dataclass(frozen=True)
class DrakeContact:
    """Drake point-contact properties equivalent to a soil law at a standing load (see the module text).

    Attributes
    ----------
    soil: the soil's name.
    point_contact_stiffness: K [N/m] of the contact (the pair's combined value).
    hunt_crossley_dissipation: h = C / W0 [s/m].
    mu_static, mu_dynamic: the friction coefficients [-].
    stiction_tolerance: the plant's regularisation speed, aquarom's v_th [m/s].
    load: the standing load per foot W0 [N]; penetration: W0/K [m].
    """

    soil: str
    point_contact_stiffness: float
    hunt_crossley_dissipation: float
    mu_static: float
    mu_dynamic: float
    stiction_tolerance: float
    load: float
    penetration: float

    def geometry_properties(self) -> dict[str, float]:
        """The values each of the two geometries carries (Drake combines stiffnesses in series: 2K each)."""
        return {
            "point_contact_stiffness": 2.0 * self.point_contact_stiffness,
            "hunt_crossley_dissipation": self.hunt_crossley_dissipation,
            "mu_static": self.mu_static,
            "mu_dynamic": self.mu_dynamic,
        }

    def sdf(self) -> str:
        """A ``<drake:proximity_properties>`` element for an SDFormat ``<collision>`` (both geometries take it)."""
        p = self.geometry_properties()
        body = "".join(f"  <drake:{k}>{v:.9g}</drake:{k}>\n" for k, v in p.items())
        return f"{self._comment()}<drake:proximity_properties>\n{body}</drake:proximity_properties>\n"

    def _comment(self) -> str:
        return (
            f"<!-- aquarom soil {self.soil!r} at {self.load:.6g} N per foot: K = {self.point_contact_stiffness:.6g} N/m "
            f"(each of the two geometries 2K), static penetration {self.penetration:.6g} m; plant: contact_model point, "
            f"stiction_tolerance {self.stiction_tolerance:.6g} m/s -->\n"
        )

    def urdf(self) -> str:
        """The same as a URDF ``<collision>`` child (``value`` attributes)."""
        p = self.geometry_properties()
        body = "".join(f'  <drake:{k} value="{v:.9g}"/>\n' for k, v in p.items())
        return f"{self._comment()}<drake:proximity_properties>\n{body}</drake:proximity_properties>\n"

    def to_dict(self) -> dict[str, Any]:
        """The fields as a plain dict (the pair's values; :meth:`geometry_properties` for each geometry's)."""
        return dataclasses.asdict(self)


def drake_contact(soil: SoilParams | str, *, load: float) -> DrakeContact:
    """Drake point-contact properties equivalent to ``soil`` at the standing ``load`` (see the module text).

    Parameters
    ----------
    soil:
        The soil (a :class:`~aquarom.quadruped.soil.SoilParams` or a preset name).
    load:
        The standing load per foot W0 [N] (the linearisation point), > 0.
    """
    law = resolve_soil(soil)
    K, C, x0 = linearised_law(law, load)
    return DrakeContact(
        soil=law.name,
        point_contact_stiffness=K,
        hunt_crossley_dissipation=C / float(load),
        mu_static=float(law.mu_static),
        mu_dynamic=float(law.mu_kinetic),
        stiction_tolerance=float(law.velocity_threshold),
        load=float(load),
        penetration=x0,
    )


def contact_mass(model: Any, geom: str) -> float:
    """The mass [kg] MuJoCo scales a contact of ``geom`` with against the world: 1 / ``body_invweight0``.

    Parameters
    ----------
    model:
        A compiled ``mujoco.MjModel``.
    geom:
        The moving geom's name.
    """
    mujoco = mujoco_module()
    gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, geom)
    if gid < 0:
        raise ParameterError(f"geom = {geom!r} is not in the model")
    inv = float(model.body_invweight0[model.geom_bodyid[gid], 0])
    if not inv > 0:
        raise ParameterError(f"geom {geom!r} is on a body without translational mobility (invweight0 = {inv!r})")
    return 1.0 / inv


def native_contact_mjcf(xml: str, contacts: dict[str, MujocoContact], ground: str = "soil") -> str:
    """The walker's MJCF (:func:`~.mjcf.build_mjcf`) with MuJoCo's native contact between ``ground`` and each
    foot geom of ``contacts`` (name -> parameters) on: the contact flag no longer disabled, every other geom
    excluded from collisions, the option's cone and impratio set. The soil actuators stay (at zero).

    Parameters
    ----------
    xml:
        The walker's MJCF text.
    contacts:
        Foot geom name -> its :class:`MujocoContact` (one impratio: the first's is used).
    ground:
        The ground geom's name.
    """
    if not contacts:
        raise ParameterError("contacts is empty: name at least one foot geom")
    if '<flag contact="disable"/>' not in xml:
        raise ParameterError("the MJCF has no '<flag contact=\"disable\"/>': not the walker's model")
    first = next(iter(contacts.values()))
    out = xml.replace('    <flag contact="disable"/>\n', "")
    out = out.replace('solver="Newton"', f'solver="Newton" {first.option_attrs()}', 1)
    out = re.sub(r'integrator="[A-Za-z]+"', 'integrator="implicitfast"', out, count=1)
    out = out.replace("  <asset>", '  <default><geom contype="0" conaffinity="0"/></default>\n  <asset>', 1)
    pairs = "".join("    " + c.pair_xml(ground, g) + "\n" for g, c in contacts.items())
    return out.replace("  <actuator>", f"  <contact>\n{pairs}  </contact>\n  <actuator>", 1)


def _standing_load(robot: RobotParams) -> float:
    return max(robot.underwater_weight(), 0.0) / 4.0


def export_contact(
    engine: str,
    soil: SoilParams | str = DEFAULT_SOIL,
    *,
    robot: RobotParams | None = None,
    load: float | None = None,
    dt: float = 1e-3,
    fmt: str = "xml",
) -> str:
    """The exported contact of ``soil`` for ``engine`` as text: MJCF pairs (mujoco), SDFormat or URDF
    (drake), or JSON (either, ``fmt="json"``), linearised at ``load`` (default: the robot's standing load).

    For MuJoCo the contact mass is read from the walker's compiled model (each foot's body).

    Parameters
    ----------
    engine:
        ``"mujoco"`` or ``"drake"``.
    soil:
        The soil (a :class:`~aquarom.quadruped.soil.SoilParams` or a preset name).
    robot:
        The robot (default: the paper's).
    load:
        The standing load per foot W0 [N] (default: a quarter of the robot's underwater weight).
    dt:
        The step the MuJoCo model runs at [s].
    fmt:
        ``"xml"`` (MJCF / SDFormat), ``"urdf"`` (drake) or ``"json"``.
    """
    import json

    if engine not in ENGINES:
        raise ParameterError(f"engine = {engine!r} is not valid: must be one of {', '.join(ENGINES)}")
    if fmt not in ("xml", "urdf", "json") or (fmt == "urdf" and engine != "drake"):
        raise ParameterError(
            f"fmt = {fmt!r} is not valid for {engine}: must be 'xml' or 'json'"
            + (" or 'urdf'" if engine == "drake" else "")
        )
    law = resolve_soil(soil)
    from .params import ROBOTS

    rob = robot if robot is not None else ROBOTS["paper"]
    w = _standing_load(rob) if load is None else _positive("load", load, "N")
    if engine == "drake":
        dc = drake_contact(law, load=w)
        if fmt == "json":
            return (
                json.dumps(
                    {
                        **dc.to_dict(),
                        "geometry_properties": dc.geometry_properties(),
                        "limitations": list(DRAKE_LIMITATIONS),
                    },
                    indent=2,
                )
                + "\n"
            )
        return dc.urdf() if fmt == "urdf" else dc.sdf()
    contacts = _walker_contacts(rob, law, w, dt)
    if fmt == "json":
        return (
            json.dumps(
                {g: c.to_dict() for g, c in contacts.items()} | {"limitations": list(MUJOCO_LIMITATIONS)}, indent=2
            )
            + "\n"
        )
    first = next(iter(contacts.values()))
    head = first.mjcf("soil", ()).split("<contact>")[0]
    pairs = "".join("  " + c.pair_xml("soil", g) + "\n" for g, c in contacts.items())
    return f"{head}<contact>\n{pairs}</contact>\n"


def _walker_handle(robot: RobotParams, servo: ServoParams, options: StepOptions, stance: Any) -> Any:
    from .mjcf import build_model

    return build_model(robot, servo, options, stance)


def _walker_contacts(
    robot: RobotParams, law: SoilParams, load: float, dt: float, stance: Any = None
) -> dict[str, MujocoContact]:
    from .setpoints import gait_from_preset

    st = gait_from_preset().stance_point() if stance is None else stance
    h = _walker_handle(robot, ServoParams(), StepOptions(dt=dt), st)
    return {
        f"{L}_foot": mujoco_contact(law, load=load, mass=contact_mass(h.model, f"{L}_foot"), dt=dt) for L in LEG_NAMES
    }


# -----------------------------------------------------------------------------
# side by side: the rig (a block on four feet) and the walk
# -----------------------------------------------------------------------------
#: the rig's feet: centres in the block's frame [m] (the walker's footprint, roughly)
_RIG_FEET = ((0.15, 0.1), (0.15, -0.1), (-0.15, 0.1), (-0.15, -0.1))
#: the rig's phases: settle, creep (drag 0.5 mu_k W), slide (drag 1.5 mu_s W) [s]
_RIG_PHASES = (1.0, 1.0, 0.5)


def _rig_protocol(law: SoilParams, weight: float) -> tuple[tuple[float, float], ...]:
    """``((duration [s], horizontal drag [N]), ...)`` of the three phases."""
    t1, t2, t3 = _RIG_PHASES
    return ((t1, 0.0), (t2, 0.5 * law.mu_kinetic * weight), (t3, 1.5 * law.mu_static * weight))


def _rig_aquarom(law: SoilParams, mass: float, weight: float, radius: float, dt: float) -> dict[str, float]:
    """The rig under aquarom's law, linearly implicit like the multibody loop (4 equal feet, translation only)."""
    p, pd, vx, x = 0.0, 0.0, 0.0, 0.0
    both = law.damping_mode == "both"
    out: dict[str, float] = {}
    for phase, (dur, drag) in enumerate(_rig_protocol(law, weight)):
        n = int(round(dur / dt))
        xs = []
        for _ in range(n):
            # normal: M pdd = W - 4 (spring(p) + c pd_next) for pd_next > 0 (or both ways)
            spring = float(law.stiffness * max(p, 0.0) ** (1.0 if law.force_law == "linear" else law.exponent))
            c = law.damping if p > 0 else 0.0
            if law.force_law == "nonlinear":
                u = min(max(p / law.full_damping_depth, 0.0), 1.0)
                c *= u * u * (3 - 2 * u)
            pd_new = (mass * pd / dt + weight - 4 * spring) / (mass / dt + 4 * c) if p > 0 else pd + dt * weight / mass
            if p > 0 and pd_new < 0 and not both:
                pd_new = (mass * pd / dt + weight - 4 * spring) / (mass / dt)
            normal = max(0.0, spring + c * (pd_new if (both or pd_new > 0) else 0.0)) if p > 0 else 0.0
            pd = pd_new
            p += dt * pd
            # tangential: secant slope of the stick-slip law, implicit in the new velocity
            sp = abs(vx)
            mu = (
                float(friction_coefficient(max(sp, law.velocity_threshold), law))
                if sp > law.velocity_threshold
                else law.mu_static
            )
            slope = 4 * mu * normal / (sp if sp > law.velocity_threshold else law.velocity_threshold)
            vx = (mass * vx / dt + drag) / (mass / dt + slope)
            x += dt * vx
            xs.append(vx)
        _rig_record(out, phase, normal, p, float(np.mean(xs[n // 2 :])), vx)
    return out


def _rig_record(out: dict[str, float], phase: int, normal: float, pen: float, mean_v: float, end_v: float) -> None:
    if phase == 0:
        out["normal_n"] = normal
        out["penetration_m"] = pen
    elif phase == 1:
        out["creep_speed_m_s"] = mean_v
    else:
        out["slide_speed_m_s"] = end_v


def _rig_mjcf(mass: float, weight: float, radius: float, dt: float, contact: MujocoContact | None) -> str:
    feet = "".join(
        f'      <geom name="foot{i}" type="sphere" size="{radius:.9g}" pos="{fx:.9g} {fy:.9g} 0"/>\n'
        for i, (fx, fy) in enumerate(_RIG_FEET)
    )
    opt = contact.option_attrs() if contact is not None else 'cone="elliptic"'
    pairs = "" if contact is None else "".join(f"    {contact.pair_xml('soil', f'foot{i}')}\n" for i in range(4))
    return (
        '<mujoco model="aquarom-contact-rig">\n'
        '  <compiler inertiafromgeom="false"/>\n'
        f'  <option timestep="{dt:.9g}" integrator="Euler" gravity="0 0 {-weight / mass:.9g}" {opt}/>\n'
        '  <default><geom contype="0" conaffinity="0"/></default>\n'
        '  <worldbody>\n    <geom name="soil" type="plane" size="5 5 0.1"/>\n'
        f'    <body name="block" pos="0 0 {radius:.9g}">\n'
        '      <joint name="x" type="slide" axis="1 0 0"/><joint name="y" type="slide" axis="0 1 0"/>'
        '<joint name="z" type="slide" axis="0 0 1"/>\n'
        f'      <inertial pos="0 0 0" mass="{mass:.9g}" diaginertia="1 1 1"/>\n{feet}    </body>\n  </worldbody>\n'
        f"  <contact>\n{pairs}  </contact>\n</mujoco>\n"
    )


def _rig_mujoco(law: SoilParams, mass: float, weight: float, radius: float, dt: float) -> dict[str, Any]:
    mujoco = mujoco_module()
    probe = mujoco.MjModel.from_xml_string(_rig_mjcf(mass, weight, radius, dt, None))
    mc = mujoco_contact(law, load=weight / 4, mass=contact_mass(probe, "foot0"), dt=dt, shared=4)
    m = mujoco.MjModel.from_xml_string(_rig_mjcf(mass, weight, radius, dt, mc))
    d = mujoco.MjData(m)
    out: dict[str, Any] = {"notes": list(mc.notes)}
    f6 = np.zeros(6)
    for phase, (dur, drag) in enumerate(_rig_protocol(law, weight)):
        n = int(round(dur / dt))
        vs = np.empty(n)
        d.xfrc_applied[1, 0] = drag
        for i in range(n):
            mujoco.mj_step(m, d)
            vs[i] = d.qvel[0]
        normals = []
        for c in range(d.ncon):
            mujoco.mj_contactForce(m, d, c, f6)
            normals.append(f6[0])
        # penetration from the block's height (the feet start just touching)
        nm = float(np.mean(normals)) if normals else 0.0
        _rig_record(out, phase, nm, float(-d.qpos[2]), float(np.mean(vs[n // 2 :])), float(vs[-1]))
    return out


def _rig_drake(law: SoilParams, mass: float, weight: float, radius: float, dt: float) -> dict[str, Any]:
    from pydrake.geometry import AddContactMaterial, HalfSpace, ProximityProperties, Sphere
    from pydrake.math import RigidTransform
    from pydrake.multibody.math import SpatialForce
    from pydrake.multibody.plant import (
        AddMultibodyPlant,
        CoulombFriction,
        ExternallyAppliedSpatialForce,
        MultibodyPlantConfig,
    )
    from pydrake.multibody.tree import SpatialInertia, UnitInertia
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    dc = drake_contact(law, load=weight / 4)
    gp = dc.geometry_properties()
    builder = DiagramBuilder()
    cfg = MultibodyPlantConfig(
        time_step=dt,
        contact_model="point",
        discrete_contact_approximation="lagged",
        stiction_tolerance=dc.stiction_tolerance,
    )
    plant, _ = AddMultibodyPlant(cfg, builder)
    # a large rotational inertia: the friction at the soil, below the centre, would otherwise pitch the block
    body = plant.AddRigidBody("block", SpatialInertia(mass, np.zeros(3), UnitInertia(1e3, 1e3, 1e3)))  # pyright: ignore[reportArgumentType, reportCallIssue]  (pydrake stubs want float64 ndarrays)

    def props() -> Any:
        pp = ProximityProperties()
        AddContactMaterial(
            dissipation=gp["hunt_crossley_dissipation"],
            point_stiffness=gp["point_contact_stiffness"],
            friction=CoulombFriction(gp["mu_static"], gp["mu_dynamic"]),
            properties=pp,
        )
        return pp

    for i, (fx, fy) in enumerate(_RIG_FEET):
        plant.RegisterCollisionGeometry(body, RigidTransform([fx, fy, 0.0]), Sphere(radius), f"foot{i}", props())  # pyright: ignore[reportArgumentType, reportCallIssue]  (pydrake stubs want float64 ndarrays)
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), HalfSpace(), "soil", props())
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -weight / mass])
    plant.Finalize()
    diagram = builder.Build()
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    pc = plant.GetMyMutableContextFromRoot(ctx)
    plant.SetFreeBodyPose(pc, body, RigidTransform([0.0, 0.0, radius]))  # pyright: ignore[reportArgumentType, reportCallIssue]  (pydrake stubs want float64 ndarrays)
    port = plant.get_applied_spatial_force_input_port()
    out: dict[str, Any] = {}
    t = 0.0
    for phase, (dur, drag) in enumerate(_rig_protocol(law, weight)):
        f = ExternallyAppliedSpatialForce()
        f.body_index = body.index()
        f.p_BoBq_B = np.zeros(3)
        f.F_Bq_W = SpatialForce(np.zeros(3), np.array([drag, 0.0, 0.0]))  # pyright: ignore[reportArgumentType, reportCallIssue]  (pydrake stubs want float64 ndarrays)
        port.FixValue(pc, [f])
        n = int(round(dur / dt))
        vs = np.empty(n)
        for i in range(n):
            t += dt
            sim.AdvanceTo(t)
            vs[i] = plant.EvalBodySpatialVelocityInWorld(pc, body).translational()[0]
        cr = plant.get_contact_results_output_port().Eval(pc)
        normals = [abs(cr.point_pair_contact_info(i).contact_force()[2]) for i in range(cr.num_point_pair_contacts())]
        pens = [cr.point_pair_contact_info(i).point_pair().depth for i in range(cr.num_point_pair_contacts())]
        _rig_record(
            out,
            phase,
            float(np.mean(normals)) if normals else 0.0,
            float(np.mean(pens)) if pens else 0.0,
            float(np.mean(vs[n // 2 :])),
            float(vs[-1]),
        )
    return out


def compare_rig(
    soil: SoilParams | str = "soft-clay",
    *,
    robot: RobotParams | None = None,
    dt: float = 1e-3,
    engines: tuple[str, ...] = ("aquarom", "mujoco", "drake"),
) -> list[dict[str, Any]]:
    """The soil law and its exports side by side on a block on four spherical feet (the robot's mass and
    underwater weight), dropped onto the soil (1 s), dragged at 0.5 mu_k W (1 s: the creep), then at
    1.5 mu_s W (0.5 s: sliding). One row per engine: the normal force per foot [N] and penetration [m]
    after settling, the mean creep speed [m/s], the sliding speed at the end [m/s], and the expectation
    (``W0/K``; sliding ``(F - mu_k W) t / M``) as the first row. ``drake`` is skipped (row with
    ``skipped``) when pydrake is not installed.

    Parameters
    ----------
    soil:
        The soil (a :class:`~aquarom.quadruped.soil.SoilParams` or a preset name).
    robot:
        The robot whose mass and underwater weight the block has (default: the paper's).
    dt:
        The exported engines' step [s] (aquarom's law runs at dt/10 as the reference).
    engines:
        Any of ``"aquarom"``, ``"mujoco"``, ``"drake"``.
    """
    from .params import ROBOTS

    law = resolve_soil(soil)
    h = _positive("dt", dt, "s")
    bad = [e for e in engines if e not in ("aquarom", "mujoco", "drake")]
    if bad:
        raise ParameterError(f"engines = {bad!r} is not valid: each must be 'aquarom', 'mujoco' or 'drake'")
    rob = robot if robot is not None else ROBOTS["paper"]
    mass = rob.total_mass
    weight = _positive("the robot's underwater weight", rob.underwater_weight(), "N")
    radius = rob.leg.foot_radius
    K, _, x0 = linearised_law(law, weight / 4)
    t3, f3 = _rig_protocol(law, weight)[2]
    rows: list[dict[str, Any]] = [
        {
            "engine": "expected",
            "normal_n": weight / 4,
            "penetration_m": x0,
            "creep_speed_m_s": 0.5
            * law.mu_kinetic
            * weight
            / (4 * law.mu_static * weight / 4 / law.velocity_threshold),
            "slide_speed_m_s": (f3 - law.mu_kinetic * weight) * t3 / mass,
        }
    ]
    for e in engines:
        t0 = time.perf_counter()
        if e == "aquarom":
            row: dict[str, Any] = _rig_aquarom(law, mass, weight, radius, h / 10)
        elif e == "mujoco":
            row = _rig_mujoco(law, mass, weight, radius, h)
        else:
            try:
                import pydrake  # noqa: F401
            except ImportError:
                rows.append({"engine": e, "skipped": "pydrake is not installed (pip install 'aquarom[contact]')"})
                continue
            row = _rig_drake(law, mass, weight, radius, h)
        rows.append({"engine": e, **row, "wall_s": time.perf_counter() - t0})
    return rows


def _walk_metrics(
    engine: str,
    t: np.ndarray,
    x: np.ndarray,
    feet: np.ndarray,
    normal: np.ndarray,
    pen: np.ndarray,
    tau: np.ndarray,
    start: float,
) -> dict[str, Any]:
    """Metrics over the samples from ``start`` [s]: speed, normal force and penetration in contact, slip, torque."""
    w = t >= start - 1e-9
    tt, xx = t[w], x[w]
    fz, pp = normal[w], pen[w]
    contact = pp > 0
    ft = feet[w][..., :2]
    # slip: horizontal foot travel between consecutive samples both in contact, over the time in contact
    both = contact[1:] & contact[:-1]
    step = np.linalg.norm(np.diff(ft, axis=0), axis=-1)
    dtl = np.diff(tt)[:, None] * np.ones((1, both.shape[1]))
    in_t = float(np.sum(dtl[both]))
    return {
        "engine": engine,
        "speed_m_s": float((xx[-1] - xx[0]) / (tt[-1] - tt[0])),
        "mean_normal_n": float(fz[contact].mean()) if contact.any() else 0.0,
        "peak_normal_n": float(fz.max()),
        "mean_penetration_m": float(pp[contact].mean()) if contact.any() else 0.0,
        "max_penetration_m": float(pp.max()),
        "slip_speed_m_s": float(np.sum(step[both]) / in_t) if in_t > 0 else 0.0,
        "duty_factor": float(contact.mean()),
        "peak_torque_n_m": float(np.abs(tau[w]).max()),
    }


def compare_walk(
    soil: SoilParams | str = "soft-clay",
    *,
    gait: Any = None,
    cycles: int = 2,
    robot: RobotParams | None = None,
    servo: ServoParams | None = None,
    options: StepOptions | None = None,
    engines: tuple[str, ...] = ("aquarom", "mujoco"),
) -> list[dict[str, Any]]:
    """The walker's gait with aquarom's soil law (:func:`~.sim.simulate`), with MuJoCo's native contact
    (the exported :func:`mujoco_contact` pairs on, the soil actuators at zero, the same servos, setpoints,
    step and start) and in Drake (:func:`walk_in_drake`: the same MJCF with the loop closures
    as ball constraints, PD actuators, the exported :func:`drake_contact`), measured over the last ``cycles``
    gait cycles: walking speed [m/s], mean and peak normal force per foot [N], mean and largest penetration
    [m], slip speed of the feet in contact [m/s], contact duty factor [-], peak joint torque [N m] (Drake's
    row also the ball constraints' largest error [m]). One row per engine (``aquarom``, ``mujoco-native``,
    ``drake``); the exported engines' rows carry the export's notes; a ``drake`` row has ``skipped`` when
    pydrake is not installed.

    Parameters
    ----------
    soil:
        The soil (a :class:`~aquarom.quadruped.soil.SoilParams` or a preset name).
    gait:
        The gait (default: ``gait_from_preset("walk_demo")``).
    cycles:
        Gait cycles after the ramp [-], >= 1.
    robot:
        The robot (default: the paper's).
    servo:
        The servo gains (default: :class:`ServoParams`).
    options:
        The step options (default: :class:`StepOptions`).
    engines:
        Which to run: ``"aquarom"`` (always run: the reference), ``"mujoco"``, ``"drake"``.
    """
    from .params import ROBOTS
    from .setpoints import gait_from_preset
    from .sim import simulate

    law = resolve_soil(soil)
    if not (isinstance(cycles, int) and cycles >= 1):
        raise ParameterError(f"cycles = {cycles!r} is not valid: must be an integer >= 1")
    bad = [e for e in engines if e not in ("aquarom", "mujoco", "drake")]
    if bad:
        raise ParameterError(f"engines = {bad!r} is not valid: each must be 'aquarom', 'mujoco' or 'drake'")
    rob = robot if robot is not None else ROBOTS["paper"]
    g = gait if gait is not None else gait_from_preset()
    sv = servo or ServoParams()
    opts = options or StepOptions()
    period = float(g.period)
    # (a) aquarom's law
    t0 = time.perf_counter()
    res = simulate(rob, g, soil=law, cycles=cycles, servo=sv, solver=opts)
    wall_a = time.perf_counter() - t0
    res.raise_for_status()
    start = float(res.t[-1]) - cycles * period
    feet_a = np.stack([np.stack([res[f"{L}_foot_{a}"] for a in "xyz"], axis=-1) for L in LEG_NAMES], axis=1)
    rows = [
        {
            **_walk_metrics(
                "aquarom",
                res.t,
                res["x"],
                feet_a,
                res.foot_array("normal"),
                res.foot_array("penetration"),
                res.joint_array("torque"),
                start,
            ),
            "wall_s": wall_a,
        }
    ]
    if "mujoco" in engines:
        rows.append(_walk_mujoco_native(law, g, cycles, rob, sv, opts, start))
    if "drake" in engines:
        try:
            import pydrake  # noqa: F401
        except ImportError:
            rows.append({"engine": "drake", "skipped": "pydrake is not installed (pip install 'aquarom[contact]')"})
            return rows
        rows.append(walk_in_drake(law, gait=g, cycles=cycles, robot=rob, servo=sv, options=opts))
    return rows


def _walk_mujoco_native(
    law: SoilParams, g: Any, cycles: int, rob: RobotParams, sv: ServoParams, opts: StepOptions, start: float
) -> dict[str, Any]:
    """The walk with MuJoCo's native contact with the exported parameters (one row of :func:`compare_walk`)."""
    from .controller import ServoController
    from .physics import Physics

    period = float(g.period)
    t0 = time.perf_counter()
    mujoco = mujoco_module()
    dt = opts.dt
    ramp = period
    walk = ramp + cycles * period + opts.log_dt
    n_steps = int(round((opts.settle_time + walk) / dt))
    log_every = max(1, int(round(opts.log_dt / dt)))
    t_grid = np.arange(n_steps + 1) * dt
    ctl = ServoController.from_gait(g, rob.leg, sv, t_grid, settle_time=opts.settle_time, ramp_time=ramp)
    handle = _walker_handle(rob, sv, opts, g.stance_point())
    load = _standing_load(rob)
    contacts = {
        f"{L}_foot": mujoco_contact(law, load=load, mass=contact_mass(handle.model, f"{L}_foot"), dt=dt)
        for L in LEG_NAMES
    }
    xml = native_contact_mjcf(handle.xml, contacts)
    native = dataclasses.replace(handle, model=mujoco.MjModel.from_xml_string(xml), xml=xml)
    phys = Physics(native, rob)
    ctl.on_branch(np.tile(native.pose["q"], 4))
    phys.stand(ctl.start, law)
    m, d = phys.model, phys.data
    sa = native.servo_act.ravel()
    foot_geom = [native.id("geom", f"{L}_foot") for L in LEG_NAMES]
    leg_of = {gid: i for i, gid in enumerate(foot_geom)}
    gain = sv.velocity_feedforward * sv.kd / sv.kp
    n_log = n_steps // log_every + 1
    t_l = np.zeros(n_log)
    x_l = np.zeros(n_log)
    feet_l = np.zeros((n_log, 4, 3))
    fn_l = np.zeros((n_log, 4))
    pen_l = np.zeros((n_log, 4))
    tau_l = np.zeros((n_log, 8))
    f6 = np.zeros(6)
    k = 0
    status = "success"
    for step in range(n_steps + 1):
        if step % log_every == 0:
            t_l[k], x_l[k] = d.time, d.qpos[0]
            feet_l[k] = d.site_xpos[native.foot_site]
            for c in range(d.ncon):
                con = d.contact[c]
                leg = leg_of.get(int(con.geom2), leg_of.get(int(con.geom1)))
                if leg is not None:
                    mujoco.mj_contactForce(m, d, c, f6)
                    fn_l[k, leg] = f6[0]
                    pen_l[k, leg] = -con.dist
            tau_l[k] = d.actuator_force[sa]
            k += 1
        if step == n_steps:
            break
        d.ctrl[sa] = ctl.q_ref[step] + gain * ctl.qd_ref[step]
        mujoco.mj_step(m, d)
        if not np.all(np.isfinite(d.qpos)) or abs(d.qpos[2]) > 10:
            status = "diverged"
            break
    wall_b = time.perf_counter() - t0
    if status != "success":
        return {"engine": "mujoco-native", "status": status, "notes": list(next(iter(contacts.values())).notes)}
    return {
        **_walk_metrics("mujoco-native", t_l[:k], x_l[:k], feet_l[:k], fn_l[:k], pen_l[:k], tau_l[:k], start),
        "wall_s": wall_b,
        "notes": list(next(iter(contacts.values())).notes),
    }


def format_table(rows: list[dict[str, Any]]) -> str:
    """The rows of :func:`compare_rig` or :func:`compare_walk` as a plain-text table (numbers to 4 digits)."""
    if not rows:
        return ""
    cols = [c for c in rows[0] if c not in ("notes",)]
    for r in rows[1:]:
        cols += [c for c in r if c not in cols and c != "notes"]

    def cell(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.4g}"
        return "" if v is None else str(v)

    table = [cols] + [[cell(r.get(c)) for c in cols] for r in rows]
    widths = [max(len(row[i]) for row in table) for i in range(len(cols))]
    lines = ["  ".join(s.ljust(w) for s, w in zip(row, widths)).rstrip() for row in table]
    for r in rows:
        for n in r.get("notes", []) or []:
            lines.append(f"note ({r['engine']}): {n}")
    return "\n".join(lines) + "\n"


# -----------------------------------------------------------------------------
# the walker in Drake
# -----------------------------------------------------------------------------
# The multibody walker in Drake: the same MJCF, the loop closures as SAP ball constraints, the exported soil.
#
# :func:`build_drake_walker` parses the MJCF the library generates (:func:`~.mjcf.build_mjcf`) with
# Drake's MJCF parser, after stripping what that parser does not read or must not see:
#
# * the ``connect`` equalities (the five-bar loop closures), which the parser ignores: each is added
#   back as ``MultibodyPlant.AddBallConstraint(coupler1, E - B1, coupler2, E - B2)`` (the closing
#   joint E on both distal links, the points of the MJCF's ``L_E1``/``L_E2`` sites), which needs the
#   discrete plant with the SAP solver (``discrete_contact_approximation = "lagged"``: SAP with the
#   Hunt-Crossley dissipation of the exported properties; ``"sap"`` itself would replace it by a
#   linear Kelvin-Voigt damper);
# * the actuators: the eight servos become Drake's **PD-controlled joint actuators**
#   (``JointActuator.set_controller_gains(PdControllerGains(kp, kd))``, effort limit = the servo's
#   torque limit), which SAP integrates implicitly with the saturation inside the solve, the same
#   treatment as aquarom's linearly implicit servo (a LeafSystem applying the PD torque from the
#   step's start state would be explicit, and with kp = 2000 N m/rad on links of 0.06 kg unstable
#   at 1 ms). The desired state is ``(q_ref, ff qd_ref)`` from the same setpoint table
#   (:class:`~.controller.ServoController`, the gait's inverse kinematics), so the torque is
#   ``kp (q_ref - q) + kd (ff qd_ref - qd)`` exactly as in the MJCF's servo actuators;
#   the integral term (``ki``) has no Drake counterpart and is refused; the soil actuators go (the
#   exported contact replaces them);
# * ``gravcomp`` (buoyancy), which the parser ignores: each body gets the same upward force
#   ``gravcomp m g`` at its centre of mass as a constant externally applied spatial force, so the
#   net weight and its distribution over the bodies are the aquarom run's (the robot's hydrodynamic
#   model, :attr:`RobotParams.hydro`, must be off: its centre-of-buoyancy bodies, drag and added
#   mass are MuJoCo-only and refused here);
# * sites, lights, textures, the ``<visual>`` block (not read by the parser).
#
# The ground is a ``HalfSpace`` and the feet the MJCF's spheres (radius R), both with the exported
# point-contact properties (:meth:`~.contact_export.DrakeContact.geometry_properties`: each geometry
# ``2K``, Drake's series combination gives ``K``); every other collision pair is filtered out.
# Joint angles equal MuJoCo's ``qpos`` (the parser turns a hinge's ``ref`` into its default angle),
# so the start state is the aquarom run's (:meth:`~.physics.Physics.stand`).
#: the MJCF's elements Drake's parser does not read (stripped before parsing, see the module text)
_STRIP = (
    (r"  <equality>.*?</equality>\n", re.S),
    (r"  <actuator>.*?</actuator>\n", re.S),
    (r"  <visual>.*?</visual>\n", re.S),
    (r"  <asset>.*?</asset>\n", re.S),
    (r' gravcomp="[^"]*"', 0),
    (r"\s*<site [^>]*/>", 0),
    (r"\s*<light [^>]*/>", 0),
    (r"\s*<flag [^>]*/>", 0),
    (r' material="[^"]*"', 0),
    (r' (timestep|integrator)="[^"]*"', 0),
)


def drake_mjcf(xml: str) -> str:
    """The walker's MJCF (:func:`~.mjcf.build_mjcf`) stripped for Drake's parser: no equalities, actuators,
    ``gravcomp``, sites, lights, assets or visual settings (each is rebuilt in Drake or not needed).

    Parameters
    ----------
    xml:
        The walker's MJCF text.
    """
    if "<equality>" not in xml or "<actuator>" not in xml:
        raise ParameterError("the MJCF has no <equality> or <actuator> block: not the walker's model")
    for pat, flags in _STRIP:
        xml = re.sub(pat, "", xml, flags=flags)
    return xml


def _v3(xy: np.ndarray) -> np.ndarray:
    """Leg-plane vector (x forward, y up) to the body frame (x, 0, z) (as :func:`~.mjcf._plane_to_3d`)."""
    return np.array([float(xy[0]), 0.0, float(xy[1])])


@dataclass
class DrakeWalker:
    """The Drake model of the walker and what its loop needs.

    Attributes
    ----------
    plant, scene_graph, diagram, simulator, context: the pydrake objects (``context`` is the plant's).
    handle: the MuJoCo :class:`~.mjcf.ModelHandle` of the same MJCF (for the start state and the masses).
    contact: the exported :class:`~.contact_export.DrakeContact`.
    couplers: ``(4, 2)`` the coupler bodies per leg.
    p_e: ``(2, 3)`` the closing joint E in coupler 1's and coupler 2's frames [m].
    p_foot: ``(3,)`` the foot centre in the foot link's frame [m]; foot_link: 1 or 2.
    actuators: the eight joint actuators in :data:`~.params.JOINT_NAMES` order.
    foot_geoms: the four foot sphere geometry ids; buoyancy: the total upward force [N].
    """

    plant: Any
    scene_graph: Any
    diagram: Any
    simulator: Any
    context: Any
    handle: Any
    contact: Any
    couplers: list[list[Any]]
    p_e: np.ndarray
    p_foot: np.ndarray
    foot_link: int
    actuators: list[Any]
    foot_geoms: list[Any]
    buoyancy: float

    def closure_errors(self) -> np.ndarray:
        """``(4,)`` distance [m] between the two distal links' points E of each leg (the ball constraints' error)."""
        out = np.empty(4)
        for L in range(4):
            a = self.plant.EvalBodyPoseInWorld(self.context, self.couplers[L][0]).multiply(self.p_e[0])
            b = self.plant.EvalBodyPoseInWorld(self.context, self.couplers[L][1]).multiply(self.p_e[1])
            out[L] = float(np.linalg.norm(np.asarray(a) - np.asarray(b)))
        return out

    def feet(self) -> np.ndarray:
        """``(4, 3)`` the foot centres in the world [m]."""
        k = self.foot_link - 1
        return np.array(
            [
                np.asarray(self.plant.EvalBodyPoseInWorld(self.context, c[k]).multiply(self.p_foot))
                for c in self.couplers
            ]
        )

    def foot_contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """``((4,) normal force [N], (4,) penetration [m])`` of the feet now (0 where a foot is out of contact)."""
        cr = self.plant.get_contact_results_output_port().Eval(self.context)
        inspector = self.scene_graph.model_inspector()
        fn, pen = np.zeros(4), np.zeros(4)
        leg_of = {g: i for i, g in enumerate(self.foot_geoms)}
        for i in range(cr.num_point_pair_contacts()):
            info = cr.point_pair_contact_info(i)
            pp = info.point_pair()
            leg = leg_of.get(pp.id_A, leg_of.get(pp.id_B))
            if leg is None:  # pragma: no cover - every other pair is filtered out
                raise RuntimeError(f"unexpected contact {inspector.GetName(pp.id_A)} / {inspector.GetName(pp.id_B)}")
            fn[leg] = abs(float(info.contact_force()[2]))
            pen[leg] = float(pp.depth)
        return fn, pen

    def torques(self) -> np.ndarray:
        """``(8,)`` the joint actuators' torques [N m] (the PD controllers' net actuation), JOINT_NAMES order."""
        u = np.asarray(self.plant.get_net_actuation_output_port().Eval(self.context))
        return np.array([u[a.input_start()] for a in self.actuators])

    def trunk_x(self) -> float:
        """The trunk centre's forward position [m]."""
        return float(self.plant.GetPositions(self.context)[4])


def build_drake_walker(
    robot: RobotParams,
    servo: ServoParams,
    options: StepOptions,
    gait: Any,
    soil: SoilParams | str,
    *,
    load: float | None = None,
) -> DrakeWalker:
    """The walker of ``robot`` (assembled at ``gait``'s stance point) in Drake on ``soil``'s exported point contact
    (see the module text), placed in the aquarom run's start pose (:meth:`~.physics.Physics.stand` at the first setpoint).

    Parameters
    ----------
    robot:
        The robot (its hydrodynamic model must be off).
    servo:
        The servo gains and torque limit (``ki`` must be 0: Drake's PD actuators have no integral term).
    options:
        The step options: ``dt`` [s] is the discrete plant's step.
    gait:
        The gait (its stance point assembles the legs).
    soil:
        The soil (a :class:`~aquarom.quadruped.soil.SoilParams` or a preset name).
    load:
        The standing load per foot W0 [N] the contact is linearised at (default: a quarter of the underwater weight).
    """
    from pydrake.geometry import (
        AddContactMaterial,
        CollisionFilterDeclaration,
        GeometrySet,
        HalfSpace,
        ProximityProperties,
        Role,
        RoleAssign,
    )
    from pydrake.math import RigidTransform
    from pydrake.multibody.math import SpatialForce
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import (
        AddMultibodyPlant,
        CoulombFriction,
        ExternallyAppliedSpatialForce,
        MultibodyPlantConfig,
    )
    from pydrake.multibody.tree import PdControllerGains
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    from .mjcf import build_model

    law = resolve_soil(soil)
    if robot.hydro.enabled:
        raise ParameterError(
            "robot.hydro.enabled = True is not valid for the Drake walker: its buoyancy points, drag and added mass "
            "are MuJoCo-only; must be off (gravcomp buoyancy is carried over)"
        )
    if servo.ki != 0:
        raise ParameterError(
            f"servo.ki = {servo.ki!r} N m/(rad s) is not valid for the Drake walker: Drake's PD actuators have no "
            "integral term; must be 0"
        )
    w0 = _standing_load(robot) if load is None else float(load)
    dc = drake_contact(law, load=w0)
    handle = build_model(robot, servo, options, gait.stance_point())
    xml = drake_mjcf(handle.xml)

    builder = DiagramBuilder()
    cfg = MultibodyPlantConfig(
        time_step=float(options.dt),
        contact_model="point",
        discrete_contact_approximation="lagged",
        stiction_tolerance=dc.stiction_tolerance,
    )
    plant, sg = AddMultibodyPlant(cfg, builder)
    (inst,) = Parser(plant).AddModelsFromString(xml, "xml")
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -float(robot.gravity)])
    pose = handle.pose
    k = robot.leg.foot_link
    p_e = np.stack([_v3(pose["E"] - pose["B1"]), _v3(pose["E"] - pose["B2"])])
    p_foot = _v3(pose["P"] - pose[f"B{k}"])
    couplers = [[plant.GetBodyByName(f"{L}_coupler{i}", inst) for i in (1, 2)] for L in LEG_NAMES]
    for L in range(4):
        plant.AddBallConstraint(couplers[L][0], p_e[0], couplers[L][1], p_e[1])
    gains = PdControllerGains(p=float(servo.kp), d=float(servo.kd))
    actuators = []
    lim = float(servo.torque_limit)
    for name in JOINT_NAMES:
        a = plant.AddJointActuator(
            f"{name}_servo", plant.GetJointByName(name, inst), lim if math.isfinite(lim) else math.inf
        )
        a.set_controller_gains(gains)
        if robot.armature > 0:
            a.set_default_rotor_inertia(float(robot.armature))
            a.set_default_gear_ratio(1.0)
        actuators.append(a)
    # contact: the feet and a half-space, the exported properties on both; nothing else collides
    gp = dc.geometry_properties()

    def props() -> Any:
        pp = ProximityProperties()
        AddContactMaterial(
            dissipation=gp["hunt_crossley_dissipation"],
            point_stiffness=gp["point_contact_stiffness"],
            friction=CoulombFriction(gp["mu_static"], gp["mu_dynamic"]),
            properties=pp,
        )
        return pp

    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), HalfSpace(), "seabed", props())
    inspector = sg.model_inspector()
    src = plant.get_source_id()
    foot_geoms: list[Any] = []
    for L in LEG_NAMES:
        for gid in plant.GetCollisionGeometriesForBody(couplers[LEG_NAMES.index(L)][k - 1]):
            if inspector.GetName(gid).endswith(f"::{L}_foot"):
                sg.AssignRole(src, gid, props(), RoleAssign.kReplace)
                foot_geoms.append(gid)
    all_robot = []
    for b in plant.GetBodyIndices(inst):
        all_robot += list(plant.GetCollisionGeometriesForBody(plant.get_body(b)))
    others = [g for g in all_robot if g not in foot_geoms]
    if len(foot_geoms) != 4:  # pragma: no cover - the MJCF names them
        raise RuntimeError(f"found {len(foot_geoms)} foot spheres in the parsed model, expected 4")
    for g in others:
        sg.RemoveRole(src, g, Role.kProximity)
    cfm = sg.collision_filter_manager()
    cfm.Apply(CollisionFilterDeclaration().ExcludeWithin(GeometrySet(foot_geoms)))
    # (Drake warns that a rigid half-space takes no part in *deformable* contact: irrelevant here, silenced)
    log = logging.getLogger("drake")  # pydrake syncs this logger's level into Drake's own
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        plant.Finalize()
        diagram = builder.Build()
        simulator = Simulator(diagram)
    finally:
        log.setLevel(level)
    root = simulator.get_mutable_context()
    ctx = plant.GetMyMutableContextFromRoot(root)
    # buoyancy: gravcomp m g up at each body's centre of mass (MuJoCo's gravcomp force)
    m = handle.model
    forces = []
    up_total = 0.0
    for b in plant.GetBodyIndices(inst):
        body = plant.get_body(b)
        mid = handle.id("body", body.name())
        up = float(m.body_gravcomp[mid] * m.body_mass[mid] * robot.gravity)
        if up == 0.0:
            continue
        f = ExternallyAppliedSpatialForce()
        f.body_index = b
        f.p_BoBq_B = np.asarray(body.CalcCenterOfMassInBodyFrame(ctx), dtype=float)  # pyright: ignore[reportAttributeAccessIssue]  (pydrake stubs)
        f.F_Bq_W = SpatialForce(np.zeros(3), np.array([0.0, 0.0, up]))  # pyright: ignore[reportArgumentType, reportCallIssue]  (pydrake stubs want float64 ndarrays)
        forces.append(f)
        up_total += up
    plant.get_applied_spatial_force_input_port().FixValue(ctx, forces)
    return DrakeWalker(
        plant=plant,
        scene_graph=sg,
        diagram=diagram,
        simulator=simulator,
        context=ctx,
        handle=handle,
        contact=dc,
        couplers=couplers,
        p_e=p_e,
        p_foot=p_foot,
        foot_link=k,
        actuators=actuators,
        foot_geoms=foot_geoms,
        buoyancy=up_total,
    )


def _set_start(walker: DrakeWalker, robot: RobotParams, q_start: np.ndarray, law: SoilParams) -> None:
    """The aquarom run's start pose (:meth:`~.physics.Physics.stand`) copied into the Drake context."""
    from .physics import Physics

    phys = Physics(walker.handle, robot)
    phys.stand(q_start, law)
    qm = phys.data.qpos
    plant, ctx, h = walker.plant, walker.context, walker.handle
    q = np.array(plant.GetPositions(ctx))
    q[0:4] = qm[3:7]
    q[4:7] = qm[0:3]
    for name in h.names("joint"):
        if name == "root":
            continue
        q[plant.GetJointByName(name).position_start()] = qm[h.qpos_adr(name)]
    plant.SetPositions(ctx, q)
    plant.SetVelocities(ctx, np.zeros(plant.num_velocities()))


def stand_in_drake(
    soil: SoilParams | str = "soft-clay",
    *,
    duration: float = 1.0,
    robot: RobotParams | None = None,
    servo: ServoParams | None = None,
    options: StepOptions | None = None,
) -> dict[str, Any]:
    """The Drake walker standing (servos holding the walk_demo stance) for ``duration`` [s]: the mean normal force
    [N] and penetration [m] per foot at the end, the expected ``W/(4K)``, and the largest closure error [m].

    Parameters
    ----------
    soil:
        The soil (a :class:`~aquarom.quadruped.soil.SoilParams` or a preset name).
    duration:
        Standing time [s], > 0.
    robot:
        The robot (default: the paper's).
    servo:
        The servo gains (default: :class:`ServoParams`).
    options:
        The step options (default: :class:`StepOptions`).
    """
    from .params import ROBOTS
    from .setpoints import gait_from_preset

    if not (math.isfinite(duration) and duration > 0):
        raise ParameterError(f"duration = {duration!r} s is not valid: must be a finite number > 0")
    law = resolve_soil(soil)
    rob = robot if robot is not None else ROBOTS["paper"]
    sv, opts = servo or ServoParams(), options or StepOptions()
    g = gait_from_preset()
    wk = build_drake_walker(rob, sv, opts, g, law)
    from .controller import ServoController

    ctl = ServoController.from_gait(g, rob.leg, sv, np.zeros(1), settle_time=1.0, ramp_time=1.0)
    ctl.on_branch(np.tile(wk.handle.pose["q"], 4))
    _set_start(wk, rob, ctl.start, law)
    xd = np.concatenate([ctl.q_ref[0], np.zeros(8)])
    wk.plant.get_desired_state_input_port(wk.plant.GetModelInstanceByName("aquarom-quadruped")).FixValue(wk.context, xd)
    n = int(round(duration / opts.dt))
    closure = 0.0
    for i in range(1, n + 1):
        wk.simulator.AdvanceTo(i * opts.dt)
        if i % 10 == 0:
            closure = max(closure, float(wk.closure_errors().max()))
    fn, pen = wk.foot_contacts()
    weight = float(wk.plant.CalcTotalMass(wk.context) * rob.gravity - wk.buoyancy)
    return {
        "normal_n": fn,
        "penetration_m": pen,
        "net_weight_n": weight,
        "stiffness_n_m": wk.contact.point_contact_stiffness,
        "expected_penetration_m": weight / 4 / wk.contact.point_contact_stiffness,
        "max_closure_error_m": closure,
    }


def walk_in_drake(
    soil: SoilParams | str = "soft-clay",
    *,
    gait: Any = None,
    cycles: int = 2,
    robot: RobotParams | None = None,
    servo: ServoParams | None = None,
    options: StepOptions | None = None,
) -> dict[str, Any]:
    """The walker's gait in Drake (:func:`build_drake_walker`: SAP ball constraints, PD actuators, the exported
    point contact) from the aquarom run's start: standing ``options.settle_time``, one gait period of amplitude
    ramp, then ``cycles`` cycles (the same setpoint table and step as :func:`~.contact_export.compare_walk`'s
    runs). Returns the same metrics as that comparison's rows over the last ``cycles`` cycles (walking speed
    [m/s], mean and peak normal force per foot [N], mean and largest penetration [m], slip speed of the feet in
    contact [m/s], duty factor [-], peak joint torque [N m]) plus ``max_closure_error_m`` (the ball constraints'
    largest error over the whole run [m]), ``engine = "drake"``, ``wall_s`` and the export's notes; ``status`` is
    ``"diverged"`` (and no metrics) if the state left the finite numbers.

    Parameters
    ----------
    soil:
        The soil (a :class:`~aquarom.quadruped.soil.SoilParams` or a preset name).
    gait:
        The gait (default: ``gait_from_preset("walk_demo")``).
    cycles:
        Gait cycles after the ramp [-], >= 1.
    robot:
        The robot (default: the paper's).
    servo:
        The servo gains (default: :class:`ServoParams`).
    options:
        The step options (default: :class:`StepOptions`).
    """
    from .controller import ServoController
    from .params import ROBOTS
    from .setpoints import gait_from_preset

    law = resolve_soil(soil)
    if not (isinstance(cycles, int) and cycles >= 1):
        raise ParameterError(f"cycles = {cycles!r} is not valid: must be an integer >= 1")
    rob = robot if robot is not None else ROBOTS["paper"]
    g = gait if gait is not None else gait_from_preset()
    sv, opts = servo or ServoParams(), options or StepOptions()
    t0 = time.perf_counter()
    wk = build_drake_walker(rob, sv, opts, g, law)
    dt = float(opts.dt)
    period = float(g.period)
    walk = period + cycles * period + opts.log_dt
    n_steps = int(round((opts.settle_time + walk) / dt))
    log_every = max(1, int(round(opts.log_dt / dt)))
    t_grid = np.arange(n_steps + 1) * dt
    ctl = ServoController.from_gait(g, rob.leg, sv, t_grid, settle_time=opts.settle_time, ramp_time=period)
    ctl.on_branch(np.tile(wk.handle.pose["q"], 4))
    _set_start(wk, rob, ctl.start, law)
    port = wk.plant.get_desired_state_input_port(wk.plant.GetModelInstanceByName("aquarom-quadruped"))
    ff = float(sv.velocity_feedforward)
    n_log = n_steps // log_every + 1
    t_l, x_l = np.zeros(n_log), np.zeros(n_log)
    feet_l, fn_l, pen_l = np.zeros((n_log, 4, 3)), np.zeros((n_log, 4)), np.zeros((n_log, 4))
    tau_l = np.zeros((n_log, 8))
    closure = 0.0
    kk = 0
    status = "success"
    xd = np.empty(16)
    for step in range(n_steps + 1):
        xd[:8], xd[8:] = ctl.q_ref[step], ff * ctl.qd_ref[step]
        port.FixValue(wk.context, xd)
        if step % log_every == 0:
            t_l[kk], x_l[kk] = step * dt, wk.trunk_x()
            feet_l[kk] = wk.feet()
            fn_l[kk], pen_l[kk] = wk.foot_contacts()
            tau_l[kk] = wk.torques()
            closure = max(closure, float(wk.closure_errors().max()))
            kk += 1
            if not (np.all(np.isfinite(wk.plant.GetPositions(wk.context))) and abs(x_l[kk - 1]) < 10):
                status = "diverged"
                break
        if step == n_steps:
            break
        wk.simulator.AdvanceTo((step + 1) * dt)
    notes = [f"Drake: {s}" for s in DRAKE_LIMITATIONS[:2]]
    if status != "success":
        return {"engine": "drake", "status": status, "notes": notes}
    start = float(t_l[kk - 1]) - cycles * period
    row = _walk_metrics("drake", t_l[:kk], x_l[:kk], feet_l[:kk], fn_l[:kk], pen_l[:kk], tau_l[:kk], start)
    return {**row, "max_closure_error_m": closure, "wall_s": time.perf_counter() - t0, "notes": notes}
