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
    out: Annotated[Path, typer.Option("--out", help="Output directory for results.json and report.html.")] = Path(
        "results"
    ),
    quick: Annotated[bool, typer.Option("--quick", help="Fewer samples, shorter fits (for CI).")] = False,
    json_out: JsonFlag = False,
) -> None:
    """Reproduce the papers' results: writes OUT/results.json and OUT/report.html."""
    from .. import reproduce as rp

    providers = rp.resolve(targets or ["all"])
    with progress("reproduce", total=len(providers)) as advance:
        sections, errors = rp.run(targets or ["all"], out, quick=quick, progress=lambda m: advance(0, m))
        advance(len(providers))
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
            }
        )
    else:
        print_table(
            "reproduction",
            ["id", "paper", "ours", "unit", "status"],
            [[c.id, c.paper_value, c.our_value, c.unit, c.status] for c in claims],
        )
        err.print(summary + " (reproduced = from the paper's stated inputs alone)")
        err.print(f"wrote {out / 'results.json'} and {out / 'report.html'}")
    if errors:
        for p, tb in errors:
            err.print(f"[red]provider {p} failed[/]:\n{tb}")
        raise typer.Exit(1)


@app.command("version")
def version_cmd() -> None:
    """Print the installed aquarom version."""
    from importlib.metadata import version

    typer.echo(version("aquarom"))


# -- cite, docs (aquarom.cli.docs) ----------------------------------------------------------------
from .docs import register as _register_docs  # noqa: E402

_register_docs(app)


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
