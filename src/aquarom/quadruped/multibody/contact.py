"""The seabed contact law at the four feet, as the multibody loop applies it.

The law itself is the seabed-legs model's (:mod:`aquarom.quadruped.soil`): the
sphere-plane normal force ``k x + c xdot`` (or the nonlinear ``k x^e`` form),
with the damper acting only while the foot presses in, and the continuous
stick-slip friction with static and kinetic coefficients and a velocity
threshold, parameterised by :class:`~aquarom.quadruped.soil.SoilParams` in N/m
and N s/m. This module resolves soil names and parameter sets
(:func:`resolve_soil`), evaluates the law for all feet at once
(:func:`foot_forces`, the vectorised reference used for tests and logs); the
per-step kernels that apply it are in :mod:`._kernels`.

Soil frame: the soil surface is the world plane ``z = 0``; a foot of radius R
whose centre is at height ``z`` penetrates ``x = R - z`` (when positive). The
paper's contact plane is R/2 thick (its "plane depth"): :func:`plane_depth`.

Implicit contact (the default). The foot forces applied over a step obey the
law at the step's *end* velocity (and, for the spring, the end penetration),
linearised: ``F = a + d v_next`` per axis, with ``d`` the normal damper ``-c``
while pressing in (an active set decides), ``-h k`` for the spring, and for the
friction its secant slope ``-mu(|v|) N / |v|`` (exactly the stick-regime slope
``-mu_s N / v_th`` below the threshold). The engine steps with a predictor
force; the correction solves the contact-space system (3 rows per foot in
contact) with the model's exact velocity response, loop-closure constraints
included and the PD servos (also implicit) folded into the inertia
(:func:`aquarom.quadruped.multibody._kernels.post_kernel`). So neither the
damper (the paper's c = 1.166e7 N s/m), nor the stick slope, nor the soil spring
limits the step. Explicit contact applies the law at the step's start; its step
limits are in :mod:`~aquarom.quadruped.multibody.stepsize`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...errors import ParameterError
from ..soil import SOIL_PRESETS, SoilParams, friction_coefficient, normal_force

__all__ = ["resolve_soil", "foot_forces", "plane_depth", "DEFAULT_SOIL"]

#: soil the CLI and the examples use unless told otherwise (the paper's Table 2)
DEFAULT_SOIL = "firm-mud"


def resolve_soil(soil: SoilParams | str) -> SoilParams:
    """A :class:`~aquarom.quadruped.soil.SoilParams` from itself or a preset name (``firm-mud`` or ``firm_mud``)."""
    if isinstance(soil, SoilParams):
        return soil
    if isinstance(soil, str):
        return SOIL_PRESETS[soil]
    raise ParameterError(
        f"soil must be a SoilParams or a preset name ({', '.join(SOIL_PRESETS.names())}), got {type(soil).__name__}"
    )


def plane_depth(radius: float) -> float:
    """Thickness of the paper's soil reference plane, R/2 [m] (section 3.2).

    Parameters
    ----------
    radius:
        Radius R of the spherical foot [m].
    """
    return 0.5 * radius


def foot_forces(soil: SoilParams, radius: float, pos: Any, vel: Any) -> dict[str, np.ndarray]:
    """The soil law at feet with centres ``pos`` and velocities ``vel`` (world, shape ``(..., 3)``).

    Returns ``force (..., 3)`` [N] on the foot, ``penetration (...)`` [m],
    ``normal (...)`` [N], ``stick (...)`` (bool: in contact and sliding slower
    than the threshold) and ``contact (...)`` (bool).

    Parameters
    ----------
    soil:
        The soil's contact law.
    radius:
        Radius of the spherical foot [m].
    pos:
        Foot centres, world frame, shape ``(..., 3)`` [m].
    vel:
        Foot velocities, world frame, shape ``(..., 3)`` [m/s].
    """
    pos = np.asarray(pos, dtype=float)
    vel = np.asarray(vel, dtype=float)
    delta = radius - pos[..., 2]
    contact = delta > 0
    fn = normal_force(delta, -vel[..., 2], soil)
    vt = vel[..., :2]
    s = np.hypot(vt[..., 0], vt[..., 1])
    mu = friction_coefficient(s, soil)
    safe = np.where(s > 0, s, 1.0)
    ft = np.where((s > 0)[..., None], -(mu * fn / safe)[..., None] * vt, 0.0)
    return {
        "force": np.concatenate([ft, fn[..., None]], axis=-1),
        "penetration": np.where(contact, delta, 0.0),
        "normal": fn,
        "stick": contact & (s < soil.velocity_threshold),
        "contact": contact,
    }
