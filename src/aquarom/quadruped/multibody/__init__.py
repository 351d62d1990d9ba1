"""Seabed quadruped as a MuJoCo multibody: closed five-bar legs, the soil law at the feet.

Paper: Pérez Bayas et al., "Method to Develop Legs for Underwater Robots"
(``shared/papers/underwater-quadruped-5r-legs.txt``), sections 2-4: the whole
robot walking on firm mud in Simscape Multibody, the joint torques and speeds
the gait needs (Figs. 8 and 9).

What is here:

* :func:`build_mjcf` / :func:`build_model` -- the MJCF model generated from the
  parameter objects (trunk, four five-bar legs of
  :mod:`aquarom.quadruped.fivebar` closed by ``connect`` equalities, sphere
  feet, fixed shoulders, masses from geometry and materials, buoyancy).
* :func:`simulate` -- ``simulate(params, gait, *, soil=..., duration=... | cycles=...,
  solver=StepOptions(...), backend="compiled" | "reference")``: the soil law of
  :mod:`aquarom.quadruped.soil` at each foot as an external force (not MuJoCo's
  contact), PD servos tracking the gait's inverse kinematics, optional Fossen
  drag; soil and servo forces are integrated implicitly in one constrained solve
  (see :mod:`.contact`, :mod:`.stepsize`). Its parts: :class:`Physics` (model,
  data, names), :class:`ServoController` (setpoints, gains), the loop
  (:func:`~.sim.run_loop`: stepping, logging, termination).
* :class:`QuadrupedGait` -- the gait input (foot trajectories of
  :mod:`aquarom.quadruped.gait` with leg phase offsets); any object with
  ``foot_positions(t)`` works.
* :class:`QuadrupedResult` -- time series (to pandas), walking speed, closure
  error, :meth:`~QuadrupedResult.envelope` (torque-speed requirements,
  :class:`Envelope`, JSON for ``aquarom quadruped actuator size``).
* :func:`write_video` -- GIF/MP4 of the gait (MuJoCo offscreen or matplotlib).
* :class:`GaitDesign` / :class:`DesignGait` (:mod:`.design`) -- gait and actuator design: the batch
  evaluator of ``aquarom quadruped sweep|optimize`` over stride, lift, duty factor, gait type, phase
  offsets, speed and soil, with the torque-speed and motor metrics per point.

* :class:`Terrain` -- the floor: a :class:`Slope` or :class:`HeightMap` surface and soil
  :class:`Patch` es (``simulate(..., terrain=...)``, :func:`load_terrain` for JSON files).

Step size and accuracy (:class:`StepOptions`, measured with
``benchmarks/quadruped_multibody_dt_accuracy.py`` against dt = 0.25 ms on firm mud and
soft clay): up to 2 ms (:data:`DT_ACCURATE`) the walking speed agrees within 31%, the
peak joint torque within 25% and the peak joint speed within 11% (:data:`DT_ACCURACY`),
no more than the fine steps 0.125-0.3 ms differ among themselves (the stick-slip walk is
sensitive: one run gives its speed to some 30%). Above 2 ms :func:`simulate` warns with
the measured error (3-5 ms: up to 42% in speed); above the model's resolution limit,
half the natural period ``pi sqrt(m/k)`` of the servo mode or the soil spring (4.6 ms for
the paper's robot, 1.3 ms on dense sand), it raises :class:`~aquarom.errors.ParameterError`.
Runs whose recorded arrays would exceed 2 GiB are refused before they start; Ctrl-C keeps
the samples computed so far (``reason = interrupted``); a foot load above the soil's
bearing limit warns (:class:`~aquarom.errors.PhysicalLimitWarning`).

Importing this package imports neither mujoco nor numba; both load on first use.
"""

from __future__ import annotations

from typing import Any

from ...contract import deprecated
from .batch import simulate_batch
from .contact import DEFAULT_SOIL, foot_forces, plane_depth, resolve_soil
from .controller import ServoController
from .design import DesignGait, GaitDesign
from .envelope import Envelope, requirement_envelope
from .hydro import HydroParams
from .mjcf import ModelHandle, build_mjcf, build_model, nominal_pose
from .params import (
    ASSUMPTIONS,
    DT_ACCURACY,
    DT_ACCURATE,
    DT_LIMIT,
    DT_MAX,
    DT_VALIDATED,
    JOINT_NAMES,
    LEG_NAMES,
    ROBOTS,
    DragParams,
    RobotParams,
    ServoParams,
    StepOptions,
)
from .physics import Physics, initial_state
from .policy import GaitPolicy
from .render import write_video
from .results import QuadrupedResult, RunTooShortError
from .setpoints import QuadrupedGait, gait_from_preset, joint_setpoints, stride_amplitude_for_speed
from .sim import MODEL_ID, simulate
from .stepper import PeriodResult, Stepper
from .stepsize import apparent_masses, check_step, explicit_step_limit
from .terrain import HeightMap, Patch, Slope, Terrain, load_terrain

__all__ = [
    "ASSUMPTIONS",
    "DEFAULT_SOIL",
    "DT_ACCURACY",
    "DT_ACCURATE",
    "DT_LIMIT",
    "DT_MAX",
    "DT_VALIDATED",
    "DesignGait",
    "DragParams",
    "Envelope",
    "GaitDesign",
    "GaitPolicy",
    "HeightMap",
    "HydroParams",
    "JOINT_NAMES",
    "LEG_NAMES",
    "MODEL_ID",
    "ModelHandle",
    "Patch",
    "PeriodResult",
    "Physics",
    "QuadrupedGait",
    "QuadrupedResult",
    "ROBOTS",
    "RobotParams",
    "RunTooShortError",
    "ServoController",
    "ServoParams",
    "Slope",
    "StepOptions",
    "Stepper",
    "Terrain",
    "apparent_masses",
    "build_mjcf",
    "build_model",
    "check_step",
    "explicit_step_limit",
    "foot_forces",
    "gait_from_preset",
    "initial_state",
    "joint_setpoints",
    "load_terrain",
    "nominal_pose",
    "plane_depth",
    "requirement_envelope",
    "resolve_soil",
    "simulate",
    "simulate_batch",
    "stride_amplitude_for_speed",
    "write_video",
]


def __getattr__(name: str) -> Any:
    if name == "SimOptions":  # the old name of StepOptions, for one release
        deprecated(
            "aquarom.quadruped.multibody.SimOptions",
            "aquarom.quadruped.multibody.StepOptions (solver=...)",
            stacklevel=4,
        )
        return StepOptions
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
