"""``aquarom swimmer compare-models``: every swimmer model side by side (mounted by
:func:`aquarom.swimmer.workbench.cli.mount`; this is the CLI layer: nothing in the library imports it)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any

import typer

from ...console import JsonFlag, SetOption, emit_json, err, output_option, print_table
from ...errors import ParameterError
from ...sweeps import save_dataset
from ..gaits import GAITS
from .model import base_params
from .models_compare import (
    COMPARED_MODELS,
    FIG5_DUTY,
    FIG5_PERIOD,
    QUANTITY_UNITS,
    compare_models,
    disagreement_map,
    model_names,
    plot_disagreement,
)

__all__ = ["compare_models_cmd"]

_TABLE_SUFFIXES = (".json", ".csv")
_MAP_SUFFIXES = (".nc", ".json")
_FIG_SUFFIXES = (".png", ".pdf", ".svg")


def _floats(name: str, text: str | None) -> list[float] | None:
    """A comma-separated list of finite numbers (``--periods 0.5,1,2``), refused otherwise."""
    if text is None:
        return None
    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ParameterError(f"{name} {text!r}: must be comma-separated numbers, e.g. 0.5,1,2") from None
    if len(vals) < 2 or not all(math.isfinite(v) for v in vals):
        raise ParameterError(f"{name} {text!r}: must be at least two finite numbers, e.g. 0.5,1,2")
    return vals


def _map_json(ds: Any) -> dict[str, Any]:
    def arr(v: Any) -> Any:
        return [[None if not math.isfinite(x) else float(x) for x in row] for row in v]

    return {
        "period_s": [float(v) for v in ds["period"].values],
        "duty": [float(v) for v in ds["duty"].values],
        "models": [str(m) for m in ds["model"].values],
        "speed_m_s": {str(m): arr(ds["speed_m_s"].values[i]) for i, m in enumerate(ds["model"].values)},
        "turn_per_stroke_rad": {
            str(m): arr(ds["turn_per_stroke_rad"].values[i]) for i, m in enumerate(ds["model"].values)
        },
        "speed_difference": {str(p): arr(ds["speed_difference"].values[i]) for i, p in enumerate(ds["pair"].values)},
        "turn_difference": {str(p): arr(ds["turn_difference"].values[i]) for i, p in enumerate(ds["pair"].values)},
        "strokes": int(ds.attrs["strokes"]),
        "speed_floor_m_s": float(ds.attrs["speed_floor_m_s"]),
        "turn_floor_rad": float(ds.attrs["turn_floor_rad"]),
    }


def compare_models_cmd(
    model: Annotated[
        list[str] | None,
        typer.Option(
            "--model",
            help=f"A model to compare (repeatable; default all: {', '.join(m.name for m in COMPARED_MODELS)}).",
        ),
    ] = None,
    gait: Annotated[
        list[str] | None, typer.Option("--gait", help="A gait preset (repeatable; default every preset).")
    ] = None,
    robot: Annotated[str, typer.Option("--robot", help="Robot parameter preset.")] = "trident",
    set_: SetOption = None,
    strokes: Annotated[int, typer.Option("--strokes", help="Strokes per run, from rest [-].")] = 3,
    grid: Annotated[
        int,
        typer.Option(
            "--grid",
            help="Disagreement map over Fig. 5's timing grid with GRID x GRID points (period "
            f"{FIG5_PERIOD[0]:g}-{FIG5_PERIOD[1]:g} s, duty {FIG5_DUTY[0]:g}-{FIG5_DUTY[1]:g}) [-]; 0: no map.",
        ),
    ] = 0,
    periods: Annotated[
        str | None, typer.Option("--periods", help="The map's periods instead, comma-separated [s], e.g. 0.5,1,2.")
    ] = None,
    duties: Annotated[
        str | None, typer.Option("--duties", help="The map's duties instead, comma-separated [-], e.g. 0.2,0.5.")
    ] = None,
    map_strokes: Annotated[int, typer.Option("--map-strokes", help="Strokes per map point [-].")] = 2,
    executor: Annotated[
        str, typer.Option("--executor", help="Map sweep executor: serial, threads, processes or dask.")
    ] = "serial",
    store: Annotated[
        Path | None,
        output_option(
            "--store",
            help="Chunk directory of the map's sweeps, for resuming (created; one folder per model).",
            kind="dir",
        ),
    ] = None,
    out: Annotated[
        Path | None, output_option("--out", help="Write the table (.json or .csv).", suffixes=_TABLE_SUFFIXES)
    ] = None,
    map_out: Annotated[
        Path | None,
        output_option("--map-out", help="Write the disagreement map's data (.nc or .json).", suffixes=_MAP_SUFFIXES),
    ] = None,
    plot: Annotated[
        Path | None,
        output_option(
            "--plot", help="Heat maps of the speed disagreement, one per model pair.", suffixes=_FIG_SUFFIXES
        ),
    ] = None,
    turn_plot: Annotated[
        Path | None,
        output_option("--turn-plot", help="Heat maps of the turn disagreement, one per pair.", suffixes=_FIG_SUFFIXES),
    ] = None,
    json_out: JsonFlag = False,
) -> None:
    """Every swimmer model on every gait preset (speed, drift, turn, torque, work, cost of transport),
    and where they disagree over Fig. 5's timing grid."""
    entries = model_names(list(dict.fromkeys(model)) if model else None)
    P = _floats("--periods", periods)
    D = _floats("--duties", duties)
    wants_map = grid > 0 or P is not None or D is not None
    if grid < 0 or grid == 1:
        raise ParameterError(f"--grid {grid}: must be 0 (no map) or at least 2")
    if (map_out or plot or turn_plot) and not wants_map:
        raise ParameterError("--map-out/--plot/--turn-plot need a map: give --grid N (N >= 2) or --periods/--duties")
    if executor not in ("serial", "threads", "processes", "dask"):
        raise ParameterError(f"--executor {executor!r}: must be serial, threads, processes or dask")
    for name, v in (("--strokes", strokes), ("--map-strokes", map_strokes)):
        if v < 1:
            raise ParameterError(f"{name} {v}: must be at least 1")
    params = base_params(robot, set_ or [])
    names = [m.name for m in entries]
    for g in gait or []:
        GAITS[g]  # unknown preset -> ParameterError before computing
    err.print(f"comparing {', '.join(names)} on {len(gait) if gait else len(GAITS)} gaits ...", markup=False)
    table = compare_models(params, gait or None, models=names, strokes=strokes)
    doc: dict[str, Any] = {"table": table.to_json_dict()}
    if out is not None:
        if out.suffix == ".csv":
            table.to_csv(out)
        else:
            out.write_text(json.dumps(table.to_json_dict(), indent=2, allow_nan=False) + "\n")
        doc["out"] = str(out)
    if wants_map:
        n = grid if grid >= 2 else 6
        err.print(f"disagreement map: {len(names)} models on the Fig. 5 timing grid ...", markup=False)
        ds = disagreement_map(
            params, models=names, periods=P, duties=D, n=n, strokes=map_strokes, store=store, executor=executor
        )
        doc["map"] = _map_json(ds)
        if map_out is not None:
            if map_out.suffix == ".nc":
                save_dataset(ds, map_out)
            else:
                map_out.write_text(json.dumps(doc["map"], indent=2, allow_nan=False) + "\n")
            doc["map_out"] = str(map_out)
        for path, q in ((plot, "speed"), (turn_plot, "turn")):
            if path is not None:
                plot_disagreement(ds, path, q)
                doc[f"{q}_plot"] = str(path)
    if json_out:
        emit_json(doc)
        return
    cols = ["gait", "model", *QUANTITY_UNITS]
    heads = ["gait", "model", *[f"{k} [{u}]" for k, u in QUANTITY_UNITS.items()]]
    rows = [
        [r.get(c) if r["status"] == "success" or c in ("gait", "model") else r["reason"] for c in cols]
        for r in table.rows
    ]
    print_table(f"swimmer models over {strokes} strokes from rest", heads, rows, keep=(0, 1))
    if wants_map:
        m = doc["map"]
        prs = [
            [p, float(max((x for row in v for x in row if x is not None), default=math.nan))]
            for p, v in m["speed_difference"].items()
        ]
        print_table("largest relative speed difference on the Fig. 5 grid", ["pair", "max [-]"], prs)
