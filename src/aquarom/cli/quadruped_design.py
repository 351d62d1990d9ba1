"""``aquarom quadruped sweep|optimize``: gait and actuator design on the multibody model.

The quadruped's counterparts of ``aquarom swimmer sweep|optimize`` (same option names where they mean the
same), over the batch evaluator :class:`aquarom.quadruped.multibody.design.GaitDesign`: the sweep is
durable (a chunk store next to ``--out``; running the same command again resumes it, recomputing
nothing), runs on local processes or a Dask cluster (``--executor dask --scheduler tcp://...``); the
optimisation keeps a JSON-lines ``--journal`` (resumable). Both can write the requirements file of their
best point (``--requirements FILE``, schema ``aquarom.quadruped.requirements/1``), which
``aquarom quadruped actuator size --requirements FILE`` sizes against the motor catalogue.

This is the CLI layer (it imports :mod:`aquarom.sweeps`, above the families); the library never imports it.
"""

from __future__ import annotations

import json
import math
import shutil
import sys
import warnings
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from ..console import (
    JsonFlag,
    KeepStoreOption,
    MaxMemoryOption,
    OverwriteOption,
    SchedulerOption,
    SweepOutOption,
    SweepStoreOption,
    check_sweep_store,
    emit_json,
    err,
    output_option,
    print_table,
    progress,
)
from ..errors import AquaromWarning, ParameterError
from ..jsonutil import write_json_atomic
from ..optimize import Space, optimize
from ..optimize.driver import check_journal
from ..params import preset_key
from ..quadruped.actuator import MOTOR_PRESETS, GearboxParams
from ..quadruped.gait import GAITS
from ..quadruped.multibody.design import DEFAULT_POINT, METRICS, VARIABLES, GaitDesign, check_value, metric_unit
from ..quadruped.multibody.params import StepOptions
from ..quadruped.multibody.results import QuadrupedResult
from ..quadruped.multibody.sim import simulate
from ..quadruped.soil import SOIL_PRESETS
from ..results import Reason
from ..sweeps import (
    Axis,
    Grid,
    Sweep,
    SweepInterrupted,
    SweepProgress,
    check_memory,
    check_output_path,
    failures,
    parse_bytes,
    parse_values,
    save_dataset,
    warning_counts,
)

__all__ = ["sweep_cmd", "optimize_cmd", "mount", "write_requirements"]

GaitTypeOption = Annotated[
    str, typer.Option("--gait", help=f"Gait type where not varied ({', '.join(GAITS.names())}).")
]
SoilOption = Annotated[
    str, typer.Option("--soil", help=f"Soil preset where not varied ({', '.join(SOIL_PRESETS.names())}).")
]
BaseOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        help="Base value NAME=VALUE of a design variable where not varied (stride, lift [m], duty [-], speed [m/s], phase_lf ... [cycle]).",
        metavar="NAME=VALUE",
    ),
]
CyclesOption = Annotated[int, typer.Option("--cycles", help="Gait cycles measured after the ramp per point.", min=1)]
DtOption = Annotated[float, typer.Option("--dt", help="Step size [s].")]
MotorOption = Annotated[str, typer.Option("--motor", help="Motor preset the design point is checked against.")]
StagesOption = Annotated[int, typer.Option("--stages", help="Gearbox stages of the checked actuator.", min=1)]
StageRatioOption = Annotated[float, typer.Option("--stage-ratio", help="Reduction of one stage.")]
TargetOption = Annotated[
    float | None,
    typer.Option("--target-speed", help="Speed the design must reach [m/s] (default each point's commanded speed)."),
]
BearingOption = Annotated[
    str, typer.Option("--bearing", help="report (bearing ratio as a metric) or fail (bearing_limit failures).")
]
RequirementsOut = Annotated[
    Path | None,
    output_option(
        "--requirements",
        help="Write the best point's requirements JSON (for 'aquarom quadruped actuator size --requirements').",
        suffixes=(".json",),
    ),
]


def _say(message: str) -> None:
    err.print(message, markup=False, highlight=False)


def _failures_text(by_cause: dict[str, int]) -> str:
    return f" ({', '.join(f'{k} {v}' for k, v in by_cause.items())})" if by_cause else ""


def _base(gait: str, soil: str, sets: list[str] | None) -> dict[str, Any]:
    GAITS[gait]
    SOIL_PRESETS[soil]
    base: dict[str, Any] = {**DEFAULT_POINT, "gait": preset_key(gait), "soil": preset_key(soil)}
    for text in sets or []:
        name, sep, value = text.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ParameterError(f"--set {text!r}: expected NAME=VALUE, e.g. stride=0.06")
        if name in ("gait", "soil"):
            raise ParameterError(f"--set {name}: give the {name} with --{name}")
        try:
            v = float(value)
        except ValueError:
            raise ParameterError(f"--set {text!r}: {value.strip()!r} is not a number") from None
        try:
            base[name] = check_value(name, v)
        except ParameterError as exc:
            raise ParameterError(f"--set {text}: {exc}") from None
    return base


def _evaluator(
    base: dict[str, Any],
    *,
    gaits: tuple[str, ...] | None = None,
    soils: tuple[str, ...] | None = None,
    cycles: int,
    dt: float,
    motor: str,
    stages: int,
    stage_ratio: float,
    target_speed: float | None,
    bearing: str,
    workers: int = 1,
) -> GaitDesign:
    kw: dict[str, Any] = {}
    if gaits is not None:
        kw["gaits"] = gaits
    if soils is not None:
        kw["soils"] = soils
    return GaitDesign(
        base=base,
        cycles=cycles,
        solver=StepOptions(dt=dt),
        motor=MOTOR_PRESETS[motor],
        gearbox=GearboxParams(stage_ratio=stage_ratio, stages=stages),
        target_speed=target_speed,
        bearing=bearing,
        workers=workers,
        **kw,
    )


def _parse_axis(spec: str) -> tuple[str, np.ndarray | tuple[str, ...]]:
    """``--vary NAME=VALUES``: numbers (checked against the variable's range) or, for gait/soil, names."""
    if "=" not in spec:
        raise ParameterError(f"--vary {spec!r}: expected NAME=VALUES, e.g. stride=0.04:0.12:5 or soil=firm-mud,silt")
    name, _, text = spec.partition("=")
    name = name.strip()
    if name not in VARIABLES:
        raise ParameterError(f"--vary {spec}: {name!r} is not a design variable; variables: {', '.join(VARIABLES)}")
    if name in ("gait", "soil"):
        reg = GAITS if name == "gait" else SOIL_PRESETS
        names = [t.strip() for t in text.split(",") if t.strip()]
        if not names:
            raise ParameterError(f"--vary {spec}: no {name} names given (e.g. {name}={reg.names()[0]})")
        for n in names:
            try:
                reg[n]
            except ParameterError as exc:
                raise ParameterError(f"--vary {spec}: {exc}") from None
        keys = tuple(preset_key(n) for n in names)
        if len(set(keys)) != len(keys):
            raise ParameterError(f"--vary {spec}: a {name} is given twice")
        return name, keys
    values = parse_values(text, name)
    for v in (float(values.min()), float(values.max())):
        try:
            check_value(name, v)
        except ParameterError as exc:
            raise ParameterError(f"--vary {spec}: {exc}") from None
    return name, values


def write_requirements(ev: GaitDesign, point: dict[str, Any], path: Path) -> dict[str, Any]:
    """Re-run ``point`` [SI unit of each variable] with ``ev``'s settings and write its requirements JSON to ``path``.

    Returns the design block. The file is the :class:`~aquarom.quadruped.multibody.Envelope`'s
    (schema ``aquarom.quadruped.requirements/1``) with the design point under ``source.design``.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AquaromWarning)
        res = simulate(**ev.run_kwargs(point))
    res.raise_for_status()
    assert isinstance(res, QuadrupedResult)
    env = res.envelope()
    doc = env.to_dict()
    doc["source"] = {**doc["source"], "design": {**ev.point_values(point), "evaluator": ev.describe()}}
    write_json_atomic(path, doc)
    return dict(env.design())


def _display_point(ev: GaitDesign, point: dict[str, float]) -> dict[str, Any]:
    return {k: (ev._name(k, v) if k in ("gait", "soil") else v) for k, v in point.items()}


# == sweep ===========================================================================================
def sweep_cmd(
    vary: Annotated[
        list[str],
        typer.Option(
            "--vary",
            help="NAME=LO:HI:N, NAME=log:LO:HI:N or NAME=A,B,C of a design variable (stride, lift [m], duty [-], "
            "speed [m/s], phase_lf ... [cycle]; gait=walk,trot and soil=firm-mud,silt by name). Repeatable.",
            metavar="NAME=VALUES",
        ),
    ],
    out: SweepOutOption,
    gait: GaitTypeOption = "walk",
    soil: SoilOption = "firm-mud",
    set_: BaseOption = None,
    cycles: CyclesOption = 2,
    dt: DtOption = 1e-3,
    motor: MotorOption = "bluerobotics-table4",
    stages: StagesOption = 3,
    stage_ratio: StageRatioOption = 6.0,
    target_speed: TargetOption = None,
    bearing: BearingOption = "report",
    metric: Annotated[list[str] | None, typer.Option("--metric", help="Metrics to keep (default: all).")] = None,
    store: SweepStoreOption = None,
    executor: Annotated[
        str, typer.Option("--executor", help="auto (local processes), serial, threads, processes, dask.")
    ] = "auto",
    workers: Annotated[int | None, typer.Option("--workers", help="Local workers (default: all cores).")] = None,
    scheduler: SchedulerOption = None,
    chunk_size: Annotated[int, typer.Option("--chunk-size", help="Points per stored chunk.", min=1)] = 2,
    max_memory: MaxMemoryOption = None,
    overwrite: OverwriteOption = False,
    keep_store: KeepStoreOption = False,
    best_metric: Annotated[
        str, typer.Option("--best-metric", help="Metric minimised to pick the best point.")
    ] = "design_cost_w",
    requirements: RequirementsOut = None,
    json_out: JsonFlag = False,
) -> None:
    """Sweep gait design variables on the multibody model; every metric and a failure reason per point, resumable."""
    out = check_output_path(out, overwrite=overwrite)
    base = _base(gait, soil, set_)
    axes: list[Axis] = []
    cats: dict[str, tuple[str, ...]] = {}
    for spec in vary:
        name, values = _parse_axis(spec)
        if name in [a.name for a in axes]:
            raise ParameterError(f"--vary: {name} is given twice")
        if isinstance(values, tuple):
            cats[name] = values
            axes.append(
                Axis(name, np.arange(len(values), dtype=float), "-", f"index into {', '.join(values)}", spec=spec)
            )
        else:
            axes.append(Axis(name, values, VARIABLES[name].unit, VARIABLES[name].doc, spec=spec))
    grid = Grid(tuple(axes))
    metrics = list(metric or METRICS)
    unknown = [m for m in metrics if m not in METRICS]
    if unknown:
        raise ParameterError(f"--metric {unknown[0]!r} is not a design metric; metrics: {', '.join(METRICS)}")
    if best_metric not in METRICS:
        raise ParameterError(f"--best-metric {best_metric!r} is not a design metric; metrics: {', '.join(METRICS)}")
    limit = parse_bytes(max_memory) if max_memory else None
    check_memory(grid, len(metrics), limit)
    ev = _evaluator(
        base,
        gaits=cats.get("gait"),
        soils=cats.get("soil"),
        cycles=cycles,
        dt=dt,
        motor=motor,
        stages=stages,
        stage_ratio=stage_ratio,
        target_speed=target_speed,
        bearing=bearing,
    )
    kind = "processes" if executor == "auto" and not scheduler else executor  # the fused loop holds the GIL
    sw = Sweep(
        grid,
        evaluate=ev,
        metrics=metrics,
        metric_units={m: metric_unit(m) for m in metrics},
        inputs=ev.describe(),
        attrs={
            "title": f"aquarom quadruped sweep (multibody, {cycles} gait cycles per point)",
            "command": "aquarom " + " ".join(sys.argv[1:]),
            "categories_json": json.dumps(cats),
        },
        chunk_size=chunk_size,
    )
    store = check_sweep_store(store or out.with_name(out.name + ".parts"))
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
    summary: dict[str, Any] = {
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
                **({"names": list(cats[a.name])} if a.name in cats else {}),
            }
            for a in grid.axes
        },
        "metrics": metrics,
        "run": json.loads(ds.attrs.get("run_json", "{}")),
        # each point's warnings stay in OUT's ``warnings`` variable; here: points per distinct warning
        "warned": int(np.count_nonzero(ds["warnings"].values != "")) if "warnings" in ds else 0,
        "warnings": warning_counts(ds),
    }
    if best_metric in metrics:
        v = ds[best_metric].where(ds["reason"] == Reason.SUCCESS)
        if bool(v.notnull().any()):
            idx = v.argmin(...)
            point = {k: float(ds[k].values[int(i)]) for k, i in idx.items()}
            summary["best"] = {
                "metric": best_metric,
                "value": float(v.min()),
                "point": _display_point(ev, point),
            }
            if requirements is not None:
                summary["best"]["design"] = write_requirements(ev, point, requirements)
                summary["requirements"] = str(requirements)
    if requirements is not None and "requirements" not in summary:
        raise ParameterError(f"--requirements {requirements}: no successful point with a finite {best_metric}")
    if json_out:
        emit_json(summary)
    else:
        _say(
            f"wrote {out}: {summary['points']:,} points, {summary['failed']:,} failed{_failures_text(summary['failures'])}"
        )
        for text, k in list(summary["warnings"].items())[:5]:
            _say(f"warning: {k:,} of {summary['points']:,} points: {text} (each point's in {out}, variable 'warnings')")
        if "best" in summary:
            _say(f"best {best_metric} = {summary['best']['value']:.4g} at {summary['best']['point']}")


# == optimize =========================================================================================
def _parse_bounds(specs: list[str]) -> Space:
    bounds: dict[str, tuple[float, float]] = {}
    for text in specs:
        name, sep, rng = text.partition("=")
        name = name.strip()
        parts = rng.split(":")
        if not sep or len(parts) != 2:
            raise ParameterError(f"--param {text!r}: expected NAME=LO:HI, e.g. stride=0.04:0.12")
        if name not in VARIABLES or VARIABLES[name].categorical:
            cont = [k for k, v in VARIABLES.items() if not v.categorical]
            raise ParameterError(f"--param {text}: {name!r} is not a continuous design variable ({', '.join(cont)})")
        try:
            lo, hi = float(parts[0]), float(parts[1])
        except ValueError:
            raise ParameterError(f"--param {text!r}: LO and HI must be numbers") from None
        for v in (lo, hi):
            try:
                check_value(name, v)
            except ParameterError as exc:
                raise ParameterError(f"--param {text}: {exc}") from None
        if not lo < hi:
            raise ParameterError(f"--param {text}: LO = {lo:g} must be below HI = {hi:g}")
        if name in bounds:
            raise ParameterError(f"--param: {name} is given twice")
        bounds[name] = (lo, hi)
    return Space.from_bounds(bounds)


def optimize_cmd(
    param: Annotated[
        list[str] | None,
        typer.Option(
            "--param",
            help="Optimised NAME=LO:HI (default stride=0.03:0.12, duty=0.5:0.9, speed=TARGET:2*TARGET).",
            metavar="NAME=LO:HI",
        ),
    ] = None,
    metric: Annotated[
        str,
        typer.Option("--metric", help="Metric to optimise (design_cost_w, motor_power_w, cost_of_transport, ...)."),
    ] = "design_cost_w",
    direction: Annotated[str, typer.Option("--direction", help="max or min.")] = "min",
    method: Annotated[str, typer.Option("--method", help="nelder-mead or cma-es.")] = "nelder-mead",
    starts: Annotated[int, typer.Option("--starts", help="Number of starts (multi-start).", min=1)] = 1,
    max_evals: Annotated[int, typer.Option("--max-evals", help="Most evaluations per start [-].", min=1)] = 40,
    seed: Annotated[int, typer.Option("--seed", help="Seed (multi-start sample, CMA-ES).")] = 0,
    gait: GaitTypeOption = "walk",
    soil: SoilOption = "firm-mud",
    set_: BaseOption = None,
    cycles: CyclesOption = 2,
    dt: DtOption = 1e-3,
    motor: MotorOption = "bluerobotics-table4",
    stages: StagesOption = 3,
    stage_ratio: StageRatioOption = 6.0,
    target_speed: Annotated[
        float, typer.Option("--target-speed", help="Speed the design must reach [m/s] (the paper's 0.2).")
    ] = 0.2,
    bearing: BearingOption = "report",
    workers: Annotated[
        int, typer.Option("--workers", help="Worker processes per round (multi-start, CMA-ES).", min=1)
    ] = 1,
    journal: Annotated[
        Path | None, output_option("--journal", help="JSON-lines file recording every round (resumable).")
    ] = None,
    requirements: RequirementsOut = None,
    json_out: JsonFlag = False,
) -> None:
    """Optimise a gait on the multibody model for the smallest motor at a target speed (resumable journal)."""
    base = _base(gait, soil, set_)
    check_value("speed", target_speed)
    if metric not in METRICS:
        raise ParameterError(f"--metric {metric!r} is not a design metric; metrics: {', '.join(METRICS)}")
    hi_speed = min(2 * target_speed, VARIABLES["speed"].hi)
    specs = param or ["stride=0.03:0.12", "duty=0.5:0.9", f"speed={target_speed:g}:{hi_speed:g}"]
    space = _parse_bounds(specs)
    if journal is not None:
        check_journal(journal)
    ev = _evaluator(
        base,
        cycles=cycles,
        dt=dt,
        motor=motor,
        stages=stages,
        stage_ratio=stage_ratio,
        target_speed=target_speed,
        bearing=bearing,
        workers=workers,
    )
    with progress("optimise", total=None, enabled=not json_out) as advance:
        res = optimize(
            ev,
            space,
            metric,
            direction=direction,
            method=method,
            starts=starts,
            seed=seed,
            max_evals=max_evals,
            journal=journal,
            progress=lambda d: advance(0, f"optimise: {d['evals']} evals, best {d['best']:.4g}"),
        )
    d = res.to_dict()
    d["base"] = {k: v for k, v in ev.base.items() if k not in res.x}
    if requirements is not None:
        if not math.isfinite(res.value):
            raise ParameterError(f"--requirements {requirements}: no successful evaluation to size")
        d["design"] = write_requirements(ev, dict(res.x), requirements)
        d["requirements"] = str(requirements)
    if json_out:
        emit_json(d)
    else:
        print_table(
            f"{method}: {metric} ({direction}) = {res.value:.4g} after {res.n_evals} evaluations ({res.stop_reason}); "
            f"{sum(d['failures'].values())} failed{_failures_text(d['failures'])}",
            ["parameter", "value"],
            [[k, v] for k, v in res.x.items()],
        )


def mount(app: typer.Typer) -> None:
    """Add ``sweep`` and ``optimize`` to a Typer app (the quadruped's ``aquarom quadruped``)."""
    app.command("sweep")(sweep_cmd)
    app.command("optimize")(optimize_cmd)
