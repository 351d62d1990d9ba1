"""``aquarom reproduce``: the papers' claims beside ours, as JSON and an HTML report.

Each paper has one or more *providers*: functions ``provider(ctx) -> Section``
registered in :data:`TARGETS` by import path, so importing this package imports
no model. A provider computes its claims (:mod:`aquarom.reproduce.claims`), adds
figures through :meth:`Context.add_figure`, and returns a :class:`Section`.

:func:`run` writes ``out/results.json`` (a list of claims, see
:class:`~aquarom.reproduce.claims.Claim`), ``out/report.html`` (self-contained,
figures embedded), ``out/figures/*.png`` and ``out/run.json`` (the state they are built
from). Each claim function's result is committed as it completes; a run merges into what
``out`` holds (other targets and claims are kept, stale figures removed) and refuses a
directory it did not write. The policy: :mod:`aquarom.reproduce.runner`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from ..claims import (
    VERDICTS,
    Assumption,
    Calibrated,
    Claim,
    ClaimRegistry,
    Context,
    Figure,
    Section,
    compare_exact,
    compare_number,
    compare_range,
    inconsistent,
    not_checkable,
    sensitivity,
)
from ..contract import deprecated
from ..errors import AquaromError

__all__ = [
    "TARGETS",
    "TARGET_ALIASES",
    "Claim",
    "ClaimRegistry",
    "registries",
    "find_claim",
    "Section",
    "Context",
    "Figure",
    "run",
    "is_complete",
    "compare_number",
    "compare_range",
    "compare_exact",
    "inconsistent",
    "not_checkable",
    "sensitivity",
    "Assumption",
    "Calibrated",
    "VERDICTS",
    "verdict_counts",
]

#: target name (= family name) -> providers, in report order. A provider is ``"module:NAME"``
#: where NAME is a :class:`~aquarom.claims.ClaimRegistry` (or a function ``f(ctx) -> Section``).
TARGETS: dict[str, tuple[str, ...]] = {
    "aqua": ("aquarom.aqua.reproduce:reproduce",),
    "swimmer": (
        "aquarom.swimmer.reproduce:reproduce",
        "aquarom.swimmer.workbench.reproduce:reproduce",
        "aquarom.swimmer.workbench.models_reproduce:reproduce",
    ),
    "quadruped": ("aquarom.quadruped.reproduce:reproduce", "aquarom.quadruped.multibody.reproduce:reproduce"),
}

#: Old target names, kept for one release (each use warns).
TARGET_ALIASES: dict[str, str] = {"trident": "swimmer"}


def resolve(targets: Iterable[str]) -> list[str]:
    """Providers for target names (``all`` = every target). Claim ids: see :func:`plan`."""
    return [p for p, _ in plan(targets)]


def is_complete(steps: Iterable[tuple[str, frozenset[str] | None]]) -> bool:
    """True when ``steps`` (from :func:`plan`) run every claim function of every target."""
    whole = {p for p, only in steps if only is None}
    return all(p in whole for ps in TARGETS.values() for p in ps)


def plan(targets: Iterable[str]) -> list[tuple[str, frozenset[str] | None]]:
    """``(provider, claim ids or None for all)`` for target names and/or claim ids, in report order.

    A name is ``all``, a target (:data:`TARGETS`, or a deprecated alias), or a claim id such as
    ``aqua.table1.pitch`` (then only the function producing it runs).
    """
    names = list(targets) or ["all"]
    whole: list[str] = []
    single: dict[str, set[str]] = {}
    for name in names:
        if name in TARGET_ALIASES:
            deprecated(f"reproduction target {name!r}", repr(TARGET_ALIASES[name]))
            name = TARGET_ALIASES[name]
        if name == "all":
            for ps in TARGETS.values():
                whole.extend(p for p in ps if p not in whole)
        elif name in TARGETS:
            whole.extend(p for p in TARGETS[name] if p not in whole)
        else:
            provider = find_claim(name)
            single.setdefault(provider, set()).add(name)
    order = [p for ps in TARGETS.values() for p in ps]
    out: list[tuple[str, frozenset[str] | None]] = []
    for p in order:
        if p in whole:
            out.append((p, None))
        elif p in single:
            out.append((p, frozenset(single[p])))
    return out


def _load(path: str) -> Any:
    module, _, func = path.partition(":")
    return getattr(importlib.import_module(module), func)


def registries() -> dict[str, ClaimRegistry]:
    """Every provider that is a :class:`ClaimRegistry`, by provider path (imports the families)."""
    out: dict[str, ClaimRegistry] = {}
    for ps in TARGETS.values():
        for p in ps:
            obj = _load(p)
            if isinstance(obj, ClaimRegistry):
                out[p] = obj
    return out


def find_claim(claim_id: str) -> str:
    """The provider whose registry produces ``claim_id``; an unknown id lists the targets and close ids."""
    family = claim_id.split(".")[0]
    family = TARGET_ALIASES.get(family, family)
    candidates = [p for p in TARGETS.get(family, ()) if True] or [p for ps in TARGETS.values() for p in ps]
    known: list[str] = []
    for p in candidates:
        obj = _load(p)
        if isinstance(obj, ClaimRegistry):
            if claim_id in obj:
                return p
            known.extend(obj.ids())
    import difflib

    close = difflib.get_close_matches(claim_id, known, n=3, cutoff=0.6)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    raise AquaromError(
        f"unknown reproduction target {claim_id!r} (neither a target nor a claim id); "
        f"targets: all, {', '.join(TARGETS)}{hint}"
    )


def run(
    targets: Iterable[str],
    out: str | Path,
    *,
    quick: bool = False,
    resume: bool = False,
    progress: Callable[[str], None] | None = None,
) -> tuple[list[Section], list[tuple[str, str]]]:
    """Run the providers of ``targets`` into ``out``, merging with what ``out`` already holds.

    Returns this run's ``(sections, errors)``; ``errors`` lists ``(provider or claim function,
    traceback)`` of what raised (their claims are absent, the others are kept). Each claim
    function's result is committed to ``out`` as it completes; a run of some targets or claim ids
    keeps every other section and claim in ``out``; ``resume=True`` skips the claim functions
    ``out`` already holds from the same code and mode. The policy in full: :mod:`aquarom.reproduce.runner`.
    """
    from .runner import run_steps

    steps = plan(targets)
    outcome = run_steps(steps, out, quick=quick, resume=resume, progress=progress, complete=is_complete(steps))
    return outcome.sections, outcome.errors


def verdict_counts(claims: Iterable[Claim]) -> dict[str, int]:
    """Claims per verdict, every verdict of :data:`~aquarom.claims.VERDICTS` present (zeros included)."""
    counts = dict.fromkeys(VERDICTS, 0)
    for c in claims:
        counts[c.status] = counts.get(c.status, 0) + 1
    return counts
