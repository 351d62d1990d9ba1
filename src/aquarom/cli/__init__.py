"""The ``aquarom`` command line.

One sub-command group per robot family, plus ``reproduce`` (the main job).
:func:`main` is the console-script entry point: it turns user errors into one
line on stderr and a non-zero exit status.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from ..errors import AquaromError
from ._common import JsonFlag, emit_json, err, print_table, progress

__all__ = ["app", "main"]

app = typer.Typer(
    name="aquarom",
    help="Fast, validated reduced-order models of underwater robot locomotion.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)

# -- robot families: one group per family, named as its package ---------------------------------
# (The old spellings stay for one release as hidden, deprecated aliases: ``swim`` for ``swimmer``,
# ``leg``/``seabed``/``actuator``/``joint`` for ``quadruped leg|seabed|actuator|joint``.)
from ..aqua.cli import app as _aqua_app  # noqa: E402
from ..quadruped.cli import SUBGROUPS as _quadruped_subgroups  # noqa: E402
from ..quadruped.cli import app as _quadruped_app  # noqa: E402
from ..swimmer.cli import app as _swimmer_app  # noqa: E402
from ..swimmer.workbench.cli import mount as _mount_workbench  # noqa: E402

_mount_workbench(_swimmer_app)  # trial, sweep, optimize, compare: the swimmer's gait-design workbench

app.add_typer(
    _aqua_app, name="aqua", help="AQUA six-flipper robot: per-axis attitude model, characterisation, fitting."
)
app.add_typer(
    _swimmer_app,
    name="swimmer",
    help="N-link swimmers (Trident): slender-cylinder and potential-flow models, gait design.",
)
app.add_typer(
    _quadruped_app,
    name="quadruped",
    help="Seabed quadruped with 5R legs: kinematics, soil, actuators, joint control, multibody gait.",
)
app.add_typer(_swimmer_app, name="swim", hidden=True, deprecated=True, help="Deprecated alias of 'aquarom swimmer'.")
for _name, (_sub, _help) in _quadruped_subgroups.items():
    app.add_typer(
        _sub, name=_name, hidden=True, deprecated=True, help=f"Deprecated alias of 'aquarom quadruped {_name}'."
    )


@app.command("reproduce")
def reproduce_cmd(
    targets: Annotated[
        list[str] | None,
        typer.Argument(
            help="What to reproduce: all (default), family targets (aqua, swimmer, quadruped) or claim ids (aqua.table1.pitch).",
            show_default=False,
        ),
    ] = None,
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            help="Output directory for results.json, report.html, figures/ and run.json. An existing one is "
            "merged into: the targets and claims run here are updated, all others kept.",
        ),
    ] = Path("results"),
    quick: Annotated[bool, typer.Option("--quick", help="Fewer samples, shorter fits (for CI).")] = False,
    resume: Annotated[
        bool,
        typer.Option(
            "--resume",
            help="Keep the claims OUT already holds from the same code and --quick mode (e.g. after an "
            "interrupted run) and compute only the rest.",
        ),
    ] = False,
    json_out: JsonFlag = False,
) -> None:
    """Reproduce the papers' results: writes OUT/results.json and OUT/report.html.

    OUT is merged into, never silently replaced: a run of some targets or claim ids updates those
    claims and keeps every other target's; the report and results.json are rebuilt from the merged
    results (OUT/run.json) and figures no claim's section uses any more are removed. A directory
    holding another program's results.json/report.html, or another aquarom layout, is refused.
    Each claim function's result is saved as it completes: after Ctrl-C or a crash, OUT keeps
    every finished claim, and --resume skips them. Details: docs/reproduction.md.
    """
    from .. import reproduce as rp
    from ..reproduce import runner

    try:
        steps = rp.plan(targets or ["all"])
        runner.check_out(out)  # refuse a foreign directory before anything runs
        n_functions = sum(len(_functions(p, only)) for p, only in steps)
    except KeyboardInterrupt:
        err.print("interrupted before the run started; nothing was written")
        raise typer.Exit(130) from None
    try:
        with progress("reproduce", total=n_functions) as advance:
            outcome = runner.run_steps(
                steps,
                out,
                quick=quick,
                resume=resume,
                progress=lambda m: advance(0, m),
                on_function=lambda: advance(1),
            )
    except runner.Interrupted as exc:
        err.print(
            f"interrupted: {escape(str(exc.out))} keeps {exc.claims} claims ({exc.functions} claim functions "
            f"finished in this run) in {escape(str(exc.out / runner.RESULTS))} and "
            f"{escape(str(exc.out / runner.REPORT))}; rerun with --resume to compute only the rest",
            highlight=False,
            soft_wrap=True,
        )
        raise typer.Exit(130) from None
    sections, errors = outcome.sections, outcome.errors
    claims = [c for s in sections for c in s.claims]
    counts = rp.verdict_counts(claims)
    summary = f"{len(claims)} claims: " + ", ".join(f"{n} {v.replace('_', ' ')}" for v, n in counts.items())
    if json_out:
        emit_json(
            {
                "out": str(out),
                "results": str(out / "results.json"),
                "report": str(out / "report.html"),
                "claims": len(claims),
                "reproduced": counts["reproduced"],
                "differs": counts["differs"],
                "verdicts": counts,
                "summary": summary,
                "errors": [p for p, _ in errors],
                "resumed": outcome.resumed,
                "out_claims": outcome.total_claims,
                "out_sections": outcome.total_sections,
            }
        )
    else:
        print_table(
            "reproduction",
            ["id", "paper", "ours", "unit", "status"],
            [[c.id, c.paper_value, c.our_value, c.unit, c.status] for c in claims],
        )
        err.print(summary + " (reproduced = from the paper's stated inputs alone)")
        if outcome.resumed:
            err.print(f"kept {len(outcome.resumed)} claim functions' results from an earlier run (--resume)")
        err.print(
            f"wrote {escape(str(out / 'results.json'))} and {escape(str(out / 'report.html'))}: "
            f"{outcome.total_claims} claims, sections {', '.join(outcome.total_sections)}",
            highlight=False,
            soft_wrap=True,
        )
    if errors:
        for p, tb in errors:
            err.print(f"[red]provider {escape(p)} failed[/]:\n{escape(tb)}")
        raise typer.Exit(1)


def _functions(provider: str, only: frozenset[str] | None) -> list[str]:
    """The claim functions a reproduction step runs (one for a provider that is a plain function)."""
    from .. import reproduce as rp

    try:
        obj = rp._load(provider)
    except Exception:  # reported by the run itself
        return [provider]
    if not isinstance(obj, rp.ClaimRegistry):
        return [provider]
    return [e.name for e in obj.entries() if (only is None) or (not e.is_material and bool(only & set(e.ids)))]


@app.command("warmup")
def warmup_cmd(
    json_out: JsonFlag = False,
) -> None:
    """Compile (and cache) every family's numba kernels now, so that no later run waits for them.

    A cold first run compiles for about 40 s; afterwards the kernels load from numba's cache in
    well under a second. Cheap when already warm. Prints how long it took.
    """
    from ..reproduce.warmup import warmup, warmup_runs

    total = len(warmup_runs())
    with progress("warmup", total=total) as advance:
        done = [0]

        def step(n: int, _total: int, name: str) -> None:
            advance(n - done[0], f"warmup: {name}")
            done[0] = n

        try:
            report = warmup(progress=step)
        except KeyboardInterrupt:
            report = None
    if report is None:
        err.print("interrupted; the kernels compiled so far stay cached")
        raise typer.Exit(130)
    if json_out:
        emit_json(report)
    else:
        state = "compiled now, cached for later runs" if report["compiled"] else "already cached"
        err.print(
            f"warmup: {report['runs']} runs, {report['compiled']} kernel compilations ({state}); "
            f"{report['kernels_ready']} of {report['kernels']} kernels ready; took {report['seconds']:.1f} s; "
            f"numba cache: {escape(str(report['cache']))}",
            highlight=False,
            soft_wrap=True,
        )
    if report["errors"]:
        for name, msg in report["errors"]:
            err.print(f"[red]warmup of {escape(name)} failed[/]: {escape(msg)}")
        raise typer.Exit(1)


@app.command("version")
def version_cmd() -> None:
    """Print the installed aquarom version."""
    from importlib.metadata import version

    typer.echo(version("aquarom"))


def main(argv: list[str] | None = None) -> int:
    """Console-script entry point. Returns the exit status.

    Usage errors are reported by Typer (exit 2); an :class:`AquaromError` becomes
    one line ``error: ...`` on stderr and exit status 2, never a traceback.
    """
    try:
        app(args=argv, prog_name="aquarom", standalone_mode=True)
    except SystemExit as exc:
        code = exc.code
        return code if isinstance(code, int) else (0 if code is None else 1)
    except KeyboardInterrupt:
        err.print("interrupted")
        return 130
    except AquaromError as exc:
        err.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False, soft_wrap=True)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
