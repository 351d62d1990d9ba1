"""``aquarom quadruped ...``: the multibody gait simulation."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from ...console import JsonFlag, SetOption, emit_json, err, print_table, progress
from ...errors import ParameterError

app = typer.Typer(no_args_is_help=True, help="Seabed quadruped: MuJoCo multibody gait with closed five-bar legs and the soil law.")


@app.command("simulate")
def simulate_cmd(
    soil: Annotated[str, typer.Option("--soil", help="Soil preset: firm-mud (the paper's Table 2), soft-clay, silt, loose-sand, dense-sand.")] = "firm-mud",
    duration: Annotated[float, typer.Option("--duration", help="Walking time [s] (after the standing phase).", min=0.0)] = 6.0,
    trajectory: Annotated[str, typer.Option("--trajectory", help="Foot-trajectory preset (walk_demo, table3_home, table3).")] = "walk_demo",
    gait: Annotated[str, typer.Option("--gait", help="Leg phasing: walk, trot, pace, bound, pronk.")] = "walk",
    speed: Annotated[
        float | None,
        typer.Option("--speed", help="Set the stride amplitude for this body speed [m/s] (no-slip kinematics, duty 0.5)."),
    ] = None,
    dt: Annotated[float, typer.Option("--dt", help="Time step [s].")] = 1e-3,
    contact: Annotated[str, typer.Option("--contact", help="Soil force integration: implicit or explicit.")] = "implicit",
    drag: Annotated[bool, typer.Option("--drag/--no-drag", help="Fossen linear+quadratic drag on the trunk.")] = False,
    kp: Annotated[float | None, typer.Option("--kp", help="Servo proportional gain [N m/rad].")] = None,
    kd: Annotated[float | None, typer.Option("--kd", help="Servo derivative gain [N m s/rad].")] = None,
    video: Annotated[Path | None, typer.Option("--video", help="Write the gait as a .gif (or .mp4 with ffmpeg).", metavar="FILE")] = None,
    envelope: Annotated[
        Path | None, typer.Option("--envelope", help="Write the torque-speed requirements JSON (for `aquarom actuator size`).", metavar="FILE")
    ] = None,
    plot: Annotated[Path | None, typer.Option("--plot", help="Write the torque-speed envelope figure.", metavar="FILE")] = None,
    out: Annotated[Path | None, typer.Option("--out", help="Write the time series (.csv or .parquet).", metavar="FILE")] = None,
    save_xml: Annotated[Path | None, typer.Option("--save-xml", help="Write the generated MJCF model.", metavar="FILE")] = None,
    set_: SetOption = None,
    json_out: JsonFlag = False,
) -> None:
    """Simulate the quadruped walking on the seabed; report speed, joint speeds and torques."""
    from ..gait import TRAJECTORY_PRESETS
    from .contact import resolve_soil
    from .params import DragParams, RobotParams, ServoParams, SimOptions
    from .render import check_video_path
    from .setpoints import QuadrupedGait, stride_amplitude_for_speed
    from .sim import simulate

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
    robot = RobotParams().with_assignments(set_ or [])
    servo = ServoParams(**{k: v for k, v in (("kp", kp), ("kd", kd)) if v is not None})
    options = SimOptions(dt=dt, contact=contact, log_dt=max(0.01, dt))
    if video is not None:
        check_video_path(video)
    for p, exts in ((out, (".csv", ".parquet")), (plot, (".png", ".pdf", ".svg")), (envelope, (".json",))):
        if p is not None and p.suffix.lower() not in exts:
            raise ParameterError(f"{p}: the extension must be one of {', '.join(exts)}")

    with progress("simulate", total=100, enabled=not json_out) as advance:
        last = [0]

        def prog(frac: float) -> None:
            n = int(frac * 100)
            advance(n - last[0])
            last[0] = n

        res = simulate(qgait, soil_p, duration=duration, robot=robot, servo=servo, drag=DragParams(enabled=drag), options=options, progress=prog)
    res.raise_for_status()  # a failed run is one clear error line (IntegrationError), never numbers
    summary = res.summary()
    env = res.envelope()
    payload: dict = {
        "soil": soil_p.name,
        "trajectory": trajectory,
        "gait": gait,
        "stride_amplitude_m": abs(qgait.trajectory.x.amplitude),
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
        import matplotlib.pyplot as plt

        fig = env.figure()
        fig.savefig(plot, dpi=110)
        plt.close(fig)
        payload["files"]["plot"] = str(plot)
    if out is not None:
        df = res.to_pandas()
        if out.suffix.lower() == ".csv":
            df.to_csv(out)
        else:
            df.attrs = {}
            df.to_parquet(out)
        payload["files"]["timeseries"] = str(out)
    if save_xml is not None:
        from .mjcf import build_mjcf

        save_xml.write_text(build_mjcf(robot, servo, options, res.info["stance_point"]))
        payload["files"]["mjcf"] = str(save_xml)
    if video is not None:
        info = __import__("aquarom.quadruped.multibody.render", fromlist=["write_video"]).write_video(res, video)
        payload["files"]["video"] = info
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
            ["peak joint torque", s.get("peak_joint_torque_N_m", float("nan")), "N m"],
            ["max penetration", s["max_penetration_m"], "m"],
            ["soil plane depth R/2", s["plane_depth_m"], "m"],
            ["max loop-closure error", s["max_closure_error_m"], "m"],
            ["underwater weight", s["underwater_weight_N"], "N"],
            ["real-time factor", s["real_time_factor"], "-"],
        ],
    )
    for k, v in payload["files"].items():
        err.print(f"wrote {k}: {v if isinstance(v, str) else v['path']}")
