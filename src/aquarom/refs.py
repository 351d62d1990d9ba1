"""The papers aquarom implements: one record each, used by the code, the claims and the report.

Claims name their paper by :attr:`Paper.file` (the file in ``shared/papers``, as in
``results.json``) and by :attr:`Paper.key`; :func:`bibtex` prints the references,
:func:`citation` (``aquarom cite``) them and aquarom itself.
Only what the papers' own text states is recorded; a field the text does not give
(a venue, a year, a DOI) is ``None`` rather than guessed, and :attr:`Paper.note` says so.
None of the three texts gives a DOI of the paper itself (the quadruped paper gives one of its
supplementary videos, recorded in its note).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Paper", "AQUA", "TRIDENT", "QUADRUPED", "PAPERS", "AQUAROM_BIBTEX", "by_file", "bibtex", "citation"]


@dataclass(frozen=True)
class Paper:
    """One published method.

    Attributes
    ----------
    key: short key, also the family it belongs to (``"aqua"``, ``"swimmer"``, ``"quadruped"``).
    file: the text's file name in ``shared/papers``.
    title, authors, venue, year, doi: the citation (``None`` where the text does not state it);
        ``authors`` as the text spells them, first name first.
    note: where the citation details come from, and what the text does not state.
    bibtex_names: the authors as BibTeX ``"Family, Given"`` names, where a family name has
        several words (``"Pérez Bayas, Miguel Ángel"``); empty: derived from ``authors``.
    """

    key: str
    file: str
    title: str
    authors: tuple[str, ...]
    venue: str | None = None
    year: int | None = None
    doi: str | None = None
    note: str = ""
    bibtex_names: tuple[str, ...] = ()

    def _family(self, i: int) -> str:
        if self.bibtex_names:
            return self.bibtex_names[i].split(",")[0].strip()
        return self.authors[i].split()[-1]

    def bibtex(self) -> str:
        """A BibTeX entry: ``@article`` when the venue is known, else ``@misc`` (fields the text does
        not state are left out; a paper without authors in its text gets none)."""
        fields = [("title", "{" + self.title + "}")]
        names = self.bibtex_names or self.authors
        if names:
            fields.append(("author", " and ".join(names)))
        if self.venue:
            fields.append(("journal", self.venue))
        if self.year:
            fields.append(("year", str(self.year)))
        if self.doi:
            fields.append(("doi", self.doi))
        if self.note:
            fields.append(("note", self.note))
        body = ",\n".join(f"  {k} = {{{v}}}" for k, v in fields)
        kind = "article" if self.venue else "misc"
        return f"@{kind}{{{self.key},\n{body}\n}}"

    def short(self) -> str:
        """``"Giguere et al."``-style short citation with the year where known."""
        if not self.authors:
            who = self.title
        elif len(self.authors) > 2:
            who = f"{self._family(0)} et al."
        else:
            who = " & ".join(self._family(i) for i in range(len(self.authors)))
        return f"{who} ({self.year})" if self.year else who


AQUA = Paper(
    key="aqua",
    file="aqua-flipper-rotational-model.txt",
    title="Characterization and Modeling of Rotational Responses for an Oscillating Foil Underwater Robot",
    authors=("Philippe Giguere", "Chris Prahacs", "Gregory Dudek"),
    note=(
        "Centre for Intelligent Machines, McGill University, Montreal, Canada; "
        "venue, year and DOI are not stated in the supplied text"
    ),
)

TRIDENT = Paper(
    key="swimmer",
    file="trident-three-link-swimmer.txt",
    title="Comparative Model Evaluation with a Symmetric Three-Link Swimming Robot",
    authors=(),
    note=(
        "Trident, a three-link lamprey-inspired robot; funded by the National Science Foundation EFRI "
        "program, grant 1935278; authors, venue, year and DOI are not stated in the supplied text"
    ),
)

QUADRUPED = Paper(
    key="quadruped",
    file="underwater-quadruped-5r-legs.txt",
    title=(
        "Method to Develop Legs for Underwater Robots: From Multibody Dynamics with Experimental Data "
        "to Mechatronic Implementation"
    ),
    authors=("Miguel Ángel Pérez Bayas", "Juan Cely", "Avishai Sintov", "Cecilia E. García Cena", "Roque Saltaren"),
    bibtex_names=(
        "Pérez Bayas, Miguel Ángel",
        "Cely, Juan",
        "Sintov, Avishai",
        "García Cena, Cecilia E.",
        "Saltaren, Roque",
    ),
    note=(
        "Universidad Politécnica de Madrid, Escuela Superior Politécnica de Chimborazo, Tel Aviv University; "
        "supplementary videos: doi 10.5281/zenodo.7251982 (the paper's own DOI, venue and year are not "
        "stated in the supplied text)"
    ),
)

#: Every paper, by key.
PAPERS: dict[str, Paper] = {p.key: p for p in (AQUA, TRIDENT, QUADRUPED)}


def by_file(file: str) -> Paper:
    """The paper whose text is ``shared/papers/<file>``."""
    for p in PAPERS.values():
        if p.file == file:
            return p
    raise KeyError(f"no paper record for {file!r}; known: {', '.join(p.file for p in PAPERS.values())}")


#: BibTeX of aquarom itself (the software); the version is filled in by :func:`citation`.
AQUAROM_BIBTEX = """@software{{aquarom,
  title = {{aquarom: fast, validated reduced-order models of underwater robot locomotion}},
  author = {{{{aquarom developers}}}},
  version = {{{version}}},
  note = {{implements and reproduces the AQUA flipper model, the Trident swimmer models and the 5R-leg seabed quadruped}}
}}"""


def bibtex() -> str:
    """BibTeX for every paper aquarom implements."""
    return "\n\n".join(p.bibtex() for p in PAPERS.values()) + "\n"


def citation(paper: str | None = None) -> str:
    """BibTeX to cite: every paper aquarom implements and aquarom itself, or one of them.

    Parameters
    ----------
    paper:
        ``None`` (all), a paper key (``"aqua"``, ``"swimmer"``, ``"quadruped"``; ``"trident"`` is
        the swimmer's) or ``"aquarom"`` (the software only).

    Raises
    ------
    KeyError
        For an unknown key; the message lists the known ones.
    """
    from importlib.metadata import PackageNotFoundError, version

    try:
        ver = version("aquarom")
    except PackageNotFoundError:  # pragma: no cover - a source tree
        ver = "unknown"
    own = AQUAROM_BIBTEX.format(version=ver)
    if paper is None:
        return bibtex() + "\n" + own + "\n"
    key = {"trident": "swimmer"}.get(paper.strip().lower(), paper.strip().lower())
    if key == "aquarom":
        return own + "\n"
    if key not in PAPERS:
        raise KeyError(f"unknown paper {paper!r}; known: {', '.join([*PAPERS, 'aquarom'])}")
    return PAPERS[key].bibtex() + "\n"
