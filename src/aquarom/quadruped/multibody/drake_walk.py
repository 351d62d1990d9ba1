"""The multibody walker in Drake: the same MJCF, the loop closures as SAP ball constraints, the exported soil.

:func:`build_drake_walker` parses the MJCF the library generates (:func:`~.mjcf.build_mjcf`) with
Drake's MJCF parser, after stripping what that parser does not read or must not see:

* the ``connect`` equalities (the five-bar loop closures), which the parser ignores: each is added
  back as ``MultibodyPlant.AddBallConstraint(coupler1, E - B1, coupler2, E - B2)`` (the closing
  joint E on both distal links, the points of the MJCF's ``L_E1``/``L_E2`` sites), which needs the
  discrete plant with the SAP solver (``discrete_contact_approximation = "lagged"``: SAP with the
  Hunt-Crossley dissipation of the exported properties; ``"sap"`` itself would replace it by a
  linear Kelvin-Voigt damper);
* the actuators: the eight servos become Drake's **PD-controlled joint actuators**
  (``JointActuator.set_controller_gains(PdControllerGains(kp, kd))``, effort limit = the servo's
  torque limit), which SAP integrates implicitly with the saturation inside the solve, the same
  treatment as aquarom's linearly implicit servo (a LeafSystem applying the PD torque from the
  step's start state would be explicit, and with kp = 2000 N m/rad on links of 0.06 kg unstable
  at 1 ms). The desired state is ``(q_ref, ff qd_ref)`` from the same setpoint table
  (:class:`~.controller.ServoController`, the gait's inverse kinematics), so the torque is
  ``kp (q_ref - q) + kd (ff qd_ref - qd)`` exactly as in the MJCF's servo actuators;
  the integral term (``ki``) has no Drake counterpart and is refused; the soil actuators go (the
  exported contact replaces them);
* ``gravcomp`` (buoyancy), which the parser ignores: each body gets the same upward force
  ``gravcomp m g`` at its centre of mass as a constant externally applied spatial force, so the
  net weight and its distribution over the bodies are the aquarom run's (the robot's hydrodynamic
  model, :attr:`RobotParams.hydro`, must be off: its centre-of-buoyancy bodies, drag and added
  mass are MuJoCo-only and refused here);
* sites, lights, textures, the ``<visual>`` block (not read by the parser).

The ground is a ``HalfSpace`` and the feet the MJCF's spheres (radius R), both with the exported
point-contact properties (:meth:`~.contact_export.DrakeContact.geometry_properties`: each geometry
``2K``, Drake's series combination gives ``K``); every other collision pair is filtered out.
Joint angles equal MuJoCo's ``qpos`` (the parser turns a hinge's ``ref`` into its default angle),
so the start state is the aquarom run's (:meth:`~.physics.Physics.stand`).
"""

from __future__ import annotations

import logging
import math
import re
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import ParameterError
from ..soil import SoilParams
from .contact import resolve_soil
from .params import JOINT_NAMES, LEG_NAMES, RobotParams, ServoParams, StepOptions

__all__ = ["DrakeWalker", "drake_mjcf", "build_drake_walker", "walk_in_drake", "stand_in_drake"]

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

    from .contact_export import _standing_load, drake_contact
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
    from .contact_export import DRAKE_LIMITATIONS, _walk_metrics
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
