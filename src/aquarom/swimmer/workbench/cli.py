"""The workbench's commands, ready to mount under ``aquarom swim``.

Objects (the swimmer's ``cli.py`` mounts them with :func:`mount`, or one by one):

* :data:`trial_app` -- ``aquarom swim trial new|ask|tell|status|export|rehearse``
* :func:`sweep_cmd` -- ``aquarom swim sweep``
* :func:`optimize_cmd` -- ``aquarom swim optimize``
* :func:`compare_cmd` -- ``aquarom swim compare``

::

    from .workbench.cli import mount as _mount_workbench
    _mount_workbench(app)

Angles are in degrees at this edge (names ending ``_deg``), everything else SI.
"""

from __future__ import annotations

import math
import shutil
import sys
from pathlib import Path
from typing import Annotated

import typer

from ...console import JsonFlag, PlotOption, SetOption, emit_json, err, print_table, progress
from ...errors import ParameterError

__all__ = ["trial_app", "sweep_cmd", "optimize_cmd", "compare_cmd", "mount"]

GaitOption = Annotated[str, typer.Option("--gait", help="Gait preset (rowing, sinusoid, ...).")]
GaitSetOption = Annotated[
    list[str] | None,
    typer.Option("--gait-set", help="Change a gait field, KEY=VALUE (SI; names ending _deg in degrees). Repeatable.", metavar="KEY=VALUE"),
]
RobotOption = Annotated[str, typer.Option("--robot", help="Robot parameter preset.")]
ModelOption = Annotated[str, typer.Option("--model", help="Fluid model: sc (slender cylinder) or pf (potential flow).")]


def _deg_view(name: str, unit: str, value: float) -> tuple[str, float]:
    return (f"{name}_deg", math.degrees(value)) if unit == "rad" else (name, value)


def _params_view(space, params: dict) -> dict:
    out = {}
    for n, u in zip(space.names, space.units):
        k, v = _deg_view(n, u, params[n])
        out[k] = v
    return out


# == trials ==========================================================================================

trial_app = typer.Typer(
    no_args_is_help=True,
    help="Hardware-in-the-loop gait optimisation in the pool (Nelder-Mead, one trial at a time, SQLite store).",
)

StoreOption = Annotated[Path, typer.Option("--store", help="The study's SQLite file (FILE.db).")]


@trial_app.command("new")
def trial_new(
    store: StoreOption,
    param: Annotated[
        list[str] | None,
        typer.Option("--param", help="Optimised gait parameter NAME=LO:HI (SI; _deg names in degrees). Default: the paper's four "
                     "(theta_offset_deg=0:90, theta_max_deg=0:90, period=0.25:5, duty=0.15:0.85).", metavar="NAME=LO:HI"),
    ] = None,
    x0: Annotated[list[str] | None, typer.Option("--x0", help="First trial NAME=VALUE (default the centre of the bounds).", metavar="NAME=VALUE")] = None,
    objective: Annotated[str, typer.Option("--objective", help="What is measured after each trial.")] = "forward_displacement_m",
    unit: Annotated[str, typer.Option("--unit", help="Unit of the measured objective.")] = "m",
    direction: Annotated[str, typer.Option("--direction", help="max or min.")] = "max",
    step: Annotated[float, typer.Option("--step", help="Initial simplex edge, fraction of each range.")] = 0.25,
    xatol: Annotated[float, typer.Option("--xatol", help="Converged when the simplex is smaller than this (fraction of each range).")] = 0.02,
    fatol: Annotated[float, typer.Option("--fatol", help="... and its values differ by less than this (objective unit).")] = 0.01,
    max_trials: Annotated[int, typer.Option("--max-trials", help="Stop after this many trials.")] = 60,
    gait: GaitOption = "rowing",
    name: Annotated[str, typer.Option("--name", help="Name of the study.")] = "",
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace an existing store.")] = False,
    json_out: JsonFlag = False,
) -> None:
    """Create a study: parameters, bounds, objective (nothing is run)."""
    from ...optimize import TrialStore
    from .model import base_gait, base_params, parse_bounds, parse_point

    g = base_gait(gait)
    p = base_params("trident")
    specs = param or ["theta_offset_deg=0:90", "theta_max_deg=0:90", "period=0.25:5", "duty=0.15:0.85"]
    space, targets = parse_bounds(specs, g, p)
    bad = [t.given for t in targets if t.where != "gait"]
    if bad:
        raise ParameterError(f"--param {bad[0]}: a pool trial can only change the gait ({type(g).__name__} fields)")
    start = parse_point(x0 or [], g, p) if x0 else None
    if start is not None:
        start = {**dict(zip(space.names, space.centre())), **start}
    st = TrialStore.create(
        store,
        space,
        objective=objective,
        objective_unit=unit,
        direction=direction,
        x0=start,
        step=step,
        xatol=xatol,
        fatol=fatol,
        max_trials=max_trials,
        name=name,
        metadata={"gait": g.describe_gait(), "gait_preset": gait, "param_specs": specs, "robot": "trident", "trial_protocol": "run 20 s from rest; measure net forward displacement"},
        overwrite=overwrite,
    )
    info = st.status()
    st.close()
    if json_out:
        emit_json(info)
    else:
        err.print(f"created {store}: {len(space.names)} parameters, objective {objective} [{unit}] ({direction}); next: aquarom swim trial ask --store {store}")


@trial_app.command("ask")
def trial_ask(store: StoreOption, json_out: JsonFlag = False) -> None:
    """The next gait to run in the pool (the same one again until it is told)."""
    from ...optimize import TrialStore

    with TrialStore(store) as st:
        a = st.ask()
        status = st.status()
        space = st.space
    if a is None:
        out = {"finished": True, "stop_reason": status["stop_reason"], "best": status["best"], "trials_told": status["trials_told"]}
        if json_out:
            emit_json(out)
        else:
            err.print(f"the study is finished ({status['stop_reason']}) after {status['trials_told']} trials; best: {status['best']}")
        return
    view = _params_view(space, a.params)
    if json_out:
        emit_json({"finished": False, "ask": a.to_dict(), "params_display": view, "trial": a.id})
        return
    print_table(f"trial #{a.id} ({a.kind}{', already asked' if a.reused else ''})", ["parameter", "value"], [[k, v] for k, v in view.items()])
    err.print(f"run it, then: aquarom swim trial tell --store {store} --ask {a.id} VALUE")


@trial_app.command("tell", context_settings={"ignore_unknown_options": True})  # negative VALUEs
def trial_tell(
    store: StoreOption,
    value: Annotated[float | None, typer.Argument(help="The measured objective (its unit: see 'status'); omit with --failed.")] = None,
    ask: Annotated[int | None, typer.Option("--ask", help="Which trial (default: the open one).")] = None,
    failed: Annotated[bool, typer.Option("--failed", help="The trial could not be measured (counts as the worst value).")] = False,
    metric: Annotated[list[str] | None, typer.Option("--metric", help="Another measured quantity NAME=VALUE (kept, not optimised).", metavar="NAME=VALUE")] = None,
    notes: Annotated[str, typer.Option("--notes", help="Free text kept with the trial.")] = "",
    json_out: JsonFlag = False,
) -> None:
    """Record what a trial measured."""
    from ...optimize import TrialStore
    from ...params import parse_assignment

    extra = {}
    for m in metric or []:
        k, v = parse_assignment(m)
        if isinstance(v, str):
            raise ParameterError(f"--metric {m!r}: {v!r} is not a number")
        extra[k] = v
    if failed and value is not None:
        raise ParameterError("give either a measured VALUE or --failed, not both")
    with TrialStore(store) as st:
        t = st.tell(value, ask_id=ask, failed=failed, metrics=extra, notes=notes)
        s = st.status()
    if json_out:
        emit_json({"tell": t.to_dict(), "best": s["best"], "trials_told": s["trials_told"], "finished": s["finished"]})
    else:
        err.print(f"recorded trial #{t.ask_id}: {t.status} {'' if t.value is None else t.value}; {s['trials_told']} told; best {s['best']['value'] if s['best'] else '-'}")


@trial_app.command("status")
def trial_status(store: StoreOption, plot: PlotOption = None, json_out: JsonFlag = False) -> None:
    """The simplex, the best trial so far, convergence (and a convergence plot)."""
    from ...optimize import TrialStore

    with TrialStore(store) as st:
        s = st.status()
        space = st.space
        if plot:
            import matplotlib

            matplotlib.use("Agg")
            ax = st.plot_convergence()
            ax.figure.savefig(plot, dpi=110, bbox_inches="tight")
            s["plot"] = str(plot)
    if json_out:
        emit_json(s)
        return
    rows = []
    for i, v in enumerate(s["simplex"]):
        view = _params_view(space, v["params"])
        rows.append([f"vertex {i}", *view.values(), v["value"] if v["value"] is not None else "-"])
    names = list(_params_view(space, dict(zip(space.names, space.lower))).keys())
    print_table(f"simplex of {store} ({s['trials_told']} trials told, {s['trials_failed']} failed)", ["", *names, s["objective"]], rows)
    if s["best"]:
        err.print(f"best: trial #{s['best']['trial']} {s['objective']} = {s['best']['value']:.4g} {s['objective_unit']} at {_params_view(space, s['best']['params'])}")
    err.print(f"finished: {s['finished']} {s['stop_reason']}; open ask: {s['open_ask']['id'] if s['open_ask'] else 'none'}")


@trial_app.command("export")
def trial_export(store: StoreOption, out: Annotated[Path, typer.Option("--out", help="CSV file to write.")], json_out: JsonFlag = False) -> None:
    """Write the full history (every ask and tell) as CSV."""
    from ...optimize import TrialStore

    with TrialStore(store) as st:
        path = st.export_csv(out)
        n = len(st.history())
    if json_out:
        emit_json({"out": str(path), "rows": n})
    else:
        err.print(f"wrote {n} trials to {path}")


@trial_app.command("rehearse")
def trial_rehearse(
    store: StoreOption,
    trials: Annotated[int, typer.Option("--trials", help="Trials to run now (ask, simulate, tell each).")] = 36,
    model: ModelOption = "sc",
    noise_m: Annotated[float, typer.Option("--noise-m", help="Measurement noise, standard deviation [m].")] = 0.01,
    speed_factor: Annotated[float, typer.Option("--speed-factor", help="Robot / model displacement.")] = 1.0,
    duration_s: Annotated[float, typer.Option("--duration-s", help="Length of each trial from rest [s].")] = 20.0,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the measurement noise.")] = 0,
    axis_deg: Annotated[float | None, typer.Option("--axis-deg", help="The pool's forward direction, deg CCW from the middle link (default: where the study's gait preset travels).")] = None,
    json_out: JsonFlag = False,
) -> None:
    """Rehearse the procedure in a simulated pool (a model plus measurement noise)."""
    from ...optimize import TrialStore
    from .model import base_gait
    from .pool import SimulatedPool

    if trials < 1:
        raise ParameterError(f"--trials {trials} must be >= 1")
    with TrialStore(store) as st:
        g = base_gait(st.metadata.get("gait_preset", "rowing"))
        unknown = [n for n in st.space.names if not hasattr(g, n)]
        if unknown:
            raise ParameterError(f"{store}: the study's parameter {unknown[0]!r} is not a field of the gait {type(g).__name__}")
        pool = SimulatedPool(gait=g, model=model, duration_s=duration_s, noise_m=noise_m, speed_factor=speed_factor, seed=seed, axis_deg=axis_deg)
        done = 0
        with progress("pool trials", total=trials, enabled=not json_out) as advance:
            for _ in range(trials):
                a = st.ask()
                if a is None:
                    break
                r = pool.run(a.params, trial=a.id)
                if r["status"] == "success":
                    st.tell(r["value"], ask_id=a.id, metrics={"model_value": r["model_value"], "noise": r["noise"]}, notes=f"simulated pool ({model})")
                else:
                    st.tell(ask_id=a.id, failed=True, notes=r["message"][:500])
                done += 1
                advance(1)
        s = st.status()
    if json_out:
        emit_json({"trials_run": done, **s})
    else:
        err.print(f"ran {done} simulated trials; {s['trials_told']} told; best {s['best']}")


# == sweep ===========================================================================================


def sweep_cmd(
    vary: Annotated[list[str], typer.Option("--vary", help="NAME=LO:HI:N, NAME=log:LO:HI:N or NAME=A,B,C (gait fields, then robot parameters; _deg names in degrees). Repeatable.", metavar="NAME=VALUES")],
    out: Annotated[Path, typer.Option("--out", help="Result file: .nc (NetCDF) or .zarr.")],
    gait: GaitOption = "rowing",
    gait_set: GaitSetOption = None,
    robot: RobotOption = "trident",
    set_: SetOption = None,
    model: ModelOption = "sc",
    strokes: Annotated[int, typer.Option("--strokes", help="Strokes simulated from rest per point.")] = 10,
    metric: Annotated[list[str] | None, typer.Option("--metric", help="Metrics to keep (default: all).")] = None,
    store: Annotated[Path | None, typer.Option("--store", help="Chunk directory for resuming (default OUT.parts).")] = None,
    executor: Annotated[str, typer.Option("--executor", help="auto, serial, threads, processes, dask.")] = "auto",
    workers: Annotated[int | None, typer.Option("--workers", help="Local workers / threads (default: all cores).")] = None,
    scheduler: Annotated[str | None, typer.Option("--scheduler", help="Dask scheduler address tcp://host:port.")] = None,
    chunk_size: Annotated[int, typer.Option("--chunk-size", help="Points per stored chunk.")] = 200,
    max_memory: Annotated[str | None, typer.Option("--max-memory", help="Refuse grids whose result needs more (e.g. 2G).")] = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace OUT if it exists.")] = False,
    keep_store: Annotated[bool, typer.Option("--keep-store", help="Keep the chunk directory after success.")] = False,
    plot: PlotOption = None,
    plot_metric: Annotated[str, typer.Option("--plot-metric", help="Metric of the heat map.")] = "mean_speed_m_s",
    json_out: JsonFlag = False,
) -> None:
    """Sweep a gait/model parameter grid; every metric and a status per point, resumable."""
    from ...sweeps import Axis, Grid, Sweep, SweepInterrupted, check_memory, check_output_path, parse_vary, save_dataset
    from ...sweeps.grid import parse_bytes
    from .model import SwimEvaluator, base_gait, base_params, metric_names, metric_unit, resolve

    out = check_output_path(out, overwrite=overwrite)
    g = base_gait(gait, gait_set or [])
    p = base_params(robot, set_ or [])
    axes, targets = [], []
    for spec in vary:
        name, values = parse_vary(spec)
        t = resolve(name, g, p)
        si = t.to_si(values)
        t.check_range(float(si.min()), float(si.max()))
        if t.name in [a.name for a in axes]:
            raise ParameterError(f"--vary: {t.name} is given twice")
        axes.append(Axis(t.name, si, t.unit, t.spec.doc, spec=spec))
        targets.append(t)
    grid = Grid(tuple(axes))
    all_metrics = metric_names()
    metrics = list(metric or all_metrics)
    unknown = [m for m in metrics if m not in all_metrics]
    if unknown:
        raise ParameterError(f"--metric {unknown[0]!r} is not a swimmer metric; metrics: {', '.join(all_metrics)}")
    limit = parse_bytes(max_memory) if max_memory else None
    check_memory(grid, len(metrics), limit)
    if model not in ("sc", "pf"):
        raise ParameterError(f"--model {model!r} must be sc or pf")
    kind = executor
    if kind == "auto" and not scheduler:
        # chunks on a thread pool, one compiled (GIL-free) batch per chunk and thread: long and
        # short simulations (period 0.25 s vs 5 s) balance dynamically, with no barrier per chunk
        kind = "threads"
    ev = SwimEvaluator(g, p, tuple(targets), model=model, strokes=strokes, threads=workers if kind == "serial" else 1)
    sub = _SubsetEvaluator(ev, tuple(metrics))
    sw = Sweep(
        grid,
        evaluate=sub,
        metrics=metrics,
        metric_units={m: metric_unit(m) for m in metrics},
        inputs=ev.describe(),
        attrs={"title": f"aquarom swimmer sweep ({model.upper()} model, {strokes} strokes from rest)", "command": "aquarom " + " ".join(sys.argv[1:])},
        chunk_size=chunk_size,
    )
    store = store or out.with_name(out.name + ".parts")
    state = {"done": 0}
    with progress(f"sweep {grid.size:,} points", total=grid.size, enabled=not json_out) as advance:

        def on(pr):
            delta = pr.done - state["done"]
            state["done"] = pr.done
            advance(delta, f"sweep ({pr.failed:,} failed)")

        try:
            ds = sw.run(store, executor=kind, workers=workers, scheduler=scheduler, progress=on, memory_limit=limit)
        except SweepInterrupted as exc:
            err.print(str(exc))
            raise typer.Exit(130) from None
    save_dataset(ds, out)
    if not keep_store:
        shutil.rmtree(store, ignore_errors=True)
    summary = {
        "out": str(out),
        "points": int(ds.attrs["n_points"]),
        "success": int(ds.attrs["n_success"]),
        "failed": int(ds.attrs["n_failed"]),
        "axes": {a.name: {"n": a.size, "min": float(a.values.min()), "max": float(a.values.max()), "unit": a.unit, "vary": a.spec} for a in grid.axes},
        "metrics": metrics,
        "run": __import__("json").loads(ds.attrs.get("run_json", "{}")),
    }
    if plot and len(grid.axes) >= 2:
        _sweep_plot(ds, plot_metric, plot)
        summary["plot"] = str(plot)
    if plot_metric in metrics:
        v = ds[plot_metric].where(ds["status"] == 1)
        if bool(v.notnull().any()):
            idx = v.argmax(...)
            summary["best"] = {"metric": plot_metric, "value": float(v.max()), **{k: float(ds[k].values[i]) for k, i in ((k, int(idx[k])) for k in idx)}}
    if json_out:
        emit_json(summary)
    else:
        err.print(f"wrote {out}: {summary['points']:,} points, {summary['failed']:,} failed")


class _SubsetEvaluator:
    """Keep only the chosen metrics of a swimmer evaluation (picklable)."""

    def __init__(self, ev, metrics):
        self.ev, self.metrics = ev, metrics

    def __call__(self, points):
        m, ok, msg = self.ev(points)
        return {k: m[k] for k in self.metrics}, ok, msg


def _sweep_plot(ds, metric: str, path, *, optimum: dict | None = None, points: list | None = None):
    import matplotlib

    matplotlib.use("Agg")
    from ...sweeps import heatmap

    dims = list(ds["status"].dims)
    fixed = {d: float(ds[d].values[ds.sizes[d] // 2]) for d in dims[2:]}
    scale = {d: 180 / math.pi for d in dims if ds[d].attrs.get("units") == "rad"}
    scale[metric] = 100.0 if metric.endswith("_m_s") else 1.0
    labels = {d: (f"{d} [deg]" if d in scale and d != metric else f"{d} [{ds[d].attrs.get('units', '-')}]") for d in dims}
    if metric.endswith("_m_s"):
        labels[metric] = f"{metric} [cm/s]"
    ax = heatmap(ds, metric, x=dims[1], y=dims[0], fixed=fixed, scale=scale, labels=labels, optimum=optimum, points=points)
    ax.figure.savefig(path, dpi=110, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(ax.figure)


# == optimize =========================================================================================


def optimize_cmd(
    param: Annotated[list[str] | None, typer.Option("--param", help="Optimised NAME=LO:HI (default the paper's four Buehler parameters with Fig. 5's bounds).", metavar="NAME=LO:HI")] = None,
    metric: Annotated[str, typer.Option("--metric", help="Metric to optimise (forward_displacement_m, mean_speed_m_s, heading_change_rad, cost_of_transport, ...).")] = "mean_speed_m_s",
    direction: Annotated[str, typer.Option("--direction", help="max or min.")] = "max",
    method: Annotated[str, typer.Option("--method", help="nelder-mead or cma-es.")] = "nelder-mead",
    starts: Annotated[int, typer.Option("--starts", help="Number of starts (multi-start).")] = 1,
    x0: Annotated[list[str] | None, typer.Option("--x0", help="Start NAME=VALUE (default the centre).", metavar="NAME=VALUE")] = None,
    max_evals: Annotated[int, typer.Option("--max-evals", help="Most evaluations per start.")] = 400,
    seed: Annotated[int, typer.Option("--seed", help="Seed (multi-start sample, CMA-ES).")] = 0,
    gait: GaitOption = "rowing",
    gait_set: GaitSetOption = None,
    robot: RobotOption = "trident",
    set_: SetOption = None,
    model: ModelOption = "sc",
    strokes: Annotated[int, typer.Option("--strokes", help="Strokes simulated from rest per evaluation.")] = 10,
    journal: Annotated[Path | None, typer.Option("--journal", help="JSON-lines file recording every round (resumable).")] = None,
    sweep: Annotated[Path | None, typer.Option("--sweep", help="A sweep file (.nc/.zarr) to overlay the optimum and the history on (with --plot).")] = None,
    plot: PlotOption = None,
    json_out: JsonFlag = False,
) -> None:
    """Optimise a gait on the model (Nelder-Mead as in the paper, or CMA-ES)."""
    from ...optimize import optimize
    from .model import SwimEvaluator, base_gait, base_params, metric_names, parse_bounds, parse_point

    g = base_gait(gait, gait_set or [])
    p = base_params(robot, set_ or [])
    if metric not in metric_names():
        raise ParameterError(f"--metric {metric!r} is not a swimmer metric; metrics: {', '.join(metric_names())}")
    specs = param or ["theta_offset_deg=0:90", "theta_max_deg=0:90", "period=0.25:5", "duty=0.15:0.85"]
    space, targets = parse_bounds(specs, g, p)
    start = parse_point(x0 or [], g, p) if x0 else None
    if start is not None:
        start = {**dict(zip(space.names, space.centre())), **start}
    ev = SwimEvaluator(g, p, targets, model=model, strokes=strokes)
    with progress("optimise", total=None, enabled=not json_out) as advance:
        res = optimize(
            ev, space, metric, direction=direction, method=method, x0=start, starts=starts, seed=seed, max_evals=max_evals, journal=journal,
            progress=lambda d: advance(0, f"optimise: {d['evals']} evals, best {d['best']:.4g}"),
        )
    d = res.to_dict()
    d["x_display"] = _params_view(space, res.x)
    if plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        if sweep is not None:
            from ...sweeps import open_dataset

            ds = open_dataset(sweep)
            dims = list(ds["status"].dims)
            if not set(dims[:2]) <= set(space.names) and metric in ds:
                raise ParameterError(f"--sweep {sweep}: its axes {dims} are not optimised parameters {list(space.names)}")
            pts = [dict(r) for _, r in res.history[list(space.names)].iterrows()]
            _sweep_plot(ds, metric, plot, optimum=res.x, points=pts)
        else:
            ax = res.plot_convergence(title=f"{method} on the {model.upper()} model")
            ax.figure.savefig(plot, dpi=110, bbox_inches="tight")
            plt.close(ax.figure)
        d["plot"] = str(plot)
    if json_out:
        emit_json(d)
    else:
        print_table(f"{method}: {metric} ({direction}) = {res.value:.4g} after {res.n_evals} evaluations ({res.stop_reason})", ["parameter", "value"], [[k, v] for k, v in d["x_display"].items()])


# == compare ===========================================================================================


def compare_cmd(
    recording: Annotated[Path, typer.Argument(help="Pose recording of the middle link (CSV, Parquet or a Vicon-style CSV export).")],
    model: ModelOption = "sc",
    gait: GaitOption = "rowing",
    gait_set: GaitSetOption = None,
    robot: RobotOption = "trident",
    set_: SetOption = None,
    t0: Annotated[float | None, typer.Option("--t0", help="When the gait started in the recording [s] (default its first sample).")] = None,
    strokes: Annotated[int | None, typer.Option("--strokes", help="Strokes to compare (default all complete ones).")] = None,
    skip: Annotated[int, typer.Option("--skip", help="Leave out the first SKIP strokes (start-up).")] = 0,
    max_gap_s: Annotated[float, typer.Option("--max-gap-s", help="Fill gaps and dropouts up to this long [s].")] = 0.1,
    axis_deg: Annotated[float | None, typer.Option("--axis-deg", help="Forward axis, deg CCW from the middle link at each stroke's start (default: the model's direction of travel).")] = None,
    plot: PlotOption = None,
    json_out: JsonFlag = False,
) -> None:
    """Compare a pool recording with a model stroke by stroke (mean ± σ, yaw, speed ratio, fit)."""
    from .compare import compare_recording
    from .mocap import load_recording, plot_comparison
    from .model import base_gait, base_params

    if model not in ("sc", "pf"):
        raise ParameterError(f"--model {model!r} must be sc or pf")
    rec = load_recording(recording)
    g = base_gait(gait, gait_set or [])
    p = base_params(robot, set_ or [])
    cmp = compare_recording(rec, p, g, model=model, t0=t0, strokes=strokes, skip=skip, max_gap_s=max_gap_s, axis=None if axis_deg is None else math.radians(axis_deg))
    d = cmp.to_dict()
    if plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig = plot_comparison(cmp, title=f"{recording.name} vs {model.upper()} model: speed ratio model/robot {cmp.speed_ratio:.2f}", path=plot)
        plt.close(fig)
        d["plot"] = str(plot)
    if json_out:
        emit_json(d)
        return
    rep = d["info"]["recording_report"]
    err.print(
        f"{recording}: {rep['n_samples']} samples at {rep['nominal_rate_hz']:.4g} Hz, {rep['n_dropouts']} dropouts, "
        f"{rep['n_gaps']} gaps ({rep['missing_frames']} frames), {rep['filled']} points filled, {rep['unfilled']} left missing"
    )
    rows = [[c, f.get("fit_percent"), f.get("rmse"), f.get("robot_net_mean"), f.get("model_net_mean"), f.get("unit")] for c, f in cmp.fit.items()]
    print_table(f"strokes {d['info']['strokes_compared']}: speed ratio model/robot {cmp.speed_ratio:.3g}", ["channel", "fit %", "rmse", "robot net/stroke", "model net/stroke", "unit"], rows)


def mount(app: typer.Typer) -> None:
    """Add ``trial``, ``sweep``, ``optimize`` and ``compare`` to a Typer app (the swimmer's ``aquarom swim``)."""
    app.add_typer(trial_app, name="trial", help="Hardware-in-the-loop Nelder-Mead in the pool: new, ask, tell, status, export, rehearse.")
    app.command("sweep")(sweep_cmd)
    app.command("optimize")(optimize_cmd)
    app.command("compare")(compare_cmd)
