"""Running reproduction providers into an output directory that nothing can lose or leave stale.

The output directory ``OUT`` holds:

``run.json``
    the *state*: every section, and in it every claim function's record (its claims,
    figures, notes, tables, the code fingerprint and mode it ran with). It is the single
    source of truth; identified by ``"program": "aquarom reproduce"`` and ``"layout"``.
``results.json``
    the claims (a list, in report order), derived from the state.
``report.html``
    the report, derived from the state; it names the SHA-256 of the ``results.json`` it
    matches (``<meta name="aquarom-results-sha256">``).
``figures/*.png``
    every figure some record of the state references, and no other.

**Merge policy.** A run of some targets or claim ids into an existing ``OUT`` updates the
sections and claims it ran and keeps every other one; the report and ``results.json`` are
rebuilt from the merged state, and figures no record references are removed. A directory
holding another program's ``results.json``/``report.html``, another aquarom layout, or a
``figures`` folder of unknown files is refused before anything runs.

**Nothing lost.** After each claim function completes, its record is committed to the state
(``run.json``, written to a synced temporary file and renamed: the journal); ``"pending": true``
says it is ahead of ``results.json`` and the report. At the end of each section (and on Ctrl-C)
``results.json`` and ``report.html`` are rebuilt from it (each written to a synced temporary,
then renamed one right after the other, with the state). So a run killed at any moment leaves
``results.json`` and ``report.html`` whole and matching each other (the previous complete
output, or a later one), and the state holds every claim function finished before the kill. A
new figure is written to ``OUT/.reproduce-staging`` and moved into ``figures`` when its function's
record is committed. The next run removes a killed run's leftovers (the staging folder,
``.*.tmp*`` files of interrupted atomic writes) and first rebuilds ``results.json`` and the
report from a pending state.

**Resume.** Every record carries the code fingerprint (:func:`code_key`: the aquarom version
and a hash of its source files) and ``quick``. With ``resume=True`` a claim function whose
record in ``OUT`` has the current fingerprint and mode (and every wanted claim) is not run
again; anything else is computed.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import re
import shutil
import tempfile
import time
import traceback
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from ..claims import Claim, ClaimRegistry, Context, Figure, Section
from ..errors import AquaromDeprecationWarning, AquaromError, AquaromWarning
from ..jsonutil import dumps, to_jsonable
from .report import render

__all__ = [
    "PROGRAM",
    "LAYOUT",
    "STATE",
    "RESULTS",
    "REPORT",
    "FIGURES",
    "STAGING",
    "Interrupted",
    "RunOutcome",
    "code_key",
    "check_out",
    "load_state",
    "sections_from_state",
    "run_steps",
]

PROGRAM = "aquarom reproduce"
#: The output layout this aquarom writes and merges into (a different one is refused).
LAYOUT = 1
STATE = "run.json"
RESULTS = "results.json"
REPORT = "report.html"
FIGURES = "figures"
STAGING = ".reproduce-staging"

#: Temporary names of :func:`aquarom.dataio.atomic_path` and of :func:`_commit`: ``.<name>.<random>.tmp<suffix>``.
_TMP = re.compile(r"\..+\.[A-Za-z0-9_]+\.tmp(\.[A-Za-z0-9]+)?")
_META = re.compile(r"<meta name='aquarom-results-sha256' content='([0-9a-f]{64})'>")


class Interrupted(KeyboardInterrupt):  # noqa: N818 - it is a KeyboardInterrupt
    """Ctrl-C during a run: what was committed before it is kept (``claims`` and ``functions``, the numbers of
    claims and figure functions committed [-], in the directory ``out``)."""

    def __init__(self, out: Path, claims: int, functions: int) -> None:
        super().__init__(f"interrupted; {out} keeps {claims} claims")
        self.out = out
        self.claims = claims
        self.functions = functions


@dataclass
class RunOutcome:
    """What :func:`run_steps` did: this run's sections and errors, what was skipped, what ``OUT`` holds."""

    sections: list[Section]
    errors: list[tuple[str, str]]
    resumed: list[str] = field(default_factory=list)
    total_claims: int = 0
    total_sections: list[str] = field(default_factory=list)


# -- identity -----------------------------------------------------------------------------------------

_CODE_KEY: str | None = None


def code_key() -> str:
    """``<version>+<12 hex digits>``: the aquarom version and a SHA-256 over its source files.

    Claims depend on the code that computed them; a journaled record is reused only under the
    same key.
    """
    global _CODE_KEY
    if _CODE_KEY is None:
        from .. import __version__

        root = Path(__file__).resolve().parents[1]
        h = hashlib.sha256()
        for p in sorted(root.rglob("*.py")):
            if "__pycache__" in p.parts:
                continue
            h.update(p.relative_to(root).as_posix().encode() + b"\0")
            h.update(p.read_bytes() + b"\0")
        _CODE_KEY = f"{__version__}+{h.hexdigest()[:12]}"
    return _CODE_KEY


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


# -- checking and loading an output directory ----------------------------------------------------------


def _is_layout0(out: Path) -> bool:
    """True when ``out`` is an aquarom 0.1.0 output: a ``results.json`` that is a list of claim objects."""
    try:
        data = json.loads((out / RESULTS).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    keys = {"id", "paper", "our_value", "status"}
    return isinstance(data, list) and bool(data) and all(isinstance(d, dict) and keys <= set(d) for d in data)


def load_state(out: Path, *, complete: bool = False) -> dict[str, Any] | None:
    """The state of ``out`` (``None`` for a new or empty directory); refuses what is not ours.

    Raises :class:`~aquarom.errors.AquaromError` (before anything is computed or written) when
    ``out`` is not a directory, holds a ``results.json``/``report.html`` without an aquarom
    state, a state of another program or layout, or a ``figures`` folder this program did not write.
    ``complete``: the run covers every target. Then a directory written by aquarom 0.1.0 (layout 0:
    ``results.json`` a list of claims, no ``run.json``) is taken over, since every claim in it is
    recomputed (its figures, all named as 0.1.0 named them, are replaced or removed as stale); a
    partial run into one is refused with that remedy.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise AquaromError(f"--out {out}: exists and is not a directory (reproduce writes a directory)")
    if not out.exists():
        return None
    state_path = out / STATE
    remedy = "choose another --out directory, or move that one away"
    if not state_path.exists() and _is_layout0(out):
        if complete:
            return None
        raise AquaromError(
            f"--out {out}: was written by aquarom 0.1.0 (no {STATE}); a partial run would lose its other claims, "
            f"so run 'aquarom reproduce all --out {out}' once to convert it (every claim is recomputed), or "
            "choose another --out directory"
        )
    if not state_path.exists():
        for name in (RESULTS, REPORT):
            if (out / name).exists():
                raise AquaromError(
                    f"--out {out}: holds {name} but no {STATE}, so it was not written by this aquarom's "
                    f"'reproduce' and would be overwritten; {remedy}"
                )
        figs = out / FIGURES
        if figs.is_dir() and any(p for p in figs.iterdir() if not _TMP.fullmatch(p.name)):
            raise AquaromError(
                f"--out {out}: has a {FIGURES}/ folder but no {STATE}; reproduce removes figures it did not "
                f"write there, so it refuses; {remedy}"
            )
        return None
    try:
        state = json.loads(state_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise AquaromError(f"--out {out}: {STATE} is not readable JSON ({exc}); {remedy}") from None
    if not isinstance(state, dict) or state.get("program") != PROGRAM:
        old = isinstance(state, dict) and "sections" in state and "program" not in state
        what = "an older aquarom's layout (0)" if old else "not an aquarom reproduction state"
        raise AquaromError(
            f"--out {out}: {STATE} is {what}; this aquarom merges only into layout {LAYOUT} and does not "
            f"overwrite it; {remedy}"
        )
    if state.get("layout") != LAYOUT:
        raise AquaromError(
            f"--out {out}: {STATE} has layout {state.get('layout')!r} (aquarom {state.get('aquarom', '?')}); "
            f"this aquarom writes layout {LAYOUT} and does not overwrite another; {remedy}"
        )
    if not isinstance(state.get("sections"), list):
        raise AquaromError(f"--out {out}: {STATE} has no list of sections; {remedy}")
    return state


def check_out(out: str | Path, *, complete: bool = False) -> None:
    """Refuse an output directory :func:`run_steps` would not merge into (see :func:`load_state`).

    ``complete``: the run covers every target (see :func:`load_state`).
    """
    load_state(Path(out), complete=complete)


def _cleanup(out: Path, state: dict[str, Any] | None) -> None:
    """Remove a killed run's leftovers: the staging folder, temporary files, unreferenced figures."""
    shutil.rmtree(out / STAGING, ignore_errors=True)
    for d in (out, out / FIGURES):
        if d.is_dir():
            for p in d.iterdir():
                if p.is_file() and _TMP.fullmatch(p.name):
                    p.unlink(missing_ok=True)
    if state is not None:
        _remove_stale_figures(out, state)


def _referenced(state: dict[str, Any]) -> set[str]:
    return {f["file"] for s in state["sections"] for r in s.get("records", ()) for f in r.get("figures", ())}


def _remove_stale_figures(out: Path, state: dict[str, Any]) -> list[str]:
    figs = out / FIGURES
    keep = _referenced(state)
    removed = []
    if figs.is_dir():
        for p in sorted(figs.iterdir()):
            if p.is_file() and p.suffix == ".png" and f"{FIGURES}/{p.name}" not in keep:
                p.unlink(missing_ok=True)
                removed.append(p.name)
    return removed


# -- the state -> sections, results, report --------------------------------------------------------------


def _claim(d: dict[str, Any]) -> Any:
    try:
        return Claim(**d)
    except (TypeError, ValueError):  # a record of other code: render its fields as they are
        return SimpleNamespace(
            **{
                "explanation": None,
                "details": {},
                "basis": "paper",
                "inputs": {},
                "sensitivity": (),
                "needs": None,
                **d,
            }
        )


def sections_from_state(out: Path, state: dict[str, Any], pending: dict[str, Path] | None = None) -> list[Section]:
    """The report's sections, rebuilt from the state (claims in record order, figures from ``out``,
    or from ``pending[file]`` for a figure not yet moved out of the staging folder)."""
    staged: dict[str, Path] = dict(pending or {})
    sections = []
    for s in state["sections"]:
        sec = Section(s["key"], s["title"], s["paper"])
        for r in s.get("records", ()):
            sec.claims.extend(_claim(c) for c in r.get("claims", ()))
            sec.figures.extend(
                Figure(f["name"], f["caption"], staged.get(f["file"]) or Path(out) / f["file"])
                for f in r.get("figures", ())
            )
            sec.notes.extend(r.get("notes", ()))
            sec.tables.extend(r.get("tables", ()))
            sec.seconds += float(r.get("seconds", 0.0))
        sections.append(sec)
    return sections


def _errors(state: dict[str, Any]) -> list[tuple[str, str]]:
    return [(e["provider"], e["traceback"]) for e in state.get("errors", ())]


def _quick(state: dict[str, Any]) -> bool | str:
    modes = {bool(r.get("quick")) for s in state["sections"] for r in s.get("records", ())}
    return "mixed" if len(modes) > 1 else (modes == {True})


def _summaries(state: dict[str, Any]) -> None:
    from . import verdict_counts

    for s in state["sections"]:
        claims = [c for r in s.get("records", ()) for c in r.get("claims", ())]
        s["claims"] = len(claims)
        s["reproduced"] = sum(c.get("status") == "reproduced" for c in claims)
        s["verdicts"] = verdict_counts(SimpleNamespace(status=c.get("status")) for c in claims)  # type: ignore[arg-type]
        s["seconds"] = round(sum(float(r.get("seconds", 0.0)) for r in s.get("records", ())), 3)


def _texts(out: Path, state: dict[str, Any], pending: dict[str, Path] | None = None) -> dict[str, str]:
    """``{file name: text}`` of the state, results.json and report.html (all serialised before anything is written)."""
    claims = [c for s in state["sections"] for r in s.get("records", ()) for c in r.get("claims", ())]
    ids = [c["id"] for c in claims]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise AquaromError(f"duplicate claim ids: {', '.join(dup)}")
    _summaries(state)
    quick = _quick(state)
    state["quick"] = quick
    state["pending"] = False
    results = dumps(claims) + "\n"
    sha = _sha(results)
    state["results_sha256"] = sha
    report = render(sections_from_state(out, state, pending), _errors(state), quick=quick, results_sha256=sha)
    return {STATE: dumps(state) + "\n", RESULTS: results, REPORT: report}


def _journal(out: Path, state: dict[str, Any], moves: dict[str, Path] | None = None) -> None:
    """Commit the state alone (a claim function finished): ``pending`` until the section's end
    rebuilds ``results.json`` and the report (cheap: the report is not rendered for every function)."""
    _summaries(state)
    state["pending"] = True
    _commit(out, {STATE: dumps(state) + "\n"}, moves)


def _mode(path: Path) -> int:
    try:
        return path.stat().st_mode & 0o777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


def _commit(out: Path, texts: dict[str, str], moves: dict[str, Path] | None = None) -> None:
    """Write every file to a synced temporary first, then move the new figures (``moves``: ``{file:
    staged path}``) into place and rename the files, one right after the other."""
    tmps: list[tuple[Path, Path]] = []
    try:
        for name, text in texts.items():
            path = out / name
            fd, tmpname = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{path.suffix}", dir=out)
            tmp = Path(tmpname)
            tmps.append((tmp, path))
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
            os.chmod(tmp, _mode(path))
        for file, src in (moves or {}).items():
            os.replace(src, out / file)
        for tmp, path in tmps:
            os.replace(tmp, path)
    except BaseException:
        for tmp, _ in tmps:
            tmp.unlink(missing_ok=True)
        raise
    try:
        fd = os.open(out, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError:  # pragma: no cover - platforms without directory fds
        pass


def _consistent(out: Path, state: dict[str, Any]) -> bool:
    try:
        results = (out / RESULTS).read_text(encoding="utf-8")
        m = _META.search((out / REPORT).read_text(encoding="utf-8"))
    except OSError:
        return False
    sha = _sha(results)
    return sha == state.get("results_sha256") and m is not None and m.group(1) == sha


# -- running ----------------------------------------------------------------------------------------------


def _load(path: str) -> Any:
    from . import _load as load

    return load(path)


def _new_state() -> dict[str, Any]:
    from .. import __version__

    return {"program": PROGRAM, "layout": LAYOUT, "aquarom": __version__, "sections": [], "errors": []}


def _section_state(state: dict[str, Any], provider: str, key: str, title: str, paper: str) -> dict[str, Any]:
    from . import TARGETS

    for s in state["sections"]:
        if s.get("provider") == provider:
            s.update(key=key, title=title, paper=paper)
            return s
    s = {"provider": provider, "key": key, "title": title, "paper": paper, "records": []}
    order = [p for ps in TARGETS.values() for p in ps]
    rank = {p: i for i, p in enumerate(order)}
    state["sections"].append(s)
    state["sections"].sort(key=lambda x: rank.get(x.get("provider", ""), len(rank)))
    return s


def _record_done(record: dict[str, Any] | None, wanted: Sequence[str], code: str, quick: bool) -> bool:
    if record is None:
        return False
    runs = record.get("runs", {})
    if not wanted:  # material: the function's own run
        return record.get("code") == code and record.get("quick") == quick
    return all(runs.get(i, {}).get("code") == code and runs.get(i, {}).get("quick") == quick for i in wanted)


def _figures_present(out: Path, record: dict[str, Any]) -> bool:
    return all((out / f["file"]).is_file() for f in record.get("figures", ()))


@dataclass
class _Step:
    """One claim function to run (or a whole function provider)."""

    name: str
    ids: tuple[str, ...]
    call: Callable[[Context], tuple[list[Claim], list[Figure], list[str], list[dict[str, Any]]]]


def _registry_steps(reg: ClaimRegistry, only: frozenset[str] | None) -> list[_Step]:
    steps = []
    for e in reg.entries():
        if e.is_material and only is not None:
            continue
        if not e.is_material and only is not None and not only & set(e.ids):
            continue

        def call(ctx: Context, e: Any = e) -> tuple[list[Claim], list[Figure], list[str], list[dict[str, Any]]]:
            n_notes, n_tables = len(ctx.notes), len(ctx.tables)
            try:
                claims = reg.run_entry(e, ctx)
            finally:
                notes, tables = ctx.notes[n_notes:], ctx.tables[n_tables:]
                del ctx.notes[n_notes:], ctx.tables[n_tables:]
            return claims, ctx.take_figures(), notes, tables

        steps.append(_Step(e.name, tuple(e.ids), call))
    return steps


def _function_step(provider: Callable[[Context], Section], holder: dict[str, Any]) -> _Step:
    def call(ctx: Context) -> tuple[list[Claim], list[Figure], list[str], list[dict[str, Any]]]:
        section = provider(ctx)
        holder["section"] = section
        figs = list(section.figures) + ctx.take_figures()
        return list(section.claims), figs, list(section.notes) + ctx.notes, list(section.tables) + ctx.tables

    return _Step("(provider)", (), call)


def _call_recording_warnings(step: Any, ctx: Context) -> tuple[Any, Any, list[str], Any, list[str]]:
    """Run one claim function; the aquarom warnings it raises (a load past the soil's bearing limit, a
    step above the accuracy band) become notes of its section in the report, once each, instead of
    lines on stderr that the report would not show. Other warnings are passed on unchanged."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", AquaromWarning)
        claims, figs, notes, tables = step.call(ctx)
    seen: list[str] = []
    for w in caught:
        if issubclass(w.category, AquaromWarning) and not issubclass(w.category, AquaromDeprecationWarning):
            text = f"Warning raised while computing {step.name} ({w.category.__name__}): {w.message}"
            if text not in seen:
                seen.append(text)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return claims, figs, list(notes), tables, seen


def run_steps(
    steps: Sequence[tuple[str, frozenset[str] | None]],
    out: str | Path,
    *,
    quick: bool = False,
    resume: bool = False,
    progress: Callable[[str], None] | None = None,
    on_function: Callable[[], None] | None = None,
    complete: bool = False,
) -> RunOutcome:
    """Run ``steps`` (``(provider, claim ids or None)`` from :func:`aquarom.reproduce.plan`) into ``out``.

    See the module docstring for the merge, journal and resume policy. ``on_function`` is
    called after each claim function (for a progress display). Ctrl-C raises
    :class:`Interrupted` after removing the unfinished function's files. ``complete``: the steps
    cover every target (:func:`aquarom.reproduce.is_complete`), so an aquarom 0.1.0 directory is
    taken over (see :func:`load_state`).
    """
    out = Path(out)
    state = load_state(out, complete=complete)  # refuses a foreign directory before anything runs
    out.mkdir(parents=True, exist_ok=True)
    _cleanup(out, state)
    if state is not None and (state.get("pending") or not _consistent(out, state)):
        _commit(out, _texts(out, state))  # a killed run journaled more than its last report showed: rebuild
    state = state if state is not None else _new_state()
    code = code_key()
    staging = out / STAGING
    outcome = RunOutcome([], [])
    committed = 0
    try:
        for provider_path, only in steps:
            ctx = Context(out, quick=quick, progress=progress)
            ctx.figures_dir = staging
            ctx.step(provider_path)
            try:
                provider = _load(provider_path)
            except Exception:
                tb = traceback.format_exc()
                _set_error(state, provider_path, None, tb)
                outcome.errors.append((provider_path, tb))
                _journal(out, state)
                continue
            holder: dict[str, Any] = {}
            if isinstance(provider, ClaimRegistry):
                key, title, paper = provider.key, provider.title, provider.paper.file
                steps_ = _registry_steps(provider, only)
                registered = [e.name for e in provider.entries()]
            else:
                key, title, paper = provider_path, provider_path, ""
                steps_ = [_function_step(provider, holder)]
                registered = ["(provider)"]
            sec_state: dict[str, Any] | None = None
            if isinstance(provider, ClaimRegistry):
                sec_state = _section_state(state, provider_path, key, title, paper)
            else:
                sec_state = next((s for s in state["sections"] if s.get("provider") == provider_path), None)
                if sec_state is not None:
                    key, title, paper = sec_state["key"], sec_state["title"], sec_state["paper"]
            this = Section(key, title, paper)
            t_section = time.perf_counter()
            for step in steps_:
                wanted = [i for i in step.ids if only is None or i in only]
                old = None
                if sec_state is not None:
                    old = next((r for r in sec_state["records"] if r["entry"] == step.name), None)
                if resume and old is not None and _record_done(old, wanted, code, quick) and _figures_present(out, old):
                    outcome.resumed.append(f"{key}:{step.name}")
                    this.claims.extend(_claim(c) for c in old["claims"] if not wanted or c["id"] in wanted)
                    ctx.step(f"{key}: {step.name} (kept from {out / STATE})")
                    if on_function:
                        on_function()
                    continue
                ctx.step(f"{key}: {wanted[0] if wanted else step.name}")
                t0 = time.perf_counter()
                try:
                    claims, figs, notes, tables, caught = _call_recording_warnings(step, ctx)
                    notes = [*notes, *caught]
                except Exception:
                    ctx.take_figures()
                    shutil.rmtree(staging, ignore_errors=True)
                    tb = traceback.format_exc()
                    label = f"{key}:{step.name}" if isinstance(provider, ClaimRegistry) else provider_path
                    outcome.errors.append((label, tb))
                    if sec_state is not None:
                        sec_state["records"] = [r for r in sec_state["records"] if r["entry"] != step.name]
                    _set_error(state, provider_path, step.name, tb, label=label)
                    _journal(out, state)
                    if on_function:
                        on_function()
                    continue
                seconds = time.perf_counter() - t0
                if sec_state is None:  # a function provider: its section names itself
                    section = holder["section"]
                    key, title, paper = section.key, section.title, section.paper
                    this.key, this.title, this.paper = key, title, paper
                    sec_state = _section_state(state, provider_path, key, title, paper)
                if only is not None:
                    claims = [c for c in claims if c.id in only]
                this.claims.extend(claims)
                this.figures.extend(figs)
                this.notes.extend(notes)
                this.tables.extend(tables)
                record, moves = _record(out, step, claims, figs, notes, tables, seconds, code, quick, old)
                this.figures[len(this.figures) - len(figs) :] = [
                    Figure(f["name"], f["caption"], out / f["file"]) for f in record["figures"]
                ]
                _put_record(sec_state, record, registered)
                if only is None:  # a full run: what the provider no longer registers goes
                    sec_state["records"] = [r for r in sec_state["records"] if r["entry"] in registered]
                _set_error(state, provider_path, step.name, None)
                if not isinstance(provider, ClaimRegistry):
                    _set_error(state, provider_path, None, None)
                _journal(out, state, moves)
                _remove_stale_figures(out, state)
                committed += 1
                if on_function:
                    on_function()
            if isinstance(provider, ClaimRegistry):
                _set_error(state, provider_path, None, None)
                if only is None and sec_state is not None:
                    sec_state["records"] = [r for r in sec_state["records"] if r["entry"] in registered]
            _commit(out, _texts(out, state))  # a section done: results.json and the report catch up
            _remove_stale_figures(out, state)
            this.seconds = time.perf_counter() - t_section
            outcome.sections.append(this)
    except KeyboardInterrupt:
        shutil.rmtree(staging, ignore_errors=True)
        if state.get("pending"):
            _commit(out, _texts(out, state))
        n = sum(len(r.get("claims", ())) for s in state["sections"] for r in s.get("records", ()))
        raise Interrupted(out, n, committed) from None
    shutil.rmtree(staging, ignore_errors=True)
    outcome.total_claims = sum(len(r.get("claims", ())) for s in state["sections"] for r in s.get("records", ()))
    outcome.total_sections = [s["key"] for s in state["sections"]]
    if state.get("pending") or not (out / REPORT).exists():  # still a report when nothing ran
        _commit(out, _texts(out, state))
    return outcome


def _record(
    out: Path,
    step: _Step,
    claims: list[Claim],
    figs: list[Figure],
    notes: list[str],
    tables: list[dict[str, Any]],
    seconds: float,
    code: str,
    quick: bool,
    old: dict[str, Any] | None,
) -> tuple[dict[str, Any], dict[str, Path]]:
    """The journal record of a finished function, and ``{file: staged path}`` of its figures (moved
    into ``figures`` by :func:`_commit`)."""
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    figures = []
    fig_dir = out / FIGURES
    fig_dir.mkdir(exist_ok=True)
    mode = _mode(fig_dir / ".none")
    moves: dict[str, Path] = {}
    for f in figs:
        src = Path(f.path)
        file = f"{FIGURES}/{src.name}"
        os.chmod(src, mode)
        if src.resolve() != (out / file).resolve():
            moves[file] = src
        figures.append({"name": f.name, "caption": f.caption, "file": file})
    new = [c.to_dict() for c in claims]
    runs = {c["id"]: {"code": code, "quick": quick, "finished": now} for c in new}
    if old is not None and step.ids:  # a run of some of its claims keeps the function's others
        got = {c["id"] for c in new}
        kept = {c["id"]: c for c in old.get("claims", ()) if c["id"] not in got}
        by_id = {**kept, **{c["id"]: c for c in new}}
        new = [by_id[i] for i in step.ids if i in by_id]
        runs = {**{i: v for i, v in old.get("runs", {}).items() if i in kept}, **runs}
    record = to_jsonable(
        {
            "entry": step.name,
            "ids": list(step.ids),
            "claims": new,
            "runs": runs,
            "figures": figures,
            "notes": list(notes),
            "tables": list(tables),
            "seconds": round(seconds, 3),
            "code": code,
            "quick": quick,
            "finished": now,
        }
    )
    return record, moves


def _put_record(sec_state: dict[str, Any], record: dict[str, Any], registered: Iterable[str]) -> None:
    records = [r for r in sec_state["records"] if r["entry"] != record["entry"]]
    records.append(record)
    rank = {name: i for i, name in enumerate(registered)}
    records.sort(key=lambda r: rank.get(r["entry"], len(rank)))
    sec_state["records"] = records


def _set_error(
    state: dict[str, Any], provider: str, entry: str | None, tb: str | None, *, label: str | None = None
) -> None:
    errs = [e for e in state.get("errors", ()) if not (e.get("source") == provider and e.get("entry") == entry)]
    if tb is not None:
        errs.append({"provider": label or provider, "source": provider, "entry": entry, "traceback": tb})
    state["errors"] = errs
