"""Claims from the papers, set beside what our models give, and the registry that holds them.

Each paper's claims are small functions registered in a :class:`ClaimRegistry`
(one per reproduction provider)::

    CLAIMS = ClaimRegistry("aqua", title="AQUA: ...", paper=refs.AQUA)

    @CLAIMS.add("aqua.table1.pitch", tags=("quick",))
    def table1_pitch(ctx: Context) -> Claim:
        ch = ctx.memo("characterization:pitch", lambda: characterize(preset("pitch")))
        return compare_number("aqua.table1.pitch", paper=CLAIMS.paper.file, ...)

``aquarom reproduce aqua.table1.pitch`` runs that one function; a registry is also the
provider ``aquarom reproduce aqua`` runs (:meth:`ClaimRegistry.__call__`), and tests
parametrise over :meth:`ClaimRegistry.entries`. Figures, tables and notes that belong to
the paper's section but are no claim are registered with :meth:`ClaimRegistry.material`.
This module is core (it imports no model), so every family can register its claims.

A :class:`Claim` is one row of ``results.json``. Its ``status`` (the *verdict*) is never
typed in by hand: the constructors :func:`compare_number`, :func:`compare_range` and
:func:`compare_exact` decide agreement from the values and the tolerance, and the claim's
``basis`` (how its inputs were obtained) turns agreement into a verdict:

==================  =====================================================================
verdict             meaning
==================  =====================================================================
``reproduced``      agrees; follows from the paper's stated inputs (``basis="paper"``), no
                    parameter was tuned to this figure
``calibrated``      agrees; a parameter was fitted to this figure (``basis="calibrated"``,
                    with a :class:`Calibrated` record: which parameter, to which figure),
                    so what is checked is the consistency of the calibration
``illustrated``     agrees; a demonstration on synthetic data made by the model itself,
                    or a reconstruction the paper gives no numbers for
                    (``basis="illustration"``)
``differs``         disagrees, whatever the basis; ``explanation`` gives the evidence
``not_checkable``   the paper's data are not available (:func:`not_checkable`, ``needs``
                    says which data would decide it)
==================  =====================================================================

A claim that comes out ``differs`` must carry an ``explanation`` with the evidence (the
constructors raise if none was given). :func:`inconsistent` records a published figure that
contradicts the paper's own numbers: it is always ``differs``.

Every claim also states its inputs' provenance (``inputs``): which inputs come from the
paper, which are our :class:`Assumption` s (with the README/docs section that states them),
and which were :class:`Calibrated` (parameter, target figure or claim, source). A claim that
is ``reproduced`` may not rest on a parameter calibrated to that same figure: :class:`Claim`
raises. Where a verdict hinges on an assumption, ``sensitivity`` lists the assumption's
documented alternatives and the verdict under each (:func:`sensitivity`). Provenance can be
given to the constructors or declared once per claim in :meth:`ClaimRegistry.add` (static,
so tests can check it without running the claim).
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Literal, cast

from .errors import AquaromError
from .jsonutil import to_jsonable
from .plotting import save_figure
from .refs import Paper

__all__ = [
    "Claim",
    "compare_number",
    "compare_range",
    "compare_exact",
    "inconsistent",
    "not_checkable",
    "sensitivity",
    "verdict",
    "Assumption",
    "Calibrated",
    "Sensitivity",
    "Basis",
    "VERDICTS",
    "ClaimStatus",
    "ClaimRegistry",
    "ClaimEntry",
    "Context",
    "Section",
    "Figure",
]

ClaimStatus = Literal["reproduced", "calibrated", "illustrated", "differs", "not_checkable"]
#: How a claim's inputs were obtained: from the paper, calibrated to a published figure, or an illustration.
Basis = Literal["paper", "calibrated", "illustration"]

#: The verdicts, in report order.
VERDICTS: tuple[str, ...] = ("reproduced", "calibrated", "illustrated", "differs", "not_checkable")
#: verdict of an agreeing claim, by basis
_AGREES = {"paper": "reproduced", "calibrated": "calibrated", "illustration": "illustrated"}

Explanation = str | Callable[[], str] | None


def verdict(agrees: bool, basis: str = "paper") -> str:
    """The verdict of a claim: by ``basis`` when it agrees, ``differs`` when it does not."""
    if basis not in _AGREES:
        raise ValueError(f"basis must be one of {', '.join(_AGREES)}, got {basis!r}")
    return _AGREES[basis] if agrees else "differs"


@dataclass(frozen=True)
class Assumption:
    """An input of ours where the paper is silent or ambiguous.

    ``name``: what is assumed (with its value); ``doc``: the README/docs section that states it;
    ``alternatives``: the documented other readings (see :class:`Sensitivity`).
    """

    name: str
    doc: str
    alternatives: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The assumption as JSON-ready data: name, doc and (when any) its alternatives."""
        d: dict[str, Any] = {"name": self.name, "doc": self.doc}
        if self.alternatives:
            d["alternatives"] = list(self.alternatives)
        return d


@dataclass(frozen=True)
class Calibrated:
    """A parameter fitted to a published figure, so agreement with that figure is by construction.

    ``parameter``: what was fitted (``"pitch preset c_eq"``); ``to``: the claim ids whose published
    values it was fitted to; ``figure``: the paper's figure/table/section holding those values;
    ``source``: where the calibration is done and documented.
    """

    parameter: str
    to: tuple[str, ...]
    figure: str
    source: str

    def __post_init__(self) -> None:
        if isinstance(self.to, str):
            object.__setattr__(self, "to", (self.to,))

    def to_dict(self) -> dict[str, Any]:
        """The calibration as JSON-ready data: parameter, the claims it was calibrated to, figure, source."""
        return {"parameter": self.parameter, "to": list(self.to), "figure": self.figure, "source": self.source}


@dataclass(frozen=True)
class Sensitivity:
    """The verdict under a documented alternative to one of our assumptions."""

    assumption: str
    alternative: str
    verdict: str
    our_value: Any = None
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        """The sensitivity as JSON-ready data: assumption, alternative, verdict, and our value and note when given."""
        d = {"assumption": self.assumption, "alternative": self.alternative, "verdict": self.verdict}
        if self.our_value is not None:
            d["our_value"] = self.our_value
        if self.note:
            d["note"] = self.note
        return to_jsonable(d)


def sensitivity(
    assumption: str, alternative: str, *, agrees: bool, basis: str = "paper", our_value: Any = None, note: str = ""
) -> Sensitivity:
    """A :class:`Sensitivity` entry whose verdict is derived like a claim's (agreement and basis)."""
    return Sensitivity(assumption, alternative, verdict(agrees, basis), our_value, note)


def _inputs(
    paper_inputs: Iterable[str] = (),
    assumptions: Iterable[Assumption] = (),
    calibrated: Iterable[Calibrated] = (),
) -> dict[str, Any]:
    return {
        "paper": list(paper_inputs),
        "assumptions": [a.to_dict() if isinstance(a, Assumption) else dict(a) for a in assumptions],
        "calibrated": [c.to_dict() if isinstance(c, Calibrated) else dict(c) for c in calibrated],
    }


def _merge(a: list[Any], b: Iterable[Any]) -> list[Any]:
    out = list(a)
    for x in b:
        if x not in out:
            out.append(x)
    return out


@dataclass(frozen=True)
class Claim:
    """One paper claim and our value.

    Attributes
    ----------
    id: stable identifier, ``<paper-key>.<short-name>``, e.g. ``aqua.table1.pitch``.
    paper: the paper's file name in ``shared/papers``.
    where: table / figure / section of the paper.
    claim: the claim in words.
    paper_value: the published value (number, ``[lo, hi]`` range, or text).
    our_value: what aquarom computes.
    unit: unit of both values (``"-"`` when dimensionless or qualitative).
    tolerance: how close counts as agreement, e.g. ``{"rel": 0.1}``, ``{"abs": 0.02}``,
        ``{"range": [lo, hi]}``, ``{"match": "exact"}``, with a ``why`` entry justifying it.
    status: the verdict (:data:`VERDICTS`), derived from agreement and ``basis``.
    explanation: for ``differs`` / ``not_checkable``: why, with the evidence; optional otherwise.
    details: supporting numbers (JSON-serialisable).
    basis: ``"paper"``, ``"calibrated"`` or ``"illustration"`` (see the module docstring).
    inputs: provenance: ``{"paper": [...], "assumptions": [{name, doc}], "calibrated":
        [{parameter, to, figure, source}]}``.
    sensitivity: the verdict under documented alternatives to our assumptions (dicts of
        :class:`Sensitivity`).
    needs: for ``not_checkable``: the data that would decide the claim.
    """

    id: str
    paper: str
    where: str
    claim: str
    paper_value: Any
    our_value: Any
    unit: str
    tolerance: Mapping[str, Any]
    status: ClaimStatus
    explanation: str | None = None
    details: Mapping[str, Any] = field(default_factory=dict)
    basis: Basis = "paper"
    inputs: Mapping[str, Any] = field(default_factory=_inputs)
    sensitivity: Sequence[Mapping[str, Any]] = ()
    needs: str | None = None

    def __post_init__(self) -> None:
        if self.status not in VERDICTS:
            raise ValueError(f"claim {self.id}: status must be one of {', '.join(VERDICTS)}, got {self.status!r}")
        if self.basis not in _AGREES:
            raise ValueError(f"claim {self.id}: basis must be one of {', '.join(_AGREES)}, got {self.basis!r}")
        inputs = _inputs()
        inputs.update({k: list(v) for k, v in self.inputs.items()})
        object.__setattr__(self, "inputs", inputs)
        object.__setattr__(self, "sensitivity", [dict(x) for x in self.sensitivity])
        if self.status in ("differs", "not_checkable") and not (self.explanation and self.explanation.strip()):
            raise ValueError(f"claim {self.id} is {self.status} but has no explanation")
        if self.status == "not_checkable" and not (self.needs and self.needs.strip()):
            raise ValueError(f"claim {self.id} is not_checkable but does not say which data would decide it (needs=)")
        if self.status in _AGREES.values() and self.status != _AGREES[self.basis]:
            raise ValueError(f"claim {self.id}: status {self.status!r} does not follow from basis {self.basis!r}")
        cal = inputs["calibrated"]
        if self.basis == "calibrated" and not cal:
            raise ValueError(f"claim {self.id} has basis 'calibrated' but no calibration record (calibrated=)")
        if self.status == "reproduced":
            for c in cal:
                if self.id in c.get("to", ()) or c.get("figure") == self.where:
                    raise ValueError(
                        f"claim {self.id} is 'reproduced' but rests on {c.get('parameter')!r}, calibrated to this "
                        f"very figure ({c.get('figure')}): its basis is 'calibrated'"
                    )

    @property
    def reproduced(self) -> bool:
        """Reproduced in the strict sense: agrees, from the paper's stated inputs."""
        return self.status == "reproduced"

    @property
    def agrees(self) -> bool:
        """Our value agrees with the paper's (reproduced, calibrated or illustrated)."""
        return self.status in _AGREES.values()

    def with_provenance(
        self,
        *,
        basis: str | None = None,
        paper_inputs: Iterable[str] = (),
        assumptions: Iterable[Assumption] = (),
        calibrated: Iterable[Calibrated] = (),
        sensitivity: Iterable[Sensitivity] = (),
    ) -> Claim:
        """This claim with more provenance and, if given, its basis; the verdict is derived again."""
        if basis is not None and basis != self.basis and self.basis != "paper":
            raise ValueError(f"claim {self.id}: basis {basis!r} conflicts with {self.basis!r}")
        new_basis = basis or self.basis
        extra = _inputs(paper_inputs, assumptions, calibrated)
        inputs = {k: _merge(list(self.inputs.get(k, ())), v) for k, v in extra.items()}
        status = self.status if self.status == "not_checkable" else verdict(self.agrees, new_basis)
        sens = _merge([dict(x) for x in self.sensitivity], (s.to_dict() for s in sensitivity))
        return replace(
            self, basis=cast(Basis, new_basis), status=cast(ClaimStatus, status), inputs=inputs, sensitivity=sens
        )

    def to_dict(self) -> dict[str, Any]:
        """The claim as JSON-ready data (its fields; explanation, needs and sensitivity left out when empty)."""
        d = asdict(self)
        if d["explanation"] is None:
            d.pop("explanation")
        if d["needs"] is None:
            d.pop("needs")
        if not d["sensitivity"]:
            d.pop("sensitivity")
        return to_jsonable(d)


def _explain(explanation: Explanation, claim_id: str, default: str | None = None) -> str:
    text = explanation() if callable(explanation) else explanation
    if not text:
        if default is None:
            raise ValueError(f"claim {claim_id} differs from the paper and no explanation was supplied")
        return default
    return text


def _decided(
    ok: bool,
    *,
    tolerance: Mapping[str, Any],
    if_differs: Explanation,
    note: str | None,
    details: Mapping[str, Any] | None,
    basis: str = "paper",
    paper_inputs: Iterable[str] = (),
    assumptions: Iterable[Assumption] = (),
    calibrated: Iterable[Calibrated] = (),
    sensitivity: Iterable[Sensitivity] = (),
    **fields: Any,
) -> Claim:
    """A claim that agrees iff ``ok``; its verdict follows from ``basis``; the explanation is the evidence when it differs."""
    return Claim(
        **fields,
        tolerance=tolerance,
        status=cast(ClaimStatus, verdict(ok, basis)),
        explanation=note if ok else _explain(if_differs, fields["id"]),
        details=dict(details or {}),
        basis=cast(Basis, basis),
        inputs=_inputs(paper_inputs, assumptions, calibrated),
        sensitivity=[x.to_dict() for x in sensitivity],
    )


def compare_number(
    id: str,
    *,
    paper: str,
    where: str,
    claim: str,
    paper_value: float,
    our_value: float,
    unit: str,
    rel: float | None = None,
    abs: float | None = None,
    why_tolerance: str,
    if_differs: Explanation = None,
    note: str | None = None,
    details: Mapping[str, Any] | None = None,
    basis: Basis = "paper",
    paper_inputs: Iterable[str] = (),
    assumptions: Iterable[Assumption] = (),
    calibrated: Iterable[Calibrated] = (),
    sensitivity: Iterable[Sensitivity] = (),
) -> Claim:
    """Reproduced iff ``|ours - paper| <= max(abs, rel * |paper|)``.

    ``why_tolerance`` justifies the tolerance (measurement resolution, the figure's
    reading accuracy, ...). ``if_differs`` (text, or a callable producing it) is
    the evidence shown when the values disagree; ``note`` is kept on success.
    A NaN ``our_value`` (e.g. a failed run) always differs.

    Parameters
    ----------
    paper_value:
        The published value [in ``unit``].
    our_value:
        What aquarom computes [in ``unit``].
    unit:
        The unit of both values (``"-"`` when dimensionless).
    rel:
        Relative tolerance [-] (a fraction of ``|paper_value|``).
    abs:
        Absolute tolerance [in ``unit``].

    The other keywords are the :class:`Claim` fields of the same names (``assumptions``,
    ``calibrated``, ``sensitivity``: its provenance).
    """
    if rel is None and abs is None:
        raise ValueError(f"claim {id}: give rel and/or abs tolerance")
    tol = max(abs or 0.0, (rel or 0.0) * math.fabs(paper_value))
    ok = our_value is not None and math.isfinite(our_value) and math.fabs(our_value - paper_value) <= tol
    tolerance: dict[str, Any] = {}
    if rel is not None:
        tolerance["rel"] = rel
    if abs is not None:
        tolerance["abs"] = abs
    tolerance["why"] = why_tolerance
    return _decided(
        ok,
        tolerance=tolerance,
        if_differs=if_differs,
        note=note,
        details=details,
        basis=basis,
        paper_inputs=paper_inputs,
        assumptions=assumptions,
        calibrated=calibrated,
        sensitivity=sensitivity,
        id=id,
        paper=paper,
        where=where,
        claim=claim,
        paper_value=paper_value,
        our_value=our_value,
        unit=unit,
    )


def compare_range(
    id: str,
    *,
    paper: str,
    where: str,
    claim: str,
    paper_value: Any,
    our_value: float,
    unit: str,
    low: float,
    high: float,
    why_tolerance: str,
    if_differs: Explanation = None,
    note: str | None = None,
    details: Mapping[str, Any] | None = None,
    basis: Basis = "paper",
    paper_inputs: Iterable[str] = (),
    assumptions: Iterable[Assumption] = (),
    calibrated: Iterable[Calibrated] = (),
    sensitivity: Iterable[Sensitivity] = (),
) -> Claim:
    """Reproduced iff ``low <= ours <= high`` (e.g. "2.2 to 6.5 times", "under 8 deg").

    Parameters
    ----------
    paper_value:
        The published claim (a number, a ``[lo, hi]`` range or text) [in ``unit``].
    our_value:
        What aquarom computes [in ``unit``].
    unit:
        The unit of both values (``"-"`` when dimensionless).
    low, high:
        The range that counts as agreement [in ``unit``].

    The other keywords are as for :func:`compare_number`.
    """
    ok = our_value is not None and math.isfinite(our_value) and low <= our_value <= high
    return _decided(
        ok,
        tolerance={"range": [low, high], "why": why_tolerance},
        if_differs=if_differs,
        note=note,
        details=details,
        basis=basis,
        paper_inputs=paper_inputs,
        assumptions=assumptions,
        calibrated=calibrated,
        sensitivity=sensitivity,
        id=id,
        paper=paper,
        where=where,
        claim=claim,
        paper_value=paper_value,
        our_value=our_value,
        unit=unit,
    )


def compare_exact(
    id: str,
    *,
    paper: str,
    where: str,
    claim: str,
    paper_value: Any,
    our_value: Any,
    unit: str = "-",
    if_differs: Explanation = None,
    note: str | None = None,
    details: Mapping[str, Any] | None = None,
    basis: Basis = "paper",
    paper_inputs: Iterable[str] = (),
    assumptions: Iterable[Assumption] = (),
    calibrated: Iterable[Calibrated] = (),
    sensitivity: Iterable[Sensitivity] = (),
) -> Claim:
    """Reproduced iff ``ours == paper`` (qualitative claims: a direction, a sign, a label)."""
    return _decided(
        our_value == paper_value,
        tolerance={"match": "exact"},
        if_differs=if_differs,
        note=note,
        details=details,
        basis=basis,
        paper_inputs=paper_inputs,
        assumptions=assumptions,
        calibrated=calibrated,
        sensitivity=sensitivity,
        id=id,
        paper=paper,
        where=where,
        claim=claim,
        paper_value=paper_value,
        our_value=our_value,
        unit=unit,
    )


def inconsistent(
    id: str,
    *,
    paper: str,
    where: str,
    claim: str,
    paper_value: Any,
    our_value: Any,
    unit: str,
    explanation: str,
    details: Mapping[str, Any] | None = None,
    basis: Basis = "paper",
    paper_inputs: Iterable[str] = (),
    assumptions: Iterable[Assumption] = (),
    calibrated: Iterable[Calibrated] = (),
    sensitivity: Iterable[Sensitivity] = (),
) -> Claim:
    """A published value that does not follow from the paper's own data: always ``differs``.

    ``our_value`` is what follows from the stated parameters; ``explanation`` gives
    the evidence (the arithmetic, the contradicting statement).
    """
    return Claim(
        id=id,
        paper=paper,
        where=where,
        claim=claim,
        paper_value=paper_value,
        our_value=our_value,
        unit=unit,
        tolerance={"match": "the paper's figure must follow from its stated parameters"},
        status="differs",
        explanation=explanation,
        details=dict(details or {}),
        basis=basis,
        inputs=_inputs(paper_inputs, assumptions, calibrated),
        sensitivity=[x.to_dict() for x in sensitivity],
    )


def not_checkable(
    id: str,
    *,
    paper: str,
    where: str,
    claim: str,
    paper_value: Any,
    unit: str,
    needs: str,
    explanation: str,
    our_value: Any = None,
    details: Mapping[str, Any] | None = None,
    basis: Basis = "paper",
    paper_inputs: Iterable[str] = (),
    assumptions: Iterable[Assumption] = (),
    calibrated: Iterable[Calibrated] = (),
) -> Claim:
    """A claim the paper's available data cannot decide: always ``not_checkable``.

    ``needs`` names the data that would decide it (the raw logs of Fig. 5, ...);
    ``explanation`` says why what is published is not enough; ``our_value`` is what we
    compute, if anything.
    """
    return Claim(
        id=id,
        paper=paper,
        where=where,
        claim=claim,
        paper_value=paper_value,
        our_value=our_value,
        unit=unit,
        tolerance={"match": "not checkable with the published data"},
        status="not_checkable",
        explanation=explanation,
        details=dict(details or {}),
        basis=basis,
        inputs=_inputs(paper_inputs, assumptions, calibrated),
        needs=needs,
    )


# ---------------------------------------------------------------------------------------------
# Sections, the run context, and the registry of claim functions


@dataclass(frozen=True)
class Figure:
    """A figure of the report: a PNG file under ``out/figures``."""

    name: str
    caption: str
    path: Path


@dataclass
class Section:
    """What one provider reproduced.

    Attributes
    ----------
    key: short name (``"aqua"``).
    title: heading in the report.
    paper: the paper's file name.
    claims: the claims, in report order.
    figures: figures added through :meth:`Context.add_figure`.
    notes: paragraphs of text for the report (conventions chosen, caveats).
    tables: extra tables, each ``{"title": str, "columns": [...], "rows": [[...], ...]}``.
    errors: ``(entry, traceback)`` of claim functions that raised (their claims are absent).
    """

    key: str
    title: str
    paper: str
    claims: list[Claim] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    tables: list[dict[str, Any]] = field(default_factory=list)
    seconds: float = 0.0
    errors: list[tuple[str, str]] = field(default_factory=list)


class Context:
    """What a claim function gets: where to write, how thorough to be, shared computations.

    Attributes
    ----------
    out: output directory.
    quick: a fast run (CI): fewer samples, shorter fits; claims must stay meaningful.
    """

    def __init__(self, out: Path | str, *, quick: bool = False, progress: Callable[[str], None] | None = None) -> None:
        self.out = Path(out)
        self.quick = quick
        self.figures_dir = self.out / "figures"
        self._progress = progress or (lambda msg: None)
        self._figures: list[Figure] = []
        self._memo: dict[str, Any] = {}
        self.notes: list[str] = []
        self.tables: list[dict[str, Any]] = []

    def step(self, message: str) -> None:
        """Report progress (shown by the CLI's progress display)."""
        self._progress(message)

    def memo(self, key: str, compute: Callable[[], Any]) -> Any:
        """``compute()`` once per run: claims that share a computation share its result."""
        if key not in self._memo:
            self._memo[key] = compute()
        return self._memo[key]

    def add_figure(self, fig: Any, name: str, caption: str) -> Figure:
        """Save a matplotlib figure as ``figures/<name>.png`` (atomically) and close it."""

        path = save_figure(fig, self.figures_dir / f"{name}.png", dpi=110)
        f = Figure(name, caption, path)
        self._figures.append(f)
        return f

    def add_note(self, text: str) -> None:
        """A paragraph for the section's notes in the report."""
        self.notes.append(text)

    def add_table(self, title: str, columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
        """An extra table for the section in the report."""
        self.tables.append({"title": title, "columns": list(columns), "rows": [list(r) for r in rows]})

    def take_figures(self) -> list[Figure]:
        """The figures collected so far, emptying the collection."""
        figs, self._figures = self._figures, []
        return figs


ClaimFunction = Callable[[Context], "Claim | Sequence[Claim]"]


@dataclass(frozen=True)
class ClaimEntry:
    """One registered function: the claim ids it produces (none for material), its tags."""

    name: str
    func: Callable[[Context], Any]
    ids: tuple[str, ...]
    tags: tuple[str, ...] = ()
    basis: Basis | None = None
    paper_inputs: tuple[str, ...] = ()
    assumptions: tuple[Assumption, ...] = ()
    calibrated: tuple[Calibrated, ...] = ()

    @property
    def is_material(self) -> bool:
        """True for an entry that produces no claims itself (supporting material, no claim ids)."""
        return not self.ids

    def apply(self, claim: Claim) -> Claim:
        """``claim`` with this entry's declared basis and provenance (verdict derived again)."""
        if self.basis is None and not (self.paper_inputs or self.assumptions or self.calibrated):
            return claim
        return claim.with_provenance(
            basis=self.basis,
            paper_inputs=self.paper_inputs,
            assumptions=self.assumptions,
            calibrated=self.calibrated,
        )


class ClaimRegistry:
    """The claims of one reproduction provider (one paper's section, or part of it), in report order.

    Parameters
    ----------
    key: the section's key (``"aqua"``, ``"swimmer.workbench"``).
    title: the section's heading in the report.
    paper: the :class:`~aquarom.refs.Paper` the claims come from.
    """

    def __init__(self, key: str, *, title: str, paper: Paper) -> None:
        self.key = key
        self.title = title
        self.paper = paper
        self._entries: list[ClaimEntry] = []

    # -- registration ------------------------------------------------------------
    def add(
        self,
        *ids: str,
        tags: Iterable[str] = (),
        basis: Basis | None = None,
        inputs: Iterable[str] = (),
        assumptions: Iterable[Assumption] = (),
        calibrated: Iterable[Calibrated] = (),
    ) -> Callable[[Callable[[Context], Any]], Callable[[Context], Any]]:
        """Register a claim function producing the claims ``ids`` (in that order).

        ``basis`` (default: what the function's claims say, ``"paper"`` unless given there),
        ``inputs`` (the paper's inputs used), ``assumptions`` and ``calibrated`` declare the
        claims' provenance statically; they are applied to every claim the function returns,
        and the verdict is derived from them (see the module docstring).
        """
        if not ids:
            raise ValueError("ClaimRegistry.add needs at least one claim id")
        cal = tuple(calibrated)
        if basis == "calibrated" and not cal:
            raise ValueError(f"claims {ids}: basis 'calibrated' needs a calibration record (calibrated=)")
        known = set(self.ids())
        for i in ids:
            if i in known:
                raise ValueError(f"claim id {i!r} registered twice in {self.key}")

        def deco(func: Callable[[Context], Any]) -> Callable[[Context], Any]:
            self._entries.append(
                ClaimEntry(
                    func.__name__,
                    func,
                    tuple(ids),
                    tuple(tags),
                    basis=basis,
                    paper_inputs=tuple(inputs),
                    assumptions=tuple(assumptions),
                    calibrated=cal,
                )
            )
            return func

        return deco

    def material(self, func: Callable[[Context], Any]) -> Callable[[Context], Any]:
        """Register a function that adds figures, tables or notes (no claims) to the section."""
        self._entries.append(ClaimEntry(func.__name__, func, (), ("material",)))
        return func

    # -- introspection -------------------------------------------------------------
    def entries(self, *, tag: str | None = None, claims_only: bool = False) -> list[ClaimEntry]:
        """The registered functions (with ``tag``; without material if ``claims_only``)."""
        return [e for e in self._entries if (tag is None or tag in e.tags) and not (claims_only and e.is_material)]

    def ids(self) -> list[str]:
        """Every claim id, in report order."""
        return [i for e in self._entries for i in e.ids]

    def entry_for(self, claim_id: str) -> ClaimEntry:
        """The entry that produces claim ``claim_id``; :class:`KeyError` naming the known ids if none does."""
        for e in self._entries:
            if claim_id in e.ids:
                return e
        raise KeyError(f"no claim {claim_id!r} in {self.key}; known: {', '.join(self.ids())}")

    def __contains__(self, claim_id: object) -> bool:
        return claim_id in self.ids()

    # -- running -----------------------------------------------------------------
    def run_entry(self, entry: ClaimEntry, ctx: Context) -> list[Claim]:
        """Run one function; check it returned exactly its declared claims."""
        out = entry.func(ctx)
        if entry.is_material:
            return []
        claims = [entry.apply(c) for c in ([out] if isinstance(out, Claim) else list(out))]
        got = [c.id for c in claims]
        if got != list(entry.ids):
            raise AquaromError(f"claim function {self.key}:{entry.name} returned {got}, declared {list(entry.ids)}")
        for c in claims:
            if c.paper != self.paper.file:
                raise AquaromError(f"claim {c.id} names paper {c.paper!r}, its registry's is {self.paper.file!r}")
        return claims

    def run(self, ctx: Context, *, only: Iterable[str] | None = None, material: bool | None = None) -> Section:
        """Run the registered functions (only those producing ``only``'s ids, if given) into a section.

        A function that raises is recorded in ``section.errors`` and the others still run.
        Material runs with a full run, and with ``only`` only if ``material=True``.
        """
        wanted = set(only) if only is not None else None
        if material is None:
            material = wanted is None
        section = Section(self.key, self.title, self.paper.file)
        t0 = time.perf_counter()
        for e in self._entries:
            if e.is_material and not material:
                continue
            if not e.is_material and wanted is not None and not wanted & set(e.ids):
                continue
            ctx.step(f"{self.key}: {e.ids[0] if e.ids else e.name}")
            try:
                claims = self.run_entry(e, ctx)
            except Exception:
                section.errors.append((f"{self.key}:{e.name}", traceback.format_exc()))
            else:
                section.claims.extend(c for c in claims if wanted is None or c.id in wanted)
        section.figures.extend(ctx.take_figures())
        section.notes.extend(ctx.notes)
        section.tables.extend(ctx.tables)
        ctx.notes, ctx.tables = [], []
        section.seconds = time.perf_counter() - t0
        return section

    def __call__(self, ctx: Context) -> Section:
        """A registry is a reproduction provider: run everything."""
        return self.run(ctx)

    def __repr__(self) -> str:
        return f"ClaimRegistry({self.key!r}, {len(self.ids())} claims)"
