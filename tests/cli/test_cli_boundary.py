"""The CLI's boundary with the user (issue #10): help keeps its units, tables never cut a name,
usage errors and warnings are one line, ``--help`` and a bare group still exit 0.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import pytest
import typer

import aquarom
import aquarom.cli as cli_mod

SRC = str(Path(aquarom.__file__).resolve().parents[1])


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["NO_COLOR"] = "1"
    env.update(extra)
    return env


def _run(*args: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "aquarom.cli", *args], capture_output=True, text=True, env=_env(**env), timeout=300
    )


def _visible(cmd: Any, path: tuple[str, ...] = ()) -> list[tuple[tuple[str, ...], Any]]:
    """(path, command) for the root, every visible group and command (deprecated hidden aliases skipped)."""
    found = [(path, cmd)]
    for name, sub in (getattr(cmd, "commands", None) or {}).items():
        if not getattr(sub, "hidden", False):
            found += _visible(sub, (*path, name))
    return found


# the raw help strings, as written in the source (a fresh, un-escaped click tree)
RAW = _visible(typer.main.get_command(cli_mod.app))
BRACKETED = re.compile(r"\[[^\[\]]+\]")


def _squash(text: str) -> str:
    """Rendered help without layout: whitespace and box-drawing characters removed (a bracket may wrap)."""
    return re.sub(r"[\s\u2500-\u257f]", "", text)


def test_help_of_every_command_keeps_each_bracketed_unit(cli, monkeypatch) -> None:
    monkeypatch.setenv("COLUMNS", "120")
    missing, checked = [], 0
    for path, cmd in RAW:
        texts = [cmd.help or ""] + [getattr(p, "help", None) or "" for p in cmd.params]
        wanted = [b for t in texts for b in BRACKETED.findall(t)]
        if not wanted:
            continue
        code, out, err = cli(*path, "--help")
        assert code == 0, (path, err)
        shown = _squash(out)
        for b in wanted:
            checked += 1
            if _squash(b) not in shown:
                missing.append(f"aquarom {' '.join(path)}: {b}")
    assert not missing, "help text lost its bracketed units:\n  " + "\n  ".join(missing)
    assert checked >= 40  # the tree has many options with units in brackets ([s], [deg], [N m/rad], ...)


def test_leg_ik_help_shows_the_unit() -> None:
    p = _run("quadruped", "leg", "ik", "--help", COLUMNS="120")
    assert p.returncode == 0
    assert "Foot x in the leg frame [m]" in " ".join(p.stdout.split()).replace("│", "").replace("  ", " ")


@pytest.mark.parametrize("args", [(), ("--help",), ("aqua",), ("swimmer", "trial"), ("quadruped", "--help")])
def test_help_and_bare_groups_exit_0(args: tuple[str, ...]) -> None:
    p = _run(*args)
    assert p.returncode == 0, p.stderr
    assert "Usage" in p.stdout and p.stderr == ""


def _names_at_80(*args: str) -> str:
    p = _run(*args, COLUMNS="80")
    assert p.returncode == 0, p.stderr
    assert "…" not in p.stdout and "..." not in p.stdout, p.stdout
    return p.stdout


def test_tables_at_80_columns_never_cut_a_name() -> None:
    from aquarom.aqua.params import PRESETS
    from aquarom.swimmer import GAITS, ROBOTS

    out = _names_at_80("aqua", "presets")
    for name in PRESETS.names():
        assert re.search(rf"\b{re.escape(name)}\b", out), name
    out = _names_at_80("aqua", "presets", "pitch")
    for row in PRESETS["pitch"].describe():
        assert row["name"] in out, row["name"]
    out = _names_at_80("swimmer", "gaits")
    for name in GAITS.names():
        assert name in out, name
    out = _names_at_80("swimmer", "params")
    for row in ROBOTS["trident"].describe():
        assert row["name"] in out, row["name"]


def test_print_table_keeps_long_names_whole(capsys, monkeypatch) -> None:
    from aquarom import console

    monkeypatch.setattr(console, "out", console.Console(width=40, force_terminal=False))
    names = ["link_inertia_factor_of_the_trident", "sinusoidal-with-a-long-name"]
    console.print_table("t", ["name", "meaning"], [[n, "a long explanation of what it is " * 2] for n in names])
    text = capsys.readouterr().out
    assert "…" not in text
    for n in names:
        assert n in text


def test_an_aquarom_warning_is_one_line(tmp_path: Path) -> None:
    script = textwrap.dedent(
        """
        import sys, warnings
        import aquarom.cli as c
        from aquarom.errors import AquaromWarning

        @c.app.command("warn-now")
        def warn_now() -> None:
            warnings.warn("the load exceeds\\nthe bearing limit", AquaromWarning, stacklevel=2)
            print("done")

        sys.exit(c.main(["warn-now"]))
        """
    )
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=_env(), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "done"
    assert p.stderr == "warning: the load exceeds the bearing limit\n"


def test_usage_errors_are_one_line_without_a_box() -> None:
    for args, expected in [
        (("aqua", "simulate", "--command", "abc"), "error: --command: 'abc' is not a number"),
        (("swimmer", "trial", "tell", "--store", "x.db", "abc"), "error: VALUE: 'abc' is not a number"),
        (("aqua", "fit"), "error: missing argument LOGS"),
    ]:
        p = _run(*args)
        assert p.returncode == 2
        assert p.stderr.startswith(expected) and len(p.stderr.strip().splitlines()) == 1, p.stderr
        assert "╭" not in p.stderr and "Traceback" not in p.stderr and p.stdout == ""
