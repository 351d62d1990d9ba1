"""Result of a quadruped multibody run: named time series, convertible to pandas.

States (per logged instant): trunk position ``x, y, z`` [m], orientation
quaternion ``qw, qx, qy, qz`` (world from trunk), linear velocity ``vx, vy, vz``
[m/s] (world frame), angular velocity ``wx, wy, wz`` [rad/s] (trunk frame), and
for each leg ``L`` the active joints' angles ``L_q1, L_q2`` [rad] and rates
``L_q1_rate, L_q2_rate`` [rad/s].

Outputs: ``L_q1_torque, L_q2_torque`` [N m] (servo torques), ``L_q1_ref,
L_q2_ref`` [rad] (setpoints), per foot ``L_foot_x/y/z`` [m] (centre, world),
``L_penetration`` [m], ``L_normal`` [N], ``L_friction_x/y`` [N], ``L_stick``
(1 stick, 0 slip or no contact), ``L_contact`` (1 in contact), ``L_closure`` [m]
(distance between the two halves of the closing joint E), ``speed`` [m/s]
(forward trunk velocity), ``total_normal`` [N] and ``momentum_x/y/z``
[kg m/s] (linear momentum of the whole robot).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import ParameterError
from ...results import Reason, SimResult
from ..soil import TIP_AREA
from ._compat import RenamedKeys
from .envelope import Envelope, requirement_envelope
from .params import JOINT_NAMES, LEG_NAMES, RobotParams

__all__ = ["QuadrupedResult", "RunTooShortError", "signal_layout", "state_layout", "JOINT_NAMES"]


class RunTooShortError(ParameterError):
    """A quantity needs whole gait cycles after the ramp and the run holds none.

    ``reason`` is :attr:`aquarom.results.Reason.TOO_SHORT`; the message ends with its hint.
    A :class:`~aquarom.errors.ParameterError` (what this raised before it had a reason).
    """

    reason = Reason.TOO_SHORT


def state_layout() -> tuple[tuple[str, ...], tuple[str, ...]]:
    """State names and units of every :class:`QuadrupedResult`: ``(names, units)``."""
    names = ["x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz"]
    units = ["m"] * 3 + ["-"] * 4 + ["m/s"] * 3 + ["rad/s"] * 3
    names += list(JOINT_NAMES)
    units += ["rad"] * 8
    names += [f"{j}_rate" for j in JOINT_NAMES]
    units += ["rad/s"] * 8
    return tuple(names), tuple(units)


def signal_layout() -> tuple[dict[str, list[str]], dict[str, list[str]]]:
    """State names and units as ``({"states": names}, {"states": units})`` (the old form of :func:`state_layout`)."""
    names, units = state_layout()
    return {"states": list(names)}, {"states": list(units)}


@dataclass(frozen=True, eq=False)
class QuadrupedResult(SimResult):
    """A :class:`~aquarom.results.SimResult` with the quadruped's accessors."""

    @classmethod
    def from_arrays(
        cls,
        *,
        t: np.ndarray,
        trunk: np.ndarray,
        q: np.ndarray,
        qd: np.ndarray,
        tau: np.ndarray,
        q_ref: np.ndarray,
        foot_pos: np.ndarray,
        foot_vel: np.ndarray,
        forces: Mapping[str, np.ndarray],
        closure: np.ndarray,
        params: RobotParams,
        info: Mapping[str, Any],
        momentum: np.ndarray | None = None,
    ) -> QuadrupedResult:
        """A result from the logged arrays: ``trunk (n, 13)`` (position, quaternion, world linear velocity,
        body angular velocity), ``q, qd, tau, q_ref (n, 8)``, ``foot_pos, foot_vel (n, 4, 3)``, the soil
        law's ``forces`` (:func:`~.contact.foot_forces`), ``closure (n, 4)`` [m], ``momentum (n, 3)`` [kg m/s].

        Parameters
        ----------
        t:
            Sample times [s], shape ``(n,)``.
        trunk:
            Trunk position [m], quaternion [-], world linear velocity [m/s], body angular velocity
            [rad/s], shape ``(n, 13)``.
        q, qd:
            Active joint angles [rad] and rates [rad/s], shape ``(n, 8)``.
        tau:
            Servo torques [N m], shape ``(n, 8)``.
        q_ref:
            Joint setpoints [rad], shape ``(n, 8)``.
        foot_pos, foot_vel:
            Foot centres [m] and velocities [m/s], world frame, shape ``(n, 4, 3)``.
        forces:
            The soil law's outputs (:func:`~.contact.foot_forces`: forces [N], penetrations [m], flags).
        closure:
            Loop-closure gap of each leg [m], shape ``(n, 4)``.
        params:
            The robot.
        info:
            Run information (solver, timings, ...).
        momentum:
            Total linear momentum [kg m/s], shape ``(n, 3)``.
        """
        names, units = state_layout()
        states = np.concatenate([trunk, q, qd], axis=1)
        out: dict[str, np.ndarray] = {}
        ou: dict[str, str] = {}
        for c, j in enumerate(JOINT_NAMES):
            out[f"{j}_torque"] = tau[:, c]
            ou[f"{j}_torque"] = "N m"
            out[f"{j}_ref"] = q_ref[:, c]
            ou[f"{j}_ref"] = "rad"
        for f, L in enumerate(LEG_NAMES):
            for k, a in enumerate("xyz"):
                out[f"{L}_foot_{a}"] = foot_pos[:, f, k]
                ou[f"{L}_foot_{a}"] = "m"
            out[f"{L}_penetration"] = forces["penetration"][:, f]
            ou[f"{L}_penetration"] = "m"
            out[f"{L}_normal"] = forces["normal"][:, f]
            ou[f"{L}_normal"] = "N"
            out[f"{L}_friction_x"] = forces["force"][:, f, 0]
            out[f"{L}_friction_y"] = forces["force"][:, f, 1]
            ou[f"{L}_friction_x"] = ou[f"{L}_friction_y"] = "N"
            out[f"{L}_stick"] = forces["stick"][:, f].astype(float)
            out[f"{L}_contact"] = forces["contact"][:, f].astype(float)
            ou[f"{L}_stick"] = ou[f"{L}_contact"] = "-"
            out[f"{L}_closure"] = closure[:, f]
            ou[f"{L}_closure"] = "m"
        out["speed"] = trunk[:, 7]
        ou["speed"] = "m/s"
        out["total_normal"] = forces["normal"].sum(axis=1)
        ou["total_normal"] = "N"
        if momentum is not None:
            for k, a in enumerate("xyz"):
                out[f"momentum_{a}"] = momentum[:, k]
                ou[f"momentum_{a}"] = "kg m/s"
        return cls(
            t=t,
            states=states,
            state_names=names,
            state_units=units,
            params=params,
            outputs=out,
            output_units=ou,
            info=info,
        )

    # -- arrays -------------------------------------------------------------------
    def joint_array(self, kind: str = "angle") -> np.ndarray:
        """``(n, 8)`` array of the active joints: ``angle`` [rad], ``rate`` [rad/s], ``torque`` [N m], ``ref`` [rad]."""
        suffix = {"angle": "", "rate": "_rate", "torque": "_torque", "ref": "_ref"}[kind]
        return np.stack([self[f"{j}{suffix}"] for j in JOINT_NAMES], axis=1)

    def foot_array(self, kind: str) -> np.ndarray:
        """``(n, 4)`` per-foot array: ``penetration``, ``normal``, ``stick``, ``contact``, ``closure``."""
        return np.stack([self[f"{L}_{kind}"] for L in LEG_NAMES], axis=1)

    # -- summaries ------------------------------------------------------------------
    def walking_window(self, cycles: int | None = None) -> np.ndarray:
        """Boolean mask of the last whole gait cycles (after settling and the ramp).

        ``cycles``: how many (default: all whole cycles that fit after the ramp).
        """
        self.raise_for_status()
        T = float(self.info["gait_period"])
        start = float(self.info["settle_time"]) + float(self.info.get("ramp_time", 0.0))
        end = float(self.t[-1])
        avail = int(math.floor((end - start) / T + 1e-9))
        if avail < 1:
            raise RunTooShortError(
                Reason.TOO_SHORT.describe(
                    f"the run has no whole gait cycle after t = {start:.3g} s (ends at {end:.3g} s, T = {T:.3g} s; "
                    f"it needs duration >= ramp + one period = {start - float(self.info['settle_time']) + T:.3g} s)"
                )
            )
        n = avail if cycles is None else min(cycles, avail)
        t0 = end - n * T
        return (self.t >= t0 - 1e-9) & (self.t <= end + 1e-9)

    def walking_speed(self, cycles: int | None = None) -> float:
        """Mean forward speed [m/s] over the last whole gait cycles (trunk x displacement / time)."""
        w = self.walking_window(cycles)
        t = self.t[w]
        x = self["x"][w]
        return float((x[-1] - x[0]) / (t[-1] - t[0]))

    def max_penetration(self) -> float:
        """Largest foot penetration [m] over the run."""
        p = self.foot_array("penetration")
        return float(np.max(p)) if p.size else float("nan")

    def max_closure_error(self) -> float:
        """Largest loop-closure error [m] over all legs and instants."""
        c = self.foot_array("closure")
        return float(np.max(c)) if c.size else float("nan")

    def bearing(self) -> dict[str, Any]:
        """The feet's loads against the soil's bearing limit (eq. 7, F_limit = A_tip P_c, the paper's tip area).

        ``peak_load_n`` per foot (the largest normal force over the run) [N], ``bearing_limit_n`` [N],
        ``ratio_max`` (the largest peak over F_limit), ``foot`` (the foot that sets it), ``soil``.
        """
        soil = self.info.get("soil", {})
        pressure = float(soil.get("bearing_pressure", math.nan))
        limit = TIP_AREA * pressure
        normal = self.foot_array("normal")
        peaks = {L: float(np.max(normal[:, f])) if normal.size else math.nan for f, L in enumerate(LEG_NAMES)}
        worst = max(peaks, key=lambda k: peaks[k]) if normal.size else LEG_NAMES[0]
        return {
            "peak_load_n": peaks,
            "bearing_limit_n": limit,
            "ratio_max": peaks[worst] / limit,
            "foot": worst,
            "soil": str(soil.get("name", "?")),
        }

    def envelope(self, cycles: int | None = None) -> Envelope:
        """The torque-speed requirement envelope over the last gait cycles (see :mod:`.envelope`)."""
        return requirement_envelope(self, cycles=cycles)

    def summary(self) -> dict[str, float]:
        """Key numbers of the run (JSON-friendly; SI, unit-suffixed keys).

        The walking numbers (speed, peak joint speed and torque, stick fraction, duty factor) are
        present only when the run holds a whole gait cycle after the ramp.
        """
        self.raise_for_status()
        d: dict[str, float] = {
            "duration_s": float(self.t[-1] - self.t[0]),
            "underwater_weight_n": float(self.info.get("underwater_weight", float("nan"))),
            "max_penetration_m": self.max_penetration(),
            "plane_depth_m": float(self.info["soil"]["plane_depth"]),
            "max_closure_error_m": self.max_closure_error(),
            "dt_s": float(self.info["dt"]),
            "real_time_factor": float(self.info.get("real_time_factor", float("nan"))),
        }
        b = self.bearing()
        d["bearing_limit_n"] = b["bearing_limit_n"]
        d["peak_foot_load_n"] = b["peak_load_n"][b["foot"]]
        d["bearing_limit_ratio_max"] = b["ratio_max"]
        try:
            w = self.walking_window()
            d["walking_speed_m_s"] = self.walking_speed()
            d["peak_joint_speed_rad_s"] = float(np.max(np.abs(self.joint_array("rate")[w])))
            d["peak_joint_torque_n_m"] = float(np.max(np.abs(self.joint_array("torque")[w])))
            d["stick_fraction"] = float(np.mean(self.foot_array("stick")[w][self.foot_array("contact")[w] > 0]))
            d["duty_factor"] = float(np.mean(self.foot_array("contact")[w]))
        except RunTooShortError:
            pass
        return RenamedKeys(d, "QuadrupedResult.summary()")
