"""``aquarom cite`` and ``aquarom docs``: the references, and the local documentation.

``aquarom cite`` prints BibTeX (:func:`aquarom.citation`). ``aquarom docs`` builds the Sphinx
site of a source checkout (``docs/``) when ``docs/_build/html/index.html`` is missing or older
than any of its sources, then opens it in a web browser, or prints its path with
``--print-path``, or when no graphical browser can be opened (no display, not a terminal, or
``CI`` set): it never starts a text-mode browser that would wait for a key.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated

import typer

from ..errors import AquaromError, ParameterError

__all__ = ["register", "docs_dir", "html_index", "is_stale", "build", "ensure_built", "can_open_browser"]

#: Folders under ``docs/`` that the build writes (not sources).
GENERATED = ("_build", "api", "gallery")
SOURCE_SUFFIXES = (".md", ".rst", ".py", ".json", ".csv", ".txt", ".toml")


def docs_dir() -> Path | None:
    """The ``docs/`` folder of the source checkout aquarom runs from (``None`` for an installed wheel)."""
    here = Path(__file__).resolve()
    for parent in here.parents:
        if (parent / "docs" / "conf.py").is_file() and (parent / "src" / "aquarom").is_dir():
            return parent / "docs"
    return None


def html_index(docs: Path) -> Path:
    """Where the built site's front page is: ``docs/_build/html/index.html``."""
    return docs / "_build" / "html" / "index.html"


def _sources(docs: Path) -> Iterator[Path]:
    root = docs.parent
    for p in docs.rglob("*"):
        rel = p.relative_to(docs).parts
        if rel[0] in GENERATED or "__pycache__" in rel or not p.is_file():
            continue
        yield p
    for folder in (root / "src" / "aquarom", root / "examples"):
        for p in folder.rglob("*"):
            if p.is_file() and p.suffix in SOURCE_SUFFIXES and "__pycache__" not in p.parts:
                yield p
    for name in ("README.md", "CONTRIBUTING.md"):
        if (root / name).is_file():
            yield root / name


def is_stale(docs: Path) -> bool:
    """Is the built site missing, or older than a page, an extension, the library or an example?"""
    index = html_index(docs)
    if not index.is_file():
        return True
    built = index.stat().st_mtime
    return any(p.stat().st_mtime > built for p in _sources(docs))


def build(docs: Path, *, strict: bool = False, quiet: bool = True) -> Path:
    """Run ``sphinx-build [-W --keep-going] -b html docs docs/_build/html``; return ``index.html``.

    Parameters
    ----------
    docs:
        The ``docs/`` folder (:func:`docs_dir`).
    strict:
        Warnings are errors (``-W --keep-going``, what CI runs).
    quiet:
        Only warnings and errors on stderr (``-q``).

    Raises
    ------
    ParameterError
        Sphinx is not installed (the ``docs`` extra).
    AquaromError
        The build failed (its last lines are in the message).
    """
    try:
        import sphinx  # noqa: F401
    except ImportError:
        raise ParameterError(
            "building the docs needs Sphinx: pip install -e '.[docs]' (the docs extra) in the checkout"
        ) from None
    out = docs / "_build" / "html"
    cmd = [sys.executable, "-m", "sphinx", "-b", "html", str(docs), str(out)]
    if strict:
        cmd[3:3] = ["-W", "--keep-going"]
    if quiet:
        cmd.insert(3, "-q")
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, stdin=subprocess.DEVNULL)
    if proc.returncode != 0:
        tail = "\n".join((proc.stderr or proc.stdout).strip().splitlines()[-20:])
        raise AquaromError(f"the docs build failed (exit {proc.returncode}): {' '.join(cmd)}\n{tail}")
    if proc.stderr.strip():
        sys.stderr.write(proc.stderr)
    index = html_index(docs)
    index.touch()  # the build may leave an unchanged index.html with its old time: it is up to date now
    return index


def ensure_built(*, strict: bool = False, force: bool = False) -> Path:
    """``index.html`` of the checkout's docs, built first when missing or stale (or ``force``)."""
    docs = docs_dir()
    if docs is None:
        raise AquaromError(
            "no docs sources next to this aquarom (it is not run from a source checkout); "
            "clone the repository and pip install -e '.[docs]' there"
        )
    if force or is_stale(docs):
        return build(docs, strict=strict)
    return html_index(docs)


def can_open_browser() -> bool:
    """Whether opening a browser can show the page without blocking: an interactive terminal, not CI,
    and a graphical session (macOS, Windows, or ``$DISPLAY`` / ``$WAYLAND_DISPLAY``)."""
    if os.environ.get("CI") or os.environ.get("AQUAROM_NO_BROWSER"):
        return False
    if not (sys.stdout.isatty() and sys.stdin.isatty()):
        return False
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def register(app: typer.Typer) -> None:
    """Add ``cite`` and ``docs`` to the ``aquarom`` command."""

    @app.command("cite")
    def cite_cmd(
        paper: Annotated[
            str | None,
            typer.Option(
                "--paper",
                help="One entry: aqua, swimmer (or trident), quadruped, or aquarom; default: all of them.",
                show_default=False,
            ),
        ] = None,
    ) -> None:
        """Print BibTeX of the three papers aquarom implements and of aquarom itself."""
        from ..refs import PAPERS, citation

        try:
            text = citation(paper)
        except KeyError:
            raise ParameterError(
                f"--paper {paper!r} is not a known paper; choose one of: {', '.join([*PAPERS, 'trident', 'aquarom'])}"
            ) from None
        typer.echo(text, nl=False)

    @app.command("docs")
    def docs_cmd(
        print_path: Annotated[
            bool, typer.Option("--print-path", help="Print the path of index.html instead of opening it.")
        ] = False,
        rebuild: Annotated[bool, typer.Option("--rebuild", help="Build even if the docs are up to date.")] = False,
        strict: Annotated[
            bool, typer.Option("--strict", help="Warnings are errors (sphinx-build -W), as in CI.")
        ] = False,
    ) -> None:
        """Build the local docs if missing or older than their sources, then open them in a browser."""
        docs = docs_dir()
        if docs is not None and (rebuild or is_stale(docs)):
            typer.echo(f"building the docs in {docs / '_build' / 'html'} (a few minutes the first time) ...", err=True)
        index = ensure_built(strict=strict, force=rebuild)
        if print_path or not can_open_browser():
            typer.echo(str(index))
            return
        import webbrowser

        if not webbrowser.open(index.as_uri()):
            typer.echo(str(index))
