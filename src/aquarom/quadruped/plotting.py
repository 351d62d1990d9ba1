"""Figures of the quadruped-leg family, through :mod:`aquarom.plotting` (no pyplot, no ``matplotlib.use``).

Each function returns a :class:`matplotlib.figure.Figure` (or draws into a given ``ax``);
nothing is shown. :func:`save` writes one atomically. Importing this module does not
import matplotlib.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..plotting import save_figure, subplots
from ..results import SimResult
from .actuator import RPM, MotorParams, MotorTable
from .fivebar import LegGeometry, Workspace, home_pose, inverse_kinematics, leg_pose

__all__ = [
    "plot_mechanism",
    "plot_workspace",
    "plot_joint_trajectory",
    "plot_penetration",
    "plot_pwm_maps",
    "plot_tracking",
    "plot_envelope",
    "save",
]


def save(fig: Any, path: str | Path) -> Path:
    """Save a figure (format from the suffix) atomically (:func:`aquarom.plotting.save_figure`)."""
    return save_figure(fig, path)


def plot_mechanism(geom: LegGeometry, q: ArrayLike | None = None, *, ax: Any = None, title: str | None = None) -> Any:
    """The five-bar leg drawn at joint angles ``q``, labelled.

    Parameters
    ----------
    geom:
        The leg geometry.
    q:
        Crank angles (2,) [rad]; default: an illustrative pose, the foot 5 cm behind and 7 cm
        above the home stance point.
    ax:
        Axes to draw on (default: a new figure).
    title:
        The title (default: the leg's knee and assembly modes).
    """
    from matplotlib.patches import Circle

    if q is None:  # an illustrative pose above and behind the home stance point
        q = inverse_kinematics(geom, home_pose(geom) + np.array([-0.05, 0.07]))
    pose = leg_pose(geom, np.asarray(q, dtype=float))
    if ax is None:
        _, ax = subplots(figsize=(6, 6))
    A1, A2, B1, B2, E, P = (np.asarray(getattr(pose, k)) for k in ("A1", "A2", "B1", "B2", "E", "P"))
    Bk = B1 if geom.foot_link == 1 else B2
    ax.plot([A1[0], A2[0]], [A1[1], A2[1]], "k-", lw=1.5, label=f"base L_B = {geom.base_length * 1e3:g} mm")
    ax.plot([A1[0], B1[0]], [A1[1], B1[1]], "C0-", lw=3, label=f"cranks L1 = {geom.crank_length * 1e3:g} mm")
    ax.plot([A2[0], B2[0]], [A2[1], B2[1]], "C0-", lw=3)
    ax.plot([B1[0], E[0]], [B1[1], E[1]], "C1-", lw=3, label=f"couplers L2 = {geom.coupler_length * 1e3:g} mm")
    ax.plot([B2[0], E[0]], [B2[1], E[1]], "C1-", lw=3)
    if geom.foot_length > 0:
        ax.plot(
            [E[0], P[0]],
            [E[1], P[1]],
            "C2-",
            lw=3,
            label=f"foot extension L3 = {geom.foot_length * 1e3:g} mm (rigid with coupler {geom.foot_link})",
        )
        ax.plot([Bk[0], E[0]], [Bk[1], E[1]], "C2:", lw=1)
    ax.add_patch(Circle((float(P[0]), float(P[1])), geom.foot_radius, fill=False, color="C2"))
    for name, pt, off in (
        ("A1", A1, (-0.03, 0.015)),
        ("A2", A2, (0.01, 0.015)),
        ("B1", B1, (-0.04, 0.0)),
        ("B2", B2, (0.01, 0.0)),
        ("E", E, (0.012, 0.0)),
        ("P (foot)", P, (0.02, -0.01)),
        ("O", (0, 0), (0.005, 0.012)),
    ):
        ax.plot(*pt, "ko", ms=4)
        ax.annotate(name, (pt[0] + off[0], pt[1] + off[1]))
    for i, A in enumerate((A1, A2)):
        r = 0.045
        ang = np.linspace(0, float(np.asarray(q)[i]), 30)
        ax.plot(A[0] + r * np.cos(ang), A[1] + r * np.sin(ang), "C0-", lw=0.8)
        ax.annotate(
            f"q{i + 1} = {math.degrees(float(np.asarray(q)[i])):.1f} deg",
            (A[0] - 0.02 + 0.02 * i, A[1] + 0.05 * (1 if i else 1.3)),
            fontsize=8,
        )
    ax.annotate("", xy=(0.08, 0), xytext=(0, 0), arrowprops=dict(arrowstyle="->"))
    ax.annotate("", xy=(0, 0.08), xytext=(0, 0), arrowprops=dict(arrowstyle="->"))
    ax.annotate("x", (0.085, -0.01))
    ax.annotate("y", (-0.012, 0.085))
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or f"5R leg ({geom.knees!r} knees, {geom.assembly!r} assembly); q from +x, counter-clockwise")
    ax.legend(loc="center left", fontsize=7)
    ax.grid(alpha=0.3)
    return ax.figure


def plot_workspace(
    ws: Workspace, *, targets: Mapping[str, ArrayLike] | None = None, ax: Any = None, title: str | None = None
) -> Any:
    """Reachable foot positions, serial and parallel singular curves, optional marked targets.

    Parameters
    ----------
    ws:
        The sampled workspace.
    targets:
        ``{label: points (n, 2)}`` foot targets to mark [m], leg plane.
    ax:
        Axes to draw on (default: a new figure).
    title:
        The title.
    """
    if ax is None:
        _, ax = subplots(figsize=(6.5, 6))
    pts = ws.points
    ax.scatter(pts[:, 0], pts[:, 1], s=1.5, c="0.75", label="reachable foot positions", rasterized=True)
    if ws.serial_points.size:
        ax.scatter(ws.serial_points[:, 0], ws.serial_points[:, 1], s=4, c="C3", label="serial singularities (boundary)")
    if ws.parallel_points.size:
        ax.scatter(
            ws.parallel_points[:, 0],
            ws.parallel_points[:, 1],
            s=4,
            c="C0",
            label="parallel singularities (couplers aligned)",
        )
    A = ws.geom.joints
    ax.plot(A[:, 0], A[:, 1], "k-", lw=3)
    ax.plot(A[:, 0], A[:, 1], "ks")
    for i, (name, p) in enumerate((targets or {}).items()):
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        ax.plot(
            p[:, 0], p[:, 1], ["C2*", "C4x", "C1+", "C5o"][i % 4] + ("-" if p.shape[0] > 2 else ""), ms=8, label=name
        )
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or "foot workspace of the 5R leg")
    ax.legend(loc="upper right", fontsize=7, markerscale=1.5)
    ax.grid(alpha=0.3)
    return ax.figure


def plot_joint_trajectory(result: SimResult, *, title: str | None = None) -> Any:
    """Joint angles and speeds over time (the paper's Fig. 8)."""
    fig, axs = subplots(2, 2, figsize=(9, 5.5), sharex=True)
    t = result.t
    for i in (0, 1):
        axs[0, i].plot(t, np.degrees(result[f"q{i + 1}"]), "C0")
        axs[0, i].set_ylabel(f"q{i + 1} [deg]")
        axs[1, i].plot(t, result[f"omega{i + 1}"], "C1")
        axs[1, i].set_ylabel(f"omega{i + 1} [rad/s]")
        axs[1, i].set_xlabel("t [s]")
        for a in axs[:, i]:
            a.grid(alpha=0.3)
    fig.suptitle(title or "joint angles and speeds along the foot trajectory")
    return fig


def plot_penetration(result: SimResult, *, title: str | None = None) -> Any:
    """Velocity and penetration depth of the M.S.D.F. model (Table 1)."""
    fig, axs = subplots(2, 1, figsize=(7, 5), sharex=True)
    axs[0].plot(result.t, result["v"], "C0")
    axs[0].set_ylabel("penetration rate [m/s]")
    axs[1].plot(result.t, result["u"], "C1")
    axs[1].set_ylabel("depth u [m]")
    axs[1].set_xlabel("t [s]")
    for a in axs:
        a.grid(alpha=0.3)
    fig.suptitle(title or "M.S.D.F. penetration under the sinusoidal leg load")
    return fig


def plot_pwm_maps(
    maps: Mapping[str, Any],
    *,
    table: MotorTable | None = None,
    motor: MotorParams | None = None,
    title: str | None = None,
) -> Any:
    """rpm -> PWM of several maps over the ESC window, with the table points (Fig. 13)."""
    fig, axs = subplots(1, 2, figsize=(11, 4.5))
    for i, (name, m) in enumerate(maps.items()):
        lo, hi = m.speed_range()
        w = np.linspace(lo, hi, 1601)
        pw = m.pwm(w)
        inside = np.ones(w.size, dtype=bool)
        if getattr(m, "extrapolate", False):  # the continuation beyond the table, dashed
            tlo, thi = float(m.table.speed.min()), float(m.table.speed.max())
            inside = (w >= tlo) & (w <= thi)
            for a in axs:
                a.plot(w[w < tlo] / RPM, pw[w < tlo], f"C{i}--", lw=1)
                a.plot(w[w > thi] / RPM, pw[w > thi], f"C{i}--", lw=1, label=f"{name}, beyond the table")
        for a in axs:
            a.plot(w[inside] / RPM, pw[inside], f"C{i}-", label=name)
    axs[1].set_xlim(-1300, 1300)
    axs[1].set_ylim(1390, 1610)
    if table is not None:
        for a in axs:
            a.plot(table.rpm_signed, table.pwm_us, "ks", label="Table 4")
    if motor is not None:
        for a in axs:
            a.axhspan(
                motor.pwm_neutral_us - motor.dead_band_us,
                motor.pwm_neutral_us + motor.dead_band_us,
                color="C3",
                alpha=0.15,
                label="ESC dead band",
            )
    axs[0].set_title("over the ESC window")
    axs[1].set_title("near zero speed")
    for a in axs:
        a.set_xlabel("motor speed [rpm] (negative: reverse)")
        a.set_ylabel("PWM [us]")
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(title or "speed -> PWM maps: the paper's eq. 9 and the monotone table fit")
    return fig


def plot_tracking(results: Mapping[str, SimResult], *, title: str | None = None) -> Any:
    """Setpoint and measured joint angle, and the error (the paper's Figs. 17-18)."""
    fig, axs = subplots(2, 1, figsize=(8, 5.5), sharex=True)
    first = True
    for i, (name, r) in enumerate(results.items()):
        if first:
            axs[0].plot(r.t, np.degrees(r["q_ref"]), "k--", lw=1, label="setpoint")
            first = False
        axs[0].plot(r.t, np.degrees(r["q_meas"]), f"C{i}-", lw=1, label=name)
        axs[1].plot(r.t, np.degrees(r["error"]), f"C{i}-", lw=1, label=name)
    axs[0].set_ylabel("joint angle [deg]")
    axs[1].set_ylabel("error [deg]")
    axs[1].set_xlabel("t [s]")
    for a in axs:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(title or "PID position tracking through the ESC")
    return fig


def plot_envelope(
    torque: ArrayLike,
    speed: ArrayLike,
    output_torque: float,
    output_speed: float,
    *,
    labels: Sequence[str] = ("joint",),
    title: str | None = None,
) -> Any:
    """Torque-speed samples against the geared motor's rated rectangle.

    Parameters
    ----------
    torque:
        Joint torque samples [N m], one row per joint (absolute values are plotted).
    speed:
        Joint speed samples [rad/s], same shape.
    output_torque:
        The gearbox output's rated torque [N m].
    output_speed:
        The gearbox output's rated speed [rad/s].
    labels:
        One label per row.
    title:
        The title.
    """
    fig, ax = subplots(figsize=(6, 4.5))
    torque = np.atleast_2d(torque)
    speed = np.atleast_2d(speed)
    for i in range(torque.shape[0]):
        ax.plot(np.abs(speed[i]), np.abs(torque[i]), f"C{i}.", ms=3, label=labels[i] if i < len(labels) else None)
    ax.plot(
        [0, output_speed, output_speed], [output_torque, output_torque, 0], "k-", label="geared motor (rated point)"
    )
    ax.set_xlabel("|joint speed| [rad/s]")
    ax.set_ylabel("|joint torque| [N m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or "torque-speed requirement vs the gearbox output")
    return fig
