"""The papers aquarom implements: one record each, used by the code, the claims and the report.

Claims name their paper by :attr:`Paper.file` (the file in ``shared/papers``, as in
``results.json``) and by :attr:`Paper.key`; :func:`bibtex` prints the references.
Only what the papers' own text states is recorded; a field the text does not give
(a venue, a DOI) is ``None`` rather than guessed.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Paper", "AQUA", "TRIDENT", "QUADRUPED", "PAPERS", "by_file", "bibtex"]


@dataclass(frozen=True)
class Paper:
    """One published method.

    Attributes
    ----------
    key: short key, also the family it belongs to (``"aqua"``, ``"swimmer"``, ``"quadruped"``).
    file: the text's file name in ``shared/papers``.
    title, authors, venue, year, doi: the citation (``None`` where the text does not state it).
    note: where the citation details come from.
    """

    key: str
    file: str
    title: str
    authors: tuple[str, ...]
    venue: str | None = None
    year: int | None = None
    doi: str | None = None
    note: str = ""

    def bibtex(self) -> str:
        """A BibTeX ``@article`` entry (fields the text does not state are left out)."""
        fields = [("title", "{" + self.title + "}"), ("author", " and ".join(self.authors) or "unknown")]
        if self.venue:
            fields.append(("journal", self.venue))
        if self.year:
            fields.append(("year", str(self.year)))
        if self.doi:
            fields.append(("doi", self.doi))
        if self.note:
            fields.append(("note", self.note))
        body = ",\n".join(f"  {k} = {{{v}}}" for k, v in fields)
        return f"@article{{{self.key},\n{body}\n}}"

    def short(self) -> str:
        """``"Giguere et al."``-style short citation with the year where known."""
        first = self.authors[0].split()[-1] if self.authors else self.title
        who = f"{first} et al." if len(self.authors) > 2 else " & ".join(a.split()[-1] for a in self.authors) or first
        return f"{who} ({self.year})" if self.year else who


AQUA = Paper(
    key="aqua",
    file="aqua-flipper-rotational-model.txt",
    title="Characterization and Modeling of Rotational Responses for an Oscillating Foil Underwater Robot",
    authors=("Philippe Giguere", "Chris Prahacs", "Gregory Dudek"),
    note="McGill University, Centre for Intelligent Machines; venue and year are not stated in the supplied text",
)

TRIDENT = Paper(
    key="swimmer",
    file="trident-three-link-swimmer.txt",
    title="Comparative Model Evaluation with a Symmetric Three-Link Swimming Robot",
    authors=(),
    note="authors, venue and year are not stated in the supplied text",
)

QUADRUPED = Paper(
    key="quadruped",
    file="underwater-quadruped-5r-legs.txt",
    title=(
        "Method to Develop Legs for Underwater Robots: From Multibody Dynamics with Experimental Data "
        "to Mechatronic Implementation"
    ),
    authors=("Miguel Angel Perez Bayas", "Juan Cely", "Avishai Sintov", "Cecilia E. Garcia Cena", "Roque Saltaren"),
    venue="Sensors 22, 8462",
    year=2022,
    note="supplementary videos: doi 10.5281/zenodo.7251982",
)

#: Every paper, by key.
PAPERS: dict[str, Paper] = {p.key: p for p in (AQUA, TRIDENT, QUADRUPED)}


def by_file(file: str) -> Paper:
    """The paper whose text is ``shared/papers/<file>``."""
    for p in PAPERS.values():
        if p.file == file:
            return p
    raise KeyError(f"no paper record for {file!r}; known: {', '.join(p.file for p in PAPERS.values())}")


def bibtex() -> str:
    """BibTeX for every paper aquarom implements."""
    return "\n\n".join(p.bibtex() for p in PAPERS.values()) + "\n"
