"""Shared test fixtures."""

from __future__ import annotations

import json

import pytest


@pytest.fixture
def cli(capsys):
    """Run the aquarom CLI in-process: ``code, out, err = cli("reproduce", "--help")``.

    ``cli.json(...)`` runs with the arguments, asserts exit status 0 and returns parsed stdout.
    """
    from aquarom.cli import main

    class Runner:
        def __call__(self, *args: str):
            capsys.readouterr()
            code = main([str(a) for a in args])
            captured = capsys.readouterr()
            return code, captured.out, captured.err

        def json(self, *args: str):
            code, out, err = self(*args, "--json")
            assert code == 0, f"exit {code}: {err}"
            return json.loads(out)

    return Runner()


@pytest.fixture(scope="session")
def built_docs():
    """``docs/_build/html`` of this checkout, built once per session with warnings as errors.

    Reuses an up-to-date build (``aquarom docs``' staleness rule: newer than every page, extension,
    library module and example); skips when Sphinx (the ``docs`` extra) is not installed. The first
    build runs the example gallery: a few minutes.
    """
    pytest.importorskip("sphinx", reason="the docs tests need Sphinx: pip install -e '.[docs]'")
    pytest.importorskip("myst_parser", reason="the docs tests need myst-parser: pip install -e '.[docs]'")
    from aquarom.cli.docs import docs_dir, ensure_built

    docs = docs_dir()
    if docs is None:
        pytest.skip("not a source checkout: no docs/ next to src/aquarom")
    index = ensure_built(strict=True)
    return index.parent
