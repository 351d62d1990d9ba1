"""Parameter sets of the quadruped multibody model (frozen, self-validating, SI).

* :class:`RobotParams` -- trunk, leg placement, masses, materials, water, gravity.
* :class:`ServoParams` -- the joint servos (PD, optional integral term, torque limit).
* :class:`DragParams` -- optional Fossen-style hydrodynamic drag on the trunk.
* :class:`StepOptions` -- step size, contact integration, logging, constraint solver, failure checks
  (the ``solver=`` of :func:`~aquarom.quadruped.multibody.simulate`; ``SimOptions`` is its old name).

Frames (see docs/guides/multibody.md): world ``x`` forward (walking direction), ``y`` left,
``z`` up; the soil surface is the plane ``z = 0``. The trunk frame is the
trunk box's centre with the same axes at rest. Each leg's plane is parallel to
the trunk's x-z plane at ``y = +-hip_y``; its leg-plane origin O (middle of the
five-bar base link) sits at ``(+-hip_x, +-hip_y, hip_z)`` in the trunk frame.
Legs are named ``LF, RF, LH, RH`` (left/right, fore/hind), as in
:mod:`aquarom.quadruped.gait`. Each leg is the seabed-legs model's five-bar
(:class:`aquarom.quadruped.fivebar.LegGeometry`, default the paper's leg), its
leg-plane x along the trunk's +x, y along the trunk's +z.

Where the paper is silent (its Figure 1b, with the robot's main measurements, is
not in the text) the defaults are stated assumptions, listed in
:data:`ASSUMPTIONS`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from ...contract import deprecated
from ...errors import ParameterError
from ...integrate.options import SolverOptions
from ...params import Params, PresetRegistry, param
from ..fivebar import PAPER_LEG, LegGeometry
from .hydro import HydroParams

__all__ = [
    "LEG_NAMES",
    "RobotParams",
    "ServoParams",
    "DragParams",
    "StepOptions",
    "ROBOTS",
    "JOINT_NAMES",
    "DT_ACCURATE",
    "DT_MAX",
    "DT_LIMIT",
    "DT_VALIDATED",
    "DT_ACCURACY",
    "ASSUMPTIONS",
    "G0",
]

#: standard gravity [m/s^2]
G0 = 9.80665

#: leg order used in every array of this package (left/right, fore/hind; as :data:`aquarom.quadruped.gait.LEGS`)
LEG_NAMES: tuple[str, ...] = ("LF", "RF", "LH", "RH")

#: the eight active joints, in the column order of every (n, 8) array (per leg: crank 1 at A1, crank 2 at A2)
JOINT_NAMES: tuple[str, ...] = tuple(f"{L}_{j}" for L in LEG_NAMES for j in ("q1", "q2"))

#: paper: "robot weight divided by four (from the Inventor model) W_Leg = 47.175 N"
PAPER_LEG_WEIGHT_N = 47.175

ASSUMPTIONS: tuple[str, ...] = (
    "Trunk: a box 0.80 x 0.40 x 0.12 m (the paper's Figure 1b with the main measurements is not in the text).",
    "Mass: the paper's 'robot weight divided by four, from the Inventor model', 47.175 N, is read as the in-air "
    "weight: total mass 4 x 47.175 / 9.80665 = 19.24 kg; the links and feet take their mass from their geometry "
    "and density (ASA, 1070 kg/m^3), the trunk (frame, motors, gearboxes, electronics) the rest.",
    "Buoyancy: each link and foot displaces its own volume; the trunk displaces mass / trunk_density with "
    "trunk_density = 2700 kg/m^3 (an aluminium-frame assembly); seawater 1025 kg/m^3. The centre of buoyancy of "
    "every body is its centre of mass (no hydrostatic righting moment).",
    "Legs: the leg planes at y = +-0.25 m (just outside the trunk; with +-0.17 m the open-loop walk tips over "
    "sideways on the paper's rigid-like firm mud), the leg origins O at z = -0.06 m (trunk underside) in the trunk frame, "
    "shifted along x so that the stance feet are at x = +-0.20 m (a balanced stance; the paper's leg puts the foot "
    "0.08 m ahead of O at its home pose); "
    "shoulder joints fixed (the paper: 'shoulder joint without movement').",
    "Links: boxes 30 mm wide (in the leg plane) and 12 mm thick of ASA; the foot extension L3 is a link of the same "
    "section; the sphere foot (R = 31 mm) is solid ASA.",
    "No added mass and no drag by default (the paper: speed under 0.2 m/s, hydrodynamic effects not analysed).",
)


@dataclass(frozen=True)
class RobotParams(Params):
    """The robot: trunk, four closed five-bar legs, materials, water and gravity.

    All lengths in m, masses in kg, densities in kg/m^3. ``hydro``
    (:class:`~aquarom.quadruped.multibody.hydro.HydroParams`, default off) switches on buoyancy at
    the centres of buoyancy, Morison drag and added mass on every body.
    """

    leg: LegGeometry = field(default_factory=lambda: PAPER_LEG)
    link_width: float = param(0.03, unit="m", gt=0, le=0.5, doc="link cross-section width in the leg plane (assumed)")
    link_thickness: float = param(0.012, unit="m", gt=0, le=0.5, doc="link thickness normal to the leg plane (assumed)")
    link_density: float = param(1070.0, unit="kg/m^3", gt=0, le=30000.0, doc="link material density (ASA, 1070)")
    foot_density: float = param(1070.0, unit="kg/m^3", gt=0, le=30000.0, doc="foot sphere material density (ASA, 1070)")
    trunk_length: float = param(0.80, unit="m", gt=0, le=10.0, doc="trunk box length along x (assumed)")
    trunk_width: float = param(0.40, unit="m", gt=0, le=10.0, doc="trunk box width along y (assumed)")
    trunk_height: float = param(0.12, unit="m", gt=0, le=10.0, doc="trunk box height along z (assumed)")
    total_mass: float = param(
        4 * PAPER_LEG_WEIGHT_N / G0,
        unit="kg",
        gt=0,
        le=1e4,
        doc="in-air mass of the whole robot (paper: 4 x 47.175 N / g)",
    )
    trunk_density: float = param(
        2700.0, unit="kg/m^3", gt=0, le=30000.0, doc="mean density of the trunk assembly, sets its displaced volume"
    )
    water_density: float = param(1025.0, unit="kg/m^3", ge=0, le=2000.0, doc="water density (0: robot in air)")
    gravity: float = param(G0, unit="m/s^2", ge=0, le=100.0, doc="gravitational acceleration")
    hip_x: float = param(
        0.20, unit="m", ge=0, le=10.0, doc="fore/hind stance feet (centre_feet) or leg origins O at +-hip_x"
    )
    hip_y: float = param(0.25, unit="m", ge=0, le=10.0, doc="leg plane offset +-y from the trunk centre")
    hip_z: float = param(-0.06, unit="m", ge=-10.0, le=10.0, doc="leg-plane origin O, z in the trunk frame")
    centre_feet: bool = True
    hydro: HydroParams = field(default_factory=HydroParams)
    armature: float = param(
        0.0, unit="kg m^2", ge=0, le=100.0, doc="reflected rotor inertia at each active joint (paper silent: 0)"
    )

    def __check_init__(self) -> None:
        legs = self.legs_mass()
        if legs >= self.total_mass:
            raise ParameterError(
                f"RobotParams.total_mass = {self.total_mass:g} kg is not larger than the legs' own mass "
                f"{legs:.4g} kg (from the link geometry and density)"
            )

    # -- derived masses -----------------------------------------------------
    def link_volumes(self) -> dict[str, float]:
        """Volume [m^3] of each part of one leg: cranks, couplers, foot extension (boxes), foot sphere."""
        g = self.leg
        a = self.link_width * self.link_thickness
        return {
            "crank1": g.crank_length * a,
            "crank2": g.crank_length * a,
            "coupler1": g.coupler_length * a,
            "coupler2": g.coupler_length * a,
            "extension": g.foot_length * a,
            "foot": 4.0 / 3.0 * np.pi * g.foot_radius**3,
        }

    def legs_mass(self) -> float:
        """Mass [kg] of the four legs (links and feet)."""
        v = self.link_volumes()
        links = sum(val for k, val in v.items() if k != "foot")
        return 4.0 * (links * self.link_density + v["foot"] * self.foot_density)

    def trunk_mass(self) -> float:
        """Trunk mass [kg]: the total less the legs."""
        return self.total_mass - self.legs_mass()

    def displaced_volume(self) -> float:
        """Volume of water the whole robot displaces [m^3]."""
        v = self.link_volumes()
        legs = 4.0 * sum(v.values())
        return legs + self.trunk_mass() / self.trunk_density

    def weight(self) -> float:
        """In-air weight [N]."""
        return self.total_mass * self.gravity

    def underwater_weight(self) -> float:
        """Weight less buoyancy [N] (what the soil carries when standing)."""
        return (self.total_mass - self.water_density * self.displaced_volume()) * self.gravity

    def hip(self, leg: str, stance_x: float = 0.0) -> np.ndarray:
        """Leg-plane origin O of ``leg`` in the trunk frame [m].

        With ``centre_feet`` (default) the origin is shifted by ``-stance_x`` (the
        stance foot's x in the leg plane), so that the stance feet lie at
        ``x = +-hip_x``: the robot stands balanced over its feet.

        Parameters
        ----------
        leg:
            Leg name (``"LF"``, ``"RF"``, ``"LH"``, ``"RH"``).
        stance_x:
            The stance foot's x in the leg plane [m].
        """
        if leg not in LEG_NAMES:
            raise ParameterError(f"unknown leg {leg!r}; legs: {', '.join(LEG_NAMES)}")
        sx = 1.0 if leg[1] == "F" else -1.0
        sy = 1.0 if leg[0] == "L" else -1.0
        shift = stance_x if self.centre_feet else 0.0
        return np.array([sx * self.hip_x - shift, sy * self.hip_y, self.hip_z])


@dataclass(frozen=True)
class ServoParams(Params):
    """Joint position servos on the eight active joints.

    ``tau = kp (q_ref - q) + kd (qd_ref - qd) + ki * integral(q_ref - q) dt``,
    saturated at ``+-torque_limit``. The derivative term is integrated implicitly
    by the engine; the integral term is updated once per step.
    """

    kp: float = param(2000.0, unit="N m/rad", gt=0, le=1e7, doc="proportional gain")
    kd: float = param(20.0, unit="N m s/rad", ge=0, le=1e6, doc="derivative gain")
    ki: float = param(0.0, unit="N m/(rad s)", ge=0, le=1e8, doc="integral gain (0: PD)")
    torque_limit: float = param(float("inf"), unit="N m", gt=0, finite=False, doc="torque saturation (inf: none)")
    velocity_feedforward: float = param(
        1.0, unit="-", ge=0, le=1, doc="1: the derivative term tracks qd_ref; 0: damps qd"
    )


@dataclass(frozen=True)
class DragParams(Params):
    """Fossen-style hydrodynamic damping of the trunk, in the trunk frame.

    Per axis ``F = -(d_lin + d_quad |v|) v`` for surge/sway/heave and the same
    form for roll/pitch/yaw. Off by default (the paper: the gait is slower than
    0.2 m/s, where Fossen's linear-plus-quadratic damping is negligible; with
    ``enabled=True`` the default coefficients are those of the trunk box with
    C_D = 1.0 and a small linear skin-friction term).
    """

    enabled: bool = False
    lin: tuple[float, ...] = param((2.0, 4.0, 8.0), unit="N s/m", ge=0, doc="linear damping surge, sway, heave")
    quad: tuple[float, ...] = param(
        (24.6, 49.2, 164.0),
        unit="N s^2/m^2",
        ge=0,
        doc="quadratic damping surge, sway, heave (0.5 rho C_D A of the 0.80 x 0.40 x 0.12 m trunk, C_D = 1)",
    )
    ang_lin: tuple[float, ...] = param((0.2, 0.5, 0.5), unit="N m s/rad", ge=0, doc="linear damping roll, pitch, yaw")
    ang_quad: tuple[float, ...] = param(
        (0.5, 2.0, 2.0), unit="N m s^2/rad^2", ge=0, doc="quadratic damping roll, pitch, yaw"
    )

    def __check_init__(self) -> None:
        for name in ("lin", "quad", "ang_lin", "ang_quad"):
            v = getattr(self, name)
            if len(v) != 3:
                raise ParameterError(f"DragParams.{name} must have 3 values (x, y, z), got {len(v)}")


#: the top [s] of the measured accuracy band of the implicit contact (the default); a larger step warns
#: with the measured error (``benchmarks/quadruped_multibody_dt_accuracy.py``)
DT_ACCURATE = 2e-3
#: the old name of :data:`DT_ACCURATE` (until 0.2 a larger implicit step was refused outright; the refusal
#: is now the model's own resolution limit, :func:`~aquarom.quadruped.multibody.stepsize.resolution_limit`)
DT_MAX = DT_ACCURATE
#: the largest time step [s] at all, whatever the model (the loop closures drift past 1 mm near 50 ms)
DT_LIMIT = 1e-2
#: the step range [s] measured against a dt = 0.25 ms reference (implicit contact, firm mud and soft clay,
#: the 0.2 m/s stride and walk_demo, 4 and 12 gait cycles): :data:`DT_ACCURACY` holds the figures
DT_VALIDATED: tuple[float, float] = (5e-4, 2e-3)
#: measured errors [%] against the 0.25 ms reference (``benchmarks/quadruped_multibody_dt_accuracy.py``):
#: ``band`` the largest over dt in :data:`DT_VALIDATED`, ``above`` the largest at 3 and 5 ms (above the band),
#: ``fine_spread`` the largest difference between the fine steps 0.125, 0.2, 0.3 ms and 0.25 ms (the gait's own
#: sensitivity: within the band the step changes the results no more than that)
DT_ACCURACY: dict[str, dict[str, float]] = {
    "band": {"speed_pct": 30.9, "peak_torque_pct": 24.8, "peak_joint_speed_pct": 10.7},
    "above": {"speed_pct": 42.3, "peak_torque_pct": 33.9, "peak_joint_speed_pct": 28.3},
    "fine_spread": {"speed_pct": 21.7, "peak_torque_pct": 32.5, "peak_joint_speed_pct": 43.6},
}


@dataclass(frozen=True)
class StepOptions(SolverOptions):
    """How the multibody model is stepped: the ``solver=`` of :func:`~aquarom.quadruped.multibody.simulate`.

    The engine steps with MuJoCo's semi-implicit Euler at ``dt``.
    ``contact="implicit"`` (default) integrates the soil law's spring, damper and
    stick-regime friction slope, and the servos, implicitly (one linearised,
    constrained solve per step, see :mod:`~aquarom.quadruped.multibody.contact`),
    so the paper's huge contact damping and the 1 mm/s stick threshold do not
    limit the step; ``dt`` is then chosen for accuracy. Measured against a
    dt = 0.25 ms reference (firm mud and soft clay, the 0.2 m/s stride and the
    ``walk_demo`` gait, 4 and 12 cycles, ``benchmarks/quadruped_multibody_dt_accuracy.py``):
    from 0.5 to 2 ms (:data:`DT_VALIDATED`) the walking speed agrees within 31%,
    the peak joint torque within 25% and the peak joint speed within 11%
    (:data:`DT_ACCURACY`). That is no worse than the fine steps 0.125 to 0.3 ms
    differ from 0.25 ms themselves (22% in speed, 33% in torque, 44% in joint
    speed, all on the 0.2 m/s stride): the open-loop stick-slip walk is
    sensitive, and one run resolves its walking speed to some 30% whatever the
    step (on ``walk_demo`` over firm mud the fine steps agree within 8%, the band
    within 13%). Above :data:`DT_ACCURATE` (2 ms) :func:`~.sim.simulate` warns
    with the measured error (at 3 and 5 ms: speed up to 42%, torque up to 34%,
    joint speed up to 28% off; at 10 ms the 0.2 m/s stride on firm mud walks
    backwards), and it refuses a step above the model's resolution limit, half
    the natural period ``pi sqrt(m/k)`` of its fastest mode (the servo on the
    joint inertia, the soil spring on the foot's apparent mass: about 4.6 ms for
    the paper's robot on firm mud, 1.3 ms on dense sand;
    :func:`~aquarom.quadruped.multibody.stepsize.resolution_limit`).
    ``contact="explicit"`` applies the soil force as a plain
    external force evaluated at the start of each step; its step must satisfy the
    limits of :func:`aquarom.quadruped.multibody.stepsize.explicit_step_limit`
    (micro- to nanoseconds), and a larger step is refused (a failed result,
    :attr:`~aquarom.results.Reason.STEP_TOO_LARGE`, naming the limit) unless
    ``check_step=False`` (then it only warns, to study the instability); no step
    above :data:`DT_LIMIT` is accepted.

    The run itself is shaped here too: ``settle_time`` of standing before the gait
    starts, ``log_dt`` between logged samples, and the checks that end a run as
    failed (at each logged sample): ``max_abs`` (a speed so large the integration
    blew up; walking joint speeds are about 1 rad/s), ``max_tilt_deg`` (the robot
    fell over) and ``max_closure_error`` (the loop-closure constraints drifted).
    """

    kind: ClassVar[str] = "multibody-step"

    dt: float = param(
        1e-3,
        unit="s",
        gt=0,
        le=DT_LIMIT,
        doc="time step (implicit contact: accurate up to 2 ms, refused above the model's resolution limit)",
    )
    contact: str = param("implicit", choices=("implicit", "explicit"), doc="how the soil force is integrated")
    log_dt: float = param(0.01, unit="s", gt=0, le=10.0, doc="logging interval (rounded to whole steps)")
    settle_time: float = param(
        0.5, unit="s", ge=0, le=100.0, doc="standing time at the gait's start pose before walking"
    )
    closure_timeconst: float = param(0.0, unit="s", ge=0, le=1.0, doc="loop-closure constraint time constant (0: 2 dt)")
    constraints: str = param(
        "correction",
        choices=("correction", "engine"),
        doc="who solves the loop-closure constraints: 'correction' (the implicit correction, with the soil and "
        "servos in one linear system; MuJoCo's solver does no iteration) or 'engine' (MuJoCo's Newton solver "
        "first, with solver_iterations and solver_tolerance; the previous path)",
    )
    solver_iterations: int = param(
        100, unit="-", ge=1, le=10000, integer=True, doc="MuJoCo's constraint solver iterations (constraints='engine')"
    )
    solver_tolerance: float = param(
        1e-12, unit="-", gt=0, le=1e-2, doc="MuJoCo's constraint solver tolerance (constraints='engine')"
    )
    step_safety: float = param(
        0.5, unit="-", gt=0, le=1.0, doc="fraction of the stability limit an explicit step may use"
    )
    max_tilt_deg: float = param(
        45.0, unit="deg", gt=0, le=180.0, doc="trunk roll or pitch beyond which the robot has fallen (run fails)"
    )
    max_abs: float = param(
        100.0,
        unit="m/s, rad/s",
        gt=0,
        doc="a generalized velocity vector (trunk and joint speeds) longer than this fails the run (blow_up)",
    )
    max_closure_error: float = param(
        1e-3, unit="m", gt=0, le=0.1, doc="loop-closure error (gap at the closing joint E) beyond which the run fails"
    )
    check_step: bool = True

    @property
    def label(self) -> str:
        """``"euler+implicit"`` or ``"euler+explicit"``: the engine's integrator and the contact's."""
        return f"euler+{self.contact}"

    def closure_tc(self) -> float:
        """Loop-closure time constant actually used [s] (MuJoCo needs >= 2 dt)."""
        return self.closure_timeconst if self.closure_timeconst > 0 else 2.0 * self.dt

    def __check_init__(self) -> None:
        if self.closure_timeconst and self.closure_timeconst < 2 * self.dt:
            raise ParameterError(
                f"StepOptions.closure_timeconst = {self.closure_timeconst:g} s must be >= 2 dt = {2 * self.dt:g} s"
            )
        if self.log_dt < self.dt:
            raise ParameterError(f"StepOptions.log_dt = {self.log_dt:g} s must be >= dt = {self.dt:g} s")


def __getattr__(name: str) -> Any:
    if name == "SimOptions":  # the old name, for one release
        deprecated(
            "aquarom.quadruped.multibody.SimOptions",
            "aquarom.quadruped.multibody.StepOptions (solver=...)",
            stacklevel=4,
        )
        return StepOptions
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


ROBOTS: PresetRegistry[RobotParams] = PresetRegistry("quadruped robot")
ROBOTS.register(
    "paper",
    RobotParams(),
    source="Perez Bayas et al., Sec. 2.1 (links) and 3.1 (weight); trunk dimensions assumed",
    description="the paper's leg links and weight; trunk box and leg placement assumed (Figure 1b not in the text)",
)
