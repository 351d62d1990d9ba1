"""The CLI's import path is lazy: ``aquarom --help`` and ``aquarom version`` import no family and no heavy module.

Each check runs the real interpreter (``python -X importtime -m aquarom.cli ...``) and reads which modules
it imported, so an eager import added to the command tree (a family CLI module imported at the top of
``aquarom.cli``, or numba/scipy/... imported by a module the tree needs) makes it fail.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

SRC = str(Path(__file__).resolve().parents[2] / "src")
HEAVY = ("numba", "mujoco", "scipy", "pandas", "dask", "matplotlib")
FAMILIES = ("aquarom.aqua", "aquarom.swimmer", "aquarom.quadruped")


def _imported(*args: str) -> tuple[subprocess.CompletedProcess, set[str]]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([SRC, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    out = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "aquarom.cli", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    mods = {
        line.rsplit("|", 1)[1].strip()
        for line in out.stderr.splitlines()
        if line.startswith("import time:") and "|" in line and "self [us]" not in line
    }
    return out, mods


def _tops(mods: set[str], names: tuple[str, ...]) -> list[str]:
    return sorted(n for n in names if any(m == n or m.startswith(n + ".") for m in mods))


@pytest.mark.parametrize("args", [("--help",), ("version",)])
def test_root_help_and_version_import_no_family_and_no_heavy_module(args):
    out, mods = _imported(*args)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "aquarom.cli" in mods and "typer" in mods  # the probe reads the import log
    assert _tops(mods, HEAVY) == []
    assert _tops(mods, FAMILIES) == [], "the root's command tree imported a family's CLI"


def test_root_help_still_lists_every_family_group():
    out, _ = _imported("--help")
    listed = {line.strip("│ ").split(" ", 1)[0] for line in out.stdout.splitlines() if line.startswith("│ ")}
    assert {"aqua", "swimmer", "quadruped", "logs", "reproduce", "version"} <= listed
    assert not listed & {"swim", "leg", "seabed", "actuator", "joint"}  # hidden, deprecated aliases


@pytest.mark.parametrize("family", ["aqua", "swimmer", "quadruped"])
def test_a_group_imports_its_own_family_only(family):
    out, mods = _imported(family, "--help")
    assert out.returncode == 0, out.stderr[-2000:]
    assert "Usage: aquarom " + family in " ".join(out.stdout.split())
    assert _tops(mods, FAMILIES) == [f"aquarom.{family}"]
    assert _tops(mods, HEAVY) == []


def test_the_probe_sees_a_family_when_a_command_runs():
    """The checks above could fail: running a family's command imports that family (and the alias works)."""
    out, mods = _imported("swim", "--help")
    assert out.returncode == 0, out.stderr[-2000:]
    assert "aquarom.swimmer" in mods and "aquarom.swimmer.workbench.cli" in mods
