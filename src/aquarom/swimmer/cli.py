"""``aquarom swimmer ...`` commands: simulate a swimmer, list gaits and robot parameters.

The gait-design workbench (``sweep``, ``optimize``, ``trial``, ``compare``) is mounted into the
same group by :mod:`aquarom.cli`.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

import typer

from ..console import (
    PLOT_SUFFIXES,
    JsonFlag,
    PlotOption,
    SetOption,
    emit_json,
    err,
    output_option,
    print_table,
    video_suffixes,
)
from ..contract import check_backend
from ..errors import ParameterError
from ..integrate.options import Dopri5, ScipyIVP
from ..params import Params, parse_assignment
from . import GAITS, ROBOTS
from .gaits import Gait
from .metrics import METRIC_UNITS
from .params import SwimmerParams
from .plots import animate_result, plot_result
from .simulate import simulate

app = typer.Typer(no_args_is_help=True, help="N-link swimmers (Trident): slender-cylinder and potential-flow models.")

ModelOption = Annotated[
    str,
    typer.Option(
        "--model",
        help="sc (slender cylinder), pf (potential flow), hybrid (SC + coupled PF added mass), lighthill "
        "(elongated-body theory) or mujoco (MuJoCo's ellipsoid fluid model; see export-mjcf).",
    ),
]
GaitOption = Annotated[str, typer.Option("--gait", help="Gait preset (see `aquarom swimmer gaits`).")]
RobotOption = Annotated[str, typer.Option("--robot", help="Robot preset (see `aquarom swimmer params`).")]

_ANGLE_METRICS = ("direction_rad", "heading_change_rad", "heading_change_per_stroke_rad", "max_joint_angle_rad")


def _field_names(obj: Params) -> dict[str, str]:
    import dataclasses

    return {f.name: type(obj).spec(f.name).unit for f in dataclasses.fields(obj) if "aquarom" in f.metadata}


def apply_assignments(params: SwimmerParams, gait: Gait, assignments: list[str] | None) -> tuple[SwimmerParams, Gait]:
    """Apply ``--set key=value`` to the robot parameters or the gait.

    Keys may be prefixed ``robot.`` or ``gait.``; without a prefix the gait's fields are
    tried first, then the robot's. A key ending in ``_deg`` sets the angle field without
    the suffix from a value in degrees (e.g. ``theta_max_deg=45``).
    """
    changes: dict[str, dict[str, Any]] = {"robot": {}, "gait": {}}
    gait_fields = _field_names(gait) if isinstance(gait, Params) else {}
    robot_fields = _field_names(params)
    for text in assignments or []:
        key, value = parse_assignment(text)
        target = None
        if key.startswith(("robot.", "gait.")):
            target, _, key = key.partition(".")
        deg = key.endswith("_deg")
        name = key[: -len("_deg")] if deg else key
        if target is None:
            target = "gait" if name in gait_fields else ("robot" if name in robot_fields else None)
        fields = gait_fields if target == "gait" else robot_fields
        if target is None or name not in fields:
            known = sorted(set(gait_fields) | set(robot_fields))
            raise ParameterError(f"--set {text!r}: no parameter {name!r}; known: {', '.join(known)}")
        if deg:
            if fields[name] != "rad":
                raise ParameterError(f"--set {text!r}: {name} is in {fields[name]}, not an angle; drop the _deg suffix")
            if isinstance(value, tuple):
                value = tuple(math.radians(float(v)) for v in value)
            elif isinstance(value, str):
                raise ParameterError(f"--set {text!r}: {key} needs a number in degrees")
            else:
                value = math.radians(value)
        changes[target][name] = value
    if changes["robot"]:
        params = params.replace(**changes["robot"])
    if changes["gait"]:
        if not isinstance(gait, Params):
            raise ParameterError("--set on a gait needs a parametric gait preset")
        gait = gait.replace(**changes["gait"])
    return params, gait


@app.command("simulate")
def simulate_cmd(
    model: ModelOption = "sc",
    gait: GaitOption = "rowing",
    robot: RobotOption = "trident",
    set_: SetOption = None,
    strokes: Annotated[
        int | None,
        typer.Option("--strokes", help="Number of gait periods, from rest (default 10).", show_default=False),
    ] = None,
    duration: Annotated[
        float | None, typer.Option("--duration", help="Run length [s], instead of --strokes.", show_default=False)
    ] = None,
    rtol: Annotated[float, typer.Option("--rtol", help="Relative tolerance of the integrator [-].")] = 1e-6,
    atol: Annotated[
        float,
        typer.Option(
            "--atol", help="Absolute tolerance of the integrator [each state's SI unit: m, rad, m/s, rad/s, J]."
        ),
    ] = 1e-9,
    backend: Annotated[
        str,
        typer.Option(
            "--backend", help="compiled (numba kernels) or reference (numpy + scipy's solve_ivp, RK45; slow)."
        ),
    ] = "compiled",
    json_out: JsonFlag = False,
    plot: PlotOption = None,
    animate: Annotated[
        str | None,
        output_option(
            "--animate",
            help="Write an animation of the links (.gif; .mp4, .webm, ... with ffmpeg installed).",
            suffixes=video_suffixes,
            metavar="FILE.gif",
        ),
    ] = None,
) -> None:
    """Simulate the swimmer from rest under one gait; print the metrics."""

    params = ROBOTS[robot]
    g = GAITS[gait]
    params, g = apply_assignments(params, g, set_)
    check_backend(backend)
    solver = Dopri5(rtol=rtol, atol=atol) if backend == "compiled" else ScipyIVP(rtol=rtol, atol=atol)
    r = simulate(params, g, model=model, strokes=strokes, duration=duration, solver=solver, backend=backend)
    if r.ok and plot:
        plot_result(r, plot)
        err.print(f"wrote {plot}")
    if r.ok and animate:
        animate_result(r, animate)
        err.print(f"wrote {animate}")
    if json_out:
        emit_json(
            {
                "model": model,
                "robot": robot,
                "gait_preset": gait,
                "gait": g.describe_gait(),
                "params": params.to_dict(),
                "model_id": r.info["model"],
                "strokes": r.strokes,
                "duration_s": r.info["duration_s"],
                "status": r.status,
                "reason": r.reason.label,
                "message": r.message,
                "metrics": dict(r.metrics),
                "metric_units": METRIC_UNITS,
                "backend": r.info["backend"],
                "solver": {
                    **r.info["solver"],
                    **{
                        k: r.info[k]
                        for k in ("nfev", "naccept", "nreject", "ncut", "t_reached", "seconds")
                        if k in r.info
                    },
                },
                "plot": plot if (r.ok and plot) else None,
                "animation": animate if (r.ok and animate) else None,
            }
        )
    else:
        rows = []
        for k, v in r.metrics.items():
            if k in _ANGLE_METRICS:
                rows.append([k.replace("_rad", "_deg"), math.degrees(v) if math.isfinite(v) else v, "deg"])
            elif k.endswith("displacement_m") or k.endswith("_m_s"):
                rows.append(
                    [
                        k.replace("_m_s", "_cm_s") if k.endswith("_m_s") else k.replace("_m", "_cm"),
                        100 * v if math.isfinite(v) else v,
                        "cm/s" if k.endswith("_m_s") else "cm",
                    ]
                )
            else:
                rows.append([k, v, METRIC_UNITS[k]])
        print_table(
            f"{model.upper()} model, {gait} gait, {r.strokes:g} strokes: {r.status}", ["metric", "value", "unit"], rows
        )
        if not r.ok:
            err.print(f"[red]simulation failed[/]: {r.message}")
    if not r.ok:
        raise typer.Exit(1)


@app.command("gaits")
def gaits_cmd(json_out: JsonFlag = False) -> None:
    """List the gait presets (angles in degrees)."""

    items = []
    for name in GAITS:
        info = GAITS.info(name)
        d = info.value.describe_gait()
        items.append({"name": name, "description": info.description, "source": info.source, "gait": d})
    if json_out:
        emit_json({"gaits": items})
        return
    rows = []
    for it in items:
        d = it["gait"]
        rows.append(
            [
                it["name"],
                d["kind"],
                math.degrees(d["theta_offset"]),
                math.degrees(d["theta_max"]),
                d["period"],
                d.get("duty", ""),
                math.degrees(d["phase"]),
                d["mapping"],
                ",".join(f"{v:g}" for v in d["joint_scale"]) or "-",
            ]
        )
    print_table(
        "gait presets (sources: aquarom swimmer gaits --json)",
        [
            "name",
            "kind",
            "theta_O [deg]",
            "theta_max [deg]",
            "period [s]",
            "duty",
            "phase [deg]",
            "mapping",
            "joint scale",
        ],
        rows,
    )


@app.command("params")
def params_cmd(robot: RobotOption = "trident", set_: SetOption = None, json_out: JsonFlag = False) -> None:
    """Describe a robot preset's parameters (SI units)."""

    params, _ = apply_assignments(
        ROBOTS[robot], GAITS["rowing"], [s for s in (set_ or []) if not s.startswith("gait.")]
    )
    rows = params.describe()
    if json_out:
        emit_json({"robot": robot, "source": ROBOTS.info(robot).source, "params": rows})
        return
    print_table(
        f"robot {robot}: {ROBOTS.info(robot).source}",
        ["name", "value", "unit", "range", "doc"],
        [[r["name"], r["value"], r["unit"], r["range"], r["doc"]] for r in rows],
    )


@app.command("geometry")
def geometry_cmd(
    out: Annotated[
        str | None,
        output_option(
            "--out",
            help="Write the figure (connection fields, curvature maps with the gaits) here (.png, .pdf, .svg).",
            suffixes=PLOT_SUFFIXES,
            metavar="FILE.png",
        ),
    ] = None,
    frame: Annotated[
        str, typer.Option("--frame", help="body (the central link) or minimum-perturbation (Hatton & Choset).")
    ] = "body",
    gait: Annotated[
        list[str] | None,
        typer.Option("--gait", help="Gait preset to draw and estimate (repeatable; default: the paper's gaits)."),
    ] = None,
    robot: RobotOption = "trident",
    set_: SetOption = None,
    grid: Annotated[int, typer.Option("--grid", help="Grid points per joint axis [-] (5..2000).")] = 100,
    limit_deg: Annotated[
        float, typer.Option("--limit-deg", help="Half-width of the shape domain [deg] (0..90).")
    ] = 75.0,
    json_out: JsonFlag = False,
) -> None:
    """Geometric mechanics of the kinematic PF model: local connection, constraint curvature, Stokes estimates.

    For each gait: the displacement of one stroke by Stokes' theorem (the curvature integrated over the
    area its shape loop encloses) against the integrated PF model.
    """
    from . import geometry as geo

    if frame not in geo.FRAMES:
        raise ParameterError(f"--frame {frame!r} is not valid: must be one of {', '.join(geo.FRAMES)}")
    if not 0 < limit_deg <= 90:
        raise ParameterError(f"--limit-deg {limit_deg:g} is not valid: must be in (0, 90]")
    if not 5 <= grid <= 2000:
        raise ParameterError(f"--grid {grid} is not valid: must be in 5..2000")
    names = list(gait) if gait else list(geo.PAPER_GAITS)
    gaits = {n: GAITS[n] for n in names}
    params, _ = apply_assignments(
        ROBOTS[robot], GAITS["rowing"], [s for s in (set_ or []) if not s.startswith("gait.")]
    )
    geo._pf_vector(params)  # three links, before any computation
    body = geo.connection_field(params, n=grid, limit=math.radians(limit_deg))
    mp = geo.minimum_perturbation(body) if frame != "body" else None
    fld = mp.field if mp is not None else body
    rows = geo.stokes_vs_simulation(params, gaits, frame=mp if mp is not None else "body")
    if out:
        from .geometry_plots import plot_geometry

        plot_geometry(fld, {r["name"]: r["loop"] for r in rows}, out)
        err.print(f"wrote {out}")
    if json_out:
        emit_json(
            {
                "robot": robot,
                "frame": frame,
                "grid": grid,
                "limit_deg": limit_deg,
                "seconds": body.seconds,
                "connection_rms": fld.norm(),
                "gaits": [{k: v for k, v in r.items() if k != "loop"} for r in rows],
                "figure": out,
            }
        )
        return
    print_table(
        f"PF model, {frame} frame: one stroke by Stokes' theorem vs integrated (cm, deg)",
        ["gait", "Stokes x", "sim x", "Stokes y", "sim y", "Stokes theta", "sim theta", "error [cm]"],
        [
            [
                r["name"],
                100 * r["stokes"]["x_m"],
                100 * r["simulated"]["x_m"],
                100 * r["stokes"]["y_m"],
                100 * r["simulated"]["y_m"],
                math.degrees(r["stokes"]["theta_rad"]),
                math.degrees(r["simulated"]["theta_rad"]),
                100 * r["error_m"],
            ]
            for r in rows
        ],
    )


@app.command("export-mjcf")
def export_mjcf_cmd(
    out: Annotated[
        str,
        output_option("--out", help="The MJCF file to write (.xml).", suffixes=(".xml",), metavar="FILE.xml"),
    ],
    fit: Annotated[
        str,
        typer.Option(
            "--fit",
            help="none (the SC drag mapped onto blunt/slender drag along the principal directions) or sc "
            "(fluidcoef fitted to the SC model over the gaits; about a minute).",
        ),
    ] = "none",
    fluidcoef: Annotated[
        str | None,
        typer.Option(
            "--fluidcoef",
            help="Five numbers 'blunt,slender,angular,kutta,magnus' [-] (the start of --fit sc, or the coefficients).",
            show_default=False,
        ),
    ] = None,
    gait: Annotated[
        list[str] | None,
        typer.Option(
            "--gait", help="Gait preset the fit matches (repeatable; default rowing, sinusoid, limping-turn, z-turn)."
        ),
    ] = None,
    strokes: Annotated[int, typer.Option("--strokes", help="Strokes per fit run, from rest [-] (1..20).")] = 2,
    timestep: Annotated[float, typer.Option("--timestep", help="MuJoCo time step [s] (0 < dt <= 0.02).")] = 2e-3,
    robot: RobotOption = "trident",
    set_: SetOption = None,
    json_out: JsonFlag = False,
) -> None:
    """Write the swimmer as MuJoCo MJCF (ellipsoid fluid model), optionally with its fluidcoef fitted to the SC model."""
    from . import mujoco_fit as mf
    from . import mujoco_model as mj

    if fit not in ("none", "sc"):
        raise ParameterError(f"--fit {fit!r} is not valid: must be 'none' or 'sc'")
    if not 1 <= strokes <= 20:
        raise ParameterError(f"--strokes {strokes} is not valid: must be in 1..20")
    names = list(gait) if gait else list(mf.FIT_GAITS)
    gaits = [GAITS[n] for n in names]
    params, _ = apply_assignments(
        ROBOTS[robot], GAITS["rowing"], [s for s in (set_ or []) if not s.startswith("gait.")]
    )
    mj._check_params(params)
    base = mj.MujocoFluid.from_params(params, kutta=1.0 if fit == "sc" else 0.0, timestep=timestep)
    if fluidcoef is not None:
        try:
            coef = [float(v) for v in fluidcoef.split(",")]
        except ValueError:
            coef = []
        if len(coef) != 5:
            raise ParameterError(
                f"--fluidcoef {fluidcoef!r} is not valid: must be five comma-separated numbers "
                "(blunt,slender,angular,kutta,magnus)"
            )
        base = base.with_fluidcoef(coef)
    result: dict[str, Any] = {"robot": robot, "fit": fit, "out": out}
    fluid: Any = base
    if fit == "sc":
        err.print(f"fitting fluidcoef to the SC model over {', '.join(names)} ({strokes} strokes each) ...")
        ff = mf.fit_fluidcoef(params, "sc", gaits=gaits, strokes=strokes, fluid=base)
        fluid = ff
        result["fit_result"] = ff.to_dict()
    path = mj.export_mjcf(out, params, fluid)
    fl = fluid.fluid if isinstance(fluid, mf.FluidFit) else fluid
    result["fluidcoef"] = dict(zip(mj.FLUIDCOEF_NAMES, fl.fluidcoef))
    result["semi_axes_m"] = list(fl.semi_axes(params))
    err.print(f"wrote {path}")
    if json_out:
        emit_json(result)
        return
    print_table(
        f"MJCF {path}: fluidcoef ({fit})",
        ["coefficient", "value"],
        [[k, v] for k, v in result["fluidcoef"].items()],
    )
