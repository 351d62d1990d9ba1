"""Torque-speed requirement envelope of the active joints over a gait cycle.

Per joint: peak |torque| and RMS torque [N m], peak |speed| and RMS speed
[rad/s], and the peak mechanical power |tau * omega| [W], over the last whole
gait cycles of a run; plus the design point (the largest peak torque and the
largest peak speed over all joints, the way the paper sizes its gearbox from
T_Q2 and omega_2). :meth:`Envelope.to_json` writes the requirements file that
``aquarom quadruped actuator size --requirements FILE`` sizes with the
seabed-legs model's gearbox sizing (:meth:`Envelope.actuator_size_command` gives
the equivalent ``--torque .. --speed-rpm ..`` line; the file format is
:data:`aquarom.quadruped.actuator.REQUIREMENTS_SCHEMA`, see
:func:`aquarom.quadruped.actuator.load_requirements`).

Keys use the unit suffixes of ``docs/conventions.md`` (``peak_torque_n_m``,
``peak_power_w``). The file's ``design`` block also carries the old spellings
(``torque_N_m``, ``rms_torque_N_m``, ``power_W``) for one release, so that
readers of either spelling accept it; in Python an old key still reads, with a
deprecation warning.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from ...jsonutil import write_json_atomic
from ...plotting import subplots
from ..actuator import REQUIREMENTS_SCHEMA as SCHEMA
from ..actuator import JointRequirement, load_requirements
from ._compat import OLD_KEYS, RenamedKeys
from .params import JOINT_NAMES

__all__ = ["Envelope", "requirement_envelope", "load_requirements", "SCHEMA"]

RPM = 60.0 / (2.0 * math.pi)


class GaitRun(Protocol):
    """What :func:`requirement_envelope` reads of a run (a :class:`~.results.QuadrupedResult`)."""

    @property
    def t(self) -> np.ndarray: ...

    @property
    def info(self) -> Mapping[str, Any]: ...

    def walking_window(self, cycles: int | None = None) -> np.ndarray: ...

    def joint_array(self, kind: str = "angle") -> np.ndarray: ...


@dataclass(frozen=True)
class Envelope:
    """Torque-speed requirements of the eight active joints.

    Attributes
    ----------
    joints: per joint name (``LF_q1`` ...) a dict of ``peak_torque_n_m``,
        ``rms_torque_n_m``, ``peak_speed_rad_s``, ``rms_speed_rad_s``,
        ``peak_power_w``.
    cycles: number of gait cycles analysed; ``period`` [s].
    samples: the (speed [rad/s], torque [N m]) samples per joint, for the figure.
    source: what was run (gait, soil, step).
    bearing: the feet's peak loads against the soil's bearing limit over the run
        (:meth:`~.results.QuadrupedResult.bearing`: ``peak_load_n`` per foot, ``bearing_limit_n``,
        ``ratio_max``, ``foot``, ``soil``; ``exceeded`` when a foot load is above F_limit, which
        :func:`~aquarom.quadruped.multibody.simulate` has then warned about): torques sized on a run
        whose feet exceed the bearing limit assume a soil that holds them.
    """

    joints: dict[str, dict[str, float]]
    cycles: int
    period: float
    samples: dict[str, tuple[np.ndarray, np.ndarray]] = field(repr=False, default_factory=dict)
    source: dict[str, Any] = field(default_factory=dict)
    bearing: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        joints = {k: RenamedKeys(v, f"Envelope.joints[{k!r}]") for k, v in self.joints.items()}
        object.__setattr__(self, "joints", joints)

    @property
    def design_torque(self) -> float:
        """Largest peak |torque| over the joints [N m]."""
        return max(j["peak_torque_n_m"] for j in self.joints.values())

    @property
    def design_speed(self) -> float:
        """Largest peak |speed| over the joints [rad/s]."""
        return max(j["peak_speed_rad_s"] for j in self.joints.values())

    def design(self) -> dict[str, Any]:
        """The design point (what a single actuator type must deliver): torque [N m], speed [rad/s, rpm],
        RMS torque [N m], power [W], and the joints that set the torque and the speed."""
        return RenamedKeys(
            {
                "torque_n_m": self.design_torque,
                "speed_rad_s": self.design_speed,
                "speed_rpm": self.design_speed * RPM,
                "rms_torque_n_m": max(j["rms_torque_n_m"] for j in self.joints.values()),
                "power_w": max(j["peak_power_w"] for j in self.joints.values()),
                "torque_joint": max(self.joints, key=lambda k: self.joints[k]["peak_torque_n_m"]),
                "speed_joint": max(self.joints, key=lambda k: self.joints[k]["peak_speed_rad_s"]),
            },
            "Envelope.design()",
        )

    def requirement(self, joint: str | None = None) -> JointRequirement:
        """The seabed-legs model's :class:`~aquarom.quadruped.actuator.JointRequirement`
        of one joint, or (``None``) the design point over all joints."""
        if joint is None:
            d = self.design()
            return JointRequirement(d["torque_n_m"], d["speed_rad_s"], d["rms_torque_n_m"], d["power_w"])
        j = self.joints[joint]
        return JointRequirement(j["peak_torque_n_m"], j["peak_speed_rad_s"], j["rms_torque_n_m"], j["peak_power_w"])

    def actuator_size_command(self) -> str:
        """The ``aquarom quadruped actuator size`` command line for the design point."""
        d = self.design()
        return f"aquarom quadruped actuator size --torque {d['torque_n_m']:.4g} --speed-rpm {d['speed_rpm']:.4g}"

    def to_dict(self) -> dict[str, Any]:
        """The requirements document (schema :data:`SCHEMA`); ``design`` also under the old key spellings."""
        design = dict(self.design())
        old = {o: design[n] for o, n in OLD_KEYS.items() if n in design}
        return {
            "schema": SCHEMA,
            "design": {**design, **old},
            "joints": {k: dict(v) for k, v in self.joints.items()},
            "cycles": self.cycles,
            "period_s": self.period,
            "source": self.source,
            "bearing": self.bearing,
            "actuator_size_command": self.actuator_size_command(),
        }

    def to_json(self, path: str | Path) -> Path:
        """Write the requirements file (atomically)."""
        return write_json_atomic(path, self.to_dict())

    def figure(self, title: str | None = None) -> Any:
        """Torque-speed plane (a :class:`matplotlib.figure.Figure`): each joint's (speed, torque) cycle,
        its peak box and RMS point."""
        from matplotlib import colormaps

        fig, ax = subplots(figsize=(7.5, 5.2))
        cmap = colormaps["tab10"]
        for i, name in enumerate(self.joints):
            w, tau = self.samples.get(name, (np.zeros(0), np.zeros(0)))
            col = cmap(i % 10)
            ax.plot(w, tau, lw=0.8, color=col, alpha=0.7, label=name)
            j = self.joints[name]
            ax.plot(j["rms_speed_rad_s"], j["rms_torque_n_m"], "o", color=col, ms=4)
        T, W = self.design_torque, self.design_speed
        ax.plot([-W, W, W, -W, -W], [-T, -T, T, T, -T], "k--", lw=1.2, label=f"envelope {T:.3g} N m, {W:.3g} rad/s")
        ax.set_xlabel("joint speed [rad/s]")
        ax.set_ylabel("joint torque [N m]")
        ax.axhline(0, color="0.7", lw=0.5)
        ax.axvline(0, color="0.7", lw=0.5)
        ax.set_title(title or f"torque-speed requirement over {self.cycles} gait cycle(s)")
        ax.legend(fontsize=7, ncol=3, loc="upper right")
        return fig


def requirement_envelope(result: GaitRun, cycles: int | None = None) -> Envelope:
    """The :class:`Envelope` of a :class:`~.results.QuadrupedResult` over its last gait cycles.

    Raises :class:`~.results.RunTooShortError` (reason ``too_short``) if the run holds no
    whole gait cycle after the ramp.
    """
    w = result.walking_window(cycles)
    tau = result.joint_array("torque")[w]
    om = result.joint_array("rate")[w]
    T = float(result.info["gait_period"])
    n_cycles = int(round((result.t[w][-1] - result.t[w][0]) / T))
    joints: dict[str, dict[str, float]] = {}
    samples: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for c, name in enumerate(JOINT_NAMES):
        joints[name] = {
            "peak_torque_n_m": float(np.max(np.abs(tau[:, c]))),
            "rms_torque_n_m": float(np.sqrt(np.mean(tau[:, c] ** 2))),
            "peak_speed_rad_s": float(np.max(np.abs(om[:, c]))),
            "rms_speed_rad_s": float(np.sqrt(np.mean(om[:, c] ** 2))),
            "peak_power_w": float(np.max(np.abs(tau[:, c] * om[:, c]))),
        }
        samples[name] = (om[:, c], tau[:, c])
    src = {k: result.info.get(k) for k in ("gait", "soil", "dt", "contact", "servo")}
    bearing_of = getattr(result, "bearing", None)
    got: Any = bearing_of() if callable(bearing_of) else {}
    bearing: dict[str, Any] = dict(got)
    if bearing:
        bearing["exceeded"] = bool(bearing["ratio_max"] > 1)
    return Envelope(joints=joints, cycles=n_cycles, period=T, samples=samples, source=src, bearing=bearing)
