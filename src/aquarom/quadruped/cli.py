"""``aquarom quadruped leg|seabed|actuator|joint|simulate ...``: the seabed-quadruped family's commands.

:data:`app` is the family's one CLI group; ``simulate`` is the multibody gait
(:mod:`aquarom.quadruped.multibody.cli`). The old top-level groups ``aquarom leg``,
``seabed``, ``actuator`` and ``joint`` remain as deprecated aliases for one release.

Lengths in m and forces in N at the CLI as inside; angles in degrees (options
ending ``-deg``) and speeds in rpm (``-rpm``) at the edge only. Every command
has ``--json`` (keys with unit suffixes: ``_n_m`` for N m, ``_rad_s``, ``_rpm``);
figures with ``--plot FILE``. Preset names are kebab-case (``firm-mud``,
``walk-demo``); the snake_case spelling is accepted too.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from ..console import JsonFlag, PlotOption, SetOption, emit_json, err, print_table
from ..errors import ParameterError, PhysicalLimitWarning
from .actuator import (
    MOTOR_PRESETS,
    RPM,
    JointRequirement,
    bluerobotics_table4,
    catalogue_fit,
    check_planetary,
    load_requirements,
    motor_requirement,
    planetary_for_ratio,
    requirement_of,
    size_gearbox,
)
from .fivebar import (
    LEG_PRESETS,
    home_pose,
    inverse_kinematics,
    jacobian,
    joint_torques,
    leg_pose,
    reachable,
    singularity,
    to_paper_angles,
    workspace,
)
from .gait import TRAJECTORY_PRESETS, implied_speed, joint_trajectory, leg_phase_offsets, stride_length
from .joint import PAPER_DRIVE, PID_PRESETS, TABLE6_SETPOINTS, simulate_joint, tracking_mse, tune_pid
from .penetration import PenetrationParams, SinusoidalLoad, simulate_penetration, table1_metrics
from .plotting import (
    plot_joint_trajectory,
    plot_penetration,
    plot_pwm_maps,
    plot_tracking,
    plot_workspace,
    save,
)
from .pwm import PAPER_PWM_MAP, table_pwm_map
from .soil import SOIL_PRESETS, check_bearing, friction_coefficient, friction_force_1d, normal_force, static_penetration

__all__ = ["app", "leg_app", "seabed_app", "actuator_app", "joint_app", "SUBGROUPS"]

leg_app = typer.Typer(
    no_args_is_help=True, help="5R five-bar leg: inverse/forward kinematics, workspace, foot trajectories."
)
seabed_app = typer.Typer(no_args_is_help=True, help="Seabed soil: sphere-plane contact force and foot penetration.")
actuator_app = typer.Typer(no_args_is_help=True, help="Joint actuators: gearbox sizing and the PWM speed map.")
joint_app = typer.Typer(no_args_is_help=True, help="PID joint position control through a speed-controlled motor.")

#: The family's sub-groups: name -> (Typer app, help in the family group).
SUBGROUPS: dict[str, tuple[typer.Typer, str]] = {
    "leg": (leg_app, "5R five-bar leg kinematics, workspace, foot trajectories."),
    "seabed": (seabed_app, "Soil contact forces and foot penetration."),
    "actuator": (actuator_app, "Joint gearbox sizing and PWM speed maps."),
    "joint": (joint_app, "PID joint position control through the ESC."),
}

#: ``aquarom quadruped``: the whole family in one group.
app = typer.Typer(
    no_args_is_help=True,
    help="Seabed quadruped with 5R legs (paper 3): legs, soil, actuators, joint control, multibody gait.",
)
for _name, (_sub, _help) in SUBGROUPS.items():
    app.add_typer(_sub, name=_name, help=_help)

LegPreset = Annotated[str, typer.Option("--preset", help="Leg geometry preset (paper, symmetric).")]
DEG = math.pi / 180.0


def _geom(preset: str, sets: list[str] | None) -> Any:
    return LEG_PRESETS[preset].with_assignments(sets or [])


def _save(fig: Any, path: str) -> None:
    save(fig, path)
    err.print(f"wrote {path}")


# -----------------------------------------------------------------------------
# leg
# -----------------------------------------------------------------------------
def _pose_json(geom: Any, q: Any) -> dict[str, Any]:
    pose = leg_pose(geom, q)
    s = singularity(geom, q)
    return {
        "q_rad": np.asarray(q).tolist(),
        "q_deg": np.degrees(q).tolist(),
        "paper_Q_deg": np.degrees(to_paper_angles(q)).tolist(),
        "pose_m": {k: v for k, v in pose.to_dict().items() if k != "q"},
        "jacobian_m_per_rad": jacobian(geom, q).tolist(),
        "singularity": {
            "serial_1": float(s.serial_1),
            "serial_2": float(s.serial_2),
            "parallel": float(s.parallel),
            "foot": float(s.foot),
            "kind": str(s.kind),
        },
    }


@leg_app.command("ik")
def leg_ik(
    x: Annotated[float, typer.Option("--x", help="Foot x in the leg frame [m].")],
    y: Annotated[float, typer.Option("--y", help="Foot y in the leg frame [m] (negative: below the base).")],
    fx: Annotated[float, typer.Option("--fx", help="Foot force x [N] for joint torques (tau = J^T F).")] = 0.0,
    fy: Annotated[float, typer.Option("--fy", help="Foot force y [N] (a foot pressing W down applies -W).")] = 0.0,
    preset: LegPreset = "paper",
    sets: SetOption = None,
    json_out: JsonFlag = False,
) -> None:
    """Joint angles that put the foot at (x, y); an unreachable or singular target is an error."""
    g = _geom(preset, sets)
    q = inverse_kinematics(g, np.array([x, y]))
    out = {
        "target_m": [x, y],
        **_pose_json(g, q),
        "force_n": [fx, fy],
        "torque_n_m": joint_torques(g, q, [fx, fy]).tolist(),
        "geometry": g.to_dict(),
    }
    if json_out:
        emit_json(out)
    else:
        print_table(
            "inverse kinematics",
            ["quantity", "joint 1", "joint 2"],
            [["q [deg]", *out["q_deg"]], ["paper Q [deg]", *out["paper_Q_deg"]], ["torque [N m]", *out["torque_n_m"]]],
        )


@leg_app.command("fk")
def leg_fk(
    q1_deg: Annotated[float, typer.Option("--q1-deg", help="Crank 1 angle from +x, counter-clockwise [deg].")],
    q2_deg: Annotated[float, typer.Option("--q2-deg", help="Crank 2 angle from +x, counter-clockwise [deg].")],
    preset: LegPreset = "paper",
    sets: SetOption = None,
    json_out: JsonFlag = False,
) -> None:
    """Foot position (and every joint) at the given crank angles."""
    g = _geom(preset, sets)
    q = np.array([q1_deg, q2_deg]) * DEG
    try:
        out = _pose_json(g, q)
    except ParameterError as exc:  # say it in the user's degrees, not the library's radians tuple
        msg = str(exc)
        why = msg.split("cannot be assembled: ", 1)[1] if "cannot be assembled: " in msg else msg
        raise ParameterError(
            f"--q1-deg {q1_deg:g}, --q2-deg {q2_deg:g}: the leg cannot be assembled at these crank angles: {why}"
        ) from None
    out["foot_m"] = out["pose_m"]["P"]
    if json_out:
        emit_json(out)
    else:
        print_table("forward kinematics", ["point", "x [m]", "y [m]"], [[k, *v] for k, v in out["pose_m"].items()])


@leg_app.command("workspace")
def leg_workspace(
    n: Annotated[int, typer.Option("--n", help="Grid size per joint angle.", min=11)] = 241,
    preset: LegPreset = "paper",
    sets: SetOption = None,
    plot: PlotOption = None,
    json_out: JsonFlag = False,
) -> None:
    """Sample the reachable workspace and its singular curves."""
    g = _geom(preset, sets)
    ws = workspace(g, n)
    home = home_pose(g)
    origin_ok = bool(reachable(g, np.array([-6.8e-4, -1.2e-3])))
    out = {
        "geometry": g.to_dict(),
        **ws.to_dict(),
        "area_m2": ws.area(),
        "home_m": home.tolist(),
        "serial_points": int(ws.serial_points.shape[0]),
        "parallel_points": int(ws.parallel_points.shape[0]),
        "table3_bias_about_O_reachable": origin_ok,
    }
    if plot:
        _save(plot_workspace(ws, targets={"home": home, "Table 3 bias about O": [-6.8e-4, -1.2e-3]}), plot)
    if json_out:
        emit_json(out)
    else:
        b = out["bounds"]
        print_table(
            "workspace",
            ["quantity", "value"],
            [
                ["x range [m]", f"{b['x_min']:.4f} .. {b['x_max']:.4f}"],
                ["y range [m]", f"{b['y_min']:.4f} .. {b['y_max']:.4f}"],
                ["area [m^2]", out["area_m2"]],
                ["home [m]", str(np.round(home, 4).tolist())],
                ["Table 3 about O reachable", origin_ok],
            ],
        )


@leg_app.command("trajectory")
def leg_trajectory(
    trajectory: Annotated[
        str, typer.Option("--trajectory", help="Foot trajectory preset (table3, table3-home, walk-demo).")
    ] = "table3-home",
    cycles: Annotated[float, typer.Option("--cycles", help="Number of cycles.", min=0.01)] = 1.0,
    gait: Annotated[
        str, typer.Option("--gait", help="Gait for the leg phase offsets (walk, trot, pace, bound, pronk).")
    ] = "walk",
    preset: LegPreset = "paper",
    sets: SetOption = None,
    traj_sets: Annotated[
        list[str] | None,
        typer.Option("--traj-set", help="Override a trajectory parameter (x.amplitude=0.03).", metavar="KEY=VALUE"),
    ] = None,
    plot: PlotOption = None,
    json_out: JsonFlag = False,
) -> None:
    """Joint angles and speeds along a Table 3-style foot trajectory (Fig. 8)."""
    g = _geom(preset, sets)
    tr = TRAJECTORY_PRESETS[trajectory].with_assignments(traj_sets or [])
    r = joint_trajectory(g, tr, tr.times(cycles))
    q = r.states
    out = {
        "trajectory": tr.to_dict(),
        "samples": int(r.t.size),
        "q_deg_min": np.degrees(q.min(axis=0)).tolist(),
        "q_deg_max": np.degrees(q.max(axis=0)).tolist(),
        "q_amplitude_deg": (0.5 * np.degrees(np.ptp(q, axis=0))).tolist(),
        "omega_peak_rad_s": [float(np.max(np.abs(r["omega1"]))), float(np.max(np.abs(r["omega2"])))],
        "omega_peak_rpm": [
            float(np.max(np.abs(r["omega1"]))) * 60 / (2 * math.pi),
            float(np.max(np.abs(r["omega2"]))) * 60 / (2 * math.pi),
        ],
        "stride_m": stride_length(tr),
        "implied_speed_m_s": implied_speed(tr),
        "gait": gait,
        "phase_offsets": leg_phase_offsets(gait),
    }
    if plot:
        _save(plot_joint_trajectory(r, title=f"joint trajectory: {trajectory}"), plot)
    if json_out:
        emit_json(out)
    else:
        print_table(
            f"trajectory {trajectory}",
            ["quantity", "joint 1", "joint 2"],
            [["q amplitude [deg]", *out["q_amplitude_deg"]], ["peak speed [rad/s]", *out["omega_peak_rad_s"]]],
        )
        err.print(f"stride {out['stride_m']:.4g} m, implied speed {out['implied_speed_m_s']:.4g} m/s")


# -----------------------------------------------------------------------------
# seabed
# -----------------------------------------------------------------------------
SoilOption = Annotated[
    str, typer.Option("--soil", help="Soil preset (firm-mud, soft-clay, silt, loose-sand, dense-sand).")
]


@seabed_app.command("contact")
def seabed_contact(
    penetration: Annotated[float, typer.Option("--penetration", help="Penetration of the foot sphere [m].")] = 1e-3,
    rate: Annotated[float, typer.Option("--rate", help="Penetration rate [m/s] (> 0 pressing in).")] = 0.0,
    slip: Annotated[float, typer.Option("--slip", help="Tangential slip speed [m/s].")] = 0.0,
    load: Annotated[
        float | None, typer.Option("--load", help="Foot load [N] to check against the bearing limit.")
    ] = None,
    soil: SoilOption = "firm-mud",
    sets: SetOption = None,
    json_out: JsonFlag = False,
) -> None:
    """Normal and friction force of the sphere-plane contact, static penetration and bearing limit."""
    s = SOIL_PRESETS[soil].with_assignments(sets or [])
    fn = float(normal_force(penetration, rate, s))
    out = {
        "soil": s.to_dict(),
        "source": SOIL_PRESETS.info(soil).source,
        "normal_force_n": fn,
        "friction_coefficient": float(friction_coefficient(slip, s)),
        "friction_force_n": float(friction_force_1d(slip, fn, s)),
        "bearing_limit_n": s.bearing_limit(),
    }
    if load is not None:
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always", PhysicalLimitWarning)
            out["load_over_limit"] = check_bearing(load, s)
        out["static_penetration_m"] = static_penetration(load, s)
        out["warnings"] = [str(x.message) for x in w]
        for x in w:
            err.print(f"[yellow]warning:[/] {x.message}")
    if json_out:
        emit_json(out)
    else:
        print_table(
            f"contact on {soil}",
            ["quantity", "value"],
            [[k, v] for k, v in out.items() if not isinstance(v, (dict, list))],
        )


@seabed_app.command("penetration")
def seabed_penetration(
    soil: SoilOption = "firm-mud",
    duration: Annotated[
        float, typer.Option("--duration", "--t-end", help="Duration [s] (--t-end: the old name).", min=0.0)
    ] = 3.0,
    dt: Annotated[float, typer.Option("--dt", help="Output step [s].", min=0.0)] = 1e-3,
    bias: Annotated[float, typer.Option("--bias", help="Steady leg load W [N].")] = 47.175,
    amplitude: Annotated[float, typer.Option("--amplitude", help="Disturbance amplitude F_e [N].")] = 1.0,
    frequency: Annotated[float, typer.Option("--frequency", help="Disturbance frequency [rad/s].")] = 4.0,
    friction: Annotated[
        str, typer.Option("--friction", help="Friction term: applied (Fig. 4), coulomb, none.")
    ] = "applied",
    solver: Annotated[str, typer.Option("--solver", help="expm (exact, linear), radau, bdf, lsoda.")] = "expm",
    sets: SetOption = None,
    plot: PlotOption = None,
    json_out: JsonFlag = False,
) -> None:
    """The M.S.D.F. penetration model (eq. 8) under a sinusoidal leg load: Table 1's quantities."""
    if friction not in ("applied", "coulomb", "none"):
        raise ParameterError(f"--friction {friction!r} is not valid: must be applied, coulomb or none")
    if solver.lower() not in ("expm", "radau", "bdf", "lsoda"):
        raise ParameterError(f"--solver {solver!r} is not valid: must be expm, radau, bdf or lsoda")
    p = PenetrationParams.from_soil(SOIL_PRESETS[soil], friction=friction).with_assignments(sets or [])
    load = SinusoidalLoad(bias=bias, amplitude=amplitude, frequency=frequency)
    if friction == "coulomb" and solver == "expm":
        solver = "radau"
    r = simulate_penetration(p, load, duration=duration, dt=dt, solver=solver).raise_for_status()
    m = table1_metrics(r)
    out = {
        "params": p.to_dict(),
        "load": load.to_dict(),
        "solver": solver,
        **m.to_dict(),
        "final_depth_m": float(r["u"][-1]),
    }
    if plot:
        _save(plot_penetration(r, title=f"penetration into {soil}"), plot)
    if json_out:
        emit_json(out)
    else:
        print_table("penetration (Table 1)", ["quantity", "value"], [[k, v] for k, v in m.to_dict().items()])


# -----------------------------------------------------------------------------
# actuator
# -----------------------------------------------------------------------------
@actuator_app.command("size")
def actuator_size(
    torque: Annotated[
        float | None, typer.Option("--torque", help="Required joint torque [N m] (default: the paper's T_Q2 = 16.02).")
    ] = None,
    speed_rpm: Annotated[
        float | None, typer.Option("--speed-rpm", help="Required joint speed [rpm] (default: the paper's 4.32).")
    ] = None,
    requirements: Annotated[
        Path | None,
        typer.Option(
            "--requirements",
            help="Requirements JSON from `aquarom quadruped simulate --envelope` or the best point of `aquarom "
            "quadruped sweep|optimize --requirements` (instead of --torque/--speed-rpm).",
            metavar="FILE",
        ),
    ] = None,
    basis: Annotated[
        str, typer.Option("--basis", help="Size on the peak or the RMS torque (rms needs --requirements).")
    ] = "peak",
    stage_ratio: Annotated[float, typer.Option("--stage-ratio", help="Reduction of one stage.")] = 6.0,
    efficiency: Annotated[float, typer.Option("--efficiency", help="Efficiency of one stage (paper: 1).")] = 1.0,
    max_stages: Annotated[int, typer.Option("--max-stages", help="Most stages to consider.", min=1)] = 6,
    motor: Annotated[str, typer.Option("--motor", help="Motor preset.")] = "bluerobotics-table4",
    json_out: JsonFlag = False,
) -> None:
    """Gear stages and ratio for a joint's torque and speed, with margins (section 4.3)."""
    m = MOTOR_PRESETS[motor]
    if requirements is not None:
        if torque is not None or speed_rpm is not None:
            raise ParameterError("give either --requirements FILE or --torque/--speed-rpm, not both")
        design = load_requirements(requirements)[
            "design"
        ]  # the file's block, canonical keys added (read once: one warning)
        req = requirement_of(design)
    else:
        if basis == "rms":
            raise ParameterError(
                "--basis rms needs the torque over a whole gait cycle: give --requirements FILE "
                "(written by 'aquarom quadruped simulate --envelope FILE')"
            )
        torque = 16.02 if torque is None else torque
        speed_rpm = 4.32 if speed_rpm is None else speed_rpm
        if speed_rpm < 0 or torque < 0:
            raise ParameterError(f"--torque = {torque:g} N m and --speed-rpm = {speed_rpm:g} rpm must be >= 0")
        req = JointRequirement(torque, speed_rpm * RPM)
        design = {"torque_n_m": torque, "speed_rad_s": speed_rpm * RPM, "speed_rpm": speed_rpm}
    s = size_gearbox(
        req, m, stage_ratio=stage_ratio, efficiency_per_stage=efficiency, max_stages=max_stages, basis=basis
    )
    at_motor = motor_requirement(req, s.gearbox)
    catalogue = catalogue_fit(
        req, stage_ratio=stage_ratio, efficiency_per_stage=efficiency, max_stages=max_stages, basis=basis
    )
    out = {
        "motor": m.to_dict(),
        "design": design,
        "requirements": str(requirements) if requirements else None,
        **s.to_dict(),
        "at_motor": at_motor,
        "catalogue": catalogue,
        "table5_stage_check": check_planetary(),
        "tooth_counts_for_stage_ratio": planetary_for_ratio(stage_ratio)[:3] if stage_ratio > 2 else [],
    }
    if json_out:
        emit_json(out)
    else:
        print_table(
            "gearbox sizing",
            ["stages", "ratio", "speed [rpm]", "torque [N m]", "meets"],
            [[c["stages"], c["ratio"], c["speed_rpm"], c["torque_n_m"], c["ok"]] for c in out["candidates"]],
        )
        err.print(f"chosen: {s.gearbox.stages} x {stage_ratio:g} = {s.gearbox.ratio:g}, feasible: {s.feasible}")
        print_table(
            f"required at the motor through {s.gearbox.stages} x {stage_ratio:g} = {s.gearbox.ratio:g}",
            ["quantity", "value"],
            [
                ["peak torque [N m]", at_motor["peak_torque_n_m"]],
                ["RMS torque [N m]", at_motor["rms_torque_n_m"]],
                ["peak speed [rpm]", at_motor["peak_speed_rpm"]],
                ["rated power needed [W]", at_motor["rated_power_w"]],
            ],
        )
        print_table(
            "catalogue motors",
            ["motor", "rated power [W]", "rated speed [rpm]", "meets", "stages", "power ratio"],
            [
                [c["motor"], c["rated_power_w"], c["rated_speed_rpm"], c["feasible"], c["stages"], c["power_ratio"]]
                for c in catalogue
            ],
        )


@actuator_app.command("pwm")
def actuator_pwm(
    rpm: Annotated[float | None, typer.Option("--rpm", help="Motor speed [rpm] (negative: reverse) -> PWM.")] = None,
    pwm_us: Annotated[float | None, typer.Option("--pwm-us", help="PWM pulse [us] -> motor speed.")] = None,
    map_name: Annotated[str, typer.Option("--map", help="paper (eq. 9) or table (monotone fit of Table 4).")] = "table",
    extrapolate: Annotated[
        bool, typer.Option("--extrapolate", help="Let the table map continue linearly to the ESC limits.")
    ] = False,
    plot: PlotOption = None,
    json_out: JsonFlag = False,
) -> None:
    """Convert between motor speed and ESC pulse width with the paper's or the fitted map."""
    maps = {"paper": PAPER_PWM_MAP, "table": table_pwm_map(extrapolate=extrapolate)}
    if map_name not in maps:
        raise ParameterError(f"--map = {map_name!r} must be one of {', '.join(maps)}")
    m = maps[map_name]
    out: dict[str, Any] = {"map": m.describe()}
    if rpm is not None:
        out["rpm"] = rpm
        out["pwm_us"] = float(m.pwm(rpm * RPM))
    if pwm_us is not None:
        out["pwm_us_in"] = pwm_us
        out["speed_rpm"] = float(m.speed(pwm_us)) / RPM
    tab = bluerobotics_table4()
    out["table4_residual_us"] = (np.asarray(maps["paper"].pwm(tab.speed)) - tab.pwm_us).tolist()
    if plot:
        _save(
            plot_pwm_maps(
                {"eq. 9 (paper)": maps["paper"], "table fit": table_pwm_map(extrapolate=True)},
                table=tab,
                motor=maps["table"].motor,
            ),
            plot,
        )
    if json_out:
        emit_json(out)
    else:
        print_table(
            "PWM map", ["quantity", "value"], [[k, v] for k, v in out.items() if not isinstance(v, (dict, list))]
        )


# -----------------------------------------------------------------------------
# joint
# -----------------------------------------------------------------------------
@joint_app.command("track")
def joint_track(
    joint: Annotated[str, typer.Option("--joint", help="q1 or q2 (Table 6 setpoint and the paper's gains).")] = "q1",
    map_name: Annotated[
        str, typer.Option("--map", help="Controller's speed->PWM map: paper (eq. 9) or table.")
    ] = "paper",
    cycles: Annotated[float, typer.Option("--cycles", help="Setpoint cycles.", min=0.05)] = 2.0,
    backlash_deg: Annotated[
        float, typer.Option("--backlash-deg", help="Gearbox backlash at the joint [deg].", min=0.0)
    ] = 0.0,
    tune: Annotated[bool, typer.Option("--tune", help="Also tune kp, ki, kd for the lowest MSE.")] = False,
    sets: SetOption = None,
    plot: PlotOption = None,
    json_out: JsonFlag = False,
) -> None:
    """Track the joint-angle setpoint with the PID loop through the ESC (Figs. 17-18)."""
    if joint not in TABLE6_SETPOINTS:
        raise ParameterError(f"--joint = {joint!r} must be q1 or q2")
    maps = {"paper": PAPER_PWM_MAP, "table": table_pwm_map()}
    if map_name not in maps:
        raise ParameterError(f"--map = {map_name!r} must be one of {', '.join(maps)}")
    drive = PAPER_DRIVE.replace(backlash=backlash_deg * DEG).with_assignments(sets or [])
    sp = TABLE6_SETPOINTS[joint]
    gains = PID_PRESETS[f"paper-{joint}"]
    r = simulate_joint(drive, sp, gains=gains, cycles=cycles, command_map=maps[map_name]).raise_for_status()
    out = {
        "joint": joint,
        "setpoint": sp.to_dict(),
        "gains": gains.to_dict(),
        "drive": drive.to_dict(),
        "map": map_name,
        "mse": {u: tracking_mse(r, unit=u) for u in ("rad", "deg", "rev", "motor_rad")},
        "max_error_deg": float(abs(r["error"]).max() / DEG),
        "pwm_range_us": [float(r["pwm"].min()), float(r["pwm"].max())],
    }
    results = {f"PID, {map_name} map": r}
    if tune:
        with_progress = not json_out
        res = tune_pid(
            drive,
            sp,
            initial=gains,
            command_map=maps[map_name],
            cycles=min(cycles, 1.0),
            progress=(lambda n, v: err.print(f"tuning {n}: mse {v:.3g}", end="\r")) if with_progress else None,
        )
        rt = simulate_joint(drive, sp, gains=res.gains, cycles=cycles, command_map=maps[map_name])
        out["tuned"] = {**res.to_dict(), "mse_rad2_full": tracking_mse(rt)}
        results["tuned PID"] = rt
    if plot:
        _save(plot_tracking(results, title=f"{joint}: Table 6 setpoint"), plot)
    if json_out:
        emit_json(out)
    else:
        print_table(f"tracking {joint}", ["unit", "MSE"], [[f"{u}^2", v] for u, v in out["mse"].items()])


# the multibody gait (MuJoCo): ``aquarom quadruped simulate``
from .multibody.cli import simulate_cmd as _multibody_simulate  # noqa: E402

app.command("simulate", help="Multibody gait (MuJoCo) on the seabed: joint torques, speeds, envelope, video.")(
    _multibody_simulate
)

# the soil law exported to MuJoCo's native contact and Drake: ``aquarom quadruped export-contact``
from .multibody.contact_cli import export_contact_cmd as _export_contact  # noqa: E402

app.command("export-contact", help="The soil law as MuJoCo solref/solimp pairs or Drake proximity properties.")(
    _export_contact
)
