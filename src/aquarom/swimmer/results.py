"""The result of one swimmer run (:class:`SwimResult`), its state names, and the outputs derived from the states."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..contract import deprecated
from ..errors import ParameterError
from ..results import SimResult
from .gaits import Gait
from .kinematics import chain_outputs, joint_torques
from .params import SwimmerParams

__all__ = ["SwimResult", "state_names", "trajectory_outputs", "MODEL_IDS"]

#: the model names of :func:`~aquarom.swimmer.simulate` -> their ids (``info["model"]``)
MODEL_IDS: dict[str, str] = {
    "sc": "swimmer.sc",
    "pf": "swimmer.pf",
    "hybrid": "swimmer.hybrid",
    "lighthill": "swimmer.lighthill",
    "mujoco": "swimmer.mujoco",
}


def state_names(model: str, n_links: int) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Names and units of the state columns of a result."""
    joints = [f"joint_{j + 1}" for j in range(n_links - 1)]
    q = ["x", "y", "theta", *joints]
    qu = ["m", "m", "rad", *["rad"] * len(joints)]
    if model == "pf":
        return ("x", "y", "theta"), ("m", "m", "rad")
    rates = ["vx", "vy", "omega", *[f"{j}_rate" for j in joints]]
    ru = ["m/s", "m/s", "rad/s", *["rad/s"] * len(joints)]
    return (tuple(q + rates + ["positive_work", "net_work", "drag_dissipation"]), tuple(qu + ru + ["J", "J", "J"]))


def trajectory_outputs(
    params: SwimmerParams, gait: Gait, model: str, t: np.ndarray, y: np.ndarray
) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Link poses, joint angles (actual and commanded) and, for SC, joint torques, power and
    kinetic energy at the samples ``t`` of the states ``y``; with their units.

    Parameters
    ----------
    params:
        The swimmer.
    gait:
        The commanded gait.
    model:
        ``"sc"``, ``"pf"``, ``"hybrid"`` or ``"lighthill"`` (the last two: the SC state).
    t:
        Sample times [s].
    y:
        The states at ``t``, one row per sample: SC ``[q, qd, W+, W, E_drag]`` [m, rad, m/s,
        rad/s, J], PF ``[x, y, theta]`` [m, m, rad].
    """
    nj = params.n_joints
    th_d, thd_d, _ = gait.evaluate(t, nj)
    n = nj + 3
    if model != "pf":
        q, qd = y[:, :n], y[:, n : 2 * n]
        joint = q[:, 3:]
        chain = chain_outputs(params, q, qd)
    else:
        joint = th_d
        q, qd = np.concatenate([y[:, :3], joint], axis=1), None
        chain = chain_outputs(params, q)
    lx, ly = chain["link_x"], chain["link_y"]
    out = {
        "link_x": lx,
        "link_y": ly,
        "link_theta": chain["link_theta"],
        "joint_angle": joint,
        "joint_angle_desired": th_d,
        "com_x": lx.mean(axis=1),
        "com_y": ly.mean(axis=1),
    }
    units = {
        "link_x": "m",
        "link_y": "m",
        "link_theta": "rad",
        "joint_angle": "rad",
        "joint_angle_desired": "rad",
        "com_x": "m",
        "com_y": "m",
    }
    if qd is not None:
        tau = joint_torques(params, th_d, thd_d, joint, qd[:, 3:])
        out["joint_torque"] = tau
        out["joint_power"] = np.sum(tau * qd[:, 3:], axis=1)
        out["kinetic_energy"] = chain["kinetic_energy"]
        units.update({"joint_torque": "N m", "joint_power": "W", "kinetic_energy": "J"})
    return out, units


@dataclass(frozen=True, eq=False, repr=False)
class SwimResult(SimResult):
    """One swimmer simulation: the trajectory (named states, every link's pose), metrics, what was run.

    Extra attributes beyond :class:`~aquarom.results.SimResult`:

    metrics:
        ``name -> float`` (keys :data:`~aquarom.swimmer.METRICS`, units
        :data:`~aquarom.swimmer.METRIC_UNITS`); all NaN when the run failed.
    gait:
        The gait that drove the run.
    model:
        ``"sc"`` or ``"pf"`` (``info["model"]`` is the id, ``"swimmer.sc"`` / ``"swimmer.pf"``).
    strokes:
        Number of strokes simulated (a float when the run was given a ``duration`` that is not a
        whole number of strokes).

    Outputs (``result.outputs``, shape ``(n_samples, ...)``): ``link_x``, ``link_y``,
    ``link_theta`` (``(n, N)``, every link's centroid and heading, world frame),
    ``joint_angle`` and ``joint_angle_desired`` (``(n, N-1)``), ``com_x``, ``com_y``; SC
    also ``joint_torque`` (``(n, N-1)``), ``joint_power`` (total, ``(n,)``),
    ``kinetic_energy`` (bodies + added mass); SC with ``backend="reference"`` also
    ``joint_reaction`` (``(n, N-1, 2)``, the force [N] on link j+1 from link j, world frame,
    from the reference's Newton-Euler formulation).
    """

    metrics: Mapping[str, float] = field(default_factory=dict)
    gait: Any = None
    model: str = "sc"
    strokes: float = 0

    @property
    def n_links(self) -> int:
        """Number of links of the simulated swimmer."""
        return int(self.params.n_links) if self.params is not None else 0

    def link_poses(self) -> np.ndarray:
        """Every link's pose ``[x, y, theta]`` [m, m, rad] at every sample: shape ``(n, N, 3)``."""
        return np.stack([self.outputs["link_x"], self.outputs["link_y"], self.outputs["link_theta"]], axis=-1)

    def stroke_profile(self) -> np.ndarray:
        """Per-stroke displacement of the central link in the body frame at the stroke's start.

        Shape ``(strokes, samples_per_stroke + 1, 2)``: ``[..., 0]`` forward, ``[..., 1]``
        lateral [m], against the stroke time ``np.linspace(0, period, samples_per_stroke + 1)``.
        Needs a run of whole strokes.
        """
        self.raise_for_status()
        if self.strokes != int(self.strokes):
            raise ParameterError(f"stroke_profile needs whole strokes; this run has {self.strokes:g}")
        strokes = int(self.strokes)
        sps = int(self.info["samples_per_stroke"])
        x, y, th = self["x"], self["y"], self["theta"]
        prof = np.zeros((strokes, sps + 1, 2))
        for k in range(strokes):
            s = slice(k * sps, k * sps + sps + 1)
            dx, dy = x[s] - x[k * sps], y[s] - y[k * sps]
            c, sn = math.cos(th[k * sps]), math.sin(th[k * sps])
            prof[k, :, 0] = c * dx + sn * dy
            prof[k, :, 1] = -sn * dx + c * dy
        return prof

    def joint_reactions(self) -> np.ndarray:
        """Deprecated: the joint reaction forces [N], shape ``(n, N-1, 2)`` (SC only).

        Use the ``joint_reaction`` output of a ``backend="reference"`` run, or
        :func:`aquarom.swimmer.reference.joint_reactions` of this result.
        """
        deprecated(
            "SwimResult.joint_reactions()",
            "aquarom.swimmer.reference.joint_reactions(result), or the 'joint_reaction' output of "
            "simulate(..., backend='reference')",
        )
        self.raise_for_status()
        if self.model != "sc":
            raise ParameterError("joint reactions exist for the slender-cylinder model only (model='sc')")
        # the deprecated spelling reaches the reference implementation; removed in 0.3.0
        from .reference import joint_reactions

        return joint_reactions(self)
