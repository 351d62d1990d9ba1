"""The ``aquarom`` command line.

One sub-command group per robot family, plus ``reproduce`` (the main job).
:func:`main` is the console-script entry point: it turns user errors into one
line on stderr and a non-zero exit status.
"""

from __future__ import annotations

import functools
import math
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, get_args, get_origin

import typer
import typer.main
from rich.markup import escape
from typer.core import TyperGroup

from ..errors import AquaromError, AquaromWarning
from ._common import JsonFlag, emit_json, err, output_option, print_table, progress

__all__ = ["app", "command", "main", "NONFINITE_OK"]


class _LazyRoot(TyperGroup):
    """The root group: a family's group is a placeholder (name, help) until it is run or listed in full.

    Its own ``--help`` lists the placeholders; :meth:`get_command` (which running a command, a group's
    help and a walk of the tree go through) swaps in the real group, numbers hardened like the rest.
    """

    _pending: frozenset[str] = frozenset()
    _listing = False

    def get_command(self, ctx: Any, cmd_name: str) -> Any:
        if cmd_name in self._pending and not self._listing:
            real = _harden(_click_group(cmd_name, _GROUPS[cmd_name]), f"aquarom {cmd_name}")
            self.commands[cmd_name] = real
            self._pending = self._pending - {cmd_name}
        return super().get_command(ctx, cmd_name)

    def format_help(self, ctx: Any, formatter: Any) -> None:
        self._listing = True  # the command list needs only each group's name and help
        try:
            super().format_help(ctx, formatter)
        finally:
            self._listing = False


_base = typer.Typer(
    name="aquarom",
    help="Fast, validated reduced-order models of underwater robot locomotion.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
    cls=_LazyRoot,  # the family groups load lazily
)

# -- robot families: one group per family, named as its package, loaded lazily -------------------
# A group's module (and the models it imports) is imported only when that group is run or asked for
# its help: ``aquarom --help``, ``aquarom version`` and ``aquarom reproduce`` never import a family's
# CLI. (The old spellings stay for one release as hidden, deprecated aliases: ``swim`` for ``swimmer``,
# ``leg``/``seabed``/``actuator``/``joint`` for ``quadruped leg|seabed|actuator|joint``.)


@functools.cache
def _aqua() -> typer.Typer:
    from ..aqua.cli import app as aqua_app

    return aqua_app


@functools.cache
def _swimmer() -> typer.Typer:
    from ..swimmer.cli import app as swimmer_app
    from ..swimmer.workbench.cli import mount

    mount(swimmer_app)  # trial, sweep, optimize, compare: the swimmer's gait-design workbench
    return swimmer_app


@functools.cache
def _quadruped() -> typer.Typer:
    from ..quadruped.cli import app as quadruped_app
    from .quadruped_design import mount

    mount(quadruped_app)  # sweep, optimize: gait and actuator design on the multibody model
    return quadruped_app


def _quadruped_sub(name: str) -> Callable[[], typer.Typer]:
    def load() -> typer.Typer:
        from ..quadruped.cli import SUBGROUPS

        _quadruped()
        return SUBGROUPS[name][0]

    return load


def _logs() -> typer.Typer:
    from .logs import app as logs_app

    return logs_app


@dataclass(frozen=True)
class _Group:
    """A sub-command group of the root, imported on first use."""

    load: Callable[[], typer.Typer]
    help: str
    hidden: bool = False


#: the root's groups in the order ``--help`` lists them (after the plain commands)
_GROUPS: dict[str, _Group] = {
    "aqua": _Group(_aqua, "AQUA six-flipper robot: per-axis attitude model, characterisation, fitting."),
    "swimmer": _Group(_swimmer, "N-link swimmers (Trident): slender-cylinder and potential-flow models, gait design."),
    "quadruped": _Group(
        _quadruped, "Seabed quadruped with 5R legs: kinematics, soil, actuators, joint control, multibody gait."
    ),
    "swim": _Group(_swimmer, "Deprecated alias of 'aquarom swimmer'.", hidden=True),
    **{
        n: _Group(_quadruped_sub(n), f"Deprecated alias of 'aquarom quadruped {n}'.", hidden=True)
        for n in ("leg", "seabed", "actuator", "joint")
    },
    "logs": _Group(_logs, "Recordings: ROS bags, motion-capture exports, CSV/Parquet logs."),
}


def _click_group(name: str, spec: _Group) -> Any:
    """The click group of one of the root's groups, as ``add_typer`` on the root would build it."""
    holder = typer.Typer(add_completion=False, pretty_exceptions_enable=False)
    holder.add_typer(spec.load(), name=name, help=spec.help, hidden=spec.hidden, deprecated=spec.hidden)
    return typer.main.get_command(holder).commands[name]  # type: ignore[attr-defined]


def __getattr__(name: str) -> Any:
    """``app``: the whole command tree as one Typer app, every family group mounted (imports them all).

    :func:`main` does not use it: it runs :func:`command`, whose family groups load on first use.
    """
    if name == "app":
        mounted = {g.name for g in _base.registered_groups}
        for group, spec in _GROUPS.items():
            if group not in mounted:
                _base.add_typer(spec.load(), name=group, help=spec.help, hidden=spec.hidden, deprecated=spec.hidden)
        return _base
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@_base.command("reproduce")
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
        output_option(
            "--out",
            help="Output directory for results.json, report.html, figures/ and run.json (created if missing; its "
            "parent must exist). An existing one is merged into: the targets and claims run here are updated, all "
            "others kept.",
            kind="dir",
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
        complete = rp.is_complete(steps)
        runner.check_out(out, complete=complete)  # refuse a foreign directory before anything runs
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
                complete=complete,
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


@_base.command("warmup")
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


@_base.command("version")
def version_cmd() -> None:
    """Print the installed aquarom version."""
    from importlib.metadata import version

    typer.echo(version("aquarom"))


# -- cite, docs (aquarom.cli.docs) ----------------------------------------------------------------
from .docs import register as _register_docs  # noqa: E402

_register_docs(_base)

# -- the hardened command tree ------------------------------------------------------------------

#: numeric options that document that they accept nan or inf: {(command path, option)}; none so far
NONFINITE_OK: frozenset[tuple[str, str]] = frozenset()

_NUMERIC = (float, int)


def _click_exceptions() -> Any:
    """The exceptions module of the click that typer runs on (typer >= 0.29 vendors its own)."""
    try:
        from typer._click import exceptions
    except ImportError:  # pragma: no cover - older typer on click itself
        from click import exceptions  # type: ignore[no-redef]
    return exceptions


def _numeric_kind(param: Any) -> type | None:
    """float or int when the parameter takes numbers (also list[float], tuples of numbers), else None."""
    desc = getattr(param, "type_descriptor", None)
    ann = getattr(desc, "annotation", None)
    if ann is bool:
        return None
    if ann in _NUMERIC:
        return ann
    if get_origin(ann) in (list, tuple):
        args = [a for a in get_args(ann) if a is not Ellipsis]
        if args and all(a in _NUMERIC for a in args):
            return float if float in args else int
    return None


def _flag(param: Any) -> str:
    opts = [o for o in getattr(param, "opts", ()) if o.startswith("--")]
    if opts:
        return max(opts, key=len)
    return str(getattr(param, "name", "?")).upper()


def _parses(value: Any, kind: type) -> bool:
    """Whether every item of a raw command-line value converts to ``kind`` (else: 'is not a number')."""
    items = value if isinstance(value, (list, tuple)) else [value]
    try:
        for v in items:
            if kind is int and isinstance(v, str):
                int(v, 10)
            else:
                kind(v)
    except (TypeError, ValueError):
        return False
    return True


def _harden_param(path: str, param: Any) -> None:
    """Numbers: one message for a non-number and refusal of nan/inf (unless listed in NONFINITE_OK)."""
    kind = _numeric_kind(param)
    if kind is None:
        return
    BadParameter = _click_exceptions().BadParameter

    allow = (path, _flag(param)) in NONFINITE_OK
    orig = param.process_value
    what = "an integer" if kind is int else "a number"

    def process_value(ctx: Any, value: Any) -> Any:
        try:
            result = orig(ctx, value)
        except BadParameter as exc:
            if getattr(exc, "param", None) is not param or value is None:
                raise
            shown = " ".join(map(str, value)) if isinstance(value, (list, tuple)) else str(value)
            if not _parses(value, kind):
                raise BadParameter(f"{shown!r} is not {what}", ctx=ctx, param=param) from None
            msg = str(getattr(exc, "message", ""))
            if msg.startswith("Input should be "):  # a range (min=/max=): say the value and the bound
                bound = msg[len("Input should be ") :].rstrip(".")
                raise BadParameter(f"{shown!r} is not valid: must be {bound}", ctx=ctx, param=param) from None
            raise
        if not allow and result is not None:
            for v in result if isinstance(result, (list, tuple)) else [result]:
                if isinstance(v, float) and not math.isfinite(v):
                    raise BadParameter(f"{v!r} is not a finite number (nan and inf are refused)", ctx=ctx, param=param)
        return result

    param.process_value = process_value


def _harden(cmd: Any, path: str = "aquarom") -> Any:
    """Walk the click tree: escape Rich markup in help texts (units in brackets survive), harden numbers."""
    for attr in ("help", "short_help", "epilog"):
        text = getattr(cmd, attr, None)
        if isinstance(text, str):
            setattr(cmd, attr, escape(text))
    for param in getattr(cmd, "params", ()):
        if isinstance(getattr(param, "help", None), str):
            param.help = escape(param.help)
        _harden_param(path, param)
    for name, sub in (getattr(cmd, "commands", None) or {}).items():
        _harden(sub, f"{path} {name}")
    return cmd


_COMMAND: Any = None


def command() -> Any:
    """The click command tree of :data:`app`, as :func:`main` runs it (help escaped, numbers checked).

    A family's group is imported when it is first looked up (run, asked for its help, walked).
    """
    global _COMMAND
    if _COMMAND is None:
        root = _harden(typer.main.get_command(_base))
        for name, spec in _GROUPS.items():  # not mounted yet (no one asked for ``app``): placeholders
            if name not in root.commands:
                stub = TyperGroup(name=name, help=spec.help, hidden=spec.hidden, deprecated=spec.hidden)
                root.commands[name] = _harden(stub)
                root._pending = root._pending | {name}
        _COMMAND = root
    return _COMMAND


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _tidy(text: str) -> str:
    """One line, lower-case start, no final full stop (a hint follows)."""
    msg = _one_line(text).rstrip(".")
    return msg[:1].lower() + msg[1:]


def usage_message(exc: Any) -> str:
    """A click usage error as one line (without the ``error:`` prefix)."""
    ce = _click_exceptions()
    BadParameter, MissingParameter, NoSuchOption = ce.BadParameter, ce.MissingParameter, ce.NoSuchOption

    param = getattr(exc, "param", None)
    ctx = getattr(exc, "ctx", None)
    where = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
    if isinstance(exc, MissingParameter) and param is not None:
        what = (
            "option"
            if getattr(param, "param_type_name", "") == "option" or _flag(param).startswith("-")
            else "argument"
        )
        return f"missing {what} {_flag(param)}{where}"
    if isinstance(exc, BadParameter):
        hint = _flag(param) if param is not None else (exc.param_hint if isinstance(exc.param_hint, str) else None)
        return (f"{hint}: {_one_line(exc.message).rstrip('.')}" if hint else _tidy(exc.format_message())) + where
    if isinstance(exc, NoSuchOption):
        return _tidy(exc.format_message()).replace("(Possible options", "(possible options") + where
    return _tidy(exc.format_message()) + where


def _show_warning(message: Any, category: Any, filename: Any, lineno: Any, file: Any = None, line: Any = None) -> None:
    """``warnings.showwarning`` for the CLI: an aquarom warning is one line ``warning: ...`` on stderr."""
    if isinstance(category, type) and issubclass(category, AquaromWarning):
        err.print(f"[yellow]warning:[/] {escape(_one_line(str(message)))}", highlight=False, soft_wrap=True)
    else:
        _ORIG_SHOWWARNING(message, category, filename, lineno, file, line)


_ORIG_SHOWWARNING = warnings.showwarning


def main(argv: list[str] | None = None) -> int:
    """Console-script entry point. Returns the exit status.

    Every user error is one line ``error: ...`` on stderr and exit status 2, never a traceback or a
    box: an :class:`AquaromError` raised by a command or by an option's check, and click's usage
    errors (a non-number, a missing argument, an unknown option). ``--help`` exits 0; so does a
    group run without a sub-command (it prints its help). An :class:`~aquarom.errors.AquaromWarning`
    is one line ``warning: ...``.
    """
    ce = _click_exceptions()
    ClickException, UsageError, Abort = ce.ClickException, ce.UsageError, typer.Abort
    NoArgsIsHelpError = getattr(ce, "NoArgsIsHelpError", ())  # click >= 8.2 / typer's own click

    global _ORIG_SHOWWARNING
    cmd = command()
    with warnings.catch_warnings():
        _ORIG_SHOWWARNING = warnings.showwarning
        warnings.showwarning = _show_warning
        try:
            rv = cmd.main(args=argv, prog_name="aquarom", standalone_mode=False)
        except NoArgsIsHelpError as exc:
            if exc.ctx is not None:
                typer.echo(exc.ctx.get_help())
            return 0
        except UsageError as exc:
            err.print(f"[bold red]error:[/] {escape(usage_message(exc))}", highlight=False, soft_wrap=True)
            return 2
        except ClickException as exc:
            err.print(f"[bold red]error:[/] {escape(_one_line(exc.format_message()))}", highlight=False, soft_wrap=True)
            return 1
        except Abort:
            err.print("aborted")
            return 1
        except SystemExit as exc:
            code = exc.code
            return code if isinstance(code, int) else (0 if code is None else 1)
        except KeyboardInterrupt:
            err.print("interrupted")
            return 130
        except AquaromError as exc:
            err.print(f"[bold red]error:[/] {escape(_one_line(str(exc)))}", highlight=False, soft_wrap=True)
            return 2
        except (FileNotFoundError, PermissionError, IsADirectoryError, NotADirectoryError) as exc:
            # the file system refused a path the user gave (checked up front, but it can change under us)
            where = f"{exc.filename}: " if exc.filename else ""
            err.print(f"[bold red]error:[/] {escape(where + (exc.strerror or str(exc)).lower())}", highlight=False)
            return 2
    return rv if isinstance(rv, int) and not isinstance(rv, bool) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
