"""The controller: PD(+I) position servos on the eight active joints, tracking the gait's setpoints.

The servo law (per joint, ``tau = kp (q_ref - q) + kd (ff qd_ref - qd) + ki * integral(q_ref - q) dt``,
saturated at the torque limit) is evaluated in the compiled kernels, implicitly
(:func:`~._kernels.post_kernel`); this module holds what it tracks and with which
gains: :class:`ServoController` turns a gait into the setpoint table on the
simulation's step grid (:func:`~.setpoints.joint_setpoints`: the gait's inverse
kinematics, a standing phase, the amplitude ramp), on the model's angle branch,
and gives the kernels its arrays and gains by name.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..fivebar import LegGeometry
from .params import ServoParams
from .setpoints import joint_setpoints

__all__ = ["ServoController"]


@dataclass
class ServoController:
    """Setpoints and gains of the joint servos over one run.

    Attributes
    ----------
    servo: the gains and the torque limit.
    q_ref, qd_ref: ``(n_steps + 1, 8)`` angle [rad] and rate [rad/s] setpoints on the step grid
        (columns :data:`~.params.JOINT_NAMES`).
    feet: ``(n_steps + 1, 4, 2)`` the foot targets they come from [m] (leg planes).
    integ: ``(8,)`` the integral of the tracking error [rad s] (the kernels update it).
    """

    servo: ServoParams
    q_ref: np.ndarray
    qd_ref: np.ndarray
    feet: np.ndarray
    integ: np.ndarray = field(default_factory=lambda: np.zeros(8))

    @classmethod
    def from_gait(
        cls,
        gait: Any,
        leg: LegGeometry,
        servo: ServoParams,
        t: np.ndarray,
        *,
        settle_time: float,
        ramp_time: float,
        ik: Callable[..., Any] | None = None,
    ) -> ServoController:
        """Setpoints of ``gait`` on the step grid ``t`` [s] (see :func:`~.setpoints.joint_setpoints`).

        Raises :class:`~aquarom.errors.WorkspaceError` if a foot target is outside the leg's workspace.

        Parameters
        ----------
        gait:
            The gait (foot trajectories).
        leg:
            The five-bar leg geometry.
        servo:
            The servo parameters.
        t:
            The step grid [s].
        settle_time:
            Time the robot stands at the gait's initial pose before the gait starts [s].
        ramp_time:
            Time over which the gait's amplitudes ramp from 0 to 1 [s].
        ik:
            Inverse kinematics ``ik(geom, p)`` (default: the five-bar's).
        """
        sp = joint_setpoints(gait, leg, t, settle_time=settle_time, ramp_time=ramp_time, ik=ik)
        return cls(servo, np.ascontiguousarray(sp["q"]), np.ascontiguousarray(sp["qd"]), sp["feet"])

    def on_branch(self, q_model: np.ndarray) -> None:
        """Shift the angle setpoints by whole turns onto the branch of the model's angles ``q_model`` (8,) [rad]."""
        shift = 2 * np.pi * np.round((np.asarray(q_model) - self.q_ref[0]) / (2 * np.pi))
        self.q_ref = np.ascontiguousarray(self.q_ref + shift)

    @property
    def start(self) -> np.ndarray:
        """``(4, 2)`` the setpoint at the run's start (the pose the robot is placed in) [rad]."""
        return self.q_ref[0].reshape(4, 2)

    def kernel_arrays(self) -> dict[str, np.ndarray]:
        """The controller's part of the kernels' :class:`~._kernels.LoopArrays`, by field name."""
        return {"q_ref": self.q_ref, "qd_ref": self.qd_ref, "integ": self.integ}

    def kernel_gains(self) -> dict[str, float]:
        """The controller's part of the kernels' :class:`~._kernels.KernelParams`, by field name."""
        s = self.servo
        return {
            "kp": s.kp,
            "kd": s.kd,
            "ki": s.ki,
            "ff": s.velocity_feedforward,
            "torque_limit": s.torque_limit if math.isfinite(s.torque_limit) else 1e300,
        }
