"""MJCF generation: the quadruped's MuJoCo model, built from parameter objects.

:func:`build_mjcf` returns the XML text (inspectable, saveable with
``--save-xml``); :func:`build_model` compiles it and returns a
:class:`ModelHandle` with the index maps the simulation loop needs.

What the model contains, per leg ``L`` in ``LF, RF, LH, RH``:

* bodies ``L_crank1``, ``L_coupler1`` (chain 1, rear active joint A1) and
  ``L_crank2``, ``L_coupler2`` (chain 2, front active joint A2), children of
  ``trunk``: the shoulder is fixed, as in the paper; the geometry and the
  assembly pose come from :mod:`aquarom.quadruped.fivebar`;
* hinges ``L_q1``, ``L_q2`` (active) and ``L_p1``, ``L_p2`` (passive elbows), axis
  ``-y`` of the trunk so that a joint's value is the leg-plane angle
  counter-clockwise from +x (the convention of :mod:`aquarom.quadruped.fivebar`);
  ``ref`` is set so that the active joints' values are the absolute link angles
  and the passive ones the relative elbow angles;
* the loop closure: a ``connect`` equality pinning distal link 1 to distal link 2
  at the closing joint E (sites ``L_E1`` and ``L_E2`` measure its error);
* the foot: a sphere of radius R on the coupler ``foot_link`` at the end of its
  extension L3 (visual and mass only: every native contact is disabled) and the
  site ``L_foot`` at its centre;
* actuators ``L_q1_servo``, ``L_q2_servo`` (PD position servos) and ``L_soil_x``,
  ``L_soil_y``, ``L_soil_z``: world-axis forces at the foot centre (site
  transmission relative to the world-fixed site ``soil_origin``), through which the
  simulation loop applies aquarom's soil law each step.

Buoyancy is each body's ``gravcomp`` (an upward force ``gravcomp * m * g`` at its
centre of mass), ``rho_water * V / m``. :attr:`RobotParams.hydro` (off by default:
then the model is exactly this) adds, all in the MJCF: buoyancy at each body's centre
of buoyancy (a welded point body ``<body>_cob`` where it is not the centre of mass),
Morison drag on every geom (MuJoCo's ellipsoid fluid model) and added mass in the
bodies' inertia with its weight compensated (see :mod:`.hydro`). :func:`build_model`
zeroes the ellipsoid model's virtual-mass entries after compiling (so the saved XML,
compiled alone, also applies MuJoCo's velocity-product added-mass terms, which are tiny
here: compile through :func:`build_model` to get the model the simulation runs).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import ParameterError
from ..fivebar import LegGeometry, inverse_kinematics, leg_pose
from ._mujoco import mujoco_module
from .hydro import added_density, cob_body, fluid_attrs, option_attrs, strip_virtual_mass
from .params import LEG_NAMES, RobotParams, ServoParams, StepOptions

__all__ = ["build_mjcf", "build_model", "ModelHandle", "nominal_pose"]


def _f(x: float) -> str:
    return f"{float(x):.12g}"


def _v(*xs: float) -> str:
    return " ".join(_f(x) for x in xs)


def _ang(v: np.ndarray) -> float:
    return float(np.arctan2(v[1], v[0]))


def nominal_pose(geom: LegGeometry, p0: Any) -> dict[str, np.ndarray]:
    """Assembled leg pose for foot point ``p0`` (leg plane, m): angles and points.

    Returns ``q`` (active crank angles, absolute), ``phi`` (coupler angles,
    absolute) [rad] and the leg-plane points ``A1, A2, B1, B2, E, P`` [m]
    (from :func:`aquarom.quadruped.fivebar.leg_pose`).
    """
    q = inverse_kinematics(geom, np.asarray(p0, dtype=float))
    pose = leg_pose(geom, q)
    out = {k: np.asarray(getattr(pose, k), dtype=float) for k in ("q", "A1", "A2", "B1", "B2", "E", "P")}
    out["phi"] = np.array([_ang(out["E"] - out["B1"]), _ang(out["E"] - out["B2"])])
    return out


def _plane_to_3d(xy: np.ndarray) -> tuple[float, float, float]:
    """Leg-plane vector (x forward, y up) to a trunk-frame vector (x, 0, z)."""
    return float(xy[0]), 0.0, float(xy[1])


def _link_geom(name: str, start: np.ndarray, end: np.ndarray, robot: RobotParams, rgba: str) -> str:
    d = end - start
    length = float(np.hypot(d[0], d[1]))
    mid = 0.5 * (start + end)
    x, _, z = _plane_to_3d(mid)
    h = robot.hydro
    rho = added_density(h, "link", robot.link_density, robot.water_density)
    return (
        f'<geom name="{name}" type="box" pos="{_v(x, 0, z)}" axisangle="0 -1 0 {_f(_ang(d))}" '
        f'size="{_v(length / 2, robot.link_thickness / 2, robot.link_width / 2)}" density="{_f(rho)}"'
        f'{fluid_attrs(h, "link", "box")} rgba="{rgba}"/>'
    )


#: a body part for its hydrostatics: displaced volume [m^3], its centre [m], mass [kg], added mass [kg],
#: centre of mass [m] (centres in the body frame)
_Part = tuple[float, np.ndarray, float, float, np.ndarray]


def _hydrostatics(name: str, parts: Sequence[_Part], robot: RobotParams, indent: str) -> tuple[float, str]:
    """``gravcomp`` of a body and the MJCF of its buoyancy point body (``""`` when none is needed).

    ``parts``: (displaced volume [m^3], its centre [m], mass [kg], added mass [kg], centre of mass [m]) per part.
    The upward forces, each part's buoyancy at its volume's centre and its added mass's weight at the
    added mass's centre, are parallel: their resultant is one vertical force at their weighted centre.
    Where that centre is the body's centre of mass, or buoyancy is lumped (term off), it is the
    body's ``gravcomp``; otherwise a welded point body carries it.
    """
    rho_w, g = robot.water_density, robot.gravity
    up = [(rho_w * v + ma, c_b, ma) for v, c_b, _m, ma, _c in parts]
    f_up = sum(u for u, _, _ in up)
    m_tot = sum(m + ma for _v, _c, m, ma, _cm in parts)
    gc = f_up / m_tot
    if not robot.hydro.buoyancy or f_up <= 0 or g <= 0:
        return gc, ""
    com = sum((m * cm + ma * c) for _v, c, m, ma, cm in parts) / m_tot
    c_up = sum(rho_w * v * c + ma * c for v, c, _m, ma, _cm in parts) / f_up
    if float(np.linalg.norm(c_up - com)) <= 1e-12:
        return gc, ""
    return 0.0, cob_body(f"{name}_cob", c_up, f_up * g, g, indent)


def _ground_xml(terrain: Any) -> tuple[str, str]:
    """The asset line (an hfield, or ``""``) and the geom line of the ground for ``terrain``."""
    flat = '    <geom name="soil" type="plane" size="20 5 0.1" material="mud" contype="0" conaffinity="0"/>'
    surf = None if terrain is None else terrain.surface
    if surf is None:
        return "", flat
    from .terrain import HeightMap, Slope

    if isinstance(surf, Slope):
        if surf.angle == 0.0:
            return "", flat
        sx, sy = surf.gradient()
        return "", (
            f'    <geom name="soil" type="plane" size="20 5 0.1" zaxis="{_v(-sx, -sy, 1.0)}" material="mud" '
            'contype="0" conaffinity="0"/>'
        )
    assert isinstance(surf, HeightMap)
    x, y, z = np.asarray(surf.x), np.asarray(surf.y), np.asarray(surf.z)
    lo, hi = float(z.min()), float(z.max())
    span = max(hi - lo, 1e-6)
    # MuJoCo's hfield: nrow rows along y (from -y), ncol columns along x; data rescaled to [0, 1] x size[2]
    elev = " ".join(_f(v) for v in ((z.T - lo) / span).ravel())
    asset = (
        f'    <hfield name="seabed" nrow="{y.size}" ncol="{x.size}" '
        f'size="{_f((x[-1] - x[0]) / 2)} {_f((y[-1] - y[0]) / 2)} {_f(span)} 0.05" elevation="{elev}"/>'
    )
    geom = (
        f'    <geom name="soil" type="hfield" hfield="seabed" pos="{_v((x[0] + x[-1]) / 2, (y[0] + y[-1]) / 2, lo)}" '
        'material="mud" contype="0" conaffinity="0"/>'
    )
    return asset, geom


def build_mjcf(
    robot: RobotParams,
    servo: ServoParams,
    options: StepOptions,
    stance_point: Any,
    *,
    trunk_height_above_soil: float | None = None,
    terrain: Any = None,
) -> str:
    """MJCF text of the robot standing with every foot at leg-plane point ``stance_point`` [m].

    ``trunk_height_above_soil``: trunk-centre height [m] at ``qpos0``; default:
    the feet just touch the soil plane ``z = 0``. ``terrain``: a :class:`~.terrain.Terrain`
    whose surface the ground geometry draws (a tilted plane, or an hfield for a height map;
    MuJoCo's own contacts stay disabled: the soil law acts through the soil actuators).
    """
    g = robot.leg
    pose = nominal_pose(g, stance_point)
    q0, ph = pose["q"], pose["phi"]
    vol = robot.link_volumes()
    rho_w = robot.water_density
    gc_link = rho_w / robot.link_density
    k = g.foot_link
    # the coupler that carries the foot: its own box, the extension and the sphere
    m_link = (vol[f"coupler{k}"] + vol["extension"]) * robot.link_density
    m_foot = vol["foot"] * robot.foot_density
    gc_footlink = rho_w * (vol[f"coupler{k}"] + vol["extension"] + vol["foot"]) / (m_link + m_foot)
    gc_trunk = rho_w / robot.trunk_density
    hy = robot.hydro
    m_trunk = robot.trunk_mass()
    trunk_cob = ""
    gc_links: dict[str, float] = {}
    cob_xml: dict[str, str] = {}
    if hy.enabled:  # (off: the expressions above, so that the model is bit-identical to the one without hydro)
        o3 = np.zeros(3)

        def part(v: float, c: Any, rho: float, kind: str) -> _Part:
            c3 = np.array(_plane_to_3d(np.asarray(c, dtype=float)))
            return (v, c3, v * rho, hy.ca(kind) * rho_w * v, c3)

        for i in (1, 2):
            A, B, E, P = pose[f"A{i}"], pose[f"B{i}"], pose["E"], pose["P"]
            gc_links[f"crank{i}"], _ = _hydrostatics(
                "crank", [part(vol[f"crank{i}"], (B - A) / 2, robot.link_density, "link")], robot, ""
            )
            parts = [part(vol[f"coupler{i}"], (E - B) / 2, robot.link_density, "link")]
            if i == k:
                parts += [
                    part(vol["extension"], ((E - B) + (P - B)) / 2, robot.link_density, "link"),
                    part(vol["foot"], P - B, robot.foot_density, "foot"),
                ]
            gc_links[f"coupler{i}"], cob_xml[f"coupler{i}"] = _hydrostatics(f"coupler{i}", parts, robot, "          ")
        box = robot.trunk_length * robot.trunk_width * robot.trunk_height
        v_t = m_trunk / robot.trunk_density
        cob = np.array([0.0, 0.0, hy.trunk_cob_z if hy.buoyancy else 0.0])
        gc_trunk, trunk_cob = _hydrostatics(
            "trunk", [(v_t, cob, 0.0, 0.0, o3), (0.0, o3, m_trunk, hy.ca("trunk") * rho_w * box, o3)], robot, "      "
        )
        m_trunk = m_trunk + hy.ca("trunk") * rho_w * box
    foot_z_in_trunk = robot.hip_z + pose["P"][1]
    z0 = (g.foot_radius - foot_z_in_trunk) if trunk_height_above_soil is None else trunk_height_above_soil

    tc = options.closure_tc()
    lines: list[str] = []
    a = lines.append
    a('<mujoco model="aquarom-quadruped">')
    a('  <compiler angle="radian" inertiafromgeom="true" autolimits="true"/>')
    a(
        f'  <option timestep="{_f(options.dt)}" integrator="Euler" gravity="0 0 {_f(-robot.gravity)}" '
        f'solver="Newton" jacobian="dense" iterations="{options.solver_iterations}" tolerance="{_f(options.solver_tolerance)}"'
        f"{option_attrs(hy, rho_w)}>"
    )
    a('    <flag contact="disable"/>')
    a("  </option>")
    a(
        '  <visual><global offwidth="1280" offheight="720"/><quality shadowsize="2048"/><headlight ambient="0.45 0.45 0.45" diffuse="0.6 0.6 0.6"/></visual>'
    )
    a("  <asset>")
    a(
        '    <texture name="grid" type="2d" builtin="checker" rgb1="0.42 0.36 0.26" rgb2="0.38 0.32 0.23" width="256" height="256"/>'
    )
    a('    <material name="mud" texture="grid" texrepeat="40 10" reflectance="0"/>')
    ground = _ground_xml(terrain)
    if ground[0]:
        a(ground[0])
    a("  </asset>")
    a("  <worldbody>")
    a('    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>')
    a('    <site name="soil_origin" pos="0 0 0" size="0.005"/>')
    a(ground[1])
    a(f'    <body name="trunk" pos="0 0 {_f(z0)}" gravcomp="{_f(gc_trunk)}">')
    a('      <freejoint name="root"/>')
    a(
        f'      <geom name="trunk" type="box" size="{_v(robot.trunk_length / 2, robot.trunk_width / 2, robot.trunk_height / 2)}" '
        f'mass="{_f(m_trunk)}"{fluid_attrs(hy, "trunk", "box")} rgba="0.85 0.55 0.15 1"/>'
    )
    if trunk_cob:
        a(trunk_cob)
    a('      <site name="trunk_centre" pos="0 0 0" size="0.01"/>')
    for leg in LEG_NAMES:
        o = robot.hip(leg, float(pose["P"][0]))
        for i in (1, 2):
            A, B, E, P = pose[f"A{i}"], pose[f"B{i}"], pose["E"], pose["P"]
            gc = gc_footlink if i == k else gc_link
            gc_crank = gc_link
            if hy.enabled:
                gc, gc_crank = gc_links[f"coupler{i}"], gc_links[f"crank{i}"]
            a(
                f'      <body name="{leg}_crank{i}" pos="{_v(*(o + np.array(_plane_to_3d(A))))}" gravcomp="{_f(gc_crank)}">'
            )
            a(
                f'        <joint name="{leg}_q{i}" type="hinge" axis="0 -1 0" ref="{_f(q0[i - 1])}" armature="{_f(robot.armature)}"/>'
            )
            a("        " + _link_geom(f"{leg}_crank{i}", np.zeros(2), B - A, robot, "0.2 0.4 0.8 1"))
            a(f'        <body name="{leg}_coupler{i}" pos="{_v(*_plane_to_3d(B - A))}" gravcomp="{_f(gc)}">')
            a(f'          <joint name="{leg}_p{i}" type="hinge" axis="0 -1 0" ref="{_f(ph[i - 1] - q0[i - 1])}"/>')
            a("          " + _link_geom(f"{leg}_coupler{i}", np.zeros(2), E - B, robot, "0.3 0.6 0.9 1"))
            a(f'          <site name="{leg}_E{i}" pos="{_v(*_plane_to_3d(E - B))}" size="0.006"/>')
            if i == k:
                if g.foot_length > 0:
                    a("          " + _link_geom(f"{leg}_extension", E - B, P - B, robot, "0.3 0.6 0.9 1"))
                rho_f = added_density(hy, "foot", robot.foot_density, rho_w)
                a(
                    f'          <geom name="{leg}_foot" type="sphere" pos="{_v(*_plane_to_3d(P - B))}" size="{_f(g.foot_radius)}" '
                    f'density="{_f(rho_f)}"{fluid_attrs(hy, "foot", "sphere")} rgba="0.15 0.15 0.15 1"/>'
                )
                a(f'          <site name="{leg}_foot" pos="{_v(*_plane_to_3d(P - B))}" size="0.008"/>')
            if cob_xml.get(f"coupler{i}"):
                a(cob_xml[f"coupler{i}"].replace('name="coupler', f'name="{leg}_coupler'))
            a("        </body>")
            a("      </body>")
    a("    </body>")
    a("  </worldbody>")
    a("  <equality>")
    for leg in LEG_NAMES:
        e1 = pose["E"] - pose["B1"]
        a(
            f'    <connect name="{leg}_closure" body1="{leg}_coupler1" body2="{leg}_coupler2" anchor="{_v(*_plane_to_3d(e1))}" '
            f'solref="{_f(tc)} 1" solimp="0.9999 0.9999 0.001 0.5 2"/>'
        )
    a("  </equality>")
    a("  <actuator>")
    lim = servo.torque_limit
    frc = f' forcerange="{_v(-lim, lim)}"' if np.isfinite(lim) else ""
    for leg in LEG_NAMES:
        for j in ("q1", "q2"):
            a(
                f'    <general name="{leg}_{j}_servo" joint="{leg}_{j}" gainprm="{_f(servo.kp)}" biastype="affine" '
                f'biasprm="0 {_f(-servo.kp)} {_f(-servo.kd)}"{frc}/>'
            )
    for leg in LEG_NAMES:
        for k, gear in (("x", "1 0 0 0 0 0"), ("y", "0 1 0 0 0 0"), ("z", "0 0 1 0 0 0")):
            a(
                f'    <general name="{leg}_soil_{k}" site="{leg}_foot" refsite="soil_origin" gear="{gear}" '
                'gainprm="1" biastype="affine" biasprm="0 0 0"/>'
            )
    a("  </actuator>")
    a("</mujoco>")
    return "\n".join(lines) + "\n"


#: MuJoCo object kinds :meth:`ModelHandle.id` looks names up in
_KINDS: tuple[str, ...] = ("body", "joint", "actuator", "site", "geom", "equality")


@dataclass
class ModelHandle:
    """A compiled model, its name maps, and the index arrays the loop and the logs use.

    Attributes
    ----------
    model, xml: the ``mujoco.MjModel`` and its MJCF text.
    pose: the nominal leg pose it was assembled in (see :func:`nominal_pose`).
    servo_act: (4, 2) actuator ids of the active-joint servos, legs x (q1, q2).
    soil_act: (4, 3) actuator ids of the soil forces, legs x (x, y, z).
    active_qpos, active_dof: (4, 2) qpos / dof addresses of the active joints.
    passive_qpos: (4, 2) qpos addresses of the passive elbows.
    foot_site, e1_site, e2_site: (4,) site ids.
    trunk_body: body id of the trunk.

    Any other element is found by its MJCF name (the names are listed in the module
    docstring): :meth:`id` (``h.id("actuator", "LF_q1_servo")``), :meth:`qpos_adr`,
    :meth:`dof_adr`.
    """

    model: Any
    xml: str
    pose: dict[str, np.ndarray]
    servo_act: np.ndarray
    soil_act: np.ndarray
    active_qpos: np.ndarray
    active_dof: np.ndarray
    passive_qpos: np.ndarray
    foot_site: np.ndarray
    e1_site: np.ndarray
    e2_site: np.ndarray
    trunk_body: int

    def id(self, kind: str, name: str) -> int:
        """Index of the element ``name`` of ``kind`` (``body``, ``joint``, ``actuator``, ``site``, ``geom``,
        ``equality``); :class:`~aquarom.errors.ParameterError` if there is none."""
        return _name2id(self.model, kind, name)

    def qpos_adr(self, joint: str) -> int:
        """qpos address of the joint ``joint`` (e.g. ``"LF_q1"``)."""
        return int(self.model.jnt_qposadr[self.id("joint", joint)])

    def dof_adr(self, joint: str) -> int:
        """qvel (dof) address of the joint ``joint``."""
        return int(self.model.jnt_dofadr[self.id("joint", joint)])

    def names(self, kind: str) -> list[str]:
        """Every element name of ``kind``, in index order."""
        mujoco = mujoco_module()
        obj = _obj(mujoco, kind)
        count = {
            "body": "nbody",
            "joint": "njnt",
            "actuator": "nu",
            "site": "nsite",
            "geom": "ngeom",
            "equality": "neq",
        }[kind]
        return [mujoco.mj_id2name(self.model, obj, i) or "" for i in range(int(getattr(self.model, count)))]


def _obj(mujoco: Any, kind: str) -> Any:
    if kind not in _KINDS:
        raise ParameterError(f"element kind {kind!r} is not valid: must be one of {', '.join(_KINDS)}")
    return getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}")


def _name2id(model: Any, kind: str, name: str) -> int:
    mujoco = mujoco_module()
    i = int(mujoco.mj_name2id(model, _obj(mujoco, kind), name))
    if i < 0:
        raise ParameterError(f"the quadruped model has no {kind} named {name!r}")
    return i


#: :func:`build_model` turns off MuJoCo's constraint-island discovery (``mjDSBL_ISLAND`` on the
#: compiled model, not in the MJCF text): the legs' loop closures all hang on the trunk, so there is
#: only ever one island, and ``mj_island`` each step (1.6 % of ``mj_step`` in the walking state,
#: callgrind) is work without a use; the runs are the same bit for bit (tested). False: MuJoCo's default.
DISABLE_ISLANDS = True


def build_model(
    robot: RobotParams, servo: ServoParams, options: StepOptions, stance_point: Any, **kw: Any
) -> ModelHandle:
    """Compile :func:`build_mjcf` (``kw`` go to it) and collect the index maps."""
    mujoco = mujoco_module()
    xml = build_mjcf(robot, servo, options, stance_point, **kw)
    m = mujoco.MjModel.from_xml_string(xml)
    if robot.hydro.drag:
        strip_virtual_mass(m)
    island = getattr(mujoco.mjtDisableBit, "mjDSBL_ISLAND", None)
    if DISABLE_ISLANDS and island is not None:
        m.opt.disableflags |= int(island)

    def ids(kind: str, fmt: str, parts: tuple[str, ...]) -> np.ndarray:
        return np.array([[_name2id(m, kind, fmt.format(L=L, p=p)) for p in parts] for L in LEG_NAMES], dtype=np.int64)

    joints = ids("joint", "{L}_{p}", ("q1", "q2"))
    passive = ids("joint", "{L}_{p}", ("p1", "p2"))
    return ModelHandle(
        model=m,
        xml=xml,
        pose=nominal_pose(robot.leg, stance_point),
        servo_act=ids("actuator", "{L}_{p}_servo", ("q1", "q2")),
        soil_act=ids("actuator", "{L}_soil_{p}", ("x", "y", "z")),
        active_qpos=np.asarray(m.jnt_qposadr[joints], dtype=np.int64),
        active_dof=np.asarray(m.jnt_dofadr[joints], dtype=np.int64),
        passive_qpos=np.asarray(m.jnt_qposadr[passive], dtype=np.int64),
        foot_site=ids("site", "{L}_{p}", ("foot",))[:, 0].copy(),
        e1_site=ids("site", "{L}_{p}", ("E1",))[:, 0].copy(),
        e2_site=ids("site", "{L}_{p}", ("E2",))[:, 0].copy(),
        trunk_body=_name2id(m, "body", "trunk"),
    )
