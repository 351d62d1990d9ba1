"""Fixtures of the workbench tests: a CLI runner for ``aquarom swimmer`` workbench commands."""

from __future__ import annotations

import json

import pytest


@pytest.fixture
def wb(capsys):
    """Run ``aquarom swimmer ...`` workbench commands in-process: ``code, out, err = wb("trial", "ask", ...)``."""
    from aquarom.cli import main

    class Runner:
        def __call__(self, *args):
            capsys.readouterr()
            code = main(["swimmer", *[str(a) for a in args]])
            c = capsys.readouterr()
            return code, c.out, c.err

        def json(self, *args):
            code, out, err = self(*args, "--json")
            assert code == 0, f"exit {code}: {err}"
            return json.loads(out)

    return Runner()
