"""``aquarom quadruped simulate``: the multibody gait simulation (mounted by :mod:`aquarom.quadruped.cli`)."""

from __future__ import annotations

import contextlib
import dataclasses
import math
from pathlib import Path
from typing import Annotated, Any

import typer

from ...console import (
    PLOT_SUFFIXES,
    JsonFlag,
    SetOption,
    emit_json,
    err,
    output_option,
    print_table,
    progress,
    video_suffixes,
)
from ...errors import ParameterError
from ...plotting import save_figure
from ...results import Reason
from ..gait import TRAJECTORY_PRESETS
from .contact import resolve_soil
from .hydro import HydroParams
from .mjcf import build_mjcf
from .params import DragParams, RobotParams, ServoParams, StepOptions
from .render import check_video_path, write_video
from .setpoints import QuadrupedGait, stride_amplitude_for_speed
from .sim import simulate
from .terrain import Slope, Terrain, load_terrain

__all__ = ["simulate_cmd"]


def _video_suffixes() -> tuple[str, ...]:
    """What write_video can write here: .gif, and .mp4 when ffmpeg is installed (as check_video_path says)."""
    return tuple(s for s in video_suffixes() if s in (".gif", ".mp4"))


def simulate_cmd(
    soil: Annotated[
        str,
        typer.Option(
            "--soil", help="Soil preset: firm-mud (the paper's Table 2), soft-clay, silt, loose-sand, dense-sand."
        ),
    ] = "firm-mud",
    duration: Annotated[
        float, typer.Option("--duration", help="Walking time [s] (after the standing phase).", min=0.0)
    ] = 6.0,
    trajectory: Annotated[
        str, typer.Option("--trajectory", help="Foot-trajectory preset (walk_demo, table3_home, table3).")
    ] = "walk_demo",
    gait: Annotated[str, typer.Option("--gait", help="Leg phasing: walk, trot, pace, bound, pronk.")] = "walk",
    speed: Annotated[
        float | None,
        typer.Option(
            "--speed", help="Set the stride amplitude for this body speed [m/s] (no-slip kinematics, duty 0.5)."
        ),
    ] = None,
    dt: Annotated[
        float,
        typer.Option(
            "--dt",
            help=(
                "Time step [s] (accurate up to 2e-3; refused above the model's resolution limit, about 4.6e-3 "
                "for the paper's robot)."
            ),
        ),
    ] = 1e-3,
    contact: Annotated[
        str, typer.Option("--contact", help="Soil force integration: implicit or explicit.")
    ] = "implicit",
    drag: Annotated[bool, typer.Option("--drag/--no-drag", help="Fossen linear+quadratic drag on the trunk.")] = False,
    hydro: Annotated[
        str,
        typer.Option(
            "--hydro",
            help=(
                "Hydrodynamic loads on every body: off, all, or a comma list of buoyancy (at the centres of "
                "buoyancy), drag (Morison, every link, foot and the trunk), added-mass (in the bodies' inertia). "
                "Coefficients: --set hydro.cd_link=1.5 etc."
            ),
        ),
    ] = "off",
    slope_deg: Annotated[
        float | None,
        typer.Option("--slope-deg", help="Walk on a plane rising at this angle [deg] (0 to 60)."),
    ] = None,
    slope_direction_deg: Annotated[
        float,
        typer.Option(
            "--slope-direction-deg",
            help="Azimuth of the slope's uphill direction from the walking (x) axis [deg]; 0: uphill, 180: downhill.",
        ),
    ] = 0.0,
    terrain_file: Annotated[
        Path | None,
        typer.Option(
            "--terrain",
            help=(
                'Terrain JSON: {"surface": {"type": "slope", "angle_deg": 10} or {"type": "heightmap", '
                '"x": [...], "y": [...], "z": [[...]]}, "patches": [{"soil": "soft-clay", "x_min": 0.5}]}.'
            ),
        ),
    ] = None,
    kp: Annotated[float | None, typer.Option("--kp", help="Servo proportional gain [N m/rad].")] = None,
    kd: Annotated[float | None, typer.Option("--kd", help="Servo derivative gain [N m s/rad].")] = None,
    video: Annotated[
        Path | None,
        output_option("--video", help="Write the gait as a .gif (or .mp4 with ffmpeg).", suffixes=_video_suffixes),
    ] = None,
    envelope: Annotated[
        Path | None,
        output_option(
            "--envelope",
            help="Write the torque-speed requirements JSON (for `aquarom quadruped actuator size`).",
            suffixes=(".json",),
        ),
    ] = None,
    plot: Annotated[
        Path | None,
        output_option(
            "--plot", help="Write the torque-speed envelope figure (.png, .pdf, .svg).", suffixes=PLOT_SUFFIXES
        ),
    ] = None,
    out: Annotated[
        Path | None,
        output_option("--out", help="Write the time series (.csv or .parquet).", suffixes=(".csv", ".parquet")),
    ] = None,
    save_xml: Annotated[
        Path | None, output_option("--save-xml", help="Write the generated MJCF model (.xml).", suffixes=(".xml",))
    ] = None,
    set_: SetOption = None,
    json_out: JsonFlag = False,
) -> None:
    """Simulate the quadruped walking on the seabed; report speed, joint speeds and torques."""
    # -- validate everything before computing
    soil_p = resolve_soil(soil)
    traj = TRAJECTORY_PRESETS[trajectory]
    qgait = QuadrupedGait(traj, gait, trajectory)
    if speed is not None:
        if not (speed >= 0 and math.isfinite(speed)):
            raise ParameterError(f"--speed = {speed!r} m/s must be a finite number >= 0")
        amp = stride_amplitude_for_speed(speed, traj.frequency, 0.5)
        qgait = qgait.with_amplitude(amp_x=-amp if traj.x.amplitude <= 0 else amp)
    if not (duration > 0 and math.isfinite(duration)):
        raise ParameterError(f"--duration = {duration!r} s must be > 0")
    needed = 2 * qgait.period  # the amplitude ramp (one period), then one whole cycle for the envelope
    if duration < needed:
        raise ParameterError(
            Reason.TOO_SHORT.describe(
                f"--duration = {duration:g} s is too short: the speed and the torque-speed envelope need the ramp and "
                f"one whole gait cycle, duration >= 2 T = {needed:.4g} s"
            )
        )
    terrain = _terrain(slope_deg, slope_direction_deg, terrain_file)
    terrain.check_soil(soil_p)
    terms = HydroParams.parse(hydro).terms  # validated before anything runs
    robot = RobotParams().with_assignments(set_ or [])
    if hydro.strip().lower() != "off" or not robot.hydro.enabled:  # --set hydro.drag=true alone also works
        robot = dataclasses.replace(robot, hydro=robot.hydro.only(*terms))
    if drag and robot.hydro.drag:
        raise ParameterError(
            "--drag (Fossen drag on the trunk) and --hydro drag (Morison drag on every body, the trunk included) "
            "together would count the trunk's drag twice: choose one"
        )
    servo = ServoParams(**{k: v for k, v in (("kp", kp), ("kd", kd)) if v is not None})
    options = StepOptions(dt=dt, contact=contact, log_dt=max(0.01, dt))
    if video is not None:
        check_video_path(video)
    for p, exts in ((out, (".csv", ".parquet")), (plot, (".png", ".pdf", ".svg")), (envelope, (".json",))):
        if p is not None and p.suffix.lower() not in exts:
            raise ParameterError(f"{p}: the extension must be one of {', '.join(exts)}")

    # the bar opens when the loop starts: an argument refused inside simulate() prints only its error line
    with contextlib.ExitStack() as bar:
        state: dict[str, Any] = {"advance": None, "last": 0}

        def prog(frac: float) -> None:
            if state["advance"] is None:  # the loop has started: say how to stop it without losing the run
                err.print("walking (Ctrl-C stops and keeps what was computed)", highlight=False)
                state["advance"] = bar.enter_context(progress("simulate", total=100, enabled=not json_out))
            n = int(frac * 100)
            state["advance"](n - state["last"])
            state["last"] = n

        res = simulate(
            robot,
            qgait,
            soil=soil_p,
            duration=duration,
            solver=options,
            servo=servo,
            drag=DragParams(enabled=drag),
            progress=prog,
            terrain=None if terrain.is_flat else terrain,
        )
    if res.reason is Reason.INTERRUPTED:  # Ctrl-C: the samples so far go where the full run would have
        t_end = float(res.t[-1]) if len(res.t) else 0.0
        where = "no --out given, nothing written"
        if out is not None and len(res.t):
            _write_timeseries(res, out)
            where = f"partial result written to {out}"
        err.print(f"interrupted at t = {t_end:.4g} s; {where}", highlight=False, soft_wrap=True)
        raise typer.Exit(130)
    res.raise_for_status()  # a failed run is one clear error line (IntegrationError), never numbers
    summary = res.summary()
    env = res.envelope()
    payload: dict[str, Any] = {
        "soil": soil_p.name,
        "trajectory": trajectory,
        "gait": gait,
        "stride_amplitude_m": abs(qgait.trajectory.x.amplitude),
        "hydro": robot.hydro.label,
        "terrain": terrain.to_dict(),
        "summary": summary,
        "design": env.design(),
        "joints": env.joints,
        "actuator_size_command": env.actuator_size_command(),
        "step": {
            "dt_s": dt,
            "contact": contact,
            "allowed_dt_s": res.info["step_limits"]["allowed_dt"],
            "binding_limit": res.info["step_limits"]["binding"],
            "limits_s": res.info["step_limits"]["limits_s"],
        },
        "files": {},
    }
    if envelope is not None:
        env.to_json(envelope)
        payload["files"]["envelope"] = str(envelope)
    if plot is not None:
        save_figure(env.figure(), plot, dpi=110)
        payload["files"]["plot"] = str(plot)
    if out is not None:
        _write_timeseries(res, out)
        payload["files"]["timeseries"] = str(out)
    if save_xml is not None:
        xml_kw: dict[str, Any] = {} if terrain.is_flat else {"terrain": terrain}
        save_xml.write_text(build_mjcf(robot, servo, options, res.info["stance_point"], **xml_kw))
        payload["files"]["mjcf"] = str(save_xml)
    if video is not None:
        payload["files"]["video"] = write_video(res, video)
    if json_out:
        emit_json(payload)
        return
    s = summary
    print_table(
        f"quadruped on {soil_p.name}, {trajectory} ({gait}), {duration:g} s",
        ["quantity", "value", "unit"],
        [
            ["walking speed", s.get("walking_speed_m_s", float("nan")), "m/s"],
            ["peak joint speed", s.get("peak_joint_speed_rad_s", float("nan")), "rad/s"],
            ["peak joint torque", s.get("peak_joint_torque_n_m", float("nan")), "N m"],
            ["max penetration", s["max_penetration_m"], "m"],
            ["soil plane depth R/2", s["plane_depth_m"], "m"],
            ["max loop-closure error", s["max_closure_error_m"], "m"],
            ["underwater weight", s["underwater_weight_n"], "N"],
            ["real-time factor", s["real_time_factor"], "-"],
        ],
    )
    for k, v in payload["files"].items():
        err.print(f"wrote {k}: {v if isinstance(v, str) else v['path']}")


def _terrain(slope_deg: float | None, direction_deg: float, path: Path | None) -> Terrain:
    """The floor of ``--slope-deg`` / ``--slope-direction-deg`` or ``--terrain FILE`` (validated; flat by default)."""
    if slope_deg is not None and path is not None:
        raise ParameterError("--slope-deg and --terrain both give the floor: choose one")
    if path is not None:
        return load_terrain(path)
    if slope_deg is None:
        return Terrain()
    for name, v in (("--slope-deg", slope_deg), ("--slope-direction-deg", direction_deg)):
        if not math.isfinite(v):
            raise ParameterError(f"{name} = {v!r} is not valid: must be a finite number")
    if not 0.0 <= slope_deg <= 60.0:
        raise ParameterError(f"--slope-deg = {slope_deg:g} is not valid: must be in [0, 60] deg")
    return Terrain(Slope(math.radians(slope_deg), math.radians(direction_deg)))


def _write_timeseries(res: Any, out: Path) -> None:
    """The run's time series to ``out`` (.csv or .parquet, the extension checked before the run)."""
    df = res.to_pandas()
    if out.suffix.lower() == ".csv":
        df.to_csv(out)
    else:
        df.attrs = {}
        df.to_parquet(out)
