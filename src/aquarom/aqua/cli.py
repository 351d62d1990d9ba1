"""``aquarom aqua ...`` commands: presets, simulate, characterize, synth, fit.

Angles are in degrees and rates in deg/s at this edge; ``--set`` values are SI
(rad, N m, ...) as the parameter tables show. Heavy modules are imported inside
the commands, so ``aquarom --help`` stays fast.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.markup import escape

from ..console import TABLE_SUFFIXES, JsonFlag, PlotOption, SetOption, emit_json, err, output_option, print_table
from ..dataio import atomic_path
from ..errors import AquaromWarning, ParameterError
from ..integrate import FixedStep
from ..jsonutil import write_json_atomic
from ..metrics import step_metrics
from ..params import parse_assignment
from .bags import load_recordings
from .characterization import as_table, characterize
from .identify import compare_damping, fit
from .identify.damping import RULE as DAMPING_RULE
from .logs import load_log, write_log
from .model import steady_state
from .params import AXES, PRESETS, preset_info
from .plots import plot_characterization, plot_fit, plot_simulation, save
from .simulation import sampled_command, simulate, step_command
from .synth import ImuNoise, synthesize

app = typer.Typer(no_args_is_help=True, help="AQUA six-flipper robot: per-axis attitude model.")

AxisOption = Annotated[str, typer.Option("--axis", help="Rotational axis: pitch, roll or yaw.")]
PresetOption = Annotated[
    str | None,
    typer.Option(
        "--preset", help="Preset to start from (default: the axis' own, e.g. 'pitch'). See `aquarom aqua presets`."
    ),
]

ModelFileOption = Annotated[
    Path | None,
    typer.Option(
        "--model",
        help="An identified model (JSON written by `aquarom aqua fit --export`) instead of a preset; its --axis "
        "model (or its only one).",
    ),
]

PlausibilityFlag = Annotated[
    bool,
    typer.Option(
        "--no-plausibility-checks",
        help="Accept logs that look like other units than the schema's (a command within [-1, 1] instead of "
        "percent, an angle in radians, a rate in rad/s, a time in milliseconds); by default such a log is refused "
        "with the evidence.",
    ),
]

# short names accepted by --set (besides dotted AxisModel paths such as flipper.k1)
_SHORT = {
    "k1": "flipper.k1",
    "k2": "flipper.k2",
    "t_sat": "flipper.t_sat",
    "m_off": "flipper.m_off",
    "retraction_gain": "flipper.retraction_gain",
    "thrust_fraction": "flipper.thrust_fraction",
    "dead_band": "flipper.dead_band",
    "form": "flipper.form",
    "saturation": "flipper.saturation",
    "transient": "flipper.transient",
    "c1": "body.c1",
    "c2": "body.c2",
    "inertia": "body.inertia",
    "tau": "filter.tau",
    "period": "filter.period",
}


def _model(axis: str, preset_name: str | None, sets: list[str] | None, model_file: Path | None = None):

    if axis not in AXES:
        raise ParameterError(f"--axis {axis!r} is not valid: must be one of {', '.join(AXES)}")
    if model_file is not None:
        from .identify.export import load_model

        if preset_name is not None:
            raise ParameterError("--model and --preset exclude each other: give one starting model")
        ident = load_model(model_file)
        model = ident.model(axis if axis in ident.axes or len(ident.axes) != 1 else None)
        name = str(model_file)
    else:
        name = preset_name or axis
        model = PRESETS[name]
        if model.axis != axis:
            raise ParameterError(f"--preset {name!r} is a {model.axis} preset, but --axis is {axis!r}")
    changes = {}
    for text in sets or []:
        key, value = parse_assignment(text)
        changes[_SHORT.get(key, key)] = value
    return (model.replace(**changes) if changes else model), name


def _floats(text: str, what: str) -> list[float]:
    try:
        vals = [float(x) for x in text.replace(" ", "").split(",") if x]
    except ValueError:
        raise ParameterError(f"{what} = {text!r} must be comma-separated numbers") from None
    if not all(math.isfinite(v) for v in vals):
        raise ParameterError(f"{what} = {text!r} must be finite numbers (nan and inf are refused)")
    if not vals:
        raise ParameterError(f"{what} is empty")
    return vals


def _check_out(path: Path, suffixes: tuple[str, ...], what: str) -> None:
    if path.suffix.lower() not in suffixes:
        raise ParameterError(f"{what} {str(path)!r} must end in {', '.join(suffixes)}")
    parent = path.parent if str(path.parent) else Path(".")
    if parent.exists() and not parent.is_dir():
        raise ParameterError(f"{what} {str(path)!r}: {parent} is not a directory")


def _check_plot(plot: str | None) -> None:
    if plot:
        _check_out(Path(plot), (".png", ".pdf", ".svg"), "--plot")


# ----------------------------------------------------------------------------- presets
@app.command("presets")
def presets_cmd(
    name: Annotated[str | None, typer.Argument(help="Show one preset in full.", show_default=False)] = None,
    json_out: JsonFlag = False,
) -> None:
    """List the calibrated presets and what each was calibrated to."""

    names = [name] if name else PRESETS.names()
    docs = []
    for n in names:
        info = preset_info(n)
        m = PRESETS[n]
        docs.append(
            {
                "name": n,
                "axis": m.axis,
                "description": info["description"],
                "source": info["source"],
                "params": m.to_dict(),
                "normalised": m.normalised(),
                "targets": info["targets"],
                "calibration": info["calibration"],
                "achieved": info["achieved"],
            }
        )
    if json_out:
        emit_json({"presets": docs})
        return
    if name is None:
        print_table(
            "AQUA presets (I = 1 kg m^2; calibrated with tau = 0.3 s, T = 1 ms)",
            ["name", "axis", "C1", "C2", "K1", "K2", "T_sat", "M_off", "max rate deg/s", "t_resp(100 %) ms"],
            [
                [
                    d["name"],
                    d["axis"],
                    d["params"]["body"]["c1"],
                    d["params"]["body"]["c2"],
                    d["params"]["flipper"]["k1"],
                    d["params"]["flipper"]["k2"],
                    d["params"]["flipper"]["t_sat"],
                    d["params"]["flipper"]["m_off"],
                    d["achieved"]["max_rate_deg_s"],
                    1000 * d["achieved"]["response_time_s"]["100"],
                ]
                for d in docs
            ],
        )
        err.print("`aquarom aqua presets NAME` shows one preset in full")
        return
    d = docs[0]
    m = PRESETS[name]
    print_table(
        f"{name}: {d['description']}",
        ["parameter", "value", "unit", "range", "meaning"],
        [[r["name"], r["value"], r["unit"], r["range"], r["doc"]] for r in m.describe()],
    )
    a = d["achieved"]
    print_table(
        "behaviour (calibration targets marked in the source)",
        ["command %", "steady rate deg/s", "response time ms"],
        [[k, v, 1000 * a["response_time_s"][k]] for k, v in a["steady_rate_deg_s"].items()],
    )
    err.print(f"source: {escape(d['source'])}")


# ----------------------------------------------------------------------------- simulate
@app.command("simulate")
def simulate_cmd(
    axis: AxisOption = "pitch",
    preset_name: PresetOption = None,
    command: Annotated[float, typer.Option("--command", help="Step command [%] in [-100, 100].")] = 100.0,
    step_at: Annotated[float, typer.Option("--step-at", help="Time of the step [s].")] = 0.5,
    duration: Annotated[float, typer.Option("--duration", help="Length of the run [s].")] = 4.0,
    log: Annotated[
        Path | None, typer.Option("--log", help="Replay the command column of this log instead of a step.")
    ] = None,
    out: Annotated[
        Path | None,
        output_option("--out", help="Write the trajectory (.csv or .parquet, degrees).", suffixes=TABLE_SUFFIXES),
    ] = None,
    solver: Annotated[str, typer.Option("--solver", help="Body integrator over each period: rk4 or euler.")] = "rk4",
    substeps: Annotated[int, typer.Option("--substeps", help="Integrator steps per controller period.")] = 1,
    backend: Annotated[
        str, typer.Option("--backend", help="compiled (Numba) or reference (plain Python).")
    ] = "compiled",
    no_plausibility: PlausibilityFlag = False,
    model_file: ModelFileOption = None,
    sets: SetOption = None,
    json_out: JsonFlag = False,
    plot: PlotOption = None,
) -> None:
    """Simulate one axis for a command step (or a logged command) and summarise the response."""

    model, name = _model(axis, preset_name, sets, model_file)
    axis = model.axis
    _check_plot(plot)
    if out is not None:
        _check_out(out, (".csv", ".parquet", ".pq"), "--out")
    if solver not in ("rk4", "euler"):
        raise ParameterError(f"--solver {solver!r} is not valid: must be rk4 or euler")
    opts = FixedStep(method=solver, substeps=substeps)
    run: dict[str, Any] = {"solver": opts, "backend": backend}
    if log is not None:
        exp = load_log(log, plausibility=not no_plausibility)
        cmd = sampled_command(exp.t - exp.t[0], exp.command_pct)
        duration = exp.duration + model.filter.period
        res = simulate(model, cmd, duration=duration, initial="steady", **run)
        what = f"command of {log}"
    else:
        if not -100.0 <= command <= 100.0:
            raise ParameterError(f"--command {command:g} % is outside the valid range [-100, 100] %")
        if not 0.0 <= step_at < duration:
            raise ParameterError(f"--step-at {step_at:g} s must lie in [0, --duration = {duration:g}) s")
        res = simulate(model, step_command(command, at=step_at), duration=duration, initial="steady", **run)
        what = f"step to {command:g} % at {step_at:g} s"
    res.raise_for_status()
    summary: dict[str, Any] = {
        "final_angle_deg": math.degrees(res["angle"][-1]),
        "final_rate_deg_s": math.degrees(res["rate"][-1]),
        "peak_rate_deg_s": float(math.degrees(res["rate"][abs(res["rate"]).argmax()])),
    }
    if log is None and command != 0.0:
        ss = steady_state(model, command)
        summary["steady_rate_deg_s"] = math.degrees(ss["rate"])
        try:
            m = step_metrics(res.t, res["rate"], band=0.1, initial=0.0, final=ss["rate"], t0=step_at)
            summary["response_time_s"] = m.response_time
            summary["overshoot_pct"] = m.overshoot_percent
        except ParameterError:
            pass
    if out is not None:
        df = _trajectory_frame(res)
        _write_frame(out, df)
    if plot:
        save(plot_simulation(res, title=f"AQUA {axis} ({name}): {what}"), plot)
    if json_out:
        k = max(1, res.t.size // 2000)
        emit_json(
            {
                "model": res.info["model"],
                "axis": axis,
                "preset": name,
                "input": what,
                "solver": res.info["solver"],
                "backend": res.info["backend"],
                "params": model.to_dict(),
                "summary": summary,
                "n_steps": int(res.t.size),
                "period_s": model.filter.period,
                "out": str(out) if out else None,
                "series": {
                    "time_s": res.t[::k].tolist(),
                    "command_pct": res["command"][::k].tolist(),
                    "angle_deg": [math.degrees(x) for x in res["angle"][::k]],
                    "rate_deg_s": [math.degrees(x) for x in res["rate"][::k]],
                },
            }
        )
    else:
        print_table(f"AQUA {axis} ({name}): {what}", ["quantity", "value"], [[k, v] for k, v in summary.items()])
        if out:
            err.print(f"wrote {out}")
        if plot:
            err.print(f"wrote {plot}")


def _trajectory_frame(res):
    import numpy as np
    import pandas as pd

    return pd.DataFrame(
        {
            "time_s": res.t,
            "command_pct": res["command"],
            "filter_pct": res["filter_pct"],
            "surface_deg": np.degrees(res["surface"]),
            "moment_n_m": res["moment"],
            "angle_deg": np.degrees(res["angle"]),
            "rate_deg_s": np.degrees(res["rate"]),
        }
    )


def _write_frame(path: Path, df) -> None:

    with atomic_path(path) as tmp:
        if path.suffix.lower() == ".csv":
            df.to_csv(tmp, index=False, float_format="%.9g")
        else:
            df.to_parquet(tmp, index=False)


# ----------------------------------------------------------------------------- characterize
@app.command("characterize")
def characterize_cmd(
    axis: AxisOption = "pitch",
    preset_name: PresetOption = None,
    commands: Annotated[
        str, typer.Option("--commands", help="Commands [%], comma-separated; both signs are run.")
    ] = "25,50,75,100",
    band: Annotated[
        float, typer.Option("--band", help="Settling band, fraction of the steady rate [-] (paper: 0.1).")
    ] = 0.1,
    model_file: ModelFileOption = None,
    sets: SetOption = None,
    json_out: JsonFlag = False,
    plot: PlotOption = None,
) -> None:
    """Steady-state rate and response time against command (Fig. 3, Table I)."""

    model, name = _model(axis, preset_name, sets, model_file)
    axis = model.axis
    _check_plot(plot)
    cmds = _floats(commands, "--commands")
    for c in cmds:
        if c == 0 or abs(c) > 100:
            raise ParameterError(f"--commands value {c:g} % must be non-zero and within [-100, 100] %")
    if not 0 < band < 1:
        raise ParameterError(f"--band {band:g} is outside the valid range (0, 1)")
    ch = characterize(model, cmds, band=band)
    if plot:
        save(plot_characterization(ch, model, title=f"AQUA {axis} ({name}) characterisation"), plot)
    doc = {"axis": axis, "preset": name, "params": model.to_dict()} | ch.to_dict()
    if json_out:
        emit_json(doc)
        return
    cols, rows = as_table(ch)
    print_table(f"AQUA {axis} ({name}): steady rate and response time (within {100 * band:g} %)", cols, rows)
    sat = ch.saturation_command_pct
    err.print(
        f"max rate {math.degrees(ch.max_rate):.4g} deg/s; offset rate {math.degrees(ch.offset_rate):.3g} deg/s; "
        + (f"steady rate saturates above {sat:.4g} %" if sat is not None else "no saturation up to 100 %")
    )
    if plot:
        err.print(f"wrote {plot}")


# ----------------------------------------------------------------------------- synth
@app.command("synth")
def synth_cmd(
    out: Annotated[
        str,
        output_option(
            "--out",
            help="Output log (.csv or .parquet); with several seeds include '{seed}'.",
            suffixes=TABLE_SUFFIXES,
            template={"seed": "0"},
        ),
    ],
    axis: AxisOption = "pitch",
    preset_name: PresetOption = None,
    level: Annotated[str, typer.Option("--level", help="Command magnitude(s) [%], comma-separated.")] = "100",
    pattern: Annotated[
        str, typer.Option("--pattern", help="doublets, steps or levels (random magnitudes from --level).")
    ] = "doublets",
    duration: Annotated[float, typer.Option("--duration", help="Length [s].")] = 30.0,
    rate_hz: Annotated[float, typer.Option("--rate-hz", help="IMU sample rate [Hz].")] = 100.0,
    hold: Annotated[str, typer.Option("--hold", help="Hold duration range MIN,MAX [s].")] = "1.0,2.5",
    gap: Annotated[str, typer.Option("--gap", help="Pause duration range MIN,MAX [s].")] = "0.5,1.5",
    noise_deg: Annotated[float, typer.Option("--noise-deg", help="White angle noise, standard deviation [deg].")] = 0.3,
    bias_deg: Annotated[float, typer.Option("--bias-deg", help="Constant angle bias [deg].")] = 1.0,
    drift_deg_s: Annotated[float, typer.Option("--drift-deg-s", help="Angle drift [deg/s].")] = 0.0,
    rate_noise_deg_s: Annotated[float, typer.Option("--rate-noise-deg-s", help="White rate noise [deg/s].")] = 0.5,
    rate_bias_deg_s: Annotated[float, typer.Option("--rate-bias-deg-s", help="Rate bias [deg/s].")] = 0.2,
    seed: Annotated[str, typer.Option("--seed", help="Random seed(s), comma-separated: one log per seed.")] = "0",
    sets: SetOption = None,
    json_out: JsonFlag = False,
) -> None:
    """Write synthetic IMU logs of a preset (the log schema of `aquarom aqua fit`)."""

    model, name = _model(axis, preset_name, sets)
    if pattern not in ("doublets", "steps", "levels"):
        raise ParameterError(f"--pattern {pattern!r} is not valid: must be doublets, steps or levels")
    levels = _floats(level, "--level")
    h = _floats(hold, "--hold")
    g = _floats(gap, "--gap")
    if len(h) != 2 or len(g) != 2:
        raise ParameterError("--hold and --gap take two numbers MIN,MAX [s]")
    try:
        seeds = [int(s) for s in seed.split(",") if s.strip()]
    except ValueError:
        raise ParameterError(f"--seed {seed!r} must be comma-separated integers") from None
    if not seeds:
        raise ParameterError("--seed is empty")
    if len(seeds) > 1 and "{seed}" not in out:
        raise ParameterError(f"--out {out!r} must contain '{{seed}}' when several seeds are given")
    paths = [Path(out.format(seed=s)) for s in seeds]
    for p in paths:
        _check_out(p, (".csv", ".parquet", ".pq"), "--out")
    noise = ImuNoise(
        angle_noise=math.radians(noise_deg),
        angle_bias=math.radians(bias_deg),
        angle_drift=math.radians(drift_deg_s),
        rate_noise=math.radians(rate_noise_deg_s),
        rate_bias=math.radians(rate_bias_deg_s),
    )
    frames = [
        synthesize(
            model,
            duration=duration,
            level=levels,
            kind=pattern,
            hold=(h[0], h[1]),
            gap=(g[0], g[1]),
            rate_hz=rate_hz,
            noise=noise,
            seed=s,
        )
        for s in seeds
    ]
    written = []
    for p, df, s in zip(paths, frames, seeds):
        write_log(p, df)
        written.append(
            {
                "path": str(p),
                "seed": s,
                "rows": int(len(df)),
                "angle_range_deg": _span(df["angle_deg"].to_numpy(dtype=float)),
            }
        )
    if json_out:
        emit_json({"axis": axis, "preset": name, "params": model.to_dict(), "noise": noise.to_dict(), "files": written})
    else:
        print_table(
            f"synthetic AQUA {axis} logs ({name})",
            ["file", "seed", "rows", "angle range deg"],
            [[w["path"], w["seed"], w["rows"], w["angle_range_deg"]] for w in written],
        )


# ----------------------------------------------------------------------------- fit
@app.command("fit")
def fit_cmd(
    logs: Annotated[
        list[Path],
        typer.Argument(
            help="Estimation logs (CSV or Parquet; schema: docs/guides/aqua.md) or ROS bags (with --map).",
            show_default=False,
        ),
    ],
    axis: AxisOption = "pitch",
    validate: Annotated[list[Path] | None, typer.Option("--validate", help="Validation log (repeatable).")] = None,
    map_path: Annotated[
        Path | None,
        typer.Option(
            "--map",
            help="Mapping file (TOML) for ROS bags: attitude topic, command topic and field per axis, frame, "
            "time source (docs/guides/recordings.md).",
        ),
    ] = None,
    preset_name: PresetOption = None,
    free: Annotated[
        str,
        typer.Option(
            "--free", help="Parameters to fit, comma-separated (c1,c2,k1,k2,t_sat,m_off,retraction_gain,dead_band)."
        ),
    ] = "c1,k1,k2,t_sat,m_off",
    bound: Annotated[list[str] | None, typer.Option("--bound", help="NAME=LOW:HIGH in SI units (repeatable).")] = None,
    damping: Annotated[
        str,
        typer.Option(
            "--damping",
            help="linear, linear+quadratic, or compare (fit both; selects linear+quadratic only if it lowers BIC "
            "by more than 2 and, with --validate, raises the validation fit by more than 0.1 points; otherwise "
            "the simpler linear law).",
        ),
    ] = "linear",
    fit_initial_rate: Annotated[
        bool,
        typer.Option(
            "--fit-initial-rate/--no-fit-initial-rate", help="Fit each log's initial rate (or take it from rate_deg_s)."
        ),
    ] = True,
    starts: Annotated[int, typer.Option("--starts", help="Number of starts (extra ones perturbed at random).")] = 1,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the extra starts.")] = 0,
    multistart: Annotated[
        bool,
        typer.Option(
            "--multistart/--single-start",
            help="Also start from structurally different points (K2 = 0, weak and strong transient, body time "
            "constant halved and doubled), keep the lowest cost and warn when distinct minima fit equally well "
            "(the fit is then not identifiable from these logs).",
        ),
    ] = True,
    out: Annotated[
        Path | None, output_option("--out", help="Write the full fit result (JSON) here.", suffixes=(".json",))
    ] = None,
    axes: Annotated[
        str | None,
        typer.Option(
            "--axes",
            help="The LOGs are multi-axis recordings (columns roll_command_pct, roll_deg, ...; docs/guides/aqua.md): "
            "fit these axes, comma-separated, or 'all', each independently in one call.",
        ),
    ] = None,
    command_map: Annotated[
        str | None,
        typer.Option(
            "--command-map",
            help="With --axes: which command column drives each axis, e.g. roll=yaw,yaw=roll (default: its own). "
            "The map is checked against the data; a contradicted one is refused.",
        ),
    ] = None,
    bootstrap: Annotated[
        int,
        typer.Option(
            "--bootstrap",
            help="Bootstrap resamples [-] (0: none; at least 20; AR-sieve, Jacobian at the estimates' spread): "
            "intervals that survive coloured noise, shown beside the white-noise ones (with drift add "
            "--multiple-shooting).",
        ),
    ] = 0,
    multiple_shooting: Annotated[
        float | None,
        typer.Option(
            "--multiple-shooting",
            help="Multiple shooting: cut the logs into segments of SEG_S [s], each with its own fitted initial "
            "angle and rate (for long logs with drift). Default: single shooting.",
        ),
    ] = None,
    auto_shooting: Annotated[
        bool,
        typer.Option(
            "--auto-shooting",
            help="Single shooting, then multiple shooting with 2.5 s segments if a drift test on its residuals "
            "fires (the choice is in the report and the export; the test also fires on model error).",
        ),
    ] = False,
    continuity: Annotated[
        float,
        typer.Option("--continuity", help="Weight of the rate-continuity penalty at segment boundaries [s]."),
    ] = 1.0,
    export: Annotated[
        Path | None,
        output_option(
            "--export",
            help="Write the identified model (versioned JSON: parameters, units, intervals, provenance) here; "
            "`aquarom aqua simulate --model` loads it.",
            suffixes=(".json",),
        ),
    ] = None,
    no_plausibility: PlausibilityFlag = False,
    sets: SetOption = None,
    json_out: JsonFlag = False,
    plot: PlotOption = None,
) -> None:
    """Fit the axis model jointly to IMU logs; report uncertainty and validation."""

    model, name = _model(axis, preset_name, sets)
    _check_plot(plot)
    if out is not None:
        _check_out(out, (".json",), "--out")
    if export is not None:
        _check_out(export, (".json",), "--export")
    if bootstrap != 0 and bootstrap < 20:
        raise ParameterError(f"--bootstrap {bootstrap} is outside the valid range: 0 or at least 20 resamples")
    if multiple_shooting is not None and not (math.isfinite(multiple_shooting) and multiple_shooting > 0):
        raise ParameterError(f"--multiple-shooting {multiple_shooting:g} s is outside the valid range (0, inf)")
    if auto_shooting and multiple_shooting is not None:
        raise ParameterError("--auto-shooting and --multiple-shooting exclude each other: give one of them")
    shooting: float | str | None = "auto" if auto_shooting else multiple_shooting
    if not (math.isfinite(continuity) and continuity >= 0):
        raise ParameterError(f"--continuity {continuity:g} s is outside the valid range [0, inf)")
    if command_map is not None and axes is None:
        raise ParameterError("--command-map needs --axes (multi-axis recordings)")
    if damping not in ("linear", "linear+quadratic", "quadratic", "compare"):
        raise ParameterError(
            f"--damping {damping!r} is not valid: must be linear, linear+quadratic, quadratic or compare"
        )
    free_l = [f.strip() for f in free.split(",") if f.strip()]
    bounds = {}
    for b in bound or []:
        key, sep, rng = b.partition("=")
        lo, sep2, hi = rng.partition(":")
        if not sep or not sep2:
            raise ParameterError(f"--bound {b!r} must look like NAME=LOW:HIGH")
        try:
            bounds[key.strip()] = (float(lo), float(hi))
        except ValueError:
            raise ParameterError(f"--bound {b!r}: LOW and HIGH must be numbers") from None
        if not all(math.isfinite(v) for v in bounds[key.strip()]):
            raise ParameterError(f"--bound {b!r}: LOW and HIGH must be finite numbers")
    if axes is not None:
        _fit_axes_cmd(
            logs,
            axes,
            command_map,
            validate=validate,
            preset_name=preset_name,
            damping=damping,
            sets=sets,
            kw=dict(
                free=free_l,
                bounds=bounds,
                fit_initial_rate=fit_initial_rate,
                starts=starts,
                seed=seed,
                multistart=multistart,
                segment_s=shooting,
                continuity=continuity,
                bootstrap=bootstrap,
                damping=damping,
            ),
            out=out,
            export=export,
            json_out=json_out,
            plot=plot,
            map_path=map_path,
        )
        return
    est = load_recordings(logs, mapping=map_path, axis=axis, plausibility=not no_plausibility)
    val = load_recordings(validate, mapping=map_path, axis=axis, plausibility=not no_plausibility) if validate else []
    kw: dict[str, Any] = dict(
        free=free_l,
        bounds=bounds,
        validate=val,
        fit_initial_rate=fit_initial_rate,
        starts=starts,
        seed=seed,
        multistart=multistart,
        segment_s=shooting,
        continuity=continuity,
        bootstrap=bootstrap,
    )
    comparison = None
    with warnings.catch_warnings():  # the fit's warnings are in result.warnings, printed below once
        warnings.simplefilter("ignore", AquaromWarning)
        if damping == "compare":
            comparison = compare_damping(est, model, **kw)
            result = comparison.selected_result()
            doc = {"axis": axis, "preset": name} | comparison.to_dict()
        else:
            result = fit(est, model, damping=damping, **kw)
            doc = {"axis": axis, "preset": name} | result.to_dict()
    if out is not None:
        write_json_atomic(out, doc)
    if export is not None:
        from .identify.export import export_model

        export_model(result, export)
    if plot:
        save(plot_fit(result), plot)
    if json_out:
        emit_json(doc)
        return
    _print_fit(result, f"AQUA {axis} fit")
    if comparison is not None:
        rows = comparison.rows()
        print_table("damping models", list(rows[0].keys()), [list(r.values()) for r in rows])
        err.print(
            escape(
                "preferred: "
                + ", ".join(f"by {k} {v}" for k, v in comparison.preferred().items())
                + f"; selected: {comparison.selected()} ({DAMPING_RULE})"
            )
        )
    _print_notes(result)
    for p in (out, export, plot):
        if p:
            err.print(f"wrote {p}")


def _print_fit(result: Any, title: str) -> None:
    """The parameter table (with the bootstrap intervals when present), the agreement and the residual test."""
    boot = bool(result.bootstrap)
    cols = ["parameter", "value", "unit", "SE", "95 % low", "95 % high"]
    if boot:
        cols += ["boot SE", "boot 95 % low", "boot 95 % high"]
    rows = []
    for e in result.estimates:
        row = [e.name, e.value, e.unit, e.se, e.ci_low, e.ci_high]
        if boot:
            row += [e.boot_se, e.boot_low, e.boot_high]
        rows.append(row + ["yes" if e.free else "fixed"])
    print_table(
        f"{title} ({result.damping} damping; I fixed at {result.model.body.inertia:g} kg m^2)", cols + ["free"], rows
    )
    print_table(
        "agreement (angle)",
        ["log", "role", "fit %", "RMSE deg", "max error deg", "max error % of range"],
        [
            [Path(m.name).name, m.role, m.fit_pct, m.rmse_deg, m.max_error_deg, m.max_error_pct_of_range]
            for m in result.estimation + result.validation
        ],
    )
    d = result.diagnostics
    if d:
        print_table(
            "residual autocorrelation (white-noise band +-1.96/sqrt(n); Ljung-Box test)",
            ["log", "ACF lag 1", "ACF lag 10", "band", "Ljung-Box p", "white noise"],
            [
                [
                    Path(g["name"]).name,
                    g["acf"][1] if len(g["acf"]) > 1 else math.nan,
                    g["acf"][10] if len(g["acf"]) > 10 else math.nan,
                    g["band"],
                    g["ljung_box_p"],
                    "yes" if g["ljung_box_p"] >= d["alpha"] else "NO",
                ]
                for g in d["logs"]
            ],
        )


def _print_notes(result: Any) -> None:
    for n in result.notes:
        err.print(f"note: {escape(n)}")
    for w in result.warnings:
        err.print(f"[yellow]warning:[/] {escape(w)}")


def _parse_map(text: str) -> dict[str, str]:
    out = {}
    for part in text.split(","):
        if not part.strip():
            continue
        a, sep, c = part.partition("=")
        a, c = a.strip(), c.strip()
        if not sep or a not in AXES or c not in AXES:
            raise ParameterError(
                f"--command-map {text!r}: each entry must be AXIS=COMMAND with axes among {', '.join(AXES)}"
            )
        out[a] = c
    return out


def _fit_axes_cmd(
    logs: list[Path],
    axes: str,
    command_map: str | None,
    *,
    validate: list[Path] | None,
    preset_name: str | None,
    damping: str,
    sets: list[str] | None,
    kw: dict[str, Any],
    out: Path | None,
    export: Path | None,
    json_out: bool,
    plot: str | None,
    map_path: Path | None = None,
) -> None:
    """``aquarom aqua fit REC --axes ...``: every axis of multi-axis recordings (or bags, with ``--map``)."""
    from .identify import fit_axes
    from .recording import load_recording

    if validate:
        raise ParameterError("--validate is not supported with --axes (fit each axis' logs alone to validate)")
    if preset_name is not None:
        raise ParameterError("--preset is not valid with --axes: each axis starts from its own preset (use --set)")
    if damping == "compare":
        raise ParameterError("--damping compare is not supported with --axes; give linear or linear+quadratic")
    axes_arg: Any = "all" if axes.strip() == "all" else [a.strip() for a in axes.split(",") if a.strip()]
    if axes_arg != "all":
        bad = [a for a in axes_arg if a not in AXES]
        if bad or not axes_arg:
            raise ParameterError(f"--axes {axes!r} is not valid: give 'all' or axes among {', '.join(AXES)}")
    cmap = _parse_map(command_map) if command_map else None
    from ..recordings import is_bag
    from .bags import recording_from_bag

    recs = []
    for p in logs:
        if is_bag(p):
            if map_path is None:
                raise ParameterError(f"{p} is a ROS bag: give --map MAP.toml (docs/guides/recordings.md)")
            recs.append(recording_from_bag(p, map_path))
        else:
            recs.append(load_recording(p))
    names = axes_arg if axes_arg != "all" else [a for a in ("roll", "pitch", "yaw") if all(a in r.angles for r in recs)]
    models = {a: _model(a, None, sets)[0] for a in names if a in AXES}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AquaromWarning)
        res = fit_axes(recs, models, axes=axes_arg, command_map=cmap, **kw)
    doc = res.to_dict()
    if out is not None:
        write_json_atomic(out, doc)
    if export is not None:
        from .identify.export import export_model

        export_model(res, export)
    if plot:
        from .plots import plot_fit

        p = Path(plot)
        for a in res.axes:
            save(plot_fit(res[a]), p.with_name(f"{p.stem}_{a}{p.suffix}"))
    if json_out:
        emit_json(doc)
        return
    cm = res.command_map
    if cm is not None:
        print_table(
            "command-to-axis map (share of each axis' explained rate variance)",
            ["axis", "declared", "learned", "R^2"] + [f"{c} command" for c in next(iter(cm.shares.values()))],
            [[a, cm.declared[a], cm.learned[a], cm.r2[a]] + list(cm.shares[a].values()) for a in cm.shares],
        )
    for a in res.axes:
        _print_fit(res[a], f"AQUA {a} fit")
        _print_notes(res[a])
    err.print(f"fitted {len(res)} axes in {res.seconds:.3g} s")
    for p in (out, export):
        if p:
            err.print(f"wrote {p}")
    if plot:
        err.print(
            f"wrote {', '.join(str(Path(plot).with_name(f'{Path(plot).stem}_{a}{Path(plot).suffix}')) for a in res.axes)}"
        )


def _span(values: Any) -> float:
    """max - min of a numeric array (a log's angle range)."""
    return float(values.max() - values.min())
