"""The step-size rule for the contact and servo forces, derived from the parameters.

An explicitly integrated linear element is stable for ``dt < 2/omega`` (a spring
``k`` on a mass ``m``: ``omega = sqrt(k/m)``) and for ``dt < 2 m / c`` (a damper
``c``). At a foot, ``m`` is the foot's apparent mass along the force direction,
``1 / (e^T J G J^T e)`` at the assembled pose (J: the foot-centre Jacobian,
G: the constrained inverse inertia ``(M + Je^T D Je)^-1`` with the loop
closures). The elements:

* soil spring ``k`` (normal; for the nonlinear law its slope at the static
  penetration): ``dt < 2 sqrt(m_z / k)``;
* soil damper ``c`` (normal, while pressing in): ``dt < 2 m_z / c``;
* stick friction, whose regularised slope ``mu_s N / v_th`` acts as a damper:
  ``dt < 2 m_t v_th / (mu_s N)``, with ``N`` half the underwater weight (two
  feet carrying the robot);
* servo stiffness ``kp`` on the apparent inertia ``I`` of the fastest mode of a
  leg's two active joints: ``dt < 2 sqrt(I / kp)`` -- reported for reference:
  the servos are always integrated implicitly (``kp`` and ``kd``).

With ``contact="explicit"`` the three soil limits apply; with
``contact="implicit"`` (the default) the soil spring, the damper and the stick
slope are integrated implicitly like the servos, and no stability limit
remains: the step is then chosen for accuracy. The loop-closure constraints'
time constant is ``2 dt`` (MuJoCo's smallest safe value); their error stays
below 1e-5 m while walking for dt from 0.5 to 2 ms. Implicit integration is stable at any step, but it resolves a mode only while
the step is below half the mode's natural period, ``pi sqrt(m/k)`` (Nyquist;
beyond it the mode is aliased and the implicit scheme merely damps it out):
:func:`resolution_limit` is that bound for the servo mode and the soil spring,
``pi/2`` times their ``2 sqrt(m/k)`` limits above, and
:func:`~aquarom.quadruped.multibody.simulate` refuses a larger step (about
4.6 ms for the paper's robot; measured: at 5 ms the peak joint speed is already
28% off a 0.25 ms reference, ``benchmarks/quadruped_multibody_dt_accuracy.py``).
A step above ``step_safety`` times the smallest
applicable limit is refused (``check_step=False`` turns the refusal into a
warning). For the paper's Table 2 soil (``c = 1.166e7 N s/m``) the explicit
damper limit is about 1e-8 s: only the implicit mode can run it.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from ...errors import AquaromWarning
from ..soil import SoilParams, static_penetration
from ._mujoco import mujoco_module
from .mjcf import ModelHandle
from .params import RobotParams, StepOptions

__all__ = ["apparent_masses", "explicit_step_limit", "resolution_limit", "check_step"]


def apparent_masses(handle: ModelHandle, qpos: np.ndarray | None = None) -> dict[str, float]:
    """Smallest apparent masses [kg] of the feet (normal ``z``, tangential ``t``) and joint inertia [kg m^2].

    Computed with the loop-closure constraints (the inverse inertia
    ``(M + Je^T D Je)^-1`` the solver uses) at the assembled pose; the joint value
    is the inertia of the fastest servo mode, ``1 / lambda_max`` of the active
    joints' block.

    Parameters
    ----------
    handle:
        The compiled MuJoCo model.
    qpos:
        MuJoCo generalised positions to evaluate at (free joint [m] and quaternion [-], hinges
        [rad]); default: the model's assembled pose ``qpos0``.
    """
    mujoco = mujoco_module()
    m = handle.model
    d = mujoco.MjData(m)
    if qpos is not None:
        d.qpos[:] = qpos
    mujoco.mj_forward(m, d)
    nv = m.nv
    M = np.zeros((nv, nv))
    mujoco.mj_fullM(m, d, M)
    Je = np.asarray(d.efc_J).reshape(d.nefc, nv) if d.nefc else np.zeros((0, nv))
    G = np.linalg.inv(M + Je.T @ (np.asarray(d.efc_D)[:, None] * Je))
    jac = np.zeros((3, nv))
    mz, mt = math.inf, math.inf
    for s in handle.foot_site:
        mujoco.mj_jacSite(m, d, jac, None, int(s))
        a = jac @ G @ jac.T  # 3x3 inverse apparent-mass matrix
        mz = min(mz, 1.0 / a[2, 2])
        mt = min(mt, 1.0 / a[0, 0], 1.0 / a[1, 1])
    inertia = math.inf
    for dofs in handle.active_dof:
        blk = G[np.ix_(dofs, dofs)]
        inertia = min(inertia, 1.0 / float(np.max(np.linalg.eigvalsh(blk))))
    return {"foot_normal": float(mz), "foot_tangential": float(mt), "joint": float(inertia)}


def explicit_step_limit(
    masses: Mapping[str, float], law: SoilParams, kp: float, normal_load: float
) -> dict[str, float]:
    """Stability limits [s] of each explicitly integrated element (``inf`` where absent).

    ``masses`` as :func:`apparent_masses` gives them, ``kp`` the servo gain [N m/rad],
    ``normal_load`` the normal force of one stance foot [N].
    """
    mz, mt, inertia = masses["foot_normal"], masses["foot_tangential"], masses["joint"]
    k = law.stiffness
    if getattr(law, "force_law", "linear") == "nonlinear" and k > 0:
        x = static_penetration(normal_load / 2.0, law)  # a quarter of the weight per foot
        k = law.stiffness * law.exponent * x ** (law.exponent - 1.0)
    lim = {
        "soil_spring": 2.0 * math.sqrt(mz / k) if k > 0 else math.inf,
        "soil_damper": 2.0 * mz / law.damping if law.damping > 0 else math.inf,
        "stick_friction": (2.0 * mt * law.velocity_threshold / (law.mu_static * normal_load))
        if law.mu_static > 0 and normal_load > 0
        else math.inf,
        "servo": 2.0 * math.sqrt(inertia / kp) if kp > 0 else math.inf,
    }
    return lim


def resolution_limit(limits: Mapping[str, float]) -> tuple[float, str]:
    """``(dt [s], element)``: the largest step that still resolves the fastest stiff mode.

    ``limits`` (``{element: dt}`` [s]) as :func:`explicit_step_limit` gives them; the bound is half the natural
    period ``pi sqrt(m/k)`` of the servo mode and of the soil spring (``pi/2`` times their
    ``2 sqrt(m/k)`` stability limits), the smaller of the two, with the element that sets it.
    """
    which = min(("servo", "soil_spring"), key=lambda k: limits[k])
    return 0.5 * math.pi * limits[which], which


def check_step(handle: ModelHandle, robot: RobotParams, law: SoilParams, options: StepOptions) -> dict[str, Any]:
    """Limits for this model and ``options.dt``; ``refused`` holds the reason when the step is too large.

    Returns ``limits_s`` (every element's limit, :func:`explicit_step_limit`), ``masses``,
    ``applicable`` (the limits the contact mode must respect), ``allowed_dt`` [s] and ``binding``
    (the smallest applicable limit's name), ``resolution_dt`` [s] and ``resolution_element``
    (:func:`resolution_limit`), plus ``refused`` or ``warning`` (with
    ``check_step=False``) when ``options.dt`` exceeds ``allowed_dt``. The servo gain is the model's.
    """
    masses = apparent_masses(handle)
    kp = float(handle.model.actuator_gainprm[handle.servo_act[0, 0], 0])
    lim = explicit_step_limit(masses, law, kp, max(robot.underwater_weight(), 0.0) / 2.0)
    applicable = ["soil_spring", "soil_damper", "stick_friction"] if options.contact == "explicit" else []
    resolution, resolved_by = resolution_limit(lim)
    if not applicable:
        return {
            "limits_s": lim,
            "masses": masses,
            "applicable": [],
            "allowed_dt": math.inf,
            "binding": "none",
            "resolution_dt": resolution,
            "resolution_element": resolved_by,
        }
    smallest = min(lim[k] for k in applicable)
    which = min(applicable, key=lambda k: lim[k])
    allowed = options.step_safety * smallest
    out: dict[str, Any] = {
        "limits_s": lim,
        "masses": masses,
        "applicable": applicable,
        "allowed_dt": allowed,
        "binding": which,
        "resolution_dt": resolution,
        "resolution_element": resolved_by,
    }
    if options.dt > allowed:
        msg = (
            f"time step dt = {options.dt:g} s exceeds {options.step_safety:g} x the {which.replace('_', ' ')} "
            f"stability limit {smallest:.3g} s of the {options.contact} contact (allowed dt <= {allowed:.3g} s)"
        )
        if options.contact == "explicit" and which in ("soil_damper", "stick_friction"):
            msg += "; use contact='implicit' or a smaller dt"
        if options.check_step:
            out["refused"] = msg
        else:
            warnings.warn(msg, AquaromWarning, stacklevel=3)
            out["warning"] = msg
    return out
