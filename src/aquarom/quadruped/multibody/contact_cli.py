"""``aquarom quadruped export-contact``: the soil law as MuJoCo or Drake contact parameters (mounted by
:mod:`aquarom.quadruped.cli`; the export itself is :mod:`.contact_export`)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Annotated

import typer

from ...console import JsonFlag, emit_json, err, output_option
from ...errors import ParameterError, PhysicalLimitWarning
from .contact import resolve_soil
from .contact_export import ENGINES, export_contact, format_table
from .contact_export import compare_walk as _compare_walk
from .params import StepOptions

__all__ = ["export_contact_cmd"]

_FORMATS = {".json": "json", ".urdf": "urdf", ".xml": "xml", ".sdf": "xml", ".mjcf": "xml"}


def export_contact_cmd(
    engine: Annotated[str, typer.Option("--engine", help="Target engine: mujoco or drake.")] = "mujoco",
    soil: Annotated[
        str, typer.Option("--soil", help="Soil preset (firm-mud, soft-clay, silt, loose-sand, dense-sand).")
    ] = "soft-clay",
    load: Annotated[
        float | None,
        typer.Option(
            "--load",
            help="Standing load per foot [N] to linearise at (default: a quarter of the robot's underwater weight).",
        ),
    ] = None,
    dt: Annotated[float, typer.Option("--dt", help="Step the MuJoCo model runs at [s] (stability caps).")] = 1e-3,
    out: Annotated[
        Path | None,
        output_option(
            "--out",
            help="Write to this file (.xml/.mjcf MJCF, .sdf SDFormat, .urdf URDF, .json); default: stdout.",
            suffixes=tuple(_FORMATS),
        ),
    ] = None,
    compare_walk: Annotated[
        bool,
        typer.Option(
            "--compare-walk",
            help="Also walk the walk_demo gait with aquarom's law, MuJoCo's native contact and Drake (at --dt) and "
            "print the side-by-side table on stdout (the export then goes to --out only).",
        ),
    ] = False,
    cycles: Annotated[
        int, typer.Option("--cycles", help="Gait cycles the --compare-walk walk is measured over (>= 1).")
    ] = 2,
    json_out: JsonFlag = False,
) -> None:
    """The soil law linearised at the standing load as MuJoCo solref/solimp/friction pairs or Drake proximity properties."""
    # -- validate before computing
    if engine not in ENGINES:
        raise ParameterError(f"--engine = {engine!r} is not valid: must be one of {', '.join(ENGINES)}")
    law = resolve_soil(soil)
    if load is not None and not load > 0:
        raise ParameterError(f"--load = {load!r} N is not valid: must be > 0")
    if not dt > 0:
        raise ParameterError(f"--dt = {dt!r} s is not valid: must be > 0")
    fmt = _FORMATS[out.suffix.lower()] if out is not None else "xml"
    if fmt == "urdf" and engine != "drake":
        raise ParameterError(f"--out = {str(out)!r}: a .urdf file is for --engine drake (MuJoCo reads .xml MJCF)")
    if cycles < 1:
        raise ParameterError(f"--cycles = {cycles!r} is not valid: must be an integer >= 1")
    opts = StepOptions(dt=dt) if compare_walk else None  # the walker's own step limits, before computing
    text = export_contact(engine, law, load=load, dt=dt, fmt=fmt)
    rows = None
    if opts is not None:
        err.print(
            f"walking {cycles} cycles of walk_demo on {law.name} with aquarom's law, MuJoCo native contact and Drake",
            highlight=False,
            soft_wrap=True,
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PhysicalLimitWarning)
            rows = _compare_walk(law, cycles=cycles, options=opts, engines=("aquarom", "mujoco", "drake"))
    if json_out:  # one JSON document on stdout (the file, if any, keeps its own format)
        if out is not None:
            out.write_text(text)
        doc = {
            "engine": engine,
            "soil": law.name,
            "out": str(out) if out else None,
            "contact": json.loads(export_contact(engine, law, load=load, dt=dt, fmt="json")),
        }
        if rows is not None:
            doc["walk"] = rows
        emit_json(doc)
        return
    if rows is not None:
        if out is not None:
            out.write_text(text)
            err.print(f"wrote {engine} contact for {law.name} to {out}", highlight=False, soft_wrap=True)
        typer.echo(format_table(rows), nl=False)
        return
    if out is None:
        typer.echo(text, nl=False)
        return
    out.write_text(text)
    err.print(f"wrote {engine} contact for {law.name} to {out}", highlight=False, soft_wrap=True)
