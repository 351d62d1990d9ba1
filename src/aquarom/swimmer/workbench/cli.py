"""The workbench's commands, mounted under ``aquarom swimmer`` (by :mod:`aquarom.cli`, with :func:`mount`).

Objects (this is the CLI layer: nothing in the library imports this module):

* :data:`trial_app` -- ``aquarom swimmer trial new|ask|tell|amend|retract|history|status|export|rehearse``
* :func:`sweep_cmd` -- ``aquarom swimmer sweep``
* :func:`optimize_cmd` -- ``aquarom swimmer optimize``
* :func:`compare_cmd` -- ``aquarom swimmer compare``
* :func:`~aquarom.swimmer.workbench.models_cli.compare_models_cmd` -- ``aquarom swimmer compare-models``

What a sweep or an optimisation sends to its workers (the evaluator, the chunk job) lives in
the library (:mod:`aquarom.swimmer.workbench.evaluators`, :mod:`aquarom.sweeps.engine`), so a
worker process or a Dask worker needs only the library.

Angles are in degrees at this edge (names ending ``_deg``), everything else SI. Every command
has ``--json``; failures are counted by cause (:class:`aquarom.results.Reason` labels).
"""

from __future__ import annotations

import json
import math
import shutil
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from ...console import JsonFlag, PlotOption, SetOption, emit_json, err, output_option, print_table, progress
from ...dataio import describe_file
from ...errors import ForeignFileError, ParameterError, StoreError
from ...optimize import Space, TrialStore, optimize
from ...optimize.driver import check_journal
from ...params import parse_assignment
from ...plotting import save_figure
from ...results import Reason
from ...sweeps import (
    Axis,
    Grid,
    Sweep,
    SweepInterrupted,
    SweepProgress,
    check_memory,
    check_output_path,
    failures,
    heatmap,
    open_dataset,
    parse_bytes,
    parse_vary,
    save_dataset,
)
from .compare import compare_recording
from .evaluators import SwimEvaluator, metric_names, metric_unit, model_id, short_model
from .mocap import load_recording, plot_comparison
from .model import base_gait, base_params, parse_bounds, parse_point, resolve
from .models_cli import compare_models_cmd
from .polish import sweep_start
from .pool import SimulatedPool

__all__ = ["trial_app", "sweep_cmd", "optimize_cmd", "compare_cmd", "mount"]

#: the paper's four Buehler-clock parameters with Fig. 5's bounds (degrees at the CLI)
PAPER_PARAMS = ["theta_offset_deg=0:90", "theta_max_deg=0:90", "period=0.25:5", "duty=0.15:0.85"]

GaitOption = Annotated[str, typer.Option("--gait", help="Gait preset (rowing, sinusoid, ...).")]
GaitSetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--gait-set",
        help="Change a gait field, KEY=VALUE (SI; names ending _deg in degrees). Repeatable.",
        metavar="KEY=VALUE",
    ),
]
RobotOption = Annotated[str, typer.Option("--robot", help="Robot parameter preset.")]
ModelOption = Annotated[str, typer.Option("--model", help="Fluid model: sc (slender cylinder) or pf (potential flow).")]


def _say(message: str) -> None:
    """A message on stderr, shown literally (units such as ``[m]`` and paths are not markup)."""
    err.print(message, markup=False)


def _failures_text(by_cause: dict[str, int]) -> str:
    return f" ({', '.join(f'{k}: {v:,}' for k, v in by_cause.items())})" if by_cause else ""


def _deg_view(name: str, unit: str, value: float) -> tuple[str, float]:
    return (f"{name}_deg", math.degrees(value)) if unit == "rad" else (name, value)


def _params_view(space: Space, params: dict[str, float]) -> dict[str, float]:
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
NewStoreOption = Annotated[Path, output_option("--store", help="The study's SQLite file to create (FILE.db).")]
SWEEP_SUFFIXES = (".nc", ".zarr")


@trial_app.command("new")
def trial_new(
    store: NewStoreOption,
    param: Annotated[
        list[str] | None,
        typer.Option(
            "--param",
            help="Optimised gait parameter NAME=LO:HI (SI; _deg names in degrees). Default: the paper's four "
            "(theta_offset_deg=0:90, theta_max_deg=0:90, period=0.25:5, duty=0.15:0.85).",
            metavar="NAME=LO:HI",
        ),
    ] = None,
    x0: Annotated[
        list[str] | None,
        typer.Option("--x0", help="First trial NAME=VALUE (default the centre of the bounds).", metavar="NAME=VALUE"),
    ] = None,
    objective: Annotated[
        str, typer.Option("--objective", help="What is measured after each trial.")
    ] = "forward_displacement_m",
    unit: Annotated[str, typer.Option("--unit", help="Unit of the measured objective.")] = "m",
    direction: Annotated[str, typer.Option("--direction", help="max or min.")] = "max",
    step: Annotated[float, typer.Option("--step", help="Initial simplex edge, fraction of each range.")] = 0.25,
    xatol: Annotated[
        float, typer.Option("--xatol", help="Converged when the simplex is smaller than this (fraction of each range).")
    ] = 0.02,
    fatol: Annotated[
        float, typer.Option("--fatol", help="... and its values differ by less than this (objective unit).")
    ] = 0.01,
    max_trials: Annotated[int, typer.Option("--max-trials", help="Stop after this many trials.")] = 60,
    gait: GaitOption = "rowing",
    name: Annotated[str, typer.Option("--name", help="Name of the study.")] = "",
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace an existing store.")] = False,
    json_out: JsonFlag = False,
) -> None:
    """Create a study: parameters, bounds, objective (nothing is run)."""
    st = _new_study(
        store,
        param or PAPER_PARAMS,
        x0,
        objective=objective,
        unit=unit,
        direction=direction,
        step=step,
        xatol=xatol,
        fatol=fatol,
        max_trials=max_trials,
        gait=gait,
        name=name,
        overwrite=overwrite,
    )
    info = st.status()
    st.close()
    if json_out:
        emit_json(info)
    else:
        _say(
            f"created {store}: {len(st.space.names)} parameters, objective {objective} [{unit}] ({direction}); "
            f"next: aquarom swimmer trial ask --store {store}"
        )


def _new_study(
    store: Path,
    specs: list[str],
    x0: list[str] | None = None,
    *,
    objective: str = "forward_displacement_m",
    unit: str = "m",
    direction: str = "max",
    step: float = 0.25,
    xatol: float = 0.02,
    fatol: float = 0.01,
    max_trials: int = 60,
    gait: str = "rowing",
    name: str = "",
    overwrite: bool = False,
) -> TrialStore:
    """The trial store of a new study (``trial new``'s defaults are this function's)."""
    g = base_gait(gait)
    p = base_params("trident")
    space, targets = parse_bounds(specs, g, p)
    bad = [t.given for t in targets if t.where != "gait"]
    if bad:
        raise ParameterError(f"--param {bad[0]}: a pool trial can only change the gait ({type(g).__name__} fields)")
    start = parse_point(x0 or [], g, p) if x0 else None
    if start is not None:
        start = {**dict(zip(space.names, space.centre())), **start}
    return TrialStore.create(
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
        metadata={
            "gait": g.describe_gait(),
            "gait_preset": gait,
            "param_specs": specs,
            "robot": "trident",
            "trial_protocol": "run 20 s from rest; measure net forward displacement",
        },
        overwrite=overwrite,
    )


@trial_app.command("ask")
def trial_ask(store: StoreOption, json_out: JsonFlag = False) -> None:
    """The next gait to run in the pool (the same one again until it is told)."""
    with TrialStore(store) as st:
        a = st.ask()
        status = st.status()
        space = st.space
    if a is None:
        out = {
            "finished": True,
            "stop_reason": status["stop_reason"],
            "best": status["best"],
            "trials_told": status["trials_told"],
        }
        if json_out:
            emit_json(out)
        else:
            _say(
                f"the study is finished ({status['stop_reason']}) after {status['trials_told']} trials; best: {status['best']}"
            )
        return
    view = _params_view(space, a.params)
    if json_out:
        emit_json({"finished": False, "ask": a.to_dict(), "params_display": view, "trial": a.id})
        return
    print_table(
        f"trial #{a.id} ({a.kind}{', already asked' if a.reused else ''})",
        ["parameter", "value"],
        [[k, v] for k, v in view.items()],
    )
    _say(f"run it, then: aquarom swimmer trial tell --store {store} --ask {a.id} VALUE")


ForceOption = Annotated[
    bool,
    typer.Option(
        "--force",
        help="Store a value far outside the plausible range (ten spreads of the earlier trials; a hundred before the third), flagged 'forced'.",
    ),
]
CorrectionReason = Annotated[str, typer.Option("--reason", help="Why the told value is wrong (kept in the history).")]


@trial_app.command("tell", context_settings={"ignore_unknown_options": True})  # negative VALUEs
def trial_tell(
    store: StoreOption,
    value: Annotated[
        float | None, typer.Argument(help="The measured objective (its unit: see 'status'); omit with --failed.")
    ] = None,
    ask: Annotated[int | None, typer.Option("--ask", help="Which trial (default: the open one).")] = None,
    failed: Annotated[
        bool, typer.Option("--failed", help="The trial could not be measured (counts as the worst value).")
    ] = False,
    reason: Annotated[
        str | None,
        typer.Option(
            "--reason",
            help=f"Why it failed (implies --failed): {', '.join(m.label for m in Reason if m is not Reason.SUCCESS)}; default model_error.",
            metavar="REASON",
        ),
    ] = None,
    metric: Annotated[
        list[str] | None,
        typer.Option(
            "--metric", help="Another measured quantity NAME=VALUE (kept, not optimised).", metavar="NAME=VALUE"
        ),
    ] = None,
    notes: Annotated[str, typer.Option("--notes", help="Free text kept with the trial.")] = "",
    force: ForceOption = False,
    json_out: JsonFlag = False,
) -> None:
    """Record what a trial measured (or that it failed, and why)."""
    extra = {}
    for m in metric or []:
        k, v = parse_assignment(m)
        if isinstance(v, str):
            raise ParameterError(f"--metric {m!r}: {v!r} is not a number")
        extra[k] = v
    why = None
    if reason is not None:
        try:
            why = Reason.parse(reason)
        except ValueError as exc:
            raise ParameterError(f"--reason {reason!r}: {exc}") from None
        failed = failed or why is not Reason.SUCCESS
    if failed and value is not None:
        raise ParameterError("give either a measured VALUE or --failed/--reason, not both")
    with TrialStore(store) as st:
        t = st.tell(value, ask_id=ask, failed=failed, metrics=extra, notes=notes, reason=why, force=force)
        s = st.status()
    if json_out:
        emit_json({"tell": t.to_dict(), "best": s["best"], "trials_told": s["trials_told"], "finished": s["finished"]})
    else:
        what = f"{t.value}" if t.value is not None else f"({t.reason})"
        _say(
            f"recorded trial #{t.ask_id}: {t.status} {what}; {s['trials_told']} told; best {s['best']['value'] if s['best'] else '-'}"
        )


@trial_app.command("status")
def trial_status(store: StoreOption, plot: PlotOption = None, json_out: JsonFlag = False) -> None:
    """The simplex, the best trial so far, failures by cause, convergence (and a convergence plot)."""
    with TrialStore(store) as st:
        s = st.status()
        space = st.space
        if plot:
            ax = st.plot_convergence()
            save_figure(ax.figure, plot, dpi=110)
            s["plot"] = str(plot)
    if json_out:
        emit_json(s)
        return
    rows = []
    for i, v in enumerate(s["simplex"]):
        view = _params_view(space, v["params"])
        rows.append([f"vertex {i}", *view.values(), v["value"] if v["value"] is not None else "-"])
    names = list(_params_view(space, dict(zip(space.names, space.lower))).keys())
    print_table(
        f"simplex of {store} ({s['trials_told']} trials told, {s['trials_failed']} failed{_failures_text(s['failures'])})",
        ["", *names, s["objective"]],
        rows,
    )
    if s["best"]:
        _say(
            f"best: trial #{s['best']['trial']} {s['objective']} = {s['best']['value']:.4g} {s['objective_unit']} at {_params_view(space, s['best']['params'])}"
        )
    _say(f"finished: {s['finished']} {s['stop_reason']}; open ask: {s['open_ask']['id'] if s['open_ask'] else 'none'}")


@trial_app.command("amend", context_settings={"ignore_unknown_options": True})  # negative VALUEs
def trial_amend(
    trial: Annotated[int, typer.Argument(help="The told trial to correct (its number, as in 'status').")],
    value: Annotated[float, typer.Argument(help="The corrected measured objective (its unit: see 'status').")],
    store: StoreOption,
    reason: CorrectionReason,
    force: ForceOption = False,
    json_out: JsonFlag = False,
) -> None:
    """Correct a told value (nothing is deleted: 'trial history' keeps every value, time and reason)."""
    with TrialStore(store) as st:
        out = st.amend(trial, value, reason=reason, force=force)
        s = st.status()
    _corrected(store, out, s, f"amended trial #{trial} to {value:g}", json_out)


@trial_app.command("retract")
def trial_retract(
    trial: Annotated[int, typer.Argument(help="The trial that does not count (its number, as in 'status').")],
    store: StoreOption,
    reason: CorrectionReason,
    json_out: JsonFlag = False,
) -> None:
    """Take a told trial out of the study (kept in 'trial history'); an open ask is withdrawn."""
    with TrialStore(store) as st:
        out = st.retract(trial, reason=reason)
        s = st.status()
    what = f"withdrew ask #{trial}" if out["withdrawn"] == trial else f"retracted trial #{trial}"
    _corrected(store, out, s, what, json_out)


def _corrected(store: Path, out: dict[str, Any], s: dict[str, Any], what: str, json_out: bool) -> None:
    if json_out:
        emit_json({**out, "best": s["best"], "trials_told": s["trials_told"], "next_kind": s["next_kind"]})
        return
    gone = out.get("withdrawn")
    extra = f"; open ask #{gone} withdrawn (the optimiser now asks elsewhere)" if gone and gone != out["trial"] else ""
    _say(
        f"{what}{extra}; best {s['best']['value'] if s['best'] else '-'}; "
        f"next: aquarom swimmer trial ask --store {store}"
    )


@trial_app.command("history")
def trial_history(store: StoreOption, json_out: JsonFlag = False) -> None:
    """Every told value and every correction (amend, retract, withdraw), with its time and reason."""
    with TrialStore(store) as st:
        log = st.log()
    rows = log.to_dict(orient="records")
    if json_out:
        emit_json({"store": str(store), "log": rows})
        return
    print_table(
        f"history of {store} ({len(rows)} entries)",
        ["trial", "action", "value", "status", "outcome", "forced", "at", "note / reason"],
        [
            [
                r["trial"],
                r["action"],
                "-" if r["value"] != r["value"] else r["value"],
                r["status"],
                r["outcome"],
                "yes" if r["forced"] else "",
                r["at"],
                r["note"],
            ]
            for r in rows
        ],
    )


@trial_app.command("export")
def trial_export(
    store: StoreOption,
    out: Annotated[Path, output_option("--out", help="CSV file to write.", suffixes=(".csv",))],
    json_out: JsonFlag = False,
) -> None:
    """Write the full history (every ask and tell) as CSV."""
    with TrialStore(store) as st:
        path = st.export_csv(out)
        n = len(st.history())
    if json_out:
        emit_json({"out": str(path), "rows": n})
    else:
        _say(f"wrote {n} trials to {path}")


@trial_app.command("rehearse")
def trial_rehearse(
    store: StoreOption,
    trials: Annotated[int, typer.Option("--trials", help="Trials to run now (ask, simulate, tell each).")] = 36,
    model: ModelOption = "sc",
    noise_m: Annotated[float, typer.Option("--noise-m", help="Measurement noise, standard deviation [m].")] = 0.01,
    speed_factor: Annotated[float, typer.Option("--speed-factor", help="Robot / model displacement.")] = 1.0,
    duration_s: Annotated[float, typer.Option("--duration-s", help="Length of each trial from rest [s].")] = 20.0,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the measurement noise.")] = 0,
    axis_deg: Annotated[
        float | None,
        typer.Option(
            "--axis-deg",
            help="The pool's forward direction, deg CCW from the middle link (default: where the study's gait preset travels).",
        ),
    ] = None,
    json_out: JsonFlag = False,
) -> None:
    """Rehearse the procedure in a simulated pool (a model plus measurement noise).

    A store that does not exist yet is created with ``trial new``'s defaults (the paper's four
    parameters and bounds, 60 trials at most).
    """
    if trials < 1:
        raise ParameterError(f"--trials {trials} must be >= 1")
    short_model(model)
    if not store.exists():
        _new_study(store, PAPER_PARAMS).close()
        _say(f"created {store} with the paper's 4 parameters (as 'aquarom swimmer trial new --store {store}' does)")
    with TrialStore(store) as st:
        g = base_gait(st.metadata.get("gait_preset", "rowing"))
        unknown = [n for n in st.space.names if not hasattr(g, n)]
        if unknown:
            raise ParameterError(
                f"{store}: the study's parameter {unknown[0]!r} is not a field of the gait {type(g).__name__}"
            )
        pool = SimulatedPool(
            gait=g,
            model=model,
            duration_s=duration_s,
            noise_m=noise_m,
            speed_factor=speed_factor,
            seed=seed,
            axis_deg=axis_deg,
        )
        done = 0
        with progress("pool trials", total=trials, enabled=not json_out) as advance:
            for _ in range(trials):
                a = st.ask()
                if a is None:
                    break
                r = pool.run(a.params, trial=a.id)
                if r["status"] == "success":
                    st.tell(
                        r["value"],
                        ask_id=a.id,
                        metrics={"model_value": r["model_value"], "noise": r["noise"]},
                        notes=f"simulated pool ({model_id(model)})",
                    )
                else:
                    st.tell(ask_id=a.id, failed=True, reason=r["reason"], notes=r["message"][:500])
                done += 1
                advance(1)
        s = st.status()
    if json_out:
        emit_json({"trials_run": done, **s})
    else:
        _say(
            f"ran {done} simulated trials; {s['trials_told']} told, {s['trials_failed']} failed{_failures_text(s['failures'])}; best {s['best']}"
        )


# == sweep ===========================================================================================


def sweep_cmd(
    vary: Annotated[
        list[str],
        typer.Option(
            "--vary",
            help="NAME=LO:HI:N, NAME=log:LO:HI:N or NAME=A,B,C (gait fields, then robot parameters; _deg names in degrees). Repeatable.",
            metavar="NAME=VALUES",
        ),
    ],
    out: Annotated[
        Path,
        output_option(
            "--out", help="Result file: .nc (NetCDF) or .zarr.", suffixes=SWEEP_SUFFIXES, directory_suffixes=(".zarr",)
        ),
    ],
    gait: GaitOption = "rowing",
    gait_set: GaitSetOption = None,
    robot: RobotOption = "trident",
    set_: SetOption = None,
    model: ModelOption = "sc",
    strokes: Annotated[int, typer.Option("--strokes", help="Strokes simulated from rest per point.")] = 10,
    metric: Annotated[list[str] | None, typer.Option("--metric", help="Metrics to keep (default: all).")] = None,
    store: Annotated[
        Path | None,
        output_option("--store", help="Chunk directory for resuming (default OUT.parts; created).", kind="dir"),
    ] = None,
    executor: Annotated[str, typer.Option("--executor", help="auto, serial, threads, processes, dask.")] = "auto",
    workers: Annotated[
        int | None, typer.Option("--workers", help="Local workers / threads (default: all cores).")
    ] = None,
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="Dask scheduler address tcp://host:port.")
    ] = None,
    chunk_size: Annotated[int, typer.Option("--chunk-size", help="Points per stored chunk.")] = 200,
    max_memory: Annotated[
        str | None, typer.Option("--max-memory", help="Refuse grids whose result needs more (e.g. 2G).")
    ] = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace OUT if it exists.")] = False,
    keep_store: Annotated[bool, typer.Option("--keep-store", help="Keep the chunk directory after success.")] = False,
    plot: PlotOption = None,
    plot_metric: Annotated[str, typer.Option("--plot-metric", help="Metric of the heat map.")] = "mean_speed_m_s",
    json_out: JsonFlag = False,
) -> None:
    """Sweep a gait/model parameter grid; every metric and a failure reason per point, resumable."""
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
    short_model(model)
    kind = executor
    if kind == "auto" and not scheduler:
        # chunks on a thread pool, one compiled (GIL-free) batch per chunk and thread: long and
        # short simulations (period 0.25 s vs 5 s) balance dynamically, with no barrier per chunk
        kind = "threads"
    ev = SwimEvaluator(g, p, tuple(targets), model=model, strokes=strokes, threads=workers if kind == "serial" else 1)
    sw = Sweep(
        grid,
        evaluate=ev,  # the sweep keeps only `metrics` of what it returns
        metrics=metrics,
        metric_units={m: metric_unit(m) for m in metrics},
        inputs=ev.describe(),
        attrs={
            "title": f"aquarom swimmer sweep ({ev.model_id} model, {strokes} strokes from rest)",
            "command": "aquarom " + " ".join(sys.argv[1:]),
        },
        chunk_size=chunk_size,
    )
    store = store or out.with_name(out.name + ".parts")
    if store.exists() and not store.is_dir():  # identified before the sweep starts (and its progress bar)
        raise ForeignFileError(
            f"--store {store} is {describe_file(store)}, not a sweep chunk store (a directory); choose another --store path"
        )
    if store.is_dir() and any(store.iterdir()) and not (store / "manifest.json").exists():
        raise StoreError(f"--store {store} exists, is not empty and is not a sweep store; choose another directory")
    state = {"done": 0}
    with progress(f"sweep {grid.size:,} points", total=grid.size, enabled=not json_out) as advance:

        def on(pr: SweepProgress) -> None:
            delta = pr.done - state["done"]
            state["done"] = pr.done
            advance(delta, f"sweep ({pr.failed:,} failed{_failures_text(dict(pr.failures))})")

        try:
            ds = sw.run(store, executor=kind, workers=workers, scheduler=scheduler, progress=on, memory_limit=limit)
        except SweepInterrupted as exc:
            _say(str(exc))
            raise typer.Exit(130) from None
    save_dataset(ds, out)
    if not keep_store:
        shutil.rmtree(store, ignore_errors=True)
    summary = {
        "out": str(out),
        "points": int(ds.attrs["n_points"]),
        "success": int(ds.attrs["n_success"]),
        "failed": int(ds.attrs["n_failed"]),
        "failures": failures(ds),
        "axes": {
            a.name: {
                "n": a.size,
                "min": float(a.values.min()),
                "max": float(a.values.max()),
                "unit": a.unit,
                "vary": a.spec,
            }
            for a in grid.axes
        },
        "metrics": metrics,
        "run": json.loads(ds.attrs.get("run_json", "{}")),
    }
    if plot and len(grid.axes) >= 2:
        _sweep_plot(ds, plot_metric, plot)
        summary["plot"] = str(plot)
    if plot_metric in metrics:
        v = ds[plot_metric].where(ds["reason"] == Reason.SUCCESS)
        if bool(v.notnull().any()):
            idx = v.argmax(...)
            summary["best"] = {
                "metric": plot_metric,
                "value": float(v.max()),
                **{k: float(ds[k].values[i]) for k, i in ((k, int(idx[k])) for k in idx)},
            }
    if json_out:
        emit_json(summary)
    else:
        _say(
            f"wrote {out}: {summary['points']:,} points, {summary['failed']:,} failed{_failures_text(summary['failures'])}"
        )


def _sweep_plot(
    ds: Any,
    metric: str,
    path: Path | str,
    *,
    optimum: Any = None,
    points: list[dict[str, float]] | None = None,
) -> None:
    dims = list(ds["status"].dims)
    fixed = {d: float(ds[d].values[ds.sizes[d] // 2]) for d in dims[2:]}
    scale = {d: 180 / math.pi for d in dims if ds[d].attrs.get("units") == "rad"}
    scale[metric] = 100.0 if metric.endswith("_m_s") else 1.0
    labels = {
        d: (f"{d} [deg]" if d in scale and d != metric else f"{d} [{ds[d].attrs.get('units', '-')}]") for d in dims
    }
    if metric.endswith("_m_s"):
        labels[metric] = f"{metric} [cm/s]"
    ax = heatmap(
        ds, metric, x=dims[1], y=dims[0], fixed=fixed, scale=scale, labels=labels, optimum=optimum, points=points
    )
    save_figure(ax.figure, path, dpi=110)


# == optimize =========================================================================================


def optimize_cmd(
    param: Annotated[
        list[str] | None,
        typer.Option(
            "--param",
            help="Optimised NAME=LO:HI (default the paper's four Buehler parameters with Fig. 5's bounds).",
            metavar="NAME=LO:HI",
        ),
    ] = None,
    metric: Annotated[
        str,
        typer.Option(
            "--metric",
            help="Metric to optimise (forward_displacement_m, mean_speed_m_s, heading_change_rad, cost_of_transport, ...).",
        ),
    ] = "mean_speed_m_s",
    direction: Annotated[str, typer.Option("--direction", help="max or min.")] = "max",
    method: Annotated[str, typer.Option("--method", help="nelder-mead or cma-es.")] = "nelder-mead",
    starts: Annotated[int, typer.Option("--starts", help="Number of starts (multi-start).")] = 1,
    x0: Annotated[
        list[str] | None, typer.Option("--x0", help="Start NAME=VALUE (default the centre).", metavar="NAME=VALUE")
    ] = None,
    max_evals: Annotated[int, typer.Option("--max-evals", help="Most evaluations per start [-].")] = 400,
    seed: Annotated[int, typer.Option("--seed", help="Seed (multi-start sample, CMA-ES).")] = 0,
    gait: GaitOption = "rowing",
    gait_set: GaitSetOption = None,
    robot: RobotOption = "trident",
    set_: SetOption = None,
    model: ModelOption = "sc",
    strokes: Annotated[int, typer.Option("--strokes", help="Strokes simulated from rest per evaluation.")] = 10,
    journal: Annotated[
        Path | None, output_option("--journal", help="JSON-lines file recording every round (resumable).")
    ] = None,
    sweep: Annotated[
        Path | None,
        typer.Option(
            "--sweep",
            help="A sweep file (.nc/.zarr) of these parameters: its best grid point is added as a start (so the "
            "result is never worse than the sweep), and with --plot the optimiser's point, the sweep best and the "
            "history are drawn on it.",
        ),
    ] = None,
    plot: PlotOption = None,
    json_out: JsonFlag = False,
) -> None:
    """Optimise a gait on the model (Nelder-Mead as in the paper, or CMA-ES); failed evaluations counted by cause."""
    g = base_gait(gait, gait_set or [])
    p = base_params(robot, set_ or [])
    if metric not in metric_names():
        raise ParameterError(f"--metric {metric!r} is not a swimmer metric; metrics: {', '.join(metric_names())}")
    specs = param or PAPER_PARAMS
    space, targets = parse_bounds(specs, g, p)
    start = parse_point(x0 or [], g, p) if x0 else None
    if start is not None:
        start = {**dict(zip(space.names, space.centre())), **start}
    if journal is not None:
        check_journal(journal)
    ev = SwimEvaluator(g, p, targets, model=model, strokes=strokes)
    extra_starts: list[dict[str, float]] = []
    sweep_best: dict[str, Any] | None = None
    ds = None
    if sweep is not None:  # read and checked before anything is computed
        ds = open_dataset(sweep)
        if metric not in ds.data_vars:
            raise ParameterError(f"--sweep {sweep}: it has no metric {metric!r} (the --metric to optimise)")
        try:
            x_sw, v_sw = sweep_start(ds, space, metric, direction)
        except ParameterError as exc:
            raise ParameterError(f"--sweep {sweep}: {exc}") from None
        extra_starts.append(x_sw)
        sweep_best = {"x": x_sw, "value": v_sw}
    with progress("optimise", total=None, enabled=not json_out) as advance:
        res = optimize(
            ev,
            space,
            metric,
            direction=direction,
            method=method,
            x0=start,
            starts=starts,
            extra_starts=extra_starts,
            seed=seed,
            max_evals=max_evals,
            journal=journal,
            progress=lambda d: advance(0, f"optimise: {d['evals']} evals, best {d['best']:.4g}"),
        )
    d = res.to_dict()
    d["x_display"] = _params_view(space, res.x)
    if sweep_best is not None:
        d["sweep_best"] = sweep_best
    if plot:
        if ds is not None:
            pts = [dict(r) for _, r in res.history[list(space.names)].iterrows()]
            _sweep_plot(ds, metric, plot, optimum=res, points=pts)
        else:
            ax = res.plot_convergence(title=f"{method} on the {model_id(model)} model")
            save_figure(ax.figure, plot, dpi=110)
        d["plot"] = str(plot)
    if json_out:
        emit_json(d)
    else:
        print_table(
            f"{method}: {metric} ({direction}) = {res.value:.4g} after {res.n_evals} evaluations ({res.stop_reason}); "
            f"{sum(d['failures'].values())} failed{_failures_text(d['failures'])}",
            ["parameter", "value"],
            [[k, v] for k, v in d["x_display"].items()],
        )


# == compare ===========================================================================================


def compare_cmd(
    recording: Annotated[
        Path,
        typer.Argument(
            help="Pose recording of the middle link (CSV, Parquet, a Vicon-style CSV, Motive CSV, Qualisys TSV or "
            "C3D export, or a ROS bag with --map)."
        ),
    ],
    map_path: Annotated[
        Path | None,
        typer.Option(
            "--map",
            help="Mapping file (TOML) for a ROS bag: the pose topic and its frame convention (docs/guides/recordings.md).",
        ),
    ] = None,
    body: Annotated[
        str | None,
        typer.Option(
            "--body",
            help="Rigid body of a Motive/Qualisys export holding several (for C3D: two marker labels, back,front).",
        ),
    ] = None,
    model: ModelOption = "sc",
    gait: GaitOption = "rowing",
    gait_set: GaitSetOption = None,
    robot: RobotOption = "trident",
    set_: SetOption = None,
    t0: Annotated[
        float | None,
        typer.Option("--t0", help="When the gait started in the recording [s] (default its first sample)."),
    ] = None,
    strokes: Annotated[
        int | None, typer.Option("--strokes", help="Strokes to compare (default all complete ones).")
    ] = None,
    skip: Annotated[int, typer.Option("--skip", help="Leave out the first SKIP strokes (start-up) [-].")] = 0,
    max_gap_s: Annotated[float, typer.Option("--max-gap-s", help="Fill gaps and dropouts up to this long [s].")] = 0.1,
    axis_deg: Annotated[
        float | None,
        typer.Option(
            "--axis-deg",
            help="Forward axis, deg CCW from the middle link at each stroke's start (default: the model's direction of travel).",
        ),
    ] = None,
    no_plausibility: Annotated[
        bool,
        typer.Option(
            "--no-plausibility-checks",
            help="Accept a recording whose time looks like milliseconds or positions like millimetres (refused by "
            "default, with the evidence).",
        ),
    ] = False,
    plot: PlotOption = None,
    json_out: JsonFlag = False,
) -> None:
    """Compare a pool recording with a model stroke by stroke (mean ± σ, yaw, speed ratio, fit)."""
    short_model(model)
    rec = load_recording(recording, plausibility=not no_plausibility, mapping=map_path, body=body)
    g = base_gait(gait, gait_set or [])
    p = base_params(robot, set_ or [])
    cmp = compare_recording(
        rec,
        p,
        g,
        model=model,
        t0=t0,
        strokes=strokes,
        skip=skip,
        max_gap_s=max_gap_s,
        axis=None if axis_deg is None else math.radians(axis_deg),
    )
    d = cmp.to_dict()
    if plot:
        plot_comparison(
            cmp,
            title=f"{recording.name} vs the {model_id(model)} model: speed ratio model/robot {cmp.speed_ratio:.2f}",
            path=plot,
        )
        d["plot"] = str(plot)
    if json_out:
        emit_json(d)
        return
    rep = d["info"]["recording_report"]
    _say(
        f"{recording}: {rep['n_samples']} samples at {rep['nominal_rate_hz']:.4g} Hz, {rep['n_dropouts']} dropouts, "
        f"{rep['n_gaps']} gaps ({rep['missing_frames']} frames), {rep['filled']} points filled, {rep['unfilled']} left missing"
    )
    rows = [
        [c, f.get("fit_percent"), f.get("rmse"), f.get("robot_net_mean"), f.get("model_net_mean"), f.get("unit")]
        for c, f in cmp.fit.items()
    ]
    print_table(
        f"strokes {d['info']['strokes_compared']}: speed ratio model/robot {cmp.speed_ratio:.3g}",
        ["channel", "fit %", "rmse", "robot net/stroke", "model net/stroke", "unit"],
        rows,
    )


def mount(app: typer.Typer) -> None:
    """Add ``trial``, ``sweep``, ``optimize`` and ``compare`` to a Typer app (the swimmer's ``aquarom swimmer``)."""
    app.add_typer(
        trial_app,
        name="trial",
        help="Hardware-in-the-loop Nelder-Mead in the pool: new, ask, tell, status, export, rehearse.",
    )
    app.command("sweep")(sweep_cmd)
    app.command("optimize")(optimize_cmd)
    app.command("compare")(compare_cmd)
    app.command("compare-models")(compare_models_cmd)
