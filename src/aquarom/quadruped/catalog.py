"""The models of the seabed-quadruped family, as the conformance test (``tests/test_contract.py``) and the docs see them.

* ``quadruped.joint`` -- the PID joint loop through the ESC (:func:`aquarom.quadruped.joint.simulate_joint`);
* ``quadruped.multibody`` -- the MuJoCo gait, listed by :mod:`aquarom.quadruped.multibody.catalog`
  when that module exists (it is merged in below; nothing else of the multibody package is imported here).

Importing this module imports no compiled kernel: every entry's runs are functions, called on demand.
"""

from __future__ import annotations

import numpy as np

from ..contract import ModelSpec
from ..results import SimResult
from .joint import PAPER_DRIVE, TABLE6_SETPOINTS, simulate_joint

__all__ = ["MODELS"]


def _joint_example() -> SimResult:
    """A quarter period of Table 6's Q1 setpoint (420 controller periods) with the paper's gains."""
    return simulate_joint(PAPER_DRIVE, TABLE6_SETPOINTS["q1"], cycles=0.25)


def _joint_reference() -> SimResult:
    """The example through the plain-Python loop (the plant map evaluated exactly)."""
    return simulate_joint(PAPER_DRIVE, TABLE6_SETPOINTS["q1"], cycles=0.25, backend="reference")


def _half_radian_jump(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A 0.5 rad joint step at t > 0 [rad], and a zero rate [rad/s]."""
    return np.where(t > 0, 0.5, 0.0), np.zeros_like(t)


def _joint_failing() -> SimResult:
    """A 0.5 rad step: the PID asks the ESC for more than Table 4's 1580 us (the motor limit)."""
    return simulate_joint(PAPER_DRIVE, _half_radian_jump, duration=1.0)


def _joint_bad_backend() -> SimResult:
    return simulate_joint(PAPER_DRIVE, TABLE6_SETPOINTS["q1"], cycles=0.25, backend="fast")


#: ``{model id: ModelSpec}`` of the family.
MODELS: dict[str, ModelSpec] = {
    "quadruped.joint": ModelSpec(
        id="quadruped.joint",
        simulate=simulate_joint,
        example=_joint_example,
        failing=_joint_failing,
        failing_reason="motor_limit",
        reference=_joint_reference,
        description="PID position loop of one leg joint through a speed-controlled motor and its ESC (Figs. 15, 17-18)",
        extra={"bad_backend": _joint_bad_backend},
    ),
}

# the multibody model lives in its own subpackage (and its own catalog); merge it in where it exists
try:
    from .multibody.catalog import MODELS as _MULTIBODY_MODELS
except ModuleNotFoundError as _exc:  # only a missing catalog module is tolerated, not a broken one
    if _exc.name != f"{__package__}.multibody.catalog":
        raise
else:
    MODELS.update(_MULTIBODY_MODELS)
