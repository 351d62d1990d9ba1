"""``aquarom cite`` and ``aquarom docs`` through a real subprocess, as a user runs them."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from aquarom import citation, refs

ENTRY = re.compile(r"^@(\w+)\{(\w+),$", re.M)


def _run(*args: str, env: dict[str, str] | None = None, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", "import sys; from aquarom.cli import main; sys.exit(main())", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        stdin=subprocess.DEVNULL,
        env=env,
    )


def test_cite_prints_every_paper_and_aquarom() -> None:
    proc = _run("cite")
    assert proc.returncode == 0, proc.stderr
    keys = [k for _, k in ENTRY.findall(proc.stdout)]
    assert keys == ["aqua", "swimmer", "quadruped", "aquarom"]
    assert proc.stdout == citation()
    for p in refs.PAPERS.values():
        assert p.title in proc.stdout
    # balanced braces in every entry: a BibTeX parser can read it
    for entry in proc.stdout.strip().split("\n\n"):
        assert entry.count("{") == entry.count("}"), entry


@pytest.mark.parametrize(
    ("paper", "key"),
    [
        ("aqua", "aqua"),
        ("swimmer", "swimmer"),
        ("trident", "swimmer"),
        ("quadruped", "quadruped"),
        ("aquarom", "aquarom"),
    ],
)
def test_cite_one_paper(paper: str, key: str) -> None:
    proc = _run("cite", "--paper", paper)
    assert proc.returncode == 0, proc.stderr
    assert [k for _, k in ENTRY.findall(proc.stdout)] == [key]


def test_cite_unknown_paper_is_one_error_line() -> None:
    proc = _run("cite", "--paper", "hexapod")
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "'hexapod'" in lines[0] and "quadruped" in lines[0]
    assert "Traceback" not in proc.stderr


def test_records_hold_only_what_the_texts_state() -> None:
    # every field we record is in the paper's own text; no DOI is made up
    papers = Path(__file__).resolve().parents[2].parent / "shared" / "papers"
    papers = papers if papers.is_dir() else Path("/work/shared/papers")
    if not papers.is_dir():
        pytest.skip("the papers' texts are not here")
    for p in refs.PAPERS.values():
        text = (papers / p.file).read_text(encoding="utf-8")
        assert " ".join(p.title.split()).lower() in " ".join(text.split()).lower()
        for a in p.authors:
            assert a.split()[-1] in text, f"{p.key}: author {a!r} not in the text"
        if p.doi:
            assert p.doi in text
        if p.year:
            assert str(p.year) in text
        if p.venue:
            assert p.venue.split()[0] in text


@pytest.mark.docs
def test_docs_print_path_does_not_open_or_hang(built_docs: Path) -> None:
    # the docs are up to date (the fixture built them): nothing to build, the path printed
    env = dict(os.environ, CI="1")
    proc = _run("docs", "--print-path", env=env, timeout=60)
    assert proc.returncode == 0, proc.stderr
    path = Path(proc.stdout.strip())
    assert path == built_docs / "index.html" and path.is_file()
    # without --print-path and without a terminal it prints the path too (no browser, no hang)
    proc = _run("docs", env=env, timeout=60)
    assert proc.returncode == 0 and Path(proc.stdout.strip()) == path


def test_docs_staleness_rule(tmp_path: Path) -> None:
    from aquarom.cli.docs import html_index, is_stale

    docs = tmp_path / "docs"
    (docs / "_ext").mkdir(parents=True)
    (tmp_path / "src" / "aquarom").mkdir(parents=True)
    (tmp_path / "examples").mkdir()
    page = docs / "index.md"
    page.write_text("# x\n")
    assert is_stale(docs)  # never built
    index = html_index(docs)
    index.parent.mkdir(parents=True)
    index.write_text("<html></html>")
    os.utime(page, (1, 1))
    assert not is_stale(docs)
    module = tmp_path / "src" / "aquarom" / "m.py"
    module.write_text("x = 1\n")
    os.utime(module, (index.stat().st_mtime + 10,) * 2)
    assert is_stale(docs)  # a library module changed after the build
    os.utime(module, (1, 1))
    generated = docs / "api" / "aquarom.rst"
    generated.parent.mkdir()
    generated.write_text("x")
    os.utime(generated, (index.stat().st_mtime + 10,) * 2)
    assert not is_stale(docs)  # what the build itself writes does not count


def test_can_open_browser_is_false_without_a_terminal_or_in_ci(monkeypatch: pytest.MonkeyPatch) -> None:
    from aquarom.cli import docs as d

    monkeypatch.setenv("CI", "1")
    assert not d.can_open_browser()
    monkeypatch.delenv("CI")
    monkeypatch.delenv("AQUAROM_NO_BROWSER", raising=False)
    monkeypatch.setattr(sys.stdout, "isatty", lambda: False, raising=False)
    assert not d.can_open_browser()


def test_docs_without_sources_is_one_error_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # an installed wheel has no docs/: a clear error, not a traceback (through main, as the CLI runs it)
    from aquarom.cli import docs as d
    from aquarom.cli import main

    monkeypatch.setattr(d, "docs_dir", lambda: None)
    assert main(["docs", "--print-path"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("error: ") and "no docs sources" in err and "Traceback" not in err
