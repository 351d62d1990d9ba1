"""``import aquarom`` and every ``aquarom ... --help`` stay light: no heavy optional module is imported.

pandas, matplotlib, dask, mujoco, numba, xarray and gymnasium each cost from a few tenths of a second to
seconds at import; they are imported where they are used (a command's body, a function), never by the
package or by the command tree that ``--help`` builds. Each check runs in a fresh interpreter.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HEAVY = ("pandas", "matplotlib", "dask", "distributed", "mujoco", "numba", "xarray", "gymnasium")
SRC = str(Path(__file__).resolve().parents[1] / "src")


def _run(code: str) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([SRC, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def _heavy_check() -> str:
    return f"heavy = [m for m in {HEAVY!r} if m in sys.modules]"


def test_import_aquarom_pulls_no_heavy_module():
    got = _run(f"import json, sys, aquarom\n{_heavy_check()}\nprint(json.dumps({{'heavy': heavy}}))")
    assert got["heavy"] == []


def test_the_probe_sees_a_heavy_module_when_one_is_imported():
    """The check above could fail: the same probe names numpy's neighbour pandas once it is imported."""
    pytest.importorskip("pandas")
    got = _run(f"import json, sys, aquarom, pandas\n{_heavy_check()}\nprint(json.dumps({{'heavy': heavy}}))")
    assert got["heavy"] == ["pandas"]


def test_every_help_page_of_the_cli_pulls_no_heavy_module():
    """``aquarom --help`` and ``--help`` of every group and command, in one interpreter, import none of them."""
    code = f"""
import contextlib, io, json, sys
from aquarom.cli import command, main

def paths(cmd, prefix):
    yield prefix
    if hasattr(cmd, "list_commands"):  # a group (typer's click or click itself)
        ctx = cmd.context_class(cmd)
        for name in cmd.list_commands(ctx):
            yield from paths(cmd.get_command(ctx, name), [*prefix, name])

seen, codes = [], set()
for p in paths(command(), []):
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        codes.add(main([*p, "--help"]))
    seen.append(" ".join(p))
{_heavy_check()}
print(json.dumps({{"heavy": heavy, "pages": seen, "codes": sorted(codes)}}))
"""
    got = _run(code)
    assert got["codes"] == [0]
    assert len(got["pages"]) > 20 and "quadruped sweep" in got["pages"] and "swimmer sweep" in got["pages"]
    assert got["heavy"] == [], f"imported by the help pages: {got['heavy']}"
